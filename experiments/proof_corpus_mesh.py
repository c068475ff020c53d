"""Random grasps of three or four contacts on faceted meshes: is a proven radius ever refuted?

Five objects built with trimesh (cylinders of 12 and 32 sections, a 24-section cone, a box, an
icosphere), up to ``--per-object`` force-closure grasps each of 3-4 contacts at random surface
points (PCwF, SFCe and SFCl mixed, mu = 0.6): Algorithm 2 (secant), the proof
(``certify_result``, ``--time`` seconds: face groups as 3-D polygons in the twist branching),
then ``--samples`` random placements of the regions at the proven radius through the certified
oracle. A grasp is BAD when a placement there is verified not force-closure, or when the bracket
is out of order (proven end above the witness, or ``rho_s`` above the witness).

    python experiments/proof_corpus_mesh.py [--seed 0] [--per-object 4] [--time 5]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
import trimesh

import conegrasp as cg
from conegrasp.oracle import Oracle
from conegrasp.problem2 import certify_result
from conegrasp.surfaces import MeshSurface

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from _randgrasps import refuted_by_sampling  # noqa: E402


def objects():
    return {"cyl12": trimesh.creation.cylinder(radius=20, height=60, sections=12),
            "cyl32": trimesh.creation.cylinder(radius=20, height=60, sections=32),
            "cone24": trimesh.creation.cone(radius=30, height=60, sections=24),
            "box": trimesh.creation.box(extents=(40, 50, 60)),
            "sphere3": trimesh.creation.icosphere(subdivisions=3, radius=30)}


def random_grasp(mesh, S, rng):
    k = int(rng.integers(3, 5))
    types = rng.choice(["PCwF", "SFCe", "SFCl"], size=k)
    cs = []
    for i, (p, ty) in enumerate(zip(mesh.sample(k), types)):
        q, n, _ = S.closest(p)
        cs.append(cg.Contact(str(ty), q, n, mu=0.6, mu_s=0.0 if ty == "PCwF" else 2.0,
                             name=f"C{i + 1}"))
    return cg.UncertainGrasp(cg.Grasp(tuple(cs)), tuple([S] * k))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--per-object", type=int, default=4)
    ap.add_argument("--time", type=float, default=5.0, help="seconds per proof")
    ap.add_argument("--samples", type=int, default=200)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    bad = n = 0
    for name, mesh in objects().items():
        S = MeshSurface(mesh)
        done = tries = 0
        while done < args.per_object and tries < 40:
            tries += 1
            prob = random_grasp(mesh, S, rng)
            if Oracle(value=False).test(prob.grasp).force_closure is not True:
                continue
            ru = min(6.0, prob.rho_upper_regular())
            t = time.perf_counter()
            tol = cg.solve_problem2(prob, rho_upper=ru, eps_rho=0.02 * ru, root="secant")
            certify_result(tol, prob, time_limit=args.time)
            lo, up = tol.rho_s_lower_certified, tol.rho_s_upper_certified
            ok = lo is not None and lo <= up + 1e-12 and tol.rho_s <= up + 1e-12
            if ok and lo > 0:
                ok = not refuted_by_sampling(prob, lo, args.samples, rng)
            done += 1
            n += 1
            bad += not ok
            print(f"{name:8s} {len(prob.grasp.contacts)} contacts  rho_s {tol.rho_s:8.4f}  "
                  f"proven {lo if lo is None else round(lo, 4)}  witness {up:8.4f}  "
                  f"{'OK' if ok else 'BAD'}  {time.perf_counter() - t:5.1f} s", flush=True)
    print(f"{n} grasps, {bad} bad")
    return bad


if __name__ == "__main__":
    raise SystemExit(main())
