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
from typing import NamedTuple

import numpy as np

from ..cones.conic import Layout, layout_of
from ..cones.kernels import compiled, pure
from ..errors import SolverError
from ..grasp import Grasp, check_kappa
from ..numerics import DEFAULT, Tolerances
from ..solvers import clarabel_
from ..verdict import Verdict
from .build import SIMPLEX, SIMPLEX_INRADIUS, build_closure_problem, programs, regular_simplex
from .certify import Verification, cone_violations, verify_certificate
from . import twistjit
from .inner import ZetaBracket, verify_inner, zeta_bracket

__all__ = ["Oracle", "OracleResult", "Verification", "check_fixed", "ascend_twist",
           "verify_certificate", "cone_violations", "build_closure_problem", "regular_simplex",
           "SIMPLEX", "SIMPLEX_INRADIUS", "cvxpy_closure", "ZetaBracket", "zeta_star_bracket",
           "zeta_bracket", "verify_inner"]


class _ClosureStep(NamedTuple):
    """What :meth:`Oracle._closure` returns."""

    layout: Layout
    G: np.ndarray
    Gh: np.ndarray
    s: float
    duals: np.ndarray
    status: str
    forces: np.ndarray | None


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
    def verdict(self) -> Verdict:
        """:class:`~conegrasp.verdict.Verdict` (compares equal to its string)."""
        return Verdict.of(self.force_closure)

    def __repr__(self) -> str:
        return (f"OracleResult({self.verdict}, zeta*={self.zeta_star:.6g} in "
                f"[{self.zeta_lower:.6g}, {self.zeta_upper:.6g}], kappa={self.kappa:g}, "
                f"m={self.grasp.m}, status={self.status!r}, solve_time={self.solve_time:.3g} s)")

    def verify(self) -> Verification:
        """Re-check the evidence with numpy only (no solver)."""
        return verify_certificate(self.grasp, self.kappa, self.force_closure, self.twist,
                                  self.forces, self.tol)

    def to_dict(self, verification: Verification | None = None) -> dict:
        """JSON-ready summary (the ``oracle`` object of ``conegrasp check --json``): the
        verdict, ζ* with its bracket, s* (``closure_margin``), the solver status, the
        evidence re-checked in numpy (``evidence`` = forces or twist, ``verified``, residuals)
        and the forces. ``verification`` is :meth:`verify`'s answer when already at hand."""
        from ..jsonable import jsonable

        cert = self.verify() if verification is None else verification
        return jsonable({
            "verdict": self.verdict, "zeta_star": self.zeta_star, "zeta_lower": self.zeta_lower,
            "zeta_upper": self.zeta_upper, "closure_margin": self.closure_margin,
            "status": self.status, "evidence": cert.kind, "verified": cert.ok,
            "wrench_residual": cert.wrench_residual, "cone_violation": cert.cone_violation,
            "twist_margin": cert.twist_margin, "forces": self.forces})

    def to_json(self, indent: int | None = 2) -> str:
        """:meth:`to_dict` as JSON text."""
        import json

        return json.dumps(self.to_dict(), indent=indent)

    def _repr_html_(self) -> str:
        from ..display import html_table

        return html_table("OracleResult", [
            ("verdict", self.verdict), ("ζ*", self.zeta_star),
            ("ζ* bracket", [self.zeta_lower, self.zeta_upper]), ("κ", self.kappa),
            ("contacts", self.grasp.m), ("time (s)", self.solve_time)])


def cvxpy_closure(grasp: Grasp, kappa: float, tol: Tolerances) -> OracleResult:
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

def zeta_scaled(layout: Layout, Gh: np.ndarray, u: np.ndarray) -> float:
    """ζ(u/‖u‖) = min_i ζ_i from the scaled movement Ĝᵀu (the same value as
    :meth:`conegrasp.grasp.Grasp.margin` of the unit twist): the kernel
    :func:`conegrasp.oracle.twistjit.zeta` (compiled, or its block law on floats), numpy's
    :meth:`~conegrasp.cones.conic.Layout.margins_scaled` with an SFCl contact."""
    prog = programs(layout)
    blocks = prog.cone_blocks
    if blocks is None:            # an SFCl contact (a max law): numpy
        n = math.sqrt(float(u @ u))
        if not n > 0:
            return -math.inf
        return float(np.min(layout.margins_scaled(Gh, u / n)))
    if compiled():
        return twistjit.zeta(np.ascontiguousarray(Gh, dtype=float), blocks[0], blocks[1],
                             np.ascontiguousarray(u, dtype=float))
    # the block law on Python floats, from numpy's Ĝᵀu
    n = math.sqrt(float(u @ u))
    if not n > 0:
        return -math.inf
    return pure(twistjit.block_min)((u @ Gh).tolist(), *prog.cone_lists) / n


#: an ascent whose iterate comes within this angle (1 − cos) of a point that an earlier
#: ascent of the same grasp passed through stops there: from there on it would follow
#: (to the solver's accuracy) the earlier path, whose end is already among the results
ASCENT_MERGE = 1e-10


def ascend_twist(grasp: Grasp, kappa: float, u0: np.ndarray, *, max_iter: int = 100,
                 tol: Tolerances = DEFAULT, Gh: np.ndarray | None = None,
                 visited: list | None = None,
                 scale: float | None = None) -> tuple[np.ndarray, float, int]:
    """Local ascent of ζ(u) = min_i ζ_i(u) on the unit sphere from u0.

    Each step solves ``max t s.t. ζ_i(v) ≥ t, u_kᵀv = 1`` and sets
    u_{k+1} = v/‖v‖; while ζ < 0 this never decreases ζ.

    ``Gh`` and ``scale`` are the grasp's scaled matrix at κ and its size
    (:meth:`~conegrasp.grasp.Grasp.scale`), when the caller has them.

    ``visited`` (a list of unit twists, shared by the ascents of one grasp)
    collects the iterates; an ascent reaching within :data:`ASCENT_MERGE` of
    one of them stops (its end would be that earlier ascent's).

    Returns
    -------
    u : (6,) float
        Unit twist reached.
    zeta : float
        ζ(u).
    iterations : int
    """
    layout = layout_of(grasp)
    prog = programs(layout)
    if Gh is None:
        from ..cones.conic import scaled_matrix
        Gh = scaled_matrix(grasp, kappa)
    u0 = np.asarray(u0, dtype=float)
    step_tol = 1e-13 * (grasp.scale() if scale is None else scale)
    n0 = 0 if visited is None else len(visited)
    V = np.empty((n0 + max_iter + 1, 6))
    if n0:
        V[:n0] = visited
    blocks = prog.cone_blocks
    if blocks is not None and compiled():
        # the whole ascent compiled; where a step fails, the whole ascent again by the
        # reference below (from u0, with the visited list as it was)
        status, u, z, it, nv = twistjit.ascend(np.ascontiguousarray(Gh, dtype=float), blocks,
                                               u0, (max_iter, step_tol, 10.0),
                                               (V, n0, ASCENT_MERGE, visited is not None))
        if status == 0:
            if visited is not None:
                visited.extend(V[n0:nv].copy())
            return u, z, it
    _, u, z, it, nv = _reference_ascent(layout, prog, tol)(
        Gh, (None, None), u0, (max_iter, step_tol, 10.0),
        (V, n0, ASCENT_MERGE, visited is not None))
    if visited is not None:
        visited.extend(V[n0:nv].copy())
    return u, z, it


def _reference_ascent(layout: Layout, prog, tol: Tolerances):
    """The ascent loop (:func:`conegrasp.oracle.twistjit.ascend`) with Clarabel's twist step
    and numpy's ζ: the reference of the compiled ascent, and the ascent where the compiled
    kernels are off or a contact is SFCl."""
    def step(Gh, start, size, u, radius):
        try:
            v, t, status = prog.twist_step(Gh, u, tol, radius)
        except SolverError:  # an ascent step that fails keeps the point reached
            prog.reset_twist_solver()
            return False, u, 0.0
        ok = status in clarabel_.SOLVED | clarabel_.ALMOST_SOLVED
        return ok, v, t

    def zeta_of(Gh, start, size, u):
        return zeta_scaled(layout, Gh, u)

    return twistjit.reference_ascend(step, zeta_of)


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
                    res = cvxpy_closure(grasp, kappa, self.tol)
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

    def certifies_closure(self, grasp: Grasp, kappa: float = 1.0) -> bool:
        """Does :meth:`test` certify force-closure? The same answer, for less work.

        For searches that need only the yes (the smallest friction, the
        critical κ: only a certified force-closure counts, an undecided grasp
        counts as not). The closure program runs, and its forces are
        re-verified in numpy; when it finds no verified closure, the evidence
        of the other answer (the distance program, the consistent twist) is not
        computed, because :meth:`test` would then answer not force-closure or
        undecided, both "no" here. A numerical failure falls back to the whole
        :meth:`test` with its fallbacks.
        """
        kappa = check_kappa(kappa)
        try:
            return self._closure(grasp, kappa).forces is not None
        except (SolverError, ValueError, ArithmeticError, np.linalg.LinAlgError):
            return self.test(grasp, kappa).force_closure is True

    def _closure(self, grasp: Grasp, kappa: float, fresh: bool = False) -> "_ClosureStep":
        """The closure program on the grasp and, when its margin s clears the decision
        band, its contact forces re-verified in numpy (``forces`` None otherwise)."""
        layout = layout_of(grasp)
        mu, mu_s = grasp.friction(kappa)
        G, Gh = layout.matrices(grasp.positions, grasp.normals, mu, mu_s)
        s, X, duals, status, _ = programs(layout).closure(Gh, self.tol, fresh=fresh)
        forces = None
        if s > self.tol.decision:
            f = layout.forces_from_scaled(X / s, mu, mu_s)          # (7, q)
            if verify_certificate(grasp, kappa, True, None, f, self.tol, G=G).ok:
                forces = f
        return _ClosureStep(layout, G, Gh, s, duals, status, forces)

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
        z = zeta_scaled(layout, Gh, u) if np.all(np.isfinite(u)) else -math.inf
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
        scale = grasp.scale()
        t0 = time.perf_counter()
        layout, G, Gh, s, duals, status, forces = self._closure(grasp, kappa, fresh=fresh)
        ix = layout.index
        prog = programs(layout)
        dnorm = np.linalg.norm(duals, axis=1)
        if forces is not None:
            # certified upper bound on ζ*: ball of radius s/(6 max_j N_j) lies in K
            N = float(np.max(forces[:, ix.qn].sum(axis=1)))
            upper = -SIMPLEX_INRADIUS / N
            starts = [-d for d, dn in zip(duals, dnorm) if dn > 0] + hints
            starts += list(self.rng.standard_normal((self.extra_starts, 6)))
            best_u, best_z = None, -math.inf
            if self.value:
                visited: list = []
                for u0 in starts:
                    u, z, _ = ascend_twist(grasp, kappa, u0, tol=tol, Gh=Gh, visited=visited)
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
        scored = [(zeta_scaled(layout, Gh, u), u) for u in candidates]
        z, u = max(scored, key=lambda p: p[0])
        t_solve = time.perf_counter() - t0
        if z >= -tol.zero_margin * scale:
            # ζ* ≤ ‖w*‖ because w* ∈ K; ζ* ≥ ζ(u)
            return OracleResult(grasp, kappa, False, max(z, 0.0), z, max(dist, z), u, None, s,
                                dstatus, t_solve, tol)
        return OracleResult(grasp, kappa, None, z, z, max(dist, 0.0), u, None, s,
                            f"undecided (closure s*={s:.3g}, distance {dist:.3g})", t_solve, tol)


def zeta_star_bracket(result: OracleResult, *, rel_tol: float = 1e-7, max_iter: int = 60,
                      time_limit: float = 30.0) -> ZetaBracket:
    """A certified ζ* ∈ [lower, upper] for a force-closure oracle result, tight to
    ``rel_tol`` when the time allows (:func:`conegrasp.oracle.inner.zeta_bracket`: an inner
    polytope of K, re-checked in numpy). ``upper`` is NaN when not force-closure or when
    the construction could not be verified (the result's own ``zeta_upper`` then stands).

    The ascent's ζ* can be a local maximum (grasps with several); the bracket's lower end is
    then raised by ascents from the inner polytope's nearest facets, and the result is
    updated in place to the value the bracket closes on (``zeta_star``, ``zeta_lower`` and
    ``twist``; its own ``zeta_upper``, the simplex bound, stays)."""
    if result.force_closure is not True or not result.zeta_lower < 0:
        return ZetaBracket(result.zeta_lower, math.nan, np.zeros((0, 6)), np.zeros((0, 0)),
                           np.zeros((0, 6), int), np.zeros((0, 6)), 0, False, 0.0,
                           result.twist)
    grasp, kappa, tol = result.grasp, result.kappa, result.tol
    from ..cones.conic import scaled_matrix
    Gh = scaled_matrix(grasp, kappa)
    visited: list = []

    def polish(u):
        v, z, _ = ascend_twist(grasp, kappa, u, tol=tol, Gh=Gh, visited=visited)
        return v, z

    zb = zeta_bracket(grasp, kappa, result.twist, result.zeta_lower, rel_tol=rel_tol,
                      max_iter=max_iter, time_limit=time_limit, polish=polish)
    if zb.lower > result.zeta_lower:
        result.zeta_star = result.zeta_lower = zb.lower
        result.twist = zb.twist
    return zb


def check_fixed(grasp: Grasp, kappa: float = 1.0, **kwargs) -> OracleResult:
    """Convenience: ``Oracle(**kwargs).test(grasp, kappa)``."""
    return Oracle(**kwargs).test(grasp, kappa)


# ---------------------------------------------------------------------------
# cvxpy formulation (inspection, cross-check)
# ---------------------------------------------------------------------------
