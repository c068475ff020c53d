"""Pieces of the contact regions: convex flat cells that cover R_i, and how to split them.

A proof over whole regions (:mod:`conegrasp.proof`) works on *products of pieces*: each
region R_i (eq. (11)) is covered by pieces, each piece by one convex polygon in a plane, and
a certificate is sought for every product of one piece per contact.

A :class:`Piece` lies in one plane (a plane region, or one triangle of a mesh region):

* ``origin`` (3,), ``E`` (3, 2) orthonormal in-plane basis: a point of the plane is
  ``origin + E @ p`` with p (2,) in-plane coordinates;
* ``poly`` (k, 2): an **outer** convex polygon of the piece (every point of the piece lies in
  it). The true piece is ``poly ∩ disc`` where ``disc`` is the region's ball cut by the plane
  (centre ``disc_center`` (2,), radius ``disc_radius``); the initial polygon of a plane region
  is the regular :data:`DISC_SIDES`-gon circumscribed about that disc, that of a mesh face the
  triangle clipped by the same circumscribed polygon, so the cover is conservative by at most
  1/cos(π/DISC_SIDES) − 1 (1.2e−3 relative) in radius;
* ``center`` (3,): a point of the true piece (on the surface, inside the ball), the reference
  placement of the piece's certificate;
* ``radius``: max over the outer polygon of ‖r − center‖ (every displacement of the contact
  within the piece is ``E @ p`` with ‖p‖ ≤ radius);
* ``normal`` (3,): the inward normal at ``center``; ``normal_dev``: an upper bound of the angle
  between it and the normal anywhere on the piece (0 on planes and on meshes with face
  normals; with smooth (Phong) normals the normal is m(p)/‖m(p)‖ with m affine on the face, so
  the directions over the convex piece lie in the spherical hull of those at the polygon's
  vertices, and the largest angle to ``normal`` is attained at a vertex).

:func:`split` halves the outer polygon across its longest extent; the two halves cover it, so
leaves of the splitting tree always cover the region. A half whose polygon misses the disc is
dropped (it holds no point of the region).

Parametric patches (cylinders, spheres, tori, general patches) are not flat: their pieces would
need curvature bounds in the linear model; :func:`region_pieces` raises
:class:`UnsupportedRegion` for them, with the reason, and the proof reports it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..cones.models import tangent_frame

DISC_SIDES = 64
"""Sides of the polygon circumscribed about a disc (its vertices lie 1/cos(π/64) = 1.0012
radii from the centre)."""

IN_POLY_SLACK = 1e-12
"""Relative slack (times the polygon's size) of the point-in-polygon test."""


class UnsupportedRegion(Exception):
    """A region the proof cannot cover by flat pieces (the reason in ``args[0]``)."""


@dataclass
class Piece:
    """One convex flat cell of a region (see the module docstring)."""

    contact: int
    origin: np.ndarray
    E: np.ndarray
    poly: np.ndarray
    disc_center: np.ndarray
    disc_radius: float
    center: np.ndarray
    normal: np.ndarray
    radius: float
    normal_dev: float = 0.0
    face: int = -1
    depth: int = 0
    normal_fn: object = field(default=None, repr=False, compare=False)

    @property
    def movable(self) -> bool:
        return self.radius > 0.0

    def points(self) -> np.ndarray:
        """(k, 3) float: the outer polygon's vertices in space."""
        return self.origin[None, :] + self.poly @ self.E.T

    def transformed(self, shift: np.ndarray, scale: float) -> "Piece":
        """The piece in coordinates x → (x − shift) / scale (normals unchanged)."""
        return replace(self, origin=(self.origin - shift) / scale, poly=self.poly / scale,
                       disc_center=self.disc_center / scale, disc_radius=self.disc_radius / scale,
                       center=(self.center - shift) / scale, radius=self.radius / scale)


def fixed_piece(contact: int, point, normal) -> Piece:
    """A contact that cannot move: a piece of radius 0."""
    point = np.asarray(point, float)
    E = np.zeros((3, 2))
    return Piece(contact, point, E, np.zeros((1, 2)), np.zeros(2), 0.0, point,
                 np.asarray(normal, float), 0.0)


def circumscribed(center2: np.ndarray, radius: float, sides: int = DISC_SIDES) -> np.ndarray:
    """(sides, 2): the regular polygon circumscribed about a disc (counter-clockwise)."""
    a = 2 * math.pi * (np.arange(sides) + 0.5) / sides
    R = radius / math.cos(math.pi / sides)
    return center2[None, :] + R * np.stack([np.cos(a), np.sin(a)], axis=1)


def clip(poly: np.ndarray, a: np.ndarray, b: float) -> np.ndarray:
    """The convex polygon ``poly`` (k, 2) cut by the half-plane a·p ≤ b (Sutherland–Hodgman)."""
    if len(poly) == 0:
        return poly
    out = []
    d = poly @ a - b
    k = len(poly)
    for i in range(k):
        p, q = poly[i], poly[(i + 1) % k]
        dp, dq = d[i], d[(i + 1) % k]
        if dp <= 0:
            out.append(p)
        if (dp < 0 < dq) or (dq < 0 < dp):
            t = dp / (dp - dq)
            out.append(p + t * (q - p))
    return np.array(out) if out else np.zeros((0, 2))


def _orient_ccw(poly: np.ndarray) -> np.ndarray:
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    return poly if area >= 0 else poly[::-1]


def clip_convex(poly: np.ndarray, window: np.ndarray) -> np.ndarray:
    """``poly`` ∩ the convex polygon ``window`` (both (k, 2))."""
    window = _orient_ccw(window)
    out = poly
    for i in range(len(window)):
        p, q = window[i], window[(i + 1) % len(window)]
        e = q - p
        a = np.array([e[1], -e[0]])          # outward normal of a ccw edge
        out = clip(out, a, float(a @ p))
        if len(out) == 0:
            break
    return out


def _closest_in_poly(poly: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The point of the convex polygon (k, 2) nearest to x (2,)."""
    P = _orient_ccw(poly)
    size = float(np.max(np.linalg.norm(P - P.mean(axis=0), axis=1))) + 1e-300
    inside = True
    for i in range(len(P)):
        p, q = P[i], P[(i + 1) % len(P)]
        e = q - p
        if e[0] * (x[1] - p[1]) - e[1] * (x[0] - p[0]) < -IN_POLY_SLACK * size * np.linalg.norm(e):
            inside = False
            break
    if inside:
        return x.copy()
    best, bd = None, math.inf
    for i in range(len(P)):
        p, q = P[i], P[(i + 1) % len(P)]
        e = q - p
        L2 = float(e @ e)
        t = 0.0 if L2 == 0 else min(max(float((x - p) @ e) / L2, 0.0), 1.0)
        c = p + t * e
        d = float(np.linalg.norm(x - c))
        if d < bd:
            best, bd = c, d
    return best


def _center_of(poly: np.ndarray, dc: np.ndarray, dr: float) -> np.ndarray | None:
    """A point of poly ∩ disc near the polygon's centroid; None when they do not meet."""
    g = poly.mean(axis=0)
    v = g - dc
    nv = float(np.linalg.norm(v))
    if nv > dr:                              # pull the centroid into the disc ...
        g = dc + v * (dr / nv)
    c = _closest_in_poly(poly, g)            # ... and into the polygon
    if np.linalg.norm(c - dc) <= dr * (1 + 1e-12) + 1e-300:
        return c
    c = _closest_in_poly(poly, dc)           # the polygon's point nearest the disc centre
    return c if np.linalg.norm(c - dc) <= dr * (1 + 1e-12) + 1e-300 else None


def _finish(contact, origin, E, poly, dc, dr, normal_fn, face, depth, flat_normal):
    """A :class:`Piece` from its outer polygon (None when it misses the disc)."""
    if len(poly) < 3:
        return None
    c2 = _center_of(poly, dc, dr)
    if c2 is None:
        return None
    center = origin + E @ c2
    radius = float(np.max(np.linalg.norm(poly - c2[None, :], axis=1)))
    if normal_fn is None:
        normal, dev = flat_normal, 0.0
    else:
        normal = normal_fn(center[None, :])[0]
        vn = normal_fn(origin[None, :] + poly @ E.T)
        cosang = np.clip(vn @ normal, -1.0, 1.0)
        dev = float(np.max(np.arccos(cosang)))
        if dev >= 0.5 * math.pi:
            raise UnsupportedRegion("the smooth normal turns by 90 degrees or more on one face")
    return Piece(contact, origin, E, poly, dc, dr, center, normal, radius, dev, face, depth,
                 normal_fn)


def region_pieces(contact: int, region) -> list[Piece]:
    """The initial pieces covering one region (a list of :class:`Piece`).

    Raises
    ------
    UnsupportedRegion
        For a region that is not flat-faced (parametric patches).
    """
    kind = getattr(region, "surface_kind", "surface")
    if region.dim == 0 or region.rho == 0:
        return [fixed_piece(contact, region.center, region.center_normal)]
    if kind == "plane":
        n = np.asarray(region.center_normal, float)
        E = np.stack(tangent_frame(n), axis=1)
        origin = np.asarray(region.center, float)
        poly = circumscribed(np.zeros(2), region.rho)
        return [_finish(contact, origin, E, poly, np.zeros(2), region.rho, None, -1, 0, n)]
    if kind == "mesh":
        out = []
        for j in range(len(region.faces)):
            origin = region.disc_center[j]
            E = region.frames[j]
            tri = region._tri2d[j]
            dr = float(region.disc_radius[j])
            if dr <= 0:
                continue
            poly = clip_convex(_orient_ccw(tri), circumscribed(np.zeros(2), dr))
            fn = None
            if region.smooth:
                def fn(pts, j=j):
                    return region._normals_on_face(j, pts)
            p = _finish(contact, origin, E, poly, np.zeros(2), dr, fn, int(region.faces[j]), 0,
                        region.normals[j])
            if p is not None:
                out.append(p)
        if not out:
            raise UnsupportedRegion("mesh region with no face inside the ball")
        return out
    raise UnsupportedRegion(f"{kind} patch regions are curved; the flat-piece proof covers "
                            "planes and meshes")


def split(piece: Piece) -> list[Piece]:
    """The two halves of a piece across its longest extent (the halves that meet the disc)."""
    P = piece.poly
    D = np.linalg.norm(P[:, None, :] - P[None, :, :], axis=2)
    a, b = np.unravel_index(int(np.argmax(D)), D.shape)
    d = P[b] - P[a]
    d /= np.linalg.norm(d)
    mid = 0.5 * float((P[a] + P[b]) @ d)
    out = []
    for sgn in (1.0, -1.0):
        half = clip(P, sgn * d, sgn * mid)
        q = _finish(piece.contact, piece.origin, piece.E, half, piece.disc_center,
                    piece.disc_radius, piece.normal_fn, piece.face, piece.depth + 1,
                    piece.normal if piece.normal_fn is None else None)
        if q is not None:
            out.append(q)
    return out
