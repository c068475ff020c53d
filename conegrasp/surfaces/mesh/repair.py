"""Is a triangle mesh an object? Validation and safe repair of a loaded mesh.

A contact surface must be one closed, outward-oriented two-manifold that
bounds one solid. :func:`validate_mesh` says in one line why a mesh is not;
:func:`repair_mesh` fixes what can be fixed without changing the surface
(seam-duplicated vertices, duplicate and zero-area faces, winding) and
:func:`one_body` unites overlapping bodies (manifold3d's exact boolean) or
picks one of several disjoint ones. Each repair is reported as a sentence. Where a
surface crosses itself is found by :mod:`conegrasp.surfaces.mesh.crossings`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import trimesh

from ...errors import InputError
from .crossings import (SELF_INTERSECTION_TOL, crossing_segments, self_intersections,
                        star_certificate, winding_number)

DEGENERATE_AREA_REL = 1e-12
"""A face whose area is below this times the squared bounding-box diagonal is
degenerate."""


def validate_mesh(mesh: trimesh.Trimesh, where: str = "object.mesh") -> "Topology":
    """Raise :class:`InputError` with a one-line reason if the mesh is unusable.

    Checks, in order: non-empty, finite vertices, no degenerate (zero-area)
    faces, every edge shared by exactly two faces (closed and manifold),
    consistent winding, outward orientation (positive volume). Returns the
    mesh's :class:`Topology` (its face adjacency, for the surface).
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
    topo = mesh_topology(mesh.faces)
    counts = topo.counts
    if np.any(counts > 2):
        raise InputError(where, f"mesh is not manifold: {int(np.sum(counts > 2))} edges are "
                         "shared by more than two faces")
    if np.any(counts == 1):
        raise InputError(where, f"mesh is not closed: {int(np.sum(counts == 1))} boundary edges "
                         "(holes)")
    if not topo.winding_consistent:
        raise InputError(where, "mesh faces are not consistently oriented (mixed winding)")
    if signed_volume(mesh) <= 0:
        raise InputError(where, "mesh faces are oriented inward (negative volume); "
                         "flip the winding")
    return topo




MAX_SLIVER_REPAIRS = 1000
"""Most degenerate faces :func:`repair_mesh` fixes one by one; beyond that the
mesh is refused (remesh it)."""

NEEDLE_RATIO = 1e-2
"""A degenerate face whose shortest edge is below this fraction of its longest
is a *needle* (its short edge is collapsed); otherwise it is a *cap* (a vertex
on the opposite edge: that edge is flipped, which leaves the surface as it
was)."""

_REMEDY = ("repair it in a mesh tool (e.g. trimesh: mesh.fill_holes(), or "
           "MeshLab/Blender 'make manifold') and save it again")


def _face_cross(V, F) -> np.ndarray:
    """(F, 3): (v1 − v0) × (v2 − v0) of each face, twice its area times its unit normal."""
    A = V[F[:, 0]]
    return np.cross(V[F[:, 1]] - A, V[F[:, 2]] - A)


def _degenerate(V, F, area_tol, N=None) -> np.ndarray:
    """(k,) indices of faces with a repeated vertex or an area at most ``area_tol``
    (``N``: their :func:`_face_cross`, if at hand)."""
    rep = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])
    N = _face_cross(V, F) if N is None else N
    area = 0.5 * np.sqrt(np.einsum("ij,ij->i", N, N))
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


def _edge_report(counts, where) -> None:
    """Raise if a mesh with these edge-use ``counts`` (:attr:`Topology.counts`) is not a
    closed two-manifold, with the remedy."""
    if np.any(counts > 2):
        raise InputError(where, f"mesh is not manifold: {int(np.sum(counts > 2))} edges are "
                         f"shared by more than two faces; {_REMEDY}")
    if np.any(counts == 1):
        raise InputError(where, f"mesh is not closed: {int(np.sum(counts == 1))} boundary edges "
                         f"(holes); {_REMEDY}")


def repair_mesh(mesh: trimesh.Trimesh, where: str = "object.mesh"):
    """:func:`repair_with_topology` without the topology: (mesh, repairs)."""
    m, repairs, _ = repair_with_topology(mesh, where)
    return m, repairs


def repair_with_topology(mesh: trimesh.Trimesh, where: str = "object.mesh"):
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
    topology : Topology
        Of the returned mesh's faces (for :func:`one_body` and the surface).
    """
    repairs = []
    m = mesh.copy()
    if len(m.faces) == 0:
        raise InputError(where, "mesh has no faces")
    used = np.flatnonzero(np.bincount(np.asarray(m.faces).ravel(), minlength=len(m.vertices)))
    if not np.all(np.isfinite(m.vertices[used])):
        raise InputError(where, "mesh has non-finite vertex coordinates")
    diag = float(np.linalg.norm(np.ptp(m.vertices[used], axis=0)))
    if diag <= 0:
        raise InputError(where, "mesh has zero size")
    topo = mesh_topology(m.faces)        # valid while the faces are unchanged
    counts = topo.counts
    if not np.all(counts == 2):
        n0 = len(np.unique(m.faces))
        m.merge_vertices(merge_tex=True, merge_norm=True)
        topo = None
        n1 = len(np.unique(m.faces))
        if n1 < n0:
            repairs.append(f"merged {n0 - n1} vertices duplicated at texture/normal seams")
    keep = np.zeros(len(m.faces), bool)
    keep[trimesh.grouping.unique_rows(np.sort(m.faces, axis=1))[0]] = True
    if not keep.all():
        n = int((~keep).sum())
        m.update_faces(keep)
        topo = None
        repairs.append(f"dropped {n} duplicate face{'s' if n > 1 else ''}")
    area_tol = DEGENERATE_AREA_REL * diag ** 2
    V, F = np.asarray(m.vertices, float), np.asarray(m.faces, int)
    N = _face_cross(V, F)                            # for the areas and the volume
    volume = None                                    # Σ v0·N / 6 while these faces stand
    if _degenerate(V, F, area_tol, N).size:
        V, F, c = _fix_degenerate(V, F, area_tol, where)
        m = trimesh.Trimesh(V, F, process=False)
        m.remove_unreferenced_vertices()
        topo = None
        parts = [f"{v} {k}" for k, v in (("dropped", c["dropped"]), ("collapsed (needles)",
                 c["collapsed"]), ("flipped (caps)", c["flipped"])) if v]
        repairs.append(f"removed {sum(c.values())} zero-area faces ({', '.join(parts)})")
    else:
        volume = float(np.einsum("ij,ij->", V[F[:, 0]], N)) / 6.0
    if topo is None:
        topo = mesh_topology(m.faces)
    _edge_report(topo.counts, where)
    if not topo.winding_consistent:
        before = np.asarray(m.faces).copy()
        trimesh.repair.fix_winding(m)
        topo = mesh_topology(m.faces)
        if not topo.winding_consistent:
            raise InputError(where, "mesh faces cannot be oriented consistently (a non-orientable "
                             f"surface); {_REMEDY}")
        n = int(np.sum(np.any(np.asarray(m.faces) != before, axis=1)))
        repairs.append(f"reoriented {n} faces for a consistent winding")
        volume = None
    if (signed_volume(m) if volume is None else volume) < 0:
        m.invert()              # reverses every face: the same edges and adjacency
        repairs.append("inverted the winding (faces pointed inward: negative volume)")
    return m, repairs, topo


def signed_volume(mesh) -> float:
    """Volume enclosed by a closed mesh, negative for inward faces (Σ v0·(v1 × v2) / 6;
    trimesh's ``volume`` computes all mass properties for it)."""
    T = np.asarray(mesh.triangles, float)
    return float(np.einsum("ij,ij->", T[:, 0], np.cross(T[:, 1], T[:, 2]))) / 6.0


def edge_use_counts(mesh) -> np.ndarray:
    """(e,) int: for each distinct undirected edge, how many face sides use it
    (:attr:`Topology.counts` of :func:`mesh_topology`)."""
    return mesh_topology(mesh.faces).counts


class Topology(NamedTuple):
    """Edge structure of a triangle mesh from one sort (:func:`mesh_topology`)."""

    counts: np.ndarray
    """(e,) int: face sides using each distinct undirected edge, edges in lexicographic
    order."""
    winding_consistent: bool | None
    """Whether the two faces of every edge traverse it in opposite directions (None
    unless every edge is used exactly twice)."""
    adjacency: np.ndarray
    """(A, 2) int: faces sharing an edge used by exactly two of them, each row
    ascending, in the order of the edges (trimesh's ``face_adjacency`` rows, in
    another order)."""
    adjacency_edges: np.ndarray
    """(A, 2) int: the vertices of each such edge, ascending (as trimesh's
    ``face_adjacency_edges``)."""


def mesh_topology(faces) -> Topology:
    """Edge counts, winding and face adjacency of ``faces`` (F, 3) from one argsort.

    Each face side becomes the code ``min·(V + 1) + max`` of its two vertices;
    one stable sort of the 3F codes groups the sides of each edge, edges in
    lexicographic order. The adjacency holds trimesh's ``face_adjacency`` rows
    with their edges (tested); the one sort replaces separate ones for the
    edge counts, the winding check and trimesh's adjacency on every load.
    """
    F = np.asarray(faces, np.int64).reshape(-1, 3)
    E = F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)                    # side k belongs to face k // 3
    if len(E) == 0:
        z = np.zeros((0, 2), np.int64)
        return Topology(np.zeros(0, int), None, z, z)
    lo, hi = np.minimum(E[:, 0], E[:, 1]), np.maximum(E[:, 0], E[:, 1])
    code = lo * (int(hi.max()) + 1) + hi
    order = np.argsort(code, kind="stable")
    cs = code[order]
    starts = np.flatnonzero(np.concatenate([[True], cs[1:] != cs[:-1]]))
    counts = np.diff(np.concatenate([starts, [cs.size]]))
    pair = starts[counts == 2]
    i, j = order[pair], order[pair + 1]                            # the two sides of each edge
    winding = bool(np.all(E[i, 0] != E[j, 0])) if np.all(counts == 2) else None
    fa, fb = i // 3, j // 3
    keep = fa != fb
    fa, fb, i = fa[keep], fb[keep], i[keep]
    adjacency = np.stack([np.minimum(fa, fb), np.maximum(fa, fb)], axis=1)
    return Topology(counts, winding, adjacency, np.stack([lo[i], hi[i]], axis=1))


def one_body(mesh: trimesh.Trimesh, body=None, where: str = "object",
             topology: Topology | None = None, refuse_crossings: bool = True):
    """Make the object one rigid, closed surface with nothing buried inside.

    The mesh is split into connected bodies. A body whose surface crosses
    itself is refused (unless ``refuse_crossings`` is false: then the caller
    looks for the crossings in the result, as
    :func:`~conegrasp.surfaces.mesh.load.load_object_mesh` does). Several bodies are united with manifold3d's exact
    boolean (``trimesh.boolean.union(engine="manifold")``): overlapping or
    nested bodies become one solid whose surface holds no face inside the
    object (a contact can never snap onto a buried face). If the union still
    has several disjoint pieces the file must name one with ``body``: an
    index into the pieces sorted by decreasing volume (0 = largest) or
    ``largest``.

    ``topology`` is the mesh's :class:`Topology` if at hand (from
    :func:`repair_with_topology`); its face adjacency splits the bodies.

    Returns
    -------
    mesh : trimesh.Trimesh
    repairs : list of str
    """
    repairs = []
    adjacency = (mesh_topology(mesh.faces) if topology is None else topology).adjacency
    # one connected body (the common case): no split copies
    labels = trimesh.graph.connected_component_labels(adjacency, node_count=len(mesh.faces))
    bodies = mesh.split(only_watertight=False) if labels.max(initial=0) > 0 else []
    if len(bodies) <= 1:
        bodies = [mesh]
    for k, bd in enumerate(bodies if refuse_crossings else ()):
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
