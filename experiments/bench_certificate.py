"""Benchmark of the proof over whole regions (issue: a proof behind every rho^S).

Faceted objects built with trimesh (cylinders of 12-40 sections, cones, a chamfered box, a
rounded box, a noisy "scanned" sphere), antipodal two-pad SFCe grasps (mu = 0.5, pad 8 mm) on
random chords through the object's middle; for each force-closure grasp: the local rho^S
(Algorithm 2, secant), then the proof (conegrasp.problem2.certify_result). Printed: the share
of force-closure grasps with a proven lower end > 0, the bracket ratio upper/lower (median,
90th percentile, where the upper end is finite), the proof's cost over the search's per grasp,
and how many grasps had a local rho^S above a witness the branching found. Plane grasps of many
contacts are in experiments/bench_plane_proof.py.

    PYTHONPATH=. python experiments/bench_certificate.py [--n 6] [--time 5] [--match-search]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import trimesh

import conegrasp as cg
from conegrasp.plan_candidates import antipodal_pair
from conegrasp.problem2 import certify_result
from conegrasp.surfaces import MeshSurface


def objects(rng):
    out = {}
    for s in (12, 24, 40):
        out[f"cylinder{s}"] = trimesh.creation.cylinder(radius=20, height=80, sections=s)
    out["cone24"] = trimesh.creation.cone(radius=20, height=80, sections=24)
    out["cone16"] = trimesh.creation.cone(radius=25, height=60, sections=16)
    box = trimesh.creation.box(extents=(40, 50, 70))
    cut = []
    for v in box.vertices:               # chamfer: cut every corner by 6 mm along each edge
        for k in range(3):
            w = v.copy(); w[k] -= np.sign(v[k]) * 6.0; cut.append(w)
    out["chamfered_box"] = trimesh.convex.convex_hull(np.array(cut))
    out["rounded_box"] = trimesh.creation.capsule(height=50, radius=18, count=[16, 16])
    s = trimesh.creation.icosphere(subdivisions=3, radius=30)
    s.vertices += rng.normal(scale=0.4, size=s.vertices.shape)
    out["scanned_sphere"] = trimesh.convex.convex_hull(s.vertices)
    return out


def chords(mesh, n, rng, mu=0.5):
    """n antipodal pad pairs (:func:`conegrasp.plan_candidates.antipodal_pair`, Dex-Net's
    antipodal sampler: a direction inside the first pad's cone, kept when inside the second's)."""
    out = []
    for _ in range(n):
        pair = antipodal_pair(mesh, rng, mu, tries=200)
        if pair is None:
            break
        out.append([pair[0], pair[1]])
    return out


def pinch(mesh, p1, p2, mu=0.5, pad=8.0):
    S = MeshSurface(mesh)
    cs = []
    for i, p in enumerate((p1, p2)):
        pt, nrm, _ = S.closest(np.asarray(p, float))
        cs.append(cg.Contact("SFCe", pt, nrm, mu=mu, mu_s=2 / 3 * mu * pad, name=f"C{i + 1}"))
    return cg.UncertainGrasp(cg.Grasp(tuple(cs)), (S, S))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=6, help="grasps per object")
    ap.add_argument("--time", type=float, default=5.0, help="seconds per proof")
    ap.add_argument("--match-search", action="store_true",
                    help="give each proof the time its search took (at least --floor s, at "
                         "most --time s): a proof never costs more than the search")
    ap.add_argument("--floor", type=float, default=0.5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    rows = []
    for name, mesh in objects(rng).items():
        for p1, p2 in chords(mesh, args.n, rng):
            try:
                prob = pinch(mesh, p1, p2)
                ru = min(prob.rho_upper_regular(), 0.15 * float(np.linalg.norm(mesh.extents)))
                t = time.perf_counter()
                tol = cg.solve_problem2(prob, rho_upper=ru, eps_rho=0.01 * ru, root="secant")
                t_search = time.perf_counter() - t
            except cg.InputError as exc:          # a chord onto a sharp edge: no region
                print(f"{name}: skipped ({exc})")
                continue
            if tol.rho_s <= 0:
                continue
            rho_local, up0 = tol.rho_s, tol.rho_s_upper_certified
            t = time.perf_counter()
            limit = min(args.time, max(args.floor, t_search)) if args.match_search \
                else args.time
            certify_result(tol, prob, time_limit=limit)
            t_cert = time.perf_counter() - t
            c = tol.certificate
            lowered = c.witness is not None and c.witness.displacement < rho_local
            rows.append(dict(obj=name, lo=tol.rho_s_lower_certified or 0.0,
                             up=tol.rho_s_upper_certified, local=rho_local, up0=up0,
                             t_search=t_search, t_cert=t_cert, lowered=lowered,
                             status=c.status, after=tol.rho_s))
            r = rows[-1]
            print(f"{name:15s} rho_s {rho_local:8.4f}  proven {r['lo']:8.4f}  upper "
                  f"{r['up']:8.4f}  search {t_search:6.2f} s  proof {t_cert:6.2f} s  {c.status}"
                  + ("  (rho_s lowered to a branching witness)" if lowered else ""), flush=True)
    lo = np.array([r["lo"] for r in rows])
    up = np.array([r["up"] for r in rows])
    fin = np.isfinite(up) & (lo > 0)
    ratio = up[fin] / lo[fin]
    cost = np.array([r["t_cert"] / r["t_search"] for r in rows])
    print(f"\n{len(rows)} force-closure grasps on {len({r['obj'] for r in rows})} objects")
    print(f"proven lower end > 0: {np.mean(lo > 0) * 100:.1f} %")
    if len(ratio):
        print(f"upper/lower: median {np.median(ratio):.4f}, 90th percentile "
              f"{np.percentile(ratio, 90):.4f} (over {len(ratio)} grasps with a finite upper end)")
    print(f"proof time / search time: median {np.median(cost):.3f}, 90th percentile "
          f"{np.percentile(cost, 90):.3f}")
    print(f"grasps whose local rho_s was above a witness the branching found: "
          f"{sum(r['lowered'] for r in rows)} (reported rho_s after the proof above its witness: "
          f"{sum(r['after'] > r['up'] + 1e-12 for r in rows)}; above the proven end's bracket: "
          f"{sum(r['after'] < r['lo'] - 1e-12 for r in rows)})")


if __name__ == "__main__":
    main()
