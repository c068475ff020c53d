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


@pytest.mark.parametrize("name", ["box", "cylinder"])
def test_antipodal_candidates_do_not_depend_on_the_unit(name, tmp_path):
    """The same object in mm (franka-mm) and in m (franka) gives the same candidates, scaled:
    trimesh keeps ray hits up to 1e-6 behind a ray's origin (absolute), which made 93 % of the
    sampler's rays on a metre-scale box come back with their own face (width 0)."""
    import time

    from conegrasp.gripper import first_exits, torsional_friction
    from conegrasp.plan import PlanOptions, load_plan_object
    from conegrasp.plan_candidates import antipodal_candidates

    m = _meshes()[name]
    m.export(tmp_path / "mm.stl")
    m.copy().apply_scale(1e-3).export(tmp_path / "m.stl")
    got = {}
    for f, grip, u in (("mm.stl", "franka-mm", "mm"), ("m.stl", "franka", "m")):
        obj = load_plan_object(tmp_path / f, units=u)
        g = get_gripper(grip)
        opts = PlanOptions(gripper=g, mu=0.5, mu_s=torsional_friction(0.5, g.pad_radius), n=1,
                           n_candidates=60, spread=0.0).checked().resolved(obj.diag)
        tried = {}
        cs = antipodal_candidates(obj, opts, np.random.default_rng(0),
                                  time.perf_counter() + 60, tried)
        got[u] = (cs, tried)
    (a, ta), (b, tb) = got["mm"], got["m"]
    assert ta == tb and len(a) == len(b) == 60
    for x, y in zip(a, b):
        # (STL stores float32: the two meshes differ by its round-off)
        assert np.allclose(np.asarray(x["positions"]) * 1e-3, y["positions"], atol=1e-7)
    # a ray cast from a surface point into a metre-scale box leaves it at the far face
    box = _meshes()["box"].copy().apply_scale(1e-3)
    p = np.array([[0.0, 0.0, 0.03]])
    d = np.array([[0.3, 0.0, -1.0]]) / np.linalg.norm([0.3, 0.0, -1.0])
    tri, ray, loc = first_exits(box, p, d, 1e-9)
    assert list(ray) == [0] and loc[0][2] == pytest.approx(-0.03)
