"""Running SCIP on a model of (40) (:mod:`conegrasp.problem1.scip_model`): limits, SCIP's
status and bounds, its best solution mapped back to the world frame."""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from ..errors import SolverError
from .scip_model import DEFAULT_TIME_LIMIT, GlobalModel


@dataclass
class ScipOutcome:
    """What one SCIP run returned.

    Attributes
    ----------
    status : str
        SCIP status (``optimal``, ``gaplimit``, ``timelimit``, ``infeasible``, ``sollimit``...).
    dual_bound : float
        SCIP's dual bound (an upper bound on t, or a lower bound on ρ in the
        direct model), not padded; ±inf when none.
    primal : tuple (u, ps, value) or None
        SCIP's best solution: twist (6,), region parameters, objective value.
    nodes : int
    time : float
    gap : float
    """

    status: str
    dual_bound: float
    primal: tuple | None
    nodes: int
    time: float
    gap: float


@contextlib.contextmanager
def _quiet_native_stderr():
    """Silence what SCIP's LP solver writes straight to file descriptor 2.

    SoPlex prints "Cannot set feasibility tolerance to small value ... without
    GMP" when SCIP retries an LP with tightened tolerances; the message is
    harmless (the tolerance used is reported in ``extra``) and would otherwise
    break the command line's one-line-error promise on stderr.
    """
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        yield
        return
    sys.stderr.flush()
    saved = os.dup(fd)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


def run_scip(gm: GlobalModel, *, time_limit: float = DEFAULT_TIME_LIMIT, gap: float | None = None,
             abs_gap: float | None = None, objlimit: float | None = None,
             solution_limit: int | None = None) -> ScipOutcome:
    """Solve (or continue solving) a :class:`GlobalModel` with SCIP.

    Parameters
    ----------
    time_limit : float
        Seconds.
    gap, abs_gap : float, optional
        Relative and absolute gap at which to stop (default :data:`SCIP_GAP`).
    objlimit : float, optional
        Only solutions better than this are of interest (a sign decision).
    solution_limit : int, optional
        Stop after this many improving solutions.
    """
    m = gm.model
    m.setParam("limits/time", float(time_limit))
    if gap is not None:
        m.setParam("limits/gap", float(gap))
    if abs_gap is not None:
        m.setParam("limits/absgap", float(abs_gap))
    if objlimit is not None:
        m.setObjlimit(float(objlimit))
    if solution_limit is not None:
        m.setParam("limits/solutions", int(solution_limit))
    t0 = time.perf_counter()
    try:
        with _quiet_native_stderr():
            m.optimize()
    except Exception as exc:  # SCIP raises plain Exceptions on internal errors
        raise SolverError("scip", "error", str(exc)) from exc
    elapsed = time.perf_counter() - t0
    status = str(m.getStatus())
    maximise = gm.t is not None
    if status == "infeasible":
        dual = -math.inf if maximise else math.inf
    else:
        dual = float(m.getDualbound())
        if abs(dual) >= 1e19:
            dual = math.inf if maximise else -math.inf
    primal = None
    if m.getNSols() > 0:
        sol = m.getBestSol()
        u = np.array([m.getSolVal(sol, x) for x in gm.u])
        ps = [np.array([m.getSolVal(sol, x) for x in p]) for p in gm.p]
        u, ps = gm.to_world(u, ps)
        primal = (u, ps, float(m.getSolObjVal(sol)))
    try:
        g = float(m.getGap())
    except Exception:
        g = math.inf
    return ScipOutcome(status, dual, primal, int(m.getNNodes()), elapsed, g)
