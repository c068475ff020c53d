"""The ``conegrasp`` command: a thin layer over the Python API.

    conegrasp check SPEC [--kappa K] [--rho R] [--method M] [--json]
    conegrasp tolerance SPEC [--kappa K] [--rho-upper RU] [--tol T] [--method M] [--root R] [--json]
    conegrasp curve SPEC --kappa K1 K2 ... [--json]
    conegrasp reproduce [--out DIR] [--quick]
    conegrasp bench [...]
    conegrasp batch DATASET --out DIR [...]

SPEC is a built-in example (``wedge``, ``pipe``) or a grasp file. Bad input
exits with status 2 and one line on stderr naming the field; results go to
stdout (JSON with ``--json``), progress to stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

from .errors import ConegraspError, InputError

EXIT_INPUT = 2
EXIT_INTERNAL = 3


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


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        x = float(x)
        if math.isnan(x):
            return None
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return x
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


# ---------------------------------------------------------------------------
# result → dict
# ---------------------------------------------------------------------------

def problem1_dict(problem, res) -> dict:
    """JSON-ready view of a :class:`~conegrasp.search.Problem1Result`."""
    ver = res.verify(problem)
    cert = ver["certificate"]
    g = problem.grasp
    mu, mu_s = g.friction(res.kappa)
    from .contacts import margins
    zi = margins(res.twist, res.placement, res.normals, g.codes, mu, mu_s)
    per = []
    for i, c in enumerate(g.contacts):
        per.append({"name": c.name, "type": c.type.value, "planned": c.position,
                    "placed": res.placement[i], "normal": res.normals[i],
                    "displacement": float(np.linalg.norm(res.placement[i] - c.position)),
                    "zeta_i": float(zi[i]),
                    "in_region": bool(ver["per_contact"][i])})
    out = {
        "spec": problem.name,
        "force_closure": res.force_closure,
        "verdict": res.verdict,
        "certified": res.certified,
        "zeta_star": res.zeta_star,
        "zeta_star_lower": res.zeta_lower,
        "zeta_star_upper": None if math.isinf(res.zeta_upper) else res.zeta_upper,
        "twist": res.twist,
        "contacts": res.placement,
        "normals": res.normals,
        "kappa": res.kappa,
        "rho": res.rho,
        "method": res.method,
        "time": res.time,
        "starts": res.starts,
        "per_contact": per,
        "oracle": {
            "verdict": res.oracle.verdict,
            "zeta_star": res.oracle.zeta_star,
            "zeta_lower": res.oracle.zeta_lower,
            "zeta_upper": res.oracle.zeta_upper,
            "closure_margin": res.oracle.closure_margin,
            "status": res.oracle.status,
            "evidence": cert.kind,
            "verified": cert.ok,
            "wrench_residual": cert.wrench_residual,
            "cone_violation": cert.cone_violation,
            "twist_margin": cert.twist_margin,
            "forces": res.oracle.forces,
        },
        "placements_in_regions": ver["placements_in_regions"],
    }
    out.update({k: v for k, v in res.extra.items() if k not in out})
    return out


def problem2_dict(problem, res) -> dict:
    out = {
        "spec": problem.name, "rho_s": res.rho_s, "rho1": res.rho1, "rho2": res.rho2,
        "kappa": res.kappa, "rho_upper": res.rho_upper, "eps_rho": res.eps_rho,
        "method": res.method, "root": res.status, "status": res.status,
        "zeta_star_at_0": res.zeta0, "zeta_star_at_rho_upper": res.zeta_upper,
        "iterations": res.iterations, "evaluations": res.evaluations, "time": res.time,
    }
    if res.witness is not None:
        out["witness"] = {"rho": res.witness.rho, "zeta_star": res.witness.zeta_star,
                          "twist": res.witness.twist, "contacts": res.witness.placement,
                          "verified": res.witness.oracle.verify().ok}
    return out


# ---------------------------------------------------------------------------
# commands
# ---------------------------------------------------------------------------

def _load(args):
    from .io import load_spec
    return load_spec(args.spec)


def cmd_check(args) -> dict:
    from .grasp import check_kappa, check_rho
    from .search import solve_problem1

    kappa, rho = check_kappa(args.kappa, "kappa"), check_rho(args.rho, "rho")
    problem = _load(args)
    res = solve_problem1(problem, kappa, rho, method=args.method, rng=args.seed,
                         n_starts=args.starts, progress=args.progress)
    return problem1_dict(problem, res)


def cmd_tolerance(args) -> dict:
    from .grasp import check_kappa
    from .tolerance import solve_problem2

    kappa = check_kappa(args.kappa, "kappa")
    problem = _load(args)
    if args.method == "global":
        from .bounds import solve_problem2_global

        eps = 1e-3 if args.tol is None else args.tol
        res = solve_problem2_global(problem, kappa, args.rho_upper, eps, progress=not args.quiet)
        return {"spec": problem.name, "kappa": kappa, "method": "global", "rho_s": res.rho_s,
                "rho_s_lower": res.rho_s_lower, "rho_s_upper": res.rho_s_upper,
                "width": res.rho_s_upper - res.rho_s_lower, "rho_upper": res.rho_upper,
                "eps_rho": res.eps_rho, "status": res.status, "iterations": res.iterations,
                "time": res.time}
    res = solve_problem2(problem, kappa, args.rho_upper, 1e-4 if args.tol is None else args.tol,
                         method=args.method,
                         root=args.root, rng=args.seed, progress=not args.quiet)
    return problem2_dict(problem, res)


def cmd_curve(args) -> dict:
    from .tolerance import solve_problem3

    problem = _load(args)
    kappas = list(args.kappa or [])
    if args.kappa_range:
        lo, hi, num = args.kappa_range
        if not (num >= 2 and num == int(num)):
            raise InputError("kappa_range", "NUM must be an integer >= 2")
        kappas += list(np.linspace(lo, hi, int(num)))
    if not kappas:
        kappas = [1.0, 1.5, 2.0, 3.0, 5.0, 10.0, math.inf]
    res = solve_problem3(problem, kappas, args.rho_upper, 1e-4 if args.tol is None else args.tol,
                         method=args.method,
                         root=args.root, rng=args.seed, with_critical=True,
                         progress=not args.quiet)
    return {"spec": problem.name, "kappa": res.kappa, "rho_s": res.rho_s,
            "form_closure": res.form_closure, "critical_kappa": res.critical_kappa,
            "method": args.method, "time": res.time,
            "per_kappa": [{"kappa": r.kappa, "rho_s": r.rho_s, "rho1": r.rho1, "rho2": r.rho2,
                           "status": r.status, "evaluations": r.evaluations, "time": r.time}
                          for r in res.per_kappa]}


# ---------------------------------------------------------------------------
# text output
# ---------------------------------------------------------------------------

def _fmt(x, spec=".6e"):
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    return format(x, spec)


def text_check(d) -> str:
    lines = [f"{d['spec']}: {d['verdict'].upper()}"
             f"{' (certified)' if d['certified'] else ' (no worse placement found; not a proof over the regions)' if d['force_closure'] else ''}",
             f"  kappa = {d['kappa']}, rho = {d['rho']}, method = {d['method']}, time = {d['time']:.3f} s",
             f"  zeta* = {_fmt(d['zeta_star'])}   bracket [{_fmt(d['zeta_star_lower'])}, {_fmt(d['zeta_star_upper'])}]",
             "  u* = [" + " ".join(f"{v:+.5f}" for v in d["twist"]) + "]",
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
    return "\n".join(lines)


def text_tolerance(d) -> str:
    if d.get("method") == "global":
        return (f"{d['spec']}: rho^S in [{d['rho_s_lower']:.6f}, {d['rho_s_upper']:.6f}] (certified: "
                f"force-closure proven below, verified witness at the top; {d['status']}), "
                f"kappa = {d['kappa']}, time = {d['time']:.2f} s")
    lines = [f"{d['spec']}: rho^S = {d['rho_s']:.4f}  (kappa = {d['kappa']}, rho^U = {d['rho_upper']}, "
             f"eps = {d['eps_rho']}, {d['status']}, {d['evaluations']} runs of Algorithm 1, {d['time']:.2f} s)"]
    if d["iterations"]:
        lines.append("  loop    rho1      rho2      rho       zeta*")
        for it in d["iterations"]:
            lines.append(f"  {it['loop']:>4}  {it['rho1']:.4f}  {it['rho2']:.4f}  {it['rho']:.4f}  {it['zeta_star']:+.4e}")
    return "\n".join(lines)


def text_curve(d) -> str:
    lines = [f"{d['spec']}: rho^S - kappa curve ({d['time']:.1f} s)", "    kappa      rho^S"]
    for k, r in zip(d["kappa"], d["rho_s"]):
        lines.append(f"  {k!s:>8}   {r:.4f}")
    fc = {True: "yes", False: "no", None: "unknown"}[d["form_closure"]]
    lines.append(f"  form-closure (rho^S > 0 as kappa -> inf): {fc}")
    ck = d["critical_kappa"]
    lines.append("  the nominal grasp stays force-closure for every kappa" if ck == math.inf else
                 f"  the nominal grasp stops being force-closure at kappa = {ck:.6f}")
    return "\n".join(lines)


# ---------------------------------------------------------------------------
# batch: grasp datasets at scale (conegrasp.batch)
# ---------------------------------------------------------------------------

def add_batch_arguments(sub) -> None:
    """The ``batch`` subcommand's options."""
    sp = sub.add_parser("batch", help="score a grasp dataset (ACRONYM .h5, .npz/.csv poses, "
                        ".jsonl specs) into a Parquet directory, on a Dask cluster")
    sp.add_argument("dataset", help="ACRONYM .h5, .npz or .csv poses, or .jsonl grasp specs")
    sp.add_argument("--out", required=True, help="result directory (e.g. results.parquet); "
                    "a rerun skips grasps already there")
    sp.add_argument("--mesh-root", default=None, help="directory of the dataset's relative mesh path")
    sp.add_argument("--mesh", default=None, help="object mesh (overrides the dataset's)")
    sp.add_argument("--scores", default="zeta0,mu_min,rho_s", help="comma list of zeta0, mu_min, rho_s")
    sp.add_argument("--eps-rho", type=_float("eps_rho"), default=None,
                    help="eps_rho of Algorithm 2, length units (default 1%% of the final rho^U)")
    sp.add_argument("--rho-upper", type=_float("rho_upper"), default=None,
                    help="cap on rho^U, length units (default 0.1 x object diagonal)")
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
    sp.add_argument("--chunk-size", type=int, default=None, help="grasps per task")
    sp.add_argument("--json", action="store_true", help="print the run summary as JSON")
    sp.add_argument("--quiet", action="store_true", help="no progress on stderr")


def cmd_batch(args) -> int:
    """Run :func:`conegrasp.batch.batch`; print its summary (one JSON object with --json)."""
    from .batch import batch

    res = batch(args.dataset, args.out, mesh_root=args.mesh_root, mesh=args.mesh,
                scores=args.scores, eps_rho=args.eps_rho, rho_upper=args.rho_upper,
                limit=args.limit, sample=args.sample, seed=args.seed, workers=args.workers,
                scheduler=args.scheduler, gripper=args.gripper, contact=args.contact, mu=args.mu,
                normals=args.normals, chunk_size=args.chunk_size, progress=not args.quiet)
    d = res.as_dict()
    if args.json:
        print(json.dumps(_jsonable(d)))
    else:
        print(f"{d['out']}: {d['scored']} scored, {d['misses']} misses, {d['errors']} errors "
              f"({d['skipped']} of {d['selected']} already done) in {d['time']:.1f} s "
              f"({d['rate']:.2f} grasps/s, {d['workers']} workers)")
    return 0


# ---------------------------------------------------------------------------
# entry point
# ---------------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    from .search import METHODS

    p = _Parser(prog="conegrasp", description="Force-closure analysis under friction and "
                "contact-position uncertainty (Zheng & Qian).")
    p.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)

    def common(sp, kappa=True):
        sp.add_argument("spec", help="built-in example (wedge, pipe) or grasp file (YAML/JSON)")
        if kappa:
            sp.add_argument("--kappa", type=_float("kappa"), default=1.0,
                            help="friction reduction rate kappa >= 1 (inf: frictionless)")
        sp.add_argument("--json", action="store_true", help="print JSON on stdout")
        sp.add_argument("--seed", type=int, default=0, help="seed of the random starts")
        sp.add_argument("--quiet", action="store_true", help="no progress on stderr")

    sc = sub.add_parser("check", help="Problem 1 (Algorithm 1): force-closure for every placement within rho?")
    common(sc)
    sc.add_argument("--rho", type=_float("rho"), default=0.0, help="contact-region radius rho >= 0")
    sc.add_argument("--method", choices=METHODS, default="decoupled")
    sc.add_argument("--starts", type=int, default=None, help="number of local searches")
    sc.add_argument("--progress", action="store_true", help="one line per local search on stderr")

    for name, hlp in (("tolerance", "Problem 2 (Algorithm 2): rho^S for a given kappa"),
                      ("curve", "Problem 3 (Algorithm 3): the rho^S - kappa curve")):
        st = sub.add_parser(name, help=hlp)
        common(st, kappa=(name == "tolerance"))
        if name == "curve":
            st.add_argument("--kappa", type=_float("kappa"), nargs="+",
                            help="reduction rates (inf allowed)")
            st.add_argument("--kappa-range", type=_float("kappa_range"), nargs=3,
                            metavar=("START", "STOP", "NUM"), help="NUM evenly spaced rates")
        st.add_argument("--rho-upper", type=_float("rho_upper"), default=None,
                        help="rho^U (default: the example's, else the regular bound)")
        st.add_argument("--tol", type=_float("tol"), default=None,
                        help="eps_rho, the bracket width (default 1e-4; 1e-3 for --method global)")
        st.add_argument("--method", choices=METHODS, default="decoupled")
        st.add_argument("--root", choices=("bisection", "secant"), default="bisection",
                        help="bisection (the paper's Algorithm 2) or the faster secant search")

    from .reproduce import add_arguments as reproduce_arguments

    reproduce_arguments(sub.add_parser("reproduce", help="regenerate the paper's tables and "
                                       "figures with a report"))

    sb = sub.add_parser("bench", help="benchmarks (oracle, Algorithms 1 and 2) against baselines")
    sb.add_argument("rest", nargs=argparse.REMAINDER)
    add_batch_arguments(sub)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or a one-line usage error (2)
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help()
        return EXIT_INPUT
    try:
        if args.command == "reproduce":
            from .reproduce import run as reproduce_run
            return int(reproduce_run(args) or 0)
        if args.command == "bench":
            from .bench import main as bench_main
            return int(bench_main(args.rest) or 0)
        if args.command == "batch":
            return cmd_batch(args)
        cmd = {"check": (cmd_check, text_check), "tolerance": (cmd_tolerance, text_tolerance),
               "curve": (cmd_curve, text_curve)}[args.command]
        out = cmd[0](args)
    except ConegraspError as exc:
        print(f"conegrasp: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("conegrasp: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # never a traceback for users
        if args.debug:
            raise
        print(f"conegrasp: internal error: {exc.__class__.__name__}: {exc} (rerun with --debug)",
              file=sys.stderr)
        return EXIT_INTERNAL
    try:
        print(json.dumps(_jsonable(out), indent=2) if args.json else cmd[1](out))
        sys.stdout.flush()
    except BrokenPipeError:  # e.g. piped into `head`: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
