"""The fixed-contact oracle's conic programs, built once per contact layout.

The closure program (is the origin strictly inside the grasp's wrench set?
the simplex construction of :mod:`conegrasp.oracle`), the distance program
(ζ* when not force-closure) and the twist step (one SOCP step of the sphere
ascent when force-closure) are assembled here in Clarabel's standard form and
kept as cached solvers whose data are updated in place
(:mod:`conegrasp.solvers.clarabel_`).
"""

from __future__ import annotations

import functools
import math
import threading

import numpy as np

from ..cones.conic import NVARS, Layout, layout_of
from ..cones.models import ContactType
from ..grasp import Grasp
from ..numerics import Tolerances
from ..solvers import clarabel_
from ..solvers.clarabel_ import CSC, zero_quadratic
from ..solvers.clarabel_ import NonnegativeCone, SecondOrderCone, ZeroCone


def regular_simplex(dim: int = 6) -> np.ndarray:
    """(dim+1, dim) float: vertices of a regular simplex, centroid 0, circumradius 1.

    Its inradius is 1/dim.
    """
    E = np.eye(dim + 1) - 1.0 / (dim + 1)
    # orthonormal basis of the complement of the all-ones vector
    U, _, _ = np.linalg.svd(E)
    V = E @ U[:, :dim]
    return V / np.linalg.norm(V, axis=1, keepdims=True)


SIMPLEX = regular_simplex(6)
SIMPLEX_INRADIUS = 1.0 / 6.0


def cone_block(layout: Layout, nblocks: int, block_len: int, offset_fn):
    """Cone rows (A, cones) making each of ``nblocks`` copies of x feasible."""
    nonneg, socs = layout.cone_rows()
    rows_nn, rows_soc, cones_soc = [], [], []
    for j in range(nblocks):
        off = offset_fn(j)
        for r in nonneg:
            row = np.zeros(block_len); row[off:off + layout.n] = r
            rows_nn.append(-row)
        for idx in socs:
            for k in idx:
                row = np.zeros(block_len); row[off + k] = 1.0
                rows_soc.append(-row)
            cones_soc.append(SecondOrderCone(len(idx)))
    return rows_nn, rows_soc, cones_soc


class Programs:
    """Precomputed structure of the closure and distance programs for one layout."""

    def __init__(self, layout: Layout):
        self.layout = layout
        n = layout.n
        J = SIMPLEX.shape[0]
        self.J = J
        # closure program: variables [x_1 .. x_J, s]
        self.nc = J * n + 1
        nn, soc, cones_soc = cone_block(layout, J, self.nc, lambda j: j * n)
        norm_row = np.zeros(self.nc)
        for j in range(J):
            norm_row[j * n + layout.normal_index] = 1.0
        self.closure_fixed = np.array([norm_row] + nn + soc)
        self.closure_cones_tail = ([NonnegativeCone(1 + len(nn))] + cones_soc)
        self.closure_b_tail = np.concatenate([[1.0], np.zeros(len(nn) + len(soc))])
        # distance program: variables x
        nn, soc, cones_soc = cone_block(layout, 1, n, lambda j: 0)
        self.dist_rows = np.array(nn + soc).reshape(-1, n)
        self.dist_cones = cones_soc
        self.dist_nn = len(nn)
        sumrow = np.zeros(n); sumrow[layout.normal_index] = 1.0
        self.sumrow = sumrow
        self._closure_template()
        self._closure_solver = None
        self._twist_template()
        self._tw_solver = None
        self._tw_memo = None
        self._tw_template = None
        #: (first column, size) of each contact's cone block of Ĝ, for the compiled twist
        #: step and ascent (twistjit); None with an SFCl contact (a max law, not one cone)
        if ContactType.SFCL in layout.types:
            self.cone_blocks = None
        else:
            self.cone_blocks = (np.array(layout.offsets, np.int64),
                                np.array([NVARS[t] for t in layout.types], np.int64))
        #: the same as lists, for the kernels' Python form
        self.cone_lists = (None if self.cone_blocks is None else
                           tuple(b.tolist() for b in self.cone_blocks))
        #: twist steps solved by Clarabel (a plain count)
        self.twist_stats = {"clarabel": 0}

    def _closure_template(self):
        """CSC structure of the closure program's A, with slots for the Ĝ entries.

        A = [blockdiag(Ĝ, ..., Ĝ) | -v ; fixed rows]. Every Ĝ entry is kept as an
        explicit (possibly zero) entry so that the sparsity pattern does not
        depend on the placement and Clarabel can update the data in place.
        """
        n, J, nc = self.layout.n, self.J, self.nc
        jj, rr, cc = np.meshgrid(np.arange(J), np.arange(6), np.arange(n), indexing="ij")
        g_rows = (6 * jj + rr).ravel()
        g_cols = (jj * n + cc).ravel()
        s_rows = np.arange(6 * J)
        s_cols = np.full(6 * J, nc - 1)
        s_vals = -SIMPLEX.ravel()
        f_rows, f_cols = np.nonzero(self.closure_fixed)
        f_vals = self.closure_fixed[f_rows, f_cols]
        rows = np.concatenate([g_rows, s_rows, f_rows + 6 * J])
        cols = np.concatenate([g_cols, s_cols, f_cols])
        vals = np.concatenate([np.zeros(g_rows.size), s_vals, f_vals])
        order = np.lexsort((rows, cols))            # CSC order: by column, then row
        self._A_indices = rows[order].astype(np.int64)
        self._A_indptr = np.searchsorted(cols[order], np.arange(nc + 1)).astype(np.int64)
        self._A_data = vals[order]
        inv = np.empty_like(order); inv[order] = np.arange(order.size)
        self._A_gslot = inv[:g_rows.size]           # data position of each tiled Ĝ entry
        self._A_shape = (6 * J + self.closure_fixed.shape[0], nc)
        self._closure_b = np.concatenate([np.zeros(6 * J), self.closure_b_tail])
        self._closure_cones = [ZeroCone(6 * J)] + self.closure_cones_tail
        self._closure_q = np.zeros(nc); self._closure_q[-1] = -1.0
        self._closure_P = zero_quadratic(nc)

    def _closure_data(self, Gh: np.ndarray) -> np.ndarray:
        data = self._A_data.copy()
        data[self._A_gslot] = np.tile(Gh.ravel(), self.J)
        return data

    def _twist_template(self):
        """Rows of the twist-step SOCP as a linear map of Ĝ (see :meth:`twist_step`)."""
        lay = self.layout
        sel, tcoef, cones_soc = [], [], []

        def row(cols_signs, t):
            r = np.zeros(lay.n)
            for c, sg in cols_signs:
                r[c] += sg
            sel.append(r); tcoef.append(t)

        nn_rows, soc_rows = [], []
        for i, ty in enumerate(lay.types):
            k = lay.offsets[i]
            if ty is ContactType.FPC:
                nn_rows.append(([(k, 1.0)], -1.0))
            elif ty in (ContactType.PCWF, ContactType.SFCE):
                nq = 3 if ty is ContactType.PCWF else 4
                soc_rows.append(([(k, 1.0)], -1.0))
                soc_rows += [([(k + c, 1.0)], 0.0) for c in range(1, nq)]
                cones_soc.append(SecondOrderCone(nq))
            else:  # SFCl
                soc_rows += [([(k, 1.0)], -1.0), ([(k + 1, 1.0)], 0.0), ([(k + 2, 1.0)], 0.0)]
                cones_soc.append(SecondOrderCone(3))
                for sign in (1.0, -1.0):
                    nn_rows.append(([(k, 1.0), (k + 3, sign)], -1.0))
        for cs, t in nn_rows + soc_rows:
            row(cs, t)
        self._tw_S = np.array(sel).reshape(-1, lay.n)
        self._tw_t = np.array(tcoef)
        self._tw_nn = len(nn_rows)
        cones = [ZeroCone(1)]
        if nn_rows:
            cones.append(NonnegativeCone(len(nn_rows)))
        self._tw_cones = cones + cones_soc + [SecondOrderCone(7)]

    def drop_solvers(self) -> None:
        """Forget the cached Clarabel solvers (the next solve builds new ones)."""
        self._closure_solver = None
        self._tw_solver = None
        self._tw_memo = None

    def reset_twist_solver(self) -> None:
        """Drop the cached twist-step solver (after a failed step; rebuilt on the next call)."""
        self._tw_solver = None

    def closure(self, Gh: np.ndarray, tol: Tolerances, fresh: bool = False):
        """The closure program. A solver is kept per magnitude class of Ĝ and reused by
        updating its data in place; Clarabel keeps its equilibration scaling across
        such updates, so a grasp of another magnitude gets a solver of its own, and
        ``fresh`` builds a new one (the fallback after a numerical failure)."""
        n, J = self.layout.n, self.J
        data = self._closure_data(Gh)
        big = float(np.max(np.abs(Gh))) if Gh.size else 1.0
        key = (tol, int(round(math.log2(big))) if big > 0 and math.isfinite(big) else 0)
        solver = None if fresh else self._closure_solver
        if solver is not None and solver[0] == key:
            solver[1].update(A=data)
            sol = solver[1].solve()
        else:
            A = CSC(data, self._A_indices, self._A_indptr, self._A_shape)
            # the forces are re-verified in numpy and s is compared with a band far wider
            # than the solver's accuracy: iterative refinement only on the fallback (fresh)
            cl = clarabel_.DefaultSolver(self._closure_P, self._closure_q, A, self._closure_b,
                                        self._closure_cones,
                                        clarabel_.settings(tol.solver_eps, refine=fresh))
            sol = cl.solve()
            if cl.is_data_update_allowed() and not fresh:
                self._closure_solver = (key, cl)
        status = clarabel_.status_of(sol)
        x = np.array(sol.x)
        z = np.array(sol.z)
        X = x[:-1].reshape(J, n)
        duals = z[:6 * J].reshape(J, 6)
        return float(x[-1]), X, duals, status, float(sol.solve_time)

    def distance(self, Gh: np.ndarray, tol: Tolerances):
        """min ‖Ĝx‖ s.t. Σ f_n = 1, x ∈ cones, as an SOCP in (x, τ): min τ, ‖Ĝx‖ ≤ τ.

        (The epigraph of the norm, not ½‖Ĝx‖²: solver tolerances then bound the
        distance itself rather than its square.)
        """
        n = self.layout.n
        nv = n + 1
        pad = lambda M: np.hstack([M, np.zeros((M.shape[0], 1))])
        soc = np.vstack([np.concatenate([np.zeros(n), [-1.0]])[None, :], pad(-Gh)])
        A = np.vstack([pad(self.sumrow[None, :]), pad(self.dist_rows), soc])
        b = np.concatenate([[1.0], np.zeros(self.dist_rows.shape[0] + 7)])
        cones = [ZeroCone(1)]
        if self.dist_nn:
            cones.append(NonnegativeCone(self.dist_nn))
        cones += self.dist_cones + [SecondOrderCone(7)]
        q = np.zeros(nv); q[-1] = 1.0
        sol, status = clarabel_.solve(zero_quadratic(nv), q, A, b, cones, tol.solver_eps)
        # multiplier of ‖Ĝx‖ ≤ τ: its tail is (up to sign) the dual twist u with
        # ζ_i(u) ≥ distance, accurate to the solver's tolerance even when the
        # direction of the primal point Ĝx is not (square-root sensitivity)
        u_dual = -np.array(sol.z)[-6:]
        return np.array(sol.x)[:n], status, float(sol.solve_time), u_dual

    def twist_step(self, Gh: np.ndarray, u0: np.ndarray, tol: Tolerances, radius: float = 10.0):
        """max t s.t. ζ_i(v) ≥ t for all i, u0ᵀv = 1, ‖v‖ ≤ radius. Returns (v, t).

        Variables [v (6), t]; each cone row is (selection of Ĝᵀv) + coef·t, in
        Clarabel's s = b − A [v, t] form (A = −row).

        The reference of the compiled barrier method (:func:`conegrasp.oracle.twistjit.twist_step`),
        which the compiled ascent uses instead.
        """
        self.twist_stats["clarabel"] += 1
        nv = 7
        memo = self._tw_memo
        if memo is not None and memo[0] is Gh:
            _, base, nr, big, nrows = memo  # the rows of Ĝ: the same through an ascent
        else:
            # A = [u0ᵀ 0; −(S Ĝᵀ) −t; 0; I₆ 0] (the ball: s = [radius; −v] ∈ SOC(7) ⇔
            # ‖v‖ ≤ radius), stored dense column by column: the parts that do not depend on
            # Ĝ come from a template built once
            rows = self._tw_S @ Gh.T                       # (nrows, 6)
            nrows = rows.shape[0]
            nr = nrows + 8
            tpl = self._tw_template
            if tpl is None or tpl.size != nv * nr:
                A = np.zeros((nr, nv))
                A[1:1 + nrows, 6] = -self._tw_t
                A[2 + nrows:, :6] = np.eye(6)
                tpl = self._tw_template = A.ravel(order="F")
            base = tpl.copy()
            base.reshape(nv, nr)[:6, 1:1 + nrows] = -rows.T
            big = max(float(np.max(np.abs(rows))) if rows.size else 0.0,
                      float(np.max(np.abs(self._tw_t))) if self._tw_t.size else 0.0) or 1.0
            self._tw_memo = (Gh, base, nr, big, nrows)
        data = base.copy()
        data[0:6 * nr:nr] = u0             # row 0 is u0ᵀ v = 1
        key = (tol, radius, int(round(math.log2(big))) if big > 0 and math.isfinite(big) else 0)
        cached = self._tw_solver
        if cached is not None and cached[0] == key:
            cached[1].update(A=data)
            sol = cached[1].solve()
        else:
            Acsc = CSC.dense_columns(data, (nr, nv))
            b = np.concatenate([[1.0], np.zeros(nrows), [radius], np.zeros(6)])
            q = np.zeros(nv); q[6] = -1.0
            # every step is re-evaluated exactly by the ascent: no iterative refinement
            cl = clarabel_.DefaultSolver(zero_quadratic(nv), q, Acsc, b, self._tw_cones,
                                        clarabel_.settings(tol.solver_eps, refine=False))
            sol = cl.solve()
            if cl.is_data_update_allowed():
                self._tw_solver = (key, cl)
        status = clarabel_.status_of(sol)
        x = np.array(sol.x)
        return x[:6], float(x[6]), status


class _Local(threading.local):
    """Per-thread state: the cached programs (a Clarabel solver is not shared between
    threads) and the depth of :func:`history_free` calls."""

    def __init__(self):
        self.cache: dict = {}
        self.depth = 0


_LOCAL = _Local()


def programs(layout: Layout) -> Programs:
    """The cached programs of a contact-type layout (this thread's)."""
    cache = _LOCAL.cache
    prog = cache.get(layout.types)
    if prog is None:
        prog = cache[layout.types] = Programs(layout)
    return prog


def reset_programs() -> None:
    """Drop this thread's cached solvers (the programs' templates, which depend on the
    contact types alone, are kept)."""
    for prog in _LOCAL.cache.values():
        prog.drop_solvers()


def history_free(func):
    """Decorator: ``func`` starts from freshly built solvers when it is not called from
    inside another such function (:func:`reset_programs`).

    The cached solvers are updated in place, and Clarabel keeps state across such
    updates (its equilibration scaling), so without this an answer could depend, at the
    level of the solver's accuracy, on what ran before in the process; a local search
    amplifies that into a different path. With it, ``check``, ``tolerance``, a batch row
    and the same call in a fresh process agree to the last digit.
    """

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        state = _LOCAL
        if state.depth == 0:
            reset_programs()
        state.depth += 1
        try:
            return func(*args, **kwargs)
        finally:
            state.depth -= 1

    return wrapper


def build_closure_problem(grasp: Grasp, kappa: float = 1.0):
    """The closure program in cvxpy, with the scaled grasp matrix as a Parameter.

    Returns
    -------
    problem : cvxpy.Problem
    G_param : cvxpy.Parameter
        (6, n) scaled grasp matrix; assign ``G_param.value`` and re-solve to
        test another placement without recompiling (DPP).
    s : cvxpy.Variable
    """
    import cvxpy as cp
    from ..cones.conic import scaled_matrix

    layout = layout_of(grasp)
    n, J = layout.n, SIMPLEX.shape[0]
    Gp = cp.Parameter((6, n), name="G_scaled")
    Gp.value = scaled_matrix(grasp, kappa)
    X = cp.Variable((n, J), name="x")
    s = cp.Variable(name="s")
    cons = [Gp @ X[:, j] == s * SIMPLEX[j] for j in range(J)]
    nonneg, socs = layout.cone_rows()
    for j in range(J):
        for r in nonneg:
            cons.append(r @ X[:, j] >= 0)
        for idx in socs:
            cons.append(cp.SOC(X[idx[0], j], X[idx[1:], j]))
    cons.append(cp.sum(X[layout.normal_index, :]) <= 1)
    return cp.Problem(cp.Maximize(s), cons), Gp, s
