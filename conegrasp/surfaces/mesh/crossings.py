"""Where a triangle mesh crosses itself, and whether it is star-shaped.

:func:`self_intersections` finds the face pairs that cross (a uniform-grid hash of the
faces' boxes, then exact segment–triangle tests); :func:`crossing_segments` gives the
segments where they cross, :func:`winding_number` whether a point is inside, and
:func:`star_certificate` whether every face is seen from the centre.
"""

from __future__ import annotations

import numpy as np
import trimesh

BOX_PAD_REL = 1e-12
"""Padding of each face's bounding box, relative to the mesh's bounding-box
diagonal, in the search for self-intersections (so that boxes that only touch
still count as overlapping)."""

SELF_INTERSECTION_TOL = 1e-9
"""Relative tolerance (of an edge's length) of the segment-triangle tests
that look for self-intersections."""

STAR_MARGIN_REL = 1e-9
"""Least distance, relative to the mesh's diagonal, from the centre to every
face's plane for :func:`star_certificate` to hold."""


def _candidate_pairs(lo: np.ndarray, hi: np.ndarray,
                     faces: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (a < b) of boxes [lo, hi] (n, 3) that overlap, by a uniform-grid hash.

    The cell is the median box extent; a box is entered in every cell
    it touches (all of them, enumerated with ``np.repeat``), boxes sharing a
    cell are candidate pairs, and pairs whose boxes do not overlap are
    dropped. With ``faces`` (n, 3) vertex indices, pairs of faces sharing a
    vertex are dropped first (on a fine mesh nearly every overlapping pair is
    a pair of neighbours). Vectorised: no per-face Python work.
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
    off = np.stack([k // (sy * sz), (k // sz) % sy, k % sz], axis=1)   # cell − i0 of the owner
    c = i0[owner] + off
    dims = i1.max(axis=0) + 1
    keys = (c[:, 0] * dims[1] + c[:, 1]) * dims[2] + c[:, 2]
    # bit j: this cell is the owner's lowest along axis j. Two boxes share the cells of the
    # intersection of their ranges; the lowest of those is, on each axis, the larger of the two
    # lowest, so a pair is kept in the one shared cell where every axis is some owner's lowest
    low = ((off[:, 0] == 0) | ((off[:, 1] == 0) << 1) | ((off[:, 2] == 0) << 2)).astype(np.uint8)
    order = np.lexsort((owner, keys))
    keys, owner, low = keys[order], owner[order], low[order]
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
    once = (low[first] | low[second]) == 7
    a, b = owner[first[once]], owner[second[once]]   # a < b: owners ascend within a run
    if faces is not None:
        F = np.asarray(faces, np.int32)
        Fa, Fb = F[a], F[b]
        keep = np.ones(len(a), bool)
        for i in range(3):
            for j in range(3):
                keep &= Fa[:, i] != Fb[:, j]
        a, b = a[keep], b[keep]
    for ax in range(3):                          # box overlap, one axis at a time
        keep = (lo[a, ax] <= hi[b, ax]) & (lo[b, ax] <= hi[a, ax])
        a, b = a[keep], b[keep]
    return a, b


def self_intersections(mesh: trimesh.Trimesh, limit: int | None = 10,
                       star: bool = True) -> np.ndarray:
    """(k, 2) int: pairs of faces of ``mesh`` whose interiors cross (at most ``limit``;
    ``None``: all of them, sorted).

    Candidate pairs are faces with overlapping bounding boxes
    (:func:`_candidate_pairs`, a uniform-grid hash); pairs sharing a vertex
    are skipped; each remaining pair is tested by the segment-triangle
    (Möller–Trumbore) test of the three edges of each face against the
    other. Coplanar overlaps are not detected. A closed surface that
    :func:`star_certificate` shows star-shaped skips the pair search: it
    cannot cross itself (``star=False`` searches anyway).
    """
    T = np.asarray(mesh.triangles, float)
    if star and star_certificate(T):
        return np.zeros((0, 2), int)
    F = np.asarray(mesh.faces, np.int64)
    pad = BOX_PAD_REL * float(np.linalg.norm(mesh.extents))
    a, b = _candidate_pairs(T.min(axis=1) - pad, T.max(axis=1) + pad, faces=F)
    if a.size == 0:
        return np.zeros((0, 2), int)
    hit = np.zeros(len(a), bool)
    for A, B in ((a, b), (b, a)):
        for k in range(3):
            P0, P1 = T[A, k], T[A, (k + 1) % 3]
            hit |= _segment_hits_triangle(P0, P1, T[B])
    pairs = np.stack([a[hit], b[hit]], axis=1)
    if limit is None:
        return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
    return pairs[:limit]


def crossing_segments(T: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """(k, 2, 3): where each crossing face pair of :func:`self_intersections` meets.

    Two triangles that cross meet along a segment whose ends are points where an edge of
    one pierces the other; each end is one of those (up to six) piercing points, and the
    segment is taken between the two of them farthest apart (a single point if only one
    is found within the tolerances).
    """
    T = np.asarray(T, float)
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    out = np.zeros((len(pairs), 2, 3))
    if len(pairs) == 0:
        return out
    pts, ok = [], []
    for A, B in ((pairs[:, 0], pairs[:, 1]), (pairs[:, 1], pairs[:, 0])):
        for k in range(3):
            P0, P1 = T[A, k], T[A, (k + 1) % 3]
            hit, t = _segment_hits_triangle(P0, P1, T[B], with_t=True)
            pts.append(P0 + t[:, None] * (P1 - P0))
            ok.append(hit)
    P = np.stack(pts, axis=1)                                     # (k, 6, 3)
    H = np.stack(ok, axis=1)                                      # (k, 6)
    none = ~H.any(axis=1)                     # tolerances: the face's centroid stands in
    P[none, 0] = T[pairs[none, 0]].mean(axis=1)
    H[none, 0] = True
    D = np.linalg.norm(P[:, :, None] - P[:, None], axis=3)        # (k, 6, 6)
    D[~(H[:, :, None] & H[:, None, :])] = -1.0
    best = np.argmax(D.reshape(len(pairs), -1), axis=1)
    rows = np.arange(len(pairs))
    out[:, 0], out[:, 1] = P[rows, best // 6], P[rows, best % 6]
    return out


def winding_number(T: np.ndarray, point) -> float:
    """Winding number of the closed triangle surface ``T`` (F, 3, 3) about ``point``:
    the faces' solid angles seen from it (Van Oosterom–Strackee) over 4π. 0 outside the
    object, 1 inside, 2 or more inside surface that a self-crossing mesh buries."""
    a, b, c = (np.asarray(T[:, k], float) - np.asarray(point, float) for k in range(3))
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    num = np.einsum("ij,ij->i", a, np.cross(b, c))
    den = (la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", a, c) * lb
           + np.einsum("ij,ij->i", b, c) * la)
    return float(np.sum(2.0 * np.arctan2(num, den))) / (4.0 * np.pi)


def star_certificate(T: np.ndarray) -> bool:
    """True if the closed triangle surface ``T`` (F, 3, 3) is star-shaped about its centroid,
    which proves that no two of its faces cross.

    The test: the volume centroid c lies strictly on the same side of every
    face's plane (by ``STAR_MARGIN_REL`` of the diagonal) as the face's
    orientation says, and the faces' solid angles seen from c (Van
    Oosterom–Strackee) sum to 4π, not a multiple of it. Then the central
    projection of the surface onto the unit sphere about c is, face by face,
    an orientation-keeping injection, and its degree (the winding number
    about c, Σ Ω / 4π) is 1: a generic direction has exactly one preimage.
    Two faces whose interiors crossed would give an open set of directions
    with two preimages, so none cross. Convex meshes pass; so do many
    non-convex ones (a bunny about its centroid may not). ``False`` proves
    nothing: :func:`self_intersections` then searches face pairs.
    """
    T = np.asarray(T, float)
    if T.ndim != 3 or len(T) < 4 or not np.all(np.isfinite(T)):
        return False
    # coordinates as contiguous (3, F) columns: the products below are plain vector ops
    o = T[0, 0].copy()                                       # an origin near the surface
    A, B, C = (np.ascontiguousarray((T[:, k] - o).T) for k in range(3))

    def cross(x, y):
        return np.array([x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2],
                         x[0] * y[1] - x[1] * y[0]])

    def dot(x, y):
        return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]

    triple = dot(A, cross(B, C))                             # 6 × signed tetra volume
    vol = float(triple.sum())
    if not vol:
        return False
    c = (A + B + C) @ triple / (4.0 * vol)                   # volume centroid (about o)
    sign = 1.0 if vol > 0 else -1.0
    a, b, cc = A - c[:, None], B - c[:, None], C - c[:, None]
    N = cross(b - a, cc - a)                                 # face normal × 2 area
    diag = float(np.linalg.norm(np.max([A.max(axis=1), B.max(axis=1), C.max(axis=1)], axis=0)
                                - np.min([A.min(axis=1), B.min(axis=1), C.min(axis=1)], axis=0)))
    # distance of c from each face's plane, positive on the inner side of that face
    if not np.all(sign * dot(N, a) > STAR_MARGIN_REL * diag * np.sqrt(dot(N, N))):
        return False
    num = sign * dot(a, cross(b, cc))
    la, lb, lc = np.sqrt(dot(a, a)), np.sqrt(dot(b, b)), np.sqrt(dot(cc, cc))
    den = la * lb * lc + dot(a, b) * lc + dot(a, cc) * lb + dot(b, cc) * la
    omega = 2.0 * np.arctan2(num, den)                       # each in (0, 2π) here
    return bool(np.all(num > 0) and abs(float(omega.sum()) - 4.0 * np.pi) < 1.0)


def _segment_hits_triangle(P0, P1, tri, with_t: bool = False):
    """(k,) bool: segment P0[j]–P1[j] crosses the interior of triangle tri[j] (k, 3, 3)
    (``with_t``: also the (k,) segment parameters of the crossing points)."""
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
    hit = ok & (u > eps) & (v > eps) & (u + v < 1 - eps) & (t > eps) & (t < 1 - eps)
    return (hit, t) if with_t else hit
