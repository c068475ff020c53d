"""Cost by region, not by mesh: ``check --rho R`` on one ellipsoid at two resolutions.

The same ellipsoid (semi-axes 40, 30, 20 mm, an icosphere scaled per axis) is
meshed with 1,280 and 81,920 faces; four PCwF contacts (μ = 0.5) sit near the
ends of the x and y axes. Each case writes the mesh (STL) and a grasp file to
a temporary directory and runs the command in-process
(``conegrasp.cli.main(["check", FILE, "--rho", R, "--json"])``, progress to a buffer),
so the time includes reading and validating the mesh, snapping, region
extraction and Algorithm 1 — everything but the Python start-up. Each case is
run ``--repeat`` times and the best time is kept.

Prints the times and the two ratios the issue asks for:
81,920 / 1,280 faces (face normals) and smooth / face normals (81,920 faces).

    python experiments/bench_mesh_scaling.py [--rho 2] [--repeat 2]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import pathlib
import sys
import tempfile
import time

import numpy as np
import trimesh

AXES = (40.0, 30.0, 20.0)
CONTACTS = [([1, 0.15, 0.1], 0.5), ([-1, -0.1, 0.15], 0.5), ([0.1, 1, -0.1], 0.5),
            ([-0.15, -1, -0.1], 0.5)]


def ellipsoid(subdivisions: int) -> trimesh.Trimesh:
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    m.apply_scale(AXES)
    return m


def write_case(root: pathlib.Path, subdivisions: int, normals: str) -> pathlib.Path:
    mesh = ellipsoid(subdivisions)
    stl = root / f"ell{subdivisions}.stl"
    if not stl.exists():
        mesh.export(stl)
    lines = ["units: mm", f"object: {{mesh: {stl.name}, normals: {normals}}}", "contacts:"]
    for d, mu in CONTACTS:
        d = np.asarray(d, float)
        p = d / np.linalg.norm(d / np.array(AXES))     # on the exact ellipsoid
        lines.append(f"  - {{type: PCwF, position: [{p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}], mu: {mu}}}")
    path = root / f"ell{subdivisions}_{normals}.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def run_check(path: pathlib.Path, rho: float) -> tuple[float, dict]:
    from conegrasp.cli import main

    buf, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(err):
        rc = main(["check", str(path), "--rho", str(rho), "--json"])
    dt = time.perf_counter() - t0
    if rc != 0:
        raise SystemExit(f"{path.name}: exit {rc}: {err.getvalue().strip()}")
    return dt, json.loads(buf.getvalue())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rho", type=float, default=2.0)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args(argv)
    times = {}
    with tempfile.TemporaryDirectory() as tmp:
        root = pathlib.Path(tmp)
        for sub in (3, 6):
            for normals in ("faces", "smooth"):
                path = write_case(root, sub, normals)
                best, out = float("inf"), None
                for _ in range(args.repeat):
                    dt, out = run_check(path, args.rho)
                    best = min(best, dt)
                F = 20 * 4 ** sub
                times[(F, normals)] = best
                print(f"{F:>6} faces  normals={normals:<6}  check --rho {args.rho:g}: {best:7.2f} s"
                      f"   zeta* = {out['zeta_star']:+.5e}  verdict = {out['verdict']}", flush=True)
    r_size = times[(81920, "faces")] / times[(1280, "faces")]
    r_smooth = times[(81920, "smooth")] / times[(81920, "faces")]
    print(f"ratio 81,920 / 1,280 faces (face normals): {r_size:.2f}  (target <= 2.5)")
    print(f"ratio smooth / face normals (81,920 faces): {r_smooth:.2f}  (target <= 2.5)")
    print(f"ratio 81,920 / 1,280 faces (smooth normals): "
          f"{times[(81920, 'smooth')] / times[(1280, 'smooth')]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
