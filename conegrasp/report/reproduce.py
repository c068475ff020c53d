"""``conegrasp reproduce``: regenerate the paper's figures, tables and numbers.

For both examples of Section 6 (the wedge, Example 1, and the L-shaped pipe,
Example 2) this runs

* Algorithm 1 at the radii the paper reports (ζ*, r*, u*, CPU time), each
  answer confirmed by the fixed-contact oracle at r* (certificate re-verified
  in numpy, placements checked to lie on their surfaces within ρ);
* the ζ*–ρ curve (Figures 8, 12) and, for the wedge, the trajectory of r1*
  (Figure 9);
* Algorithm 2 with the paper's ρ^U and ε_ρ = 1e-4 (Tables 1, 2);
* Algorithm 3, the ρ^S–κ curve with κ = ∞ (form-closure limit) and the exact
  κ at which the nominal grasp stops being force-closure (Figures 10, 13);

and writes into the output directory:

``fig08_wedge_zeta_rho.png``, ``fig09_wedge_r1_trajectory.png``,
``fig10_wedge_rho_kappa.png``, ``fig12_pipe_zeta_rho.png``,
``fig13_pipe_rho_kappa.png``, ``table1_wedge.{csv,md}``, ``table2_pipe.{csv,md}``,
``report.md`` (every number the paper prints beside ours, with the
difference and an explanation wherever they disagree; the tables and the
report are written by :mod:`conegrasp.report.paper_report`) and
``results.json`` (the computed data; NaN and ∞ written as JSON's ``NaN`` /
``Infinity``, which :func:`render` reads back).

The paper's numbers come from :mod:`conegrasp.data.paper`; nothing computed
here is copied from them. The two examples run in parallel processes (one
per core) unless ``jobs=1``.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from ..cones.margin import contact_margins
from ..data import paper
from ..data.examples import example
from ..oracle import Oracle
from ..problem1 import solve_problem1
from ..numerics import say, single_blas_thread
from ..problem2 import critical_kappa, solve_problem2
from ..jsonable import jsonable
from .paper_report import write_report, write_tables

#: Run configuration per example (full mode; ``quick`` coarsens it).
CONFIG = {
    "wedge": {
        "method": "decoupled", "rho_upper": 4.0, "eps_rho": 1e-4,
        "curve": np.linspace(0.0, 4.0, 33), "radii": [0.0, 4.0],
        "zeta_scale": 1e-2, "unit": "mm",
        "kappas": [1.0, 1.5, 2.0, 3.0, 5.0, 10.0, 100.0, 1e4],
        "trajectory_contact": 0,
    },
    "pipe": {
        "method": "decoupled", "rho_upper": 3.0, "eps_rho": 1e-4,
        "curve": np.linspace(0.0, 3.0, 25), "radii": [0.0, 3.0],
        "check_radii": [1.5, 2.25, 1.875],
        "zeta_scale": 1e-1, "unit": "length units",
        "kappas": [1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 11.0, 12.0, 13.0],
        "kappa_near_critical": [0.99],
        "trajectory_contact": None,
    },
}

QUICK = {"curve_points": 4, "eps_rho": 5e-2, "kappas": [1.0], "near": []}
"""Quick mode (smoke test): few radii, a coarse ε_ρ, κ = 1, one κ near the threshold, ∞."""

log = logging.getLogger(__name__)


def _say(msg: str, progress: bool):
    say(log, f"[reproduce {time.strftime('%H:%M:%S')}] {msg}", progress)


def _p1_record(problem, res) -> dict:
    v = res.verify(problem)
    return {"rho": res.rho, "kappa": res.kappa, "zeta_star": float(res.zeta_star),
            "verdict": res.verdict, "certified": bool(res.certified),
            "twist": [float(x) for x in res.twist],
            "placement": np.asarray(res.placement).tolist(),
            "normals": np.asarray(res.normals).tolist(),
            "params": [np.asarray(p, float).tolist() for p in res.params],
            "zeta_i": contact_margins(np.asarray(res.twist, float), np.asarray(res.placement),
                               np.asarray(res.normals), problem.grasp.codes,
                               *problem.grasp.friction(res.kappa)).tolist(),
            "placements_in_regions": bool(v["placements_in_regions"]),
            "certificate_ok": bool(v["certificate"].ok),
            "certificate_kind": str(v["certificate"].kind),
            "oracle_verdict": res.oracle.force_closure,
            "time": float(res.time), "starts": int(res.starts), "method": res.method}


@single_blas_thread
def _run_example(name: str, quick: bool, progress: bool) -> dict:
    """All computations for one example; returns plain data (picklable)."""
    cfg = dict(CONFIG[name])
    problem = example(name)
    method = cfg["method"]
    eps = QUICK["eps_rho"] if quick else cfg["eps_rho"]
    out = {"name": name, "method": method, "eps_rho": eps, "quick": quick}
    t_all = time.perf_counter()

    # --- Algorithm 1 at the printed radii (cold start, default starts) ---------------
    out["p1"] = {}
    radii = list(cfg["radii"]) + ([] if quick else list(cfg.get("check_radii", [])))
    for rho in radii:
        _say(f"{name}: Algorithm 1 at rho = {rho:g} ({method})", progress)
        c0 = time.process_time()
        res = solve_problem1(problem, 1.0, rho, method=method, rng=0)
        out["p1"][f"{rho:g}"] = dict(_p1_record(problem, res), cpu=time.process_time() - c0)
        _say(f"{name}:   zeta* = {res.zeta_star:.6e} ({res.verdict}, {res.time:.2f} s)", progress)
    # the other local method on the same radii, as a cross-check of the maximum
    other = "nlp" if method == "decoupled" else "decoupled"
    out["p1_other"] = {}
    if name == "pipe" and not quick:
        for rho in cfg["radii"]:
            _say(f"{name}: cross-check, Algorithm 1 ({other}) at rho = {rho:g}", progress)
            res = solve_problem1(problem, 1.0, rho, method=other, rng=1)
            out["p1_other"][f"{rho:g}"] = _p1_record(problem, res)

    # --- the paper's printed placement, evaluated by our model ------------------------
    out["paper_point"] = _paper_point_check(name, problem)

    # --- ζ*–ρ curve (warm-started sweep) ---------------------------------------------
    curve = np.linspace(0.0, cfg["rho_upper"], QUICK["curve_points"]) if quick else cfg["curve"]
    _say(f"{name}: zeta*-rho curve, {len(curve)} radii", progress)
    pts, warm = [], []
    t0 = time.perf_counter()
    for k, rho in enumerate(curve):
        res = solve_problem1(problem, 1.0, float(rho), method=method, rng=k,
                             n_starts=3, warm=warm[-2:] or None)
        warm.append(res.twist)
        if (k + 1) % 8 == 0 or k + 1 == len(curve):
            _say(f"{name}:   curve {k + 1}/{len(curve)} (rho = {rho:.3f}, zeta* = {res.zeta_star:.4e})",
                 progress)
        pts.append({"rho": float(rho), "zeta_star": float(res.zeta_star), "verdict": res.verdict,
                    "placement": np.asarray(res.placement).tolist(),
                    "twist": [float(x) for x in res.twist]})
    out["curve"] = pts
    out["curve_time"] = time.perf_counter() - t0

    # --- Algorithm 2 (Tables 1, 2) -------------------------------------------------------
    _say(f"{name}: Algorithm 2 (bisection, rho^U = {cfg['rho_upper']:g}, eps = {eps:g})", progress)
    c0 = time.process_time()
    r2 = solve_problem2(problem, 1.0, cfg["rho_upper"], eps, method=method, rng=0)
    cpu2 = time.process_time() - c0
    wit = r2.witness
    out["alg2"] = {"rho_s": r2.rho_s, "rho1": r2.rho1, "rho2": r2.rho2, "time": r2.time, "cpu": cpu2,
                   "evaluations": r2.evaluations, "status": r2.status,
                   "zeta0": r2.zeta0, "zeta_upper": r2.zeta_upper,
                   "iterations": [{k: (float(v) if isinstance(v, (int, float, np.floating)) else v)
                                   for k, v in it.items()} for it in r2.iterations],
                   "witness": None if wit is None else _p1_record(problem, wit)}
    _say(f"{name}:   rho^S = {r2.rho_s:.6f} ({r2.time:.1f} s, {r2.evaluations} runs of Algorithm 1)",
         progress)

    # --- Algorithm 3 (Figures 10, 13) ----------------------------------------------------
    kc = critical_kappa(problem)
    out["critical_kappa"] = kc
    kappas = list(QUICK["kappas"] if quick else cfg["kappas"])
    if math.isfinite(kc):
        kappas += [kc * f for f in (QUICK["near"] if quick else cfg.get("kappa_near_critical", []))]
        kappas += [kc * (1 + 1e-6)]
    kappas = sorted(set(kappas)) + [math.inf]
    _say(f"{name}: Algorithm 3 at {len(kappas)} values of kappa (critical kappa = {kc:.6g})",
         progress)
    t0 = time.perf_counter()
    curve3 = []
    for k in kappas:
        r = solve_problem2(problem, k, cfg["rho_upper"], eps, method=method, root="secant", rng=0)
        wv = None if r.witness is None else r.witness.verify(problem)
        curve3.append({"kappa": k, "rho_s": r.rho_s, "rho1": r.rho1, "rho2": r.rho2,
                       "status": r.status, "evaluations": r.evaluations, "time": r.time,
                       "witness_verified": None if wv is None else
                       bool(wv["placements_in_regions"] and wv["certificate"].ok
                            and r.witness.force_closure is False)})
        _say(f"{name}:   kappa = {k:g}: rho^S = {r.rho_s:.5f} ({r.status}, {r.time:.1f} s)", progress)
    out["alg3"] = curve3
    out["alg3_time"] = time.perf_counter() - t0
    # the critical kappa checked by Algorithm 1 at rho = 0 on both sides
    if math.isfinite(kc):
        below = solve_problem1(problem, kc * (1 - 1e-3), 0.0, method=method)
        above = solve_problem1(problem, kc * (1 + 1e-3), 0.0, method=method)
        out["critical_check"] = {"zeta_below": below.zeta_star, "verdict_below": below.verdict,
                                 "zeta_above": above.zeta_star, "verdict_above": above.verdict}
    out["time_total"] = time.perf_counter() - t_all
    return out


def _paper_point_check(name: str, problem) -> dict:
    """Our ζ_i at the paper's printed (u*, r*), and the oracle's ζ* at the paper's r*."""
    d = paper.WEDGE if name == "wedge" else paper.PIPE
    key_r = "r_star_rho4" if name == "wedge" else "r_star_rho3"
    key_u = "u_star_rho4" if name == "wedge" else "u_star_rho3"
    R = np.array(d[key_r]["value"], float)
    u = np.array(d[key_u]["value"], float)
    u = u / np.linalg.norm(u)
    kappa = 1.0
    N, dist_surf, dist_ball = [], [], []
    for c, s, r in zip(problem.grasp.contacts, problem.surfaces, R):
        pt, n, dd = s.closest(r)
        N.append(n); dist_surf.append(dd); dist_ball.append(float(np.linalg.norm(r - c.position)))
    N = np.array(N)
    mu, mus = problem.grasp.friction(kappa)
    zi = contact_margins(u, R, N, problem.grasp.codes, mu, mus)
    res = Oracle(value=True).test(problem.grasp.placed(R, N), kappa)
    # the printed points are rounded to 4 decimals and lie up to ~2e-5 outside the ball:
    # project each onto its surface and into its region, then ask the oracle again
    rho = float(d["rho_upper"])
    Rp, Np = [], []
    for rg, s, r in zip(problem.regions(rho), problem.surfaces, R):
        if hasattr(s, "params_of"):
            p = rg.pull_inside(s.params_of(r))
        else:
            pt = s.closest(r)[0]
            e = pt - rg.center
            p = np.linalg.lstsq(rg.E, e, rcond=None)[0] if hasattr(rg, "E") else rg.initial()
            if np.linalg.norm(p) > rho:
                p *= rho / np.linalg.norm(p)
        rr, nn, _, _ = rg.evaluate(p)
        Rp.append(rr); Np.append(nn)
    res_p = Oracle(value=True).test(problem.grasp.placed(np.array(Rp), np.array(Np)), kappa)
    out = {"zeta_i_paper_u": zi.tolist(), "min_zeta": float(zi.min()),
           "oracle_zeta_at_projected_paper_r": float(res_p.zeta_lower),
           "oracle_zeta_at_paper_r": float(res.zeta_lower),
           "dist_to_surface": dist_surf, "dist_to_r0": dist_ball}
    if name == "wedge":  # the r6* typo (paper.ERRATA): the printed r* with the x of r6* corrected
        R2 = np.array(d["r_star_rho4_corrected"]["value"], float)
        k = paper.ERRATA["wedge.r_star_rho4[5][0]"]["index"][0]
        zi2 = contact_margins(u, R2, N, problem.grasp.codes, mu, mus)
        res2 = Oracle(value=True).test(problem.grasp.placed(R2, N), kappa)
        out.update({"zeta_i_fixed_r6": zi2.tolist(), "min_zeta_fixed_r6": float(zi2.min()),
                    "oracle_zeta_fixed_r6": float(res2.zeta_lower),
                    "dist_r6_fixed": float(np.linalg.norm(R2[k] - problem.grasp.contacts[k].position))})
    return out


def _figures(out: Path, res: dict) -> dict:
    """Draw Figures 8, 9, 10, 12 and 13 into ``out``; return ``{file name: path}``."""
    from . import plots as plot

    figs = {}
    for name, fig, title, paper_rows, pscale in (
            ("wedge", "fig08_wedge_zeta_rho.png", "Example 1 (wedge): Figure 8", paper.TABLE1,
             paper.TABLE1_ZETA_SCALE),
            ("pipe", "fig12_pipe_zeta_rho.png", "Example 2 (L-shaped pipe): Figure 12", paper.TABLE2,
             paper.TABLE2_ZETA_SCALE)):
        r = res[name]
        cfg = CONFIG[name]
        rho = [p["rho"] for p in r["curve"]]
        z = [p["zeta_star"] for p in r["curve"]]
        its = r["alg2"]["iterations"]
        paper_pts = ([row[3] for row in paper_rows], [row[4] * pscale for row in paper_rows])
        plot.plot_zeta_rho(out / fig, rho, z,
                           bisection=([i["rho"] for i in its], [i["zeta_star"] for i in its]),
                           rho_s=r["alg2"]["rho_s"], zeta_scale=cfg["zeta_scale"],
                           labels=(cfg["unit"], title), paper_points=paper_pts)
        figs[fig] = str(out / fig)
    w = res["wedge"]
    i = CONFIG["wedge"]["trajectory_contact"]
    rho = np.array([p["rho"] for p in w["curve"]])
    P = np.array([p["placement"][i] for p in w["curve"]])
    c = np.array(example("wedge").grasp.contacts[i].position)
    plot.plot_trajectory(
        out / "fig09_wedge_r1_trajectory.png", rho, P, c, axes=((1, "y"), (2, "z")),
        title="Example 1 (wedge): Figure 9, trajectory of $r_1^*$ (face $x = -25$)",
        rho_marks=[1.0, 2.0, 3.0, 4.0], length_unit=CONFIG["wedge"]["unit"])
    figs["fig09_wedge_r1_trajectory.png"] = str(out / "fig09_wedge_r1_trajectory.png")
    for name, fig, title in (("wedge", "fig10_wedge_rho_kappa.png", "Example 1 (wedge): Figure 10"),
                             ("pipe", "fig13_pipe_rho_kappa.png", "Example 2 (pipe): Figure 13")):
        r = res[name]
        fin = [p for p in r["alg3"] if math.isfinite(p["kappa"])]
        inf = [p for p in r["alg3"] if math.isinf(p["kappa"])]
        show = fin if name == "wedge" else [p for p in fin if p["kappa"] <= 15.0]
        lim = inf[0]["rho_s"] if inf else None
        figs[fig] = str(out / fig)
        plot.plot_rho_kappa(
            out / fig, [p["kappa"] for p in show], [p["rho_s"] for p in show],
            limit=(None if lim is None else
                   (lim, f"$\\kappa = \\infty$ (frictionless): $\\rho^S$ = {lim:.4f} "
                         f"{CONFIG[name]['unit']}")),
            critical=r["critical_kappa"], labels=(CONFIG[name]["unit"], title),
            log_x=(name == "wedge"),
            paper=(paper.WEDGE["rho_s_limit"]["value"] if name == "wedge" else None,
                   paper.PIPE["kappa_zero"]["value"] if name == "pipe" else None))
    return figs


def reproduce(out_dir="repro_out", *, progress: bool = True, quick: bool = False,
              jobs: int | None = None) -> dict:
    """Regenerate the paper's figures, tables and report into ``out_dir``.

    Parameters
    ----------
    out_dir : str or Path
    progress : bool
        Progress lines on stderr.
    quick : bool
        Coarse curves, the coarse ε_ρ of :data:`QUICK` and few κ (a smoke test; the report
        says so).
    jobs : int, optional
        Worker processes (default: 2 if the machine has 2 cores, else 1).

    Returns
    -------
    dict
        ``{"out_dir", "files", "results", "time"}`` — the computed data per
        example (as in ``results.json``) and the written file paths.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if jobs is None:
        jobs = 2 if (os.cpu_count() or 1) >= 2 else 1
    t0 = time.perf_counter()
    names = ("wedge", "pipe")
    _say(f"writing to {out} ({'quick' if quick else 'full'} mode, {jobs} process(es))", progress)
    if jobs > 1:
        with ProcessPoolExecutor(max_workers=min(jobs, len(names))) as pool:
            futs = {n: pool.submit(_run_example, n, quick, progress) for n in names}
            res = {n: f.result() for n, f in futs.items()}
    else:
        res = {n: _run_example(n, quick, progress) for n in names}
    wall = time.perf_counter() - t0
    with open(out / "results.json", "w") as fh:
        json.dump(jsonable({"results": res, "wall": wall, "jobs": jobs}, nonfinite="float"), fh, indent=1)
    _say("figures and tables", progress)
    render(out, res, wall=wall, jobs=jobs)
    files = sorted(str(p) for p in out.iterdir())
    _say(f"done in {wall:.1f} s; report: {out / 'report.md'}", progress)
    return {"out_dir": str(out), "files": files, "results": res, "time": wall}


def render(out_dir, results: dict | None = None, *, wall: float | None = None,
           jobs: int | None = None) -> str:
    """Write the figures, tables and report from computed results.

    Without ``results`` they are read from ``out_dir/results.json`` (so the
    outputs can be re-rendered without recomputing). Returns the report text.
    """
    out = Path(out_dir)
    if results is None:
        saved = json.loads((out / "results.json").read_text())
        if "results" not in saved:  # an older file holding the results only
            saved = {"results": saved}
        results, wall, jobs = saved["results"], saved.get("wall", math.nan), saved.get("jobs", 1)
    for r in results.values():  # an older results.json may hold inf as the string "inf"
        for p in r.get("alg3", []):
            p["kappa"] = float(p["kappa"])
        r["critical_kappa"] = float(r["critical_kappa"])
    figs = _figures(out, results)
    write_tables(out, results)
    return write_report(out, results, figs, wall=math.nan if wall is None else wall, jobs=jobs or 1,
                        config=CONFIG)


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The options of ``conegrasp reproduce`` (shared by :func:`main` and the CLI)."""
    ap.add_argument("--out", default="repro_out", help="output directory (default repro_out)")
    ap.add_argument("--quick", action="store_true", help="coarse smoke-test run")
    ap.add_argument("--jobs", type=int, default=None, help="worker processes (default: 2 on 2+ cores)")
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    ap.add_argument("--render-only", action="store_true",
                    help="redraw the figures, tables and report from the results.json of a "
                    "previous run in --out (no computation)")


def run(args) -> int:
    """Carry out ``conegrasp reproduce`` for parsed options (see :func:`add_arguments`)."""
    if args.render_only:
        render(args.out)
        print(f"re-rendered {Path(args.out) / 'report.md'}")
        return 0
    r = reproduce(args.out, progress=not args.quiet, quick=args.quick, jobs=args.jobs)
    print(f"wrote {len(r['files'])} files to {r['out_dir']} in {r['time']:.1f} s "
          f"(report: {Path(r['out_dir']) / 'report.md'})")
    return 0


def main(argv=None) -> int:
    """``conegrasp reproduce [--out DIR] [--quick] [--jobs N] [--quiet] [--render-only]``."""
    ap = argparse.ArgumentParser(prog="conegrasp reproduce",
                                 description="Regenerate the paper's figures, tables and a report.")
    add_arguments(ap)
    return run(ap.parse_args(argv))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
