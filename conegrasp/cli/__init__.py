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

The package's modules: :mod:`~conegrasp.cli.parser` (the options of each subcommand),
:mod:`~conegrasp.cli.commands` (each command's work on one SPEC: a result's JSON object),
:mod:`~conegrasp.cli.text` (those objects as text), :mod:`~conegrasp.cli.status` (exit
statuses); :func:`main` here runs a command line. Progress and notes are log records of the
``conegrasp`` loggers; while :func:`main` runs they go to stderr, one line each, as written
(:func:`conegrasp.numerics.progress_to_stderr`).
"""

from __future__ import annotations

import json
import os
import sys

from ..errors import ConegraspError
from ..jsonable import jsonable
from ..numerics import progress_to_stderr
from .commands import cmd_batch, cmd_check, cmd_curve, cmd_plan, cmd_show, cmd_tolerance
from .parser import METHODS, build_parser, command_of
from .status import (EXIT_FORCE_CLOSURE, EXIT_INPUT, EXIT_INTERNAL, EXIT_NOT_FORCE_CLOSURE,
                     EXIT_UNDECIDED, WORST, verdict_code)
from .text import text_check, text_curve, text_tolerance

__all__ = ["main", "build_parser", "verdict_code", "text_check", "text_tolerance",
           "text_curve", "METHODS", "EXIT_FORCE_CLOSURE", "EXIT_NOT_FORCE_CLOSURE",
           "EXIT_INPUT", "EXIT_INTERNAL", "EXIT_UNDECIDED", "cmd_check", "cmd_tolerance",
           "cmd_curve", "cmd_show", "cmd_batch", "cmd_plan"]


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


def _error(text: str) -> None:
    print(text, file=sys.stderr)


def main(argv=None) -> int:
    """Run one ``conegrasp`` command line (``sys.argv[1:]`` by default); the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(command_of(argv))
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help/--version (0) or a one-line usage error (2)
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help()
        return EXIT_INPUT
    with progress_to_stderr():
        code = _run_once(args)
        return _run_specs(args) if code is None else code


def _run_once(args) -> int | None:
    """The extras the command needs, then ``reproduce``, ``bench``, ``batch`` or ``plan``
    (one run each, not one per SPEC); None for the other commands."""
    try:
        from ..extras import for_command
        for_command(args)  # a missing optional dependency: one line naming the extra, exit 2
        if args.command == "reproduce":
            from ..report.reproduce import run as reproduce_run
            return int(reproduce_run(args) or 0)
        if args.command == "bench":
            from ..report.bench import execute as bench_execute
            return int(bench_execute(args) or 0)
        if args.command == "batch":
            return cmd_batch(args)
        if args.command == "plan":
            return cmd_plan(args)
        return None
    except ConegraspError as exc:
        _error(f"conegrasp: error: {(str(exc).splitlines() or [''])[0]}")
        return EXIT_INPUT
    except KeyboardInterrupt:
        _error("conegrasp: interrupted")
        return 130
    except BrokenPipeError:  # e.g. piped into `head`: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except Exception as exc:  # never a traceback for users
        if args.debug:
            raise
        _error(f"conegrasp: internal error: {_one_line(exc)} (rerun with --debug)")
        return EXIT_INTERNAL


def _run_specs(args) -> int:
    """``check``, ``tolerance``, ``curve``, ``show``: one result per SPEC, printed as it
    comes; the worst status counts (:data:`~conegrasp.cli.status.WORST`)."""
    # looked up here, in this module, so that a replaced command (a test's) runs
    cmd, text = {"check": (cmd_check, text_check), "tolerance": (cmd_tolerance, text_tolerance),
                 "curve": (cmd_curve, text_curve), "show": (cmd_show, text_check)}[args.command]
    specs = list(args.spec)
    quiet_out = args.command == "check" and args.quiet
    want_code = quiet_out or getattr(args, "exit_code", False)
    if specs.count("-") > 1:
        _error("conegrasp: error: spec: '-' (standard input) may be given once")
        return EXIT_INPUT
    codes = []
    for k, spec in enumerate(specs):
        prefix = f"{spec}: " if len(specs) > 1 else ""
        try:
            from ..numerics import stdout_to_stderr

            with stdout_to_stderr():    # solver chatter never reaches the results' stream
                out = cmd(args, spec)
        except ConegraspError as exc:
            _error(f"conegrasp: error: {prefix}{exc}")
            codes.append(EXIT_INPUT)
            continue
        except KeyboardInterrupt:
            _error("conegrasp: interrupted")
            return 130
        except Exception as exc:  # never a traceback for users
            if args.debug:
                raise
            _error(f"conegrasp: internal error: {prefix}{_one_line(exc)} (rerun with --debug)")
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
    return next(c for c in WORST if c in codes)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
