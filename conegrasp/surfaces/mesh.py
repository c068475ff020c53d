"""Meshed objects: contacts on a closed triangle mesh (trimesh).

A :class:`MeshSurface` wraps a validated, closed, outward-oriented
:class:`trimesh.Trimesh`. Its inward normal on a face is minus the face's
outward normal; normals are piecewise constant.

Normal modes (``normals=``)
    ``faces`` (default): the inward normal on a face is the face's own
    normal; normals are piecewise constant and jump at every edge. On a
    faceted smooth object (a tube with n facets around) a contact then meets
    the neighbouring facet's normal about π·a/n early, and the worst case of
    Problem 1 exploits these jumps, so ρ^S does not converge with resolution.
    ``smooth``: Phong normals. Each face corner gets the angle-weighted mean
    of the normals of the faces in its *smoothing group* (the faces around
    the vertex joined to it across non-sharp edges); on a face the normal is
    the normalised barycentric blend of its three corner normals, so it is
    continuous across smooth edges and still jumps at sharp edges (a vertex
    on a sharp edge has one normal per smooth side; a face bounded only by
    sharp edges, like every face of the wedge, keeps its own normal). Contact
    *positions* stay on the flat faces in both modes.

Singular points
    An edge is *sharp* when the angle between the normals of its two faces
    exceeds the dihedral threshold ``sharp_angle`` (default
    :data:`SHARP_ANGLE_DEG` = 30°; a face normal turning by less than that is
    taken as a facet of a smooth surface, e.g. 32 facets around a cylinder
    turn by 11.25°). A vertex is singular when it lies on a sharp edge or when
    its angle defect (2π minus the sum of its face angles, the discrete
    Gaussian curvature) exceeds :data:`VERTEX_DEFECT_DEG` in magnitude (cone
    points). Sharp edges and singular vertices are the singular points of the
    paper's regularity condition; ρ^U of a contact (:meth:`MeshSurface.rho_upper`)
    is the radius at which its region R_i first reaches one.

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
    maximum of ζ_i over triangle ∩ ball is a small SOCP solved exactly by
    :func:`~conegrasp.surfaces.plane.max_margin_affine` with the triangle's
    three edge half-planes; :meth:`MeshRegion.best_placement` takes the best
    face. Faces are pruned by a supergradient upper bound. In ``smooth`` mode
    the normal varies over a face and ζ_i is no longer concave: the flat-
    normal SOCP optimum starts a local SLSQP solve with the Phong normal on
    that face (exact derivatives, :func:`conegrasp.margins.margin_grad`), and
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

import heapq
import math
import pathlib

import numpy as np
import trimesh

from ..contacts import ContactType, as_vector, tangent_frame
from ..errors import InputError, RegionError
from .base import Region, Surface
from ..margins import margin_grad
from .plane import max_margin_affine

SHARP_ANGLE_DEG = 30.0
"""Default dihedral threshold (degrees) between adjacent face normals above
which an edge is sharp (singular)."""

VERTEX_DEFECT_DEG = 30.0
"""Angle defect (degrees) above which a vertex not on a sharp edge is a
singular cone point."""

SNAP_TOLERANCE_REL = 1e-2
"""Default snap tolerance: a contact may be at most this fraction of the
mesh's bounding-box diagonal away from the surface."""

DEGENERATE_AREA_REL = 1e-12
"""A face whose area is below this times the squared bounding-box diagonal is
degenerate."""

FACE_NUDGE = 1e-9
"""Relative distance (times the region radius) by which exact maximisers on a
face edge are moved into their face, so that the chart picks that face's
normal."""

NORMAL_MODES = ("faces", "smooth")
"""Normal fields of a mesh: ``faces`` (piecewise constant, each face's own
normal) or ``smooth`` (Phong: interpolated vertex normals, continuous across
smooth edges, split at sharp edges)."""

SMOOTH_POLISH_ITER = 50
"""SLSQP iterations of the per-face polish of ζ_i with interpolated normals."""

SMOOTH_POLISH_FTOL = 1e-13
"""SLSQP ``ftol`` of that polish."""

PIN_LIMIT = 100_000
"""Most exact maximisers a region remembers (see :meth:`MeshRegion._pin`)."""

LENGTH_UNITS = {"m": 1000.0, "cm": 10.0, "mm": 1.0, "um": 1e-3, "in": 25.4, "ft": 304.8}
"""Length units accepted in grasp files, in millimetres."""


def validate_mesh(mesh: trimesh.Trimesh, where: str = "object.mesh") -> None:
    """Raise :class:`InputError` with a one-line reason if the mesh is unusable.

    Checks, in order: non-empty, finite vertices, no degenerate (zero-area)
    faces, every edge shared by exactly two faces (closed and manifold),
    consistent winding, outward orientation (positive volume).
    """
    if len(mesh.faces) == 0:
        raise InputError(where, "mesh has no faces")
    if not np.all(np.isfinite(mesh.vertices)):
        raise InputError(where, "mesh has non-finite vertex coordinates")
    diag = float(np.linalg.norm(mesh.extents))
    if diag <= 0:
        raise InputError(where, "mesh has zero size")
    area = mesh.area_faces
    bad = np.flatnonzero(area <= DEGENERATE_AREA_REL * diag ** 2)
    rep = np.any(mesh.faces[:, [0, 1, 2]] == mesh.faces[:, [1, 2, 0]], axis=1)
    bad = np.union1d(bad, np.flatnonzero(rep))
    if bad.size:
        raise InputError(where, f"mesh has {bad.size} degenerate (zero-area) face"
                         f"{'s' if bad.size > 1 else ''}, e.g. face {int(bad[0])}")
    groups = trimesh.grouping.group_rows(mesh.edges_sorted)
    counts = np.array([len(g) for g in groups])
    if np.any(counts > 2):
        raise InputError(where, f"mesh is not manifold: {int(np.sum(counts > 2))} edges are "
                         "shared by more than two faces")
    if np.any(counts == 1):
        raise InputError(where, f"mesh is not closed: {int(np.sum(counts == 1))} boundary edges "
                         "(holes)")
    if not mesh.is_winding_consistent:
        raise InputError(where, "mesh faces are not consistently oriented (mixed winding)")
    if mesh.volume <= 0:
        raise InputError(where, "mesh faces are oriented inward (negative volume); "
                         "flip the winding")


def _point_segment_distance(c, A, B):
    """(k,) distances from point c (3,) to segments A[j]–B[j] (k, 3)."""
    AB = B - A
    L2 = np.einsum("ij,ij->i", AB, AB)
    s = np.clip(np.einsum("ij,ij->i", c[None, :] - A, AB) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    return np.linalg.norm(c[None, :] - (A + s[:, None] * AB), axis=1)


class MeshSurface(Surface):
    """A closed triangle mesh on which contacts slide.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Closed, consistently and outwardly oriented (validated here).
    sharp_angle : float
        Dihedral threshold in degrees for sharp edges (default
        :data:`SHARP_ANGLE_DEG`).
    snap_tol : float, optional
        Largest distance (length units) of a contact from the surface for
        :meth:`snap` (default :data:`SNAP_TOLERANCE_REL` × bounding-box
        diagonal).
    name : str
    where : str
        Field prefix for error messages.
    normals : {"faces", "smooth"}
        Normal field (:data:`NORMAL_MODES`). ``faces``: each face's own
        normal. ``smooth``: Phong normals for meshes approximating smooth
        surfaces — see the module docstring.

    Attributes
    ----------
    corner_normals : (F, 3, 3) float
        Inward unit normal at each corner of each face (all equal to the face
        normal in ``faces`` mode).
    """

    kind = "mesh"

    def __init__(self, mesh: trimesh.Trimesh, sharp_angle: float = SHARP_ANGLE_DEG,
                 snap_tol: float | None = None, name: str = "", where: str = "object.mesh",
                 normals: str = "faces"):
        if not isinstance(mesh, trimesh.Trimesh):
            raise InputError(where, "must be a triangle mesh")
        if normals not in NORMAL_MODES:
            raise InputError(f"{where.rsplit('.', 1)[0] if '.' in where else where}.normals",
                             f"must be one of {', '.join(NORMAL_MODES)} (got {normals!r})")
        self.normal_mode = normals
        sharp_angle = float(sharp_angle)
        if not 0.0 < sharp_angle < 180.0:
            raise InputError(f"{where}.sharp_angle", "must be in (0, 180) degrees")
        validate_mesh(mesh, where)
        self.mesh = mesh
        self.name = name
        self.sharp_angle = sharp_angle
        self.diag = float(np.linalg.norm(mesh.extents))
        self.snap_tol = SNAP_TOLERANCE_REL * self.diag if snap_tol is None else float(snap_tol)
        self.triangles = np.asarray(mesh.triangles, float)            # (F, 3, 3)
        self.inward = -np.asarray(mesh.face_normals, float)           # (F, 3)
        adj = np.asarray(mesh.face_adjacency, int)                    # (A, 2)
        self.adj = adj
        self.adj_edges = np.asarray(mesh.face_adjacency_edges, int)   # (A, 2)
        self.adj_angles = np.asarray(mesh.face_adjacency_angles, float)
        self.sharp = self.adj_angles > math.radians(sharp_angle)      # (A,) bool
        defect = np.asarray(mesh.vertex_defects, float)
        sv = np.zeros(len(mesh.vertices), bool)
        sv[self.adj_edges[self.sharp].ravel()] = True
        sv |= np.abs(defect) > math.radians(VERTEX_DEFECT_DEG)
        self.singular_vertex = sv
        # CSR adjacency: for each face, the adjacency rows it belongs to
        F = len(mesh.faces)
        rows = np.concatenate([np.arange(len(adj)), np.arange(len(adj))])
        owner = np.concatenate([adj[:, 0], adj[:, 1]])
        other = np.concatenate([adj[:, 1], adj[:, 0]])
        order = np.argsort(owner, kind="stable")
        self._nb_face = other[order]
        self._nb_row = rows[order]
        self._nb_ptr = np.searchsorted(owner[order], np.arange(F + 1))
        self.corner_normals = (self._smooth_corner_normals() if normals == "smooth"
                               else np.repeat(self.inward[:, None, :], 3, axis=1))  # (F, 3, 3)

    def _smooth_corner_normals(self) -> np.ndarray:
        """(F, 3, 3) inward unit normals at each face's three corners (Phong).

        The faces around a vertex are split into *smoothing groups*: faces
        joined through non-sharp edges at that vertex. A corner's normal is
        the angle-weighted mean of the face normals of its group, so a vertex
        on a sharp edge has one normal per smooth side and a face whose edges
        are all sharp keeps its own normal at every corner.
        """
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        faces = np.asarray(self.mesh.faces, int)
        F = len(faces)
        keep = ~self.sharp
        fa, fb = self.adj[keep, 0], self.adj[keep, 1]
        ii, jj = [], []
        for col in (0, 1):
            v = self.adj_edges[keep, col]
            ka = np.argmax(faces[fa] == v[:, None], axis=1)
            kb = np.argmax(faces[fb] == v[:, None], axis=1)
            ii.append(3 * fa + ka); jj.append(3 * fb + kb)
        ii, jj = np.concatenate(ii), np.concatenate(jj)
        g = coo_matrix((np.ones(len(ii)), (ii, jj)), shape=(3 * F, 3 * F))
        _, label = connected_components(g, directed=False)
        w = np.asarray(self.mesh.face_angles, float).reshape(-1)            # (3F,)
        contrib = w[:, None] * np.repeat(self.inward, 3, axis=0)            # (3F, 3)
        acc = np.zeros((label.max() + 1, 3))
        np.add.at(acc, label, contrib)
        acc /= np.linalg.norm(acc, axis=1, keepdims=True)
        return acc[label].reshape(F, 3, 3)

    def normal_at(self, point, face: int) -> np.ndarray:
        """(3,) inward unit normal at a point of a face (its own normal in ``faces`` mode).

        In ``smooth`` mode: the normalised barycentric interpolation of the
        face's corner normals (Phong normal), continuous across smooth edges.
        """
        if self.normal_mode == "faces":
            return self.inward[face].copy()
        bary = trimesh.triangles.points_to_barycentric(self.triangles[face][None],
                                                       np.asarray(point, float)[None])[0]
        m = bary @ self.corner_normals[face]
        return m / np.linalg.norm(m)

    # -- geometry ----------------------------------------------------------

    @property
    def sharp_edges(self) -> np.ndarray:
        """(k, 2) int: vertex indices of the sharp edges."""
        return self.adj_edges[self.sharp]

    def closest(self, point):
        """Closest surface point, inward normal of its face, distance."""
        pt, n, d, _ = self.closest_face(point)
        return pt, n, d

    def closest_face(self, point):
        """Like :meth:`closest`, also returning the face index."""
        point = np.asarray(point, float).reshape(1, 3)
        cp, dist, tri = trimesh.proximity.closest_point(self.mesh, point)
        f = int(tri[0])
        pt = np.asarray(cp[0], float)
        return pt, self.normal_at(pt, f), float(dist[0]), f

    def snap(self, position, where: str = "contact", tol: float | None = None):
        """Snap a planned contact position onto the mesh.

        Parameters
        ----------
        position : (3,) float
        where : str
            Field prefix, e.g. ``"contacts[2]"``.
        tol : float, optional
            Largest accepted distance (default ``self.snap_tol``).

        Returns
        -------
        point : (3,) float
            Closest surface point.
        normal : (3,) float
            Inward unit normal of the mesh there.

        Raises
        ------
        InputError
            ``<where>.position`` if the position is farther than ``tol``.
        """
        p = as_vector(position, 3, f"{where}.position")
        tol = self.snap_tol if tol is None else float(tol)
        pt, n, d, _ = self.closest_face(p)
        if d > tol:
            raise InputError(f"{where}.position", f"is {d:.4g} away from the object mesh "
                             f"(snap tolerance {tol:.4g})")
        return pt, n

    # -- regions and regularity --------------------------------------------

    def _reach(self, center, start_face: int, limit: float, cross_sharp: bool):
        """Minimax Dijkstra from ``start_face``.

        Returns
        -------
        reach : dict face -> radius at which the face joins the region
        singular : (float, dict)
            Smallest radius at which the region reaches a singular point
            (inf if none within ``limit``) and a description of it.
        """
        V = self.mesh.vertices
        E = self.adj_edges
        d_edge = _point_segment_distance(center, V[E[:, 0]], V[E[:, 1]])
        faces = self.mesh.faces
        best_sing = (math.inf, {})
        reach = {}
        heap = [(0.0, start_face)]
        while heap:
            r, f = heapq.heappop(heap)
            if f in reach or r > limit:
                continue
            if r >= best_sing[0] and not cross_sharp:
                break
            reach[f] = r
            # singular vertices of this face
            for v in faces[f]:
                if self.singular_vertex[v]:
                    rv = max(r, float(np.linalg.norm(V[v] - center)))
                    if rv < best_sing[0]:
                        best_sing = (rv, {"kind": "vertex", "vertex": int(v),
                                          "point": V[v].tolist()})
            for k in range(self._nb_ptr[f], self._nb_ptr[f + 1]):
                g, row = int(self._nb_face[k]), int(self._nb_row[k])
                rg = max(r, float(d_edge[row]))
                if self.sharp[row]:
                    if rg < best_sing[0]:
                        best_sing = (rg, {"kind": "edge", "vertices": E[row].tolist(),
                                          "dihedral_deg": math.degrees(self.adj_angles[row]),
                                          "faces": [int(f), g]})
                    if not cross_sharp:
                        continue
                if g not in reach and rg <= limit:
                    heapq.heappush(heap, (rg, g))
        return reach, best_sing

    def rho_upper_info(self, center) -> tuple[float, dict]:
        """ρ^U at ``center`` and the singular feature the region first reaches.

        Returns
        -------
        rho_upper : float
            Radius at which the connected region around ``center`` first
            reaches a sharp edge or singular vertex (inf if never).
        feature : dict
            ``kind`` ("edge" or "vertex"), its vertices, dihedral angle (deg).
        """
        pt, _, _, f = self.closest_face(center)
        _, (ru, feat) = self._reach(pt, f, math.inf, cross_sharp=False)
        return ru, feat

    def rho_upper(self, center) -> float:
        """ρ^U: radius at which the region around ``center`` first meets a singular point."""
        return self.rho_upper_info(center)[0]

    def region(self, center, rho: float, where: str = "contact", allow_singular: bool = False,
               on_surface_tol: float = 1e-6) -> "MeshRegion":
        """R = connected part of S ∩ ball(center, ρ) holding ``center`` (eq. (11)).

        Raises
        ------
        InputError
            ``center`` farther than ``on_surface_tol`` (relative) from the mesh.
        RegionError
            ρ > ρ^U, unless ``allow_singular`` (then the region crosses sharp
            edges, each face keeping its own normal).
        """
        center = np.asarray(center, float)
        pt, n, dist, f = self.closest_face(center)
        if dist > on_surface_tol * max(1.0, float(np.linalg.norm(center))):
            raise InputError(f"{where}.position", f"is {dist:.3g} away from its mesh surface")
        rho = float(rho)
        reach, (ru, feat) = self._reach(pt, f, rho, cross_sharp=allow_singular)
        if not allow_singular and rho > ru * (1 + 1e-12):
            what = (f"a sharp edge (dihedral {feat['dihedral_deg']:.1f} deg)"
                    if feat.get("kind") == "edge" else "a singular vertex")
            raise RegionError(f"{where}.rho", f"radius {rho:g} reaches {what} of the mesh at "
                              f"rho^U = {ru:.6g}", ru)
        return MeshRegion(self, pt, n, rho, sorted(reach), f)

    def _make_region(self, center, normal, rho):
        return self.region(center, rho, allow_singular=True)

    def to_spec(self) -> dict:
        return {"type": "mesh"} if self.normal_mode == "faces" else {"type": "mesh", "normals": "smooth"}


class MeshRegion(Region):
    """A region on a mesh: clipped triangles of the connected component.

    Attributes
    ----------
    faces : (k,) int
        Mesh faces meeting the region.
    dim : int
        3 (see the module docstring for the chart).
    """

    dim = 3

    def __init__(self, surface: MeshSurface, center, normal, rho: float, faces, center_face: int):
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
        self.lin_A, self.lin_b, self.tri2d = [], [], []
        for j in range(len(self.faces)):
            P = (self.tris[j] - self.disc_center[j]) @ self.frames[j]    # (3, 2)
            A, b = [], []
            for a_i in range(3):
                p0, p1, p2 = P[a_i], P[(a_i + 1) % 3], P[(a_i + 2) % 3]
                e = p1 - p0
                nrm = np.array([e[1], -e[0]])
                if nrm @ (p2 - p0) > 0:
                    nrm = -nrm
                nrm /= np.linalg.norm(nrm)
                A.append(nrm); b.append(float(nrm @ p0))
            self.lin_A.append(np.array(A)); self.lin_b.append(np.array(b)); self.tri2d.append(P)
        self._A = np.array(self.lin_A).reshape(-1, 3, 2)
        self._b = np.array(self.lin_b).reshape(-1, 3)
        self._cache = {}
        self._pinned = {}
        # smooth normals: m(p2) = mA p2 + mb (the barycentric blend of the corner normals is
        # affine in the in-face coordinates p2), n = m / ‖m‖
        self.smooth = surface.normal_mode == "smooth"
        Nc = surface.corner_normals[self.faces]                         # (k, 3, 3) corner × xyz
        M = np.concatenate([np.transpose(np.array(self.tri2d).reshape(-1, 3, 2), (0, 2, 1)),
                            np.ones((len(self.faces), 1, 3))], axis=1)  # (k, 3, 3)
        W = np.linalg.inv(M)                                            # bary = W [p2; 1]
        self._mA = np.einsum("jcx,jcd->jxd", Nc, W[:, :, :2])           # (k, 3, 2)
        self._mb = np.einsum("jcx,jc->jx", Nc, W[:, :, 2])              # (k, 3)
        # largest distance of the smooth normal from the face normal over each face (attained
        # at a corner: the normals of a face form a spherical triangle inside a small cap)
        self.normal_dev = np.max(np.linalg.norm(Nc - self.normals[:, None, :], axis=2), axis=1)
        self._j0 = int(np.flatnonzero(self.faces == self.center_face)[0])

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

    def _closest(self, q):
        """Closest point of the region's triangles to q: (local face index, point).

        Fast exact path: if q projects into some triangle at a distance not
        larger than its distance to every other triangle's plane, that
        projection is the closest point. Otherwise trimesh's point-triangle
        query decides.
        """
        rel = q[None, :] - self.disc_center                      # (k, 3)
        h = np.einsum("ij,ij->i", rel, self.normals)
        p2 = np.einsum("ij,ijk->ik", rel, self.frames)           # (k, 2)
        inside = np.all(np.einsum("ijk,ik->ij", self._A, p2) <= self._b + 1e-12, axis=1)
        ah = np.abs(h)
        if np.any(inside):
            j = int(np.flatnonzero(inside)[np.argmin(ah[inside])])
            if ah[j] <= np.min(ah[~inside], initial=math.inf):
                return j, q - h[j] * self.normals[j]
        k = len(self.faces)
        cp = trimesh.triangles.closest_point(self.tris, np.repeat(q[None, :], k, axis=0))
        d = np.linalg.norm(cp - q[None, :], axis=1)
        j = int(np.argmin(d))
        return j, cp[j]

    def _pin(self, p, r, j: int):
        """Make evaluate(p) answer the point r on local face j (exact maximisers
        may lie on an edge, where the nearest face is ambiguous)."""
        nf = self.normals[j]
        dr = np.eye(3) - np.outer(nf, nf)
        n, dn = self._point_normal(j, np.asarray(r, float), dr)
        if len(self._pinned) > PIN_LIMIT:
            self._pinned.clear()
        self._pinned[np.asarray(p, float).tobytes()] = (np.asarray(r, float), n, dr, dn)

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
        j, r = self._closest(q)
        n = self.normals[j]
        bary = trimesh.triangles.points_to_barycentric(self.tris[j][None], r[None])[0]
        inside = bary > 1e-12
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
        return np.all(pts2d @ self.lin_A[j].T <= self.lin_b[j][None, :] + 1e-12, axis=1)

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

    # -- exact inner maximisation -------------------------------------------

    def _face_bounds(self, u, ctype: ContactType, mu: float, mu_s: float) -> np.ndarray:
        """(k,) upper bounds of ζ_i(u, ·) over each face's disc (supergradient bound)."""
        eps, phi = u[:3], u[3:]
        n = self.normals
        delta = eps[None, :] + np.cross(phi[None, :], self.disc_center)          # (k, 3)
        D = np.cross(phi[None, None, :], np.transpose(self.frames, (0, 2, 1)))    # (k, 2, 3)
        dn = np.einsum("ij,ij->i", delta, n)
        g = np.einsum("ikj,ij->ik", D, n)                                         # ∂d_n/∂p
        if ctype is not ContactType.FPC:
            dt = delta - dn[:, None] * n
            ndt = np.linalg.norm(dt, axis=1)
            gt = np.einsum("ikj,ij->ik", D, dt)      # ∂(½‖d_t‖²)/∂p = d_tᵀ D (D ⟂ n part)
            ds = n @ phi
            if ctype is ContactType.SFCE:
                root = np.hypot(mu * ndt, mu_s * ds)
                zeta = dn - root
                w = np.where(root > 0, mu ** 2 / np.where(root > 0, root, 1.0), 0.0)
                g = g - w[:, None] * gt
            else:
                fr = mu * ndt
                if ctype is ContactType.SFCL:
                    tor = mu_s * np.abs(ds)
                    zeta = dn - np.maximum(fr, tor)
                    use = fr >= tor
                else:
                    zeta = dn - fr
                    use = np.ones(len(dn), bool)
                w = np.where(use & (ndt > 0), mu / np.where(ndt > 0, ndt, 1.0), 0.0)
                g = g - w[:, None] * gt
                # at d_t = 0 the supergradient set of −μ‖d_t‖ contains 0: g = ∂d_n/∂p is valid
        else:
            zeta = dn
        bound = zeta + np.linalg.norm(g, axis=1) * self.disc_radius
        if self.smooth:
            # ζ_i is Lipschitz in n: |Δd_n| ≤ ‖δ‖‖Δn‖, ‖Δd_t‖ ≤ 2‖δ‖‖Δn‖, |Δd_s| ≤ ‖φ‖‖Δn‖,
            # and ‖δ‖ ≤ ‖δ(c_f)‖ + ‖φ‖ a_f on the disc; ‖Δn‖ ≤ normal_dev (vs the face normal)
            dmax = np.linalg.norm(delta, axis=1) + np.linalg.norm(phi) * self.disc_radius
            if ctype is ContactType.FPC:
                lip = dmax
            else:
                lip = (1.0 + 2.0 * mu) * dmax + (mu_s * np.linalg.norm(phi) if ctype.is_soft else 0.0)
            bound = bound + lip * self.normal_dev
        return bound

    def _into_face(self, j: int, p2, slack: float):
        """Move in-face coordinates p2 towards the centroid until every edge of
        triangle j holds with ``slack`` (the solver's answer may sit on or a hair
        outside an edge), then back into the disc."""
        A, b = self.lin_A[j], self.lin_b[j]
        cen = self.tri2d[j].mean(axis=0)
        gc = A @ cen - b                              # < 0 strictly
        for _ in range(8):
            gp = A @ p2 - b
            need = (gp + slack) / np.where(gp - gc > 0, gp - gc, np.inf)
            t = float(np.clip(np.max(need, initial=0.0), 0.0, 1.0))
            p2 = p2 + t * (cen - p2)
            nr = float(np.linalg.norm(p2))
            if nr > self.disc_radius[j]:
                p2 = p2 * (self.disc_radius[j] / nr)
            if np.all(A @ p2 - b <= -0.5 * slack):
                break
        return p2

    def _zeta_face(self, u, ctype, mu, mu_s, j: int, p2):
        """ζ_i and its gradient in the in-face coordinates p2 of local face j (smooth normal)."""
        r = self.disc_center[j] + self.frames[j] @ p2
        n, dn2 = self.face_normal(j, p2)
        z, _, g_r, g_n = margin_grad(ctype, mu, mu_s, u, r, n)
        return z, self.frames[j].T @ g_r + dn2.T @ g_n

    def _polish_smooth(self, u, ctype, mu, mu_s, j: int, p2):
        """Local max of ζ_i with the interpolated normal over triangle j ∩ disc, from p2.

        ``p2`` is the exact maximiser with the face's flat normal (a concave
        problem); with the Phong normal ζ_i is a small perturbation of it on
        one face, so a local SLSQP solve from there is taken as the face's
        maximum. Returns the better of start and polished point.
        """
        from scipy.optimize import minimize

        u = np.asarray(u, float)
        A, b, a2 = self.lin_A[j], self.lin_b[j], float(self.disc_radius[j]) ** 2
        z0 = self._zeta_face(u, ctype, mu, mu_s, j, p2)[0]

        def fun(x):
            z, g = self._zeta_face(u, ctype, mu, mu_s, j, x)
            return -z, -g

        cons = [{"type": "ineq", "fun": lambda x: b - A @ x, "jac": lambda x: -A},
                {"type": "ineq", "fun": lambda x: np.array([a2 - x @ x]),
                 "jac": lambda x: -2.0 * x[None, :]}]
        try:
            res = minimize(fun, np.asarray(p2, float), jac=True, method="SLSQP", constraints=cons,
                           options={"maxiter": SMOOTH_POLISH_ITER, "ftol": SMOOTH_POLISH_FTOL})
        except (ValueError, np.linalg.LinAlgError):
            return p2
        x = res.x
        scale = math.sqrt(a2) + 1.0
        if (not np.all(np.isfinite(x)) or np.any(A @ x - b > 1e-9 * scale)
                or x @ x > a2 * (1 + 1e-9) + 1e-18):
            return p2
        return x if -res.fun > z0 else p2

    def best_placement(self, u, ctype: ContactType, mu: float, mu_s: float, p_start=None):
        """max over r ∈ R of ζ_i(u, r): exact SOCP per clipped triangle, best face.

        Returns
        -------
        p : (3,) float
            Chart parameters (r − r0) of the maximiser.
        zeta : float
        """
        if self.rho == 0:
            return np.zeros(3), self.margin(u, ctype, mu, mu_s, np.zeros(3))
        best = (np.zeros(3), self.margin(u, ctype, mu, mu_s, np.zeros(3)))
        nudge = FACE_NUDGE * self.rho
        # ζ_i is concave on each face's plane, so its tangent plane at the disc centre
        # bounds it above: max over the disc ≤ ζ(c_f) + ‖∇ζ(c_f)‖ a_f. Faces are visited
        # best bound first and skipped once the bound cannot beat the best value found.
        bound = self._face_bounds(np.asarray(u, float), ctype, mu, mu_s)
        for j in np.argsort(-bound):
            if self.disc_radius[j] <= 0:
                continue
            if bound[j] <= best[1]:
                break
            p2, _ = max_margin_affine(u, ctype, mu, mu_s, self.disc_center[j], self.frames[j],
                                      self.normals[j], float(self.disc_radius[j]),
                                      self.lin_A[j], self.lin_b[j])
            if self.smooth:
                p2 = self._polish_smooth(u, ctype, mu, mu_s, j, p2)
            p2 = self._into_face(j, p2, nudge)
            r = self.disc_center[j] + self.frames[j] @ p2
            self._pin(r - self.center, r, j)
            z = self.margin(u, ctype, mu, mu_s, r - self.center)
            if z > best[1]:
                best = (r - self.center, z)
        return best


# ---------------------------------------------------------------------------
# grasp-file entry points
# ---------------------------------------------------------------------------

_OBJECT_KEYS = {"mesh", "scale", "units", "grasp_units", "sharp_angle", "snap_tolerance",
                "normals", "name", "type"}


def load_mesh_object(obj_spec: dict, base_dir: pathlib.Path | str = ".",
                     where: str = "object") -> MeshSurface:
    """Load a grasp file's ``object: {mesh: PATH, ...}`` entry.

    Keys
    ----
    mesh : str
        Path of a mesh file trimesh reads (STL, OBJ, PLY, OFF, GLB, ...),
        relative to ``base_dir``.
    scale : float, optional
        Factor applied to the mesh coordinates (default 1).
    units : str, optional
        Length unit of the mesh file (one of :data:`LENGTH_UNITS`); the mesh
        is converted to ``grasp_units`` (default ``mm``, the grasp file's
        positions). Without ``units`` only ``scale`` applies.
    sharp_angle : float, optional
        Dihedral threshold for sharp edges, degrees (default 30).
    snap_tolerance : float, optional
        Largest contact distance from the mesh, grasp units.
    normals : str, optional
        ``faces`` (default: each face's own normal, piecewise constant) or
        ``smooth`` (interpolated vertex normals, for meshes that approximate
        smooth surfaces; sharp edges still split them). See
        :class:`MeshSurface`.

    Raises
    ------
    InputError
        Naming ``<where>.<key>`` for a bad key or value, an unreadable file or
        an invalid mesh.
    """
    if not isinstance(obj_spec, dict):
        raise InputError(where, "must be a mapping with a 'mesh' path")
    unknown = sorted(set(obj_spec) - _OBJECT_KEYS)
    if unknown:
        raise InputError(f"{where}.{unknown[0]}", f"unknown key (known: {', '.join(sorted(_OBJECT_KEYS - {'type'}))})")
    normals = obj_spec.get("normals", "faces")
    if not isinstance(normals, str) or normals.lower() not in NORMAL_MODES:
        raise InputError(f"{where}.normals", f"must be one of {', '.join(NORMAL_MODES)} "
                         f"(got {normals!r})")
    normals = normals.lower()
    if "mesh" not in obj_spec or not isinstance(obj_spec["mesh"], (str, pathlib.Path)):
        raise InputError(f"{where}.mesh", "missing mesh file path")
    path = pathlib.Path(obj_spec["mesh"])
    if not path.is_absolute():
        path = pathlib.Path(base_dir) / path
    if not path.is_file():
        raise InputError(f"{where}.mesh", f"file not found: {path}")
    scale = obj_spec.get("scale", 1.0)
    try:
        scale = float(scale)
    except (TypeError, ValueError):
        raise InputError(f"{where}.scale", "must be a number") from None
    if not (math.isfinite(scale) and scale > 0):
        raise InputError(f"{where}.scale", "must be a positive number")
    if "units" in obj_spec:
        units = str(obj_spec["units"]).lower()
        gunits = str(obj_spec.get("grasp_units", "mm")).lower()
        for key, u in (("units", units), ("grasp_units", gunits)):
            if u not in LENGTH_UNITS:
                raise InputError(f"{where}.{key}", f"unknown unit {u!r} (known: {', '.join(LENGTH_UNITS)})")
        scale *= LENGTH_UNITS[units] / LENGTH_UNITS[gunits]
    try:
        loaded = trimesh.load(str(path), force="mesh", process=True)
    except Exception as exc:  # trimesh raises many kinds
        raise InputError(f"{where}.mesh", f"cannot read {path.name}: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(getattr(loaded, "faces", [])) == 0:
        raise InputError(f"{where}.mesh", f"{path.name} holds no triangle mesh")
    if scale != 1.0:
        loaded.apply_scale(scale)
    kw = {}
    if "sharp_angle" in obj_spec:
        try:
            kw["sharp_angle"] = float(obj_spec["sharp_angle"])
        except (TypeError, ValueError):
            raise InputError(f"{where}.sharp_angle", "must be a number of degrees") from None
    if "snap_tolerance" in obj_spec:
        try:
            st = float(obj_spec["snap_tolerance"])
        except (TypeError, ValueError):
            st = -1.0
        if not (st >= 0):
            raise InputError(f"{where}.snap_tolerance", "must be a non-negative length")
        kw["snap_tol"] = st
    return MeshSurface(loaded, name=str(obj_spec.get("name", path.stem)), where=f"{where}.mesh",
                       normals=normals, **kw)


def parse_mesh_surface(spec: dict, where: str, position, normal) -> MeshSurface:
    """``SURFACE_TYPES["mesh"]``: a contact's own ``surface: {type: mesh, mesh: PATH}``.

    Relative paths are taken from the current directory (grasp files should
    prefer the top-level ``object`` entry, resolved next to the file).
    """
    return load_mesh_object({k: v for k, v in spec.items() if k != "type"}, ".", where)
