"""Cost by region, not by mesh: ``check --rho R`` on one ellipsoid at two resolutions.

The same ellipsoid (semi-axes 40, 30, 20 mm, an icosphere scaled per axis) is
meshed with 1,280 and 81,920 faces; four PCwF contacts (μ = 0.5) sit near the
ends of the x and y axes. Each case writes the mesh (STL) and a grasp file to
a temporary directory and runs the command in-process
(``conegrasp.cli.main(["check", FILE, "--rho", R, "--json"])``, progress to a buffer),
so the time includes reading and validating the mesh, snapping, region
extraction and Algorithm 1 — everything but the Python start-up. The four
cases take turns in each of ``--repeat`` rounds and the best wall-clock and
CPU times of each are kept (CPU time, the process's own, is the steadier
measure on a shared machine: time other tenants take is not counted).

Prints the times and the two ratios the issue asks for:
81,920 / 1,280 faces (face normals) and smooth / face normals (81,920 faces).
The ellipsoid is star-shaped, so its self-intersection test on load is the
O(faces) star certificate; the last line times that beside the face-pair search
a mesh of the same size that is not star-shaped gets instead.

    python experiments/bench_mesh_scaling.py [--rho 2] [--repeat 5]

(Five rounds: on this shared machine best-of-2 ratios scatter from 1.9 to 3.4.)
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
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


def run_check(path: pathlib.Path, rho: float):
    """(wall seconds, CPU seconds of this process, JSON answer) of one in-process ``check``."""
    from conegrasp.cli import main

    buf, err = io.StringIO(), io.StringIO()
    t0, c0 = time.perf_counter(), time.process_time()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(err):
        rc = main(["check", str(path), "--rho", str(rho), "--json"])
    dt, dc = time.perf_counter() - t0, time.process_time() - c0
    if rc != 0:
        raise SystemExit(f"{path.name}: exit {rc}: {err.getvalue().strip()}")
    return dt, dc, json.loads(buf.getvalue())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rho", type=float, default=2.0)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    cases = [(sub, normals) for sub in (3, 6) for normals in ("faces", "smooth")]
    wall, cpu, answer = {}, {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        root = pathlib.Path(tmp)
        paths = {c: write_case(root, *c) for c in cases}
        # the cases take turns in every round, so that a slow spell of a shared machine
        # falls on all of them; the best of the rounds is kept, wall-clock and CPU
        for _ in range(args.repeat):
            for c in cases:
                dt, dc, answer[c] = run_check(paths[c], args.rho)
                wall[c], cpu[c] = min(wall.get(c, math.inf), dt), min(cpu.get(c, math.inf), dc)
        load_line, fine = load_note(root, args.repeat)     # the meshes the cases just read
        star_line = self_intersection_note(fine.mesh, args.repeat)
    for sub, normals in cases:
        out = answer[(sub, normals)]
        print(f"{20 * 4 ** sub:>6} faces  normals={normals:<6}  check --rho {args.rho:g}: "
              f"{wall[(sub, normals)]:7.2f} s wall, {cpu[(sub, normals)]:7.2f} s CPU"
              f"   zeta* = {out['zeta_star']:+.5e}  verdict = {out['verdict']}", flush=True)
    for name, t in (("wall-clock", wall), ("CPU", cpu)):
        print(f"{name}: ratio 81,920 / 1,280 faces (face normals): "
              f"{t[(6, 'faces')] / t[(3, 'faces')]:.2f}  (target <= 2.5); ratio smooth / face "
              f"normals (81,920 faces): {t[(6, 'smooth')] / t[(6, 'faces')]:.2f}  (target <= 2.5); "
              f"81,920 / 1,280 with smooth normals: {t[(6, 'smooth')] / t[(3, 'smooth')]:.2f}")
    print(star_line)
    print(load_line)
    return 0


def load_note(root: pathlib.Path, repeat: int):
    """The whole-mesh part of each check: reading, repairing and validating the cases'
    meshes in ``root`` and building their surfaces (``load_mesh_object``), best CPU time
    of ``repeat``. Returns the line to print and the 81,920-face surface."""
    from conegrasp.surfaces.mesh import load_mesh_object

    out = []
    for sub in (3, 6):
        best = math.inf
        for _ in range(max(repeat, 1)):
            c0 = time.process_time()
            surf = load_mesh_object({"mesh": str(root / f"ell{sub}.stl")})
            best = min(best, time.process_time() - c0)
        out.append(f"{20 * 4 ** sub:,} faces {best:.3f} s")
    return "mesh load alone (CPU, in the times above): " + ", ".join(out), surf


def self_intersection_note(mesh, repeat: int) -> str:
    """What the star-shaped shortcut of the self-intersection test saves on ``mesh``, and
    what a mesh of the same size that is not star-shaped pays instead (the face-pair
    search). Returns the line to print."""
    from conegrasp.surfaces.mesh import self_intersections, star_certificate

    t_star = t_pairs = math.inf
    for _ in range(max(repeat, 1)):
        t0 = time.process_time()
        held = star_certificate(mesh.triangles)
        t1 = time.process_time()
        found = len(self_intersections(mesh, star=False))
        t2 = time.process_time()
        t_star, t_pairs = min(t_star, t1 - t0), min(t_pairs, t2 - t1)
    return (f"self-intersection test at {len(mesh.faces):,} faces (CPU): star certificate "
            f"{t_star:.3f} s ({'holds' if held else 'fails'}); the face-pair search a mesh "
            f"that is not star-shaped gets {t_pairs:.3f} s ({found} crossings)")


if __name__ == "__main__":
    sys.exit(main())
