"""The package runs wherever it is installed: a read-only copy of the package, a read-only
home, an unwritable numba cache directory, a damaged cache; ``CONEGRASP_JIT=0`` never imports
numba (:func:`conegrasp.numerics.kernel_compiler`).

Each test runs the command line in a subprocess on a copy of the package outside the
repository (what ``pip install .`` puts in site-packages). As root the copy, the home and the
cache directories are made read-only by bind mounts in a private mount namespace (``unshare
-m``: root ignores file modes); as another user by ``chmod``.
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import conegrasp

REPO = Path(__file__).resolve().parents[1]
MESH_GRASP = REPO / "examples" / "mesh_ring.yaml"
IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0


def _can_unshare() -> bool:
    if not IS_ROOT or shutil.which("unshare") is None:
        return False
    probe = subprocess.run(["unshare", "-m", "true"], capture_output=True)
    return probe.returncode == 0


UNSHARE = _can_unshare()
if not UNSHARE and IS_ROOT:  # pragma: no cover - a root without mount namespaces
    pytest.skip("root cannot make directories read-only here (no unshare -m)",
                allow_module_level=True)
if sys.platform == "win32":  # pragma: no cover
    pytest.skip("POSIX file modes", allow_module_level=True)


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """A copy of the package, as an install puts it (no caches in it)."""
    root = tmp_path_factory.mktemp("site")
    shutil.copytree(Path(conegrasp.__file__).parent, root / "conegrasp",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    return root


def run_read_only(cmds: list[list[str]], read_only: list[Path], env: dict, cwd: Path):
    """Run each command (argv lists) with ``read_only`` directories not writable; returns
    [(returncode, stdout, stderr)] per command."""
    for d in read_only:
        d.mkdir(parents=True, exist_ok=True)
    full_env = {k: v for k, v in os.environ.items()
                if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME", "CONEGRASP_JIT", "TMPDIR")}
    full_env.update(env)
    out = []
    if UNSHARE:
        mounts = " && ".join(f"mount --bind {shlex.quote(str(d))} {shlex.quote(str(d))} && "
                             f"mount -o remount,ro,bind {shlex.quote(str(d))}" for d in read_only)
        for cmd in cmds:
            line = shlex.join(cmd)
            script = f"{mounts} && {line}"
            p = subprocess.run(["unshare", "-m", "sh", "-c", script], env=full_env, cwd=cwd,
                               capture_output=True, text=True, timeout=600)
            out.append((p.returncode, p.stdout, p.stderr))
        return out
    modes = {d: d.stat().st_mode for d in read_only}
    try:
        for d in read_only:
            d.chmod(0o555)
        for cmd in cmds:
            p = subprocess.run(cmd, env=full_env, cwd=cwd, capture_output=True, text=True,
                               timeout=600)
            out.append((p.returncode, p.stdout, p.stderr))
    finally:
        for d, m in modes.items():
            d.chmod(m)
    return out


def cli(*args) -> list[str]:
    return [sys.executable, "-m", "conegrasp", *map(str, args)]


def base_env(site: Path, home: Path, **extra) -> dict:
    env = {"PYTHONPATH": str(site), "HOME": str(home)}
    env.update({k: str(v) for k, v in extra.items()})
    return env


def test_writes_nothing_and_imports_no_numba_with_the_kernels_off(site, tmp_path):
    home = tmp_path / "home"
    probe = ("import sys; from conegrasp.cli import main; rc = main(sys.argv[1:]); "
             "assert 'numba' not in sys.modules, 'numba imported'; sys.exit(rc)")
    env = base_env(site, home, CONEGRASP_JIT=0, NUMBA_CACHE_DIR=tmp_path / "nc",
                   XDG_CACHE_HOME=home / ".cache")
    res = run_read_only(
        [[sys.executable, "-c", probe, "check", "wedge", "--json"],
         [sys.executable, "-c", probe, "check", str(MESH_GRASP), "--rho", "1", "--json"]],
        [site, home, tmp_path / "nc"], env, cwd=tmp_path)
    for rc, out, err in res:
        assert rc == 0, err
        assert json.loads(out)["force_closure"] is True
    assert json.loads(res[0][1])["zeta_star"] == pytest.approx(-6.16979e-2, rel=1e-4)


def test_read_only_install_caches_the_kernels_where_it_can_and_survives_a_damaged_cache(
        site, tmp_path):
    """Package, home, NUMBA_CACHE_DIR and XDG_CACHE_HOME read-only: numba has no place
    (`cannot cache function ...: no locator available` before); the kernels are cached in the
    temporary directory, and a damaged cache there is rebuilt with a note."""
    pytest.importorskip("numba")  # the [jit] extra
    home, tmp = tmp_path / "home", tmp_path / "tmp"
    tmp.mkdir()
    env = base_env(site, home, NUMBA_CACHE_DIR=tmp_path / "numba-ro",
                   XDG_CACHE_HOME=tmp_path / "xdg-ro", TMPDIR=tmp)
    ro = [site, home, tmp_path / "numba-ro", tmp_path / "xdg-ro"]
    (rc, out, err), = run_read_only([cli("check", "wedge", "--json")], ro, env, cwd=tmp_path)
    assert rc == 0, err
    first = json.loads(out)
    cached = list(tmp.glob("conegrasp-numba-*/**/*.nbi"))
    assert cached, "no kernel cached in the temporary directory"
    assert not list(site.rglob("*.nbi"))
    # damage every cache file: truncated index and data files
    for f in tmp.glob("conegrasp-numba-*/**/*.nb[ic]"):
        f.write_bytes(f.read_bytes()[:7])
    (rc, out, err), = run_read_only([cli("check", "wedge", "--json")], ro, env, cwd=tmp_path)
    assert rc == 0, err
    assert "unreadable" in err and "discarded and rebuilt" in err
    assert json.loads(out)["zeta_star"] == first["zeta_star"]
    assert json.loads(out)["force_closure"] is True


@pytest.mark.slow
def test_nothing_writable_compiles_without_a_cache(site, tmp_path):
    """Home, package, NUMBA_CACHE_DIR, XDG_CACHE_HOME and the temporary directory read-only:
    the kernels compile per process (a note says so) and both grasps are answered."""
    pytest.importorskip("numba")  # the [jit] extra
    home = tmp_path / "home"
    tmp = tmp_path / "tmp"
    env = base_env(site, home, NUMBA_CACHE_DIR=tmp_path / "nc", XDG_CACHE_HOME=home / ".cache",
                   TMPDIR=tmp)
    ro = [site, home, tmp_path / "nc", tmp, tmp_path]
    if UNSHARE:
        ro += [Path("/tmp"), Path("/var/tmp")]
    res = run_read_only([cli("check", "wedge", "--json"),
                         cli("check", MESH_GRASP, "--rho", "1", "--json")], ro, env, cwd=tmp_path)
    for rc, out, err in res:
        assert rc == 0, err
        assert json.loads(out)["force_closure"] is True
        assert "no writable cache directory" in err
