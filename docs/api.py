"""Build the API reference from the docstrings: ``python docs/api.py [OUT]`` (default
``docs/api``; needs the ``[docs]`` extra, pdoc). Every public module of the package is
documented, the submodules of packages included (pdoc alone follows ``__all__``, which lists
names, not modules). Exits 1 if pdoc warned (an import failure, a bad docstring reference).
"""

from __future__ import annotations

import pkgutil
import sys
import warnings
from pathlib import Path


def modules() -> list[str]:
    """The module specs to hand pdoc, the package first: every public module, except those
    pdoc reaches by itself (the submodules of a package without ``__all__``)."""
    import importlib

    import conegrasp

    names = ["conegrasp"]
    for info in pkgutil.walk_packages(conegrasp.__path__, "conegrasp."):
        if any(part.startswith("_") for part in info.name.split(".")):
            continue
        parent_name, _, short = info.name.rpartition(".")
        parent_all = getattr(importlib.import_module(parent_name), "__all__", None)
        if parent_all is None or short in parent_all:
            continue  # pdoc documents it with its parent
        names.append(info.name)
    return names


def _resolve(names) -> None:
    """Make the documented objects visible to pdoc as they are to users:

    * lazy exports (PEP 562 ``__getattr__``, e.g. ``conegrasp.surfaces.MeshSurface``) are
      loaded into their module, since pdoc reads a module's ``__dict__``;
    * a NamedTuple's generated ``__new__`` claims a module that does not exist
      (``namedtuple_<name>``), so pdoc cannot resolve its string annotations
      (``from __future__ import annotations``): it is given its class's module, so that
      ``np.ndarray`` resolves there.
    """
    import importlib
    import inspect

    for name in names:
        mod = importlib.import_module(name)
        for attr in getattr(mod, "__all__", ()):
            if attr not in vars(mod):
                setattr(mod, attr, getattr(mod, attr))
        for obj in list(vars(mod).values()):
            if inspect.isclass(obj) and issubclass(obj, tuple) and hasattr(obj, "_fields"):
                new = obj.__new__
                if str(getattr(new, "__module__", "")).startswith("namedtuple_"):
                    new.__module__ = obj.__module__


def build(out) -> list[str]:
    """Write the HTML reference into ``out``; returns pdoc's warnings (empty when clean)."""
    import pdoc

    names = modules()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _resolve(names)
        pdoc.render.configure(docformat="numpy", math=True,
                              footer_text="conegrasp — Zheng & Qian force-closure analysis")
        pdoc.pdoc(*names, output_directory=Path(out))
    return [f"{w.category.__name__}: {w.message}" for w in caught]


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else Path(__file__).resolve().parent / "api"
    problems = build(out)
    for p in problems:
        print(f"docs/api.py: warning: {p}", file=sys.stderr)
    print(f"API reference written to {out / 'index.html'} ({len(modules())} modules)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
