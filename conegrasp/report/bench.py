"""Benchmark: the oracle, Algorithm 1 and Algorithm 2 on the wedge, side by side.

Run ``python -m conegrasp.report.bench`` (or ``conegrasp bench``, or
``python experiments/bench.py``); ``--json`` prints one JSON object instead of
the text tables. This is a benchmark, not a timed test: it reports medians
over repeats after warm-up runs and never fails on a slow machine.

Sections
--------
(a) fixed-contact oracle on the wedge (Example 1) at ρ = 0 (force-closure) and
    at the paper's worst placement for ρ = 4 (not force-closure): verdict only
    (``Oracle(value=False)``) and with ζ* (``Oracle(value=True)``), against the
    independent qhull Ferrari–Canny with 16-edge inscribed/circumscribed cones
    (:mod:`conegrasp.cones.linearized`);
(b) Algorithm 1 on the wedge at ρ = 4, methods ``decoupled`` and ``nlp``, beside
    the baseline ``paper-slsqp``: the paper's formulation (40) handed to plain
    scipy SLSQP as the paper's authors would (finite-difference gradients, no
    variable scaling) from 20 random starts, best of the starts, no oracle;
(c) Algorithm 2 on the wedge (κ = 1, ρ^U = 4, ε_ρ = 1e-4), beside the paper's
    ρ^S and CPU time.

The paper's numbers (from :mod:`conegrasp.data.paper`) appear here only as
reference columns.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import platform
import statistics
import sys
import time

import numpy as np

from ..data import paper
from ..data.examples import wedge_problem
from ..cones.linearized import ferrari_canny_bracket
from ..numerics import blas_threads, progress_to_stderr, say
from ..oracle import Oracle
from ..jsonable import jsonable

log = logging.getLogger(__name__)

#: Example 1 of the paper (reference columns only; from :mod:`conegrasp.data.paper`)
PAPER = {
    "zeta_rho0": paper.WEDGE["zeta_rho0"]["value"],
    "zeta_rho4": paper.WEDGE["zeta_rho4"]["value"],
    "alg1_time_rho4": paper.WEDGE["cpu_alg1"]["value"],
    "rho_s": paper.WEDGE["rho_s"]["value"],
    "alg2_time": paper.WEDGE["cpu_alg2"]["value"],
    "machine": paper.PAPER_MACHINE,
}

#: the paper's r* at ρ = 4 with its r6* typo corrected (x = −4.0000, see ``paper.ERRATA``)
PAPER_R_RHO4 = np.array(paper.WEDGE["r_star_rho4_corrected"]["value"])


#: CPU seconds of this process per timed section (median), filled by :func:`_timed`
_LAST_CPU: list = [math.nan]

#: progress lines on stderr, one per case (``--quiet`` turns them off; set by :func:`run`)
_PROGRESS: list = [False]


def _say(msg: str) -> None:
    """One progress line (:func:`conegrasp.numerics.say`; the results go to stdout at the end)."""
    say(log, f"[bench {time.strftime('%H:%M:%S')}] {msg}", _PROGRESS[0])



def blas_thread_counts() -> dict[str, int]:
    """Threads of every BLAS library loaded in this process, by file path (threadpoolctl)."""
    from threadpoolctl import threadpool_info

    return {i["filepath"]: i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}


def _timed(fn, repeats: int, warmup: int):
    """Run ``fn`` warm-up + repeats times; return (last result, median s, min s).

    Wall-clock times; the median CPU time of this process is left in
    ``_LAST_CPU[0]`` (less sensitive to other processes on a loaded machine).
    """
    out = None
    for _ in range(warmup):
        out = fn()
    ts, cs = [], []
    for _ in range(max(1, repeats)):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
        cs.append(time.process_time() - c0)
    _LAST_CPU[0] = statistics.median(cs)
    return out, statistics.median(ts), min(ts)


def bench_oracle(repeats: int = 50, qhull_repeats: int = 5, edges: int = 16) -> list[dict]:
    """Section (a): oracle (verdict; with ζ*) vs qhull linearized Ferrari–Canny, per grasp."""
    base = wedge_problem().grasp
    grasps = {"wedge rho=0": base, "wedge r*(rho=4)": base.placed(PAPER_R_RHO4)}
    rows = []
    for name, g in grasps.items():
        for label, value in (("oracle verdict", False), ("oracle zeta*", True)):
            _say(f"(a) {label}, {name}: {repeats} repeats")
            o = Oracle(value=value)
            r, med, best = _timed(lambda: o.test(g), repeats, warmup=5)
            rows.append({"grasp": name, "method": label, "median_ms": 1e3 * med,
                         "min_ms": 1e3 * best, "cpu_ms": 1e3 * _LAST_CPU[0], "force_closure": r.force_closure,
                         "zeta_star": r.zeta_star, "zeta_lower": r.zeta_lower,
                         "zeta_upper": r.zeta_upper, "verified": r.verify().ok})
        _say(f"(a) qhull Ferrari-Canny ({edges}-edge cones), {name}: {qhull_repeats} repeats")
        b, med, best = _timed(lambda: ferrari_canny_bracket(g, 1.0, edges), qhull_repeats, warmup=1)
        rows.append({"grasp": name, "method": f"qhull FC {edges}-edge", "median_ms": 1e3 * med,
                     "min_ms": 1e3 * best, "cpu_ms": 1e3 * _LAST_CPU[0], "force_closure": b.force_closure,
                     "zeta_star": 0.5 * (b.lower + b.upper), "zeta_lower": b.lower,
                     "zeta_upper": b.upper, "verified": None,
                     "points": b.points_circumscribed})
    return rows


#: starts of the ``paper-slsqp`` baseline of section (b)
PAPER_SLSQP_STARTS = 20


def paper_slsqp(problem, kappa: float, rho: float, starts: int = PAPER_SLSQP_STARTS, rng=0):
    """The baseline of section (b): (40) by plain SLSQP (finite differences, unscaled)
    from ``starts`` random starts (the first at the planned contacts). Returns the best
    (u, placement parameters, ζ) found; no oracle confirmation."""
    from ..problem1.local import nlp_local
    from ..problem1.placement import Evaluator

    rng = np.random.default_rng(rng)
    regions = problem.regions(rho)
    ev = Evaluator(problem, kappa, regions)
    best = (None, None, -math.inf)
    for k in range(starts):
        u0 = rng.standard_normal(6)
        ps0 = [rg.initial() if k == 0 or rg.dim == 0 else rg.sample(1, rng)[0] for rg in regions]
        u, ps, z = nlp_local(ev, u0, ps0, scaled=False, exact_gradients=False)
        if z > best[2]:
            best = (u, ps, z)
    return best


def bench_algorithm1(methods=("decoupled", "nlp", "paper-slsqp"), repeats: int = 3,
                     rho: float = 4.0) -> list[dict]:
    """Section (b): Algorithm 1 on the wedge at ρ (default 4), per method; ``paper-slsqp``
    is the baseline :func:`paper_slsqp` (one run)."""
    from ..problem1 import solve_problem1

    import scipy.optimize  # noqa: F401  (imported on first use by the searches: not timed)

    problem = wedge_problem()
    rows = []
    for m in methods:
        if m == "paper-slsqp":
            _say(f"(b) Algorithm 1 at rho = {rho:g}, baseline paper-slsqp "
                 f"({PAPER_SLSQP_STARTS} SLSQP starts, finite differences; the slowest case)")
            (u, ps, z), med, best = _timed(lambda: paper_slsqp(problem, 1.0, rho), 1, warmup=0)
            rows.append({"method": m, "rho": rho, "median_s": med, "min_s": best,
                         "cpu_s": _LAST_CPU[0], "repeats": 1,
                         "force_closure": None if z == 0 else z < 0, "certified": False,
                         "zeta_star": z, "paper_zeta_star": PAPER["zeta_rho4"],
                         "paper_time_s": PAPER["alg1_time_rho4"], "baseline": True})
            continue
        reps = repeats if m != "nlp" else max(1, min(repeats, 1))
        _say(f"(b) Algorithm 1 at rho = {rho:g}, method {m}: {reps} repeat(s)")
        r, med, best = _timed(lambda: solve_problem1(problem, 1.0, rho, method=m, rng=0),
                              reps, warmup=1 if m != "nlp" else 0)
        rows.append({"method": m, "rho": rho, "median_s": med, "min_s": best,
                     "cpu_s": _LAST_CPU[0], "repeats": reps,
                     "force_closure": r.force_closure, "certified": r.certified,
                     "zeta_star": r.zeta_star, "paper_zeta_star": PAPER["zeta_rho4"],
                     "paper_time_s": PAPER["alg1_time_rho4"]})
    return rows


def bench_algorithm2(roots=("bisection", "secant"), repeats: int = 1,
                     method: str = "decoupled") -> list[dict]:
    """Section (c): Algorithm 2 (ρ^S) on the wedge, κ = 1, ρ^U = 4, ε_ρ = 1e-4."""
    from ..problem2 import solve_problem2

    problem = wedge_problem()
    rows = []
    for root in roots:
        _say(f"(c) Algorithm 2 ({root}, rho^U = 4, eps = 1e-4): {repeats} repeat(s)")
        r, med, best = _timed(lambda: solve_problem2(problem, 1.0, 4.0, 1e-4, method=method,
                                                     root=root, rng=0),
                              repeats, warmup=1 if repeats > 1 else 0)
        rows.append({"root": root, "method": method, "median_s": med, "min_s": best,
                     "cpu_s": _LAST_CPU[0],
                     "repeats": repeats, "rho_s": r.rho_s, "loops": len(r.iterations),
                     "evaluations": r.evaluations, "status": r.status,
                     "paper_rho_s": PAPER["rho_s"], "paper_time_s": PAPER["alg2_time"]})
    return rows


def _fmt(x, spec):
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float) and math.isnan(x):
        return "nan"
    return format(x, spec)


def _verdict(fc):
    return {True: "FC", False: "not FC", None: "undecided"}[fc]


def render(report: dict) -> str:
    """Text tables of a benchmark report."""
    L = [f"conegrasp benchmark  ({report['machine']}; load average {report['load']})",
         "  wall-clock medians after warm-up; 'cpu' = CPU time of this process",
         "  OpenBLAS threads: " + (", ".join(f"{b['library']} {b['before']}->{b['after']}"
                                             for b in report.get("blas_threads", [])) or "n/a"),
         ""]
    if "oracle" in report:
        L.append("(a) fixed-contact oracle vs qhull Ferrari-Canny (linearized cones), wedge, kappa = 1")
        L.append(f"  {'grasp':<17}{'method':<20}{'median ms':>10}{'min ms':>9}{'cpu ms':>9}  {'verdict':<10}"
                 f"{'zeta*':>14}  {'bracket':<32}  verified")
        for r in report["oracle"]:
            br = f"[{r['zeta_lower']:+.6e}, {r['zeta_upper']:+.6e}]"
            L.append(f"  {r['grasp']:<17}{r['method']:<20}{r['median_ms']:>10.3f}{r['min_ms']:>9.3f}"
                     f"{r['cpu_ms']:>9.3f}  "
                     f"{_verdict(r['force_closure']):<10}{r['zeta_star']:>+14.6e}  {br:<32}  "
                     f"{_fmt(r['verified'], '')}")
        for grasp in dict.fromkeys(r["grasp"] for r in report["oracle"]):
            by = {r["method"]: r for r in report["oracle"] if r["grasp"] == grasp}
            q = [r for m, r in by.items() if m.startswith("qhull")]
            if q and "oracle zeta*" in by:
                ours, theirs = by["oracle zeta*"], q[0]
                target = ours["force_closure"] and "16-edge" in theirs["method"]
                L.append(f"  {grasp}: oracle zeta* is {theirs['median_ms'] / ours['median_ms']:.1f}x "
                         f"faster than {theirs['method']}" + (" (target >= 10x)" if target else ""))
        L.append(f"  paper: zeta*(rho=0) = {PAPER['zeta_rho0']:+.4e}, "
                 f"zeta*(rho=4) = {PAPER['zeta_rho4']:+.4e}; target <= 2 ms for the verdict")
        L.append("")
    if "algorithm1" in report:
        L.append("(b) Algorithm 1, wedge, kappa = 1, rho = 4")
        L.append(f"  {'method':<12}{'median s':>10}{'min s':>9}{'cpu s':>9}{'reps':>6}  {'verdict':<10}"
                 f"{'zeta*':>13}{'paper zeta*':>13}{'paper s':>9}")
        for r in report["algorithm1"]:
            L.append(f"  {r['method']:<12}{r['median_s']:>10.3f}{r['min_s']:>9.3f}{r['cpu_s']:>9.3f}{r['repeats']:>6}  "
                     f"{_verdict(r['force_closure']):<10}{r['zeta_star']:>+13.6e}"
                     f"{r['paper_zeta_star']:>+13.4e}{r['paper_time_s']:>9.2f}")
        base = [r for r in report["algorithm1"] if r.get("baseline")]
        if base:
            L.append(f"  paper-slsqp: the paper's (40) by plain scipy SLSQP (finite differences, "
                     f"unscaled), {PAPER_SLSQP_STARTS} starts, no oracle (the baseline)")
            for r in report["algorithm1"]:
                if not r.get("baseline"):
                    target = " (target >= 100x)" if r["method"] == "decoupled" else ""
                    L.append(f"  {r['method']} is {base[0]['median_s'] / r['median_s']:.0f}x faster "
                             f"than the baseline{target}")
        L.append("")
    if "algorithm2" in report:
        L.append("(c) Algorithm 2 (rho^S), wedge, kappa = 1, rho^U = 4, eps_rho = 1e-4")
        L.append(f"  {'root':<11}{'median s':>10}{'min s':>9}{'cpu s':>9}{'loops':>7}{'evals':>7}"
                 f"{'rho^S':>10}{'paper rho^S':>13}{'paper s':>9}  status")
        for r in report["algorithm2"]:
            L.append(f"  {r['root']:<11}{r['median_s']:>10.3f}{r['min_s']:>9.3f}{r['cpu_s']:>9.3f}{r['loops']:>7}"
                     f"{r['evaluations']:>7}{r['rho_s']:>10.5f}{r['paper_rho_s']:>13.4f}"
                     f"{r['paper_time_s']:>9.2f}  {r['status']}")
        L.append(f"  (paper machine: {PAPER['machine']})")
    return "\n".join(L)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``conegrasp bench`` (shared by :func:`main` and the CLI)."""
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--repeats", type=int, default=50, help="oracle repeats (median)")
    p.add_argument("--qhull-repeats", type=int, default=5, help="qhull Ferrari-Canny repeats (median)")
    p.add_argument("--edges", type=int, default=16, help="edges of the linearized cones")
    p.add_argument("--alg1-repeats", type=int, default=3, help="Algorithm 1 repeats (nlp: 1)")
    p.add_argument("--alg2-repeats", type=int, default=1, help="Algorithm 2 repeats")
    p.add_argument("--methods", nargs="+", default=["decoupled", "nlp", "paper-slsqp"],
                   help="Algorithm 1 methods (decoupled, nlp, sample, global) and the baseline "
                        "paper-slsqp (plain SLSQP on (40), finite differences, 20 starts)")
    p.add_argument("--roots", nargs="+", default=["bisection", "secant"],
                   choices=["bisection", "secant"], help="Algorithm 2 root finders")
    p.add_argument("--only", nargs="+", choices=["oracle", "algorithm1", "algorithm2"],
                   help="run only these sections (default: all)")
    p.add_argument("--blas-threads", type=int, default=1,
                   help="OpenBLAS threads during the benchmark (0: leave as configured)")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="conegrasp bench", description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_arguments(p)
    return p


def _load() -> str:
    try:
        import os
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except (OSError, AttributeError):
        return "n/a"


def run(args) -> dict:
    """Run the selected sections; return the report dict."""
    sections = set(args.only or ["oracle", "algorithm1", "algorithm2"])
    _PROGRESS[0] = not getattr(args, "quiet", False)
    before = blas_thread_counts()
    with blas_threads(args.blas_threads if args.blas_threads > 0 else None):
        after = blas_thread_counts()
        report = {"machine": f"{platform.processor() or platform.machine()}, "
                             f"Python {platform.python_version()}",
                  "load": _load(),
                  "blas_threads": [{"library": path.rsplit("/", 1)[-1], "before": n,
                                    "after": after.get(path)} for path, n in before.items()]}
        if "oracle" in sections:
            report["oracle"] = bench_oracle(args.repeats, args.qhull_repeats, args.edges)
        if "algorithm1" in sections:
            report["algorithm1"] = bench_algorithm1(tuple(args.methods), args.alg1_repeats)
        if "algorithm2" in sections:
            report["algorithm2"] = bench_algorithm2(tuple(args.roots), args.alg2_repeats)
    report["paper"] = PAPER
    return report


def execute(args) -> int:
    """Carry out ``conegrasp bench`` for parsed options (see :func:`add_arguments`)."""
    if args.repeats < 1 or args.qhull_repeats < 1 or args.alg1_repeats < 1 or args.alg2_repeats < 1:
        print("repeats: must be >= 1", file=sys.stderr)
        return 2
    if args.blas_threads < 0:
        print("blas-threads: must be >= 0", file=sys.stderr)
        return 2
    if args.edges < 3:
        print("edges: must be >= 3", file=sys.stderr)
        return 2
    report = run(args)
    if args.json:
        print(json.dumps(jsonable(report), indent=2))
    else:
        print(render(report))
    return 0


def main(argv=None) -> int:
    """Entry point of ``python -m conegrasp.report.bench``; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    with progress_to_stderr():
        return execute(args)


if __name__ == "__main__":
    sys.exit(main())
