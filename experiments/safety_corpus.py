"""Safety of the local answers on a random corpus of plane grasps (issue: never overstate safety).

For each random grasp (3-6 contacts of mixed types sliding in the planes through
their planned points, force-closure at rho = 0) this runs Problem 1 (``check``,
the default method) on a grid of radii and Algorithm 2 (``tolerance``), and counts

* **false force-closure**: ``check --rho b`` answers force-closure although
  ``check --rho a`` certified not-force-closure at some a < b (the regions are
  nested, so the witness at a is a placement at b);
* **rho^S above a witness**: ``tolerance``'s rho^S exceeds the smallest grid
  radius at which ``check`` certified not-force-closure;
* **rho^S above its own witness**: rho^S exceeds ``rho_s_upper_certified``.

Run:  python experiments/safety_corpus.py [--n 200] [--seed 0] [--out experiments/out/safety.json]
(to measure another checkout, put it first on PYTHONPATH). Prints a table and writes JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

import conegrasp as cg
from conegrasp.jsonable import jsonable

GRID = (0.05, 0.15, 0.35)   # radii as fractions of the grasp's size L

# the corpus generator is the tests' own (3-6 contacts sliding in their tangent planes)
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from _randgrasps import random_plane_problem as random_plane_grasp  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="force-closure grasps to test")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None, help="JSON file for the per-grasp records")
    ap.add_argument("--tolerance", action="store_true",
                    help="also run Algorithm 2 on each grasp (slower)")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    rows, tried, t0 = [], 0, time.perf_counter()
    while len(rows) < args.n:
        tried += 1
        prob = random_plane_grasp(rng)
        if cg.Oracle(value=False).test(prob.grasp).force_closure is not True:
            continue
        L = prob.grasp.scale()
        verdicts = []
        for f in GRID:
            r = cg.solve_problem1(prob, 1.0, f * L)
            verdicts.append((f * L, str(r.verdict)))
        first_nfc = next((rho for rho, v in verdicts if v == "not force-closure"), math.inf)
        false_fc = any(v == "force-closure" and rho > first_nfc for rho, v in verdicts)
        if args.tolerance:
            tol = cg.solve_problem2(prob, 1.0, GRID[-1] * L, 1e-2 * L)
            rho_s, up = tol.rho_s, getattr(tol, "rho_s_upper_certified", math.inf)
        else:
            rho_s, up = -math.inf, math.inf
        rows.append({"grasp": len(rows), "m": prob.m, "L": L, "verdicts": verdicts,
                     "first_witness_radius": first_nfc, "false_force_closure": false_fc,
                     "rho_s": rho_s, "rho_s_upper_certified": up,
                     "rho_s_above_check_witness": rho_s > first_nfc + 1e-12,
                     "rho_s_above_own_witness": rho_s > up + 1e-12})
        if len(rows) % 10 == 0:
            print(f"  {len(rows)}/{args.n} grasps ({time.perf_counter() - t0:.0f} s): false "
                  f"force-closure {sum(r['false_force_closure'] for r in rows)}, rho^S above a "
                  f"check witness {sum(r['rho_s_above_check_witness'] for r in rows)}",
                  file=sys.stderr, flush=True)
    n = len(rows)
    summary = {"version": cg.__file__, "grasps": n, "tried": tried,
               "false_force_closure": sum(r["false_force_closure"] for r in rows),
               "rho_s_above_check_witness": sum(r["rho_s_above_check_witness"] for r in rows),
               "rho_s_above_own_witness": sum(r["rho_s_above_own_witness"] for r in rows),
               "time": time.perf_counter() - t0}
    print(f"{n} force-closure plane grasps ({tried} drawn), {summary['time']:.0f} s")
    for k in ("false_force_closure", "rho_s_above_check_witness", "rho_s_above_own_witness"):
        print(f"  {k:<28} {summary[k]:>4} / {n}")
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(jsonable({"summary": summary, "rows": rows}), fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
