"""Tiny ACRONYM-layout grasp files written with h5py for the batch tests.

The object is a box of extents (0.04, 0.06, 0.1) m centred at the origin; the
gripper is the ``franka`` preset (pads at ±0.041 along the hand's x axis,
0.1034 along z). Every pose's expected outcome is known in closed form.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

BOX = (0.04, 0.06, 0.1)
DEPTH = 0.1034
MU = 0.5


def hand_pose(rotation, pad_midpoint) -> np.ndarray:
    """(4, 4) hand pose whose pad midpoint lands at ``pad_midpoint`` (object frame)."""
    R = np.asarray(rotation, float)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.asarray(pad_midpoint, float) - DEPTH * R[:, 2]
    return T


def rot_y(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def box_cases():
    """(poses (N, 4, 4), outcome list, mu_min list) for the box.

    Outcomes: ``fc`` (force-closure pinch), ``slip`` (pinch not force-closure at
    μ = 0.5), ``miss`` (closes on nothing), ``inside`` (a finger starts inside).
    A pinch tilted by α about the hand's y axis meets the box's ±x faces along
    a line at angle α to their normals: μ_min = tan α.
    """
    poses, outcome, mu_min = [], [], []
    for k, alpha in enumerate(np.radians([0.0, 8.0, 15.0, 22.0, 35.0, 45.0])):
        # the shifted pinch keeps the whole pad (radius 0.008) on the faces at every tilt:
        # at 45 degrees a shift of -0.02 put the pad over the box's bottom edge
        for shift in ((0.0, 0.0, 0.0), (0.0, 0.01, -0.015)):
            poses.append(hand_pose(rot_y(alpha), shift))
            outcome.append("fc" if math.tan(alpha) < MU else "slip")
            mu_min.append(math.tan(alpha))
    for offset in ((0.0, 0.0, 0.2), (0.0, 0.2, 0.0), (0.0, 0.0, -0.3)):
        poses.append(hand_pose(np.eye(3), offset))
        outcome.append("miss"); mu_min.append(math.nan)
    for offset in ((0.03, 0.0, 0.0), (-0.035, 0.01, 0.0)):
        poses.append(hand_pose(np.eye(3), offset))
        outcome.append("inside"); mu_min.append(math.nan)
    return np.array(poses), outcome, mu_min


def write_box(tmp_path, poses=None, name="box", labels=None, mesh=None):
    """Write ``meshes/<name>.obj`` and ``grasps/<name>.h5`` under tmp_path; return the .h5 path."""
    import h5py

    if poses is None:
        poses, outcome, _ = box_cases()
        labels = np.array([1.0 if o == "fc" else 0.0 for o in outcome])
    (tmp_path / "meshes").mkdir(exist_ok=True)
    (tmp_path / "grasps").mkdir(exist_ok=True)
    m = trimesh.creation.box(extents=BOX) if mesh is None else mesh
    m.export(tmp_path / "meshes" / f"{name}.obj")
    h5 = tmp_path / "grasps" / f"{name}.h5"
    with h5py.File(h5, "w") as f:
        f["grasps/transforms"] = np.asarray(poses, float)
        f["grasps/qualities/flex/object_in_gripper"] = (np.zeros(len(poses)) if labels is None
                                                       else np.asarray(labels, float))
        f["object/file"] = f"meshes/{name}.obj"
        f["object/scale"] = 1.0
        f["object/friction"] = MU
    return h5
