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

import heapq
import math
import pathlib

import numpy as np
import trimesh

from ..cones.models import ContactType, as_vector, tangent_frame
from ..errors import InputError, RegionError
from .base import Region, Surface
from ..cones.margin import margin_grad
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
    counts = edge_use_counts(mesh)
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


# ---------------------------------------------------------------------------
# repair on load, bodies
# ---------------------------------------------------------------------------

MAX_SLIVER_REPAIRS = 1000
"""Most degenerate faces :func:`repair_mesh` fixes one by one; beyond that the
mesh is refused (remesh it)."""

NEEDLE_RATIO = 1e-2
"""A degenerate face whose shortest edge is below this fraction of its longest
is a *needle* (its short edge is collapsed); otherwise it is a *cap* (a vertex
on the opposite edge: that edge is flipped, which leaves the surface as it
was)."""

SELF_INTERSECTION_TOL = 1e-9
"""Relative tolerance (of an edge's length) of the segment-triangle tests
that look for self-intersections."""

_REMEDY = ("repair it in a mesh tool (e.g. trimesh: mesh.fill_holes(), or "
           "MeshLab/Blender 'make manifold') and save it again")


def _degenerate(V, F, area_tol) -> np.ndarray:
    """(k,) indices of faces with a repeated vertex or an area at most ``area_tol``."""
    rep = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])
    T = V[F]
    area = 0.5 * np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1)
    return np.flatnonzero(rep | (area <= area_tol))


def _fix_degenerate(V, F, area_tol, where):
    """Remove zero-area faces without opening the surface.

    A face with a repeated vertex index is dropped (its edge uses cancel). A
    *needle* (one edge much shorter than the others, :data:`NEEDLE_RATIO`) has
    that edge collapsed to its midpoint, which removes it and the face across
    the short edge; a *cap* (a vertex lying on the opposite edge) has that
    edge flipped with the neighbouring face, which replaces the two faces by
    two that cover the same surface.

    Returns
    -------
    V, F : arrays
    counts : dict
        ``dropped``, ``collapsed``, ``flipped``.
    """
    V, F = V.copy(), F.copy()
    counts = {"dropped": 0, "collapsed": 0, "flipped": 0}
    for _ in range(MAX_SLIVER_REPAIRS + 1):
        bad = _degenerate(V, F, area_tol)
        if bad.size == 0:
            return V, F, counts
        if sum(counts.values()) >= MAX_SLIVER_REPAIRS:
            break
        f = int(bad[0])
        a, b, c = (int(x) for x in F[f])
        if a == b or b == c or c == a:
            F = np.delete(F, f, axis=0)
            counts["dropped"] += 1
            continue
        P = V[[a, b, c]]
        L = np.linalg.norm(P[[1, 2, 0]] - P, axis=1)        # edges a-b, b-c, c-a
        k_short, k_long = int(np.argmin(L)), int(np.argmax(L))
        corner = [a, b, c]
        if L[k_short] <= NEEDLE_RATIO * L[k_long]:
            i, j = corner[k_short], corner[(k_short + 1) % 3]
            V[i] = 0.5 * (V[i] + V[j])
            F[F == j] = i
            counts["collapsed"] += 1
            continue
        # cap: flip the long edge p→q of this face with the face holding q→p
        p, q, r = corner[k_long], corner[(k_long + 1) % 3], corner[(k_long + 2) % 3]
        nb = np.flatnonzero(((F[:, 0] == q) & (F[:, 1] == p)) | ((F[:, 1] == q) & (F[:, 2] == p))
                            | ((F[:, 2] == q) & (F[:, 0] == p)))
        if nb.size != 1:
            break
        g = int(nb[0])
        d = int(next(x for x in F[g] if x not in (p, q)))
        F[f] = (p, d, r)
        F[g] = (d, q, r)
        counts["flipped"] += 1
    n = _degenerate(V, F, area_tol).size
    raise InputError(where, f"mesh has {n} degenerate (zero-area) face{'s' if n != 1 else ''} "
                     f"that cannot be removed without opening the surface; remesh it "
                     f"(e.g. MeshLab 'remove duplicate/zero-area faces', then close holes)")


def _edge_report(mesh, where, repair_hint: str = "") -> None:
    """Raise if ``mesh`` is not a closed two-manifold, with the remedy."""
    counts = edge_use_counts(mesh)
    if np.any(counts > 2):
        raise InputError(where, f"mesh is not manifold: {int(np.sum(counts > 2))} edges are "
                         f"shared by more than two faces{repair_hint}; {_REMEDY}")
    if np.any(counts == 1):
        raise InputError(where, f"mesh is not closed: {int(np.sum(counts == 1))} boundary edges "
                         f"(holes){repair_hint}; {_REMEDY}")


def repair_mesh(mesh: trimesh.Trimesh, where: str = "object.mesh"):
    """Repair what can be repaired safely and say what was done.

    In order: merge vertices duplicated at texture or normal seams (only if
    the mesh is not closed without it), drop exact duplicate faces, remove
    zero-area faces (:func:`_fix_degenerate`), make the winding consistent and
    outward. Each step runs only when needed; the result must be a closed
    two-manifold or :class:`InputError` names the remedy.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        As loaded (it is not modified).

    Returns
    -------
    mesh : trimesh.Trimesh
        Repaired copy (or the input, if nothing was needed).
    repairs : list of str
        One sentence per repair, e.g. ``"merged 332 vertices duplicated at
        texture/normal seams"``.
    """
    repairs = []
    m = mesh.copy()
    if len(m.faces) == 0:
        raise InputError(where, "mesh has no faces")
    used = np.unique(m.faces)
    if not np.all(np.isfinite(m.vertices[used])):
        raise InputError(where, "mesh has non-finite vertex coordinates")
    diag = float(np.linalg.norm(np.ptp(m.vertices[used], axis=0)))
    if diag <= 0:
        raise InputError(where, "mesh has zero size")
    if not _closed(m):
        n0 = len(np.unique(m.faces))
        m.merge_vertices(merge_tex=True, merge_norm=True)
        n1 = len(np.unique(m.faces))
        if n1 < n0:
            repairs.append(f"merged {n0 - n1} vertices duplicated at texture/normal seams")
    keep = np.zeros(len(m.faces), bool)
    keep[trimesh.grouping.unique_rows(np.sort(m.faces, axis=1))[0]] = True
    if not keep.all():
        n = int((~keep).sum())
        m.update_faces(keep)
        repairs.append(f"dropped {n} duplicate face{'s' if n > 1 else ''}")
    area_tol = DEGENERATE_AREA_REL * diag ** 2
    if _degenerate(m.vertices, m.faces, area_tol).size:
        V, F, c = _fix_degenerate(np.asarray(m.vertices, float), np.asarray(m.faces, int),
                                  area_tol, where)
        m = trimesh.Trimesh(V, F, process=False)
        m.remove_unreferenced_vertices()
        parts = [f"{v} {k}" for k, v in (("dropped", c["dropped"]), ("collapsed (needles)",
                 c["collapsed"]), ("flipped (caps)", c["flipped"])) if v]
        repairs.append(f"removed {sum(c.values())} zero-area faces ({', '.join(parts)})")
    _edge_report(m, where)
    if not m.is_winding_consistent:
        before = np.asarray(m.faces).copy()
        trimesh.repair.fix_winding(m)
        if not m.is_winding_consistent:
            raise InputError(where, "mesh faces cannot be oriented consistently (a non-orientable "
                             f"surface); {_REMEDY}")
        n = int(np.sum(np.any(np.asarray(m.faces) != before, axis=1)))
        repairs.append(f"reoriented {n} faces for a consistent winding")
    if m.volume < 0:
        m.invert()
        repairs.append("inverted the winding (faces pointed inward: negative volume)")
    return m, repairs


def _closed(mesh) -> bool:
    """Every edge shared by exactly two faces."""
    return bool(np.all(edge_use_counts(mesh) == 2))


def edge_use_counts(mesh) -> np.ndarray:
    """(e,) int: for each distinct undirected edge, how many face sides use it (sort-based)."""
    E = np.sort(np.asarray(mesh.faces, np.int64)[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    code = np.sort(E[:, 0] * (int(E.max(initial=0)) + 1) + E[:, 1])
    if code.size == 0:
        return np.zeros(0, int)
    starts = np.flatnonzero(np.concatenate([[True], code[1:] != code[:-1]]))
    return np.diff(np.concatenate([starts, [code.size]]))


def _candidate_pairs(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (a < b) of boxes [lo, hi] (n, 3) that overlap, by a uniform-grid hash.

    The cell is the median box extent; a box is entered in every cell
    it touches (all of them, enumerated with ``np.repeat``), boxes sharing a
    cell are candidate pairs, and pairs whose boxes do not overlap are
    dropped. Vectorised: no per-face Python work.
    """
    n = len(lo)
    ext = np.max(hi - lo, axis=1)
    cell = float(np.median(ext)) or float(np.max(ext)) or 1.0
    origin = lo.min(axis=0)
    i0 = np.floor((lo - origin) / cell).astype(np.int64)
    i1 = np.floor((hi - origin) / cell).astype(np.int64)
    span = i1 - i0 + 1                                             # (n, 3)
    count = np.prod(span, axis=1)
    owner = np.repeat(np.arange(n, dtype=np.int64), count)
    k = np.arange(owner.size, dtype=np.int64) - np.repeat(np.cumsum(count) - count, count)
    sy, sz = span[owner, 1], span[owner, 2]
    c = i0[owner] + np.stack([k // (sy * sz), (k // sz) % sy, k % sz], axis=1)
    dims = i1.max(axis=0) + 1
    keys = (c[:, 0] * dims[1] + c[:, 1]) * dims[2] + c[:, 2]
    order = np.lexsort((owner, keys))
    keys, owner = keys[order], owner[order]
    # all pairs within each run of equal keys: entry p pairs with p+1 .. end of its run
    start = np.flatnonzero(np.concatenate([[True], keys[1:] != keys[:-1]]))
    size = np.diff(np.concatenate([start, [len(keys)]]))
    run_end = np.repeat(start + size, size)                        # (m,) one past the run
    p = np.arange(len(keys), dtype=np.int64)
    partners = run_end - p - 1
    total = int(partners.sum())
    if total == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    first = np.repeat(p, partners)
    second = first + 1 + (np.arange(total, dtype=np.int64)
                          - np.repeat(np.cumsum(partners) - partners, partners))
    a, b = owner[first], owner[second]
    a, b = np.minimum(a, b), np.maximum(a, b)
    code = np.sort(a * n + b)
    code = code[np.concatenate([[True], code[1:] != code[:-1]])]
    a, b = code // n, code % n
    keep = (a != b) & np.all(lo[a] <= hi[b], axis=1) & np.all(lo[b] <= hi[a], axis=1)
    return a[keep], b[keep]


def self_intersections(mesh: trimesh.Trimesh, limit: int = 10) -> np.ndarray:
    """(k, 2) int: pairs of faces of ``mesh`` whose interiors cross (at most ``limit``).

    Candidate pairs are faces with overlapping bounding boxes
    (:func:`_candidate_pairs`, a uniform-grid hash); pairs sharing a vertex
    are skipped; each remaining pair is tested by the segment-triangle
    (Möller–Trumbore) test of the three edges of each face against the
    other. Coplanar overlaps are not detected.
    """
    T = np.asarray(mesh.triangles, float)
    F = np.asarray(mesh.faces, np.int64)
    pad = 1e-12 * float(np.linalg.norm(mesh.extents))
    a, b = _candidate_pairs(T.min(axis=1) - pad, T.max(axis=1) + pad)
    share = np.zeros(len(a), bool)
    for i in range(3):
        for j in range(3):
            share |= F[a, i] == F[b, j]
    a, b = a[~share], b[~share]
    if a.size == 0:
        return np.zeros((0, 2), int)
    hit = np.zeros(len(a), bool)
    for A, B in ((a, b), (b, a)):
        for k in range(3):
            P0, P1 = T[A, k], T[A, (k + 1) % 3]
            hit |= _segment_hits_triangle(P0, P1, T[B])
    pairs = np.stack([a[hit], b[hit]], axis=1)
    return pairs[:limit]


def _segment_hits_triangle(P0, P1, tri) -> np.ndarray:
    """(k,) bool: segment P0[j]–P1[j] crosses the interior of triangle tri[j] (k, 3, 3)."""
    d = P1 - P0
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    h = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, h)
    L = np.linalg.norm(d, axis=1) * np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
    ok = np.abs(det) > SELF_INTERSECTION_TOL * np.maximum(L, 1e-300)
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = P0 - tri[:, 0]
    u = inv * np.einsum("ij,ij->i", s, h)
    q = np.cross(s, e1)
    v = inv * np.einsum("ij,ij->i", d, q)
    t = inv * np.einsum("ij,ij->i", e2, q)
    eps = SELF_INTERSECTION_TOL
    return ok & (u > eps) & (v > eps) & (u + v < 1 - eps) & (t > eps) & (t < 1 - eps)


def one_body(mesh: trimesh.Trimesh, body=None, where: str = "object"):
    """Make the object one rigid, closed surface with nothing buried inside.

    The mesh is split into connected bodies. A body whose surface crosses
    itself is refused. Several bodies are united with manifold3d's exact
    boolean (``trimesh.boolean.union(engine="manifold")``): overlapping or
    nested bodies become one solid whose surface holds no face inside the
    object (a contact can never snap onto a buried face). If the union still
    has several disjoint pieces the file must name one with ``body``: an
    index into the pieces sorted by decreasing volume (0 = largest) or
    ``largest``.

    Returns
    -------
    mesh : trimesh.Trimesh
    repairs : list of str
    """
    repairs = []
    bodies = mesh.split(only_watertight=False)
    if len(bodies) <= 1:
        bodies = [mesh]
    for k, bd in enumerate(bodies):
        hits = self_intersections(bd, limit=1)
        if len(hits):
            raise InputError(f"{where}.mesh", f"the surface of body {k} crosses itself (faces "
                             f"{hits[0][0]} and {hits[0][1]}): such a surface bounds no solid; "
                             "split it into closed bodies that may overlap (they are united), "
                             "or fix it in a mesh tool")
    if len(bodies) > 1:
        for bd in bodies:
            if bd.volume < 0:
                bd.invert()
        try:
            union = trimesh.boolean.union(bodies, engine="manifold")
        except Exception as exc:  # manifold3d missing or failing: say so
            raise InputError(f"{where}.mesh", f"{len(bodies)} bodies could not be united "
                             f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}); "
                             "install manifold3d or unite them in a mesh tool") from None
        pieces = union.split(only_watertight=False) if len(union.faces) else []
        if len(pieces) < len(bodies):
            repairs.append(f"united {len(bodies)} overlapping bodies into "
                           f"{len(pieces)} solid{'s' if len(pieces) > 1 else ''} (manifold3d "
                           f"boolean union; {len(mesh.faces)} -> {len(union.faces)} faces)")
        if len(pieces) == 1:
            return pieces[0], repairs
        pieces = sorted(pieces, key=lambda p: -abs(p.volume))
        if body is None:
            vols = ", ".join(f"{abs(p.volume):.4g}" for p in pieces[:5])
            raise InputError(f"{where}.body", f"the mesh holds {len(pieces)} disjoint bodies "
                             f"(volumes {vols}{', ...' if len(pieces) > 5 else ''}), not one rigid "
                             "object; name one with body: INDEX (0 = largest) or body: largest")
        if isinstance(body, str) and body.strip().lower() == "largest":
            k = 0
        elif isinstance(body, int) and not isinstance(body, bool) and 0 <= body < len(pieces):
            k = body
        else:
            raise InputError(f"{where}.body", f"must be 'largest' or an index 0..{len(pieces) - 1} "
                             f"(bodies sorted by decreasing volume), got {body!r}")
        repairs.append(f"kept body {k} of {len(pieces)} disjoint bodies (volume "
                       f"{abs(pieces[k].volume):.4g})")
        return pieces[k], repairs
    if body not in (None, 0, "largest"):
        raise InputError(f"{where}.body", f"the mesh holds one body; body must be 0 or 'largest', "
                         f"got {body!r}")
    return mesh, repairs


def closest_on_triangles(q, tris, centroids, radii, first: int = 8):
    """Exact closest point of a set of triangles to q, touching few of them.

    A triangle's points lie within ``radii[j]`` of ``centroids[j]``, so
    ``‖q − c_j‖ − r_j`` is a lower bound of its distance: the ``first``
    triangles with the smallest bounds are measured exactly, then every
    triangle whose bound does not exceed the best distance so far (usually
    none). Ties go to the lowest index.

    Parameters
    ----------
    q : (3,) float
    tris : (k, 3, 3) float
    centroids : (k, 3) float
    radii : (k,) float

    Returns
    -------
    j : int
        Index of the closest triangle.
    point : (3,) float
    distance : float
    """
    lb = np.linalg.norm(centroids - q[None, :], axis=1) - radii
    k = len(lb)
    m = min(first, k)
    cand = np.argpartition(lb, m - 1)[:m] if m < k else np.arange(k)
    cp = trimesh.triangles.closest_point(tris[cand], np.repeat(q[None, :], len(cand), axis=0))
    d = np.linalg.norm(cp - q[None, :], axis=1)
    best = float(d.min())
    more = np.setdiff1d(np.flatnonzero(lb <= best * (1 + 1e-12) + 1e-300), cand)
    if more.size:
        cp2 = trimesh.triangles.closest_point(tris[more], np.repeat(q[None, :], len(more), axis=0))
        cand = np.concatenate([cand, more])
        cp = np.vstack([cp, cp2])
        d = np.concatenate([d, np.linalg.norm(cp2 - q[None, :], axis=1)])
    dmin = d.min()
    ties = np.flatnonzero(d <= dmin)
    i = ties[np.argmin(cand[ties])]
    return int(cand[i]), cp[i], float(d[i])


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
        self.repairs = []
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
        self._centroids = self.triangles.mean(axis=1)                 # (F, 3)
        self._radii = np.max(np.linalg.norm(self.triangles - self._centroids[:, None, :],
                                            axis=2), axis=1)           # (F,)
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
        point = np.asarray(point, float).reshape(3)
        f, pt, dist = closest_on_triangles(point, self.triangles, self._centroids, self._radii)
        pt = np.asarray(pt, float)
        return pt, self.normal_at(pt, f), dist, f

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
            raise InputError(f"{where}.position", f"is {dist:.3g}{self._u} away from its mesh surface")
        rho = float(rho)
        reach, (ru, feat) = self._reach(pt, f, rho, cross_sharp=allow_singular)
        if not allow_singular and rho > ru * (1 + 1e-12):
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
        j, cp, _ = closest_on_triangles(q, self.tris, self.surface._centroids[self.faces],
                                        self.surface._radii[self.faces])
        return j, cp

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

    def _face_bounds(self, u, ctype: ContactType, mu: float, mu_s: float,
                     smooth: bool | None = None) -> np.ndarray:
        """(k,) upper bounds of ζ_i(u, ·) over each face's piece (supergradient bounds).

        ζ_i is concave on each face's plane, so its linearisation at any point
        of the plane bounds it above. Two bounds are taken and the smaller
        kept: at the disc centre c_f over the disc (ζ + ‖g‖ a_f), and at the
        triangle's centroid over the triangle (ζ + max over the three corners
        of g·(v − centroid)) — the second is what makes pruning work on fine
        meshes, where a face is much smaller than the disc.
        """
        u = np.asarray(u, float)
        phi = u[3:]
        z_c, g_c, d_c = self._zeta_grad_at(u, ctype, mu, mu_s, np.zeros((len(self.faces), 2)))
        bound_disc = z_c + np.linalg.norm(g_c, axis=1) * self.disc_radius
        P = np.asarray(self.tri2d)                                               # (k, 3, 2)
        p0 = P.mean(axis=1)                                                      # (k, 2)
        z_t, g_t, d_t = self._zeta_grad_at(u, ctype, mu, mu_s, p0)
        rel = P - p0[:, None, :]
        bound_tri = z_t + np.max(np.einsum("kvj,kj->kv", rel, g_t), axis=1)
        use_tri = bound_tri < bound_disc
        bound = np.where(use_tri, bound_tri, bound_disc)
        if self.smooth if smooth is None else smooth:
            # ζ_i is Lipschitz in n: |Δd_n| ≤ ‖δ‖‖Δn‖, ‖Δd_t‖ ≤ 2‖δ‖‖Δn‖, |Δd_s| ≤ ‖φ‖‖Δn‖,
            # with ‖δ‖ ≤ ‖δ(x0)‖ + ‖φ‖·(distance from x0) on the piece; ‖Δn‖ ≤ normal_dev
            R_tri = np.max(np.linalg.norm(rel, axis=2), axis=1)
            dmax = np.where(use_tri, np.linalg.norm(d_t, axis=1) + np.linalg.norm(phi) * R_tri,
                            np.linalg.norm(d_c, axis=1) + np.linalg.norm(phi) * self.disc_radius)
            if ctype is ContactType.FPC:
                lip = dmax
            else:
                lip = (1.0 + 2.0 * mu) * dmax + (mu_s * np.linalg.norm(phi) if ctype.is_soft else 0.0)
            bound = bound + lip * self.normal_dev
        return bound

    def _zeta_grad_at(self, u, ctype: ContactType, mu: float, mu_s: float, p2):
        """ζ_i with each face's flat normal at in-face points p2 (k, 2), a supergradient
        in p2 (k, 2) and the movement δ (k, 3) there."""
        eps, phi = u[:3], u[3:]
        n = self.normals
        x = self.disc_center + np.einsum("kij,kj->ki", self.frames, p2)
        delta = eps[None, :] + np.cross(phi[None, :], x)                         # (k, 3)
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
        return zeta, g, delta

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
        flat_bound = (self._face_bounds(np.asarray(u, float), ctype, mu, mu_s, smooth=False)
                      if self.smooth else bound)
        for j in np.argsort(-bound):
            if self.disc_radius[j] <= 0:
                continue
            if bound[j] <= best[1]:
                break
            p2, z_flat = max_margin_affine(u, ctype, mu, mu_s, self.disc_center[j], self.frames[j],
                                      self.normals[j], float(self.disc_radius[j]),
                                      self.lin_A[j], self.lin_b[j])
            if self.smooth:
                # the smooth ζ_i differs from the flat one by at most the Lipschitz term of the
                # bound (lip · normal_dev); polish only if that can still beat the best
                slack = bound[j] - flat_bound[j]
                if z_flat + slack <= best[1]:
                    continue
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
                "normals", "name", "type", "repair", "body"}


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
    repair : bool, optional
        Default true: :func:`repair_mesh` merges seam-duplicated vertices,
        drops duplicate and zero-area faces and fixes the winding, and
        :func:`one_body` unites overlapping bodies; every repair is listed in
        the surface's ``repairs``. ``false`` refuses a mesh that needs any of
        them, naming what would have been done.
    body : int or "largest", optional
        For a mesh of several disjoint bodies (after uniting overlapping
        ones): which one is the object, by decreasing volume (0 = largest).
        Without it such a mesh is refused.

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
    repair = obj_spec.get("repair", True)
    if not isinstance(repair, bool):
        raise InputError(f"{where}.repair", "must be true or false")
    try:
        loaded = trimesh.load(str(path), force="mesh", process=True)
    except Exception as exc:  # trimesh raises many kinds
        raise InputError(f"{where}.mesh", f"cannot read {path.name}: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(getattr(loaded, "faces", [])) == 0:
        raise InputError(f"{where}.mesh", f"{path.name} holds no triangle mesh")
    if scale != 1.0:
        loaded.apply_scale(scale)
    fixed, repairs = repair_mesh(loaded, f"{where}.mesh")
    fixed, more = one_body(fixed, obj_spec.get("body"), where)
    repairs += more
    if repairs and not repair:
        raise InputError(f"{where}.mesh", f"needs repairs ({'; '.join(repairs)}) and "
                         f"{where}.repair is false; remove 'repair: false' to let them be made")
    loaded = fixed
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
    gunits = str(obj_spec.get("grasp_units", "mm")).lower()
    surf = MeshSurface(loaded, name=str(obj_spec.get("name", path.stem)), where=f"{where}.mesh",
                       normals=normals, **kw)
    surf.repairs = list(repairs)
    surf.units = gunits if gunits in LENGTH_UNITS else ""
    return surf


def parse_mesh_surface(spec: dict, where: str, position, normal) -> MeshSurface:
    """``SURFACE_TYPES["mesh"]``: a contact's own ``surface: {type: mesh, mesh: PATH}``.

    Relative paths are taken from the current directory (grasp files should
    prefer the top-level ``object`` entry, resolved next to the file).
    """
    return load_mesh_object({k: v for k, v in spec.items() if k != "type"}, ".", where)
