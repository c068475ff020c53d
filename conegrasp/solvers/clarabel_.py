"""Clarabel, the interior-point conic solver: the package's one place that talks to it.

Both users of Clarabel build their problems in Clarabel's standard form
``min ½xᵀPx + qᵀx  s.t.  Ax + s = b, s ∈ K`` and go through here: the
fixed-contact oracle (:mod:`conegrasp.oracle.build`: the closure and twist
programs, kept as cached solvers and updated in place) and the disc regions'
best placement (:func:`conegrasp.surfaces.plane.max_margin_affine`, a tiny SOCP
per contact and face, where the closed form of :mod:`conegrasp.surfaces.facemax` declines). Tolerances come from :class:`conegrasp.numerics.Tolerances`.

Matrices are handed to Clarabel as :class:`CSC`, a plain holder of the three
compressed-column arrays. Clarabel reads a matrix through exactly those
attributes (``data``, ``indices``, ``indptr``, ``shape``, ``nnz``,
``has_canonical_format``), so the oracle never needs ``scipy.sparse``: a plane
grasp's ``check`` does not load it (import cost, issue 10), and building the
matrix of each tiny program costs a few microseconds instead of scipy's
constructor and format checks.
"""

from __future__ import annotations

import clarabel
import numpy as np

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


def settings(eps: float, max_iter: int = 200, refine: bool = True) -> "clarabel.DefaultSettings":
    """Quiet settings with gap and feasibility tolerance ``eps`` and presolve off
    (the problems are tiny and their structure is fixed; presolve would change
    the layout of cached solvers). ``refine=False`` turns off the iterative
    refinement of the KKT solves: about a fifth less time per solve, for
    programs whose answer is re-evaluated exactly anyway (the ζ* ascent's steps)."""
    s = clarabel.DefaultSettings()
    s.iterative_refinement_enable = bool(refine)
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


class CSC:
    """A matrix in compressed sparse column form, in the attributes Clarabel reads.

    ``indices`` must be sorted within each column and free of duplicates (the
    canonical format); the constructors below build it so.
    """

    __slots__ = ("data", "indices", "indptr", "shape")
    has_canonical_format = True

    def __init__(self, data, indices, indptr, shape):
        self.data = np.ascontiguousarray(data, dtype=float)
        self.indices = np.ascontiguousarray(indices, dtype=np.int64)
        self.indptr = np.ascontiguousarray(indptr, dtype=np.int64)
        self.shape = (int(shape[0]), int(shape[1]))

    @property
    def nnz(self) -> int:
        return int(self.data.size)

    @classmethod
    def from_dense(cls, A, keep_zeros: bool = False) -> "CSC":
        """From a dense 2-D array; zero entries are dropped unless ``keep_zeros``
        (then every entry is stored, so that a cached solver's data can be
        updated in place whatever the values)."""
        A = np.asarray(A, dtype=float)
        if A.ndim != 2:
            raise ValueError(f"CSC.from_dense: need a 2-D array, got shape {A.shape}")
        nr, nc = A.shape
        if keep_zeros:
            return cls.dense_columns(A.ravel(order="F"), (nr, nc))
        cols, rows = np.nonzero(A.T)               # column-major order, rows sorted
        indptr = np.searchsorted(cols, np.arange(nc + 1))
        return cls(A[rows, cols], rows, indptr, (nr, nc))

    @classmethod
    def dense_columns(cls, data, shape) -> "CSC":
        """Every entry stored: ``data`` is the matrix of ``shape`` column by column."""
        nr, nc = int(shape[0]), int(shape[1])
        return cls(data, np.tile(np.arange(nr), nc), np.arange(0, nr * nc + 1, nr), (nr, nc))

    @classmethod
    def empty(cls, n: int, m: int | None = None) -> "CSC":
        """An all-zero (n, m) matrix (m = n by default)."""
        m = n if m is None else m
        return cls(np.zeros(0), np.zeros(0, np.int64), np.zeros(m + 1, np.int64), (n, m))

    def toarray(self) -> np.ndarray:
        """The dense matrix (for checks and debugging)."""
        out = np.zeros(self.shape)
        for j in range(self.shape[1]):
            sl = slice(self.indptr[j], self.indptr[j + 1])
            out[self.indices[sl], j] = self.data[sl]
        return out


def as_csc(M) -> CSC:
    """A :class:`CSC` from a CSC, a dense array, or any object with a ``toarray``."""
    if isinstance(M, CSC):
        return M
    if hasattr(M, "toarray"):
        M = M.toarray()
    return CSC.from_dense(M)


def solve(P, q, A, b, cones, eps: float):
    """Solve one problem from scratch; return (solution, status string).

    ``P`` (only its upper triangle is used) and ``A`` may be dense arrays or
    :class:`CSC`."""
    if not isinstance(P, CSC):
        P = CSC.from_dense(np.triu(P.toarray() if hasattr(P, "toarray") else P))
    solver = clarabel.DefaultSolver(P, np.asarray(q, float), as_csc(A), np.asarray(b, float),
                                    cones, settings(eps))
    sol = solver.solve()
    return sol, status_of(sol)


def dense_csc(A: np.ndarray) -> CSC:
    """CSC matrix with every entry of the small dense A stored (no pattern analysis),
    so that a cached solver's data can be updated in place."""
    return CSC.from_dense(A, keep_zeros=True)


_EMPTY: dict = {}


def zero_quadratic(n: int) -> CSC:
    """An empty (n, n) CSC matrix (a linear objective), built once per size."""
    if n not in _EMPTY:
        _EMPTY[n] = CSC.empty(n)
    return _EMPTY[n]
