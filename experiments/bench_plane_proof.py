"""Plane grasps: the proof's lower end against the smallest verified witness, beside --method global.

For the wedge (seven contacts of three models), the README's four-finger box grasp (rho^S =
sqrt(125)), a variant whose pairs can merge into two antipodal points (a plateau, zeta* = 0,
from rho = 9.93 on), and random force-closure 3-6-contact plane grasps (tests/_randgrasps.py):
the local rho^S (Algorithm 2, secant), then the proof (conegrasp.problem2.certify_result, the
twist branching of conegrasp/proof/twist.py) and, with --global-time > 0, the SCIP-based
--method global on the same grasp. Printed per grasp: the proven radius as a share of the
smallest verified witness radius (rho_s_upper_certified after the proof), the time to prove
it, and the global method's proven radius and time.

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
    ap.add_argument("--global-time", type=float, default=60.0,
                    help="time limit of --method global per grasp (0: skip)")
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
        share = lo / up if math.isfinite(up) and up > 0 else float("nan")
        row = dict(name=prob.name, local=local, lo=lo, up=up, share=share, t_search=ts,
                   t_proof=tc, status=tol.certificate.status, g_lo=None, g_t=None)
        print(f"{prob.name:24s} rho_s {local:9.5f}  proven {lo:9.5f}  witness {up:9.5f}  "
              f"({100 * share:5.1f} %)  search {ts:5.1f} s  proof {tc:5.1f} s  "
              f"[{tol.certificate.status}]", flush=True)
        if args.global_time > 0:
            from conegrasp.problem2 import solve_problem2_global
            t = time.perf_counter()
            gl = solve_problem2_global(prob, 1.0, ru, 1e-3, total_time_limit=args.global_time)
            tg = time.perf_counter() - t
            glo = gl.rho_s_lower if math.isfinite(gl.rho_s_lower) else 0.0
            row.update(g_lo=glo, g_t=tg)
            print(f"{'':24s} --method global: proven {glo:9.5f} ({100 * glo / up:5.1f} % of the "
                  f"witness) in {tg:5.1f} s{' (time limit)' if gl.time_limit_hit else ''}",
                  flush=True)
        rows.append(row)
    ok = [r for r in rows if np.isfinite(r["share"])]
    within = sum(r["share"] >= 0.98 for r in ok)
    print(f"\n{len(rows)} plane grasps; proven within 2 % of the smallest verified witness: "
          f"{within} of {len(ok)} with a finite witness; median share "
          f"{100 * np.median([r['share'] for r in ok]):.2f} %")
    if args.global_time > 0:
        faster = [r for r in rows if r["g_lo"] is not None and r["g_t"] > 0]
        print("proof time / global time: " + ", ".join(
            f"{r['name']}: {r['t_proof'] / r['g_t']:.2f}" for r in faster))


if __name__ == "__main__":
    main()
