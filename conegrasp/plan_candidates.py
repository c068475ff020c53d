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
    body = body or hand_body(gripper)
    T = np.asarray(pose, float)
    R, o = T[:3, :3], T[:3, 3]
    v = (np.asarray(mesh.vertices, float) - o) @ R   # vertices in the hand frame
    s = (np.arange(grid) + 0.5) / grid
    pts = []
    for lo, hi in hand_boxes(gripper, body, closed_x):
        if np.any(hi <= lo):
            continue
        if np.any(np.all((v > lo) & (v < hi), axis=1)):
            return True
        g = np.stack(np.meshgrid(s, s, s, indexing="ij"), -1).reshape(-1, 3)
        pts.append(lo + g * (hi - lo))
    if not pts:
        return False
    world = np.concatenate(pts) @ R.T + o
    return bool(np.any(mesh.contains(world)))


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


def _far_from_all(p, accepted, r: float) -> bool:
    return all(contact_distance(p, q) >= r for q in accepted)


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


def jaw_candidate(obj, gripper, body, T, tried) -> dict | None:
    """Close the hand at pose T; the candidate (contacts, pose) or None (reason counted)."""
    from .gripper import close_fingers

    jc, = close_fingers(gripper, obj.mesh, T[None])
    if jc.miss is not None:
        tried["pad miss"] = tried.get("pad miss", 0) + 1
        return None
    if bool(np.any(jc.edge)):
        tried["pad on an edge"] = tried.get("pad on an edge", 0) + 1
        return None
    R, o = T[:3, :3], T[:3, 3]
    closed_x = (jc.positions - o) @ R[:, 0]
    if hand_collides(obj.mesh, T, gripper, body, closed_x=closed_x):
        tried["hand collides"] = tried.get("hand collides", 0) + 1
        return None
    return {"positions": jc.positions.tolist(), "normals": jc.normals.tolist(),
            "faces": jc.faces.tolist(), "torsion_scale": jc.torsion_scale.tolist(),
            "fraction": jc.fraction.tolist(), "pose": T.reshape(-1).tolist(),
            "width": float(np.linalg.norm(jc.positions[0] - jc.positions[1]))}


def antipodal_candidates(obj, opts, rng, deadline: float, tried: dict) -> list[dict]:
    """Parallel-jaw candidates (module docstring, step 1), at most ``opts.n_candidates``."""
    from .gripper import cone_sample

    mesh, grip = obj.mesh, opts.gripper
    body = hand_body(grip)
    cos_max = math.cos(math.atan(opts.mu))
    fn = np.asarray(mesh.face_normals, float)
    out, accepted = [], []
    rounds = 0
    while len(out) < opts.n_candidates and time.perf_counter() < deadline and rounds < 50:
        rounds += 1
        m = 4 * (opts.n_candidates - len(out)) + 16
        pts, faces = trimesh_sample(mesh, m, rng)
        axis = cone_sample(-fn[faces], cos_max, rng)
        start = pts + 1e-6 * obj.diag * axis
        tri, ray, loc = mesh.ray.intersects_id(start, axis, multiple_hits=False,
                                               return_locations=True)
        order = np.argsort(ray, kind="stable")
        for r, f2, p2 in zip(np.asarray(ray)[order], np.asarray(tri)[order],
                             np.asarray(loc, float).reshape(-1, 3)[order]):
            if len(out) >= opts.n_candidates or time.perf_counter() >= deadline:
                break
            tried["pairs"] = tried.get("pairs", 0) + 1
            w = float(np.linalg.norm(p2 - pts[r]))
            if not (1e-3 * obj.diag < w < 2 * grip.half_opening):
                tried["too wide for the opening"] = tried.get("too wide for the opening", 0) + 1
                continue
            if fn[f2] @ axis[r] < cos_max:   # the exit's cone must hold the squeeze as well
                tried["exit outside its cone"] = tried.get("exit outside its cone", 0) + 1
                continue
            pair = np.array([pts[r], p2])
            if not _far_from_all(pair, accepted, opts.spread):
                tried["too close to another"] = tried.get("too close to another", 0) + 1
                continue
            x = (p2 - pts[r]) / w
            centre = 0.5 * (pts[r] + p2)
            cand = None
            for z in _perpendiculars(x, APPROACHES, float(rng.uniform(0, 2 * np.pi))):
                # +x pad on the exit point: the + pad closes along −x onto p2
                cand = jaw_candidate(obj, grip, body, _pose_from_axis(x, centre, z, grip.depth),
                                      tried)
                if cand is not None:
                    break
            if cand is None:
                continue
            accepted.append(pair)
            out.append(cand)
    return out


def fingertip_candidates(obj, opts, rng, deadline: float, tried: dict) -> list[dict]:
    """k-fingertip candidates: k surface points by area, apart, spread (module docstring)."""

    k, sep = opts.fingers, FINGER_SEPARATION * obj.diag
    out, accepted = [], []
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
            if not _far_from_all(p, accepted, opts.spread):
                tried["too close to another"] = tried.get("too close to another", 0) + 1
                continue
            snapped = [obj.surface.snap(q, where=f"contacts[{i}]") for i, q in enumerate(p)]
            accepted.append(p)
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
