"""Hostile mesh files in grasp files: one line naming object.mesh, exit 2, for each."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

SPEC = "object: {{mesh: {m}}}\ncontacts:\n  - {{type: SFCe, position: [0, 0, 0], mu: 0.5, mu_s: 1}}\n"


def _check(tmp_path, mesh_name):
    (tmp_path / "g.yaml").write_text(SPEC.format(m=mesh_name))
    out = subprocess.run([sys.executable, "-m", "conegrasp", "check", str(tmp_path / "g.yaml")],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path)
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    return out.returncode, lines


def test_nan_vertex_obj_named_not_called_open(tmp_path):
    (tmp_path / "m.obj").write_text("v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 0 1\n"
                                    "f 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
    rc, lines = _check(tmp_path, "m.obj")
    assert rc == 2 and len(lines) == 1
    assert "object.mesh" in lines[0] and "non-finite" in lines[0] and "closed" not in lines[0]


def test_nan_vertex_stl(tmp_path):
    (tmp_path / "m.stl").write_text("solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n"
                                    "vertex 1 0 nan\nvertex 0 1 0\nendloop\nendfacet\nendsolid x\n")
    rc, lines = _check(tmp_path, "m.stl")
    assert rc == 2 and len(lines) == 1 and "non-finite" in lines[0]


def test_directory_and_fifo_as_mesh(tmp_path):
    (tmp_path / "d.stl").mkdir()
    rc, lines = _check(tmp_path, "d.stl")
    assert rc == 2 and len(lines) == 1 and "is a directory" in lines[0]
    if not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs here")
    os.mkfifo(tmp_path / "f.stl")
    rc, lines = _check(tmp_path, "f.stl")
    assert rc == 2 and len(lines) == 1 and "not a regular file" in lines[0]


def test_garbage_bytes_as_stl(tmp_path):
    (tmp_path / "g.stl").write_bytes(os.urandom(3000))
    rc, lines = _check(tmp_path, "g.stl")
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("conegrasp: error: object.mesh")


def test_native_stdout_of_a_computation_goes_to_stderr():
    # text written to file descriptor 1 while a command computes (as native solver code does)
    # reaches stderr, so that --json output parses
    code = ("import os, sys\n"
            "import conegrasp.cli as cli\n"
            "orig = cli.cmd_check\n"
            "def noisy(args, spec):\n"
            "    os.write(1, b'Pardiso: not positive definite\\n')\n"
            "    return orig(args, spec)\n"
            "cli.cmd_check = noisy\n"
            "sys.exit(cli.main(['check', 'wedge', '--json']))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    import json
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["force_closure"] is True
    assert "Pardiso" in out.stderr
