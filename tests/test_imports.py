"""Start-up cost: what `import conegrasp`, `conegrasp --help` and `check` on planes load."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROBE = """
import sys
{body}
print(" ".join(m for m in ("trimesh", "scipy", "scipy.sparse", "scipy.optimize", "clarabel",
                           "cvxpy", "matplotlib", "pyscipopt") if m in sys.modules))
"""


def _loaded(body: str) -> set:
    p = subprocess.run([sys.executable, "-c", PROBE.format(body=body)], capture_output=True,
                       text=True, timeout=300, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    return set(p.stdout.split())


def test_import_conegrasp_loads_no_solver():
    assert _loaded("import conegrasp") == set()


def test_help_loads_neither_trimesh_nor_scipy():
    body = ("import contextlib, io\nfrom conegrasp.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    assert main(['--help']) == 0\n    assert main(['check', '--help']) == 0")
    assert _loaded(body) == set()


def test_check_on_planes_does_not_load_trimesh():
    body = ("import contextlib, io\nfrom conegrasp.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    assert main(['check', 'wedge', '--starts', '1']) == 0")
    mods = _loaded(body)
    assert "trimesh" not in mods and "matplotlib" not in mods and "cvxpy" not in mods
    assert "clarabel" in mods  # the oracle ran


def test_lazy_names_resolve():
    import conegrasp

    for name in conegrasp.__all__:
        assert getattr(conegrasp, name) is not None
    assert set(conegrasp.__all__) <= set(dir(conegrasp))


def test_fixed_contact_oracle_loads_no_scipy_sparse():
    # Clarabel reads matrices through the CSC attributes alone, so the oracle
    # hands it conegrasp's own CSC holder; scipy.sparse arrives only with
    # scipy.optimize (the region search's SLSQP), never for a fixed-contact test
    body = ("from conegrasp.data.examples import wedge_problem\nfrom conegrasp.oracle import Oracle\n"
            "r = Oracle().test(wedge_problem().grasp)\n"
            "assert r.force_closure is True, r.status\n")
    mods = _loaded(body)
    assert "clarabel" in mods
    assert not mods & {"scipy.sparse", "scipy.optimize", "trimesh", "cvxpy"}, mods
