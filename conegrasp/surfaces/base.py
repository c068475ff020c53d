"""Surfaces a contact can slide on, and the contact regions R_i of eq. (11).

A :class:`Surface` knows its geometry; :meth:`Surface.region` cuts out the
region R_i = {r ∈ S : ‖r − r0_i‖ ≤ ρ} around a planned point. A
:class:`Region` is what the searches of Algorithm 1 work with. Its points are
given by local parameters p (``dim`` of them) through :meth:`Region.evaluate`,
which also returns the inward normal and both Jacobians, so that the paper's
NLP (40) can be solved with exact gradients.

Regions must stay in the regular part of the surface (the paper's ρ^U):
:meth:`Surface.rho_upper` gives the largest admissible radius and
:meth:`Surface.region` raises :class:`~conegrasp.errors.RegionError` past it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ..cones.margin import point_margin
from ..cones.models import ContactType
from ..errors import InputError, RegionError
from ..numerics import DEFAULT

RHO_UPPER_SLACK = 1e-12
"""Relative slack of the test ρ ≤ ρ^U: a radius up to ρ^U·(1 + this) is
admitted (ρ^U itself is computed, so a radius set equal to it may exceed it by
round-off)."""

BALL_SLACK = 1e-9
"""An SLSQP answer of :meth:`Region.best_placement` whose ball gap
ρ² − ‖r − r0‖² is below −BALL_SLACK (length units squared) is rejected."""

PLACEMENT_FTOL = 1e-14
"""SLSQP ``ftol`` of :meth:`Region.best_placement`'s refinement."""

PLACEMENT_MAXITER = 200
"""SLSQP iterations of :meth:`Region.best_placement`'s refinement."""

PULL_INSIDE_XTOL = 1e-15
"""Absolute tolerance (as a fraction of the segment) of the root search of
:meth:`Region.pull_inside`."""


class Region(ABC):
    """A contact region R_i (eq. (11)), parametrised locally.

    Attributes
    ----------
    center : (3,) float
        Planned contact point r0_i.
    center_normal : (3,) float
        Inward normal at r0_i.
    rho : float
        Radius ρ of the ball.
    dim : int
        Number of local parameters (0: the contact cannot move).
    surface_kind : str
        What the contact slides on: ``"fixed"`` (nothing), ``"plane"``,
        ``"mesh"`` or, for a parametric patch, its surface's ``kind``
        (``"cylinder"``, ``"torus"``, ``"sphere"``, ``"parametric"``).
    polish_iterations : int
        SLSQP iterations that Algorithm 1's final NLP polish needs on this kind of
        region (the polish gets the largest over the grasp's regions): smooth charts
        converge slowly near a maximiser, a mesh chart gains nothing past a few dozen
        (:data:`conegrasp.surfaces.mesh.region.MESH_POLISH_ITERATIONS`, ``_FACES`` with face
        normals).
    """

    center: np.ndarray
    center_normal: np.ndarray
    rho: float
    dim: int = 2
    surface_kind: str = "surface"
    polish_iterations: int = 300
    #: how a global model of (40) (:mod:`conegrasp.problem1.scip_model`) writes the region:
    #: ``"fixed"`` (no parameters), ``"disc"`` (r = r0 + E p with ‖p‖ ≤ ρ and a constant
    #: normal, the attribute ``E`` (3, 2)), ``"curved"`` (polynomials in auxiliary
    #: variables, :meth:`polynomial_point`) or None (no such model)
    algebraic: str | None = None

    def describe(self) -> str:
        """What the region lies on, for messages (``"DiscRegion"``, ``"PatchRegion of a
        Sphere"``)."""
        return type(self).__name__

    def holds(self, point, rho: float, tol: float) -> bool | None:
        """Does ``point`` lie in this region grown or shrunk to radius ``rho`` (on the surface
        within ``tol``, length units)? None when the region cannot tell without a search
        (curved patches, meshes); fixed contacts and discs answer directly."""
        return None

    def triangulation(self, lift: float = 0.0) -> np.ndarray:
        """(k, 3, 3) float: triangles covering the region (for views), moved ``lift`` (length
        units) out of the surface, along −n (none for the base class)."""
        return np.zeros((0, 3, 3))

    def outline(self, lift: float = 0.0) -> np.ndarray | None:
        """(p, 3) float: the region's boundary as a closed polyline (for views), ``lift``
        outside the surface; None when the region draws none."""
        return None

    def polynomial_point(self, algebra, index: int):
        """The region's point and normal as polynomials, for a global model (``algebraic ==
        "curved"``).

        Parameters
        ----------
        algebra : object
            The model's variables: ``algebra.circle(name, lo, hi)`` → (c, s) with
            c² + s² = 1 on the arc θ ∈ [lo, hi]; ``algebra.variable(name, lo, hi)``;
            ``algebra.define(name, var, expr)`` (var = expr). Its values support + and *.
        index : int
            The contact's index (names the variables).

        Returns
        -------
        z : list of variables
        r, n : lists of 3 expressions
        to_params : callable
            The values of z → (dim,) region parameters.
        """
        raise NotImplementedError(f"{self.describe()} has no polynomial form")

    @abstractmethod
    def initial(self) -> np.ndarray:
        """(dim,) float: parameters of the planned point."""

    @abstractmethod
    def evaluate(self, p: np.ndarray):
        """Point, inward unit normal and their Jacobians at parameters p.

        Returns
        -------
        r : (3,) float
        n : (3,) float
        dr : (3, dim) float
        dn : (3, dim) float
        """

    def bounds(self) -> list[tuple[float, float]]:
        """Box bounds on the parameters (``None`` entries for unbounded)."""
        return [(None, None)] * self.dim

    def ball_gap(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        """ρ² − ‖r(p) − r0‖² (≥ 0 inside the region) and its gradient in p."""
        r, _, dr, _ = self.evaluate(p)
        e = r - self.center
        return self.rho ** 2 - float(e @ e), -2.0 * (dr.T @ e)

    def contains(self, point: np.ndarray, tol: float = DEFAULT.on_surface) -> bool:
        """Is a point (already on the surface) within the ball (up to ``tol``, length units)?"""
        return float(np.linalg.norm(np.asarray(point) - self.center)) <= self.rho + tol

    def pull_inside(self, p) -> np.ndarray:
        """Parameters p moved into the region.

        p is clipped to :meth:`bounds`; if r(p) is then outside the ball, p is
        moved along the segment from :meth:`initial` (the planned point) to
        the last point of the segment in the ball: the root s of
        g(s) = ρ² − ‖r(c + s (p − c)) − r0‖² on [0, 1]. Brent's method finds
        it to :data:`PULL_INSIDE_XTOL`; a bisection of that small bracket then
        ends on the largest double s with g(s) ≥ 0 whose next double has
        g < 0 (the point a bisection of [0, 1] to machine precision ends on,
        so answers do not depend on the root finder's last digits).

        Parameters
        ----------
        p : (dim,) float

        Returns
        -------
        (dim,) float
            Parameters whose point lies in the region.
        """
        p = np.asarray(p, float)
        if self.dim == 0:
            return p
        b = self.bounds()
        lo = np.array([x[0] if x[0] is not None else -np.inf for x in b])
        hi = np.array([x[1] if x[1] is not None else np.inf for x in b])
        p = np.clip(p, lo, hi)
        if self.ball_gap(p)[0] >= 0:
            return p
        c = self.initial()

        def gap(s):
            return self.ball_gap(c + s * (p - c))[0]

        if gap(0.0) < 0:       # the planned point itself is outside: nothing to pull towards
            return c
        from scipy.optimize import brentq  # loaded on first use (start-up cost)
        s = brentq(gap, 0.0, 1.0, xtol=PULL_INSIDE_XTOL)
        tol = 2.0 * (PULL_INSIDE_XTOL + 4.0 * np.finfo(float).eps * s)
        a, b = max(s - tol, 0.0), min(s + tol, 1.0)
        if gap(a) < 0:
            a = 0.0
        if gap(b) >= 0:
            b = 1.0
        while True:            # invariant g(a) ≥ 0 > g(b); stops on adjacent doubles
            mid = 0.5 * (a + b)
            if not a < mid < b:
                break
            if gap(mid) >= 0:
                a = mid
            else:
                b = mid
        return c + a * (p - c)

    @abstractmethod
    def sample(self, k: int, rng: np.random.Generator) -> np.ndarray:
        """(k, dim) float: parameters of points spread over the region, boundary included."""

    def sample_placements(self, k: int, rng) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Parameters, points and inward normals of k points spread over the region.

        The points are those of :meth:`sample` (rim included); regions that
        sample points directly (meshes) override this.

        Returns
        -------
        params : (k, dim) float
        points : (k, 3) float
        normals : (k, 3) float
        """
        if self.dim == 0:
            r, n, _, _ = self.evaluate(np.zeros(0))
            return np.zeros((k, 0)), np.repeat(r[None], k, 0), np.repeat(n[None], k, 0)
        P = self.sample(k, rng)
        if len(P) == 0:
            return P, np.zeros((0, 3)), np.zeros((0, 3))
        R, N = zip(*[self.evaluate(p)[:2] for p in P])
        return P, np.array(R), np.array(N)

    def best_placement(self, u: np.ndarray, ctype: ContactType, mu: float, mu_s: float,
                       p_start: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        """Maximise ζ_i(u, r) over the region for a fixed twist u.

        The default samples the region and refines the best sample with
        SLSQP; subclasses with convex structure override it with an exact
        solution.

        Returns
        -------
        p : (dim,) float
        zeta : float
        """
        if self.dim == 0:
            r, n, _, _ = self.evaluate(np.zeros(0))
            return np.zeros(0), self.margin(u, ctype, mu, mu_s, np.zeros(0))
        rng = np.random.default_rng(0)
        cands = [self.initial()] + list(self.sample(64, rng))
        if p_start is not None:
            cands.append(np.asarray(p_start, float))
        vals = [self.margin(u, ctype, mu, mu_s, p) for p in cands]
        p0 = cands[int(np.argmax(vals))]
        from scipy.optimize import minimize
        res = minimize(lambda p: -self.margin(u, ctype, mu, mu_s, p), p0, method="SLSQP",
                       bounds=self.bounds(),
                       constraints=[{"type": "ineq", "fun": lambda p: self.ball_gap(p)[0],
                                     "jac": lambda p: self.ball_gap(p)[1]}],
                       options={"ftol": PLACEMENT_FTOL, "maxiter": PLACEMENT_MAXITER})
        p = res.x if self.ball_gap(res.x)[0] >= -BALL_SLACK else p0
        z = self.margin(u, ctype, mu, mu_s, p)
        best = float(max(vals))
        return (p, z) if z >= best else (p0, best)

    def margin(self, u, ctype: ContactType, mu: float, mu_s: float, p) -> float:
        """ζ_i(u) for this contact placed at parameters p."""
        r, n, _, _ = self.evaluate(np.asarray(p, dtype=float))
        return point_margin(ctype, mu, mu_s, u, r, n)


class Surface(ABC):
    """Geometry on which a contact slides."""

    kind: str = "surface"
    #: length unit of the surface's coordinates, printed beside lengths in messages
    units: str = ""

    @abstractmethod
    def closest(self, point: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Closest surface point, its inward normal, and the distance to ``point``."""

    @abstractmethod
    def rho_upper(self, center: np.ndarray) -> float:
        """Largest ρ for which the region around ``center`` holds only regular points."""

    @abstractmethod
    def _make_region(self, center: np.ndarray, normal: np.ndarray, rho: float) -> Region:
        """Build the region (inputs already validated)."""

    def region(self, center, rho: float, where: str = "contact", allow_singular: bool = False,
               on_surface_tol: float = DEFAULT.on_surface) -> Region:
        """The region R of radius ρ around ``center`` (eq. (11)).

        Raises
        ------
        InputError
            If ``center`` is farther than ``on_surface_tol`` (times max(1, ‖center‖))
            from the surface.
        RegionError
            If ρ exceeds :meth:`rho_upper` (unless ``allow_singular``).
        """
        center = np.asarray(center, dtype=float)
        pt, n, dist = self.closest(center)
        if dist > on_surface_tol * max(1.0, float(np.linalg.norm(center))):
            raise InputError(f"{where}.position", f"is {dist:.3g}{self._u} away from its "
                             f"{self.kind} surface")
        if not allow_singular:
            ru = self.rho_upper(pt)
            if rho > ru * (1 + RHO_UPPER_SLACK):
                raise RegionError(f"{where}.rho", f"radius {rho:g}{self._u} leaves the regular part "
                                  f"of the {self.kind} surface (rho^U = {ru:.6g}{self._u}); "
                                  "use a smaller rho or allow_singular: true", ru)
        return self._make_region(pt, n, float(rho))

    @property
    def _u(self) -> str:
        """`` mm`` (a space and the unit) for messages, or nothing if the unit is unknown."""
        return f" {self.units}" if self.units else ""

    def drawing_key(self, near) -> tuple:
        """What tells drawings of this surface apart (views draw each once): the same key
        for the same drawing. ``near``: the contact point the drawing is made for."""
        return (self.kind, id(self))

    def drawing_name(self, index: int) -> str:
        """The name of the drawing, the ``index``-th part of a view."""
        return f"{self.kind}_{index}"

    def triangulation(self, near, around: float):
        """(k, 3, 3) float: triangles of the surface for a view, around the contact point
        ``near`` (an unbounded surface is drawn ``around`` it, length units); None: not drawn."""
        return None

    def to_spec(self) -> dict:
        """Grasp-file representation (see :mod:`conegrasp.io`)."""
        raise NotImplementedError

    def transformed(self, rotation: np.ndarray, translation: np.ndarray) -> "Surface":
        """The surface after the rigid motion x → R x + p."""
        raise NotImplementedError(f"{type(self).__name__} does not support rigid motions yet")


class FixedRegion(Region):
    """A contact that stays where it is (no surface given)."""

    dim = 0
    surface_kind = "fixed"
    algebraic = "fixed"

    def __init__(self, center, normal):
        self.center = np.asarray(center, float)
        self.center_normal = np.asarray(normal, float)
        self.rho = 0.0

    def initial(self):
        return np.zeros(0)

    def evaluate(self, p):
        return self.center, self.center_normal, np.zeros((3, 0)), np.zeros((3, 0))

    def sample(self, k, rng):
        return np.zeros((k, 0))

    def holds(self, point, rho, tol):
        return bool(np.linalg.norm(np.asarray(point) - self.center) <= tol)

    def best_placement(self, u, ctype, mu, mu_s, p_start=None):
        return np.zeros(0), self.margin(u, ctype, mu, mu_s, np.zeros(0))
