"""Contact regions on a mesh (eq. (11)): the clipped region, face bounds, best placement.

Regions (eq. (11))
    R_i is the connected part of S ∩ {‖r − r0_i‖ ≤ ρ} that contains the planned
    point r0_i. Other pieces of the surface inside the ball (the opposite wall
    of a thin part, say) are not places the contact can slide to without
    leaving the surface, so they are left out. Each triangle ∩ ball is convex
    (a triangle cut by a disc), so the component is made of whole clipped
    triangles, joined across shared edges that meet the ball; it is found by a
    minimax Dijkstra search over the face adjacency graph (the radius at which
    a face joins the region is the largest edge distance on the best path).
    By default the search stops at sharp edges (ρ ≤ ρ^U is enforced); with
    ``allow_singular`` it crosses them and every face keeps its own normal.

Exact inner maximisation
    On one flat triangle, ζ_i(u, r) is concave in the in-face coordinates
    (the functional movement is affine in r, the normal is constant), so the
    maximum of ζ_i over triangle ∩ ball is found exactly: in closed form with a
    KKT certificate (:func:`~conegrasp.surfaces.facemax.face_max`; with face
    normals on Python floats, :meth:`MeshRegion._best_flat`), or as the small
    SOCP of :func:`~conegrasp.surfaces.plane.max_margin_affine` with the
    triangle's three edge half-planes where the certificate declines;
    :meth:`MeshRegion.best_placement` takes the best face. Faces are pruned by a supergradient upper bound. In ``smooth`` mode
    the normal varies over a face and ζ_i is no longer concave: the flat-
    normal SOCP optimum starts a local SLSQP solve with the Phong normal on
    that face (exact derivatives, :func:`conegrasp.cones.margin.margin_grad`), and
    the pruning bound adds L·max‖n − n_f‖ (ζ_i is L-Lipschitz in the normal,
    the deviation from the face normal n_f is largest at a corner), so it
    stays an upper bound. The per-face smooth maximum is then local, not
    certified (the perturbation is O(facet angle)).

Chart (for the paper's NLP, ``method="nlp"``)
    A :class:`MeshRegion` has ``dim = 3``: the parameters p are a point
    offset from r0, and r(p) is the closest point of the region's triangles
    to r0 + p, with the normal of that triangle. Points on the surface map to
    themselves, so placements found by sampling or by the exact per-face
    maximisation are reproduced exactly. Limits: the map is only piecewise
    smooth (dr/dp is the projection onto the face, onto an edge line or zero
    at a vertex; dn/dp = 0 with face normals, the Phong normal's Jacobian
    times dr/dp in ``smooth`` mode), so the
    NLP sees kinks at edges and zero gradient in the normal direction; a
    point exactly on an edge takes the normal of the lowest-numbered nearest
    triangle. The exact per-face maximiser therefore moves its answers a hair
    inside their face (:data:`FACE_NUDGE`) and *pins* them, so that
    ``evaluate`` returns exactly the face it optimised over.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from ...cones.kernels import compiled
from ...cones.models import tangent_frame
from ..base import Region
from .. import facejit
from ..drawing import clip_convex, fan
from ..plane import AffinePiece
from .bounds import SMOOTH_BOUND_SPLIT, FaceBounds
from .placement import (FACE_NUDGE, POLISH_FEAS_REL, SMOOTH_POLISH_FTOL, SMOOTH_POLISH_ITER,
                        FacePlacement)
from .sampling import IN_FACE_SLACK, RegionSampling

__all__ = ["MeshRegion", "FACE_NUDGE", "MESH_POLISH_ITERATIONS", "MESH_POLISH_ITERATIONS_FACES",
           "SMOOTH_POLISH_ITER", "SMOOTH_POLISH_FTOL", "SMOOTH_BOUND_SPLIT", "PIN_LIMIT",
           "IN_FACE_SLACK", "BARY_EDGE", "POLISH_FEAS_REL"]

MESH_POLISH_ITERATIONS = 60
"""SLSQP iterations of Algorithm 1's final polish on mesh regions with smooth normals
(``polish_iterations``): on a piecewise-linear chart SLSQP dithers at face edges, so a
polish that can gain nothing would run the full 300 of smooth charts; the gains a longer
polish makes are made within this budget (``experiments/polish_budget.py``)."""

MESH_POLISH_ITERATIONS_FACES = 30
"""The same budget with face normals, where the polish gains less
(``experiments/polish_budget.py``)."""

PIN_LIMIT = 100_000
"""Most exact maximisers a region remembers (see :meth:`MeshRegion._pin`)."""

BARY_EDGE = 1e-12
"""Barycentric weight at or below which a point of a triangle lies on the
opposite edge (or at a vertex) for the chart's Jacobian."""


class MeshRegion(FacePlacement, FaceBounds, RegionSampling, Region):
    """A region on a mesh: clipped triangles of the connected component.

    Built by :meth:`MeshSurface.region <conegrasp.surfaces.mesh.MeshSurface.region>`.

    Parameters
    ----------
    surface : MeshSurface
    center, normal : (3,) float
        Planned point r0 (on the surface) and the inward normal there.
    rho : float
        Ball radius (length units).
    faces : (k,) int
        Mesh faces of the connected component.
    center_face : int
        Mesh face holding r0.

    Attributes
    ----------
    faces : (k,) int
        Mesh faces meeting the region.
    dim : int
        3 (see the module docstring for the chart).
    """

    dim = 3
    surface_kind = "mesh"

    @property
    def polish_iterations(self) -> int:
        return MESH_POLISH_ITERATIONS if self.smooth else MESH_POLISH_ITERATIONS_FACES

    def __init__(self, surface, center, normal, rho: float, faces, center_face: int):
        self.surface = surface
        self.center = np.asarray(center, float)
        self.center_normal = np.asarray(normal, float)
        self.rho = float(rho)
        self.center_face = int(center_face)
        self.faces = np.asarray(faces, int)
        self.tris = surface.triangles[self.faces]            # (k, 3, 3)
        self.normals = surface.inward[self.faces]            # (k, 3)
        # the ball ∩ each face's plane: disc centre c_f and radius a_f
        h = np.einsum("ij,ij->i", self.center[None, :] - self.tris[:, 0], self.normals)
        self.disc_center = self.center[None, :] - h[:, None] * self.normals
        self.disc_radius = np.sqrt(np.maximum(self.rho ** 2 - h ** 2, 0.0))
        frames = [tangent_frame(n) for n in self.normals]
        self.frames = np.array([np.stack(fr, axis=1) for fr in frames])  # (k, 3, 2)
        # triangle edge half-planes in in-face coordinates: A p <= b
        P = np.matmul(self.tris - self.disc_center[:, None, :], self.frames)   # (k, 3, 2)
        A = np.empty((len(self.faces), 3, 2))
        for a_i in range(3):
            p0, p1, p2 = P[:, a_i], P[:, (a_i + 1) % 3], P[:, (a_i + 2) % 3]
            e = p1 - p0
            nrm = np.stack([e[:, 1], -e[:, 0]], axis=1)
            nrm[np.einsum("ij,ij->i", nrm, p2 - p0) > 0] *= -1.0
            A[:, a_i] = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
        b = np.einsum("kax,kax->ka", A, P)
        self.lin_A, self.lin_b, self.tri2d = list(A), list(b), list(P)
        self._A, self._b, self._tri2d = A, b, P       # the same, as (k, 3, 2), (k, 3), (k, 3, 2)
        self._cache = {}
        self._pinned = {}
        # smooth normals: m(p2) = mA p2 + mb (the barycentric blend of the corner normals is
        # affine in the in-face coordinates p2), n = m / ‖m‖
        self.smooth = surface.normal_mode == "smooth"
        Nc = surface.corner_normals[self.faces]                         # (k, 3, 3) corner × xyz
        M = np.concatenate([np.transpose(self._tri2d, (0, 2, 1)),
                            np.ones((len(self.faces), 1, 3))], axis=1)  # (k, 3, 3)
        W = np.linalg.inv(M)                                            # bary = W [p2; 1]
        self._mA = np.einsum("jcx,jcd->jxd", Nc, W[:, :, :2])           # (k, 3, 2)
        self._mb = np.einsum("jcx,jc->jx", Nc, W[:, :, 2])              # (k, 3)
        # largest distance of the smooth normal from the face normal over each face (attained
        # at a corner: the normals of a face form a spherical triangle inside a small cap)
        self.normal_dev = np.max(np.linalg.norm(Nc - self.normals[:, None, :], axis=2), axis=1)
        self._j0 = int(np.flatnonzero(self.faces == self.center_face)[0])
        self._split = None
        self._face_floats = {}      # per local face, its geometry as floats (_zeta_face)
        self._bound_geo = None
        self._flat = None           # the same as nested lists (its Python form)
        self._flat_np = None        # per local face, the data of the face loop (_best_flat)
        self._closest_np = None     # the arrays of _closest, for its compiled form
        self._pin_fixed = {}        # per local face, its normal and chart Jacobian (_pin)
        self._inner = {}            # per local face, a point inside triangle ∩ disc (_inner_point)
        self._pieces = {}           # per local face, its AffinePiece (face_piece)

    def face_piece(self, j: int) -> AffinePiece:
        """Local face j ∩ the ball as a flat piece: its disc (centre, in-face frame, flat
        normal, radius) cut by the triangle's edge half-planes (built once per face)."""
        piece = self._pieces.get(j)
        if piece is None:
            piece = self._pieces[j] = AffinePiece(
                self.disc_center[j], self.frames[j], self.normals[j], float(self.disc_radius[j]),
                self.lin_A[j], self.lin_b[j], frame=(self.frames[j][:, 0], self.frames[j][:, 1]))
        return piece

    # -- normals -------------------------------------------------------------

    def face_normal(self, j: int, p2):
        """Inward normal on local face j at in-face coordinates p2 and its Jacobian.

        Returns
        -------
        n : (3,) float
            Face normal (``faces`` mode) or Phong normal (``smooth`` mode).
        dn : (3, 2) float
            ∂n/∂p2 (zero in ``faces`` mode).
        """
        if not self.smooth:
            return self.normals[j].copy(), np.zeros((3, 2))
        m = self._mA[j] @ p2 + self._mb[j]
        nm = float(np.linalg.norm(m))
        n = m / nm
        return n, (np.eye(3) - np.outer(n, n)) @ self._mA[j] / nm

    def _normals_on_face(self, j: int, pts):
        """(k, 3) inward normals at points (k, 3) of local face j."""
        if not self.smooth:
            return np.repeat(self.normals[j][None, :], len(pts), axis=0)
        p2 = (pts - self.disc_center[j][None, :]) @ self.frames[j]
        m = p2 @ self._mA[j].T + self._mb[j][None, :]
        return m / np.linalg.norm(m, axis=1, keepdims=True)

    def _point_normal(self, j: int, r, dr):
        """Normal at point r of local face j and dn/dp for the chart Jacobian dr = dr/dp."""
        if not self.smooth:
            return self.normals[j].copy(), np.zeros((3, 3))
        n, dn2 = self.face_normal(j, self.frames[j].T @ (r - self.disc_center[j]))
        return n, dn2 @ self.frames[j].T @ dr

    # -- chart ---------------------------------------------------------------

    def initial(self):
        return np.zeros(3)

    def _closest_arrays(self):
        """The arrays of :meth:`_closest` for its compiled form (contiguous, built once)."""
        if self._closest_np is None:
            self._closest_np = tuple(np.ascontiguousarray(a, dtype=float) for a in (
                self.disc_center, self.normals, self.frames, self._A, self._b, self._tri2d))
        return self._closest_np

    def _closest(self, q):
        """Closest point of the region's triangles to q: (local face index, point).

        Fast exact path: if q projects into some triangle at a distance not
        larger than a lower bound of its distance to every other triangle
        (plane distance and distance past the nearest edge line), that
        projection is the closest point. Otherwise every triangle's nearest
        point is computed in its plane (:meth:`_closest_in_planes`).
        """
        rel = q[None, :] - self.disc_center                      # (k, 3)
        h = np.einsum("ij,ij->i", rel, self.normals)
        p2 = np.einsum("ij,ijk->ik", rel, self.frames)           # (k, 2)
        out = np.max(np.einsum("ijk,ik->ij", self._A, p2) - self._b, axis=1)
        inside = out <= IN_FACE_SLACK
        ah = np.abs(h)
        # a triangle lies in its plane, inside the half-plane of each edge (unit rows of A):
        # no point of it is nearer to q than √(h² + (distance past the farthest edge line)²)
        lb = np.sqrt(h * h + np.maximum(out, 0.0) ** 2)
        if np.any(inside):
            j = int(np.flatnonzero(inside)[np.argmin(ah[inside])])
            if ah[j] <= np.min(lb[~inside], initial=math.inf):
                return j, q - h[j] * self.normals[j]
        return self._closest_in_planes(h, p2, inside)

    def _closest_in_planes(self, h, p2, inside):
        """The exact closest point of every triangle, from q's plane distances h (k,) and
        in-face coordinates p2 (k, 2): a triangle is planar, so its nearest point to q is
        the nearest point of its 2-D triangle to p2 (p2 itself inside; else on an edge),
        at distance √(h² + d₂²). The nearest triangle wins (ties: the lowest index)."""
        P = self._tri2d                                         # (k, 3, 2)
        a, e = P, np.roll(P, -1, axis=1) - P                    # edge k: a_k + t e_k
        L2 = np.einsum("kvx,kvx->kv", e, e)
        t = np.clip(np.einsum("kvx,kvx->kv", p2[:, None, :] - a, e)
                    / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
        c = a + t[..., None] * e                                # nearest point of each edge
        d2 = np.einsum("kvx,kvx->kv", p2[:, None, :] - c, p2[:, None, :] - c)
        v = np.argmin(d2, axis=1)
        k = np.arange(len(P))
        near = np.where(inside[:, None], p2, c[k, v])           # (k, 2)
        dist2 = h * h + np.where(inside, 0.0, d2[k, v])
        j = int(np.argmin(dist2))
        return j, self.disc_center[j] + self.frames[j] @ near[j]

    def _pin(self, p, r, j: int):
        """Make evaluate(p) answer the point r on local face j (exact maximisers
        may lie on an edge, where the nearest face is ambiguous). With face normals
        the normal and the chart Jacobian of face j are constant, built once per face
        (evaluate hands out copies)."""
        fixed = None if self.smooth else self._pin_fixed.get(j)
        if fixed is None:
            nf = self.normals[j]
            dr = np.eye(3) - np.outer(nf, nf)
            n, dn = self._point_normal(j, np.asarray(r, float), dr)
            fixed = (n, dr, dn)
            if not self.smooth:
                self._pin_fixed[j] = fixed
        if len(self._pinned) > PIN_LIMIT:
            self._pinned.clear()
        self._pinned[np.asarray(p, float).tobytes()] = (np.asarray(r, float), *fixed)

    def evaluate(self, p):
        p = np.asarray(p, float)
        key = p.tobytes()
        hit = self._pinned.get(key) or self._cache.get(key)
        if hit is None:
            hit = self._evaluate(p)
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[key] = hit
        r, n, dr, dn = hit
        return r.copy(), n.copy(), dr.copy(), dn.copy()

    def _evaluate(self, p):
        q = self.center + p
        if not np.any(p):
            nf = self.normals[self._j0]
            dr = np.eye(3) - np.outer(nf, nf)
            _, dn = self._point_normal(self._j0, self.center, dr)
            return self.center.copy(), self.center_normal.copy(), dr, dn
        if compiled():   # the compiled chart; the numpy one below is its reference
            j, r = facejit.closest(q, *self._closest_arrays())
            bary = facejit.barycentric(self.tris[j], r)
        else:
            j, r = self._closest(q)
            bary = trimesh.triangles.points_to_barycentric(self.tris[j][None], r[None])[0]
        n = self.normals[j]
        inside = bary > BARY_EDGE
        if np.all(inside):
            dr = np.eye(3) - np.outer(n, n)
        elif np.sum(inside) == 2:  # on the edge opposite the vertex with zero weight
            idx = np.flatnonzero(inside)
            t = self.tris[j][idx[1]] - self.tris[j][idx[0]]
            t /= np.linalg.norm(t)
            dr = np.outer(t, t)
        else:
            dr = np.zeros((3, 3))
        n, dn = self._point_normal(j, r, dr)
        return r, n, dr, dn

    # -- drawing -------------------------------------------------------------

    def triangulation(self, lift: float = 0.0, k: int = 48) -> np.ndarray:
        """The region, exactly: on each face, the triangle cut by the disc ball ∩ face plane
        (the disc drawn as a ``k``-gon), moved ``lift`` out of the surface."""
        t = np.linspace(0.0, 2 * np.pi, k, endpoint=False)
        unit = np.stack([np.cos(t), np.sin(t)], axis=1)
        tris = []
        for j in range(len(self.faces)):
            c, rad, F = self.disc_center[j], float(self.disc_radius[j]), self.frames[j]  # F: (3, 2)
            if rad <= 0:
                continue
            V2 = (self.tris[j] - c) @ F
            if ((V2[1, 0] - V2[0, 0]) * (V2[2, 1] - V2[0, 1])
                    - (V2[1, 1] - V2[0, 1]) * (V2[2, 0] - V2[0, 0])) < 0:
                V2 = V2[::-1]
            poly = clip_convex(rad * unit, V2)
            if len(poly) < 3:
                continue
            P = c + poly @ F.T - lift * self.normals[j]
            tris.append(fan(P))
        return np.concatenate(tris) if tris else np.zeros((0, 3, 3))

    def bounds(self):
        # unbounded: the ball constraint ρ² − ‖r(p) − r0‖² ≥ 0 keeps p in place, and box
        # bounds make SLSQP markedly slower
        return [(None, None)] * 3
