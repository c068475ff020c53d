"""Where a planned grasp can be: candidate contacts and hand poses, and the hand's collisions.

The candidate generators of :func:`conegrasp.plan.plan` (its module docstring, step 1):

* :func:`antipodal_candidates`: parallel-jaw poses from an antipodal sampler (a surface point by
  area, a closing direction inside its friction cone, the exit point kept when the direction lies
  inside the friction cone there too and the pair fits in the opening), spread Poisson-disc-like
  in :func:`contact_distance`, posed with the first collision-free approach axis of
  :data:`APPROACHES` (:func:`hand_collides`) and re-closed with the gripper's pad bundles
  (:func:`jaw_candidate`);
* :func:`fingertip_candidates`: k surface points by area, :data:`FINGER_SEPARATION` apart.

A candidate is a dict: ``positions``, ``normals`` (inward), ``faces``, ``torsion_scale`` (the
touched patch's μ_s over the full pad's), ``fraction``, ``pose`` (16 floats, row-major, or None)
and ``width``. Lengths are in the object's unit.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import numpy as np

APPROACHES = 8
"""Approach directions tried per antipodal pair (perpendicular to the closing axis)."""

FINGER_SEPARATION = 0.15
"""k fingertips: the smallest distance between two contacts of a set, × the object's diagonal."""


# ---------------------------------------------------------------------------
# the hand body
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class HandBody:
    """Boxes of a parallel-jaw hand, in its hand frame (x closing, z approach), for collisions.

    Each finger is a box of thickness ``finger_thickness`` (along x, behind its
    pad face), width ``2 · finger_half_width`` (y), from ``depth − finger_length``
    to ``depth + pad_radius`` (z); the palm a box spanning both open fingers,
    ``palm_half_width`` in y, ``palm_depth`` thick in z below the fingers.
    :func:`hand_body` derives them from a gripper (a Panda-like proportion).
    """

    finger_thickness: float
    finger_half_width: float
    finger_length: float
    palm_half_width: float
    palm_depth: float


def hand_body(gripper) -> HandBody:
    """Panda-like proportions: fingers half the pad depth long, the palm a fifth of it thick."""
    h, d, a = gripper.half_opening, gripper.depth, gripper.pad_radius
    a = a if a > 0 else 0.1 * h
    return HandBody(finger_thickness=0.5 * a, finger_half_width=a, finger_length=0.5 * d,
                    palm_half_width=max(2.0 * a, 0.25 * h), palm_depth=0.2 * d)


def hand_boxes(gripper, body: HandBody, closed_x=None) -> list[tuple[np.ndarray, np.ndarray]]:
    """(lo, hi) corners of the hand's boxes in the hand frame; the fingers' boxes sweep from
    their open position to ``closed_x`` (the ± pads' x at contact, a small gap kept)."""
    h, d, a = gripper.half_opening, gripper.depth, max(gripper.pad_radius, 0.1 * gripper.half_opening)
    t, w, L = body.finger_thickness, body.finger_half_width, body.finger_length
    gap = max(gripper.compliance * a, 1e-3 * h)
    xp, xm = (h, -h) if closed_x is None else (closed_x[0] + gap, closed_x[1] - gap)
    z0, z1 = d - L, d + a
    boxes = [(np.array([xp, -w, z0]), np.array([h + t, w, z1])),
             (np.array([-h - t, -w, z0]), np.array([xm, w, z1])),
             (np.array([-h - t, -body.palm_half_width, z0 - body.palm_depth]),
              np.array([h + t, body.palm_half_width, z0]))]
    return boxes


def hand_collides(mesh, pose, gripper, body: HandBody | None = None, closed_x=None,
                  grid: int = 4) -> bool:
    """Whether the hand at ``pose`` penetrates the object (a sampled test).

    A box penetrates when a mesh vertex lies strictly inside it or one of a
    ``grid``³ lattice of points of the box lies inside the (closed) mesh
    (``trimesh``'s ray-parity ``contains``). Thin features between lattice
    points that carry no vertex inside the box can be missed.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Closed object mesh.
    pose : (4, 4) float
        Hand pose in the mesh frame.
    closed_x : (2,) float, optional
        x of the ± pads at contact (hand frame): the fingers' boxes sweep from open to there.
    """
    return bool(hands_collide(mesh, np.asarray(pose, float)[None], gripper, body,
                              None if closed_x is None else [closed_x], grid)[0])


def hands_collide(mesh, poses, gripper, body: HandBody | None = None, closed_x=None,
                  grid: int = 4) -> np.ndarray:
    """:func:`hand_collides` at many poses at once (one ``contains`` call for all of their
    lattice points): (m,) bool.

    Parameters
    ----------
    poses : (m, 4, 4) float
    closed_x : (m, 2) float, optional
        Per pose, as :func:`hand_collides`'s (None: the open hand at every pose).
    """
    body = body or hand_body(gripper)
    T = np.asarray(poses, float).reshape(-1, 4, 4)
    verts = np.asarray(mesh.vertices, float)
    s = (np.arange(grid) + 0.5) / grid
    lattice = np.stack(np.meshgrid(s, s, s, indexing="ij"), -1).reshape(-1, 3)
    hit = np.zeros(len(T), bool)
    pts, owner = [], []
    for k in range(len(T)):
        R, o = T[k, :3, :3], T[k, :3, 3]
        v = (verts - o) @ R   # vertices in the hand frame
        mine = []
        for lo, hi in hand_boxes(gripper, body, None if closed_x is None else closed_x[k]):
            if np.any(hi <= lo):
                continue
            if np.any(np.all((v > lo) & (v < hi), axis=1)):
                hit[k] = True
                break
            mine.append(lo + lattice * (hi - lo))
        if not hit[k] and mine:
            pts.append(np.concatenate(mine) @ R.T + o)
            owner.append(np.full(len(pts[-1]), k))
    if pts:
        inside = inside_test(mesh).contains(np.concatenate(pts))
        hit[np.unique(np.concatenate(owner)[inside])] = True
    return hit


class InsideTest:
    """Which points lie inside a closed mesh: the parity of the mesh's crossings of a vertical
    ray up from each point (trimesh's ``contains`` rule), the triangles bucketed once on a grid
    of their xy shadows so that a query tests only its cell's triangles (vertical triangles,
    which a vertical ray crosses only along their edges, are left out). A point whose ray
    passes within round-off of a shadow's edge is answered by ``mesh.contains`` instead."""

    def __init__(self, mesh):
        self.mesh = mesh
        tri = np.asarray(mesh.triangles, float)
        xy = tri[:, :, :2]
        self.lo, self.hi = xy.min(axis=(0, 1)), xy.max(axis=(0, 1))
        self.zmax = float(tri[:, :, 2].max())
        ext = np.maximum(self.hi - self.lo, 1e-300)
        self.eps = 1e-9 * float(ext.max())
        u, v = xy[:, 1] - xy[:, 0], xy[:, 2] - xy[:, 0]
        area = np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
        keep = np.flatnonzero(area > self.eps * float(ext.max()))
        self.tri = tri[keep]
        xy = xy[keep]
        cells = max(1, int(2 * np.sqrt(len(keep))))
        self.shape = np.maximum(1, np.round(cells * ext / ext.max())).astype(int)
        self.size = ext / self.shape
        tlo = np.clip(np.floor((xy.min(axis=1) - self.lo) / self.size).astype(int), 0,
                      self.shape - 1)
        thi = np.clip(np.floor((xy.max(axis=1) - self.lo) / self.size).astype(int), 0,
                      self.shape - 1)
        buckets = [[] for _ in range(int(np.prod(self.shape)))]
        for f in range(len(keep)):
            for i in range(tlo[f, 0], thi[f, 0] + 1):
                for j in range(tlo[f, 1], thi[f, 1] + 1):
                    buckets[i * self.shape[1] + j].append(f)
        width = max(1, max(len(b) for b in buckets))
        self.cells = np.full((len(buckets), width), -1, int)
        for c, b in enumerate(buckets):
            self.cells[c, :len(b)] = b

    def contains(self, points) -> np.ndarray:
        """(m,) bool: is each of the (m, 3) points inside the mesh?"""
        P = np.asarray(points, float).reshape(-1, 3)
        out = np.zeros(len(P), bool)
        unsure = []
        for k in range(0, len(P), 2048):
            unsure.append(k + self._chunk(P[k:k + 2048], out[k:k + 2048]))
        unsure = np.concatenate(unsure)
        if len(unsure):
            out[unsure] = np.asarray(self.mesh.contains(P[unsure]), bool)
        return out

    def _chunk(self, P, out) -> np.ndarray:
        """Parity into ``out``; the indices of the points it is unsure of."""
        ij = np.floor((P[:, :2] - self.lo) / self.size).astype(int)
        live = (np.all(ij >= 0, axis=1) & np.all(ij < self.shape, axis=1)
                & (P[:, 2] < self.zmax))
        idx = np.flatnonzero(live)
        if len(idx) == 0:
            return idx
        F = self.cells[ij[idx, 0] * self.shape[1] + ij[idx, 1]]        # (q, w), −1 padded
        valid = F >= 0
        T = self.tri[np.where(valid, F, 0)]                              # (q, w, 3, 3)
        x, y = P[idx, 0][:, None], P[idx, 1][:, None]
        a, b, c = T[..., 0, :], T[..., 1, :], T[..., 2, :]
        es, ds = [], []
        for u, v in ((a, b), (b, c), (c, a)):   # twice the signed area of (u, v, point) in xy
            ux, uy = v[..., 0] - u[..., 0], v[..., 1] - u[..., 1]
            e = ux * (y - u[..., 1]) - uy * (x - u[..., 0])
            es.append(e)
            ds.append(np.abs(e) / np.maximum(np.hypot(ux, uy), 1e-300))  # distance to its line
        e0, e1, e2 = es
        area = e0 + e1 + e2
        inside = valid & (((e0 > 0) & (e1 > 0) & (e2 > 0)) | ((e0 < 0) & (e1 < 0) & (e2 < 0)))
        # the plane's height over the point (barycentric weights e1, e2, e0 of a, b, c)
        z = (e1 * a[..., 2] + e2 * b[..., 2] + e0 * c[..., 2]) / np.where(valid, area, 1.0)
        out[idx] = np.sum(inside & (z > P[idx, 2][:, None]), axis=1) % 2 == 1
        near = valid & (np.minimum.reduce(ds) <= self.eps)
        return idx[np.any(near, axis=1)]


_INSIDE: dict = {}


def inside_test(mesh) -> InsideTest:
    """The mesh's :class:`InsideTest`, built once per mesh (the last few kept)."""
    key = id(mesh)
    got = _INSIDE.get(key)
    if got is None or got.mesh is not mesh:
        if len(_INSIDE) > 8:
            _INSIDE.clear()
        got = _INSIDE[key] = InsideTest(mesh)
    return got


# ---------------------------------------------------------------------------
# distances between grasps
# ---------------------------------------------------------------------------

def contact_distance(a, b) -> float:
    """Distance of two contact sets: min over matchings π of max_i ‖a_i − b_π(i)‖.

    Parameters
    ----------
    a, b : (k, 3) float
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        return math.inf
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    k = len(a)
    return float(min(max(d[i, p[i]] for i in range(k))
                     for p in itertools.permutations(range(k))))


def trimesh_sample(mesh, m: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """``m`` points uniform by area on the mesh, and their faces: ((m, 3) float, (m,) int)."""
    import trimesh

    pts, faces = trimesh.sample.sample_surface(mesh, int(m), seed=rng)
    return np.asarray(pts, float), np.asarray(faces, int)


class SpreadSet:
    """Accepted contact sets of one size k, and the Poisson-disc test of a new one: is it at
    least ``r`` from all of them in :func:`contact_distance` (vectorised over the accepted
    sets; the same distances as the function's)."""

    def __init__(self, k: int, r: float):
        self.r = float(r)
        self.perms = np.array(list(itertools.permutations(range(k))), int)
        self.sets = np.zeros((0, k, 3))
        self._n = 0

    def far(self, p) -> bool:
        """Is ``p`` (k, 3) at least ``r`` from every accepted set?"""
        if self._n == 0:
            return True
        q = self.sets[:self._n]
        p = np.asarray(p, float)
        d = np.linalg.norm(p[None, :, None, :] - q[:, None, :, :], axis=3)   # (m, k, k)
        k = p.shape[0]
        rows = np.arange(k)
        best = np.min(np.max(d[:, rows[None, :], self.perms], axis=2), axis=1)
        return bool(np.all(best >= self.r))

    def add(self, p) -> None:
        if self._n == len(self.sets):
            grown = np.zeros((max(16, 2 * self._n),) + self.sets.shape[1:])
            grown[:self._n] = self.sets[:self._n]
            self.sets = grown
        self.sets[self._n] = p
        self._n += 1


# ---------------------------------------------------------------------------
# candidates
# ---------------------------------------------------------------------------

def _pose_from_axis(x, centre, z, depth) -> np.ndarray:
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = centre - depth * z
    return T


def _perpendiculars(x, m: int, phase: float) -> np.ndarray:
    helper = np.array([1.0, 0, 0]) if abs(x[0]) < 0.9 else np.array([0, 1.0, 0])
    e1 = np.cross(x, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(x, e1)
    ang = phase + 2 * np.pi * np.arange(m) / m
    return np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2


def _count(tried: dict, why: str) -> None:
    tried[why] = tried.get(why, 0) + 1


def _closed(obj, gripper, T, tried):
    """The gripper's pads closed at pose T (:func:`conegrasp.gripper.close_fingers`), or None
    when a pad misses or sits on a convex edge (reason counted)."""
    from .gripper import close_fingers

    jc, = close_fingers(gripper, obj.mesh, T[None])
    if jc.miss is not None:
        _count(tried, "pad miss")
        return None
    if bool(np.any(jc.edge)):
        _count(tried, "pad on an edge")
        return None
    return jc


def _closed_collides(obj, gripper, body, T, jc) -> bool:
    """Does the hand at T, its fingers swept to the pads' contacts ``jc``, penetrate?"""
    R, o = T[:3, :3], T[:3, 3]
    return hand_collides(obj.mesh, T, gripper, body, closed_x=(jc.positions - o) @ R[:, 0])


def _candidate(jc, T) -> dict:
    return {"positions": jc.positions.tolist(), "normals": jc.normals.tolist(),
            "faces": jc.faces.tolist(), "torsion_scale": jc.torsion_scale.tolist(),
            "fraction": jc.fraction.tolist(), "pose": T.reshape(-1).tolist(),
            "width": float(np.linalg.norm(jc.positions[0] - jc.positions[1]))}


def jaw_candidate(obj, gripper, body, T, tried) -> dict | None:
    """Close the hand at pose T; the candidate (contacts, pose) or None (reason counted)."""
    jc = _closed(obj, gripper, T, tried)
    if jc is None:
        return None
    if _closed_collides(obj, gripper, body, T, jc):
        _count(tried, "hand collides")
        return None
    return _candidate(jc, T)


def pair_candidate(obj, gripper, body, pair, phase: float, tried) -> dict | None:
    """The hand closed on an antipodal pair (2, 3) at its first collision-free approach of
    :data:`APPROACHES` (module docstring), or None (reason counted).

    The open hand is tested at every approach first, in one batch (:func:`hands_collide`: an
    open hand that penetrates penetrates when closed too, as the closing fingers sweep from
    open); the pads are closed only at the approaches it leaves, in order. A pad that misses
    or sits on a convex edge rejects the pair: the approaches turn the same disc pads about
    the closing axis, so the pads meet the same surface at each (up to their ray grid)."""
    p1, p2 = pair
    w = float(np.linalg.norm(p2 - p1))
    x = (p2 - p1) / w
    centre = 0.5 * (p1 + p2)
    # +x pad on the exit point: the + pad closes along −x onto p2
    poses = np.stack([_pose_from_axis(x, centre, z, gripper.depth)
                      for z in _perpendiculars(x, APPROACHES, phase)])
    free = np.flatnonzero(~hands_collide(obj.mesh, poses, gripper, body))
    if len(free) == 0:
        _count(tried, "open hand collides at every approach")
        return None
    for k in free:
        jc = _closed(obj, gripper, poses[k], tried)
        if jc is None:
            return None
        if not _closed_collides(obj, gripper, body, poses[k], jc):
            return _candidate(jc, poses[k])
        _count(tried, "hand collides")
    return None


def antipodal_candidates(obj, opts, rng, deadline: float, tried: dict) -> list[dict]:
    """Parallel-jaw candidates (module docstring, step 1), at most ``opts.n_candidates``."""
    from .gripper import cone_sample, first_exits

    mesh, grip = obj.mesh, opts.gripper
    body = hand_body(grip)
    cos_max = math.cos(math.atan(opts.mu))
    fn = np.asarray(mesh.face_normals, float)
    out, spread = [], SpreadSet(2, opts.spread)
    rounds = 0
    while len(out) < opts.n_candidates and time.perf_counter() < deadline and rounds < 50:
        rounds += 1
        m = 4 * (opts.n_candidates - len(out)) + 16
        pts, faces = trimesh_sample(mesh, m, rng)
        axis = cone_sample(-fn[faces], cos_max, rng)
        tri, ray, loc = first_exits(mesh, pts, axis, 1e-6 * obj.diag)
        for r, f2, p2 in zip(ray, tri, loc):
            if len(out) >= opts.n_candidates or time.perf_counter() >= deadline:
                break
            _count(tried, "pairs")
            w = float(np.linalg.norm(p2 - pts[r]))
            if not w < 2 * grip.half_opening:
                _count(tried, "too wide for the opening")
                continue
            if not w > 1e-3 * obj.diag:
                _count(tried, "thinner than 0.1 % of the diagonal")
                continue
            if fn[f2] @ axis[r] < cos_max:   # the exit's cone must hold the squeeze as well
                _count(tried, "exit outside its cone")
                continue
            pair = np.array([pts[r], p2])
            if not spread.far(pair):
                _count(tried, "too close to another")
                continue
            cand = pair_candidate(obj, grip, body, pair, float(rng.uniform(0, 2 * np.pi)), tried)
            if cand is None:
                continue
            spread.add(pair)
            out.append(cand)
    return out


def fingertip_candidates(obj, opts, rng, deadline: float, tried: dict) -> list[dict]:
    """k-fingertip candidates: k surface points by area, apart, spread (module docstring)."""

    k, sep = opts.fingers, FINGER_SEPARATION * obj.diag
    out, spread = [], SpreadSet(k, opts.spread)
    rounds = 0
    while len(out) < opts.n_candidates and time.perf_counter() < deadline and rounds < 200:
        rounds += 1
        pts, faces = trimesh_sample(obj.mesh, k * 64, rng)
        for s in range(64):
            if len(out) >= opts.n_candidates:
                break
            p = pts[s * k:(s + 1) * k]
            tried["sets"] = tried.get("sets", 0) + 1
            d = np.linalg.norm(p[:, None] - p[None], axis=2)
            np.fill_diagonal(d, np.inf)
            if d.min() < sep:
                tried["contacts too close"] = tried.get("contacts too close", 0) + 1
                continue
            if not spread.far(p):
                tried["too close to another"] = tried.get("too close to another", 0) + 1
                continue
            snapped = [obj.surface.snap(q, where=f"contacts[{i}]") for i, q in enumerate(p)]
            spread.add(p)
            out.append({"positions": [s_[0].tolist() for s_ in snapped],
                        "normals": [s_[1].tolist() for s_ in snapped],
                        "faces": faces[s * k:(s + 1) * k].tolist(),
                        "torsion_scale": [1.0] * k, "fraction": None, "pose": None,
                        "width": None})
    return out


def antipodal_pair(mesh, rng, mu: float = 0.5, tries: int = 400):
    """Two surface points whose segment lies inside both friction cones (face normals), as
    Dex-Net's antipodal sampler draws them: a point p, a direction inside its cone, and the
    exit point q of that ray, kept when the reverse direction is inside q's cone. None if no
    pair is found in ``tries`` draws."""
    import trimesh

    rng = np.random.default_rng(rng)
    half = 0.5 * np.arctan(mu)
    for _ in range(tries):
        pts, faces = trimesh.sample.sample_surface(mesh, 1, seed=int(rng.integers(2 ** 31)))
        p, n = pts[0], -mesh.face_normals[faces[0]]
        t = rng.standard_normal(3)
        t -= (t @ n) * n
        t /= np.linalg.norm(t)
        a = rng.uniform(0.0, half)
        d = np.cos(a) * n + np.sin(a) * t
        loc, _, tri = mesh.ray.intersects_location([p + 1e-6 * d], [d])
        if len(loc) == 0:
            continue
        dist = np.linalg.norm(loc - p, axis=1)
        ok = np.flatnonzero(dist > 1e-3)
        if len(ok) == 0:
            continue
        k = ok[int(np.argmin(dist[ok]))]
        if np.arccos(np.clip(-d @ -mesh.face_normals[tri[k]], -1, 1)) < np.arctan(mu):
            return p, loc[k]
    return None
