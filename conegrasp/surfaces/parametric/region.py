"""Regions on a parametric patch (eq. (11)): the part inside a Euclidean ball, its best placement.

The region of a contact planned at r0 = r(p0) is the part of the patch inside
the *Euclidean* ball of radius ρ — a ball in space, not a box in parameter
space:

    R = {r(p) : p ∈ D, ‖r(p) − r0‖ ≤ ρ}.

Its local parameters are the patch's own; the surface supplies the points,
normals and Jacobians and an enclosing parameter box
(:meth:`~conegrasp.surfaces.parametric.ParametricSurface.param_box`).
"""

from __future__ import annotations

import math

import numpy as np

from ...cones.margin import contact_margins, margin_grad
from ...cones.models import TYPE_CODES
from ..base import Region
from ..drawing import grid_triangles, parameter_grid

#: Boundary / interior sample points of a region cached for best_placement.
N_CACHED_SAMPLES = 48
#: SLSQP refinements started by best_placement (from the best distinct candidates).
N_REFINE = 1
#: Bisection steps of :meth:`PatchRegion.boundary_params` (vectorised over the rays).
BOUNDARY_BISECTIONS = 50
#: Two candidates of best_placement are distinct when their parameters differ by more
#: than this fraction of the parameter box.
DISTINCT_REL = 0.05
#: A warm start within this of the best sample's ζ_i counts as the best candidate.
WARM_START_TIE = 1e-12
#: SLSQP ``ftol`` and iterations of best_placement's refinements.
REFINE_FTOL = 1e-14
REFINE_MAXITER = 60


class PatchRegion(Region):
    """The part of a patch inside the ball ‖r(p) − r0‖ ≤ ρ (eq. (11)).

    The local parameters are the patch's own parameters p = (p1, p2); for a
    periodic parameter they are taken around the planned p0 (no wrapping).

    Parameters
    ----------
    surface : ParametricSurface
    p0 : (2,) float
        Parameters of the planned point r0.
    rho : float
        Ball radius (length units).
    """

    dim = 2
    #: SLSQP refinements per best_placement (best distinct samples; plus p_start)
    n_refine = N_REFINE

    def __init__(self, surface, p0, rho: float):
        self.surface = surface
        self.p0 = np.asarray(p0, float)
        self.rho = float(rho)
        r0, n0, dr0, _ = surface.frame(self.p0)
        self.center, self.center_normal = r0, n0
        self._dr0 = dr0
        self._box = surface.param_box(self.p0, self.rho)
        self._cache = None
        self._last = None

    @property
    def surface_kind(self) -> str:
        """The patch's ``kind`` (``"cylinder"``, ``"torus"``, ``"sphere"``, ``"parametric"``)."""
        return self.surface.kind

    @property
    def algebraic(self) -> str | None:
        """``"curved"`` on a patch that writes its points as polynomials (cylinder, torus)."""
        return "curved" if hasattr(self.surface, "polynomial_point") else None

    def polynomial_point(self, algebra, index: int):
        if self.algebraic is None:
            return super().polynomial_point(algebra, index)
        return self.surface.polynomial_point(self, algebra, index)

    def describe(self) -> str:
        return f"{type(self).__name__} of a {type(self.surface).__name__}"

    def initial(self):
        return self.p0.copy()

    def evaluate(self, p):
        # SLSQP asks for the objective and the ball constraint at the same point: keep the
        # last frame (callers get fresh copies, so the cache cannot be altered through them)
        p = np.asarray(p, float)
        key = p.tobytes()
        if self._last is None or self._last[0] != key:
            self._last = (key, self.surface.frame(p))
        return tuple(a.copy() for a in self._last[1])

    def ball_gap(self, p):
        r, _, dr, _ = self.evaluate(p)
        e = r - self.center
        return self.rho ** 2 - float(e @ e), -2.0 * (dr.T @ e)

    def bounds(self):
        return list(self._box)

    def _clip(self, P):
        lo = np.array([b[0] for b in self._box]); hi = np.array([b[1] for b in self._box])
        return np.clip(P, lo, hi)

    def _inside(self, P):
        return np.linalg.norm(self.surface.points(self._clip(P)) - self.center, axis=1) <= self.rho

    def boundary_params(self, angles: np.ndarray) -> np.ndarray:
        """(k, 2) parameters where rays from p0 leave the region.

        A ray starts at p0 along the parameter direction mapped from the unit
        tangent at ``angle`` (metric-corrected, so that ‖r − r0‖ ≈ t); it ends
        where it leaves the ball or the parameter box (bisection,
        :data:`BOUNDARY_BISECTIONS` steps).
        """
        angles = np.atleast_1d(np.asarray(angles, float))
        E = self._dr0
        Q, _ = np.linalg.qr(E)
        W = np.outer(np.cos(angles), Q[:, 0]) + np.outer(np.sin(angles), Q[:, 1])  # (k,3)
        D = np.linalg.lstsq(E, W.T, rcond=None)[0].T                                # (k,2)
        lo = np.array([b[0] for b in self._box]); hi = np.array([b[1] for b in self._box])
        with np.errstate(divide="ignore", invalid="ignore"):
            tmax_hi = np.where(D > 0, (hi - self.p0) / D, np.inf)
            tmax_lo = np.where(D < 0, (lo - self.p0) / D, np.inf)
        t_box = np.minimum(tmax_hi, tmax_lo).min(axis=1)
        t_hi = np.minimum(t_box, 4.0 * self.rho)
        # first exit along the ray: scan, then bisect the first bracket
        ts = np.linspace(0.0, 1.0, 33)[1:]
        a = np.zeros(len(angles)); b = t_hi.copy()
        found = np.zeros(len(angles), bool)
        for s in ts:
            t = s * t_hi
            ins = self._inside(self.p0 + t[:, None] * D)
            newly = ~found & ~ins
            b[newly] = t[newly]
            found |= newly
            a[~found] = t[~found]
        for _ in range(BOUNDARY_BISECTIONS):
            mid = 0.5 * (a + b)
            ins = self._inside(self.p0 + mid[:, None] * D)
            a = np.where(ins, mid, a); b = np.where(ins, b, mid)
        a = np.where(found, a, t_hi)
        return self._clip(self.p0 + a[:, None] * D)

    def triangulation(self, lift: float = 0.0) -> np.ndarray:
        """The triangles of a 61 × 61 grid of the parameter box whose centroids lie in the
        ball, ``lift`` outside the surface."""
        s = self.surface
        P, PP = parameter_grid(s, self.bounds(), 61)
        N = s.normals(PP).reshape(P.shape)
        tris = grid_triangles(P - lift * N)
        inside = np.linalg.norm(tris.mean(axis=1) - self.center, axis=1) <= self.rho
        return tris[inside]

    def outline(self, lift: float = 0.0) -> np.ndarray:
        """The rim at 97 angles (:meth:`boundary_params`, closed), ``lift`` outside the surface."""
        bp = self.boundary_params(np.linspace(0.0, 2 * np.pi, 97))
        return self.surface.points(bp) - lift * self.surface.normals(bp)

    def sample(self, k, rng):
        rng = np.random.default_rng(rng)
        if self.rho == 0 or k == 0:
            return np.tile(self.p0, (k, 1))
        k_b = k - k // 2
        ang_b = math.tau * (np.arange(k_b) + rng.random()) / k_b
        bnd = self.boundary_params(ang_b)
        k_in = k // 2
        if k_in == 0:
            return bnd
        ang_i = math.tau * rng.random(k_in)
        edge = self.boundary_params(ang_i)
        frac = np.sqrt(rng.random(k_in))[:, None]
        inner = self.p0 + frac * (edge - self.p0)
        return np.vstack([inner, bnd])

    def _candidates(self):
        if self._cache is None:
            self._cache = np.vstack([self.p0[None, :],
                                     self.sample(N_CACHED_SAMPLES, np.random.default_rng(12345))])
            self._cache_pts = None
        return self._cache

    def _margins_many(self, u, ctype, mu, mu_s, P):
        R, N = self.surface.points(P), self.surface.normals(P)
        k = len(P)
        return contact_margins(np.asarray(u, float), R, N, np.full(k, TYPE_CODES[ctype]),
                        np.full(k, float(mu)), np.full(k, float(mu_s)))

    #: former private name of :meth:`Region.pull_inside` (kept for callers written before)

    def best_placement(self, u, ctype, mu, mu_s, p_start=None):
        """Maximise ζ_i(u, r(p)) over the region for a fixed twist u.

        Evaluates ζ_i on the cached samples (p0, boundary and interior
        points), the optional ``p_start``, then runs SLSQP with the exact
        gradient (ζ_i's gradient through the point and normal Jacobians) under
        the ball constraint from the :data:`N_REFINE` best distinct candidates
        and from ``p_start`` (only from ``p_start`` when it beats every sample,
        as in the later rounds of the decoupled ascent).
        Regions are small, so ζ_i is close to concave over them and this
        finds the maximum reliably (checked against dense sampling in the tests).
        """
        u = np.asarray(u, float)
        if self.rho == 0:
            return self.p0.copy(), self.margin(u, ctype, mu, mu_s, self.p0)
        C = self._candidates()
        if p_start is not None and np.size(p_start) == 2:
            C = np.vstack([C, self.pull_inside(np.asarray(p_start, float))[None, :]])
        vals = self._margins_many(u, ctype, mu, mu_s, C)
        order = np.argsort(-vals)
        picks = []
        scale_p = max(self._box[0][1] - self._box[0][0], self._box[1][1] - self._box[1][0], 1e-300)
        for j in order:
            if all(np.linalg.norm(C[j] - C[i]) > DISTINCT_REL * scale_p for i in picks):
                picks.append(j)
            if len(picks) == self.n_refine:
                break
        if p_start is not None and np.size(p_start) == 2:
            j_s = len(C) - 1
            if vals[j_s] >= vals[order[0]] - WARM_START_TIE:
                picks = [j_s]              # the warm start is the best candidate: refine it only
            elif j_s not in picks:
                picks.append(j_s)
        best_p, best_z = C[order[0]].copy(), float(vals[order[0]])

        def f(p):
            r, n, dr, dn = self.evaluate(p)
            z, _, gr, gn = margin_grad(ctype, mu, mu_s, u, r, n)
            return -z, -(gr @ dr + gn @ dn)

        cons = [{"type": "ineq", "fun": lambda p: self.ball_gap(p)[0],
                 "jac": lambda p: self.ball_gap(p)[1]}]
        for j in picks:
            from scipy.optimize import minimize  # loaded on first use (start-up cost)
            res = minimize(f, C[j], jac=True, method="SLSQP", bounds=self._box, constraints=cons,
                           options={"ftol": REFINE_FTOL, "maxiter": REFINE_MAXITER})
            p = self.pull_inside(res.x)
            z = self.margin(u, ctype, mu, mu_s, p)
            if z > best_z:
                best_p, best_z = p, z
        return best_p, float(best_z)
