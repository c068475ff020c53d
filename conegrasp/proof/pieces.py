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

:func:`split` cuts the outer polygon in four about its enclosing circle's centre (across its
longest extent and perpendicular to it); the quarters cover it, so leaves of the splitting tree
always cover the region. A half whose polygon misses the disc is
dropped (it holds no point of the region).

Patches of cylinders, spheres and tori are covered by :class:`PatchPiece` cells of their
parameters, with rigorous bounds on the chord from the cell's centre and on the normal's turn
(the parametrisations are orthogonal, by lines of curvature, with known speeds). A general
parametric patch has no such bound: :func:`region_pieces` raises :class:`UnsupportedRegion`
for it, with the reason, and the proof reports it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..cones.kernels import compiled
from ..cones.models import tangent_frame
from .piecejit import clip_convex_k, enclosing_center_k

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
    witness: np.ndarray | None = None
    witness_normal: np.ndarray | None = None

    @property
    def inside(self) -> bool:
        """A point of the true piece is known (``witness``, the placement tested for a
        not-force-closure witness; the expansion point ``center`` need not lie in the piece)."""
        return self.witness is not None

    @property
    def movable(self) -> bool:
        return self.radius > 0.0

    def points(self) -> np.ndarray:
        """(k, 3) float: the outer polygon's vertices in space."""
        return self.origin[None, :] + self.poly @ self.E.T



def fixed_piece(contact: int, point, normal) -> Piece:
    """A contact that cannot move: a piece of radius 0."""
    point = np.asarray(point, float)
    E = np.zeros((3, 2))
    n = np.asarray(normal, float)
    return Piece(contact, point, E, np.zeros((1, 2)), np.zeros(2), 0.0, point, n, 0.0,
                 witness=point, witness_normal=n)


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
    """``poly`` ∩ the convex polygon ``window`` (both (k, 2)); compiled
    (:func:`.piecejit.clip_convex_k`, the same loop) when the kernels run."""
    window = _orient_ccw(window)
    if compiled():
        return clip_convex_k(np.ascontiguousarray(poly, dtype=float),
                             np.ascontiguousarray(window, dtype=float))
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


def enclosing_center(P: np.ndarray, iters: int = 100) -> np.ndarray:
    """A centre of a small circle about the points P (k, 2) (Bădoiu–Clarkson iterations;
    the radius used is then the exact largest distance from it, so any centre is valid);
    compiled (:func:`.piecejit.enclosing_center_k`, the same steps) when the kernels run."""
    c = P.mean(axis=0)
    if compiled():
        return enclosing_center_k(np.ascontiguousarray(P, dtype=float), c, int(iters))
    for k in range(1, iters + 1):
        far = P[int(np.argmax(np.linalg.norm(P - c, axis=1)))]
        c = c + (far - c) / (k + 1)
    return c


@dataclass(frozen=True)
class _Flat:
    """What the pieces of one plane share: the plane's frame (``origin``, in-plane basis
    ``E``), the region's disc in it (``dc``, ``dr``), and the normal: ``flat_normal`` when it
    is constant, else ``normal_fn`` (smooth mesh normals)."""

    origin: np.ndarray
    E: np.ndarray
    dc: np.ndarray
    dr: float
    normal_fn: object = None
    flat_normal: np.ndarray | None = None

    @classmethod
    def of(cls, piece):
        return cls(piece.origin, piece.E, piece.disc_center, piece.disc_radius, piece.normal_fn,
                   piece.normal if piece.normal_fn is None else None)


def _finish(contact, flat: _Flat, poly, face, depth):
    """A :class:`Piece` from its outer polygon (None when it misses the disc).

    The expansion point is the centre of a small circle about the polygon (the certificate's
    error bounds grow with the radius about it); a point of the true piece (poly ∩ disc) is
    kept as the placement to test for a witness.
    """
    origin, E, dc, dr, normal_fn = flat.origin, flat.E, flat.dc, flat.dr, flat.normal_fn
    if len(poly) < 3:
        return None
    w2 = _center_of(poly, dc, dr)
    if w2 is None:
        return None
    c2 = enclosing_center(poly)
    center = origin + E @ c2
    witness = origin + E @ w2
    radius = float(np.max(np.linalg.norm(poly - c2[None, :], axis=1)))
    if normal_fn is None:
        normal, dev, wn = flat.flat_normal, 0.0, flat.flat_normal
    else:
        normal = normal_fn(center[None, :])[0]
        wn = normal_fn(witness[None, :])[0]
        vn = normal_fn(origin[None, :] + poly @ E.T)
        cosang = np.clip(vn @ normal, -1.0, 1.0)
        dev = float(np.max(np.arccos(cosang)))
        if dev >= 0.5 * math.pi:
            raise UnsupportedRegion("the smooth normal turns by 90 degrees or more on one face")
    return Piece(contact, origin, E, poly, dc, dr, center, normal, radius, dev, face, depth,
                 normal_fn, witness, wn)


def region_pieces(contact: int, region, group_faces: int | None = None) -> list[Piece]:
    """The initial pieces covering one region (a list of :class:`Piece`); a mesh region of
    more than ``group_faces`` faces (default ``GROUP_FACES``) is one :class:`FaceGroup`.

    Raises
    ------
    UnsupportedRegion
        For a general parametric patch (no curvature bound).
    """
    kind = getattr(region, "surface_kind", "surface")
    if region.dim == 0 or region.rho == 0:
        return [fixed_piece(contact, region.center, region.center_normal)]
    if kind == "plane":
        n = np.asarray(region.center_normal, float)
        E = np.stack(tangent_frame(n), axis=1)
        origin = np.asarray(region.center, float)
        poly = circumscribed(np.zeros(2), region.rho)
        return [_finish(contact, _Flat(origin, E, np.zeros(2), region.rho, None, n), poly, -1, 0)]
    if kind == "mesh":
        if len(region.faces) > (GROUP_FACES if group_faces is None else group_faces):
            return [face_group(contact, region, np.arange(len(region.faces)), 0)]
        return [p for j in range(len(region.faces))
                for p in [_mesh_face_piece(contact, region, j, 0)] if p is not None] or \
            _no_face(kind)
    if kind in PATCH_BOUNDS:
        lo = np.array([b[0] for b in region.bounds()], float)
        hi = np.array([b[1] for b in region.bounds()], float)
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise UnsupportedRegion(f"{kind} patch region with an unbounded parameter box")
        p = patch_piece(contact, region, lo, hi, 0)
        if p is None:
            raise UnsupportedRegion(f"{kind} patch region: no cell meets the ball")
        return [p]
    raise UnsupportedRegion(f"{kind} patch regions have no curvature bound; the proof covers "
                            "planes, meshes, cylinders, tori and spheres")


def _patch_speeds(surface, lo, hi):
    """Upper bounds (M1, M2) of ‖∂r/∂p_k‖ and (N1, N2) of ‖∂n/∂p_k‖ over a parameter cell
    of an analytic patch (each parametrisation is orthogonal and by lines of curvature)."""
    kind = surface.kind
    if kind == "cylinder":                       # (φ, s): r_φ = R t, n_φ = ∓t
        return np.array([surface.radius, 1.0]), np.array([1.0, 0.0])
    if kind == "sphere":                         # (θ, φ): ‖r_φ‖ = R sin θ, ‖n_φ‖ = sin θ
        st = 1.0 if lo[0] <= 0.5 * math.pi <= hi[0] else max(abs(math.sin(lo[0])),
                                                            abs(math.sin(hi[0])))
        return np.array([surface.radius, surface.radius * st]), np.array([1.0, st])
    if kind == "torus":                          # (φ, ϕ): ‖r_ϕ‖ = R + a cos φ, ‖n_ϕ‖ = |cos φ|
        R, a = surface.major_radius, surface.minor_radius
        ph = np.linspace(lo[0], hi[0], 9)
        # cos is 1-Lipschitz: the grid's max plus half a step bounds it on the cell
        step = (hi[0] - lo[0]) / 8
        cmax = min(1.0, float(np.max(np.cos(ph))) + 0.5 * step)
        cabs = min(1.0, float(np.max(np.abs(np.cos(ph)))) + 0.5 * step)
        return np.array([a, R + a * cmax]), np.array([1.0, cabs])
    raise UnsupportedRegion(f"{kind} patch")


PATCH_BOUNDS = ("cylinder", "sphere", "torus")
"""Patch kinds whose pieces carry rigorous bounds (:func:`_patch_speeds`)."""


def _lam2(p, r, s) -> float:
    """The largest eigenvalue of the symmetric 2 × 2 matrix [[p, r], [r, s]]."""
    return 0.5 * (p + s) + math.hypot(0.5 * (p - s), r)


def _patch_scales(surface):
    """Per-parameter scales m_k (length per parameter unit, at least the point's speed) and
    bounds M2, N2 with ‖D²r[q, q]‖ ≤ M2 ‖q‖² and ‖D²n[q, q]‖ ≤ N2 ‖q‖² in the scaled parameters
    q_k = m_k p_k (the factor ½ of Taylor's remainder is taken by the caller).

    With h_kl ≥ sup ‖∂²r/∂q_k∂q_l‖, ‖D²r[q, q]‖ ≤ Σ_kl h_kl |q_k| |q_l| ≤ λ_max(h) ‖q‖² (h is
    symmetric with nonnegative entries); the same for the normal. Cylinder (q = (Rφ, s)): only
    r_φφ/R² = 1/R and n_φφ/R² = 1/R² are nonzero. Sphere (q = (Rθ, Rφ)): every entry of h is
    at most 1/R (and 1/R² for n = −(r − c)/R). Torus (q = (aφ, (R + a)ϕ), tube radius a):
    r_φφ/a² = 1/a, |r_ϕϕ|/(R + a)² = (R + a cos φ)/(R + a)² ≤ 1/(R + a),
    |r_φϕ|/(a(R + a)) = |sin φ|/(R + a) ≤ 1/(R + a); for the normal 1/a², 1/(R + a)²,
    1/(a(R + a)).
    """
    kind = surface.kind
    if kind == "cylinder":
        R = surface.radius
        return np.array([R, 1.0]), 1.0 / R, 1.0 / R ** 2
    if kind == "sphere":
        R = surface.radius
        return np.array([R, R]), 2.0 / R, 2.0 / R ** 2
    if kind == "torus":
        R, a = surface.major_radius, surface.minor_radius
        Ra = R + a
        return np.array([a, Ra]), _lam2(1.0 / a, 1.0 / Ra, 1.0 / Ra), \
            _lam2(1.0 / a ** 2, 1.0 / (a * Ra), 1.0 / Ra ** 2)
    raise UnsupportedRegion(f"{kind} patch")


@dataclass
class PatchPiece:
    """A cell [lo, hi] of an analytic patch's parameters, as a piece of a region.

    Every point r(p) of the cell lies within ``radius`` of ``center`` (the chord is at most
    the parameter segment's length, √((h1 M1)² + (h2 M2)²) with h the cell's half-widths from
    the centre parameter and M the speed bounds), and its normal within ``normal_dev`` of
    ``normal`` (the same with the normal's speeds N). Displacements are 3-D (``E`` = I).
    ``inside``: the centre lies in the region (only then is it a witness placement).
    """

    contact: int
    region: object = field(repr=False)
    lo: np.ndarray = None
    hi: np.ndarray = None
    center: np.ndarray = None
    normal: np.ndarray = None
    radius: float = 0.0
    normal_dev: float = 0.0
    inside: bool = True
    depth: int = 0
    E: np.ndarray = None
    W: np.ndarray = None
    qradius: float = 0.0
    M2: float = 0.0
    N2: float = 0.0
    poly: np.ndarray = None

    @property
    def movable(self) -> bool:
        return self.radius > 0.0

    def points(self):
        return None


def patch_piece(contact, region, lo, hi, depth):
    """The :class:`PatchPiece` of a cell, None when the cell cannot meet the region's ball."""
    surf = region.surface
    M, N = _patch_speeds(surf, lo, hi)
    pc = 0.5 * (lo + hi)
    h = 0.5 * (hi - lo)
    rc = surf.points(pc[None, :])[0]
    s_c = float(math.hypot(h[0] * M[0], h[1] * M[1]))
    if np.linalg.norm(rc - region.center) - s_c > region.rho * (1 + 1e-12):
        return None
    center, inside = rc, bool(np.linalg.norm(rc - region.center) <= region.rho)
    extra = 0.0
    if not inside:                                # a sampled point of the cell in the ball
        g = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], 7), np.linspace(lo[1], hi[1], 7)),
                     axis=-1).reshape(-1, 2)
        pts = surf.points(g)
        d = np.linalg.norm(pts - region.center, axis=1)
        ok = np.flatnonzero(d <= region.rho)
        if len(ok):
            k = ok[int(np.argmin(np.linalg.norm(g[ok] - pc, axis=1)))]
            center, inside = pts[k], True
            extra = float(np.linalg.norm(pts[k] - rc))
            pc_n = g[k]
        else:
            pc_n = pc
    else:
        pc_n = pc
    _, normal, dr, dn = surf.frame(pc_n)
    normal = normal / np.linalg.norm(normal)
    m, M2q, N2q = _patch_scales(surf)
    E = dr / m[None, :]                         # dr/dq (columns of norm ≤ 1)
    W = np.cross(normal[:, None], dn / m[None, :], axis=0)   # the turn's axis per unit q
    corners = np.array([[lo[0], lo[1]], [lo[0], hi[1]], [hi[0], lo[1]], [hi[0], hi[1]]])
    qrad = float(np.max(np.linalg.norm((corners - pc_n) * m, axis=1)))
    # normal at the new centre: within the cell's normal spread of the cell centre's
    dev = float(math.hypot(h[0] * N[0], h[1] * N[1]))
    if extra > 0:
        dev *= 2.0
    if dev >= 0.5 * math.pi:
        dev = 0.5 * math.pi
    return PatchPiece(contact, region, lo.copy(), hi.copy(), center, normal, s_c + extra, dev,
                      inside, depth, E, W, qrad, M2q, N2q)


GROUP_FACES = 16
"""A mesh region of more faces starts as one :class:`FaceGroup` (split by face sets until a
group has at most this many faces' worth of pieces), so that a fine mesh does not multiply
the products (9,000 faces per region on a 1.3M-face sphere: 81M products of single faces)."""


def _no_face(kind):
    raise UnsupportedRegion(f"{kind} region with no face inside the ball")


def _mesh_face_piece(contact, region, j, depth):
    """The flat piece of local face j of a mesh region (None if it misses the ball)."""
    origin = region.disc_center[j]
    E = region.frames[j]
    tri = region._tri2d[j]
    dr = float(region.disc_radius[j])
    if dr <= 0:
        return None
    poly = clip_convex(_orient_ccw(tri), circumscribed(np.zeros(2), dr))
    fn = None
    if region.smooth:
        def fn(pts, j=j):
            return region._normals_on_face(j, pts)
    return _finish(contact, _Flat(origin, E, np.zeros(2), dr, fn, region.normals[j]), poly,
                   int(region.faces[j]), depth)


@dataclass
class FaceGroup:
    """Several faces of a mesh region as one piece: every point of the group (its faces'
    polygons clipped to their discs, whose corners are ``hull``) lies within ``radius`` of
    ``center`` (displacements are 3-D, ``E`` = I), every normal on
    it (face normals, or the smooth normals, which lie in the hull of each face's corner
    normals) within ``normal_dev`` of ``normal``. ``witness``: a point of the region on one of
    the faces (the placement tested for a not-force-closure witness)."""

    contact: int
    region: object = field(repr=False)
    faces: np.ndarray = None
    center: np.ndarray = None
    normal: np.ndarray = None
    radius: float = 0.0
    normal_dev: float = 0.0
    witness: np.ndarray = None
    witness_normal: np.ndarray = None
    depth: int = 0
    E: np.ndarray = field(default_factory=lambda: np.eye(3))
    poly: np.ndarray = None
    hull: np.ndarray = field(default=None, repr=False)   # (k, 3) corners whose hull holds it

    @property
    def inside(self) -> bool:
        return self.witness is not None

    @property
    def movable(self) -> bool:
        return self.radius > 0.0

    def points(self):
        return None


def face_group(contact, region, faces, depth):
    """The :class:`FaceGroup` of local faces ``faces`` of a mesh region (None if none meets
    the ball)."""
    faces = np.asarray(faces, int)
    faces = faces[region.disc_radius[faces] > 0]
    if len(faces) == 0:
        return None
    # every point of a face in the ball lies in the face's polygon clipped to its disc (the
    # flat piece of the face): the group's cover is the hull of those polygons' corners, and
    # its normals (the face normals, or the smooth ones, affine on a face before they are
    # normalised) lie in the cone of the normals at those corners
    pts, nrm, flat = [], [], {}
    for j in faces:
        fp = flat[int(j)] = _mesh_face_piece(contact, region, int(j), depth)
        if fp is None:
            continue
        P3 = fp.origin[None, :] + fp.poly @ fp.E.T
        pts.append(P3)
        nrm.append(region._normals_on_face(int(j), P3))
    if not pts:
        return None
    V = np.concatenate(pts)
    N = np.concatenate(nrm)
    g = V.mean(axis=0)
    c = enclosing_center(V, iters=59)
    radius = float(np.max(np.linalg.norm(V - c, axis=1)))
    ref = N.mean(axis=0)
    ref /= np.linalg.norm(ref)
    dev = float(np.max(np.arccos(np.clip(N @ ref, -1.0, 1.0))))
    if dev >= 0.5 * math.pi:
        raise UnsupportedRegion("mesh region whose normals turn by 90 degrees or more")
    cent = region.tris[faces].mean(axis=1)
    j = int(faces[int(np.argmin(np.linalg.norm(cent - g, axis=1)))])
    wp = flat[j]
    w, wn = (None, None) if wp is None else (wp.witness, wp.witness_normal)
    return FaceGroup(contact, region, faces, c, ref, radius, dev, w, wn, depth, hull=V)


def split(piece) -> list:
    """The parts of a piece (each the piece of a part of its cell; parts that meet the region
    only): four quarters of a flat polygon, two halves of a patch cell, two face sets of a
    face group (single faces once a group is small)."""
    if isinstance(piece, FaceGroup):
        reg = piece.region
        if len(piece.faces) <= 4:
            return [p for j in piece.faces
                    for p in [_mesh_face_piece(piece.contact, reg, int(j), piece.depth + 1)]
                    if p is not None]
        cent = reg.tris[piece.faces].mean(axis=1)
        X = cent - cent.mean(axis=0)
        axis = np.linalg.svd(X, full_matrices=False)[2][0]
        t = X @ axis
        cut = float(np.median(t))
        parts = [piece.faces[t <= cut], piece.faces[t > cut]]
        if min(len(parts[0]), len(parts[1])) == 0:
            parts = [piece.faces[: len(piece.faces) // 2], piece.faces[len(piece.faces) // 2:]]
        out = []
        for f in parts:
            if len(f) <= GROUP_FACES // 4:
                out += [p for j in f for p in [_mesh_face_piece(piece.contact, reg, int(j),
                                                                piece.depth + 1)]
                        if p is not None]
            else:
                q = face_group(piece.contact, reg, f, piece.depth + 1)
                if q is not None:
                    out.append(q)
        return out
    if isinstance(piece, PatchPiece):
        M, _ = _patch_speeds(piece.region.surface, piece.lo, piece.hi)
        k = int(np.argmax((piece.hi - piece.lo) * M))
        mid = 0.5 * (piece.lo[k] + piece.hi[k])
        out = []
        for lo_k, hi_k in ((piece.lo[k], mid), (mid, piece.hi[k])):
            lo, hi = piece.lo.copy(), piece.hi.copy()
            lo[k], hi[k] = lo_k, hi_k
            q = patch_piece(piece.contact, piece.region, lo, hi, piece.depth + 1)
            if q is not None:
                out.append(q)
        return out
    # four quarters about the enclosing circle's centre, across the longest extent and
    # perpendicular to it (a half of a disc keeps the disc's enclosing radius; a quarter has
    # 1/√2 of it)
    P = piece.poly
    D = np.linalg.norm(P[:, None, :] - P[None, :, :], axis=2)
    a, b = np.unravel_index(int(np.argmax(D)), D.shape)
    d = P[b] - P[a]
    d /= np.linalg.norm(d)
    e = np.array([-d[1], d[0]])
    c2 = piece.E.T @ (piece.center - piece.origin)
    out = []
    for s1 in (1.0, -1.0):
        half = clip(P, s1 * d, s1 * float(c2 @ d))
        for s2 in (1.0, -1.0):
            quarter = clip(half, s2 * e, s2 * float(c2 @ e))
            q = _finish(piece.contact, _Flat.of(piece), quarter, piece.face, piece.depth + 1)
            if q is not None:
                out.append(q)
    return out


def rebuild(piece):
    """The piece recomputed from what defines it (its polygon and disc, its parameter cell, its
    faces): the centre, the radius and the normal's spread come out of the geometry again, so
    a certificate re-checked against the rebuilt piece cannot rest on altered bounds."""
    if isinstance(piece, PatchPiece):
        return patch_piece(piece.contact, piece.region, np.asarray(piece.lo, float),
                           np.asarray(piece.hi, float), piece.depth)
    if isinstance(piece, FaceGroup):
        return face_group(piece.contact, piece.region, piece.faces, piece.depth)
    if piece.radius == 0.0 and piece.disc_radius == 0.0:
        return fixed_piece(piece.contact, piece.origin, piece.normal)
    return _finish(piece.contact, _Flat.of(piece), piece.poly, piece.face, piece.depth)
