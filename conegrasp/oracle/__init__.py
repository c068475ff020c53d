"""Certified force-closure test for a grasp with fixed contacts.

For fixed contacts the question is convex (Theorem 3 with the exact cones
(36)-(39)). Two second-order cone programs answer it, solved by Clarabel
directly (the hot path; the same programs are built in cvxpy by
:func:`build_closure_problem` for inspection and cross-checking):

*Closure program* (force-closure evidence). With v_1..v_7 the vertices of a
regular simplex around the origin of wrench space,

    maximise s  subject to  Ĝ x_j = s v_j,  x_j ∈ cones,  Σ_j Σ_i f_in^(j) ≤ 1.

s* > 0 means every v_j is a feasible resultant wrench; their convex hull holds
the origin in its interior, so the grasp is force-closure (Section 1.1.3). The
forces f^(j) = x_j / s* are the certificate.

*Distance program* (non-force-closure evidence and ζ*). With W_i the wrenches
of contact i with unit normal force and K = conv(∪ W_i),

    minimise ½‖Ĝ x‖²  subject to  Σ_i f_in = 1,  x ∈ cones,

gives the point w* of K nearest the origin. If w* ≠ 0 the twist u* = w*/‖w*‖
satisfies Gᵀu* ∈ {d} with min_i ζ_i(u*) = ‖w*‖ = ζ* > 0 (Theorem 3): a
consistent infinitesimal motion. Rank-deficient grasps are caught through a
null vector of Gᵀ, for which d = 0 exactly.

When the grasp is force-closure, ζ* = max_{‖u‖=1} min_i ζ_i(u) < 0 equals
minus the exact-cone Ferrari–Canny (L1) quality. It is found by ascent on the
unit sphere: each step solves the SOCP ``max t s.t. ζ_i(v) ≥ t, u_kᵀv = 1``
and renormalises, which never decreases min_i ζ_i (ζ_i is positively
homogeneous and the step's optimum is negative). Starts come from the dual of
the closure program. The bracket [ζ_lower, ζ_upper] is certified: ζ_lower is
attained by the reported twist, ζ_upper follows from the certificate forces.

Every result re-checks itself in plain numpy with :meth:`OracleResult.verify`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import clarabel
import numpy as np
import scipy.sparse as sp

from ..cones.conic import Layout, layout_of
from ..cones.margin import margin_from_movement
from ..cones.models import ContactType
from ..errors import SolverError
from ..grasp import Grasp, check_kappa
from ..numerics import DEFAULT, Tolerances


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

# ---------------------------------------------------------------------------
# Clarabel plumbing
# ---------------------------------------------------------------------------

_OK = {"Solved"}
_ALMOST = {"AlmostSolved"}


def _settings(tol: Tolerances) -> "clarabel.DefaultSettings":
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.tol_gap_abs = tol.solver_eps
    s.tol_gap_rel = tol.solver_eps
    s.tol_feas = tol.solver_eps
    s.max_iter = 200
    s.presolve_enable = False
    return s


def _solve(P, q, A, b, cones, tol: Tolerances):
    """Solve a Clarabel problem; return (solution, status string)."""
    solver = clarabel.DefaultSolver(sp.triu(sp.csc_matrix(P)).tocsc(), np.asarray(q, float),
                                    sp.csc_matrix(A), np.asarray(b, float), cones, _settings(tol))
    sol = solver.solve()
    return sol, _status(sol)


def _status(sol) -> str:
    """Clarabel's status as a string; raise :class:`SolverError` if there is no answer."""
    status = str(sol.status).split(".")[-1]
    if status not in _OK and status not in _ALMOST:
        if status in ("PrimalInfeasible", "DualInfeasible", "AlmostPrimalInfeasible",
                      "AlmostDualInfeasible"):
            return status
        raise SolverError("clarabel", status)
    return status


def _cone_block(layout: Layout, nblocks: int, block_len: int, offset_fn):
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
            cones_soc.append(clarabel.SecondOrderConeT(len(idx)))
    return rows_nn, rows_soc, cones_soc


class _Programs:
    """Precomputed structure of the closure and distance programs for one layout."""

    def __init__(self, layout: Layout):
        self.layout = layout
        n = layout.n
        J = SIMPLEX.shape[0]
        self.J = J
        # closure program: variables [x_1 .. x_J, s]
        self.nc = J * n + 1
        nn, soc, cones_soc = _cone_block(layout, J, self.nc, lambda j: j * n)
        norm_row = np.zeros(self.nc)
        for j in range(J):
            norm_row[j * n + layout.normal_index] = 1.0
        self.closure_fixed = np.array([norm_row] + nn + soc)
        self.closure_cones_tail = ([clarabel.NonnegativeConeT(1 + len(nn))] + cones_soc)
        self.closure_b_tail = np.concatenate([[1.0], np.zeros(len(nn) + len(soc))])
        # distance program: variables x
        nn, soc, cones_soc = _cone_block(layout, 1, n, lambda j: 0)
        self.dist_rows = np.array(nn + soc).reshape(-1, n)
        self.dist_cones = cones_soc
        self.dist_nn = len(nn)
        sumrow = np.zeros(n); sumrow[layout.normal_index] = 1.0
        self.sumrow = sumrow
        self._closure_template()
        self._closure_solver = None
        self._twist_template()
        self._tw_solver = None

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
        F = sp.coo_matrix(self.closure_fixed)
        rows = np.concatenate([g_rows, s_rows, F.row + 6 * J])
        cols = np.concatenate([g_cols, s_cols, F.col])
        vals = np.concatenate([np.zeros(g_rows.size), s_vals, F.data])
        order = np.lexsort((rows, cols))            # CSC order: by column, then row
        self._A_indices = rows[order].astype(np.int64)
        self._A_indptr = np.searchsorted(cols[order], np.arange(nc + 1)).astype(np.int64)
        self._A_data = vals[order]
        inv = np.empty_like(order); inv[order] = np.arange(order.size)
        self._A_gslot = inv[:g_rows.size]           # data position of each tiled Ĝ entry
        self._A_shape = (6 * J + self.closure_fixed.shape[0], nc)
        self._closure_b = np.concatenate([np.zeros(6 * J), self.closure_b_tail])
        self._closure_cones = [clarabel.ZeroConeT(6 * J)] + self.closure_cones_tail
        self._closure_q = np.zeros(nc); self._closure_q[-1] = -1.0
        self._closure_P = sp.csc_matrix((nc, nc))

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
                cones_soc.append(clarabel.SecondOrderConeT(nq))
            else:  # SFCl
                soc_rows += [([(k, 1.0)], -1.0), ([(k + 1, 1.0)], 0.0), ([(k + 2, 1.0)], 0.0)]
                cones_soc.append(clarabel.SecondOrderConeT(3))
                for sign in (1.0, -1.0):
                    nn_rows.append(([(k, 1.0), (k + 3, sign)], -1.0))
        for cs, t in nn_rows + soc_rows:
            row(cs, t)
        self._tw_S = np.array(sel).reshape(-1, lay.n)
        self._tw_t = np.array(tcoef)
        self._tw_nn = len(nn_rows)
        cones = [clarabel.ZeroConeT(1)]
        if nn_rows:
            cones.append(clarabel.NonnegativeConeT(len(nn_rows)))
        self._tw_cones = cones + cones_soc + [clarabel.SecondOrderConeT(7)]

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
            A = sp.csc_matrix((data, self._A_indices, self._A_indptr), shape=self._A_shape)
            cl = clarabel.DefaultSolver(self._closure_P, self._closure_q, A, self._closure_b,
                                        self._closure_cones, _settings(tol))
            sol = cl.solve()
            if cl.is_data_update_allowed() and not fresh:
                self._closure_solver = (key, cl)
        status = _status(sol)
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
        cones = [clarabel.ZeroConeT(1)]
        if self.dist_nn:
            cones.append(clarabel.NonnegativeConeT(self.dist_nn))
        cones += self.dist_cones + [clarabel.SecondOrderConeT(7)]
        q = np.zeros(nv); q[-1] = 1.0
        sol, status = _solve(sp.csc_matrix((nv, nv)), q, A, b, cones, tol)
        # multiplier of ‖Ĝx‖ ≤ τ: its tail is (up to sign) the dual twist u with
        # ζ_i(u) ≥ distance, accurate to the solver's tolerance even when the
        # direction of the primal point Ĝx is not (square-root sensitivity)
        u_dual = -np.array(sol.z)[-6:]
        return np.array(sol.x)[:n], status, float(sol.solve_time), u_dual

    def twist_step(self, Gh: np.ndarray, u0: np.ndarray, tol: Tolerances, radius: float = 10.0):
        """max t s.t. ζ_i(v) ≥ t for all i, u0ᵀv = 1, ‖v‖ ≤ radius. Returns (v, t).

        Variables [v (6), t]; each cone row is (selection of Ĝᵀv) + coef·t, in
        Clarabel's s = b − A [v, t] form (A = −row).
        """
        nv = 7
        rows = np.hstack([self._tw_S @ Gh.T, self._tw_t[:, None]])
        A = np.vstack([np.concatenate([u0, [0.0]])[None, :], -rows,
                       np.zeros((1, nv)), np.eye(nv)[:6]])
        # ball: s = [radius; -v] ∈ SOC(7)  ⇔  ‖v‖ ≤ radius
        data = A.ravel(order="F")          # A is stored dense, column by column
        big = float(np.max(np.abs(rows))) if rows.size else 1.0
        key = (tol, radius, int(round(math.log2(big))) if big > 0 and math.isfinite(big) else 0)
        cached = self._tw_solver
        if cached is not None and cached[0] == key:
            cached[1].update(A=data)
            sol = cached[1].solve()
        else:
            nr = A.shape[0]
            Acsc = sp.csc_matrix((data, np.tile(np.arange(nr), nv), np.arange(0, nr * nv + 1, nr)),
                                 shape=(nr, nv))
            b = np.concatenate([[1.0], np.zeros(rows.shape[0]), [radius], np.zeros(6)])
            q = np.zeros(nv); q[6] = -1.0
            cl = clarabel.DefaultSolver(sp.csc_matrix((nv, nv)), q, Acsc, b, self._tw_cones,
                                        _settings(tol))
            sol = cl.solve()
            if cl.is_data_update_allowed():
                self._tw_solver = (key, cl)
        status = _status(sol)
        x = np.array(sol.x)
        return x[:6], float(x[6]), status


_PROGRAM_CACHE: dict = {}


def _programs(layout: Layout) -> _Programs:
    prog = _PROGRAM_CACHE.get(layout.types)
    if prog is None:
        prog = _PROGRAM_CACHE[layout.types] = _Programs(layout)
    return prog


# ---------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------

@dataclass
class Verification:
    """Outcome of re-checking a certificate in plain numpy.

    Attributes
    ----------
    ok : bool
        The certificate proves the verdict.
    kind : str
        ``"forces"`` (force-closure), ``"twist"`` (not force-closure) or ``"none"``.
    wrench_residual : float
        max_j ‖G f^(j) - v_j‖ after lifting each f^(j) into its cone (forces).
    cone_violation : float
        Largest cone violation of the raw certificate forces, relative to Σ f_n.
    twist_margin : float
        min_i ζ_i(u) of the unit certificate twist, from d = Gᵀu (twist).
    twist_norm_error : float
        |‖u‖ - 1|.
    message : str
    """

    ok: bool
    kind: str
    wrench_residual: float = math.nan
    cone_violation: float = math.nan
    twist_margin: float = math.nan
    twist_norm_error: float = math.nan
    message: str = ""


@dataclass
class OracleResult:
    """Force-closure verdict for fixed contacts, with its evidence.

    Attributes
    ----------
    grasp : Grasp
        The grasp tested (contacts at the tested placement).
    kappa : float
    force_closure : bool or None
        True / False when certified, None when undecided.
    zeta_star : float
        Best value of ζ* = max_{‖u‖=1} min_i ζ_i(u).
    zeta_lower, zeta_upper : float
        Certified bracket of ζ*.
    twist : (6,) float
        Unit twist u attaining ``zeta_lower`` (the consistent motion when not
        force-closure).
    forces : (7, q) float or None
        Contact forces realising the simplex vertices (force-closure evidence).
    closure_margin : float
        s* of the closure program (> 0 for force-closure).
    status : str
    solve_time : float
        Seconds spent in Clarabel.
    """

    grasp: Grasp
    kappa: float
    force_closure: bool | None
    zeta_star: float
    zeta_lower: float
    zeta_upper: float
    twist: np.ndarray
    forces: np.ndarray | None
    closure_margin: float
    status: str
    solve_time: float
    tol: Tolerances = field(default=DEFAULT, repr=False)

    @property
    def verdict(self) -> str:
        return {True: "force-closure", False: "not force-closure", None: "undecided"}[self.force_closure]

    def __repr__(self) -> str:
        return (f"OracleResult({self.verdict}, zeta*={self.zeta_star:.6g} in "
                f"[{self.zeta_lower:.6g}, {self.zeta_upper:.6g}], kappa={self.kappa:g}, "
                f"m={self.grasp.m}, status={self.status!r}, solve_time={self.solve_time:.3g} s)")

    def verify(self) -> Verification:
        """Re-check the evidence with numpy only (no solver)."""
        return verify_certificate(self.grasp, self.kappa, self.force_closure, self.twist,
                                  self.forces, self.tol)


def cone_violations(layout: Layout, F: np.ndarray, mu: np.ndarray, mu_s: np.ndarray) -> np.ndarray:
    """Vectorised :func:`conegrasp.cones.models.friction_cone_violation` (cones (16)-(19)).

    Parameters
    ----------
    layout : Layout
    F : (k, q) float
        k force vectors in physical components [f_n, f_o, f_t(, f_s)] per contact.
    mu, mu_s : (m,) float
        Effective friction.

    Returns
    -------
    (k, m) float
        max(0, −f_n, need − f_n) per contact, need the normal force the
        tangential/torsional components require (inf if μ = 0 and they are not 0).
    """
    ix = layout.index
    F = np.atleast_2d(np.asarray(F, dtype=float))
    fn = F[:, ix.qn]
    viol = np.maximum(0.0, -fn)
    if ix.fric.size:
        ft = np.hypot(F[:, ix.qo], F[:, ix.qt])
        muf = np.asarray(mu, dtype=float)[ix.fric]
        with np.errstate(divide="ignore", invalid="ignore"):
            need = np.where(muf > 0, ft / np.where(muf > 0, muf, 1.0), np.where(ft > 0, np.inf, 0.0))
            if ix.soft.size:
                fs = np.abs(F[:, ix.qs])
                mus = np.asarray(mu_s, dtype=float)[ix.soft]
                b = np.where(mus > 0, fs / np.where(mus > 0, mus, 1.0), np.where(fs > 0, np.inf, 0.0))
                e, l_ = ix.soft_in_fric_e, ix.soft_in_fric_l
                need[:, e] = np.hypot(need[:, e], b[:, ix.e_in_soft])
                need[:, l_] = need[:, l_] + b[:, ix.l_in_soft]
        viol[:, ix.fric] = np.maximum(viol[:, ix.fric], need - fn[:, ix.fric])
    return viol


def verify_certificate(grasp: Grasp, kappa: float, force_closure, twist, forces,
                       tol: Tolerances = DEFAULT, *, G: np.ndarray | None = None) -> Verification:
    """Plain-numpy check of a force-closure or consistent-twist certificate.

    Force-closure: the forces, lifted into their cones, must realise wrenches
    within half the simplex inradius of each simplex vertex, so that the
    origin lies inside their convex hull. Not force-closure: the unit twist
    must give min_i ζ_i(u) ≥ -zero_margin·scale, computed from d = Gᵀu.

    Parameters
    ----------
    G : (6, q) float, optional
        The grasp matrix, if already at hand (the oracle passes the one it
        assembled); by default it is rebuilt block by block with
        :meth:`Grasp.grasp_matrix`, independently of the solver path.
    """
    if G is None:
        G = grasp.grasp_matrix()
    mu, mu_s = grasp.friction(kappa)
    layout = layout_of(grasp)
    ix = layout.index
    if force_closure is True:
        if forces is None:
            return Verification(False, "forces", message="no forces given")
        F = np.asarray(forces, dtype=float)
        if F.shape != (SIMPLEX.shape[0], ix.q):
            return Verification(False, "forces", message=f"forces must be {(SIMPLEX.shape[0], ix.q)}, "
                                f"got {F.shape}")
        viol = cone_violations(layout, F, mu, mu_s)              # (J, m)
        total = F[:, ix.qn].sum(axis=1)                          # Σ_i f_in per vertex
        worst_cone = float(np.max(viol / np.maximum(total, 1e-300)[:, None]))
        Fl = F.copy()
        Fl[:, ix.qn] += viol                                     # lift into the cones
        W = Fl @ G.T                                             # (J, 6) realised wrenches
        res = np.linalg.norm(W - SIMPLEX, axis=1)
        worst_res = float(np.max(res)) if np.all(np.isfinite(res)) else math.inf
        ok = bool(worst_res < 0.5 * SIMPLEX_INRADIUS)
        msg = "origin inside the realised simplex"
        if not ok and np.all(np.isfinite(W)):
            # evidence mapped from another frame: the realised wrenches need not be the
            # reference simplex; the origin must still have positive barycentric coordinates
            lam = _barycentric_origin(W)
            if lam is not None and float(np.min(lam)) > tol.barycentric:
                ok, msg = True, (f"origin inside the realised simplex (barycentric coordinates "
                                 f">= {float(np.min(lam)):.2e})")
        return Verification(ok, "forces", wrench_residual=worst_res, cone_violation=worst_cone,
                            message=msg if ok else "realised wrenches too far from the simplex")
    if force_closure is False:
        u = np.asarray(twist, dtype=float) if twist is not None else np.full(6, np.nan)
        if u.shape != (6,) or not np.all(np.isfinite(u)):
            return Verification(False, "twist", message="twist must be 6 finite numbers")
        nerr = abs(float(np.linalg.norm(u)) - 1.0)
        d = G.T @ u
        z = min(margin_from_movement(c.type, d[sl], mu[i], mu_s[i])
                for i, (c, sl) in enumerate(zip(grasp.contacts, grasp.block_slices())))
        ok = z >= -tol.zero_margin * grasp.scale() and nerr < 1e-9
        return Verification(ok, "twist", twist_margin=float(z), twist_norm_error=nerr,
                            message="G^T u lies in the dual cones" if ok else
                            "twist is not consistent")
    return Verification(False, "none", message="undecided: no certificate either way")


def _barycentric_origin(W: np.ndarray) -> np.ndarray | None:
    """Barycentric coordinates of the origin w.r.t. the simplex with vertices W (7, 6).

    Solves [Wᵀ; 1ᵀ] λ = [0; 1]; None when the vertices are affinely dependent
    (condition number past 1e12) so the coordinates mean nothing.
    """
    M = np.vstack([W.T, np.ones(W.shape[0])])
    try:
        if np.linalg.cond(M) > 1e12:
            return None
        return np.linalg.solve(M, np.concatenate([np.zeros(W.shape[1]), [1.0]]))
    except np.linalg.LinAlgError:
        return None


def _cvxpy_closure(grasp: Grasp, kappa: float, tol: Tolerances) -> OracleResult:
    """Last fallback: the closure program in cvxpy, solved by SCS (another conic solver).

    Gives force-closure evidence only (forces, re-verified in numpy); any
    other outcome is reported as undecided.
    """
    import cvxpy as cp

    t0 = time.perf_counter()
    problem, _, s = build_closure_problem(grasp, kappa)
    try:
        problem.solve(solver=cp.SCS, eps=1e-8, max_iters=5000)
    except cp.error.SolverError as exc:
        raise SolverError("scs", "failed", str(exc)) from exc
    layout = layout_of(grasp)
    mu, mu_s = grasp.friction(kappa)
    X = next(v.value for v in problem.variables() if v.name() == "x")
    sv = float(s.value) if s.value is not None else math.nan
    t = time.perf_counter() - t0
    if X is not None and sv > tol.decision:
        forces = layout.forces_from_scaled(np.asarray(X).T / sv, mu, mu_s)
        ver = verify_certificate(grasp, kappa, True, None, forces, tol)
        if ver.ok:
            return OracleResult(grasp, kappa, True, math.nan, -math.inf, 0.0, np.full(6, np.nan),
                                forces, sv, f"cvxpy/SCS {problem.status}", t, tol)
    return OracleResult(grasp, kappa, None, math.nan, -math.inf, math.inf, np.full(6, np.nan),
                        None, sv, f"cvxpy/SCS {problem.status} (s = {sv:.3g})", t, tol)


# ---------------------------------------------------------------------------
# The oracle
# ---------------------------------------------------------------------------

def _zeta_scaled(layout: Layout, Gh: np.ndarray, u: np.ndarray) -> float:
    """ζ(u/‖u‖) = min_i ζ_i from the scaled movement Ĝᵀu (same value as :func:`_zeta`)."""
    n = math.sqrt(float(u @ u))
    return float(np.min(layout.margins_scaled(Gh, u / n))) if n > 0 else -math.inf


def ascend_twist(grasp: Grasp, kappa: float, u0: np.ndarray, *, max_iter: int = 100,
                 tol: Tolerances = DEFAULT, Gh: np.ndarray | None = None) -> tuple[np.ndarray, float, int]:
    """Local ascent of ζ(u) = min_i ζ_i(u) on the unit sphere from u0.

    Each step solves ``max t s.t. ζ_i(v) ≥ t, u_kᵀv = 1`` and sets
    u_{k+1} = v/‖v‖; while ζ < 0 this never decreases ζ.

    Returns
    -------
    u : (6,) float
        Unit twist reached.
    zeta : float
        ζ(u).
    iterations : int
    """
    layout = layout_of(grasp)
    prog = _programs(layout)
    if Gh is None:
        from ..cones.conic import scaled_matrix
        Gh = scaled_matrix(grasp, kappa)
    u = np.asarray(u0, dtype=float)
    u = u / np.linalg.norm(u)
    z = _zeta_scaled(layout, Gh, u)
    step_tol = 1e-13 * grasp.scale()
    for it in range(1, max_iter + 1):
        if z >= 0:
            return u, z, it - 1
        try:
            v, t, status = prog.twist_step(Gh, u, tol)
        except SolverError:  # an ascent step that fails keeps the point reached
            prog._tw_solver = None
            return u, z, it
        if status not in _OK and status not in _ALMOST or not np.all(np.isfinite(v)):
            return u, z, it
        unew = v / np.linalg.norm(v)
        znew = _zeta_scaled(layout, Gh, unew)
        if znew <= z + step_tol:
            if znew > z:
                u, z = unew, znew
            return u, z, it
        u, z = unew, znew
    return u, z, max_iter


class Oracle:
    """Certified fixed-contact force-closure oracle (Clarabel, exact cones).

    Parameters
    ----------
    tol : Tolerances
    value : bool
        Also compute ζ* when force-closure (local ascent); otherwise only the
        verdict and the certified bracket are returned.
    extra_starts : int
        Random extra starts for the ζ* ascent (with ``rng``).
    rng : numpy.random.Generator or int or None
    """

    def __init__(self, tol: Tolerances = DEFAULT, value: bool = True, extra_starts: int = 4,
                 rng=0):
        self.tol = tol
        self.value = value
        self.extra_starts = extra_starts
        self.rng = np.random.default_rng(rng)

    def test(self, grasp: Grasp, kappa: float = 1.0, hints=None) -> OracleResult:
        """Decide force-closure of ``grasp`` (fixed contacts) under reduction rate κ.

        Never raises on a valid grasp. When Clarabel fails numerically or its
        answer does not re-verify, the test falls back, in order, to a freshly
        built solver, then to the same grasp translated to its centroid and
        scaled to unit size (force-closure is invariant under both; the
        evidence is mapped back and re-verified on the grasp as given), then
        to the closure program in cvxpy with SCS. If none gives verified
        evidence the result is undecided, with the failures in ``status``.
        A borderline grasp whose programs solve but decide nothing (closure
        margin and distance both within tolerance) is undecided at once.

        Parameters
        ----------
        hints : sequence of (6,) float, optional
            Twists known to the caller (e.g. the worst twist of a search at
            this placement). They are scored as consistent-motion certificates
            and used as ascent starts; they never change a certified verdict.
        """
        hints = [np.asarray(h, float) / np.linalg.norm(h) for h in (hints or [])
                 if np.linalg.norm(h) > 0 and np.all(np.isfinite(h))]
        kappa = check_kappa(kappa)
        failures = []
        res = None
        for attempt in ("cached", "fresh", "rescaled", "cvxpy"):
            try:
                if attempt == "rescaled":
                    res = self._rescaled(grasp, kappa, hints)
                elif attempt == "cvxpy":
                    res = _cvxpy_closure(grasp, kappa, self.tol)
                else:
                    res = self._attempt(grasp, kappa, hints, fresh=attempt == "fresh")
            except (SolverError, ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
                failures.append(f"{attempt}: {exc}")
                continue
            if res.force_closure is None:
                break  # a documented undecided: the programs solved, the grasp is borderline
            if attempt in ("cached", "fresh") or res.verify().ok:
                break  # the direct path verifies its own evidence before it answers
            failures.append(f"{attempt}: evidence did not re-verify ({res.status})")
        else:
            t = 0.0 if res is None else res.solve_time
            z = -math.inf if res is None else res.zeta_lower
            u = np.full(6, np.nan) if res is None else res.twist
            return OracleResult(grasp, kappa, None, z, z, math.inf, u, None, math.nan,
                                "undecided: " + "; ".join(failures), t, self.tol)
        if failures:
            res.status = f"{res.status} (after {'; '.join(failures)})"
        return res

    def _rescaled(self, grasp: Grasp, kappa: float, hints) -> OracleResult:
        """The test on the grasp moved to its centroid and scaled to unit size.

        With positions r' = (r − c)/L and torsional friction μ_s' = μ_s/L, a twist
        u' = [ε'; φ'] of the scaled grasp and u = [ε' − φ × c; φ'/L] give the same
        contact movements, and contact forces map by f_s = L f_s'; both are
        mapped back and re-verified on the original grasp.
        """
        from ..cones.models import Contact

        c = grasp.positions.mean(axis=0)
        L = grasp.scale()
        scaled = Grasp(tuple(Contact(k.type, (k.position - c) / L, k.normal, k.mu, k.mu_s / L,
                                     k.name, k.where) for k in grasp.contacts), grasp.name)
        hints_s = [np.concatenate([h[:3] + np.cross(h[3:], c), h[3:] * L]) for h in hints]
        r = self._attempt(scaled, kappa, hints_s, fresh=True)
        layout = layout_of(grasp)
        mu, mu_s = grasp.friction(kappa)
        G, Gh = layout.matrices(grasp.positions, grasp.normals, mu, mu_s)

        def back(u_s):
            phi = u_s[3:] / L
            u = np.concatenate([u_s[:3] - np.cross(phi, c), phi])
            return u / np.linalg.norm(u)

        u = back(r.twist) if np.all(np.isfinite(r.twist)) else r.twist
        z = _zeta_scaled(layout, Gh, u) if np.all(np.isfinite(u)) else -math.inf
        forces = None
        if r.forces is not None:
            forces = np.array(r.forces, float)
            forces[:, layout.index.qs] *= L
        status = f"{r.status} (rescaled)"
        if r.force_closure is True:
            return OracleResult(grasp, kappa, True, z, z, 0.0, u, forces, r.closure_margin,
                                status, r.solve_time, self.tol)
        if r.force_closure is False and z >= -self.tol.zero_margin * grasp.scale():
            return OracleResult(grasp, kappa, False, max(z, 0.0), z, math.inf, u, None,
                                r.closure_margin, status, r.solve_time, self.tol)
        return OracleResult(grasp, kappa, None, z, z, math.inf, u, None, r.closure_margin,
                            status, r.solve_time, self.tol)

    def _attempt(self, grasp: Grasp, kappa: float, hints, fresh: bool = False) -> OracleResult:
        """One run of the closure and distance programs (see the module docstring)."""
        tol = self.tol
        layout = layout_of(grasp)
        prog = _programs(layout)
        mu, mu_s = grasp.friction(kappa)
        G, Gh = layout.matrices(grasp.positions, grasp.normals, mu, mu_s)
        ix = layout.index
        scale = grasp.scale()
        t0 = time.perf_counter()
        s, X, duals, status, t_solve = prog.closure(Gh, tol, fresh=fresh)
        dnorm = np.linalg.norm(duals, axis=1)
        if s > tol.decision:
            forces = layout.forces_from_scaled(X / s, mu, mu_s)          # (7, q)
            ver = verify_certificate(grasp, kappa, True, None, forces, tol, G=G)
            if ver.ok:
                # certified upper bound on ζ*: ball of radius s/(6 max_j N_j) lies in K
                N = float(np.max(forces[:, ix.qn].sum(axis=1)))
                upper = -SIMPLEX_INRADIUS / N
                starts = [-d for d, dn in zip(duals, dnorm) if dn > 0] + hints
                starts += list(self.rng.standard_normal((self.extra_starts, 6)))
                best_u, best_z = None, -math.inf
                if self.value:
                    for u0 in starts:
                        u, z, _ = ascend_twist(grasp, kappa, u0, tol=tol, Gh=Gh)
                        if z > best_z:
                            best_u, best_z = u, z
                else:
                    U0 = np.array(starts)
                    U0 = U0 / np.linalg.norm(U0, axis=1, keepdims=True)
                    Z = np.min(layout.margins_scaled(Gh, U0), axis=1)
                    k = int(np.argmax(Z))
                    best_u, best_z = U0[k], float(Z[k])
                t_solve = time.perf_counter() - t0
                return OracleResult(grasp, kappa, True, best_z, best_z, upper, best_u, forces, s,
                                    status, t_solve, tol)
        # not (verifiably) force-closure: nearest point of K to the origin
        x, dstatus, _, u_dual = prog.distance(Gh, tol)
        w = Gh @ x
        dist = float(np.linalg.norm(w))
        candidates = []
        if dist > 0:
            candidates.append(w / dist)
        nd = float(np.linalg.norm(u_dual))
        if nd > 0:
            candidates += [u_dual / nd, -u_dual / nd]
        U, S, _ = np.linalg.svd(G)
        if S[-1] < tol.rank * max(S[0], 1.0) or G.shape[1] < 6:
            candidates.append(U[:, -1])
        candidates += [-d / dn for d, dn in zip(duals, dnorm) if dn > 0]
        candidates += hints
        scored = [(_zeta_scaled(layout, Gh, u), u) for u in candidates]
        z, u = max(scored, key=lambda p: p[0])
        t_solve = time.perf_counter() - t0
        if z >= -tol.zero_margin * scale:
            # ζ* ≤ ‖w*‖ because w* ∈ K; ζ* ≥ ζ(u)
            return OracleResult(grasp, kappa, False, max(z, 0.0), z, max(dist, z), u, None, s,
                                dstatus, t_solve, tol)
        return OracleResult(grasp, kappa, None, z, z, max(dist, 0.0), u, None, s,
                            f"undecided (closure s*={s:.3g}, distance {dist:.3g})", t_solve, tol)


def check_fixed(grasp: Grasp, kappa: float = 1.0, **kwargs) -> OracleResult:
    """Convenience: ``Oracle(**kwargs).test(grasp, kappa)``."""
    return Oracle(**kwargs).test(grasp, kappa)


# ---------------------------------------------------------------------------
# cvxpy formulation (inspection, cross-check)
# ---------------------------------------------------------------------------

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

