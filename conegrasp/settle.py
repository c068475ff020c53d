"""Where the squeeze leaves a free object between the jaws (``Gripper.settle``).

When the pads' first-touch contacts would slip (:func:`sticks`: the line between them leaves
a friction cone), a free object turns and shifts in the closing jaws until the pads stick.
:func:`settle` follows that quasi-statically: a pattern search over small turns and shifts of
the object that let the pads close further, until the contacts stick (steps scale with the
pad radius, so the answer is unit-free); it keeps the first touch when no hold is found.
"""

from __future__ import annotations

import numpy as np

from .gripper import Gripper, JawContacts, close_fingers


SETTLE_ROTATION = np.radians(8.0)
"""First rotation step (radians) of :func:`settle`'s pattern search; halved down to
:data:`SETTLE_MIN_ROTATION`."""

SETTLE_MIN_ROTATION = np.radians(0.5)
"""Smallest rotation step of :func:`settle`."""

SETTLE_MAX_ROTATION = np.radians(90.0)
"""The settled object turns at most this far from the pose's: a quarter turn (a squeeze that
would turn it further is turning it over in the jaws, not settling it: it ends where it
stands). A thin wall or plate pinched far off its normal needs most of it: at 75° off, the
line between the contacts enters the friction cones (μ = 0.5) only after a turn of ~50°, and a
mug's wall pinched obliquely turns 48–70° before it sits flush between the pads (it held in
MuJoCo; the cap of 45° used until 2026-12-21 reported those grasps at their slipping first
touch)."""


def sticks(jc: JawContacts, mu: float) -> bool:
    """Whether the squeeze holds the two pads' contacts as they are: the line between the
    contacts lies within both friction cones (half-angle atan μ about the inward normals),
    the condition for two frictional contacts to balance an internal squeeze."""
    if jc.miss is not None:
        return False
    line = jc.positions[1] - jc.positions[0]
    n = float(np.linalg.norm(line))
    if n == 0:
        return False
    line /= n
    c = 1.0 / np.sqrt(1.0 + float(mu) ** 2)            # cos(atan mu)
    return bool(jc.normals[0] @ line >= c and -(jc.normals[1] @ line) >= c)


def _separation(jc: JawContacts, h: float) -> float:
    return 2.0 * h - float(np.sum(jc.travel)) if jc.miss is None else np.inf


def _moved(pose, centre, rotvec, shift):
    """The hand pose after the object turns by ``rotvec`` about ``centre`` and shifts by
    ``shift`` (object-frame vectors), expressed in the object's frame: the inverse motion
    applied to the hand."""
    from scipy.spatial.transform import Rotation

    Rm = Rotation.from_rotvec(-np.asarray(rotvec, float)).as_matrix()
    T = np.array(pose, float)
    T[:3, :3] = Rm @ T[:3, :3]
    T[:3, 3] = Rm @ (T[:3, 3] - centre) + centre - Rm @ np.asarray(shift, float)
    return T


def settle(gripper: Gripper, mesh, pose, mu: float, half_opening=None,
           max_evaluations: int = 400) -> tuple[np.ndarray, JawContacts]:
    """Where a squeeze leaves a free object whose first-touch contacts do not stick.

    A parallel jaw squeezing a free object does work on it until its contacts stick:
    while the line between the contacts leaves a friction cone (:func:`sticks`), the
    contacts slide and the object turns and shifts in the jaws, the pads closing further
    as it does (the jaws' separation falls: Goldberg's squeeze, here in 3-D with the pad
    bundles). This follows that motion quasi-statically as a pattern search on the
    separation over small rigid motions of the object (turns about the pads' midpoint,
    shifts across the closing axis), accepting only moves that let the pads close
    further, until the contacts stick or no move within the steps closes the pads
    further; the object turns at most :data:`SETTLE_MAX_ROTATION` in all. A search that
    ends without a hold reports the first touch (where the object ends then is no grasp).

    Parameters
    ----------
    gripper : Gripper
    mesh : trimesh.Trimesh
    pose : (4, 4) float
        The hand pose (object frame).
    mu : float
        The contacts' friction coefficient.
    half_opening : float, optional
    max_evaluations : int
        Closings tried at most.

    Returns
    -------
    pose : (4, 4) float
        The hand pose relative to the object after the squeeze (the input pose when the
        first touch sticks or misses, or the squeeze ends without a hold).
    contacts : JawContacts
        The contacts there.
    """
    T = np.asarray(pose, float).reshape(4, 4)
    hs = None if half_opening is None else [float(half_opening)]
    h = gripper.half_opening if half_opening is None else float(half_opening)
    jc, = close_fingers(gripper, mesh, T[None], hs)
    if jc.miss is not None or sticks(jc, mu):
        return T, jc
    best, best_jc, best_sep = T, jc, _separation(jc, h)
    rot_step = SETTLE_ROTATION
    # shifts across the closing axis scale with the rotation step: an arc of the pad radius
    size = max(gripper.pad_radius, 0.1 * h)
    total = np.zeros(3)
    evals = 1
    while rot_step >= SETTLE_MIN_ROTATION and evals < max_evaluations:
        # the hand's frame in the object's frame as it now sits: turns about the pads'
        # midpoint, shifts along the hand's y and z
        centre = best[:3, 3] + gripper.depth * best[:3, 2]
        axes = [best[:3, 0], best[:3, 1], best[:3, 2]]
        moves = [(s * rot_step * ax, np.zeros(3)) for ax in axes for s in (1, -1)]
        moves += [(np.zeros(3), s * rot_step * size / SETTLE_ROTATION * ax)
                  for ax in axes[1:] for s in (1, -1)]
        moves = [(r, t) for r, t in moves
                 if np.linalg.norm(total + r) <= SETTLE_MAX_ROTATION]
        cands = np.array([_moved(best, centre, r, t) for r, t in moves]) if moves else None
        got = close_fingers(gripper, mesh, cands, None if hs is None else hs * len(moves)) \
            if moves else []
        evals += len(moves)
        seps = [_separation(c, h) for c in got]
        k = int(np.argmin(seps)) if seps else -1
        if k >= 0 and seps[k] < best_sep - 1e-9 * h:
            total = total + moves[k][0]
            best, best_jc, best_sep = cands[k], got[k], seps[k]
            if sticks(best_jc, mu):
                break
        else:
            rot_step *= 0.5
    if not sticks(best_jc, mu):
        # the squeeze found no hold within its reach: the object is not held where it ends
        # (a pad on a rim, a pinch sliding out), and the first touch is the grasp to report
        return T, jc
    return best, best_jc
