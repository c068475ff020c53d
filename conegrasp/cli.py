"""The ``conegrasp`` command: a thin layer over the Python API.

    conegrasp check SPEC... [--kappa K] [--rho R] [--method M] [--json] [--exit-code]
    conegrasp tolerance SPEC... [--kappa K] [--rho-upper RU] [--eps-rho EPS] [--method M] [--root R]
                                [--json] [--exit-code] [--plot FILE]
    conegrasp curve SPEC... --kappa K1 K2 ... [--json] [--exit-code] [--plot FILE]
    conegrasp show SPEC [--rho R] [--kappa K] [--method M] [--view ELEV AZIM] --out FILE
    conegrasp reproduce [--out DIR] [--quick]
    conegrasp bench [...]
    conegrasp batch DATASET --out DIR [...]
    conegrasp plan OBJECT --out FILE [--gripper G | --fingers K] [--n N] [--time-limit S] [...]

SPEC is a built-in example (``wedge``, ``pipe``), a grasp file, or ``-`` (a YAML
or JSON grasp spec on standard input). Several SPECs give one result each (with
``--json`` one JSON object per line). Bad input exits with status 2 and one line
on stderr naming the field; results go to stdout (JSON with ``--json``),
progress to stderr.

Exit status: 0 success; 2 bad input; 3 internal error; 130 interrupted. With
``--exit-code`` (``check``, ``tolerance``, ``curve``, ``show``) the status
carries the verdict instead, as ``git diff --exit-code`` does: 0 force-closure,
1 not force-closure, 4 undecided (for ``tolerance``: 0 when ρ^S > 0, 1 when the
grasp is not force-closure even at ρ = 0, 4 otherwise; for ``curve``, each κ of
the curve is read as ``tolerance`` reads its one κ, and the curve is 1 when
some κ is 1 (a verified failure at ρ = 0 refutes "force-closure at every κ",
whatever the other points say), else 4 when some κ is 4, else 0: ρ^S(κ) > 0 at
every κ); with several SPECs the worst one counts (2 > 4 > 1 > 0).
``check --quiet`` prints nothing and implies ``--exit-code`` (as ``git diff
--quiet``); ``--quiet`` on ``tolerance`` and ``curve`` only silences the
progress on stderr.

Importing this module loads neither trimesh nor scipy: the parser is built
from constants, and each command imports what it uses.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

from .errors import ConegraspError, InputError
from .jsonable import jsonable

EXIT_FORCE_CLOSURE = 0
EXIT_NOT_FORCE_CLOSURE = 1
EXIT_INPUT = 2
EXIT_INTERNAL = 3
EXIT_UNDECIDED = 4

#: Algorithm-1 methods (the same tuple as :data:`conegrasp.problem1.METHODS`, kept here so that
#: building the parser imports no solver; a test checks that the two agree)
METHODS = ("decoupled", "nlp", "sample", "global")



class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors."""

    def error(self, message):
        print(f"conegrasp: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_INPUT)


def _float(name):
    def conv(text):
        try:
            return float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: not a number: {text!r}") from None
    return conv


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Show "(default: X)" after every option that has a meaningful default.

    Flags (default False) and options whose default is None (their help says
    what happens then) are left as written.
    """

    def _get_help_string(self, action):
        h = action.help or ""
        if ("%(default)" in h or "default" in h or action.default is None or action.default is False
                or action.default is argparse.SUPPRESS or not action.option_strings):
            return h
        return h + " (default: %(default)s)"


def _int(name, minimum, maximum=2 ** 63 - 1):
    def conv(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: not an integer: {text!r}") from None
        if v < minimum or v > maximum:
            cap = "" if maximum == 2 ** 63 - 1 else f" and <= {maximum} (the cap)"
            raise argparse.ArgumentTypeError(f"{name}: must be an integer >= {minimum}{cap}, "
                                             f"got {text}")
        return v
    return conv


def _starts(text):
    from .validate import MAX_STARTS   # validate imports numpy only

    return _int("starts", 1, MAX_STARTS)(text)


# Each result writes its own JSON object (``to_dict``): Problem1Result (check, show),
# Problem2Result (tolerance, both methods), CurveResult (curve).


# ---------------------------------------------------------------------------
# commands (one SPEC each; main() loops over the SPECs)
# ---------------------------------------------------------------------------

def _load(spec: str):
    """A grasp from SPEC: built-in example, file, or ``-`` (standard input)."""
    from .io import load_spec, load_spec_text

    if spec == "-":
        try:
            text = sys.stdin.read()
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError("spec", f"cannot read standard input: {exc.__class__.__name__}") from None
        return load_spec_text(text, name="stdin", base_dir=os.getcwd())
    return load_spec(spec)


def cmd_check(args, spec) -> dict:
    from .grasp import check_kappa, check_rho
    from .problem1 import solve_problem1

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

    from .proof import certify_regions

    if getattr(args, "time_limit", None) is not None and args.method != "global":
        limit = args.time_limit
    else:
        limit = args.certify_time
    pr = certify_regions(problem, res.rho, res.kappa, time_limit=limit)
    from .verdict import Verdict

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
    from .grasp import check_kappa
    from .problem2 import solve_problem2

    kappa = check_kappa(args.kappa, "kappa")
    problem = _load(spec)
    if args.method == "global":
        from .problem2 import solve_problem2_global

        if args.margin:
            raise InputError("margin", "a quality margin is not available with --method global; "
                             "use a local method")
        if args.plot:
            raise InputError("plot", "is not available with --method global (it has no "
                             "zeta*(rho) samples to draw); use a local method")

        eps = 1e-3 if args.eps_rho is None else args.eps_rho
        kw = {} if args.time_limit is None else {"total_time_limit": args.time_limit}
        res = solve_problem2_global(problem, kappa, args.rho_upper, eps, progress=not args.quiet,
                                    **kw)
        out = res.to_dict(problem)
        out["rho_upper_source"] = _rho_upper_source(problem, args)
        return out
    res = solve_problem2(problem, kappa, args.rho_upper,
                         1e-4 if args.eps_rho is None else args.eps_rho,
                         method=args.method, root=args.root, rng=args.seed,
                         progress=not args.quiet, margin=args.margin)
    certify = args.certify if args.certify is not None else problem.m == 2
    if certify and args.margin == 0:
        from .problem2 import certify_result

        certify_result(res, problem, time_limit=args.certify_time)
    out = res.to_dict(problem)
    out["rho_upper_source"] = _rho_upper_source(problem, args)
    if getattr(args, "plot", None):
        from .report.plots import plot_tolerance

        pts = sorted((r.rho, r.zeta_star) for r in res.results)
        out["plot"] = _plot_path(args, problem.name)
        plot_tolerance(out["plot"], [p[0] for p in pts], [p[1] for p in pts], res.iterations,
                       rho1=res.rho1, rho2=res.rho2, rho_s=res.rho_s, title=problem.name,
                       kappa=kappa, zero_band=out["zero_band"])
    return out


def _rho_upper_source(problem, args) -> str:
    """``command line``, ``file``, ``surfaces`` or ``grasp size`` (see UncertainGrasp)."""
    return "command line" if args.rho_upper is not None else problem.rho_upper_source()


def cmd_curve(args, spec) -> dict:
    import numpy as np

    from .problem2 import solve_problem3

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
                         1e-4 if args.eps_rho is None else args.eps_rho, method=args.method,
                         root=args.root, rng=args.seed, with_critical=True,
                         progress=not args.quiet, margin=args.margin)
    out = res.to_dict(problem)
    if getattr(args, "plot", None):
        from .report.plots import plot_curve

        resolved = out["critical_kappa_resolved"]
        out["plot"] = _plot_path(args, problem.name)
        plot_curve(out["plot"], res.kappa, res.rho_s,
                   critical=res.critical_kappa if resolved else None,
                   critical_beyond=None if resolved else out["kappa_resolution"],
                   title=problem.name)
    return out


def cmd_show(args, spec) -> dict:
    from pathlib import Path

    from .grasp import check_kappa, check_rho
    from .problem1 import solve_problem1
    from .report.view import FORMATS, build_view, render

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
# text output
# ---------------------------------------------------------------------------

def _fmt(x, spec=".6e"):
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    return format(x, spec)


def _num(x) -> str:
    """A parameter as given (κ, ρ, ε): up to 6 significant digits, inf spelled out."""
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    return "inf" if math.isinf(x) else f"{x:.6g}"


def _certified_text(d) -> str:
    """The parenthesis after the verdict: what the verdict rests on."""
    o = d["oracle"]
    if d["force_closure"] and d["rho"] == 0 and o["evidence"] == "forces" and o["verified"]:
        # ρ = 0: the contacts are fixed, and the oracle's forces at them are the proof
        return " (certified: fixed contacts at rho = 0, verified forces)"
    c = d.get("certificate")
    if c is not None and c["status"] == "proven":
        return " (proven for every placement of the regions)"
    if c is not None and c["status"] == "not force-closure":
        return " (certified: a verified witness of the proof's branching)"
    if d["certified"]:
        return " (certified)"
    if d["force_closure"]:
        return " (no worse placement found; not a proof over the regions)"
    if c is not None and d["force_closure"] is None:
        return f" (the proof over the regions stopped: {c['reason']})"
    return ""


def text_check(d) -> str:
    lines = [f"{d['spec']}: {d['verdict'].upper()}{_certified_text(d)}",
             f"  kappa = {_num(d['kappa'])}, rho = {_num(d['rho'])}, method = {d['method']}, "
             f"time = {d['time']:.3f} s",
             f"  zeta* = {_fmt(d['zeta_star'])}   bracket [{_fmt(d['zeta_star_lower'])}, "
             f"{_fmt(d['zeta_star_upper'])}]"]
    band = d.get("zero_band")
    if band is not None and abs(d["zeta_star"]) <= d.get("decision_band", band):
        lines.append(f"  |zeta*| is within the tolerance band {d['decision_band']:.1e}: a local "
                     "search cannot tell such a zeta* from 0, so the answer is undecided unless a "
                     "verified consistent twist proves not force-closure")
    lines += ["  u* = [" + " ".join(f"{v:+.5f}" for v in d["twist"]) + "]",
              "  worst placement r*:"]
    for c in d["per_contact"]:
        lines.append(f"    {c['name']:>4} {c['type']:<5} [" + " ".join(f"{v:9.4f}" for v in c["placed"])
                     + f"]  moved {c['displacement']:.4f}  zeta_i = {c['zeta_i']:+.4e}")
    o = d["oracle"]
    lines.append(f"  oracle at r*: {o['verdict']}, evidence = {o['evidence']}, verified = {o['verified']}")
    if o["evidence"] == "forces":
        lines.append(f"    wrench residual {o['wrench_residual']:.2e}, cone violation {o['cone_violation']:.2e}")
    elif o["evidence"] == "twist":
        lines.append(f"    min_i zeta_i(u) = {o['twist_margin']:+.3e} (>= 0: consistent motion)")
    c = d.get("certificate")
    if c is not None:
        line = (f"  proof over the regions: {c['status']} ({c['products']} products, "
                f"{c['solves']} SOCPs, {c['time']:.2f} s; evidence verified = {c['verified']})")
        if c.get("witness"):
            line += f"; witness moved {c['witness']['displacement']:.6g}"
        lines.append(line)
    if d.get("out"):
        lines.append(f"  view written to {d['out']}")
    return "\n".join(lines)


def text_tolerance(d) -> str:
    if d.get("method") == "global":
        lo, hi = d["rho_s_lower"], d["rho_s_upper_certified"]
        return (f"{d['spec']}: rho^S = {_fmt(d['rho_s'], '.6f')} (the proven lower end); "
                f"bracket [{_fmt(lo, '.6f')}, {_fmt(hi, '.6f')}], status: {d['status']}, "
                f"kappa = {_num(d['kappa'])}, time = {d['time']:.2f} s\n  proven: {d['proven']}")
    lines = [f"{d['spec']}: rho^S = {d['rho_s']:.4f}  (kappa = {_num(d['kappa'])}, "
             f"rho^U = {_num(d['rho_upper'])}, eps = {_num(d['eps_rho'])}, {d['status']}, "
             f"{d['evaluations']} runs of Algorithm 1, {d['time']:.2f} s)",
             f"  bracket [rho1, rho2] = [{d['rho1']:.6f}, {d['rho2']:.6f}]",
             f"  proven: {d['proven']}"]
    c = d.get("certificate")
    if c is not None:
        lines.append(f"  proof over the regions: {c['status']}, {c['time']:.2f} s "
                     f"({len(c['attempts'])} radii tried; evidence verified = {c['verified']})"
                     + (f"; upper/lower = {c['ratio']:.4f}" if c.get("ratio") else ""))
    if d.get("margin"):
        lines.insert(1, f"  quality margin: every placement keeps zeta* <= -{d['margin']:g} "
                        f"(rho^S(delta), delta = {d['margin']:g})")
    if d.get("undecided_from") is not None:
        lines.append(f"  undecided (counted as not force-closure) from rho = {d['undecided_from']:.6g}")
    if d.get("rho_upper_source") == "grasp size":
        lines.append("  note: rho^U came from the grasp size (every surface is unbounded; give "
                     "plane polygons, a mesh or --rho-upper for an object-based rho^U)")
    if d["iterations"]:
        dband = d.get("decision_band")
        lines.append("  loop    rho1      rho2      rho       zeta*        verdict at r*")
        near = False
        for it in d["iterations"]:
            z = it["zeta_star"]
            mark = ""
            if dband is not None and (abs(z) <= dband or it.get("verdict") == "undecided"):
                mark, near = "  (*)", True
            if it.get("margin_met") is False and it.get("verdict") == "force-closure":
                mark += f"  (zeta* > -{d['margin']:g}: margin not met)"
            lines.append(f"  {it['loop']:>4}  {it['rho1']:.4f}  {it['rho2']:.4f}  {it['rho']:.4f}  "
                         f"{z:+.4e}  {it.get('verdict', '-')}{mark}")
        lines.append("  a loop sets rho1 = rho only on a force-closure answer"
                     + (" with zeta* <= -delta" if d.get("margin") else "")
                     + "; not force-closure and undecided set rho2 = rho (undecided counts as "
                       "unsafe)")
        if near:
            lines.append(f"  (*) tolerance band: |zeta*| <= {dband:.1e}; a force-closure answer "
                         "there would be undecided, a verified twist still proves not force-closure")
    if d.get("plot"):
        lines.append(f"  plot written to {d['plot']}")
    return "\n".join(lines)


def text_curve(d) -> str:
    lines = [f"{d['spec']}: rho^S - kappa curve ({d['time']:.1f} s)", "    kappa      rho^S"]
    per = d.get("per_kappa") or [{}] * len(d["kappa"])
    for k, r, pk in zip(d["kappa"], d["rho_s"], per):
        st = pk.get("status")
        # how the search ended, when it is more than "the bracket closed" (e.g. why rho^S = 0)
        note = f"  ({st})" if st and st not in ("bisection", "secant") else ""
        lines.append(f"  {_num(k):>8}   {r:.4f}{note}")
    fc = {True: "yes", False: "no", None: "unknown"}[d["form_closure"]]
    lines.append(f"  form-closure (rho^S > 0 as kappa -> inf): {fc}")
    ck = d["critical_kappa"]
    ck = float(ck) if isinstance(ck, str) else ck   # JSON writes κ = ∞ as "inf"
    if ck is None:
        pass
    elif math.isinf(ck):
        lines.append("  the nominal grasp stays force-closure for every kappa")
    elif not d.get("critical_kappa_resolved", True):
        lines.append(f"  the nominal grasp stays force-closure up to kappa = "
                     f"{d['kappa_resolution']:.0e} at least: kappa_crit > {d['kappa_resolution']:.0e} "
                     f"(beyond solver resolution; the bisection stopped at {ck:.3g}, where mu0/kappa "
                     "is below what the oracle can tell from zero friction)")
    else:
        lines.append(f"  the nominal grasp stops being force-closure at kappa = {ck:.4f}")
    if d.get("plot"):
        lines.append(f"  plot written to {d['plot']}")
    return "\n".join(lines)


# ---------------------------------------------------------------------------
# batch: grasp datasets at scale (conegrasp.batch)
# ---------------------------------------------------------------------------

def add_batch_arguments(sub) -> None:
    """The ``batch`` subcommand's options."""
    sp = sub.add_parser("batch", help="score a grasp dataset (ACRONYM .h5, .npz/.csv poses, "
                        ".jsonl specs) into a Parquet directory, on a Dask cluster",
                        formatter_class=_HelpFormatter)
    sp.add_argument("dataset", help="ACRONYM .h5, .npz or .csv poses, or .jsonl grasp specs")
    sp.add_argument("--out", required=True, help="result directory (e.g. results.parquet); "
                    "a rerun skips grasps already there")
    sp.add_argument("--mesh-root", default=None, help="directory of the dataset's relative mesh path")
    sp.add_argument("--mesh", default=None, help="object mesh (overrides the dataset's)")
    sp.add_argument("--scores", default="zeta0,mu_min,rho_s",
                    help="comma list of zeta0, mu_min, rho_s, gravity")
    sp.add_argument("--grip-force", type=_float("grip_force"), default=70.0,
                    help="gravity: the gripper's force per pad, newtons (Franka hand: 70 N)")
    sp.add_argument("--mass", type=_float("mass"), default=None,
                    help="gravity: the object's mass, kg (default: the dataset's object/mass)")
    sp.add_argument("--density", type=_float("density"), default=None,
                    help="gravity: mass = density x mesh volume (kg per cubic length unit)")
    sp.add_argument("--gravity-direction", default=None, metavar="X,Y,Z",
                    help="gravity: one load direction in the object frame (default: the worst)")
    sp.add_argument("--eps-rho", type=_float("eps_rho"), default=None,
                    help="eps_rho of Algorithm 2, length units (default 1%% of the final rho^U)")
    sp.add_argument("--rho-upper", type=_float("rho_upper"), default=None,
                    help="cap on rho^U, length units (default 0.1 x object diagonal)")
    sp.add_argument("--certify-time", type=_float("certify_time"), default=2.0,
                    help="seconds per grasp for the proof of rho_s_certified (0: no proof)")
    g = sp.add_mutually_exclusive_group()
    g.add_argument("--limit", type=int, default=None, help="only the first N grasps")
    g.add_argument("--sample", type=int, default=None, help="a random subset of N grasps (--seed)")
    sp.add_argument("--seed", type=int, default=0, help="seed of --sample")
    sp.add_argument("--workers", type=int, default=None,
                    help="LocalCluster worker processes (default: one per core; 0: no Dask)")
    sp.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")
    sp.add_argument("--gripper", default="franka", help="preset (franka, franka-mm) or H,DEPTH,PAD")
    sp.add_argument("--contact", default="SFCe", help="contact model of the pads: SFCe or PCwF")
    sp.add_argument("--mu", type=_float("mu"), default=None, help="friction (default: the dataset's)")
    sp.add_argument("--normals", choices=("faces", "smooth"), default="faces", help="mesh normals")
    sp.add_argument("--chunk-size", type=int, default=None,
                    help="grasps per task (default 4 with rho_s, 64 without)")
    sp.add_argument("--repair", action="store_true",
                    help="set damaged part files of an earlier run aside and rescore their grasps")
    sp.add_argument("--retry-errors", action="store_true",
                    help="rescore the grasps whose rows of an earlier run are errors")
    sp.add_argument("--allow-outside", action="store_true",
                    help="follow a dataset's mesh path that leads outside --mesh-root")
    sp.add_argument("--wait", action="store_true",
                    help="when another batch writes to --out, wait for it instead of exiting 2")
    sp.add_argument("--json", action="store_true", help="print the run summary as JSON")
    sp.add_argument("--quiet", action="store_true", help="no progress on stderr")


def cmd_batch(args) -> int:
    """Run :func:`conegrasp.batch.batch`; print its summary (one JSON object with --json)."""
    from .batch import batch

    res = batch(args.dataset, args.out, mesh_root=args.mesh_root, mesh=args.mesh,
                scores=args.scores, eps_rho=args.eps_rho, rho_upper=args.rho_upper,
                certify_time=args.certify_time,
                limit=args.limit, sample=args.sample, seed=args.seed, workers=args.workers,
                scheduler=args.scheduler, gripper=args.gripper, contact=args.contact, mu=args.mu,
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

def add_plan_arguments(sub) -> None:
    """The ``plan`` subcommand's options."""
    sp = sub.add_parser("plan", help="find the grasps of an object with the largest proven "
                        "rho^S (parallel jaw or k fingertips)", formatter_class=_HelpFormatter)
    sp.add_argument("object", help="mesh file (closed; repaired as grasp files' meshes are) or "
                    "a grasp file with an object: mesh")
    sp.add_argument("--out", required=True, help="Parquet file of the ranked grasps")
    sp.add_argument("--gripper", default="franka", help="parallel-jaw preset (franka, franka-mm) "
                    "or H,DEPTH,PAD in the object's unit")
    sp.add_argument("--fingers", type=int, default=None, metavar="K",
                    help="plan K fingertip contacts (2..6) instead of the parallel jaw")
    sp.add_argument("--contact", default="SFCe", help="contact model: SFCe or PCwF (fingertips "
                    "also SFCl)")
    sp.add_argument("--mu", type=_float("mu"), default=0.5, help="friction mu0")
    sp.add_argument("--mu-s", type=_float("mu_s"), default=None,
                    help="torsional friction of a full pad, length units (default (2/3) mu a)")
    sp.add_argument("--n", type=int, default=10, help="grasps returned")
    sp.add_argument("--candidates", type=int, default=300, help="candidates generated and screened")
    sp.add_argument("--rho-candidates", type=int, default=40,
                    help="screened candidates scored for rho^S with its proof (at most)")
    sp.add_argument("--refine-steps", type=int, default=6,
                    help="local-search steps per refined grasp (the best 3; 0: no refinement)")
    sp.add_argument("--time-limit", type=_float("time_limit"), default=60.0,
                    help="seconds for the whole run")
    sp.add_argument("--certify-time", type=_float("certify_time"), default=2.0,
                    help="seconds per grasp for the proof of rho_s_certified (0: no proof)")
    sp.add_argument("--seed", type=int, default=0, help="seed of every random draw")
    sp.add_argument("--workers", type=int, default=0,
                    help="Dask LocalCluster worker processes for the scoring (0: no Dask)")
    sp.add_argument("--emit-specs", default=None, metavar="DIR",
                    help="write one grasp file per returned grasp into DIR")
    sp.add_argument("--units", default=None, help="unit of a mesh file's lengths (default the "
                    "gripper's: m for franka, mm for franka-mm)")
    sp.add_argument("--show", type=int, default=0, metavar="N",
                    help="pictures of the top N grasps (PNG beside --out; needs the [view] extra)")
    sp.add_argument("--screen", choices=("fast", "oracle"), default="fast",
                    help="screening scorer: the fast two-contact screening or the oracle")
    sp.add_argument("--objective", choices=("absolute", "relative"), default="absolute",
                    help="plan_score: the proven rho^S, or rho^S / L (L half the pads' distance)")
    sp.add_argument("--json", action="store_true", help="print the summary as JSON")
    sp.add_argument("--quiet", action="store_true", help="no progress on stderr")


def cmd_plan(args) -> int:
    """Run :func:`conegrasp.plan.plan`; print the ranked grasps (one JSON object with --json)."""
    from .plan import plan

    res = plan(args.object, args.out, gripper=args.gripper, fingers=args.fingers,
               contact=args.contact, mu=args.mu, mu_s=args.mu_s, n=args.n,
               n_candidates=args.candidates, time_limit=args.time_limit, seed=args.seed,
               workers=args.workers, emit_specs=args.emit_specs, progress=not args.quiet,
               certify_time=args.certify_time, units=args.units,
               rho_candidates=args.rho_candidates, refine_steps=args.refine_steps,
               show=args.show, screen=args.screen, objective=args.objective)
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


# ---------------------------------------------------------------------------
# entry point
# ---------------------------------------------------------------------------

def _version() -> str:
    from . import __version__

    return __version__


def _command(argv) -> str | None:
    """The subcommand named in argv (the top level takes flags only)."""
    for a in argv:
        if a == "--":
            return None
        if not a.startswith("-"):
            return a
    return None


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``conegrasp`` parser.

    ``reproduce`` and ``bench`` declare their options in their own modules,
    which import the solvers; they are attached only when ``command`` names
    them, so that ``conegrasp --help`` and the other commands stay light.
    """
    fmt = _HelpFormatter
    p = _Parser(prog="conegrasp", description="Force-closure analysis under friction and "
                "contact-position uncertainty (Zheng & Qian).", formatter_class=fmt,
                epilog="SPEC: a built-in example (wedge, pipe), a grasp file (YAML/JSON) or - "
                "(a grasp spec on standard input). Exit status: 0 success, 2 bad input, "
                "3 internal error; with --exit-code 0 force-closure, 1 not, 4 undecided "
                "(curve: 1 if some kappa is not force-closure at rho = 0, else 4 if some is "
                "undecided, else 0). "
                "zeta* is in the grasp file's length unit and its value depends on the "
                "unit and on the coordinate origin (torques are taken about it); only its sign, "
                "the verdict, does not. check --json adds quality_normalized: zeta* with lengths "
                "measured from the contacts' centroid in units of their size, comparable "
                "across objects and units.")
    p.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    p.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = p.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")

    def common(sp, kappa=True, many=True):
        if many:
            sp.add_argument("spec", nargs="+", metavar="SPEC",
                            help="built-in example (wedge, pipe), grasp file (YAML/JSON), or - "
                            "for standard input; several give one result each")
        else:
            sp.add_argument("spec", nargs=1, metavar="SPEC",
                            help="built-in example (wedge, pipe), grasp file (YAML/JSON), or -")
        if kappa:
            sp.add_argument("--kappa", type=_float("kappa"), default=1.0,
                            help="friction reduction rate kappa >= 1 (inf: frictionless)")
        sp.add_argument("--json", action="store_true",
                        help="print JSON on stdout (one object per line with several SPECs)"
                        if many else "print JSON on stdout (the check object with 'out', the "
                        "file written)")
        sp.add_argument("--seed", type=_int("seed", 0), default=0,
                        help="seed of the random starts (an integer >= 0)")

    def method(sp):
        sp.add_argument("--method", choices=METHODS, default="decoupled",
                        help="Algorithm 1: decoupled (block ascent, exact per-contact SOCPs), nlp "
                        "(the paper's NLP, multistart SLSQP), sample (region sampling + oracle), "
                        "global (SCIP: certified bounds)")

    def exit_code(sp, hlp="exit status carries the verdict: 0 force-closure, 1 not, 4 undecided"):
        sp.add_argument("--exit-code", action="store_true", help=hlp)

    sc = sub.add_parser("check", formatter_class=fmt,
                        help="Problem 1 (Algorithm 1): force-closure for every placement within rho?")
    common(sc)
    sc.add_argument("--rho", type=_float("rho"), default=0.0,
                    help="contact-region radius rho >= 0 (length units)")
    method(sc)
    sc.add_argument("--starts", type=_starts, default=None,
                    help="number of local searches, >= 1 (default 8 for decoupled, 24 for nlp)")
    sc.add_argument("--progress", action="store_true", help="one line per local search on stderr")
    sc.add_argument("--time-limit", type=_float("time_limit"), default=None,
                    help="seconds for --method global (SCIP; default 120)")
    sc.add_argument("--certify", action=argparse.BooleanOptionalAction, default=False,
                    help="prove the answer over whole regions (conegrasp.proof: branch and bound "
                         "over products of pieces; planes and meshes)")
    sc.add_argument("--certify-time", type=_float("certify_time"), default=30.0,
                    help="seconds for the proof of --certify")
    exit_code(sc)
    sc.add_argument("--quiet", "-q", action="store_true",
                    help="print nothing; the exit status carries the verdict (implies --exit-code, "
                    "as git diff --quiet)")

    for name, hlp in (("tolerance", "Problem 2 (Algorithm 2): rho^S for a given kappa"),
                      ("curve", "Problem 3 (Algorithm 3): the rho^S - kappa curve")):
        st = sub.add_parser(name, help=hlp, formatter_class=fmt)
        common(st, kappa=(name == "tolerance"))
        if name == "curve":
            st.add_argument("--kappa", type=_float("kappa"), nargs="+",
                            help="reduction rates (inf allowed; default 1 1.5 2 3 5 10 inf)")
            st.add_argument("--kappa-range", type=_float("kappa_range"), nargs=3,
                            metavar=("START", "STOP", "NUM"), help="NUM evenly spaced rates")
        st.add_argument("--rho-upper", type=_float("rho_upper"), default=None,
                        help="rho^U (default: the example's, else the regular bound)")
        st.add_argument("--eps-rho", type=_float("eps_rho"), default=None, metavar="EPS",
                        help="eps_rho of Algorithm 2, the final bracket width, length units "
                             "(default 1e-4; 1e-3 for --method global)")
        st.add_argument("--tol", dest="eps_rho", type=_float("eps_rho"), default=argparse.SUPPRESS,
                        help=argparse.SUPPRESS)   # the former name of --eps-rho
        method(st)
        st.add_argument("--root", choices=("bisection", "secant"), default="bisection",
                        help="bisection (the paper's Algorithm 2) or the faster secant search")
        st.add_argument("--margin", type=_float("margin"), default=0.0, metavar="DELTA",
                        help="quality margin: the largest radius at which every placement keeps "
                             "zeta* <= -DELTA (default 0, the paper's rho^S)")
        if name == "tolerance":
            st.add_argument("--certify", action=argparse.BooleanOptionalAction, default=None,
                            help="prove a lower end of rho^S over whole regions "
                                 "(rho_s_lower_certified; default: on for two-contact grasps, "
                                 "where it is cheap, off otherwise)")
            st.add_argument("--certify-time", type=_float("certify_time"), default=10.0,
                            help="seconds for the proof of --certify")
            st.add_argument("--time-limit", type=_float("time_limit"), default=None,
                            help="seconds for the whole certified bracket (--method global; "
                                 "default 600)")
        st.add_argument("--quiet", action="store_true", help="no progress on stderr")
        st.add_argument("--plot", metavar="FILE", default=None,
                        help=("zeta*(rho) with the loops and the bracket" if name == "tolerance"
                              else "rho^S(kappa) with the form-closure limit and kappa_crit")
                        + " (.png/.pdf/.svg; with several SPECs FILE-<name>.png)")
        if name == "tolerance":
            exit_code(st)
        else:
            exit_code(st, "exit status carries the verdict over the curve: 1 if some kappa is not "
                      "force-closure even at rho = 0 (verified), else 4 if some kappa has rho^S = 0 "
                      "without a verified failure (undecided), else 0 (rho^S > 0 at every kappa)")

    ss = sub.add_parser("show", formatter_class=fmt,
                        help="3D view of a grasp: regions, worst placement r*, cones at r*, u*")
    common(ss, many=False)
    ss.add_argument("--rho", type=_float("rho"), default=0.0,
                    help="contact-region radius rho >= 0 (length units)")
    method(ss)
    ss.add_argument("--starts", type=_starts, default=None,
                    help="number of local searches (default 8 for decoupled, 24 for nlp)")
    ss.add_argument("--out", required=True, metavar="FILE",
                    help="output file: .png, .pdf, .svg (matplotlib) or .glb, .ply (3D scene)")
    ss.add_argument("--view", type=_float("view"), nargs=2, metavar=("ELEV", "AZIM"), default=None,
                    help="camera elevation and azimuth in degrees (default 22 -58; images only)")
    ss.add_argument("--dpi", type=int, default=200, help="resolution of .png output")
    exit_code(ss)

    rhelp = "regenerate the paper's tables and figures with a report"
    bhelp = "benchmarks (oracle, Algorithms 1 and 2) against baselines"
    if command == "reproduce":
        from .report.reproduce import add_arguments as reproduce_arguments

        reproduce_arguments(sub.add_parser("reproduce", help=rhelp, formatter_class=fmt))
    else:
        sub.add_parser("reproduce", help=rhelp)
    if command == "bench":
        from .report.bench import add_arguments as bench_arguments

        bench_arguments(sub.add_parser("bench", help=bhelp, formatter_class=fmt))
    else:
        sub.add_parser("bench", help=bhelp)
    add_batch_arguments(sub)
    add_plan_arguments(sub)
    for sp in set(sub.choices.values()):   # also after the subcommand: check FILE --debug
        sp.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show tracebacks of internal errors")
    return p


def verdict_code(command: str, d: dict) -> int:
    """The ``--exit-code`` status of one result (see the module docstring).

    ``curve``: each entry of ``per_kappa`` is read as a ``tolerance`` result;
    one verified failure at ρ = 0 (1) decides the curve, since it refutes the
    claim "force-closure at every κ of the curve"; otherwise an undecided κ
    (4) leaves the curve undecided; 0 only when ρ^S > 0 at every κ.
    """
    if command == "curve":
        codes = {verdict_code("tolerance", r) for r in d["per_kappa"]}
        for c in (EXIT_NOT_FORCE_CLOSURE, EXIT_UNDECIDED):
            if c in codes:
                return c
        return EXIT_FORCE_CLOSURE if codes else EXIT_UNDECIDED
    if command == "tolerance":
        if d.get("method") == "global":
            lo, hi = d.get("rho_s_lower") or 0.0, d.get("rho_s_upper_certified")
            return (EXIT_FORCE_CLOSURE if lo > 0 else EXIT_NOT_FORCE_CLOSURE if hi == 0
                    else EXIT_UNDECIDED)
        if d["rho_s"] > 0:
            return EXIT_FORCE_CLOSURE
        if str(d.get("status", "")).startswith("not force-closure"):
            return EXIT_NOT_FORCE_CLOSURE
        return EXIT_UNDECIDED
    fc = d.get("force_closure")
    return {True: EXIT_FORCE_CLOSURE, False: EXIT_NOT_FORCE_CLOSURE}.get(fc, EXIT_UNDECIDED)


#: precedence of exit statuses when several SPECs ran: the first present wins
_WORST = (EXIT_INTERNAL, EXIT_INPUT, EXIT_UNDECIDED, EXIT_NOT_FORCE_CLOSURE, EXIT_FORCE_CLOSURE)


def _emit(text: str) -> bool:
    """Print to stdout; False when the reader went away (e.g. piped into `head`)."""
    try:
        print(text)
        sys.stdout.flush()
        return True
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return False


def _one_line(exc: BaseException) -> str:
    """``Class: first line of the message`` of an unexpected exception."""
    text = str(exc).strip().splitlines()
    return f"{exc.__class__.__name__}: {text[0]}" if text else exc.__class__.__name__


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(_command(argv))
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help/--version (0) or a one-line usage error (2)
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help()
        return EXIT_INPUT
    try:
        from .extras import for_command
        for_command(args)  # a missing optional dependency: one line naming the extra, exit 2
        if args.command == "reproduce":
            from .report.reproduce import run as reproduce_run
            return int(reproduce_run(args) or 0)
        if args.command == "bench":
            from .report.bench import execute as bench_execute
            return int(bench_execute(args) or 0)
        if args.command == "batch":
            return cmd_batch(args)
        if args.command == "plan":
            return cmd_plan(args)
    except ConegraspError as exc:
        print(f"conegrasp: error: {(str(exc).splitlines() or [''])[0]}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("conegrasp: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. piped into `head`: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except Exception as exc:  # never a traceback for users
        if args.debug:
            raise
        print(f"conegrasp: internal error: {_one_line(exc)} (rerun with --debug)", file=sys.stderr)
        return EXIT_INTERNAL
    cmd, text = {"check": (cmd_check, text_check), "tolerance": (cmd_tolerance, text_tolerance),
                 "curve": (cmd_curve, text_curve), "show": (cmd_show, text_check)}[args.command]
    specs = list(args.spec)
    quiet_out = args.command == "check" and args.quiet
    want_code = quiet_out or getattr(args, "exit_code", False)
    if specs.count("-") > 1:
        print("conegrasp: error: spec: '-' (standard input) may be given once", file=sys.stderr)
        return EXIT_INPUT
    codes = []
    for k, spec in enumerate(specs):
        prefix = f"{spec}: " if len(specs) > 1 else ""
        try:
            from .numerics import stdout_to_stderr

            with stdout_to_stderr():    # solver chatter never reaches the results' stream
                out = cmd(args, spec)
        except ConegraspError as exc:
            print(f"conegrasp: error: {prefix}{exc}", file=sys.stderr)
            codes.append(EXIT_INPUT)
            continue
        except KeyboardInterrupt:
            print("conegrasp: interrupted", file=sys.stderr)
            return 130
        except Exception as exc:  # never a traceback for users
            if args.debug:
                raise
            print(f"conegrasp: internal error: {prefix}{_one_line(exc)} "
                  "(rerun with --debug)", file=sys.stderr)
            codes.append(EXIT_INTERNAL)
            continue
        codes.append(verdict_code(args.command, out) if want_code else 0)
        if quiet_out:
            continue
        if args.json:
            body = json.dumps(jsonable(out), indent=None if len(specs) > 1 else 2)
        else:
            body = text(out) + ("\n" if len(specs) > 1 and k < len(specs) - 1 else "")
        if not _emit(body):
            return 1
    return next(c for c in _WORST if c in codes)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
