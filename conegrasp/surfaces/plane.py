"""Planar contact surfaces (Example 1): regions are discs of radius ρ.

On a plane the normal is constant and the contact point is affine in the two
in-plane parameters p, r = r0 + E p with E = [e1 e2]. For a fixed twist u the
functional movement is affine in p, so ζ_i(u, r) is concave in p and its
maximum over the disc (optionally cut by linear constraints, as for a
triangle of a mesh) is solved exactly by :func:`max_margin_affine`: in closed
form with a KKT certificate (:mod:`conegrasp.surfaces.facemax`), or as a small
SOCP where that declines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..cones.margin import point_margin
from ..cones.models import TYPE_CODES, ContactType, as_vector, tangent_frame, unit_normal
from ..errors import InputError, RegionError
from ..numerics import DEFAULT, cross
from ..solvers.clarabel_ import (DefaultSolver, NonnegativeCone, SecondOrderCone, dense_csc,
                                 settings, zero_quadratic)
from .base import RHO_UPPER_SLACK, Region, Surface
from .drawing import fan, ring
from .facemax import STATS as FACE_STATS
from .facemax import face_max

COPLANAR_REL = 1e-6
"""Largest distance of a polygon vertex from the plane, relative to the
polygon's diameter."""


def check_polygon(polygon, point, normal, where: str = "surface") -> np.ndarray:
    """Validate a face outline: (k, 3) finite vertices, k ≥ 3, coplanar, containing ``point``.

    Parameters
    ----------
    polygon : sequence of (3,) float
        Vertices in order (either orientation); the polygon should be simple.
    point : (3,) float
        The planned contact point, which must lie inside (or on) the polygon.
    normal : (3,) float
        Unit normal of the plane through ``point``.

    Returns
    -------
    (k, 3) float

    Raises
    ------
    InputError
        ``<where>.polygon`` naming the problem.
    """
    field = f"{where}.polygon"
    if isinstance(polygon, (str, bytes, dict)) or not hasattr(polygon, "__len__"):
        raise InputError(field, f"must be a list of [x, y, z] vertices, got {polygon!r:.40}")
    if len(polygon) < 3:
        raise InputError(field, f"needs at least 3 vertices, got {len(polygon)}")
    P = np.array([as_vector(v, 3, f"{field}[{i}]") for i, v in enumerate(polygon)])
    size = float(np.max(np.linalg.norm(P[:, None, :] - P[None, :, :], axis=2)))
    if size <= 0:
        raise InputError(field, "vertices all coincide")
    h = (P - point) @ normal
    k = int(np.argmax(np.abs(h)))
    if abs(h[k]) > COPLANAR_REL * size:
        raise InputError(f"{field}[{k}]", f"is {abs(h[k]):.4g} off the contact's plane (the "
                         "polygon must lie in the plane through the position with that normal)")
    e1, e2 = tangent_frame(normal)
    q = np.stack([(P - point) @ e1, (P - point) @ e2], axis=1)     # contact at the origin
    x, y = q[:, 0], q[:, 1]
    area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    if abs(area) <= COPLANAR_REL * size ** 2:
        raise InputError(field, "has zero area (vertices on one line)")
    if not _contains(q, size):
        raise InputError(field, "does not contain the contact position (the contact must lie on "
                         "its face)")
    return P


def _contains(q: np.ndarray, size: float) -> bool:
    """Does the polygon q (k, 2), in coordinates centred on the point, hold the origin?

    Crossing-number test; a point on the boundary (within ``COPLANAR_REL ×
    size``) counts as inside.
    """
    a, b = q, np.roll(q, -1, axis=0)
    ab = b - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    s = np.clip(-np.einsum("ij,ij->i", a, ab) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    if np.min(np.linalg.norm(a + s[:, None] * ab, axis=1)) <= COPLANAR_REL * size:
        return True
    cross = (a[:, 1] > 0) != (b[:, 1] > 0)
    dy = np.where(cross, ab[:, 1], 1.0)
    xc = a[:, 0] - a[:, 1] * ab[:, 0] / dy
    return int(np.sum(cross & (xc > 0))) % 2 == 1


#: Clarabel settings of the placement SOCP (tolerance ``placement_solver_eps``), built once
_SETTINGS = settings(DEFAULT.placement_solver_eps)


@dataclass(frozen=True)
class AffinePiece:
    """A flat piece of a contact region: the points r = r0 + E p with ‖p‖ ≤ ρ (and
    lin_A p ≤ lin_b), at which the inward normal is n.

    Attributes
    ----------
    r0 : (3,) float
    E : (3, k) float
        In-plane directions (orthonormal columns).
    n : (3,) float
        Inward normal of the plane.
    rho : float
    lin_A : (l, k) float, optional
    lin_b : (l,) float, optional
    frame : pair of (3,) float, optional
        The tangents (o, t) of n (:func:`~conegrasp.cones.models.tangent_frame`), if at hand.
    """

    r0: np.ndarray
    E: np.ndarray
    n: np.ndarray
    rho: float
    lin_A: np.ndarray | None = None
    lin_b: np.ndarray | None = None
    frame: tuple | None = None


def max_margin_affine(u, ctype: ContactType, mu: float, mu_s: float, piece: AffinePiece,
                      exact: bool = True) -> tuple[np.ndarray, float]:
    """max over p of ζ_i(u, r0 + E p) with ‖p‖ ≤ ρ (and lin_A p ≤ lin_b) on ``piece``.

    Parameters
    ----------
    u : (6,) float
    piece : AffinePiece
    exact : bool
        On a plane (k = 2), first try the closed form of
        :func:`conegrasp.surfaces.facemax.face_max`, which certifies its maximiser
        by the KKT conditions; the SOCP runs only when it cannot. False: always the SOCP.

    Returns
    -------
    p : (k,) float
    zeta : float
        ζ_i at the maximiser (recomputed by :func:`~conegrasp.cones.margin.point_margin`,
        not the solver's objective).

    Notes
    -----
    The SOCP (every k; for k = 2 only where the closed form declines) is solved by Clarabel
    (:mod:`conegrasp.solvers.clarabel_`) to the tolerance
    :attr:`~conegrasp.numerics.Tolerances.placement_solver_eps`.
    """
    u = np.asarray(u, float)
    E = np.asarray(piece.E, float)
    k = E.shape[1]
    n, rho = piece.n, piece.rho
    o, t = tangent_frame(n) if piece.frame is None else piece.frame

    def zeta_at(p):
        return point_margin(ctype, mu, mu_s, u, np.asarray(piece.r0, float) + E @ p, n)

    if k == 2:
        # planes and mesh faces: the movement and its projections on Python floats (this
        # runs once per face and twist in the placements' inner loop)
        dn0, g0, g1, ds, so, st, to0, to1, tt0, tt1 = _plane_coefficients(u, piece.r0, E, n,
                                                                           (o, t))
        if exact:
            # the closed form with its KKT check (conegrasp.surfaces.facemax); the SOCP
            # below only when that cannot certify its answer
            lin = (() if piece.lin_A is None else
                   [(r[0], r[1], bb) for r, bb in
                    zip(np.asarray(piece.lin_A, float).reshape(-1, 2).tolist(),
                        np.atleast_1d(np.asarray(piece.lin_b, float)).tolist())])
            ans = face_max(TYPE_CODES[ctype], (dn0, g0, g1, mu * to0, mu * to1, mu * tt0,
                                               mu * tt1, mu * so, mu * st, mu_s * ds),
                           float(rho), lin)
            if ans is not None:
                p = np.array(ans[:2])
                nrm = math.hypot(ans[0], ans[1])
                if nrm > rho:
                    p *= rho / nrm
                return p, zeta_at(p)
            FACE_STATS["socp"] += 1
        coef = (dn0, np.array([g0, g1]), ds, so, st, np.array([to0, to1]), np.array([tt0, tt1]))
    else:
        eps, phi = u[:3], u[3:]
        delta0 = eps + cross(phi, piece.r0)
        D = cross(phi, E.T).T  # dδ/dp, (3, k)
        coef = (float(n @ delta0), n @ D, float(n @ phi), float(o @ delta0), float(t @ delta0),
                o @ D, t @ D)
    if ctype is ContactType.FPC and piece.lin_A is None:
        g = coef[1]
        ng = float(np.linalg.norm(g))
        p = rho * g / ng if ng > 0 else np.zeros(k)
        return p, zeta_at(p)
    p = _placement_socp(ctype, mu, mu_s, coef, piece)
    nrm = float(np.linalg.norm(p))
    if nrm > rho:
        p *= rho / nrm
    return p, zeta_at(p)


def _plane_coefficients(u, r0, E, n, frame):
    """The movement's projections on a plane piece (k = 2), on Python floats:
    (d_n(0), ∂d_n/∂p (2), d_s, o·δ(0), t·δ(0), ∂(o·δ)/∂p (2), ∂(t·δ)/∂p (2))."""
    o, t = frame
    e0, e1, e2, f0, f1, f2 = u.tolist()
    rx, ry, rz = np.asarray(r0, float).tolist()
    (a0, b0), (a1, b1), (a2, b2) = E.tolist()
    nx, ny, nz = np.asarray(n, float).tolist()
    ox, oy, oz = np.asarray(o, float).tolist()
    tx, ty, tz = np.asarray(t, float).tolist()
    d0 = (e0 + (f1 * rz - f2 * ry), e1 + (f2 * rx - f0 * rz), e2 + (f0 * ry - f1 * rx))
    Da = (f1 * a2 - f2 * a1, f2 * a0 - f0 * a2, f0 * a1 - f1 * a0)    # dδ/dp, columns
    Db = (f1 * b2 - f2 * b1, f2 * b0 - f0 * b2, f0 * b1 - f1 * b0)

    def dot(x, y):
        return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]
    nv3, ov3, tv3 = (nx, ny, nz), (ox, oy, oz), (tx, ty, tz)
    ds = nx * f0 + ny * f1 + nz * f2
    return (dot(nv3, d0), dot(nv3, Da), dot(nv3, Db), ds, dot(ov3, d0), dot(tv3, d0),
            dot(ov3, Da), dot(ov3, Db), dot(tv3, Da), dot(tv3, Db))


def _placement_socp(ctype: ContactType, mu: float, mu_s: float, coef, piece: AffinePiece):
    """The maximiser p (k,) of ζ_i over the piece as a Clarabel SOCP, from the movement's
    coefficients ``coef`` = (d_n(0), ∂d_n/∂p, d_s, o·δ(0), t·δ(0), ∂(o·δ)/∂p, ∂(t·δ)/∂p)."""
    dn0, dn1, ds, so, st, to, tt = coef
    k, rho = len(dn1), piece.rho
    # variables [p (k), t]; s = b - A x in cones: the nonnegative rows (the edges A p ≤ b;
    # the head of FPC; the two heads of SFCl), then the law's second-order cone, then the ball
    nv = k + 1
    lin_A = None if piece.lin_A is None else np.atleast_2d(np.asarray(piece.lin_A, float))
    n_lin = 0 if lin_A is None else len(lin_A)
    n_law = {ContactType.FPC: 0, ContactType.PCWF: 3, ContactType.SFCL: 3,
             ContactType.SFCE: 4}[ctype]
    n_nn = n_lin + {ContactType.FPC: 1, ContactType.SFCL: 2}.get(ctype, 0)
    A = np.zeros((n_nn + n_law + k + 1, nv))
    b = np.zeros(len(A))
    if n_lin:
        A[:n_lin, :k] = lin_A
        b[:n_lin] = np.atleast_1d(piece.lin_b)
    # d_n(p) - t = dn0 + dn1·p - t  (≥ 0 or head of SOC)
    head = np.concatenate([-dn1, [1.0]])
    if ctype is ContactType.FPC:
        A[n_lin] = head
        b[n_lin] = dn0
    else:
        r = n_nn
        A[r] = head
        b[r] = dn0
        A[r + 1, :k], b[r + 1] = -mu * to, mu * so
        A[r + 2, :k], b[r + 2] = -mu * tt, mu * st
        if ctype is ContactType.SFCE:
            b[r + 3] = mu_s * ds
        if ctype is ContactType.SFCL:
            for row, sign in ((n_lin, 1.0), (n_lin + 1, -1.0)):
                A[row] = head
                b[row] = dn0 + sign * mu_s * ds
    # ‖p‖ ≤ rho
    r = n_nn + n_law
    b[r] = rho
    A[r + 1:, :k] = -np.eye(k)
    key = (ctype, n_nn, k)
    cones = _PLACEMENT_CONES.get(key)
    if cones is None:
        cones = _PLACEMENT_CONES[key] = (([NonnegativeCone(n_nn)] if n_nn else [])
                                         + ([SecondOrderCone(n_law)] if n_law else [])
                                         + [SecondOrderCone(k + 1)])
    q = np.zeros(nv); q[-1] = -1.0
    solver = DefaultSolver(zero_quadratic(nv), q, dense_csc(A), b, cones, _SETTINGS)
    sol = solver.solve()
    return np.array(sol.x[:k])


#: the cone lists of the placement SOCP, by (contact type, nonnegative rows, k)
_PLACEMENT_CONES: dict = {}


class Plane(Surface):
    """A plane through ``point`` with inward normal ``normal``.

    Parameters
    ----------
    point : (3,) float
    normal : (3,) float
        Inward unit normal (normalised here).
    polygon : (k, 3) float, optional
        Vertices of the face outline, in order (validated by
        :func:`check_polygon`: at least 3 finite coplanar vertices, ``point``
        inside). The face's edges are singular points: ρ^U is the distance
        from the planned point to the nearest edge, and a region never
        crosses them (not even with ``allow_singular``: past an edge the
        contact would be off the object). Without an outline the plane is
        unbounded and ρ^U = inf (Algorithm 2 then takes ρ^U from the grasp's
        size, and says so).
    """

    kind = "plane"

    def __init__(self, point, normal, polygon=None, where: str = "surface"):
        self.point = as_vector(point, 3, f"{where}.point")
        self.normal = unit_normal(normal, f"{where}.normal")
        self.e1, self.e2 = tangent_frame(self.normal)
        self.polygon = None if polygon is None else check_polygon(polygon, self.point,
                                                                  self.normal, where)

    def closest(self, point):
        point = np.asarray(point, float)
        h = float((point - self.point) @ self.normal)
        return point - h * self.normal, self.normal.copy(), abs(h)

    def rho_upper(self, center) -> float:
        if self.polygon is None:
            return math.inf
        P = self.polygon
        best = math.inf
        for a, b in zip(P, np.roll(P, -1, axis=0)):
            ab = b - a
            s = np.clip((center - a) @ ab / (ab @ ab), 0.0, 1.0)
            best = min(best, float(np.linalg.norm(center - (a + s * ab))))
        return best

    def region(self, center, rho: float, where: str = "contact", allow_singular: bool = False,
               on_surface_tol: float = DEFAULT.on_surface) -> "DiscRegion":
        """The disc of radius ρ; a bounded plane's disc must stay inside its polygon.

        Raises
        ------
        RegionError
            ρ > ρ^U on a bounded plane, whatever ``allow_singular`` says.
        """
        if self.polygon is not None:
            c = np.asarray(center, float)
            q = np.stack([(self.polygon - c) @ self.e1, (self.polygon - c) @ self.e2], axis=1)
            size = float(np.max(np.linalg.norm(q[:, None] - q[None, :], axis=2)))
            if not _contains(q, size):
                raise InputError(f"{where}.position", "lies outside its face polygon")
            ru = self.rho_upper(c)
            if float(rho) > ru * (1 + RHO_UPPER_SLACK):
                raise RegionError(f"{where}.rho", f"radius {float(rho):g}{self._u} crosses an edge "
                                  f"of the face polygon at rho^U = {ru:.6g}{self._u}; use a smaller "
                                  "rho (past the edge the contact would be off the object, so "
                                  "allow_singular does not apply)", ru)
        return super().region(center, rho, where, allow_singular, on_surface_tol)

    def _make_region(self, center, normal, rho):
        return DiscRegion(center, self.normal, self.e1, self.e2, rho)

    def drawing_key(self, near) -> tuple:
        if self.polygon is not None:
            return ("plane", np.round(self.polygon, 9).tobytes())
        return ("plane-at", np.round(near, 9).tobytes())

    def drawing_name(self, index: int) -> str:
        return f"face_{index}"

    def triangulation(self, near, around: float) -> np.ndarray:
        """The face polygon, or without one a square of half-side ``around`` about ``near``."""
        if self.polygon is not None:
            return fan(self.polygon)
        q = near + around * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) @ np.stack([self.e1,
                                                                                      self.e2])
        return fan(q)

    def to_spec(self) -> dict:
        if self.polygon is not None:
            return {"type": "plane", "polygon": self.polygon.tolist()}
        return {"type": "plane"}

    def transformed(self, rotation, translation) -> "Plane":
        R, p = np.asarray(rotation, float), np.asarray(translation, float)
        poly = None if self.polygon is None else self.polygon @ R.T + p
        return Plane(R @ self.point + p, R @ self.normal, poly)


class DiscRegion(Region):
    """Disc of radius ρ in a plane: r = r0 + p1 e1 + p2 e2, ‖p‖ ≤ ρ."""

    dim = 2
    surface_kind = "plane"
    algebraic = "disc"

    def __init__(self, center, normal, e1, e2, rho):
        self.center = np.asarray(center, float)
        self.center_normal = np.asarray(normal, float)
        self.E = np.stack([e1, e2], axis=1)
        self.rho = float(rho)
        self._frame = tangent_frame(self.center_normal)
        self._piece = AffinePiece(self.center, self.E, self.center_normal, self.rho,
                                  frame=self._frame)

    def initial(self):
        return np.zeros(2)

    def evaluate(self, p):
        p = np.asarray(p, float)
        return self.center + self.E @ p, self.center_normal, self.E, np.zeros((3, 2))

    def ball_gap(self, p):
        p = np.asarray(p, float)
        return self.rho ** 2 - float(p @ p), -2.0 * p

    def sample(self, k, rng):
        k_in = k // 2
        rad = self.rho * np.sqrt(rng.random(k_in))
        ang = 2 * np.pi * rng.random(k_in)
        ang_b = 2 * np.pi * (np.arange(k - k_in) + rng.random()) / max(k - k_in, 1)
        inner = np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)
        bnd = self.rho * np.stack([np.cos(ang_b), np.sin(ang_b)], axis=1)
        return np.vstack([inner, bnd])

    def holds(self, point, rho, tol):
        d = np.asarray(point) - self.center
        return bool(np.linalg.norm(d) <= rho and abs(d @ self.center_normal) <= tol)

    def outline(self, lift: float = 0.0) -> np.ndarray:
        """The circle of radius ρ (65 points, closed)."""
        out = -np.asarray(self.center_normal, float)
        return ring(self.center + lift * out, self.E[:, 0], self.E[:, 1], self.rho)

    def triangulation(self, lift: float = 0.0) -> np.ndarray:
        """The disc as a fan about its centre (64 triangles)."""
        out = -np.asarray(self.center_normal, float)
        rim = self.outline(lift)
        return np.stack([np.repeat(self.center[None] + lift * out, len(rim) - 1, axis=0),
                         rim[:-1], rim[1:]], axis=1)

    def best_placement(self, u, ctype, mu, mu_s, p_start=None):
        if self.rho == 0:
            return np.zeros(2), self.margin(u, ctype, mu, mu_s, np.zeros(2))
        return max_margin_affine(u, ctype, mu, mu_s, self._piece)
