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

from ...cones.margin import cone_law_partials, point_margin
from ...cones.models import TYPE_CODES, ContactType, tangent_frame
from ...numerics import cross
from ..base import Region
from ...cones.kernels import compiled, pure
from .. import facejit
from ..facemax import STATS as FACE_STATS
from ..plane import AffinePiece, max_margin_affine
from .boundary import boundary_max, piece_corners

FACE_NUDGE = 1e-9
"""Relative distance (times the region radius) by which exact maximisers on a
face edge are moved into their face, so that the chart picks that face's
normal."""

MESH_POLISH_ITERATIONS = 60
"""SLSQP iterations of Algorithm 1's final polish on mesh regions with smooth normals
(``polish_iterations``). On 10 two-finger problems on a 2,048-face capsule
(experiments/polish_budget.py) every gain a 300-iteration polish made was made within 60 (to
1e-11 of the grasp's size), while a polish that could gain nothing ran the 300 (piecewise-linear
chart: SLSQP dithers at face edges). With smooth normals on the 81,920-face ellipsoid of
experiments/bench_mesh_scaling.py 30 iterations keep only three quarters of the gain."""

MESH_POLISH_ITERATIONS_FACES = 30
"""The same budget with face normals: on those capsule problems (face normals) 30 iterations
lose at most 1e-10 of the grasp's size against 300, in half the time of 60; on the ellipsoids
of experiments/bench_mesh_scaling.py the polish gains nothing there at any budget."""

SMOOTH_POLISH_ITER = 50
"""SLSQP iterations of the per-face polish of ζ_i with interpolated normals."""

SMOOTH_POLISH_FTOL = 1e-10
"""SLSQP ``ftol`` of that polish (an absolute tolerance on ζ_i, far below the decision
bands; 1e-13 before, for the same ζ* to six digits on experiments/bench_mesh_scaling.py)."""

SMOOTH_BOUND_SPLIT = 4
"""Before a face is polished with interpolated normals, its bound is refined on the
``SMOOTH_BOUND_SPLIT²`` sub-triangles of a regular split (:meth:`MeshRegion._split_bounds`):
each sub-triangle's own reference normal makes the normal-change term about
``SMOOTH_BOUND_SPLIT`` times smaller, so fewer faces need the polish (4: 2,533 -> 1,298
polishes on the 81,920-face ellipsoid of experiments/bench_mesh_scaling.py; 6 and 8 gain
another 8% and 13% for 2.3x and 4x the bound's work)."""

PIN_LIMIT = 100_000
"""Most exact maximisers a region remembers (see :meth:`MeshRegion._pin`)."""

IN_FACE_SLACK = 1e-12
"""Absolute slack (length units) of the edge half-planes A p ≤ b of a triangle in
its in-face coordinates: a point within it of an edge line counts as inside."""

BARY_EDGE = 1e-12
"""Barycentric weight at or below which a point of a triangle lies on the
opposite edge (or at a vertex) for the chart's Jacobian."""

POLISH_FEAS_REL = 1e-9
"""A polished smooth-mode maximiser is kept only if it satisfies its face's edge
half-planes and the disc within this relative slack; otherwise the flat optimum is."""

def _split_weights(n: int) -> np.ndarray:
    """(n², 3, 3) barycentric weights of the corners of the n² sub-triangles of a
    regular split of a triangle (sub-corner = weights @ corners)."""
    def w(i, k):
        return np.array([n - i - k, i, k], float) / n
    tris = []
    for i in range(n):
        for k in range(n - i):
            tris.append([w(i, k), w(i + 1, k), w(i, k + 1)])
            if i + k <= n - 2:
                tris.append([w(i + 1, k), w(i + 1, k + 1), w(i, k + 1)])
    return np.array(tris)


_SPLIT = _split_weights(SMOOTH_BOUND_SPLIT)


def _flat_supergradient(ctype: ContactType, mu: float, mu_s: float, phi, delta, n, D):
    """ζ_i with the fixed normals n at movements δ, and a supergradient in the in-face
    coordinates p2 (``D`` = dδ/dp2, shape (..., 2, 3)); leading axes broadcast.

    With a fixed normal n, d_s = nᵀφ does not depend on p2, ∂d_n/∂p2 = Dᵀn and
    ∂d_t/∂p2 = Dᵀ(δ − d_n n)/d_t, so ∂ζ/∂p2 = ∂d_n/∂p2 + (∂ζ/∂d_t) ∂d_t/∂p2
    (:func:`~conegrasp.cones.margin.cone_law_partials`). At d_t = 0 the second
    term is dropped (0 is a supergradient of −μ d_t there).

    Returns
    -------
    zeta, g, d_n, d_t
    """
    dn = np.einsum("...j,...j->...", delta, n)
    tv = delta - dn[..., None] * n                                           # tangential δ
    dt = np.linalg.norm(tv, axis=-1)
    zeta, dz_dt, _ = cone_law_partials(TYPE_CODES[ctype], dn, dt, n @ phi, mu, mu_s)
    w = np.where(dt > 0, dz_dt / np.where(dt > 0, dt, 1.0), 0.0)           # ∂ζ/∂d_t / d_t
    g = np.einsum("...kj,...j->...k", D, n) + w[..., None] * np.einsum("...kj,...j->...k", D, tv)
    return zeta, g, dn, dt


def _normal_change(ctype: ContactType, mu: float, mu_s: float, dn, dt, dnorm, reach,
                   phi_norm: float, e):
    """Upper bound of how much ζ_i changes on a piece when its normal moves from a
    reference n to any n' with ‖n' − n‖ ≤ e.

    Every cone law is ζ_i = d_n − h(d_t, d_s) with h Lipschitz (μ in d_t, μ_s in
    d_s), so the change is at most
    |Δd_n| + μ|Δd_t| + μ_s|Δd_s| ≤ (|d_n| e/2 + d_t) e + μ ‖δ‖ e + μ_s ‖φ‖ e
    (|δ·Δn| = |d_n (n·n' − 1) + t·n'|, 1 − n·n' = e²/2, |t·n'| ≤ d_t e; the two
    tangent projectors differ by sin θ ≤ e in norm). ``dn``, ``dt`` and ``dnorm``
    (‖δ‖) are taken at one point of the piece; ``reach`` = ‖φ‖ × the piece's
    distance from it bounds how much each of them moves over the piece.
    """
    lip = (np.abs(dn) + reach) * 0.5 * e + (dt + reach)
    if ctype is not ContactType.FPC:
        lip = lip + mu * (dnorm + reach) + (mu_s * phi_norm if ctype.is_soft else 0.0)
    return lip * e


class MeshRegion(Region):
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

    def bounds(self):
        # unbounded: the ball constraint ρ² − ‖r(p) − r0‖² ≥ 0 keeps p in place, and box
        # bounds make SLSQP markedly slower
        return [(None, None)] * 3

    # -- sampling ------------------------------------------------------------

    def _in_triangle(self, j, pts2d):
        return np.all(pts2d @ self.lin_A[j].T <= self.lin_b[j][None, :] + IN_FACE_SLACK, axis=1)

    def sample_points(self, k: int, rng, boundary_fraction: float = 0.5,
                      return_normals: bool = False):
        """(k, 3) points of the region: uniform by area, plus its rim.

        With ``return_normals`` also the (k, 3) inward normals of their faces.

        ``round(k * boundary_fraction)`` points lie on the rim ‖r − r0‖ = ρ
        (uniform by arc length), the rest are uniform by area. Each face's
        disc (plane ∩ ball) is sampled at the same density and points outside
        the triangle are rejected, so the union is uniform.
        """
        rng = np.random.default_rng(rng)
        if k <= 0 or self.rho == 0:
            pts = np.repeat(self.center[None, :], max(k, 0), axis=0)
            nrm = np.repeat(self.center_normal[None, :], max(k, 0), axis=0)
            return (pts, nrm) if return_normals else pts
        k_b = int(round(k * boundary_fraction))
        k_a = k - k_b
        out, out_n = [], []
        for kk, rim in ((k_a, False), (k_b, True)):
            if kk == 0:
                continue
            meas = (2 * math.pi * self.disc_radius) if rim else (math.pi * self.disc_radius ** 2)
            total = float(np.sum(meas))
            if total <= 0:
                out.append(np.repeat(self.center[None, :], kk, axis=0))
                out_n.append(np.repeat(self.center_normal[None, :], kk, axis=0))
                continue
            got, got_n = [], []
            lam = 2.0 * kk / total
            for _ in range(20):
                for j in range(len(self.faces)):
                    cnt = rng.poisson(lam * meas[j])
                    if cnt == 0:
                        continue
                    ang = 2 * math.pi * rng.random(cnt)
                    rad = self.disc_radius[j] * (np.ones(cnt) if rim else np.sqrt(rng.random(cnt)))
                    p2 = np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)
                    ok = self._in_triangle(j, p2)
                    if np.any(ok):
                        pts_j = self.disc_center[j] + p2[ok] @ self.frames[j].T
                        got.append(pts_j)
                        got_n.append(self._normals_on_face(j, pts_j))
                if got and sum(len(g) for g in got) >= kk:
                    break
                lam *= 2.0
            if got:
                pts, nrm = np.vstack(got), np.vstack(got_n)
            else:
                pts = np.repeat(self.center[None, :], kk, axis=0)
                nrm = np.repeat(self.center_normal[None, :], kk, axis=0)
            idx = rng.permutation(len(pts))[:kk]
            pts, nrm = pts[idx], nrm[idx]
            if len(pts) < kk:
                pts = np.vstack([pts, np.repeat(self.center[None, :], kk - len(pts), axis=0)])
                nrm = np.vstack([nrm, np.repeat(self.center_normal[None, :], kk - len(nrm), axis=0)])
            out.append(pts); out_n.append(nrm)
        pts, nrm = np.vstack(out), np.vstack(out_n)
        return (pts, nrm) if return_normals else pts

    def sample(self, k, rng):
        """(k, 3) chart parameters of points spread over the region, rim included."""
        return self.sample_points(k, rng) - self.center[None, :]

    def sample_placements(self, k, rng):
        """Chart parameters, points and normals of k points (:meth:`sample_points`,
        whose normals come with the samples)."""
        pts, nrm = self.sample_points(k, rng, return_normals=True)
        return pts - self.center[None, :], pts, nrm

    # -- exact inner maximisation -------------------------------------------

    def _face_bounds(self, u, ctype: ContactType, mu: float, mu_s: float,
                     smooth: bool | None = None) -> np.ndarray:
        """(k,) upper bounds of ζ_i(u, ·) over each face's piece: the flat bound of
        :meth:`_face_bound_parts`, plus its normal-change term with smooth normals
        (``smooth``: default the region's mode; False gives the flat bound)."""
        flat, change = self._face_bound_parts(u, ctype, mu, mu_s,
                                              self.smooth if smooth is None else smooth)
        return flat if change is None else flat + change

    def _face_bound_parts(self, u, ctype: ContactType, mu: float, mu_s: float, smooth: bool):
        """((k,) flat bounds, (k,) normal-change terms or None): supergradient bounds of
        ζ_i(u, ·) over each face's piece with the face's flat normal, and (``smooth``)
        how much the smooth normal can add to them.

        ζ_i is concave on each face's plane, so its linearisation at any point
        of the plane bounds it above. Two bounds are taken and the smaller
        kept: at the disc centre c_f over the disc (ζ + ‖g‖ a_f), and at the
        triangle's centroid over the triangle (ζ + max over the three corners
        of g·(v − centroid)) — the second is what makes pruning work on fine
        meshes, where a face is much smaller than the disc.
        """
        u = np.asarray(u, float)
        eps, phi = u[:3], u[3:]
        X, rel, R_tri = self._bound_geometry()
        # both linearisation points of every face in one pass: [disc centres, centroids]
        delta = eps + cross(phi, X)                                              # (2, k, 3)
        D = cross(phi[None, None, :], np.transpose(self.frames, (0, 2, 1)))      # (k, 2, 3)
        zeta, g, dn, dt = _flat_supergradient(ctype, mu, mu_s, phi, delta, self.normals, D)
        bound_disc = zeta[0] + np.linalg.norm(g[0], axis=1) * self.disc_radius
        bound_tri = zeta[1] + np.max(np.einsum("kvj,kj->kv", rel, g[1]), axis=1)
        use_tri = bound_tri < bound_disc
        bound = np.where(use_tri, bound_tri, bound_disc)
        if not smooth:
            return bound, None
        # the smooth normal n' of a face is within normal_dev of its flat normal
        # (_normal_change), with d_n, d_t, ‖δ‖ taken where the bound was linearised
        d0 = np.where(use_tri[:, None], delta[1], delta[0])
        reach = np.linalg.norm(phi) * np.where(use_tri, R_tri, self.disc_radius)
        return bound, _normal_change(ctype, mu, mu_s, np.where(use_tri, dn[1], dn[0]),
                                     np.where(use_tri, dt[1], dt[0]), np.linalg.norm(d0, axis=1),
                                     reach, np.linalg.norm(phi), self.normal_dev)

    def _bound_geometry(self):
        """The linearisation points of :meth:`_face_bound_parts`, built on first use:
        X (2, k, 3) the disc centres and the triangles' centroids, the corners relative
        to the centroid (k, 3, 2) in-face, and the largest corner distance (k,)."""
        if self._bound_geo is None:
            P = self._tri2d                                                      # (k, 3, 2)
            p0 = P.mean(axis=1)                                                  # (k, 2)
            x_t = self.disc_center + np.einsum("kij,kj->ki", self.frames, p0)
            rel = P - p0[:, None, :]
            self._bound_geo = (np.stack([self.disc_center, x_t]), rel,
                               np.max(np.linalg.norm(rel, axis=2), axis=1))
        return self._bound_geo

    def _split_geometry(self):
        """Per face and sub-triangle (:data:`SMOOTH_BOUND_SPLIT`), built on first use:
        centroid s (in-face), its point x, its smooth normal n_S, the largest corner
        distance e_S of the smooth normal from n_S, and the corners relative to s."""
        if self._split is None:
            V = np.einsum("svc,kcx->ksvx", _SPLIT, self._tri2d)              # (k, m, 3, 2)
            s0 = V.mean(axis=2)                                                # (k, m, 2)

            def nrm(p):   # smooth normal at in-face points p (k, ..., 2)
                m = (np.einsum("kxd,k...d->k...x", self._mA, p)
                     + self._mb.reshape((len(p),) + (1,) * (p.ndim - 2) + (3,)))
                return m / np.linalg.norm(m, axis=-1, keepdims=True)
            n = nrm(s0)
            e = np.max(np.linalg.norm(nrm(V) - n[:, :, None, :], axis=3), axis=2)
            x = self.disc_center[:, None, :] + np.einsum("kjx,kmx->kmj", self.frames, s0)
            rel = V - s0[:, :, None, :]
            self._split = (s0, x, n, e, rel, np.max(np.linalg.norm(rel, axis=3), axis=2))
        return self._split

    def _split_bounds(self, u, ctype: ContactType, mu: float, mu_s: float) -> np.ndarray:
        """(k,) upper bounds of the smooth-normal ζ_i over each face ∩ disc, finer than
        :meth:`_face_bounds`.

        Each face is split into sub-triangles S (:data:`SMOOTH_BOUND_SPLIT`). On
        each, with its reference normal n_S (the smooth normal at its centroid
        s), ζ_i(x, n_S) is concave on the face's plane, so ζ_i(s) + g·(p − s)
        bounds it (g a supergradient, p over S and over the disc); the smooth
        normal n' differs from n_S by at most e_S, the largest corner distance
        (the normals of S form a spherical triangle in a small cap), and the
        change of ζ_i with the normal is bounded as in :meth:`_face_bounds`
        with e_S in place of the face's normal deviation.
        """
        s0, x, n, e, rel, R = self._split_geometry()
        eps, phi = u[:3], u[3:]
        delta = eps + cross(phi, x)                                        # (k, m, 3)
        D = cross(phi, np.transpose(self.frames, (0, 2, 1)))[:, None]      # (k, 1, 2, 3)
        zeta, g, dn, dt = _flat_supergradient(ctype, mu, mu_s, phi, delta, n, D)  # g (k, m, 2)
        lin_tri = np.max(np.einsum("kmvx,kmx->kmv", rel, g), axis=2)
        lin_disc = (-np.einsum("kmx,kmx->km", g, s0)
                    + np.linalg.norm(g, axis=2) * self.disc_radius[:, None])
        change = _normal_change(ctype, mu, mu_s, dn, dt, np.linalg.norm(delta, axis=2),
                                np.linalg.norm(phi) * R, np.linalg.norm(phi), e)
        return np.max(zeta + np.minimum(lin_tri, lin_disc) + change, axis=1)

    def _zeta_grad_at(self, u, ctype: ContactType, mu: float, mu_s: float, p2):
        """ζ_i with each face's flat normal at in-face points p2 (k, 2), a supergradient
        in p2 (k, 2) (:func:`_flat_supergradient`) and the movement δ (k, 3) there."""
        eps, phi = u[:3], u[3:]
        x = self.disc_center + np.einsum("kij,kj->ki", self.frames, p2)
        delta = eps[None, :] + cross(phi[None, :], x)                         # (k, 3)
        D = cross(phi[None, None, :], np.transpose(self.frames, (0, 2, 1)))    # (k, 2, 3)
        zeta, g, _, _ = _flat_supergradient(ctype, mu, mu_s, phi, delta, self.normals, D)
        return zeta, g, delta

    def _inner_point(self, j: int):
        """A point strictly inside triangle j ∩ its disc (in-face coordinates, Python floats),
        built on first use: the triangle's nearest point to the disc centre, moved towards the
        centroid as far as the disc keeps it halfway between that point's radius and the rim.
        (Neither the centroid nor the disc centre will do: the first may lie outside the disc,
        the second outside the triangle.)"""
        hit = self._inner.get(j)
        if hit is not None:
            return hit
        (v0x, v0y), (v1x, v1y), (v2x, v2y) = self.tri2d[j].tolist()
        gx, gy = (v0x + v1x + v2x) / 3.0, (v0y + v1y + v2y) / 3.0
        a = float(self.disc_radius[j])
        # nearest point of the triangle to the origin (the disc centre)
        rows = list(zip(self.lin_A[j].tolist(), self.lin_b[j].tolist()))
        if all(bb >= 0.0 for _, bb in rows):          # the disc centre is in the triangle
            cx, cy = 0.0, 0.0
        else:
            best = (math.inf, 0.0, 0.0)
            for (px, py), (qx, qy) in (((v0x, v0y), (v1x, v1y)), ((v1x, v1y), (v2x, v2y)),
                                       ((v2x, v2y), (v0x, v0y))):
                ex, ey = qx - px, qy - py
                L2 = ex * ex + ey * ey
                t = min(max(-(px * ex + py * ey) / L2, 0.0), 1.0) if L2 > 0 else 0.0
                x, y = px + t * ex, py + t * ey
                d = x * x + y * y
                if d < best[0]:
                    best = (d, x, y)
            _, cx, cy = best
        dc = math.hypot(cx, cy)
        target = 0.5 * (dc + a)             # keep the point this far from the disc centre
        # the largest s ≤ 1 with ‖(1 − s) c + s g‖ ≤ target (convex in s: bisection)
        lo, hi = 0.0, 1.0
        if math.hypot(gx, gy) > target:
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                if math.hypot(cx + mid * (gx - cx), cy + mid * (gy - cy)) <= target:
                    lo = mid
                else:
                    hi = mid
            s = lo
        else:
            s = 1.0
        hit = self._inner[j] = (cx + s * (gx - cx), cy + s * (gy - cy))
        return hit

    def _into_face(self, j: int, p2, slack: float):
        """The point nearest p2 on the segment from p2 to :meth:`_inner_point` where every
        edge of triangle j holds with ``slack`` and the disc holds (the maximiser may sit on
        or a hair outside an edge; the chart must then give this face's normal). The set is
        convex and holds the inner point (when the piece is wider than the slack), so the
        first such point on the segment is the largest of each constraint's entry point."""
        ix, iy = self._inner_point(j)
        x, y = pure(facejit.into_face)(float(p2[0]), float(p2[1]), ix, iy,
                                       float(self.disc_radius[j]), self._flat_lists()[3][j],
                                       slack)
        return np.array([x, y])

    def _zeta_face(self, u, ctype, mu, mu_s, j: int, p2):
        """ζ_i and its gradient in the in-face coordinates p2 of local face j (smooth normal).

        The smooth polish's inner loop, so it is written on Python floats: the
        same formulas as :meth:`face_normal` and :func:`margin_grad` (δ = ε + φ × r,
        n = m/‖m‖ with m = M p2 + m0, the gradient F^T ∇_r ζ + (∂n/∂p2)^T ∇_n ζ),
        which a test compares it with.
        """
        data = self._face_floats.get(j)
        if data is None:
            data = self._face_floats[j] = (tuple(self.disc_center[j].tolist()),
                                           tuple(self.frames[j].ravel().tolist()),
                                           tuple(self._mA[j].ravel().tolist()),
                                           tuple(self._mb[j].tolist()))
        (c0, c1, c2), (F00, F01, F10, F11, F20, F21), (M00, M01, M10, M11, M20, M21), \
            (b0, b1, b2) = data
        e0, e1, e2, f0, f1, f2 = u.tolist() if isinstance(u, np.ndarray) else u
        x, y = float(p2[0]), float(p2[1])
        rx, ry, rz = c0 + F00 * x + F01 * y, c1 + F10 * x + F11 * y, c2 + F20 * x + F21 * y
        mx, my, mz = M00 * x + M01 * y + b0, M10 * x + M11 * y + b1, M20 * x + M21 * y + b2
        nm = math.sqrt(mx * mx + my * my + mz * mz)
        nx, ny, nz = mx / nm, my / nm, mz / nm
        dx, dy, dz = e0 + f1 * rz - f2 * ry, e1 + f2 * rx - f0 * rz, e2 + f0 * ry - f1 * rx
        d_n = nx * dx + ny * dy + nz * dz
        tx, ty, tz = dx - d_n * nx, dy - d_n * ny, dz - d_n * nz
        d_t = math.sqrt(tx * tx + ty * ty + tz * tz)
        d_s = nx * f0 + ny * f1 + nz * f2
        z, a, bb = cone_law_partials(TYPE_CODES[ctype], d_n, d_t, d_s, mu, mu_s)
        if d_t > 0:
            tx, ty, tz = tx / d_t, ty / d_t, tz / d_t
        else:
            tx = ty = tz = 0.0
        gx, gy, gz = nx + a * tx, ny + a * ty, nz + a * tz              # ∇_δ ζ
        hx = dx - a * d_n * tx + bb * f0                                 # ∇_n ζ
        hy = dy - a * d_n * ty + bb * f1
        hz = dz - a * d_n * tz + bb * f2
        rgx, rgy, rgz = gy * f2 - gz * f1, gz * f0 - gx * f2, gx * f1 - gy * f0   # ∇_r ζ
        k = nx * hx + ny * hy + nz * hz                                  # (I − n nᵀ) ∇_n ζ / ‖m‖
        wx, wy, wz = (hx - k * nx) / nm, (hy - k * ny) / nm, (hz - k * nz) / nm
        return float(z), np.array([F00 * rgx + F10 * rgy + F20 * rgz + M00 * wx + M10 * wy + M20 * wz,
                                   F01 * rgx + F11 * rgy + F21 * rgz + M01 * wx + M11 * wy + M21 * wz])

    def _polish_smooth(self, u, ctype, mu, mu_s, j: int, p2):
        """Local max of ζ_i with the interpolated normal over triangle j ∩ disc, from p2.

        ``p2`` is the exact maximiser with the face's flat normal (a concave
        problem); with the Phong normal ζ_i is a small perturbation of it on
        one face, so a local solve from there is taken as the face's maximum:
        :func:`~conegrasp.surfaces.mesh.boundary.boundary_max` along the
        boundary if it ends at a KKT point, else SLSQP. Returns the better of
        start and polished point.
        """
        from scipy.optimize import minimize

        u = np.asarray(u, float)
        A, b, a2 = self.lin_A[j], self.lin_b[j], float(self.disc_radius[j]) ** 2
        z0 = self._zeta_face(u, ctype, mu, mu_s, j, p2)[0]
        # the flat maximiser is nearly always on the piece's boundary, and so is the smooth
        # one: follow the boundary, and keep the answer if it is a KKT point
        def f(x):
            return self._zeta_face(u, ctype, mu, mu_s, j, x)
        fast = boundary_max(f, A, b, math.sqrt(a2), p2)
        best_p, best_z = p2, z0              # the best point seen; SLSQP starts from start
        start = p2
        if fast is not None and fast.z > best_z:
            best_p, best_z = fast.p, fast.z
            start = fast.p
        if fast is not None and fast.ok:
            # the smooth ζ_i need not be concave on a coarse face: a corner of the piece
            # (where a start from the flat maximiser rarely looks) may hold a higher maximum
            corners = piece_corners(A, b, math.sqrt(a2))
            zc = [f(c)[0] for c in corners]
            if not zc or max(zc) <= best_z:
                return best_p
            c = corners[int(np.argmax(zc))]
            other = boundary_max(f, A, b, math.sqrt(a2), c)
            if other is not None and other.ok:
                return other.p if other.z > best_z else best_p
            start = c

        def fun(x):
            z, g = self._zeta_face(u, ctype, mu, mu_s, j, x)
            return -z, -g

        cons = [{"type": "ineq", "fun": lambda x: b - A @ x, "jac": lambda x: -A},
                {"type": "ineq", "fun": lambda x: np.array([a2 - x @ x]),
                 "jac": lambda x: -2.0 * x[None, :]}]
        try:
            res = minimize(fun, np.asarray(start, float), jac=True, method="SLSQP",
                           constraints=cons,
                           options={"maxiter": SMOOTH_POLISH_ITER, "ftol": SMOOTH_POLISH_FTOL})
        except (ValueError, np.linalg.LinAlgError):
            return best_p
        x = res.x
        scale = math.sqrt(a2) + 1.0
        if (not np.all(np.isfinite(x)) or np.any(A @ x - b > POLISH_FEAS_REL * scale)
                or x @ x > a2 * (1 + POLISH_FEAS_REL) + 1e-18):
            return best_p
        return x if -res.fun > best_z else best_p

    def _flat_arrays(self):
        """Per local face, the data of the face loop (:func:`conegrasp.surfaces.facejit.best_flat`),
        as arrays (built on first use): the vectors whose products with the twist
        u = [ε; φ] give the margin's coefficients at the disc centre c, the face's (n, o, t),
        the disc radius, the edge half-planes (a0, a1, b), the centroid (in-face), the
        corners relative to it, the inner point, the disc centre and the in-face frame; and
        the region's centre with its normal.

        With (o, t, n) right-handed (n = o × t, as tangent_frame makes them): d_n =
        u·[n; c×n], o·δ = u·[o; c×o], t·δ = u·[t; c×t], d_s = φ·n, and in the in-face
        coordinates ∂d_n/∂p = (−φ·t, φ·o), ∂(o·δ, t·δ)/∂p = φ·n [[0, −1], [1, 0]]."""
        if self._flat_np is None:
            _, rel, _ = self._bound_geometry()
            c, n = self.disc_center, self.normals
            o, t = self.frames[:, :, 0], self.frames[:, :, 1]
            rows = np.stack([np.concatenate([v, cross(c, v)], axis=1) for v in (n, o, t)], axis=1)
            F = len(self.faces)
            inner = np.array([self._inner_point(j) if self.disc_radius[j] > 0 else (0.0, 0.0)
                              for j in range(F)], float).reshape(F, 2)
            arrays = (rows, np.stack([n, o, t], axis=1), self.disc_radius,
                      np.concatenate([self._A, self._b[:, :, None]], axis=2),
                      self._tri2d.mean(axis=1), rel, inner, self.disc_center, self.frames,
                      np.concatenate([self.center, self.center_normal]))
            self._flat_np = tuple(np.ascontiguousarray(a, dtype=float) for a in arrays)
        return self._flat_np

    def _flat_lists(self):
        """:meth:`_flat_arrays` as nested lists of floats, for the face loop's Python form."""
        if self._flat is None:
            self._flat = tuple(a.tolist() for a in self._flat_arrays())
        return self._flat

    def _best_flat(self, u, ctype: ContactType, mu: float, mu_s: float, best, nudge):
        """:meth:`best_placement` with face normals and a point or elliptic soft contact:
        the face loop :func:`conegrasp.surfaces.facejit.best_flat` (compiled, or on Python
        floats: regions are a handful of faces, where numpy's per-call cost on (k, 3) arrays
        would dominate).

        Per face: the coefficients of ζ_i(p) = a + g·p − √(‖Wp + c‖² + σ²) in its in-face
        coordinates (:meth:`_flat_arrays`; W = μ φ·n times a quarter turn), the same two
        supergradient bounds as :meth:`_face_bound_parts` (at the disc centre over the disc,
        at the centroid over the triangle; the smaller) to order and prune the faces, and
        the face maximum in closed form (:func:`~conegrasp.surfaces.facemax.face_max`,
        certified by its KKT check). Where a face's closed form declines, the whole
        placement is retried by the numpy/SOCP reference :meth:`_best_by_bounds`. ``best``
        is the (p, ζ) to beat; None for the region's centre."""
        code = TYPE_CODES[ctype]
        if compiled():
            status, j, z, rx, ry, rz, closed, zc = facejit.best_flat(
                code, u, float(mu), float(mu_s), math.nan if best is None else float(best[1]),
                float(nudge), self._flat_arrays())
        else:
            status, j, z, rx, ry, rz, closed, zc = pure(facejit.best_flat)(
                code, u.tolist(), float(mu), float(mu_s),
                math.nan if best is None else float(best[1]), float(nudge), self._flat_lists())
        FACE_STATS["closed_form"] += closed
        if best is None:
            best = (np.zeros(3), zc)
        if status != 0:
            return self._best_by_bounds(u, ctype, mu, mu_s, best, nudge)
        if j < 0:
            return best
        r = np.array([rx, ry, rz])
        p = r - self.center
        # pinned: evaluate(p) answers r with this face's normal, the point and normal the
        # margin is taken at here
        self._pin(p, r, j)
        return p, z

    def best_placement(self, u, ctype: ContactType, mu: float, mu_s: float, p_start=None):
        """max over r ∈ R of ζ_i(u, r): exact maximum per clipped triangle, best face.

        With face normals and an FPC, PCwF or SFCe contact, :meth:`_best_flat` (the face
        loop kernel, closed form per face); otherwise :meth:`_best_by_bounds`. Both visit the
        faces best bound first and stop once no bound beats the best value found.

        Returns
        -------
        p : (3,) float
            Chart parameters (r − r0) of the maximiser.
        zeta : float
        """
        if self.rho == 0:
            return np.zeros(3), self.margin(u, ctype, mu, mu_s, np.zeros(3))
        nudge = FACE_NUDGE * self.rho
        if not self.smooth and ctype is not ContactType.SFCL:
            # (the centre's margin, the first best, is computed there with the faces')
            return self._best_flat(np.asarray(u, float), ctype, mu, mu_s, None, nudge)
        best = (np.zeros(3), self.margin(u, ctype, mu, mu_s, np.zeros(3)))
        return self._best_by_bounds(u, ctype, mu, mu_s, best, nudge)

    def _best_by_bounds(self, u, ctype: ContactType, mu: float, mu_s: float, best, nudge):
        """:meth:`best_placement` in numpy (every mode and contact type): the bounds of
        :meth:`_face_bound_parts` (and :meth:`_split_bounds` with smooth normals), the
        SOCP (or closed form) per face, the smooth polish."""
        # ζ_i is concave on each face's plane, so its tangent plane at the disc centre
        # bounds it above: max over the disc ≤ ζ(c_f) + ‖∇ζ(c_f)‖ a_f. Faces are visited
        # best bound first and skipped once the bound cannot beat the best value found.
        u = np.asarray(u, float)
        bound, slack = self._face_bound_parts(u, ctype, mu, mu_s, self.smooth)
        if self.smooth:
            # the smooth ζ_i differs from the flat one by at most the normal-change term
            # (slack); the finer split bounds order and prune the faces
            bound = np.minimum(bound + slack, self._split_bounds(u, ctype, mu, mu_s))
        for j in np.argsort(-bound):
            if self.disc_radius[j] <= 0:
                continue
            if bound[j] <= best[1]:
                break
            # (the face's frame columns are tangent_frame of its normal: passed, not rebuilt)
            p2, z_flat = max_margin_affine(u, ctype, mu, mu_s, self.face_piece(j))
            if self.smooth:
                # polish only if the flat maximum plus the normal-change term can still win
                if z_flat + slack[j] <= best[1]:
                    continue
                p2 = self._polish_smooth(u, ctype, mu, mu_s, j, p2)
            p2 = self._into_face(j, p2, nudge)
            r = self.disc_center[j] + self.frames[j] @ p2
            self._pin(r - self.center, r, j)
            z = self.margin(u, ctype, mu, mu_s, r - self.center)
            if z > best[1]:
                best = (r - self.center, z)
        return best
