"""Clarabel, the interior-point conic solver: the package's one place that talks to it.

Both users of Clarabel build their problems in Clarabel's standard form
``min ½xᵀPx + qᵀx  s.t.  Ax + s = b, s ∈ K`` and go through here: the
fixed-contact oracle (:mod:`conegrasp.oracle.build`: the closure and twist
programs, kept as cached solvers and updated in place) and the disc regions'
best placement (:func:`conegrasp.surfaces.plane.max_margin_affine`, a tiny SOCP
per contact). Tolerances come from :class:`conegrasp.numerics.Tolerances`.
"""

from __future__ import annotations

import clarabel
import numpy as np
import scipy.sparse as sp

from ..errors import SolverError

#: Clarabel statuses that carry a usable answer
SOLVED = frozenset({"Solved"})
ALMOST_SOLVED = frozenset({"AlmostSolved"})
#: statuses that are an answer too: a certificate of infeasibility
INFEASIBLE = frozenset({"PrimalInfeasible", "DualInfeasible", "AlmostPrimalInfeasible",
                        "AlmostDualInfeasible"})

# cone constructors, re-exported so that callers need not import clarabel
ZeroCone = clarabel.ZeroConeT
NonnegativeCone = clarabel.NonnegativeConeT
SecondOrderCone = clarabel.SecondOrderConeT
DefaultSolver = clarabel.DefaultSolver


def settings(eps: float, max_iter: int = 200) -> "clarabel.DefaultSettings":
    """Quiet settings with gap and feasibility tolerance ``eps`` and presolve off
    (the problems are tiny and their structure is fixed; presolve would change
    the layout of cached solvers)."""
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.tol_gap_abs = eps
    s.tol_gap_rel = eps
    s.tol_feas = eps
    s.max_iter = max_iter
    s.presolve_enable = False
    return s


def status_of(sol) -> str:
    """Clarabel's status as a string; raise :class:`SolverError` if there is no answer
    (neither a solution nor an infeasibility certificate)."""
    status = str(sol.status).split(".")[-1]
    if status in SOLVED or status in ALMOST_SOLVED or status in INFEASIBLE:
        return status
    raise SolverError("clarabel", status)


def solve(P, q, A, b, cones, eps: float):
    """Solve one problem from scratch; return (solution, status string)."""
    solver = clarabel.DefaultSolver(sp.triu(sp.csc_matrix(P)).tocsc(), np.asarray(q, float),
                                    sp.csc_matrix(A), np.asarray(b, float), cones, settings(eps))
    sol = solver.solve()
    return sol, status_of(sol)


def dense_csc(A: np.ndarray) -> sp.csc_matrix:
    """CSC matrix with every entry of the small dense A stored (no pattern analysis),
    so that a cached solver's data can be updated in place."""
    nr, nc = A.shape
    return sp.csc_matrix((A.ravel(order="F"), np.tile(np.arange(nr), nc),
                          np.arange(0, nr * nc + 1, nr)), shape=(nr, nc))


_EMPTY: dict = {}


def zero_quadratic(n: int) -> sp.csc_matrix:
    """An empty (n, n) CSC matrix (a linear objective), built once per size."""
    if n not in _EMPTY:
        _EMPTY[n] = sp.csc_matrix((n, n))
    return _EMPTY[n]
