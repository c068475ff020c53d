"""Optional dependencies (conegrasp/extras.py): a command that needs a missing extra exits 2
with one line naming it; the core commands run without any extra; the extras in
pyproject.toml are the ones the code names.

"Not installed" is simulated in a subprocess: every finder of ``sys.meta_path`` is wrapped so
that the blocked top-level modules are not found (``find_spec`` returns None, an import raises
ModuleNotFoundError), as in an environment without them.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from conegrasp.extras import EXTRAS, installed

REPO = Path(__file__).resolve().parents[1]
OPTIONAL = sorted({m for mods in EXTRAS.values() for m in mods})

RUNNER = textwrap.dedent('''
    import sys
    blocked = set(filter(None, sys.argv[1].split(",")))

    class Hide:
        def __init__(self, inner):
            self.inner = inner

        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in blocked:
                return None
            find = getattr(self.inner, "find_spec", None)
            return None if find is None else find(name, path, target)

        def __getattr__(self, attr):
            return getattr(self.inner, attr)

    sys.meta_path[:] = [Hide(f) for f in sys.meta_path]
    from conegrasp.cli import main
    rc = main(sys.argv[2:])
    leaked = sorted(blocked & {m.split(".")[0] for m in sys.modules})
    assert not leaked, leaked
    sys.exit(rc)
''')


def run_without(blocked, *args, cwd=REPO):
    return subprocess.run([sys.executable, "-c", RUNNER, ",".join(blocked), *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=300)


@pytest.mark.parametrize("blocked, args, extra, what", [
    (["dask"], ["batch", "grasps.h5", "--out", "o.parquet"], "batch", "batch"),
    (["pyarrow"], ["batch", "grasps.jsonl", "--out", "o.parquet"], "batch", "batch"),
    (["h5py"], ["batch", "grasps.h5", "--out", "o.parquet"], "batch",
     "batch on HDF5 (ACRONYM) files"),
    (["pyscipopt"], ["check", "wedge", "--method", "global"], "global", "--method global"),
    (["pyscipopt"], ["tolerance", "wedge", "--method", "global"], "global", "--method global"),
    (["matplotlib"], ["show", "wedge", "--out", "w.png"], "view", "show (images)"),
    (["matplotlib"], ["tolerance", "wedge", "--plot", "t.png"], "view", "tolerance --plot"),
    (["matplotlib"], ["curve", "wedge", "--kappa", "1", "--plot", "c.png"], "view",
     "curve --plot"),
    (["matplotlib"], ["reproduce", "--out", "r"], "view", "reproduce"),
])
def test_a_missing_extra_is_one_line_naming_it(blocked, args, extra, what, tmp_path):
    others = [m for m in EXTRAS[extra] if m not in blocked and m not in ("h5py", "pandas")]
    if what.startswith("batch on HDF5") and not all(installed(m) for m in others):
        pytest.skip("the rest of [batch] is missing here: batch itself is named first")
    p = run_without(blocked, *args, cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    assert p.stdout == ""
    assert p.stderr == (f'conegrasp: error: {what} needs the [{extra}] extra: '
                        f'pip install "conegrasp[{extra}]"\n')
    assert not any(tmp_path.iterdir())  # nothing written


def test_core_commands_run_without_any_extra(tmp_path):
    """check on planes and on a mesh, tolerance, curve, and show to a 3D scene: no optional
    module is imported (the runner asserts it) and the answers are the usual ones."""
    mesh = REPO / "examples" / "mesh_ring.yaml"
    for args in (["check", "wedge", "--rho", "4", "--json"],
                 ["check", mesh, "--rho", "1", "--json"],
                 ["tolerance", "wedge", "--root", "secant", "--json", "--quiet"],
                 ["curve", "wedge", "--kappa", "1", "inf", "--root", "secant", "--json", "--quiet"],
                 ["show", "wedge", "--rho", "4", "--out", tmp_path / "w.glb", "--json"]):
        p = run_without(OPTIONAL, *args, cwd=tmp_path)
        assert p.returncode == 0, (args, p.stderr)
    assert (tmp_path / "w.glb").stat().st_size > 0


def test_pyproject_extras_name_the_modules_the_code_asks_for():
    import tomllib

    meta = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    extras = meta["optional-dependencies"]
    dist_of = {"dask": "dask[distributed]", "distributed": "dask[distributed]"}
    for extra, modules in EXTRAS.items():
        names = {r.split(">")[0].split("=")[0].strip() for r in extras[extra]}
        for m in modules:
            assert dist_of.get(m, m) in names, (extra, m)
    core = {r.split(">")[0].strip() for r in meta["dependencies"]}
    assert not core & set(OPTIONAL)
    assert extras["all"] == ["conegrasp[batch,global,view,jit]"]
    assert "conegrasp[all]" in extras["test"] and any(r.startswith("pytest") for r in extras["test"])


@pytest.mark.slow
def test_the_api_reference_builds_without_warnings(tmp_path):
    """``python docs/api.py OUT`` (the [docs] extra): every public module gets a page and pdoc
    warns about nothing (about 30 s)."""
    pytest.importorskip("pdoc")
    p = subprocess.run([sys.executable, str(REPO / "docs" / "api.py"), str(tmp_path / "api")],
                       capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "warning" not in p.stderr
    pages = {str(f.relative_to(tmp_path / "api")) for f in (tmp_path / "api").rglob("*.html")}
    for module in ("conegrasp.html", "conegrasp/oracle.html", "conegrasp/problem2.html",
                   "conegrasp/surfaces/mesh/region.html", "conegrasp/report/view.html",
                   "conegrasp/extras.html", "conegrasp/numerics.html"):
        assert module in pages, module
    text = (tmp_path / "api" / "conegrasp" / "problem2.html").read_text()
    assert "solve_problem2" in text
