"""A general parametric patch r(p1, p2): geometry, closest points, regularity (ρ^U).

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

Python users build a general patch with :class:`ParametricSurface` from
callables; the analytic shapes of :mod:`.shapes` subclass it.
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import InputError
from ..base import Surface
from ..drawing import grid_triangles, parameter_grid
from .region import PatchRegion

TWO_PI = math.tau

#: Relative step of the central finite differences used for the normal's
#: Jacobian of a general patch given without second derivatives.
FD_STEP = 1e-6
#: Grid resolution (per parameter) of the scans used by a general patch
#: (closest point, parameter box, singular points).
GRID = 121
#: ‖r_1 × r_2‖ below this fraction of its largest grid value counts as singular.
SINGULAR_REL = 1e-9
#: Points of the dense scan of a curve in :func:`min_distance_to_curve`.
CURVE_SCAN = 721
#: ``xatol`` (parameter units) of the bounded refinement after that scan.
CURVE_XATOL = 1e-12
#: ``xtol``, ``ftol`` and ``gtol`` of the least-squares closest-point search of a general patch.
CLOSEST_TOL = 1e-15


def shape_keywords(cls_name: str, given: dict, allowed: tuple) -> dict:
    """The optional shape keywords of a patch constructor (each None unless given); an
    unknown one raises TypeError, as a misspelt keyword argument does."""
    extra = sorted(set(given) - set(allowed))
    if extra:
        raise TypeError(f"{cls_name}() got an unexpected keyword argument {extra[0]!r}")
    return {k: given.get(k) for k in allowed}


def check_range(value, where, default):
    """``value`` as a (lo, hi) pair of floats with lo < hi (infinite ends allowed),
    or ``default`` if it is None.

    Raises
    ------
    InputError
        ``where`` if ``value`` is not such a pair.
    """
    if value is None:
        return default
    v = np.asarray(value, dtype=float).ravel()
    if v.size != 2 or not np.all(np.isfinite(v) | np.isinf(v)) or not v[0] < v[1]:
        raise InputError(where, f"must be [lo, hi] with lo < hi, got {value!r}")
    return (float(v[0]), float(v[1]))


def min_distance_to_curve(curve, lo, hi, r0, n=CURVE_SCAN):
    """min over t ∈ [lo, hi] of ‖curve(t) − r0‖ (dense scan then bounded refinement).

    ``curve`` maps a (k,) array of parameters to (k, 3) points.
    """
    t = np.linspace(lo, hi, n)
    d = np.linalg.norm(curve(t) - r0, axis=1)
    j = int(np.argmin(d))
    a, b = t[max(j - 1, 0)], t[min(j + 1, n - 1)]
    if b > a:
        from scipy.optimize import minimize_scalar  # loaded on first use (start-up cost)
        res = minimize_scalar(lambda s: float(np.linalg.norm(curve(np.array([s]))[0] - r0)),
                              bounds=(a, b), method="bounded", options={"xatol": CURVE_XATOL})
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
    where : str
        Prefix of the fields named in error messages.

    ``periodic``, ``second`` and ``singular_points`` are keyword-only (``**extras``).
    """

    kind = "parametric"
    _grid_cache = None
    _ru = _rv = None

    def __init__(self, r, r_u, r_v, domain, orientation: int = 1, *, name: str = "patch",
                 where: str = "surface", **extras):
        extras = shape_keywords(type(self).__name__, extras,
                                ("periodic", "second", "singular_points"))
        periodic = (False, False) if extras["periodic"] is None else extras["periodic"]
        second, singular_points = extras["second"], extras["singular_points"]
        self._r, self._ru, self._rv = r, r_u, r_v
        dom = [check_range(d, f"{where}.domain[{k}]", None) for k, d in enumerate(domain)]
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

    # ----- drawing -------------------------------------------------------------

    def drawing_key(self, near) -> tuple:
        return ("patch", id(self))

    def drawing_name(self, index: int) -> str:
        return f"{getattr(self, 'name', 'patch')}_{index}"

    def triangulation(self, near, around: float) -> np.ndarray:
        """A 49 × 49 grid of the patch; an unbounded parameter (a cylinder's length) spans
        ``around`` either side of the contact point ``near``."""
        p0 = self.params_of(near)
        lims = []
        for k, (lo, hi) in enumerate(self.domain):
            if not (math.isfinite(lo) and math.isfinite(hi)):
                lo, hi = p0[k] - around, p0[k] + around
            lims.append((lo, hi))
        return grid_triangles(parameter_grid(self, lims, 49)[0])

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
        from scipy.optimize import least_squares
        res = least_squares(lambda p: np.asarray(self._r(p[0], p[1]), float) - point, p0,
                            jac=lambda p: np.stack([self._ru(p[0], p[1]), self._rv(p[0], p[1])], axis=1),
                            bounds=(lo, hi), xtol=CLOSEST_TOL, ftol=CLOSEST_TOL,
                            gtol=CLOSEST_TOL)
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
            best = min(best, min_distance_to_curve(curve, lo, hi, center))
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

