"""Each command's work on one SPEC (``check``, ``tolerance``, ``curve``, ``show``) and the
``batch`` and ``plan`` runs: parse nothing, format nothing (the results write their own
JSON objects, ``to_dict``; :mod:`conegrasp.cli.text` reads them as text).

Every command imports what it uses when it runs, so that importing the CLI stays light.
"""

from __future__ import annotations

import json
import math
import os
import sys

from ..errors import InputError
from ..jsonable import jsonable
from ..options import EPS_RHO, EPS_RHO_GLOBAL_CLI

# Each result writes its own JSON object (``to_dict``): Problem1Result (check, show),
# Problem2Result (tolerance, both methods), CurveResult (curve).


def _load(spec: str):
    """A grasp from SPEC: built-in example, file, or ``-`` (standard input)."""
    from ..io import load_spec, load_spec_text

    if spec == "-":
        try:
            text = sys.stdin.read()
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError("spec", f"cannot read standard input: {exc.__class__.__name__}") from None
        return load_spec_text(text, name="stdin", base_dir=os.getcwd())
    return load_spec(spec)


def cmd_check(args, spec) -> dict:
    from ..grasp import check_kappa, check_rho
    from ..problem1 import solve_problem1

    kappa, rho = check_kappa(args.kappa, "kappa"), check_rho(args.rho, "rho")
    problem = _load(spec)
    res = solve_problem1(problem, kappa, rho, method=args.method, rng=args.seed,
                         n_starts=args.starts, progress=args.progress or (
                             args.method == "global" and not args.quiet),
                         time_limit=args.time_limit, zeta_bracket=True)
    out = res.to_dict(problem)
    if getattr(args, "certify", False):
        _certify_check(problem, res, out, args)
    return out


def _certify_check(problem, res, out: dict, args) -> None:
    """``check --certify``: the proof over whole regions decides the answer.

    Proven: force-closure, certified. A witness of the branching: not force-closure (its
    placement and twist replace the search's). Undecided (time, a plateau): force-closure
    becomes undecided; a verified not-force-closure of the search stays.
    """
    import numpy as np

    from ..proof import certify_regions

    if getattr(args, "time_limit", None) is not None and args.method != "global":
        limit = args.time_limit
    else:
        limit = args.certify_time
    pr = certify_regions(problem, res.rho, res.kappa, time_limit=limit)
    from ..verdict import Verdict

    out["certificate"] = pr.to_dict()
    if pr.status == "proven":
        out["force_closure"], out["certified"] = True, True
    elif pr.status == "not force-closure" and out.get("force_closure") is not False:
        # the search missed it: the branching's witness (placement, twist) is the answer
        w = pr.witness
        out["force_closure"], out["certified"] = False, True
        out["twist"], out["contacts"] = w.twist, w.placement
        out["zeta_star"] = float(w.oracle.zeta_star)
        g = problem.grasp
        zi = g.placed(w.placement, w.normals, trusted=True).margins(
            np.asarray(w.twist) / np.linalg.norm(w.twist), res.kappa)
        for i, c in enumerate(out["per_contact"]):
            c.update(placed=w.placement[i], zeta_i=float(zi[i]), in_region=True,
                     displacement=float(np.linalg.norm(w.placement[i] - g.positions[i])))
    elif out.get("force_closure") is True:
        out["force_closure"], out["certified"] = None, False
    out["verdict"] = Verdict.of(out["force_closure"])


def cmd_tolerance(args, spec) -> dict:
    from ..grasp import check_kappa
    from ..problem2 import solve_problem2

    kappa = check_kappa(args.kappa, "kappa")
    problem = _load(spec)
    if args.method == "global":
        from ..problem2 import solve_problem2_global

        if args.margin:
            raise InputError("margin", "a quality margin is not available with --method global; "
                             "use a local method")
        if args.plot:
            raise InputError("plot", "is not available with --method global (it has no "
                             "zeta*(rho) samples to draw); use a local method")

        eps = EPS_RHO_GLOBAL_CLI if args.eps_rho is None else args.eps_rho
        kw = {} if args.time_limit is None else {"total_time_limit": args.time_limit}
        res = solve_problem2_global(problem, kappa, args.rho_upper, eps, progress=not args.quiet,
                                    **kw)
        out = res.to_dict(problem)
        out["rho_upper_source"] = _rho_upper_source(problem, args)
        return out
    res = solve_problem2(problem, kappa, args.rho_upper,
                         EPS_RHO if args.eps_rho is None else args.eps_rho,
                         method=args.method, root=args.root, rng=args.seed,
                         progress=not args.quiet, margin=args.margin)
    certify = args.certify if args.certify is not None else problem.m == 2
    if certify and args.margin == 0:
        from ..problem2 import certify_result

        certify_result(res, problem, time_limit=args.certify_time)
    out = res.to_dict(problem)
    out["rho_upper_source"] = _rho_upper_source(problem, args)
    if getattr(args, "plot", None):
        from ..report.plots import plot_tolerance

        pts = sorted((r.rho, r.zeta_star) for r in res.results)
        out["plot"] = _plot_path(args, problem.name)
        plot_tolerance(out["plot"], ([p[0] for p in pts], [p[1] for p in pts]), res.iterations,
                       bracket=(res.rho1, res.rho2, res.rho_s), kappa=kappa,
                       zero_band=out["zero_band"], title=problem.name)
    return out


def _rho_upper_source(problem, args) -> str:
    """``command line``, ``file``, ``surfaces`` or ``grasp size`` (see UncertainGrasp)."""
    return "command line" if args.rho_upper is not None else problem.rho_upper_source()


def cmd_curve(args, spec) -> dict:
    import numpy as np

    from ..problem2 import solve_problem3

    problem = _load(spec)
    kappas = list(args.kappa or [])
    if args.kappa_range:
        lo, hi, num = args.kappa_range
        if not (num >= 2 and num == int(num)):
            raise InputError("kappa_range", "NUM must be an integer >= 2")
        kappas += list(np.linspace(lo, hi, int(num)))
    if not kappas:
        kappas = [1.0, 1.5, 2.0, 3.0, 5.0, 10.0, math.inf]
    res = solve_problem3(problem, kappas, args.rho_upper,
                         EPS_RHO if args.eps_rho is None else args.eps_rho, method=args.method,
                         root=args.root, rng=args.seed, with_critical=True,
                         progress=not args.quiet, margin=args.margin)
    out = res.to_dict(problem)
    if getattr(args, "plot", None):
        from ..report.plots import plot_curve

        resolved = out["critical_kappa_resolved"]
        out["plot"] = _plot_path(args, problem.name)
        plot_curve(out["plot"], res.kappa, res.rho_s,
                   critical=res.critical_kappa if resolved else None,
                   critical_beyond=None if resolved else out["kappa_resolution"],
                   title=problem.name)
    return out


def cmd_show(args, spec) -> dict:
    from pathlib import Path

    from ..grasp import check_kappa, check_rho
    from ..problem1 import solve_problem1
    from ..report.view import FORMATS, build_view, render

    kappa, rho = check_kappa(args.kappa, "kappa"), check_rho(args.rho, "rho")
    if Path(args.out).suffix.lower() not in FORMATS:
        raise InputError("out", f"unknown format {Path(args.out).suffix or '(none)'!r} "
                         f"(use one of {', '.join(FORMATS)})")
    problem = _load(spec)
    res = solve_problem1(problem, kappa, rho, method=args.method, rng=args.seed,
                         n_starts=args.starts)
    elev, azim = (None, None) if args.view is None else args.view
    path = render(build_view(problem, res), _plot_path(args, problem.name, attr="out"),
                  elev=elev, azim=azim, dpi=args.dpi)
    out = res.to_dict(problem)
    out["out"] = str(path)
    return out


def _plot_path(args, name: str, attr: str = "plot") -> str:
    """The output file; with several SPECs, ``-<name>`` goes before the suffix."""
    from pathlib import Path

    p = Path(getattr(args, attr))
    if len(args.spec) > 1:
        p = p.with_name(f"{p.stem}-{name or 'grasp'}{p.suffix}")
    return str(p)

# ---------------------------------------------------------------------------
# batch and plan (one run each, not one per SPEC)
# ---------------------------------------------------------------------------

def _settled(gripper, settle: bool):
    """The gripper argument, with ``settle`` set when ``--settle`` is given."""
    if not settle:
        return gripper
    import dataclasses

    from ..gripper import get_gripper
    return dataclasses.replace(get_gripper(gripper), settle=True)


def cmd_batch(args) -> int:
    """Run :func:`conegrasp.batch.batch`; print its summary (one JSON object with --json)."""
    from ..batch import batch

    res = batch(args.dataset, args.out, mesh_root=args.mesh_root, mesh=args.mesh,
                scores=args.scores, eps_rho=args.eps_rho, rho_upper=args.rho_upper,
                certify_time=args.certify_time, certify_budget=args.certify_budget,
                rho_method=args.rho_method, limit=args.limit, sample=args.sample,
                seed=args.seed, workers=args.workers,
                scheduler=args.scheduler, gripper=_settled(args.gripper, args.settle),
                contact=args.contact, mu=args.mu,
                normals=args.normals, chunk_size=args.chunk_size, progress=not args.quiet,
                repair=args.repair, retry_errors=args.retry_errors,
                allow_outside=args.allow_outside, wait=args.wait, grip_force=args.grip_force,
                mass=args.mass, density=args.density, gravity_direction=args.gravity_direction)
    d = res.as_dict()
    if args.json:
        print(json.dumps(jsonable(d)))
    else:
        print(f"{d['out']}: {d['scored']} scored, {d['misses']} misses, {d['errors']} errors "
              f"({d['skipped']} of {d['selected']} already done) in {d['time']:.1f} s "
              f"({d['rate']:.2f} grasps/s, {d['workers']} workers)"
              + (f"; {d['damaged']} damaged part files set aside" if d["damaged"] else "")
              + (f"; {d['retried']} error rows rescored" if d["retried"] else ""))
    return 0


# ---------------------------------------------------------------------------
# plan: the grasps of an object that tolerate the most (conegrasp.plan)
# ---------------------------------------------------------------------------

def cmd_plan(args) -> int:
    """Run :func:`conegrasp.plan.plan`; print the ranked grasps (one JSON object with --json)."""
    from ..plan import plan

    res = plan(args.object, args.out, gripper=args.gripper, fingers=args.fingers,
               contact=args.contact, mu=args.mu, mu_s=args.mu_s, n=args.n,
               n_candidates=args.candidates, time_limit=args.time_limit, seed=args.seed,
               workers=args.workers, emit_specs=args.emit_specs, progress=not args.quiet,
               certify_time=args.certify_time, units=args.units,
               rho_candidates=args.rho_candidates, refine_steps=args.refine_steps,
               show=args.show, screen=args.screen, objective=args.objective,
               fill_time=args.fill_time, rho_method=args.rho_method,
               rho_upper=args.rho_upper)
    d = res.to_dict()
    if args.json:
        print(json.dumps(jsonable(d)))
        return 0
    print(f"{d['out']}: {d['returned']} grasps from {d['candidates']} candidates "
          f"({d['force_closure']} force-closure, {d['rho_scored']} with rho^S, "
          f"{d['refined_steps']} refinement steps) in {d['time']:.1f} s"
          + (" (a phase ran out of its share of --time-limit)" if d["time_limit_hit"] else ""))
    for g in d["grasps"]:
        print(f"  {g['rank']:>2}  plan_score {_plan_num(g['plan_score'])} "
              f"({g['plan_score_source'] or 'screened only'})  rho_s {_plan_num(g['rho_s'])}  "
              f"rho_s_upper_certified {_plan_num(g['rho_s_upper_certified'])}  "
              f"zeta0 {_plan_num(g['zeta0'])}  mu_min {_plan_num(g['mu_min'])}"
              + (f"  {g['spec']}" if g["spec"] else ""))
    for p in d["pictures"]:
        print(f"  picture: {p}")
    return 0


def _plan_num(v) -> str:
    return "-" if v is None else f"{v:.6g}"


