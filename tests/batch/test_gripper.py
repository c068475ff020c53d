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


# ---------------------------------------------------------------------------
# pads that touch as pads do: the ray bundle over the pad
# ---------------------------------------------------------------------------

def _half_disc_torsion_ratio(n=400):
    """Mean distance from its centroid of a half disc over that of the full disc (2a/3),
    on a fine grid (a = 1)."""
    u = (np.arange(-n, n + 1) + 0.0) / n
    y, z = np.meshgrid(u, u)
    full = y * y + z * z <= 1
    half = full & (z <= 0)
    def spread(mask):
        p = np.column_stack([y[mask], z[mask]])
        return np.mean(np.linalg.norm(p - p.mean(axis=0), axis=1))
    return spread(half) / spread(full)


def test_pad_grid_is_symmetric_and_fills_the_disc():
    g = PRESETS["franka"].pad_grid()
    assert len(g) == 29 and np.allclose(g.mean(axis=0), 0, atol=1e-18)
    assert np.max(np.linalg.norm(g, axis=1)) == pytest.approx(0.008)
    assert len(Gripper("point", 0.04, 0.1, 0.0).pad_grid()) == 1
    with pytest.raises(InputError, match="gripper.pad_rays"):
        Gripper("bad", 0.04, 0.1, 0.01, pad_rays=-1)


def test_pad_half_over_an_edge_touches_with_a_smaller_patch_and_smaller_mu_s():
    mesh = trimesh.creation.box(extents=BOX)          # +-x faces end at z = +-0.05
    g = PRESETS["franka"]
    on_face, = close_fingers(g, mesh, hand_pose(np.eye(3), (0.0, 0.0, 0.0))[None])
    # pad centres 0.1 mm below the top edge: the upper half of each pad is over nothing
    at_edge, = close_fingers(g, mesh, hand_pose(np.eye(3), (0.0, 0.0, 0.0499))[None])
    assert on_face.miss is None and at_edge.miss is None
    assert np.allclose(on_face.fraction, 1.0) and np.allclose(on_face.torsion_scale, 1.0)
    # 18 of the 29 rays (the rows at and below the centre) touch
    assert np.allclose(at_edge.fraction, 18 / 29)
    assert np.all(at_edge.torsion_scale < 0.9)
    # near the continuum half disc's ratio (0.69), to the grid's resolution
    assert at_edge.torsion_scale[0] == pytest.approx(_half_disc_torsion_ratio(), rel=0.15)
    mu_s_face = torsional_friction(0.5, g.pad_radius) * on_face.torsion_scale
    mu_s_edge = torsional_friction(0.5, g.pad_radius) * at_edge.torsion_scale
    assert np.all(mu_s_edge < mu_s_face)
    # the contact is the patch's centroid, on the face, below the pad centre; the face is
    # parallel to the pad: a face contact with the face's normal
    assert np.allclose(np.abs(at_edge.positions[:, 0]), 0.02, atol=1e-12)
    assert np.all(at_edge.positions[:, 2] < 0.0499 - 0.002)
    assert np.allclose(at_edge.normals, [[-1, 0, 0], [1, 0, 0]])
    assert not at_edge.edge.any()


def test_pad_that_grazes_with_its_centre_but_touches_with_its_rim_is_scored(tmp_path):
    import conegrasp as cg
    from conegrasp.batch import read_results

    from _acronym import write_box

    # pad centres 4 mm above the top edge of the +-x faces: the centre rays miss the box,
    # the lower part of each pad (radius 8 mm) touches it
    T = hand_pose(np.eye(3), (0.0, 0.0, 0.054))
    centre_only = Gripper("centre ray", 0.041, 0.1034, 0.008, pad_rays=0)
    jc0, = close_fingers(centre_only, trimesh.creation.box(extents=BOX), T[None])
    assert "closes on nothing" in jc0.miss             # what a single ray sees
    h5 = write_box(tmp_path, poses=T[None])
    cg.batch(h5, tmp_path / "out", mesh_root=tmp_path, workers=0, scores="zeta0,mu_min",
             progress=False)
    row, = read_results(tmp_path / "out").to_pylist()
    assert row["status"] == "scored" and row["error"] is None
    frac = row["pad_contact_fraction"]
    assert len(frac) == 2 and all(0 < f < 0.5 for f in frac)
    assert all(p[2] < 0.05 for p in row["contact_positions"])
    assert row["force_closure"] is True and row["zeta0"] < 0


def _rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def test_pad_on_a_convex_edge_pushes_along_its_own_normal():
    # a box turned 30 degrees about z: the pads closing along x meet its vertical edges
    mesh = trimesh.creation.box(extents=BOX)
    mesh.apply_transform(np.block([[_rot_z(math.radians(30)), np.zeros((3, 1))],
                                   [np.zeros((1, 3)), np.ones((1, 1))]]))
    v = np.asarray(mesh.vertices)
    top = v[np.argmax(v[:, 0])]                        # the edge farthest along +x
    T = hand_pose(np.eye(3), (0.0, top[1], 0.0))
    jc, = close_fingers(PRESETS["franka"], mesh, T[None])
    # the + pad meets the edge (the - pad, on the far side, meets a face 30 degrees off)
    assert jc.miss is None and list(jc.edge) == [True, False]
    assert np.allclose(jc.normals[0], [-1, 0, 0])      # the pad's own closing direction
    assert abs(jc.normals[1] @ [1, 0, 0]) < 0.9        # the face's normal
    # the contact lies at the edge, to the ray grid's spacing (a / 3); a strip of the pad
    assert abs(jc.positions[0, 0] - top[0]) < 0.008 / 3
    assert jc.fraction[0] < 0.3 and jc.fraction[1] == 1.0


def test_cone_rim_pinch_is_force_closure_with_pads_not_with_centre_rays():
    """A cone of half-angle 30 deg (mu = 0.5): pads closing across it just above the base
    press on the base rim, an edge, along their own normals (force-closure); the centre
    rays meet the sides, whose normals are 30 deg off the closing line (tan 30 > 0.5)."""
    from conegrasp.cones.models import Contact
    from conegrasp.grasp import Grasp
    from conegrasp.oracle import Oracle

    r = 0.03
    mesh = trimesh.creation.cone(radius=r, height=r / math.tan(math.radians(30)), sections=64)
    T = hand_pose(_rot_z(0.02), (0.0, 0.0, 0.004))
    verdicts = []
    for g in (PRESETS["franka"], Gripper("centre ray", 0.041, 0.1034, 0.008, pad_rays=0)):
        jc, = close_fingers(g, mesh, T[None])
        assert jc.miss is None
        cs = tuple(Contact("SFCe", jc.positions[i], jc.normals[i], 0.5,
                           torsional_friction(0.5, 0.008) * jc.torsion_scale[i])
                   for i in range(2))
        verdicts.append(Oracle().test(Grasp(cs)).force_closure)
        if g.pad_rays:
            assert jc.edge.all() and np.all(np.abs(jc.positions[:, 2]) < 0.003)
    assert verdicts == [True, False]


# ---------------------------------------------------------------------------
# where the squeeze leaves a free object (settle)
# ---------------------------------------------------------------------------

def test_sticks_is_the_two_contact_friction_cone_condition():
    from conegrasp.settle import sticks

    mesh = trimesh.creation.box(extents=BOX)
    flat, tilted = close_fingers(PRESETS["franka"], mesh,
                                 np.array([hand_pose(rot_y(0.0), (0, 0, 0)),
                                           hand_pose(rot_y(math.radians(35)), (0, 0, 0))]))
    assert sticks(flat, 0.5) and sticks(flat, 0.01)
    # the contact line is 35 degrees off the face normals: slips below tan 35 = 0.70
    assert not sticks(tilted, 0.5) and sticks(tilted, 0.75)


def test_settle_turns_a_slipping_pinch_flush_and_keeps_one_that_sticks():
    from conegrasp.settle import settle, sticks

    mesh = trimesh.creation.box(extents=BOX)
    g = PRESETS["franka"]
    T0 = hand_pose(rot_y(0.0), (0.0, 0.005, -0.01))
    T, jc = settle(g, mesh, T0, 0.5)
    assert np.array_equal(T, T0) and sticks(jc, 0.5)
    first, = close_fingers(g, mesh, hand_pose(rot_y(math.radians(35)), (0, 0, 0))[None])
    T, jc = settle(g, mesh, hand_pose(rot_y(math.radians(35)), (0, 0, 0)), 0.5)
    assert jc.miss is None and sticks(jc, 0.5)
    # the pads closed further than at the first touch, on the same two faces
    assert jc.travel.sum() > first.travel.sum()
    assert np.allclose(jc.normals, first.normals)
    # the object turned towards the pads: the closing axis is within the friction angle
    assert abs(T[:3, 0] @ [1, 0, 0]) >= 1 / math.sqrt(1 + 0.25) - 1e-9


@pytest.mark.parametrize("tilt", [70.0, 75.0])
def test_settle_turns_a_thin_plate_pinched_nearly_edge_on_flush(tilt):
    """A 5 mm plate pinched 70-75 degrees off its normal: the line between the contacts enters
    the friction cones (mu = 0.5, 26.6 degrees) only after a turn of more than 45 degrees; the
    squeeze turns the plate until it sits flush between the pads."""
    from conegrasp.settle import SETTLE_MAX_ROTATION, settle, sticks

    plate = trimesh.creation.box(extents=(0.005, 0.2, 0.2))
    T0 = hand_pose(rot_y(math.radians(tilt)), (0, 0, 0))
    first, = close_fingers(PRESETS["franka"], plate, T0[None])
    assert first.miss is None and not sticks(first, 0.5)
    T, jc = settle(PRESETS["franka"], plate, T0, 0.5)
    assert sticks(jc, 0.5)
    turned = np.degrees(np.linalg.norm(
        Rotation.from_matrix(T[:3, :3] @ T0[:3, :3].T).as_rotvec()))
    assert 45.0 < turned <= np.degrees(SETTLE_MAX_ROTATION) + 1e-9
    # the pads sit on the plate's two large faces, pressing along their normals
    assert np.allclose(np.abs(jc.normals[:, 0]), 1.0)


def test_settle_is_unit_free():
    from conegrasp.settle import settle

    mesh = trimesh.creation.box(extents=BOX)
    T = hand_pose(rot_y(math.radians(35)), (0.0, 0.004, 0.0))
    mm = mesh.copy()
    mm.apply_scale(1000.0)
    Tm = T.copy()
    Tm[:3, 3] *= 1000.0
    _, a = settle(PRESETS["franka"], mesh, T, 0.5)
    _, b = settle(PRESETS["franka-mm"], mm, Tm, 0.5)
    assert np.allclose(a.positions * 1000.0, b.positions, atol=1e-6)
    assert np.allclose(a.normals, b.normals, atol=1e-9)
