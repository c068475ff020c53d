"""Parallel-jaw gripper model: pad geometry and the ray-cast contacts."""

import math

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings, strategies as st
from scipy.spatial.transform import Rotation

from conegrasp.errors import InputError
from conegrasp.gripper import PRESETS, Gripper, close_fingers, get_gripper, torsional_friction

from _acronym import BOX, box_cases, hand_pose, rot_y


def test_franka_preset_matches_acronym_geometry():
    g = PRESETS["franka"]
    centres, dirs = g.pads(np.eye(4)[None])
    assert np.allclose(centres[0], [[0.041, 0, 0.1034], [-0.041, 0, 0.1034]])
    assert np.allclose(dirs[0], [[-1, 0, 0], [1, 0, 0]])
    mm = PRESETS["franka-mm"]
    assert mm.half_opening == pytest.approx(1000 * g.half_opening)
    assert mm.depth == pytest.approx(1000 * g.depth)


def test_get_gripper_presets_custom_and_errors():
    assert get_gripper("Franka") is PRESETS["franka"]
    g = get_gripper("0.05,0.12,0.01")
    assert (g.half_opening, g.depth, g.pad_radius) == (0.05, 0.12, 0.01)
    with pytest.raises(InputError, match="gripper"):
        get_gripper("robotiq-9000")
    with pytest.raises(InputError, match="gripper"):
        get_gripper("a,b,c")
    with pytest.raises(InputError, match="gripper.half_opening"):
        Gripper("bad", -1.0, 0.1, 0.01)


def test_torsional_friction_of_a_disc_pad():
    # uniform pressure over a disc of radius a: max torque = (2/3) mu a f_n
    assert torsional_friction(0.5, 0.009) == pytest.approx(0.003)
    assert torsional_friction(0.5, 0.0) == 0.0


def test_box_cases_contacts_and_misses():
    mesh = trimesh.creation.box(extents=BOX)
    poses, outcome, _ = box_cases()
    jaws = close_fingers(PRESETS["franka"], mesh, poses)
    assert len(jaws) == len(poses)
    for T, o, jc in zip(poses, outcome, jaws):
        if o in ("fc", "slip"):
            assert jc.miss is None
            # contacts on the +x and -x faces with inward normals -x and +x
            assert jc.positions[0, 0] == pytest.approx(BOX[0] / 2, abs=1e-12)
            assert jc.positions[1, 0] == pytest.approx(-BOX[0] / 2, abs=1e-12)
            assert np.allclose(jc.normals, [[-1, 0, 0], [1, 0, 0]])
            # both contacts lie on the closing line through the pad centres
            d = jc.positions[0] - jc.positions[1]
            assert abs(abs(d @ T[:3, 0]) - np.linalg.norm(d)) < 1e-12
        elif o == "miss":
            assert jc.miss is not None and "closes on nothing" in jc.miss
            assert np.all(np.isnan(jc.positions))
        else:
            assert jc.miss is not None and "starts inside" in jc.miss


def test_width_sets_the_opening():
    mesh = trimesh.creation.box(extents=BOX)
    T = hand_pose(np.eye(3), (0.0, 0.0, 0.0))[None]
    # pads at +-0.015 start inside the 0.04-wide box
    jc, = close_fingers(PRESETS["franka"], mesh, T, half_openings=[0.015])
    assert "inside" in jc.miss
    jc, = close_fingers(PRESETS["franka"], mesh, T, half_openings=[0.03])
    assert jc.miss is None and jc.travel == pytest.approx([0.01, 0.01])


def test_pad_that_cannot_reach_closes_on_nothing():
    # an object beyond the span of the closing pads (off the closing line's segment)
    mesh = trimesh.creation.box(extents=(0.01, 0.01, 0.01))
    mesh.apply_translation([0.2, 0.0, 0.0])
    T = hand_pose(np.eye(3), (0.0, 0.0, 0.0))[None]
    jc, = close_fingers(PRESETS["franka"], mesh, T)
    assert "closes on nothing" in jc.miss


@settings(max_examples=8, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3), st.lists(st.floats(-0.1, 0.1), min_size=3,
                                                                     max_size=3),
       st.floats(0.0, 0.6))
def test_contacts_move_with_a_rigid_motion_of_the_scene(rotvec, shift, alpha):
    """Moving object and gripper together moves the contacts and normals with them."""
    mesh = trimesh.creation.box(extents=BOX)
    T = hand_pose(rot_y(alpha), (0.0, 0.005, -0.01))
    M = np.eye(4)
    M[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    M[:3, 3] = shift
    moved = mesh.copy()
    moved.apply_transform(M)
    a, = close_fingers(PRESETS["franka"], mesh, T[None])
    b, = close_fingers(PRESETS["franka"], moved, (M @ T)[None])
    assert a.miss is None and b.miss is None
    assert np.allclose(a.positions @ M[:3, :3].T + M[:3, 3], b.positions, atol=1e-9)
    assert np.allclose(a.normals @ M[:3, :3].T, b.normals, atol=1e-9)
    assert math.isclose(a.travel.sum(), b.travel.sum(), abs_tol=1e-9)
