"""conegrasp.plan_candidates: the batched inside test, the hand's collisions at many poses and
the vectorised Poisson-disc spread against their one-at-a-time references."""

import numpy as np
import pytest

trimesh = pytest.importorskip("trimesh")

from conegrasp.gripper import get_gripper  # noqa: E402
from conegrasp.plan_candidates import (InsideTest, SpreadSet, contact_distance,  # noqa: E402
                                       hand_collides, hands_collide)


def _meshes():
    box = trimesh.creation.box(extents=[40, 30, 60])
    cyl = trimesh.creation.cylinder(radius=15, height=60, sections=32)
    cone = trimesh.creation.cone(radius=20, height=50, sections=32)
    noisy = trimesh.creation.box(extents=[45, 30, 55]).subdivide().subdivide()
    noisy.vertices += 0.08 * np.random.default_rng(0).standard_normal((len(noisy.vertices), 1)) \
        * noisy.vertex_normals
    return {"box": box, "cylinder": cyl, "cone": cone, "noisy box": noisy}


@pytest.mark.parametrize("name", ["box", "cylinder", "cone", "noisy box"])
def test_inside_test_is_trimesh_contains(name):
    m = _meshes()[name]
    rng = np.random.default_rng(1)
    P = m.bounds[0] - 5 + rng.random((3000, 3)) * (m.extents + 10)
    S, _ = trimesh.sample.sample_surface(m, 500, seed=2)
    P = np.vstack([P, S + 0.05 * rng.standard_normal(S.shape)])
    got = InsideTest(m).contains(P)
    ref = np.asarray(m.contains(P), bool)
    differ = np.flatnonzero(got != ref)
    # where they differ the point is within round-off of the surface
    if len(differ):
        assert np.all(np.abs(trimesh.proximity.signed_distance(m, P[differ])) < 1e-6)
    assert len(differ) <= 2


def test_hands_collide_is_hand_collides_at_each_pose():
    grip = get_gripper("franka-mm")
    rng = np.random.default_rng(3)
    for m in _meshes().values():
        T = np.tile(np.eye(4), (12, 1, 1))
        from scipy.spatial.transform import Rotation
        T[:, :3, :3] = Rotation.random(12, random_state=4).as_matrix()
        T[:, :3, 3] = rng.normal(0, 20, (12, 3)) - grip.depth * T[:, :3, 2]
        closed = rng.uniform(-20, 20, (12, 2))
        closed = np.sort(closed, axis=1)[:, ::-1]
        many = hands_collide(m, T, grip, closed_x=closed)
        assert many.tolist() == [hand_collides(m, T[k], grip, closed_x=closed[k]) for k in range(12)]


@pytest.mark.parametrize("k", [2, 3])
def test_spread_set_is_contact_distance(k):
    rng = np.random.default_rng(5)
    sets = rng.normal(0, 10, (60, k, 3))
    s = SpreadSet(k, 9.0)
    kept = []
    for p in sets:
        want = all(contact_distance(p, q) >= 9.0 for q in kept)
        assert s.far(p) == want
        if want:
            s.add(p)
            kept.append(p)
    assert 1 < len(kept) < len(sets)
