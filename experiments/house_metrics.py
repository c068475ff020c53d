"""House metrics of issue 26 for a package: module sizes, function lengths, parameter counts.

Run ``python experiments/house_metrics.py [package_dir] [--files a.py b/ ...] [--top N]``.
It prints, for every ``*.py`` under the package (default ``conegrasp/``):

* the modules over 600 lines;
* the functions (and methods, nested ones included) of 100 lines or more;
* the functions taking more than 8 parameters (``self``/``cls`` not counted,
  ``*args``/``**kwargs`` counted once each), with a mark on those that take an
  ``options`` parameter (the documented public entry points the issue exempts);

then the totals, and with ``--files`` the same counts restricted to those paths.
"""

from __future__ import annotations

import argparse
import ast
from pathlib import Path

MAX_LINES = 600
MAX_FUNCTION = 100
MAX_PARAMS = 8


def functions(tree):
    """(qualified name, node) of every function in ``tree``, nested ones included."""
    out = []

    def walk(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = f"{prefix}{child.name}"
                out.append((name, child))
                walk(child, name + ".")
            elif isinstance(child, ast.ClassDef):
                walk(child, f"{prefix}{child.name}.")
            else:
                walk(child, prefix)

    walk(tree, "")
    return out


def n_params(fn: ast.FunctionDef) -> int:
    a = fn.args
    names = [p.arg for p in a.posonlyargs + a.args + a.kwonlyargs]
    if names and names[0] in ("self", "cls"):
        names = names[1:]
    return len(names) + (a.vararg is not None) + (a.kwarg is not None)


def takes_options(fn: ast.FunctionDef) -> bool:
    a = fn.args
    return any(p.arg == "options" for p in a.posonlyargs + a.args + a.kwonlyargs)


def measure(pkg: Path):
    rows = []
    for path in sorted(pkg.rglob("*.py")):
        if "__pycache__" in path.parts:
            continue
        src = path.read_text(encoding="utf-8")
        n_lines = len(src.splitlines())
        fns = []
        for name, fn in functions(ast.parse(src, str(path))):
            fns.append(dict(name=name, line=fn.lineno,
                            length=fn.end_lineno - fn.lineno + 1,
                            params=n_params(fn), options=takes_options(fn)))
        rows.append(dict(path=path, lines=n_lines, functions=fns))
    return rows


def report(rows, root: Path, title: str) -> None:
    big = [r for r in rows if r["lines"] > MAX_LINES]
    long_ = [(r, f) for r in rows for f in r["functions"] if f["length"] >= MAX_FUNCTION]
    wide = [(r, f) for r in rows for f in r["functions"] if f["params"] > MAX_PARAMS]
    wide_bad = [(r, f) for r, f in wide if not f["options"]]
    longest = max(((r, f) for r in rows for f in r["functions"]),
                  key=lambda rf: rf[1]["length"], default=None)
    rel = lambda p: p.relative_to(root).as_posix()  # noqa: E731
    print(f"== {title}: {len(rows)} modules, "
          f"{sum(len(r['functions']) for r in rows)} functions")
    print(f"-- modules over {MAX_LINES} lines: {len(big)}")
    for r in sorted(big, key=lambda r: -r["lines"]):
        print(f"   {r['lines']:5d}  {rel(r['path'])}")
    print(f"-- functions of {MAX_FUNCTION} lines or more: {len(long_)}")
    for r, f in sorted(long_, key=lambda rf: -rf[1]["length"]):
        print(f"   {f['length']:5d}  {rel(r['path'])}:{f['line']} {f['name']}")
    print(f"-- functions with more than {MAX_PARAMS} parameters: {len(wide)} "
          f"({len(wide) - len(wide_bad)} take an options value, {len(wide_bad)} do not)")
    for r, f in sorted(wide, key=lambda rf: -rf[1]["params"]):
        mark = " [options]" if f["options"] else ""
        print(f"   {f['params']:5d}  {rel(r['path'])}:{f['line']} {f['name']}{mark}")
    if longest:
        r, f = longest
        print(f"-- longest function: {f['length']} lines, {rel(r['path'])} {f['name']}")
    print(f"SUMMARY {title}: modules>{MAX_LINES}={len(big)} functions>={MAX_FUNCTION}="
          f"{len(long_)} params>{MAX_PARAMS}={len(wide)} (without options: {len(wide_bad)}) "
          f"longest={longest[1]['length'] if longest else 0}")


def main(argv=None):
    here = Path(__file__).resolve().parent.parent
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("package", nargs="?", default=str(here / "conegrasp"))
    ap.add_argument("--files", nargs="*", default=None,
                    help="paths (files or folders, relative to the package's parent) "
                         "for a second, restricted report")
    args = ap.parse_args(argv)
    pkg = Path(args.package).resolve()
    root = pkg.parent
    rows = measure(pkg)
    report(rows, root, pkg.name)
    if args.files:
        keep = [(root / f).resolve() for f in args.files]
        sel = [r for r in rows if any(r["path"] == k or k in r["path"].parents for k in keep)]
        print()
        report(sel, root, "selected: " + " ".join(args.files))


if __name__ == "__main__":
    main()
