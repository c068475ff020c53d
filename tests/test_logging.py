"""Progress lines and notes are log records (``logging.getLogger(__name__)`` of the module that
writes them); the command line shows them on stderr, as written, and leaves logging as it was."""

from __future__ import annotations

import logging

import pytest

from conegrasp.cli import main
from conegrasp.numerics import PROGRESS, say


def test_say_is_a_marked_info_record(caplog):
    log = logging.getLogger("conegrasp.problem1.local")
    with caplog.at_level(logging.INFO, logger="conegrasp"):
        say(log, "  [decoupled] start 1/2: zeta = -1", True)
        say(log, "not shown", False)
    assert [(r.name, r.levelno, r.getMessage(), r.progress) for r in caplog.records] == \
        [("conegrasp.problem1.local", logging.INFO, "  [decoupled] start 1/2: zeta = -1", True)]
    assert PROGRESS == {"progress": True}


def test_say_without_logging_set_up_writes_stderr(capsys):
    # a logger with no handler on its way to a root (logging not configured, a script's
    # progress=True): the line goes to stderr as written
    orphan = logging.Logger("conegrasp.orphan")
    say(orphan, "  rho = 1.000000: zeta* = -1", True)
    say(orphan, "silent", False)
    assert capsys.readouterr().err == "  rho = 1.000000: zeta* = -1\n"


def test_library_progress_goes_to_the_modules_logger(caplog):
    from conegrasp.data.examples import wedge_problem
    from conegrasp.problem1 import solve_problem1

    with caplog.at_level(logging.INFO, logger="conegrasp"):
        solve_problem1(wedge_problem(), 1.0, 1.0, n_starts=2, progress=True)
    lines = [r.getMessage() for r in caplog.records if r.name == "conegrasp.problem1.local"]
    assert len(lines) == 2 and lines[0].startswith("  [decoupled] start 1/2: zeta = ")


def test_the_cli_shows_progress_and_warnings_not_other_info(capsys):
    log = logging.getLogger("conegrasp")
    before = (list(log.handlers), log.level, log.propagate)
    assert main(["check", "wedge", "--rho", "1", "--starts", "2", "--progress", "--json"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert [ln for ln in err if ln.startswith("  [decoupled] start")] == [
        ln for ln in err if "[decoupled]" in ln] and len(err) == 2
    # logging is as it was once the command returned
    assert (list(log.handlers), log.level, log.propagate) == before


@pytest.mark.parametrize("level, shown", [(logging.INFO, False), (logging.WARNING, True)])
def test_the_cli_filter(level, shown):
    from conegrasp.numerics import StderrLines

    rec = logging.LogRecord("conegrasp.proof.radius", level, __file__, 1, "x", None, None)
    assert bool(StderrLines().filter(rec)) is shown
    rec.progress = True
    assert StderrLines().filter(rec)
