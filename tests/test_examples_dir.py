"""The grasp files in examples/: each loads, and runs as its comments and the README say."""

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conegrasp.cli import main
from conegrasp.io import load_spec

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
FILES = sorted(EXAMPLES.glob("*.yaml"))


def _commands(path: Path):
    """The `conegrasp ...` lines in a file's comments."""
    return [line.split("#", 1)[1].strip() for line in path.read_text().splitlines()
            if re.match(r"\s*#\s+conegrasp ", line)]


def test_examples_present():
    names = {f.stem for f in FILES}
    assert {"box_planes", "cylinder", "torus", "mesh_ring"} <= names
    assert (EXAMPLES / "make_mesh.py").exists()
    assert all(_commands(f) for f in FILES)


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_example_loads_and_is_force_closure_at_rho0(path, capsys):
    problem = load_spec(str(path))
    assert problem.m >= 3 and all(s is not None for s in problem.surfaces)
    assert main(["check", str(path), "--json", "--exit-code", "--starts", "1"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["force_closure"] is True and d["oracle"]["verified"] is True


def test_make_mesh_writes_the_committed_ring(tmp_path):
    import trimesh

    out = tmp_path / "ring.stl"
    p = subprocess.run([sys.executable, str(EXAMPLES / "make_mesh.py"), "--out", str(out)],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    new, old = trimesh.load(out), trimesh.load(EXAMPLES / "ring.stl")
    assert len(new.faces) == len(old.faces) == 1024
    assert np.allclose(np.sort(new.vertices, axis=0), np.sort(old.vertices, axis=0), atol=1e-4)


@pytest.mark.slow
@pytest.mark.parametrize("cmd", [c for f in FILES for c in _commands(f)])
def test_example_commands_as_written(cmd, tmp_path):
    """Every command in the examples' comments runs from the repository root (exit 0)."""
    args = shlex.split(cmd)[1:]
    args = [str(tmp_path / Path(a).name) if a.endswith((".png", ".glb")) else a for a in args]
    p = subprocess.run([sys.executable, "-m", "conegrasp", *args], capture_output=True, text=True,
                       timeout=1200, cwd=ROOT)
    assert p.returncode == 0, p.stderr


@pytest.mark.slow
def test_docs_build_a_grasp_in_code(tmp_path, monkeypatch, capsys):
    """docs/python.md's "Building a grasp in code" block runs as printed."""
    text = (ROOT / "docs" / "python.md").read_text()
    block = text.split("## Building a grasp in code", 1)[1].split("```python", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(tmp_path)
    exec(compile(block, "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert out.startswith("Problem1Result(force-closure") and "force-closure up to rho^U" in out
    assert (tmp_path / "cube.png").stat().st_size > 5000
