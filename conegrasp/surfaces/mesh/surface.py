"""The surface of a meshed object: closest points, normals, sharp edges, ρ^U.

A :class:`MeshSurface` wraps a validated, closed, outward-oriented
:class:`trimesh.Trimesh`. Its inward normal on a face is minus the face's
outward normal.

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
"""

from __future__ import annotations

import heapq
import math

import numpy as np
import trimesh

from ...cones.models import as_vector
from ...errors import InputError, RegionError
from ...numerics import DEFAULT
from ..base import RHO_UPPER_SLACK, Surface
from .region import MeshRegion
from .repair import mesh_topology, validate_mesh
from .triangles import closest_on_triangles, point_segment_distance

SHARP_ANGLE_DEG = 30.0
"""Default dihedral threshold (degrees) between adjacent face normals above
which an edge is sharp (singular)."""

CENTROID_TREE_MIN_FACES = 20_000
"""From this many faces on, closest-point queries on the whole mesh go through a
KD-tree of the face centroids (its build costs about four full scans)."""

VERTEX_DEFECT_DEG = 30.0
"""Angle defect (degrees) above which a vertex not on a sharp edge is a
singular cone point."""

SNAP_TOLERANCE_REL = 1e-2
"""Default snap tolerance: a contact may be at most this fraction of the
mesh's bounding-box diagonal away from the surface."""

NORMAL_MODES = ("faces", "smooth")
"""Normal fields of a mesh: ``faces`` (piecewise constant, each face's own
normal) or ``smooth`` (Phong: interpolated vertex normals, continuous across
smooth edges, split at sharp edges)."""


def corner_angles(A, B, C, twice_area=None) -> np.ndarray:
    """(F, 3) interior angle of each triangle (corners A, B, C, each (F, 3)) at each corner.

    ``atan2(|e1 × e2|, e1 · e2)`` with the cross product's norm (twice the
    area, ``twice_area`` if given) shared by the three corners: trimesh's
    ``face_angles`` (arccos of the unit edges' dot products) to rounding,
    accurate also near 0 and π.
    """
    ab, ac, bc = B - A, C - A, C - B
    if twice_area is None:
        twice_area = np.linalg.norm(np.cross(ab, ac), axis=1)
    return np.stack([np.arctan2(twice_area, np.einsum("ij,ij->i", ab, ac)),
                     np.arctan2(twice_area, -np.einsum("ij,ij->i", ab, bc)),
                     np.arctan2(twice_area, np.einsum("ij,ij->i", ac, bc))], axis=1)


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
    validated : bool
        The caller has already checked the mesh as :func:`validate_mesh` would
        (:func:`~conegrasp.surfaces.mesh.load.load_mesh_object` after
        :func:`repair_mesh`, which ends with the same checks); the checks are
        then not repeated.
    topology : Topology, optional
        The mesh's :func:`~conegrasp.surfaces.mesh.repair.mesh_topology`, if
        the caller has it (the face adjacency comes from it; computed here
        otherwise).

    Attributes
    ----------
    triangles : (F, 3, 3) float
        Corners of each face.
    inward : (F, 3) float
        Inward unit normal of each face.
    face_centroids : (F, 3) float
    face_radii : (F,) float
        Each face lies within ``face_radii[f]`` of ``face_centroids[f]`` (the
        bounds :func:`~conegrasp.surfaces.mesh.triangles.closest_on_triangles`
        prunes with).
    face_angles : (F, 3) float
        Interior angle at each corner (:func:`corner_angles`).
    corner_normals : (F, 3, 3) float
        Inward unit normal at each corner of each face (all equal to the face
        normal in ``faces`` mode).
    """

    kind = "mesh"

    def __init__(self, mesh: trimesh.Trimesh, sharp_angle: float = SHARP_ANGLE_DEG,
                 snap_tol: float | None = None, name: str = "", where: str = "object.mesh",
                 normals: str = "faces", validated: bool = False, topology=None):
        if not isinstance(mesh, trimesh.Trimesh):
            raise InputError(where, "must be a triangle mesh")
        if normals not in NORMAL_MODES:
            raise InputError(f"{where.rsplit('.', 1)[0] if '.' in where else where}.normals",
                             f"must be one of {', '.join(NORMAL_MODES)} (got {normals!r})")
        self.normal_mode = normals
        self.repairs = []
        self.crossing_faces = np.zeros((0, 2), int)     # set_crossings: faces that cross
        self._crossing_seg = np.zeros((0, 2, 3))
        self._buried_memo = {}
        sharp_angle = float(sharp_angle)
        if not 0.0 < sharp_angle < 180.0:
            raise InputError(f"{where}.sharp_angle", "must be in (0, 180) degrees")
        if not validated:
            topology = validate_mesh(mesh, where)
        elif not np.all(np.isfinite(mesh.vertices)):      # the one check that costs nothing
            raise InputError(where, "mesh has non-finite vertex coordinates")
        if topology is None:
            topology = mesh_topology(mesh.faces)
        self.mesh = mesh
        self.name = name
        self.sharp_angle = sharp_angle
        V = np.asarray(mesh.vertices, float)
        self._V, self._F = V, np.asarray(mesh.faces)     # plain arrays for the per-contact work
        # the whole-mesh arrays on (F, 3) columns (corners A, B, C): numpy reduces the small
        # axes of (F, 3, 3) arrays far more slowly
        A, B, C = V[self._F[:, 0]], V[self._F[:, 1]], V[self._F[:, 2]]
        used = np.bincount(self._F.ravel(), minlength=len(V)) > 0
        Vu = V if used.all() else V[used]
        self.diag = float(np.linalg.norm(Vu.max(axis=0) - Vu.min(axis=0)))  # mesh.extents'
        self.snap_tol = SNAP_TOLERANCE_REL * self.diag if snap_tol is None else float(snap_tol)
        self.triangles = np.stack([A, B, C], axis=1)                  # (F, 3, 3)
        self.face_centroids = (A + B + C) / 3.0                       # (F, 3)
        r2 = [np.einsum("ij,ij->i", X - self.face_centroids, X - self.face_centroids)
              for X in (A, B, C)]
        self.face_radii = np.sqrt(np.maximum(np.maximum(r2[0], r2[1]), r2[2]))  # (F,)
        N = np.cross(B - A, C - A)                                    # 2 × area × outward normal
        twice_area = np.sqrt(np.einsum("ij,ij->i", N, N))
        self.inward = N / -twice_area[:, None]           # (F, 3): -mesh.face_normals, to rounding
        adj = np.asarray(topology.adjacency, int)                     # (A, 2)
        self.adj = adj
        self.adj_edges = np.asarray(topology.adjacency_edges, int)    # (A, 2)
        # the angle between the two faces' normals (trimesh's face_adjacency_angles)
        self.adj_angles = np.arccos(np.clip(np.einsum("ij,ij->i", self.inward[adj[:, 0]],
                                                      self.inward[adj[:, 1]]), -1.0, 1.0))
        dE = V[self.adj_edges[:, 0]] - V[self.adj_edges[:, 1]]
        self._edge_max = math.sqrt(float(np.max(np.einsum("ij,ij->i", dE, dE), initial=0.0)))
        self.sharp = self.adj_angles > math.radians(sharp_angle)      # (A,) bool
        self.face_angles = corner_angles(A, B, C, twice_area)        # (F, 3)
        # 2π minus the angle sum at each vertex (trimesh's vertex_defects, without its sparse
        # matrix)
        defect = 2.0 * math.pi - np.bincount(self._F.ravel(), weights=self.face_angles.ravel(),
                                             minlength=len(V))
        self._vertex_tree = None
        self._centroid_tree = None       # built by the first closest-point query of a large mesh
        sv = np.zeros(len(V), bool)
        sv[self.adj_edges[self.sharp].ravel()] = True
        sv |= np.abs(defect) > math.radians(VERTEX_DEFECT_DEG)
        self.singular_vertex = sv
        self._no_singular = not bool(np.any(self.sharp)) and not bool(np.any(sv))
        # CSR adjacency: for each face, the adjacency rows it belongs to
        F = len(mesh.faces)
        rows = np.concatenate([np.arange(len(adj)), np.arange(len(adj))])
        owner = np.concatenate([adj[:, 0], adj[:, 1]])
        other = np.concatenate([adj[:, 1], adj[:, 0]])
        # the stable order by owner, as a plain sort of unique keys (owner, position)
        order = np.argsort(owner * len(owner) + np.arange(len(owner)))
        self._nb_face = other[order]
        self._nb_row = rows[order]
        self._nb_ptr = np.searchsorted(owner[order], np.arange(F + 1))
        self._rho_upper_memo = {}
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
        w = self.face_angles.reshape(-1)                                    # (3F,)
        contrib = w[:, None] * np.repeat(self.inward, 3, axis=0)            # (3F, 3)
        acc = np.stack([np.bincount(label, weights=contrib[:, k], minlength=label.max() + 1)
                        for k in range(3)], axis=1)                          # np.add.at, faster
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

    def set_crossings(self, pairs) -> None:
        """Record the face pairs (k, 2) that cross each other (a self-crossing mesh, as
        :func:`~conegrasp.surfaces.mesh.load.load_object_mesh` accepts it) and where
        they meet; :meth:`region` then refuses a region that reaches one, or a contact
        on surface buried inside the object."""
        from .crossings import crossing_segments

        pairs = np.asarray(pairs, int).reshape(-1, 2)
        self.crossing_faces = pairs
        self._crossing_seg = crossing_segments(self.triangles, pairs)
        self._buried_memo = {}

    def _check_crossings(self, pt, n, f: int, rho: float, reach, where: str) -> None:
        """Refuse a region (centre ``pt`` on face ``f``, faces ``reach``) that meets a
        crossing of the surface within ``rho``, or whose centre lies on surface buried
        inside the object (no crossing in between, so the whole region is buried)."""
        seg = self._crossing_seg
        d = point_segment_distance(pt, seg[:, 0], seg[:, 1])
        pairs = self.crossing_faces
        member = np.zeros(len(self._F), bool)
        member[list(reach)] = True
        hit = np.flatnonzero((d <= rho * (1 + 1e-12)) & (member[pairs[:, 0]] | member[pairs[:, 1]]))
        if hit.size:
            k = int(hit[np.argmin(d[hit])])
            a, b = (int(x) for x in pairs[k])
            more = f" and {hit.size - 1} more pair{'s' if hit.size > 2 else ''}" if hit.size > 1 else ""
            raise RegionError(f"{where}.rho", f"radius {rho:g}{self._u} reaches where the mesh "
                              f"surface crosses itself (faces {a} and {b}{more}, {d[k]:.4g}{self._u} "
                              "from the contact): there the surface bounds no solid; move the "
                              f"contact farther than rho from the crossing, use a radius below "
                              f"{d[k]:.4g}{self._u}, or fix the mesh (unite its overlapping parts)",
                              float(d[k]))
        key = (f, np.asarray(pt, float).tobytes())
        buried = self._buried_memo.get(key)
        if buried is None:
            from .crossings import winding_number

            # a point just off the face on its outer side: outside the object (winding 0)
            # unless this surface lies inside another part of it. Taken off the face's
            # interior (a step towards its centroid), well within its inradius, so that it
            # stays on this face's outer side even at a reflex edge
            T = self.triangles[f]
            c = self.face_centroids[f]
            twice_area = float(np.linalg.norm(np.cross(T[1] - T[0], T[2] - T[0])))
            inradius = twice_area / float(np.sum(np.linalg.norm(T - T[[1, 2, 0]], axis=1)))
            q = np.asarray(pt, float) + 0.01 * (c - np.asarray(pt, float))
            w = winding_number(self.triangles, q - 1e-5 * inradius * self.inward[f])
            buried = abs(w) > 0.5
            if len(self._buried_memo) > 4096:
                self._buried_memo.clear()
            self._buried_memo[key] = buried
        if buried:
            raise InputError(f"{where}.position", f"lies on face {f}, surface buried inside the "
                             "object (the mesh crosses itself: faces "
                             f"{', '.join(f'{a}/{b}' for a, b in self.crossing_faces[:3])}"
                             f"{', ...' if len(self.crossing_faces) > 3 else ''}); a contact "
                             "there touches nothing; place it on the outer surface")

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
        """Like :meth:`closest`, also returning the face index.

        The answers for the last few points asked are kept (a pure function of the
        point): Algorithm 2 builds the regions of the same planned contacts at every
        radius it tries."""
        point = np.asarray(point, float).reshape(3)
        key = point.tobytes()
        memo = self.__dict__.setdefault("_closest_memo", {})
        hit = memo.get(key)
        if hit is not None:
            pt, n, dist, f = hit
            return pt.copy(), n.copy(), dist, f
        pt, n, dist, f = self._closest_face(point)
        if len(memo) >= 32:
            memo.clear()
        memo[key] = (pt.copy(), n.copy(), dist, f)
        return pt, n, dist, f

    def _closest_face(self, point):
        if len(self.triangles) < CENTROID_TREE_MIN_FACES:
            f, pt, dist = closest_on_triangles(point, self.triangles, self.face_centroids,
                                               self.face_radii)
        else:
            f, pt, dist = self._closest_by_tree(point)
        pt = np.asarray(pt, float)
        return pt, self.normal_at(pt, f), dist, f

    def _closest_by_tree(self, point):
        """:func:`closest_on_triangles` over the whole mesh, with the same answer (ties
        included), touching only the faces near ``point``.

        A KD-tree of the face centroids (scipy's, built on first use) gives the
        faces of the nearest centroids, whose exact distance bounds the answer
        by ``best``; every face whose lower bound ``‖q − c_j‖ − r_j`` does not
        exceed ``best`` has its centroid within ``best + max r_j``, so the
        faces in that ball (ascending, so ties still go to the lowest index)
        hold the answer.
        """
        if self._centroid_tree is None:
            from scipy.spatial import cKDTree

            self._centroid_tree = cKDTree(self.face_centroids, balanced_tree=False,
                                          compact_nodes=False)
            self._radius_max = float(np.max(self.face_radii))
        _, near = self._centroid_tree.query(point, k=8)
        near = np.sort(np.asarray(near, int))
        _, _, best = closest_on_triangles(point, self.triangles[near], self.face_centroids[near],
                                          self.face_radii[near])
        reach = best * (1 + 1e-9) + self._radius_max + 1e-300
        cand = np.sort(np.asarray(self._centroid_tree.query_ball_point(point, reach), int))
        if cand.size == 0:              # rounding: the ball missed the faces just measured
            cand = near
        j, pt, dist = closest_on_triangles(point, self.triangles[cand], self.face_centroids[cand],
                                           self.face_radii[cand])
        return int(cand[j]), pt, dist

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
            raise InputError(f"{where}.position", f"is {d:.4g}{self._u} away from the object mesh "
                             f"(snap tolerance {tol:.4g}{self._u}; are positions and mesh in "
                             f"the same unit? see 'units')")
        return pt, n

    # -- regions and regularity --------------------------------------------

    def _edges_near(self, center, limit: float) -> np.ndarray:
        """Rows of the adjacency edges that may come within ``limit`` of center.

        A point of an edge is within the longest edge length L of one of its
        ends, so an edge with both ends farther than limit + L from center
        stays beyond the limit; the ends near center come from the surface's
        vertex KD-tree (scipy's, built on first use). All rows for an infinite
        limit or a limit that reaches most of the mesh.
        """
        if not math.isfinite(limit) or limit + self._edge_max >= 0.25 * self.diag:
            return np.arange(len(self.adj_edges))
        if self._vertex_tree is None:      # our own (trimesh's cached one re-hashes the mesh
            from scipy.spatial import cKDTree   # on every access)
            self._vertex_tree = cKDTree(self._V)
        near = np.zeros(len(self._V), bool)
        near[self._vertex_tree.query_ball_point(center, limit + self._edge_max)] = True
        return np.flatnonzero(near[self.adj_edges[:, 0]] | near[self.adj_edges[:, 1]])

    def _reach(self, center, start_face: int, limit: float, cross_sharp: bool):
        """Minimax Dijkstra from ``start_face``.

        Returns
        -------
        reach : dict face -> radius at which the face joins the region
        singular : (float, dict)
            Smallest radius at which the region reaches a singular point
            (inf if none within ``limit``) and a description of it.
        """
        V = self._V
        E = self.adj_edges
        rows = self._edges_near(center, limit)
        d_edge = np.full(len(E), math.inf)        # beyond the limit: never entered
        d_edge[rows] = point_segment_distance(center, V[E[rows, 0]], V[E[rows, 1]])
        faces = self._F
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
        if self._no_singular:
            # no sharp edge and no singular vertex anywhere: no region ever reaches one (the
            # search below would visit every face to find that out)
            return math.inf, {}
        key = np.asarray(center, float).tobytes()
        hit = self._rho_upper_memo.get(key)
        if hit is None:        # a whole-surface search on a smooth mesh: asked once per point
            pt, _, _, f = self.closest_face(center)
            _, hit = self._reach(pt, f, math.inf, cross_sharp=False)
            if len(self._rho_upper_memo) > 4096:
                self._rho_upper_memo.clear()
            self._rho_upper_memo[key] = hit
        ru, feat = hit
        return ru, dict(feat)

    def rho_upper(self, center) -> float:
        """ρ^U: radius at which the region around ``center`` first meets a singular point."""
        return self.rho_upper_info(center)[0]

    def region(self, center, rho: float, where: str = "contact", allow_singular: bool = False,
               on_surface_tol: float = DEFAULT.on_surface) -> "MeshRegion":
        """R = connected part of S ∩ ball(center, ρ) holding ``center`` (eq. (11)).

        Raises
        ------
        InputError
            ``center`` farther than ``on_surface_tol`` (relative) from the mesh.
        RegionError
            ρ > ρ^U, unless ``allow_singular`` (then the region crosses sharp
            edges, each face keeping its own normal); or, on a mesh whose surface
            crosses itself (:meth:`set_crossings`), the region reaches a crossing
            (naming the contact ``where`` and the faces). A contact on surface
            buried by such a crossing is an :class:`InputError`.
        """
        center = np.asarray(center, float)
        pt, n, dist, f = self.closest_face(center)
        if dist > on_surface_tol * max(1.0, float(np.linalg.norm(center))):
            raise InputError(f"{where}.position", f"is {dist:.3g}{self._u} away from its mesh surface")
        rho = float(rho)
        reach, (ru, feat) = self._reach(pt, f, rho, cross_sharp=allow_singular)
        if not allow_singular and rho > ru * (1 + RHO_UPPER_SLACK):
            if feat.get("kind") == "edge":
                dih = feat["dihedral_deg"]
                what = f"a sharp edge (dihedral {dih:.1f} deg)"
                angle = f"object.sharp_angle: {math.ceil(dih + 0.5):.0f} (edges up to it count as smooth)"
            else:
                what = "a singular vertex (cone point)"
                angle = "object.sharp_angle above its dihedrals"
            raise RegionError(f"{where}.rho", f"radius {rho:g}{self._u} reaches {what} of the mesh "
                              f"at rho^U = {ru:.6g}{self._u}; ways out: {angle}, allow_singular: "
                              "true (regions cross sharp edges), or object.normals: smooth with a "
                              "larger sharp_angle (for a coarse mesh of a smooth object)", ru)
        if len(self.crossing_faces):
            self._check_crossings(pt, n, f, rho, reach, where)
        return MeshRegion(self, pt, n, rho, sorted(reach), f)

    def _make_region(self, center, normal, rho):
        return self.region(center, rho, allow_singular=True)

    def drawing_key(self, near) -> tuple:
        return ("mesh", id(self.mesh))

    def drawing_name(self, index: int) -> str:
        return "object"

    def triangulation(self, near, around: float) -> np.ndarray:
        """The whole mesh (its triangles)."""
        return np.asarray(self.triangles, float)

    def to_spec(self) -> dict:
        return {"type": "mesh"} if self.normal_mode == "faces" else {"type": "mesh", "normals": "smooth"}
