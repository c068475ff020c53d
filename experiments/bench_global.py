"""Certified (SCIP) bounds beside the uncertified local methods: values and times.

For the wedge (Example 1) at several radii, prints ζ* from the local methods of
Algorithm 1 (``decoupled``, ``nlp``) next to the certified bracket
[zeta_lower, zeta_upper] of :func:`conegrasp.problem1.global_.solve_problem1_global`, with
each method's time and how far each local value lies below the certified
witness (``miss``: > 0 means the local search missed a worse placement, i.e.
over-estimated the robustness). Then ρ^S: the certified bracket of
:func:`conegrasp.problem1.global_.solve_problem2_global` next to Algorithm 2 with the
local search. Curved examples (the pipe) are reported as not supported by the
global method.

Usage::

    python experiments/bench_global.py            # ~1-2 min on 2 cores
    python experiments/bench_global.py --eps 1e-4 # finer rho^S brackets
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from conegrasp.problem1.global_ import solve_problem1_global  # noqa: E402
from conegrasp.problem2 import solve_problem2_global  # noqa: E402
from conegrasp.errors import InputError  # noqa: E402
from conegrasp.data.examples import EXAMPLES  # noqa: E402
from conegrasp.problem1 import solve_problem1  # noqa: E402


def bench_problem1(name, problem, radii, kappa=1.0):
    print(f"\n== {name}: Problem 1, kappa = {kappa:g} ==")
    print(f"{'rho':>5} | {'global [lower, upper]':>30} {'verdict':>9} {'t(s)':>6} | "
          f"{'decoupled':>12} {'miss':>9} {'t(s)':>6} | {'nlp':>12} {'miss':>9} {'t(s)':>6}")
    for rho in radii:
        try:
            g = solve_problem1_global(problem, kappa, rho)
        except InputError as exc:
            print(f"{rho:5g} | global method not applicable: {exc}")
            return
        row = f"{rho:5g} | [{g.zeta_lower:+.6e}, {g.zeta_upper:+.6e}] {str(g.force_closure):>9} " \
              f"{g.time:6.2f} |"
        for method in ("decoupled", "nlp"):
            t0 = time.perf_counter()
            r = solve_problem1(problem, kappa, rho, method=method, rng=0)
            dt = time.perf_counter() - t0
            miss = g.zeta_lower - r.zeta_star
            row += f" {r.zeta_star:+.5e} {miss:+.2e} {dt:6.2f} |"
        print(row.rstrip("|"))


def bench_problem2(name, problem, eps, kappa=1.0):
    print(f"\n== {name}: Problem 2 (rho^S), kappa = {kappa:g}, eps = {eps:g} ==")
    try:
        t0 = time.perf_counter()
        g = solve_problem2_global(problem, kappa, eps_rho=eps)
        tg = time.perf_counter() - t0
        n_proof = sum(r["decision"] == "force-closure" for r in g.iterations)
        print(f"  global   : rho^S in [{g.rho_s_lower:.6f}, {g.rho_s_upper_certified:.6f}] "
              f"(width {g.width:.2e}, {g.status}), {len(g.iterations)} decisions "
              f"({n_proof} proofs), {tg:.2f} s")
    except InputError as exc:
        print(f"  global   : not applicable: {exc}")
        g = None
    try:
        from conegrasp.problem2 import solve_problem2
    except ImportError:
        print("  local    : conegrasp.problem2 not available")
        return
    t0 = time.perf_counter()
    r = solve_problem2(problem, kappa, eps_rho=eps, method="decoupled")
    tl = time.perf_counter() - t0
    inside = "" if g is None else (
        "inside the certified bracket" if g.rho_s_lower - eps <= r.rho_s <= g.rho_s_upper_certified + eps
        else "OUTSIDE the certified bracket")
    print(f"  decoupled: rho^S = {r.rho_s:.6f} ({r.status}), {tl:.2f} s  {inside}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--eps", type=float, default=1e-3, help="rho^S bracket width")
    ap.add_argument("--radii", type=float, nargs="*", default=[0.0, 1.0, 2.0, 3.0, 4.0])
    args = ap.parse_args(argv)
    wedge = EXAMPLES["wedge"]()
    bench_problem1("wedge", wedge, args.radii)
    bench_problem2("wedge", wedge, args.eps)
    if "pipe" in EXAMPLES:
        pipe = EXAMPLES["pipe"]()
        bench_problem1("pipe", pipe, [0.0, 3.0])
        bench_problem2("pipe", pipe, args.eps)


if __name__ == "__main__":
    main()
