"""Parametric contact surfaces r(φ, ϕ) and their regions (paper Example 2, eq. (11)).

A patch is a map r : D → R³ of two parameters p = (p1, p2) (the paper's φ, ϕ)
over a box domain D (either parameter may be periodic). Its inward unit
normal is built from the partial derivatives,

    n(p) = σ (r_1 × r_2) / ‖r_1 × r_2‖,     σ = ``orientation`` = ±1,

and the region of a contact planned at r0 = r(p0) is the part of the patch
inside the *Euclidean* ball of radius ρ (eq. (11)) — a ball in space, not a
box in parameter space:

    R = {r(p) : p ∈ D, ‖r(p) − r0‖ ≤ ρ}.

Regularity (the paper's ρ^U)
    A region must hold only regular points of the patch: :meth:`rho_upper`
    is the radius at which the ball first reaches the boundary of the domain
    (non-periodic parameters only) or a singular point (r_1 × r_2 = 0, e.g. a
    sphere's poles). :meth:`Surface.region` raises
    :class:`~conegrasp.errors.RegionError` past it.

Classes
    :class:`ParametricSurface` takes Python callables (general patches);
    :class:`Cylinder`, :class:`Torus` and :class:`Sphere` have analytic
    formulas (points, normals, both Jacobians, closest points, ρ^U) and keep
    their shape parameters as plain attributes (``center``, ``axis``,
    ``x_dir``, ``y_dir``, ``radius``/``major_radius``/``minor_radius``,
    parameter ranges, ``side``, ``orientation``) so that other modules can
    model them algebraically.

Grasp-file keys (``surface: {type: ..., ...}``; angles in radians, lengths in
the grasp's unit; every key except the shape's size is optional):

``cylinder``
    ``center`` (a point on the axis), ``axis``, ``radius``; ``x_dir`` (the
    direction of angle 0, default: any normal to the axis), ``y_dir``
    (direction of angle π/2, default ``axis × x_dir``), ``angle_range``
    ([lo, hi], default the full circle, periodic), ``length_range``
    ([lo, hi] of the axial coordinate s, default unbounded), ``side``
    (``outside``: the object is inside the cylinder, the normal points
    to the axis; ``inside``: a bore; default: inferred from the contact's
    normal). r(φ, s) = center + radius (cos φ x_dir + sin φ y_dir) + s axis.
``torus``
    ``center``, ``axis`` (symmetry axis), ``major_radius``, ``minor_radius``;
    ``x_dir``, ``y_dir`` (in the equatorial plane), ``tube_range`` (range
    of the tube angle φ), ``sweep_range`` (range of the sweep angle ϕ),
    ``side``. r(φ, ϕ) = center + (R + a cos φ) d(ϕ) + a sin φ axis with
    d(ϕ) = cos ϕ x_dir + sin ϕ y_dir (the paper's S2).
``sphere``
    ``center``, ``radius``; ``axis`` (polar axis, default z), ``x_dir``,
    ``polar_range`` (θ, default [0, π]), ``azimuth_range`` (φ, default full),
    ``side``. r(θ, φ) = center + radius (sin θ cos φ x_dir + sin θ sin φ y_dir
    + cos θ axis); the poles are singular.

Python users build a general patch with :class:`ParametricSurface`.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares, minimize, minimize_scalar

from ..cones.margin import contact_margins
from ..cones.models import TYPE_CODES, as_scalar, as_vector, unit_normal
from ..errors import InputError
from ..cones.margin import margin_grad
from .base import Region, Surface

TWO_PI = 2.0 * math.pi

#: Relative step of the central finite differences used for the normal's
#: Jacobian of a general patch given without second derivatives.
FD_STEP = 1e-6
#: Grid resolution (per parameter) of the scans used by a general patch
#: (closest point, parameter box, singular points).
GRID = 121
#: ‖r_1 × r_2‖ below this fraction of its largest grid value counts as singular.
SINGULAR_REL = 1e-9
#: Boundary / interior sample points of a region cached for best_placement.
N_CACHED_SAMPLES = 48
#: SLSQP refinements started by best_placement (from the best distinct candidates).
N_REFINE = 1


def _wrap(x):
    """Angle difference wrapped to (−π, π]."""
    return (np.asarray(x, float) + math.pi) % TWO_PI - math.pi


def _frame_axes(axis, x_dir, y_dir, where):
    """Unit axis a and orthonormal x, y directions perpendicular to it."""
    a = unit_normal(axis, f"{where}.axis")
    if x_dir is None:
        tmp = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x = tmp - (tmp @ a) * a
    else:
        x = as_vector(x_dir, 3, f"{where}.x_dir")
        x = x - (x @ a) * a
    nx = float(np.linalg.norm(x))
    if nx < 1e-9:
        raise InputError(f"{where}.x_dir", "must not be parallel to the axis")
    x = x / nx
    if y_dir is None:
        y = np.cross(a, x)
    else:
        y = as_vector(y_dir, 3, f"{where}.y_dir")
        y = y - (y @ a) * a - (y @ x) * x
        ny = float(np.linalg.norm(y))
        if ny < 1e-9:
            raise InputError(f"{where}.y_dir", "must not lie in the span of axis and x_dir")
        y = y / ny
    return a, x, y


def _range(value, where, default):
    if value is None:
        return default
    v = np.asarray(value, dtype=float).ravel()
    if v.size != 2 or not np.all(np.isfinite(v) | np.isinf(v)) or not v[0] < v[1]:
        raise InputError(where, f"must be [lo, hi] with lo < hi, got {value!r}")
    return (float(v[0]), float(v[1]))


def _side(value, where):
    if value is None:
        return "outside"
    s = str(value).lower()
    if s not in ("outside", "inside"):
        raise InputError(where, f"must be 'outside' or 'inside', got {value!r}")
    return s


def _min_dist_curve(curve, lo, hi, r0, n=721):
    """min over t ∈ [lo, hi] of ‖curve(t) − r0‖ (dense scan then bounded refinement).

    ``curve`` maps a (k,) array of parameters to (k, 3) points.
    """
    t = np.linspace(lo, hi, n)
    d = np.linalg.norm(curve(t) - r0, axis=1)
    j = int(np.argmin(d))
    a, b = t[max(j - 1, 0)], t[min(j + 1, n - 1)]
    if b > a:
        res = minimize_scalar(lambda s: float(np.linalg.norm(curve(np.array([s]))[0] - r0)),
                              bounds=(a, b), method="bounded", options={"xatol": 1e-12})
        return float(min(d[j], res.fun))
    return float(d[j])


class ParametricSurface(Surface):
    """A parametric patch r(p1, p2) given by Python callables.

    Parameters
    ----------
    r : callable
        ``r(p1, p2) -> (3,)`` point (length units).
    r_u, r_v : callable
        Analytic partial derivatives ∂r/∂p1, ∂r/∂p2, same signature.
    domain : ((lo1, hi1), (lo2, hi2))
        Parameter box D. For a periodic parameter it gives one period.
    orientation : {1, -1}
        σ in n = σ (r_u × r_v)/‖r_u × r_v‖; choose it so that n points into
        the object.
    periodic : (bool, bool)
        Which parameters wrap around (their domain edges are not boundaries).
    second : (callable, callable, callable), optional
        r_uu, r_uv, r_vv. With them the normal's Jacobian is analytic; without
        them it is computed by central finite differences of n with the
        relative step :data:`FD_STEP` (error O(h²) ≈ 1e-12 relative).
    singular_points : (k, 3) float, optional
        Known singular points; singular points on a grid scan of D are added.
    name : str
    """

    kind = "parametric"
    _grid_cache = None
    _ru = _rv = None

    def __init__(self, r, r_u, r_v, domain, orientation: int = 1, *, periodic=(False, False),
                 second=None, singular_points=None, name: str = "patch", where: str = "surface"):
        self._r, self._ru, self._rv = r, r_u, r_v
        dom = [_range(d, f"{where}.domain[{k}]", None) for k, d in enumerate(domain)]
        if len(dom) != 2 or any(d is None for d in dom):
            raise InputError(f"{where}.domain", "must be two [lo, hi] ranges")
        self.domain = tuple(dom)
        if orientation not in (1, -1):
            raise InputError(f"{where}.orientation", "must be 1 or -1")
        self.orientation = int(orientation)
        self.periodic = tuple(bool(b) for b in periodic)
        for k in range(2):
            if self.periodic[k] and not all(map(math.isfinite, self.domain[k])):
                raise InputError(f"{where}.domain[{k}]", "a periodic parameter needs a finite period")
            if not self.periodic[k] and not all(map(math.isfinite, self.domain[k])):
                raise InputError(f"{where}.domain[{k}]", "must be finite for a general patch")
        self._second = second
        self.name = name
        self._singular_extra = (np.zeros((0, 3)) if singular_points is None
                                else np.asarray(singular_points, float).reshape(-1, 3))
        self._grid_cache = None

    # ----- geometry (override these in analytic subclasses) ------------------

    def points(self, P: np.ndarray) -> np.ndarray:
        """(k, 3) points r(p) for parameters P (k, 2)."""
        P = np.atleast_2d(np.asarray(P, float))
        return np.array([np.asarray(self._r(a, b), float) for a, b in P]).reshape(-1, 3)

    def normals(self, P: np.ndarray) -> np.ndarray:
        """(k, 3) inward unit normals at parameters P (k, 2)."""
        P = np.atleast_2d(np.asarray(P, float))
        return np.array([self._unit_normal(p) for p in P]).reshape(-1, 3)

    def frame(self, p: np.ndarray):
        """r, n and their Jacobians at p (see :meth:`Region.evaluate`)."""
        p = np.asarray(p, float)
        r = np.asarray(self._r(p[0], p[1]), float)
        ru = np.asarray(self._ru(p[0], p[1]), float)
        rv = np.asarray(self._rv(p[0], p[1]), float)
        N = self.orientation * np.cross(ru, rv)
        nN = float(np.linalg.norm(N))
        n = N / nN
        dr = np.stack([ru, rv], axis=1)
        if self._second is not None:
            ruu, ruv, rvv = (np.asarray(f(p[0], p[1]), float) for f in self._second)
            dN = self.orientation * np.stack([np.cross(ruu, rv) + np.cross(ru, ruv),
                                              np.cross(ruv, rv) + np.cross(ru, rvv)], axis=1)
            dn = (np.eye(3) - np.outer(n, n)) @ dN / nN
        else:
            dn = np.zeros((3, 2))
            for k in range(2):
                h = FD_STEP * max(1.0, abs(p[k]), self._param_scale(k))
                e = np.zeros(2); e[k] = h
                dn[:, k] = (self._unit_normal(p + e) - self._unit_normal(p - e)) / (2 * h)
        return r, n, dr, dn

    def _unit_normal(self, p):
        N = self.orientation * np.cross(np.asarray(self._ru(p[0], p[1]), float),
                                        np.asarray(self._rv(p[0], p[1]), float))
        return N / np.linalg.norm(N)

    def _param_scale(self, k):
        lo, hi = self.domain[k]
        return abs(hi - lo) if math.isfinite(hi - lo) else 1.0

    def _grid(self):
        if self._grid_cache is None:
            g = [np.linspace(lo, hi, GRID, endpoint=not per)
                 for (lo, hi), per in zip(self.domain, self.periodic)]
            U, V = np.meshgrid(g[0], g[1], indexing="ij")
            P = np.stack([U.ravel(), V.ravel()], axis=1)
            self._grid_cache = (P, self.points(P))
        return self._grid_cache

    def _wrap_params(self, p):
        p = np.array(p, float)
        for k in range(2):
            if self.periodic[k]:
                lo, hi = self.domain[k]
                p[..., k] = lo + (p[..., k] - lo) % (hi - lo)
        return p

    def params_of(self, point) -> np.ndarray:
        """(2,) parameters of the patch point closest to ``point``."""
        point = np.asarray(point, float)
        P, X = self._grid()
        p0 = P[int(np.argmin(np.linalg.norm(X - point, axis=1)))]
        lo = [-np.inf if per else d[0] for d, per in zip(self.domain, self.periodic)]
        hi = [np.inf if per else d[1] for d, per in zip(self.domain, self.periodic)]
        res = least_squares(lambda p: np.asarray(self._r(p[0], p[1]), float) - point, p0,
                            jac=lambda p: np.stack([self._ru(p[0], p[1]), self._rv(p[0], p[1])], axis=1),
                            bounds=(lo, hi), xtol=1e-15, ftol=1e-15, gtol=1e-15)
        return self._wrap_params(res.x)

    def closest(self, point):
        p = self.params_of(point)
        r, n, _, _ = self.frame(p)
        return r, n, float(np.linalg.norm(np.asarray(point, float) - r))

    # ----- regularity ---------------------------------------------------------

    def boundary_curves(self):
        """Domain edges that bound the patch: list of (curve(t) -> (k,3), lo, hi)."""
        out = []
        for k in range(2):
            if self.periodic[k]:
                continue
            j = 1 - k
            lo_j, hi_j = self.domain[j]
            for val in self.domain[k]:
                def curve(t, k=k, val=val):
                    P = np.empty((np.size(t), 2))
                    P[:, k] = val
                    P[:, j] = t
                    return self.points(P)
                out.append((curve, lo_j, hi_j))
        return out

    def singular_points(self) -> np.ndarray:
        """(k, 3) singular points known or found on the grid scan (‖r_u × r_v‖ ≈ 0)."""
        P, X = self._grid()
        if self._ru is not None:   # a patch from callables
            nN = np.array([np.linalg.norm(np.cross(self._ru(a, b), self._rv(a, b))) for a, b in P])
        else:                      # analytic subclasses: the point Jacobian of frame()
            with np.errstate(invalid="ignore", divide="ignore"):
                nN = np.array([np.linalg.norm(np.cross(*self.frame(p)[2].T)) for p in P])
        bad = nN <= SINGULAR_REL * max(float(nN.max()), 1e-300)
        return np.vstack([self._singular_extra, X[bad]])

    def rho_upper(self, center) -> float:
        """ρ^U: distance from ``center`` to the nearest domain edge or singular point."""
        center = np.asarray(center, float)
        best = math.inf
        for curve, lo, hi in self.boundary_curves():
            best = min(best, _min_dist_curve(curve, lo, hi, center))
        S = self.singular_points()
        if len(S):
            best = min(best, float(np.min(np.linalg.norm(S - center, axis=1))))
        return best

    # ----- regions ------------------------------------------------------------

    def param_box(self, p0: np.ndarray, rho: float) -> list[tuple[float, float]]:
        """Parameter bounds enclosing the region of radius ρ around r(p0).

        General patches: the extent of the grid points inside the ball (one
        grid step of margin), clipped to the domain; periodic parameters are
        expressed around p0. Analytic subclasses give exact enclosures.
        """
        P, X = self._grid()
        r0 = self.points(p0[None, :])[0]
        inside = np.linalg.norm(X - r0, axis=1) <= rho
        box = []
        for k in range(2):
            lo, hi = self.domain[k]
            step = (hi - lo) / (GRID - 1)
            if inside.any():
                d = P[inside, k] - p0[k]
                if self.periodic[k]:
                    d = (d + (hi - lo) / 2) % (hi - lo) - (hi - lo) / 2
                a, b = p0[k] + d.min() - step, p0[k] + d.max() + step
            else:
                a, b = p0[k] - step, p0[k] + step
            if self.periodic[k]:
                half = (hi - lo) / 2
                a, b = max(a, p0[k] - half), min(b, p0[k] + half)
            else:
                a, b = max(a, lo), min(b, hi)
            box.append((float(a), float(b)))
        return box

    def _make_region(self, center, normal, rho):
        return PatchRegion(self, self.params_of(center), rho)

    def to_spec(self) -> dict:
        raise NotImplementedError("a general parametric patch cannot be written to a grasp file")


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

    def __init__(self, surface: ParametricSurface, p0, rho: float):
        self.surface = surface
        self.p0 = np.asarray(p0, float)
        self.rho = float(rho)
        r0, n0, dr0, _ = surface.frame(self.p0)
        self.center, self.center_normal = r0, n0
        self._dr0 = dr0
        self._box = surface.param_box(self.p0, self.rho)
        self._cache = None
        self._last = None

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
        where it leaves the ball or the parameter box (bisection, 50 steps).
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
        for _ in range(50):
            mid = 0.5 * (a + b)
            ins = self._inside(self.p0 + mid[:, None] * D)
            a = np.where(ins, mid, a); b = np.where(ins, b, mid)
        a = np.where(found, a, t_hi)
        return self._clip(self.p0 + a[:, None] * D)

    def sample(self, k, rng):
        rng = np.random.default_rng(rng)
        if self.rho == 0 or k == 0:
            return np.tile(self.p0, (k, 1))
        k_b = k - k // 2
        ang_b = TWO_PI * (np.arange(k_b) + rng.random()) / k_b
        bnd = self.boundary_params(ang_b)
        k_in = k // 2
        if k_in == 0:
            return bnd
        ang_i = TWO_PI * rng.random(k_in)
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

    def _pull_inside(self, p):
        p = self._clip(np.asarray(p, float))
        if self.ball_gap(p)[0] >= 0:
            return p
        a, b = 0.0, 1.0
        for _ in range(60):
            mid = 0.5 * (a + b)
            if self.ball_gap(self.p0 + mid * (p - self.p0))[0] >= 0:
                a = mid
            else:
                b = mid
        return self.p0 + a * (p - self.p0)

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
            C = np.vstack([C, self._pull_inside(np.asarray(p_start, float))[None, :]])
        vals = self._margins_many(u, ctype, mu, mu_s, C)
        order = np.argsort(-vals)
        picks = []
        scale_p = max(self._box[0][1] - self._box[0][0], self._box[1][1] - self._box[1][0], 1e-300)
        for j in order:
            if all(np.linalg.norm(C[j] - C[i]) > 0.05 * scale_p for i in picks):
                picks.append(j)
            if len(picks) == self.n_refine:
                break
        if p_start is not None and np.size(p_start) == 2:
            j_s = len(C) - 1
            if vals[j_s] >= vals[order[0]] - 1e-12:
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
            res = minimize(f, C[j], jac=True, method="SLSQP", bounds=self._box, constraints=cons,
                           options={"ftol": 1e-14, "maxiter": 60})
            p = self._pull_inside(res.x)
            z = self.margin(u, ctype, mu, mu_s, p)
            if z > best_z:
                best_p, best_z = p, z
        return best_p, float(best_z)


# ---------------------------------------------------------------------------
# analytic shapes
# ---------------------------------------------------------------------------

class Cylinder(ParametricSurface):
    """Circular cylinder r(φ, s) = c + R (cos φ x + sin φ y) + s a (paper's S1, S3).

    Parameters
    ----------
    center : (3,) float
        A point on the axis (s = 0).
    axis : (3,) float
        Axis direction a (normalised).
    radius : float
        R > 0.
    x_dir, y_dir : (3,) float, optional
        Directions of φ = 0 and φ = π/2 (orthonormalised against a).
    angle_range : (lo, hi), optional
        Range of φ (radians); default: the full circle (periodic).
    length_range : (lo, hi), optional
        Range of s; default unbounded.
    side : {"outside", "inside"}
        ``outside``: the object fills the cylinder (normal towards the axis).
    """

    kind = "cylinder"

    def __init__(self, center, axis, radius, x_dir=None, y_dir=None, angle_range=None,
                 length_range=None, side="outside", where: str = "surface"):
        self.center = as_vector(center, 3, f"{where}.center")
        self.axis, self.x_dir, self.y_dir = _frame_axes(axis, x_dir, y_dir, where)
        self.radius = as_scalar(radius, f"{where}.radius", minimum=0.0)
        if self.radius <= 0:
            raise InputError(f"{where}.radius", "must be positive")
        self.angle_range = _range(angle_range, f"{where}.angle_range", None)
        self.length_range = _range(length_range, f"{where}.length_range", (-math.inf, math.inf))
        self.side = _side(side, f"{where}.side")
        self._sgn = 1.0 if self.side == "outside" else -1.0  # n = −sgn · radial
        hand = float(np.cross(self.x_dir, self.y_dir) @ self.axis)
        self.orientation = int(-hand * self._sgn)  # σ with n = σ (r_φ × r_s)/‖·‖
        self.periodic = (self.angle_range is None, False)
        self.domain = ((0.0, TWO_PI) if self.angle_range is None else self.angle_range,
                       self.length_range)
        self.name = "cylinder"
        self._singular_extra = np.zeros((0, 3))

    def points(self, P):
        P = np.atleast_2d(np.asarray(P, float))
        phi, s = P[:, 0:1], P[:, 1:2]
        return self.center + self.radius * (np.cos(phi) * self.x_dir + np.sin(phi) * self.y_dir) \
            + s * self.axis

    def normals(self, P):
        P = np.atleast_2d(np.asarray(P, float))
        phi = P[:, 0:1]
        return -self._sgn * (np.cos(phi) * self.x_dir + np.sin(phi) * self.y_dir)

    def frame(self, p):
        phi, s = float(p[0]), float(p[1])
        c, si = math.cos(phi), math.sin(phi)
        radial = c * self.x_dir + si * self.y_dir
        tang = -si * self.x_dir + c * self.y_dir
        r = self.center + self.radius * radial + s * self.axis
        n = -self._sgn * radial
        dr = np.empty((3, 2)); dr[:, 0] = self.radius * tang; dr[:, 1] = self.axis
        dn = np.zeros((3, 2)); dn[:, 0] = -self._sgn * tang
        return r, n, dr, dn

    def params_of(self, point):
        w = np.asarray(point, float) - self.center
        s = float(np.clip(w @ self.axis, *self.length_range))
        phi = math.atan2(float(w @ self.y_dir), float(w @ self.x_dir))
        if self.angle_range is None:
            phi %= TWO_PI
        else:
            lo, hi = self.angle_range
            phi = lo + (phi - lo) % TWO_PI
            if phi > hi:  # outside the arc: nearest end
                phi = hi if (phi - hi) < (lo + TWO_PI - phi) else lo
        return np.array([phi, s])

    def rho_upper(self, center):
        phi, s = self.params_of(center)
        best = min(abs(s - self.length_range[0]), abs(self.length_range[1] - s))
        if self.angle_range is not None:
            for b in self.angle_range:  # the edge line nearest point is at the same s
                best = min(best, 2 * self.radius * abs(math.sin((phi - b) / 2)))
        return float(best)

    def param_box(self, p0, rho):
        # ‖Δr‖² = (2R sin(Δφ/2))² + Δs²: both terms are bounded by ρ² inside the ball
        ds = rho
        if rho < 2 * self.radius:
            dphi = 2 * math.asin(rho / (2 * self.radius))
        else:
            dphi = math.pi
        box = [(p0[0] - dphi, p0[0] + dphi), (p0[1] - ds, p0[1] + ds)]
        if self.angle_range is not None:
            box[0] = (max(box[0][0], self.angle_range[0]), min(box[0][1], self.angle_range[1]))
        box[1] = (max(box[1][0], self.length_range[0]), min(box[1][1], self.length_range[1]))
        return box

    def to_spec(self) -> dict:
        d = {"type": "cylinder", "center": self.center.tolist(), "axis": self.axis.tolist(),
             "radius": self.radius, "x_dir": self.x_dir.tolist(), "y_dir": self.y_dir.tolist(),
             "side": self.side}
        if self.angle_range is not None:
            d["angle_range"] = list(self.angle_range)
        if all(map(math.isfinite, self.length_range)):
            d["length_range"] = list(self.length_range)
        return d


class Torus(ParametricSurface):
    """Torus r(φ, ϕ) = c + (R + a cos φ) d(ϕ) + a sin φ axis, d(ϕ) = cos ϕ x + sin ϕ y.

    φ is the tube angle, ϕ the sweep angle about ``axis`` (the paper's S2
    with R = 40, a = 10, axis = x, x_dir = y, y_dir = z).

    Parameters
    ----------
    center : (3,) float
    axis : (3,) float
        Symmetry axis.
    major_radius : float
        R, distance from the axis to the tube's centre line.
    minor_radius : float
        a, tube radius.
    x_dir, y_dir : (3,) float, optional
        Directions of ϕ = 0 and ϕ = π/2.
    tube_range, sweep_range : (lo, hi), optional
        Ranges of φ and ϕ (radians); default full (periodic).
    side : {"outside", "inside"}
        ``outside``: the object fills the tube (normal towards its centre line).
    """

    kind = "torus"

    def __init__(self, center, axis, major_radius, minor_radius, x_dir=None, y_dir=None,
                 tube_range=None, sweep_range=None, side="outside", where: str = "surface"):
        self.center = as_vector(center, 3, f"{where}.center")
        self.axis, self.x_dir, self.y_dir = _frame_axes(axis, x_dir, y_dir, where)
        self.major_radius = as_scalar(major_radius, f"{where}.major_radius", minimum=0.0)
        self.minor_radius = as_scalar(minor_radius, f"{where}.minor_radius", minimum=0.0)
        if self.minor_radius <= 0:
            raise InputError(f"{where}.minor_radius", "must be positive")
        self.tube_range = _range(tube_range, f"{where}.tube_range", None)
        self.sweep_range = _range(sweep_range, f"{where}.sweep_range", None)
        self.side = _side(side, f"{where}.side")
        self._sgn = 1.0 if self.side == "outside" else -1.0
        hand = float(np.cross(self.x_dir, self.y_dir) @ self.axis)
        self.orientation = int(hand * self._sgn)  # valid where R + a cos φ > 0
        self.periodic = (self.tube_range is None, self.sweep_range is None)
        self.domain = (self.tube_range or (0.0, TWO_PI), self.sweep_range or (0.0, TWO_PI))
        self.name = "torus"
        self._singular_extra = np.zeros((0, 3))

    def points(self, P):
        P = np.atleast_2d(np.asarray(P, float))
        phi, vphi = P[:, 0:1], P[:, 1:2]
        d = np.cos(vphi) * self.x_dir + np.sin(vphi) * self.y_dir
        return self.center + (self.major_radius + self.minor_radius * np.cos(phi)) * d \
            + self.minor_radius * np.sin(phi) * self.axis

    def frame(self, p):
        phi, vphi = float(p[0]), float(p[1])
        R, a = self.major_radius, self.minor_radius
        cp, sp = math.cos(phi), math.sin(phi)
        d = math.cos(vphi) * self.x_dir + math.sin(vphi) * self.y_dir
        dd = -math.sin(vphi) * self.x_dir + math.cos(vphi) * self.y_dir
        rad = cp * d + sp * self.axis          # outward normal of the tube
        r = self.center + R * d + a * rad
        n = -self._sgn * rad
        tube_t = -sp * d + cp * self.axis
        dr = np.empty((3, 2)); dr[:, 0] = a * tube_t; dr[:, 1] = (R + a * cp) * dd
        dn = np.empty((3, 2)); dn[:, 0] = -self._sgn * tube_t; dn[:, 1] = -self._sgn * cp * dd
        return r, n, dr, dn

    def normals(self, P):
        P = np.atleast_2d(np.asarray(P, float))
        phi, vphi = P[:, 0:1], P[:, 1:2]
        d = np.cos(vphi) * self.x_dir + np.sin(vphi) * self.y_dir
        return -self._sgn * (np.cos(phi) * d + np.sin(phi) * self.axis)

    def params_of(self, point):
        w = np.asarray(point, float) - self.center
        z = float(w @ self.axis)
        qx, qy = float(w @ self.x_dir), float(w @ self.y_dir)
        vphi = math.atan2(qy, qx)
        rho_pl = math.hypot(qx, qy)
        phi = math.atan2(z, rho_pl - self.major_radius)
        p = np.array([phi, vphi])
        for k, rng_ in enumerate((self.tube_range, self.sweep_range)):
            if rng_ is None:
                p[k] %= TWO_PI
            else:
                lo, hi = rng_
                v = lo + (p[k] - lo) % TWO_PI
                if v > hi:
                    v = hi if (v - hi) < (lo + TWO_PI - v) else lo
                p[k] = v
        return p

    def _tube_circle(self, vphi):
        return lambda t: self.points(np.stack([t, np.full(np.size(t), vphi)], axis=1))

    def _sweep_circle(self, phi):
        return lambda t: self.points(np.stack([np.full(np.size(t), phi), t], axis=1))

    def rho_upper(self, center):
        center = np.asarray(center, float)
        lo_t, hi_t = self.domain[0]
        lo_s, hi_s = self.domain[1]
        best = math.inf
        if self.sweep_range is not None:
            for b in self.sweep_range:
                best = min(best, _min_dist_curve(self._tube_circle(b), lo_t, hi_t, center))
        if self.tube_range is not None:
            for b in self.tube_range:
                best = min(best, _min_dist_curve(self._sweep_circle(b), lo_s, hi_s, center))
        R, a = self.major_radius, self.minor_radius
        if R <= a:  # self-intersecting (horn/spindle) torus: points on the axis are singular
            phi_s = math.acos(-R / a)
            for ph in (phi_s, -phi_s):
                pt = self.center + a * math.sin(ph) * self.axis
                best = min(best, float(np.linalg.norm(pt - center)))
        return float(best)

    def param_box(self, p0, rho):
        R, a = self.major_radius, self.minor_radius
        # ‖Δr‖ ≥ 2a sin(|Δφ|/2) and ‖Δr‖ ≥ 2 (R − a) sin(|Δϕ|/2)
        dphi = 2 * math.asin(rho / (2 * a)) if rho < 2 * a else math.pi
        inner = R - a
        dv = 2 * math.asin(rho / (2 * inner)) if inner > 0 and rho < 2 * inner else math.pi
        box = [(p0[0] - dphi, p0[0] + dphi), (p0[1] - dv, p0[1] + dv)]
        for k, rng_ in enumerate((self.tube_range, self.sweep_range)):
            if rng_ is not None:
                box[k] = (max(box[k][0], rng_[0]), min(box[k][1], rng_[1]))
        return box

    def to_spec(self) -> dict:
        d = {"type": "torus", "center": self.center.tolist(), "axis": self.axis.tolist(),
             "major_radius": self.major_radius, "minor_radius": self.minor_radius,
             "x_dir": self.x_dir.tolist(), "y_dir": self.y_dir.tolist(), "side": self.side}
        if self.tube_range is not None:
            d["tube_range"] = list(self.tube_range)
        if self.sweep_range is not None:
            d["sweep_range"] = list(self.sweep_range)
        return d


class Sphere(ParametricSurface):
    """Sphere r(θ, φ) = c + R (sin θ cos φ x + sin θ sin φ y + cos θ a); poles singular.

    Parameters
    ----------
    center : (3,) float
    radius : float
    axis : (3,) float, optional
        Polar axis a (default z).
    x_dir : (3,) float, optional
    polar_range : (lo, hi), optional
        Range of θ within [0, π] (default [0, π]).
    azimuth_range : (lo, hi), optional
        Range of φ (default full, periodic).
    side : {"outside", "inside"}
    """

    kind = "sphere"

    def __init__(self, center, radius, axis=(0.0, 0.0, 1.0), x_dir=None, polar_range=None,
                 azimuth_range=None, side="outside", where: str = "surface"):
        self.center = as_vector(center, 3, f"{where}.center")
        self.axis, self.x_dir, self.y_dir = _frame_axes(axis, x_dir, None, where)
        self.radius = as_scalar(radius, f"{where}.radius", minimum=0.0)
        if self.radius <= 0:
            raise InputError(f"{where}.radius", "must be positive")
        self.polar_range = _range(polar_range, f"{where}.polar_range", (0.0, math.pi))
        if self.polar_range[0] < 0 or self.polar_range[1] > math.pi:
            raise InputError(f"{where}.polar_range", "must lie within [0, pi]")
        self.azimuth_range = _range(azimuth_range, f"{where}.azimuth_range", None)
        self.side = _side(side, f"{where}.side")
        self._sgn = 1.0 if self.side == "outside" else -1.0
        self.orientation = int(-self._sgn)  # r_θ × r_φ = R² sin θ · radial (right-handed frame)
        self.periodic = (False, self.azimuth_range is None)
        self.domain = (self.polar_range, self.azimuth_range or (0.0, TWO_PI))
        self.name = "sphere"
        self._singular_extra = np.zeros((0, 3))

    def points(self, P):
        P = np.atleast_2d(np.asarray(P, float))
        th, ph = P[:, 0:1], P[:, 1:2]
        return self.center + self.radius * (np.sin(th) * np.cos(ph) * self.x_dir
                                            + np.sin(th) * np.sin(ph) * self.y_dir
                                            + np.cos(th) * self.axis)

    def frame(self, p):
        th, ph = float(p[0]), float(p[1])
        st, ct, sp, cp = math.sin(th), math.cos(th), math.sin(ph), math.cos(ph)
        rad = st * cp * self.x_dir + st * sp * self.y_dir + ct * self.axis
        r_th = ct * cp * self.x_dir + ct * sp * self.y_dir - st * self.axis
        r_ph = st * (-sp * self.x_dir + cp * self.y_dir)
        r = self.center + self.radius * rad
        dr = np.empty((3, 2)); dr[:, 0] = r_th; dr[:, 1] = r_ph
        n = -self._sgn * rad
        dn = -self._sgn * dr
        return r, n, self.radius * dr, dn

    def normals(self, P):
        return -self._sgn * (self.points(P) - self.center) / self.radius

    def params_of(self, point):
        w = np.asarray(point, float) - self.center
        z = float(w @ self.axis)
        x, y = float(w @ self.x_dir), float(w @ self.y_dir)
        th = float(np.clip(math.atan2(math.hypot(x, y), z), *self.polar_range))
        ph = math.atan2(y, x)
        if self.azimuth_range is None:
            ph %= TWO_PI
        else:
            lo, hi = self.azimuth_range
            ph = lo + (ph - lo) % TWO_PI
            if ph > hi:
                ph = hi if (ph - hi) < (lo + TWO_PI - ph) else lo
        return np.array([th, ph])

    def rho_upper(self, center):
        th, ph = self.params_of(center)
        R = self.radius
        best = min(2 * R * math.sin(th / 2), 2 * R * math.sin((math.pi - th) / 2))  # poles
        for b in self.polar_range:
            if 0 < b < math.pi:
                best = min(best, 2 * R * abs(math.sin((th - b) / 2)))
        if self.azimuth_range is not None:
            lo_t, hi_t = self.polar_range
            for b in self.azimuth_range:
                curve = lambda t, b=b: self.points(np.stack([t, np.full(np.size(t), b)], axis=1))
                best = min(best, _min_dist_curve(curve, lo_t, hi_t,
                                                 self.points(np.array([[th, ph]]))[0]))
        return float(best)

    def param_box(self, p0, rho):
        R = self.radius
        gam = 2 * math.asin(rho / (2 * R)) if rho < 2 * R else math.pi  # angular radius of the cap
        th0 = p0[0]
        box_t = (max(th0 - gam, self.polar_range[0]), min(th0 + gam, self.polar_range[1]))
        if gam < th0 and gam < math.pi - th0:
            dph = math.asin(min(1.0, math.sin(gam) / math.sin(th0)))
        else:
            dph = math.pi
        box_p = (p0[1] - dph, p0[1] + dph)
        if self.azimuth_range is not None:
            box_p = (max(box_p[0], self.azimuth_range[0]), min(box_p[1], self.azimuth_range[1]))
        return [box_t, box_p]

    def to_spec(self) -> dict:
        d = {"type": "sphere", "center": self.center.tolist(), "radius": self.radius,
             "axis": self.axis.tolist(), "x_dir": self.x_dir.tolist(), "side": self.side,
             "polar_range": list(self.polar_range)}
        if self.azimuth_range is not None:
            d["azimuth_range"] = list(self.azimuth_range)
        return d


# ---------------------------------------------------------------------------
# grasp-file parsers (registered in conegrasp.surfaces.SURFACE_TYPES)
# ---------------------------------------------------------------------------

_KEYS = {
    "cylinder": {"type", "center", "axis", "radius", "x_dir", "y_dir", "angle_range",
                 "length_range", "side"},
    "torus": {"type", "center", "axis", "major_radius", "minor_radius", "x_dir", "y_dir",
              "tube_range", "sweep_range", "side"},
    "sphere": {"type", "center", "radius", "axis", "x_dir", "polar_range", "azimuth_range",
               "side"},
}
_REQUIRED = {"cylinder": ("center", "axis", "radius"),
             "torus": ("center", "axis", "major_radius", "minor_radius"),
             "sphere": ("center", "radius")}


def _parse(kind, cls, spec, where, position, normal):
    extra = set(spec) - _KEYS[kind]
    if extra:
        raise InputError(f"{where}.{sorted(extra)[0]}", f"unknown key for a {kind} surface "
                         f"(known: {', '.join(sorted(_KEYS[kind] - {'type'}))})")
    for key in _REQUIRED[kind]:
        if key not in spec:
            raise InputError(f"{where}.{key}", f"a {kind} surface needs '{key}'")
    args = {k: v for k, v in spec.items() if k != "type"}
    side_given = "side" in args
    surf = cls(where=where, **args)
    if normal is not None and position is not None:
        pos = as_vector(position, 3, f"{where}.position")
        nrm = unit_normal(normal, f"{where}.normal")
        _, n_s, _ = surf.closest(pos)
        cos = float(n_s @ nrm)
        if not side_given and cos < 0:
            args["side"] = "inside"
            surf = cls(where=where, **args)
            _, n_s, _ = surf.closest(pos)
            cos = float(n_s @ nrm)
        if cos < 1 - 1e-6:
            raise InputError(f"{where}.normal", f"the contact's normal is not the {kind}'s inward "
                             f"normal at its position (cos = {cos:.6f}; side = {surf.side})")
    return surf


def parse_cylinder(spec, where, position, normal):
    """Grasp-file parser for ``surface: {type: cylinder, ...}`` (see module docstring)."""
    return _parse("cylinder", Cylinder, spec, where, position, normal)


def parse_torus(spec, where, position, normal):
    """Grasp-file parser for ``surface: {type: torus, ...}``."""
    return _parse("torus", Torus, spec, where, position, normal)


def parse_sphere(spec, where, position, normal):
    """Grasp-file parser for ``surface: {type: sphere, ...}``."""
    return _parse("sphere", Sphere, spec, where, position, normal)


__all__ = ["ParametricSurface", "PatchRegion", "Cylinder", "Torus", "Sphere",
           "parse_cylinder", "parse_torus", "parse_sphere"]
