"""The ``conegrasp`` parser: one function per subcommand's options.

Importing this module loads neither trimesh nor scipy: the parser is built from constants;
``reproduce`` and ``bench`` declare their options in their own modules, attached only when
the command line names them.
"""

from __future__ import annotations

import argparse
import sys

from .status import EXIT_INPUT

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
    from ..validate import MAX_STARTS   # validate imports numpy only

    return _int("starts", 1, MAX_STARTS)(text)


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
                    help="at most these seconds per grasp for the proof of rho_s_certified "
                         "(0: no proof)")
    sp.add_argument("--certify-budget", choices=("search", "fixed"), default="search",
                    help="search: each proof gets the time its grasp's rho^S search took "
                         "(at least 0.5 s, at most --certify-time); fixed: --certify-time")
    sp.add_argument("--rho-method", choices=("local", "bracket"), default="local",
                    help="local: rho_s by Algorithm 2, then its proof; bracket: two soft pads' "
                         "rho_s proven at Nguyen's radius with a witness within 1%% above it "
                         "(no Algorithm 2 where that closes; faster)")
    sp.add_argument("--settle", action="store_true",
                    help="score the contacts where the squeeze leaves the free object, not "
                         "where the pads first touch (slower; conegrasp.settle)")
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
    sp.add_argument("--rho-method", choices=("bracket", "local"), default="bracket",
                    help="bracket: two pads' rho^S proven at Nguyen's radius with a witness "
                         "within 1%% above it (Algorithm 2 where that does not close); "
                         "local: Algorithm 2, then its proof (as batch's default)")
    sp.add_argument("--rho-upper", type=_float("rho_upper"), default=None,
                    help="largest rho^U of the rho^S searches, object units (default: each "
                         "grasp's regular radius, no cap)")
    sp.add_argument("--fill-time", action="store_true",
                    help="spend the whole --time-limit refining the best grasps")
    sp.add_argument("--json", action="store_true", help="print the summary as JSON")
    sp.add_argument("--quiet", action="store_true", help="no progress on stderr")


# ---------------------------------------------------------------------------
# entry point
# ---------------------------------------------------------------------------

def _version() -> str:
    from .. import __version__

    return __version__


def command_of(argv) -> str | None:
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
    p = _Parser(prog="conegrasp", description="Force-closure analysis under friction and "
                "contact-position uncertainty (Zheng & Qian).", formatter_class=_HelpFormatter,
                epilog=EPILOG)
    p.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    p.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = p.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    add_check_arguments(sub)
    add_tolerance_arguments(sub, "tolerance")
    add_tolerance_arguments(sub, "curve")
    add_show_arguments(sub)
    add_report_arguments(sub, command)
    add_batch_arguments(sub)
    add_plan_arguments(sub)
    for sp in set(sub.choices.values()):   # also after the subcommand: check FILE --debug
        sp.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show tracebacks of internal errors")
    return p


#: the closing paragraph of ``conegrasp --help``
EPILOG = ("SPEC: a built-in example (wedge, pipe), a grasp file (YAML/JSON) or - "
          "(a grasp spec on standard input). Exit status: 0 success, 2 bad input, "
          "3 internal error; with --exit-code 0 force-closure, 1 not, 4 undecided "
          "(curve: 1 if some kappa is not force-closure at rho = 0, else 4 if some is "
          "undecided, else 0). "
          "zeta* is in the grasp file's length unit and its value depends on the "
          "unit and on the coordinate origin (torques are taken about it); only its sign, "
          "the verdict, does not. check --json adds quality_normalized: zeta* with lengths "
          "measured from the contacts' centroid in units of their size, comparable "
          "across objects and units.")


def _common(sp, kappa=True, many=True) -> None:
    """SPEC, ``--kappa``, ``--json`` and ``--seed`` (check, tolerance, curve, show)."""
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


def _method(sp) -> None:
    sp.add_argument("--method", choices=METHODS, default="decoupled",
                    help="Algorithm 1: decoupled (block ascent, exact per-contact SOCPs), nlp "
                    "(the paper's NLP, multistart SLSQP), sample (region sampling + oracle), "
                    "global (SCIP: certified bounds)")


def _exit_code(sp, hlp="exit status carries the verdict: 0 force-closure, 1 not, 4 undecided"):
    sp.add_argument("--exit-code", action="store_true", help=hlp)


def add_check_arguments(sub) -> None:
    """The ``check`` subcommand's options."""
    sc = sub.add_parser("check", formatter_class=_HelpFormatter,
                        help="Problem 1 (Algorithm 1): force-closure for every placement within rho?")
    _common(sc)
    sc.add_argument("--rho", type=_float("rho"), default=0.0,
                    help="contact-region radius rho >= 0 (length units)")
    _method(sc)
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
    _exit_code(sc)
    sc.add_argument("--quiet", "-q", action="store_true",
                    help="print nothing; the exit status carries the verdict (implies --exit-code, "
                    "as git diff --quiet)")


def add_tolerance_arguments(sub, name: str) -> None:
    """The options of ``tolerance`` (Algorithm 2) or ``curve`` (Algorithm 3), ``name``."""
    hlp = {"tolerance": "Problem 2 (Algorithm 2): rho^S for a given kappa",
           "curve": "Problem 3 (Algorithm 3): the rho^S - kappa curve"}[name]
    st = sub.add_parser(name, help=hlp, formatter_class=_HelpFormatter)
    _common(st, kappa=(name == "tolerance"))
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
    _method(st)
    st.add_argument("--root", choices=("bisection", "secant"), default="bisection",
                    help="bisection (the paper's Algorithm 2) or the faster secant search")
    st.add_argument("--margin", type=_float("margin"), default=0.0, metavar="DELTA",
                    help="quality margin: the largest radius at which every placement keeps "
                         "zeta* <= -DELTA (default 0, the paper's rho^S)")
    if name == "tolerance":
        _certify_arguments(st)
    st.add_argument("--quiet", action="store_true", help="no progress on stderr")
    st.add_argument("--plot", metavar="FILE", default=None,
                    help=("zeta*(rho) with the loops and the bracket" if name == "tolerance"
                          else "rho^S(kappa) with the form-closure limit and kappa_crit")
                    + " (.png/.pdf/.svg; with several SPECs FILE-<name>.png)")
    if name == "tolerance":
        _exit_code(st)
    else:
        _exit_code(st, "exit status carries the verdict over the curve: 1 if some kappa is not "
                   "force-closure even at rho = 0 (verified), else 4 if some kappa has rho^S = 0 "
                   "without a verified failure (undecided), else 0 (rho^S > 0 at every kappa)")


def _certify_arguments(st) -> None:
    """``tolerance``'s proof options and the time limit of ``--method global``."""
    st.add_argument("--certify", action=argparse.BooleanOptionalAction, default=None,
                    help="prove a lower end of rho^S over whole regions "
                         "(rho_s_lower_certified; default: on for two-contact grasps, "
                         "where it is cheap, off otherwise)")
    st.add_argument("--certify-time", type=_float("certify_time"), default=10.0,
                    help="seconds for the proof of --certify")
    st.add_argument("--time-limit", type=_float("time_limit"), default=None,
                    help="seconds for the whole certified bracket (--method global; "
                         "default 600)")


def add_show_arguments(sub) -> None:
    """The ``show`` subcommand's options."""
    ss = sub.add_parser("show", formatter_class=_HelpFormatter,
                        help="3D view of a grasp: regions, worst placement r*, cones at r*, u*")
    _common(ss, many=False)
    ss.add_argument("--rho", type=_float("rho"), default=0.0,
                    help="contact-region radius rho >= 0 (length units)")
    _method(ss)
    ss.add_argument("--starts", type=_starts, default=None,
                    help="number of local searches (default 8 for decoupled, 24 for nlp)")
    ss.add_argument("--out", required=True, metavar="FILE",
                    help="output file: .png, .pdf, .svg (matplotlib) or .glb, .ply (3D scene)")
    ss.add_argument("--view", type=_float("view"), nargs=2, metavar=("ELEV", "AZIM"), default=None,
                    help="camera elevation and azimuth in degrees (default 22 -58; images only)")
    ss.add_argument("--dpi", type=int, default=200, help="resolution of .png output")
    _exit_code(ss)


def add_report_arguments(sub, command: str | None) -> None:
    """``reproduce`` and ``bench``: their options (declared in their modules) only when
    ``command`` names them."""
    rhelp = "regenerate the paper's tables and figures with a report"
    bhelp = "benchmarks (oracle, Algorithms 1 and 2) against baselines"
    if command == "reproduce":
        from ..report.reproduce import add_arguments as reproduce_arguments

        reproduce_arguments(sub.add_parser("reproduce", help=rhelp,
                                           formatter_class=_HelpFormatter))
    else:
        sub.add_parser("reproduce", help=rhelp)
    if command == "bench":
        from ..report.bench import add_arguments as bench_arguments

        bench_arguments(sub.add_parser("bench", help=bhelp, formatter_class=_HelpFormatter))
    else:
        sub.add_parser("bench", help=bhelp)
