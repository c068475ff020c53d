"""Plane grasps: the proof's lower end against the smallest verified witness, beside --method global.

For the wedge (seven contacts of three models), the README's four-finger box grasp (rho^S =
sqrt(125)), a variant whose pairs can merge into two antipodal points (a plateau, zeta* = 0,
from rho = 9.93 on), and random force-closure 3-6-contact plane grasps (tests/_randgrasps.py):
the local rho^S (Algorithm 2, secant), then the proof (conegrasp.problem2.certify_result, the
twist branching of conegrasp/proof/twist.py). Printed per grasp: the proven radius as a share
of the smallest verified witness radius (rho_s_upper_certified after the proof) and the time
to prove it; with --global-time > 0, at 98 % of that witness radius, the time of the proof
over the regions beside the time SCIP's --method global (Problem 1) takes to prove the same.

    python experiments/bench_plane_proof.py [--n 5] [--time 20] [--global-time 60]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import time

import numpy as np

import conegrasp as cg
from conegrasp.oracle import Oracle
from conegrasp.problem2 import certify_result
from conegrasp.proof import certify_regions
from conegrasp.data.examples import four_finger_problem as four_finger

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from _randgrasps import random_plane_problem  # noqa: E402


def problems(n, seed):
    yield cg.example("wedge"), 4.0
    yield four_finger(), 20.0
    # the pairs 19.86 apart merge at rho = 9.93 into two antipodal points (zeta* = 0 on)
    yield four_finger(((-30, 9.93, 0), (-30, -9.93, 0), (30, 9.93, 0), (30, -9.93, 0)), 0.4,
                      "four-finger merging"), 20.0
    rng = np.random.default_rng(seed)
    k = 0
    while k < n:
        p = random_plane_problem(rng)
        if Oracle(value=False).test(p.grasp).force_closure is not True:
            continue
        k += 1
        p = dataclasses.replace(p, name=f"random {len(p.grasp.contacts)}-contact #{k}")
        yield p, 0.5 * p.grasp.scale()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=5, help="random plane grasps")
    ap.add_argument("--time", type=float, default=20.0, help="seconds per proof")
    ap.add_argument("--global-time", type=float, default=120.0,
                    help="time limit of --method global (and of the proof) at 0.98 x the "
                         "witness radius (0: skip)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    rows = []
    for prob, ru in problems(args.n, args.seed):
        t = time.perf_counter()
        tol = cg.solve_problem2(prob, rho_upper=ru, eps_rho=1e-3 * ru, root="secant")
        ts = time.perf_counter() - t
        local = tol.rho_s
        t = time.perf_counter()
        certify_result(tol, prob, time_limit=args.time)
        tc = time.perf_counter() - t
        lo = tol.rho_s_lower_certified or 0.0
        up = tol.rho_s_upper_certified
        # a plateau the proof met (zeta* = 0 there: unsafe) bounds rho^S as a witness does
        cap = min(up, tol.certificate.plateau)
        share = lo / cap if math.isfinite(cap) and cap > 0 else float("nan")
        row = dict(name=prob.name, local=local, lo=lo, up=up, share=share, t_search=ts,
                   t_proof=tc, status=tol.certificate.status, g_lo=None, g_t=None)
        print(f"{prob.name:24s} rho_s {local:9.5f}  proven {lo:9.5f}  witness {up:9.5f}"
              + (f"  plateau {cap:9.5f}" if cap < up else "") +
              f"  ({100 * share:5.1f} %)  search {ts:5.1f} s  proof {tc:5.1f} s  "
              f"[{tol.certificate.status}]", flush=True)
        if args.global_time > 0 and math.isfinite(cap):
            # the same question at one radius, 98 % of the smallest verified witness (or
            # plateau): the proof over the regions against SCIP's --method global (Problem 1)
            r98 = 0.98 * cap
            t = time.perf_counter()
            pr = certify_regions(prob, r98, time_limit=args.global_time)
            t_proof98 = time.perf_counter() - t
            t = time.perf_counter()
            g = cg.solve_problem1(prob, 1.0, r98, method="global", time_limit=args.global_time)
            t_glob98 = time.perf_counter() - t
            g_ok = g.force_closure is True and bool(getattr(g, "certified", False))
            row.update(t_proof98=t_proof98 if pr.proven else None,
                       t_glob98=t_glob98 if g_ok else None)
            print(f"{'':24s} at 0.98 x witness = {r98:.5f}: proof {pr.status} in "
                  f"{t_proof98:5.1f} s; --method global "
                  f"{'proven' if g_ok else 'not proven'} in {t_glob98:5.1f} s", flush=True)
        rows.append(row)
    ok = [r for r in rows if np.isfinite(r["share"])]
    within = sum(r["share"] >= 0.98 for r in ok)
    print(f"\n{len(rows)} plane grasps; proven within 2 % of the smallest verified witness "
          "(or plateau): "
          f"{within} of {len(ok)} with a finite witness; median share "
          f"{100 * np.median([r['share'] for r in ok]):.2f} %")
    if args.global_time > 0:
        both = [r for r in rows if r.get("t_proof98") is not None]
        print("at 0.98 x witness, proof time / --method global time (global not proven within "
              f"{args.global_time:g} s counts as {args.global_time:g} s): " + ", ".join(
                  f"{r['name']}: {r['t_proof98'] / (r['t_glob98'] or args.global_time):.3f}"
                  + ("" if r["t_glob98"] else " (global not proven)") for r in both))


if __name__ == "__main__":
    main()
