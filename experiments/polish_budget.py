"""The decoupled method's NLP polish: how many SLSQP iterations does it need, scaled or not?

Algorithm 1's default (``method="decoupled"``) ends with a polish of its best
point by the epigraph NLP (:func:`conegrasp.problem1.local.nlp_local`). This
runs Problem 1 on a corpus: the wedge (planes, mm), the pipe (cylinder and
torus, mm), random plane grasps (tests' ``random_plane_problem``) and
two-finger soft-contact grasps on a 2,048-face capsule mesh in metres (the
batch benchmark's object and poses), and for every polish call re-runs it with

* SLSQP budgets of 300, 60 and 30 iterations (scaled variables), and
* the unscaled form (``scaled=False``, 300 iterations: the form before the
  scaling of :func:`conegrasp.problem1.local.nlp_scales`),

printing the gain over the block ascent's point (relative to the grasp's
size) and the time of each. The library's budgets
(:data:`conegrasp.surfaces.mesh.region.MESH_POLISH_ITERATIONS`, smooth normals, and
``MESH_POLISH_ITERATIONS_FACES``, face normals: the ``polish_iterations`` of mesh regions;
other regions keep 300) were chosen from this table.

Usage: python experiments/polish_budget.py [--mesh-grasps 5] [--random 12]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))            # this checkout's conegrasp
sys.path.insert(0, str(ROOT / "tests"))  # random_plane_problem
sys.path.insert(0, str(ROOT / "experiments"))


def mesh_cases(n: int):
    import bench_batch

    import conegrasp as cg
    from conegrasp.batch import load_object, read_results
    from conegrasp.cones.models import Contact
    from conegrasp.grasp import Grasp
    from conegrasp.gripper import torsional_friction
    from conegrasp.uncertain import UncertainGrasp

    folder = Path(tempfile.mkdtemp(prefix="cg-polish-"))
    h5 = bench_batch.write_dataset(folder, 60)
    cg.batch(h5, folder / "s.parquet", workers=0, scores="zeta0", progress=False)
    rows = [x for x in read_results(folder / "s.parquet").to_pylist() if x["force_closure"]][:n]
    obj = load_object(folder / "capsule.obj")
    out = []
    for j, x in enumerate(rows):
        P, N = np.array(x["contact_positions"]), np.array(x["contact_normals"])
        cs = tuple(Contact("SFCe", P[i], N[i], 0.5, torsional_friction(0.5, 0.008)) for i in range(2))
        prob = UncertainGrasp(Grasp(cs), (obj.surface, obj.surface), units="m")
        out += [(f"capsule{j}", prob, r) for r in (1e-3, 3e-3)]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mesh-grasps", type=int, default=5)
    ap.add_argument("--random", type=int, default=12)
    args = ap.parse_args(argv)
    from _randgrasps import random_plane_problem

    import conegrasp.problem1.local as local
    from conegrasp.data.examples import pipe_problem, wedge_problem
    from conegrasp.problem1 import solve_problem1

    nlp = local.nlp_local
    variants = (("scaled 300", dict(maxiter=300)), ("scaled 60", dict(maxiter=60)),
                ("scaled 30", dict(maxiter=30)), ("unscaled 300", dict(maxiter=300, scaled=False)))
    rec = []

    def spy(ev, u0, ps0, **kw):
        z_in = float(np.min(ev.zetas(local.unit(u0), [np.asarray(p, float) for p in ps0])))
        row = {}
        for name, opts in variants:
            t = time.perf_counter()
            z = nlp(ev, u0, ps0, **opts)[2]
            row[name] = (max(z, z_in) - z_in, time.perf_counter() - t)
        rec.append((row, ev.grasp.scale()))
        return nlp(ev, u0, ps0, **kw)

    local.nlp_local = spy
    cases = [("wedge", wedge_problem(), r) for r in (1.0, 2.0, 4.0)]
    cases += [("pipe", pipe_problem(), r) for r in (1.0, 3.0)]
    rng = np.random.default_rng(5)
    for j in range(args.random):
        cases.append((f"random{j}", random_plane_problem(rng), float(rng.uniform(0.2, 3.0))))
    cases += mesh_cases(args.mesh_grasps)
    print("gain of the polish over the block ascent's point / grasp size, and its time (s)")
    print(f"{'case':10s} {'rho':>8s}  " + "  ".join(f"{n:>22s}" for n, _ in variants))
    totals = {n: 0.0 for n, _ in variants}
    worst = {n: 0.0 for n, _ in variants}
    for name, prob, rho in cases:
        rec.clear()
        solve_problem1(prob, 1.0, rho)
        for row, L in rec:
            ref = row["scaled 300"][0] / L
            cells = []
            for n, _ in variants:
                g, t = row[n]
                totals[n] += t
                worst[n] = max(worst[n], ref - g / L)
                cells.append(f"{g / L:9.1e} {t:6.2f}s")
            print(f"{name:10s} {rho:8.3g}  " + "  ".join(f"{c:>22s}" for c in cells), flush=True)
    print("total polish time: " + ", ".join(f"{n} {totals[n]:.2f} s" for n, _ in variants))
    print("largest gain lost against scaled 300 (/ size): "
          + ", ".join(f"{n} {worst[n]:.1e}" for n, _ in variants))


if __name__ == "__main__":
    main()
