"""The batch's unit- and origin-free columns: quality_normalized, rho_s_rel, rank_score.

Real batch runs on a box and a cylinder: the same grasps in metres, in millimetres
(object, poses and gripper scaled by 1000) and with the object's origin moved.
"""

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

import conegrasp as cg
from conegrasp.batch import read_results
from conegrasp.quality import normalization, normalized_zeta, rank_score

from _acronym import hand_pose, rot_y, write_box


def _rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _run(tmp_path, tag, mesh, poses, scale=1.0, shift=(0, 0, 0), gripper="franka",
         scores="zeta0,mu_min", workers=0):
    d = tmp_path / tag
    d.mkdir()
    m = mesh.copy()
    m.apply_scale(scale)
    m.apply_translation(shift)
    P = np.array(poses, float)
    P[:, :3, 3] = P[:, :3, 3] * scale + np.asarray(shift, float)
    h5 = write_box(d, poses=P, mesh=m, name=tag)
    # the mesh again with every digit (the default 8 decimals are 4e-7 relative in metres)
    m.export(d / "meshes" / f"{tag}.obj", digits=16)
    cg.batch(h5, d / "out.parquet", mesh_root=d, workers=workers, scores=scores,
             gripper=gripper, progress=False, chunk_size=2)
    return read_results(d / "out.parquet").to_pylist()


BOX = trimesh.creation.box(extents=(0.04, 0.06, 0.1))
BOX_POSES = [hand_pose(rot_y(a), (0.0, 0.01 * k, -0.01))
             for k, a in enumerate(np.radians([0.0, 10.0, 20.0, 35.0]))]
BOX_POSES.append(hand_pose(_rot_z(0.3) @ rot_y(0.2), (0.0, 0.005, 0.0)))
CYL = trimesh.creation.cylinder(radius=0.025, height=0.08, sections=32)
CYL_POSES = [hand_pose(_rot_z(a) @ rot_y(t), (0.0, 0.0, z))
             for a, t, z in ((0.05, 0.0, 0.0), (0.4, 0.15, 0.01), (1.1, 0.3, -0.02), (0.2, 0.6, 0.0))]

UNIT_FREE = ("quality_normalized", "rank_score", "push_ratio")


@pytest.mark.parametrize("mesh,poses", [(BOX, BOX_POSES), (CYL, CYL_POSES)], ids=["box", "cylinder"])
def test_unit_free_columns_ignore_units_and_origin(tmp_path, mesh, poses):
    m = _run(tmp_path, "m", mesh, poses)
    mm = _run(tmp_path, "mm", mesh, poses, scale=1000.0, gripper="franka-mm")
    moved = _run(tmp_path, "moved", mesh, poses, shift=(0.3, -0.2, 0.5))
    assert [r["status"] for r in m] == ["scored"] * len(poses)
    raw = []
    for a, b, c in zip(m, mm, moved):
        assert b["status"] == c["status"] == "scored"
        for key in UNIT_FREE:
            assert a[key] is not None
            assert b[key] == pytest.approx(a[key], rel=1e-9, abs=1e-12), key
            assert c[key] == pytest.approx(a[key], rel=1e-9, abs=1e-12), key
        # the same sign as the verdict; the ranking column is minus it (no gravity asked),
        # times the smaller touched share of the pads for a force-closure grasp
        assert (a["quality_normalized"] < 0) == (a["zeta0"] < 0)
        if a["quality_normalized"] < 0:
            share = min(a["pad_contact_fraction"])
            assert a["rank_score"] == pytest.approx(-a["quality_normalized"] * share, rel=1e-12)
        else:   # not force-closure: minus the pads' largest push angle over atan(mu)
            assert a["rank_score"] == -a["push_ratio"] < 0
        # the pads' push angles: the closing axis against the contact normals
        x = np.array(a["pose"]).reshape(4, 4)[:3, 0]
        n = np.array(a["contact_normals"])
        ang = np.arccos(np.clip([-(x @ n[0]), x @ n[1]], -1, 1)) / math.atan(0.5)
        assert a["push_ratio"] == pytest.approx(ang.max(), rel=1e-9, abs=1e-12)
        # the length is half the pads' distance, in the dataset's unit
        p = np.array(a["contact_positions"])
        assert a["quality_length"] == pytest.approx(0.5 * np.linalg.norm(p[1] - p[0]), rel=1e-12)
        assert b["quality_length"] == pytest.approx(1000 * a["quality_length"], rel=1e-9)
        raw.append((a["zeta0"], b["zeta0"], c["zeta0"]))
    # the raw zeta0 does move with the unit and the origin (what the new columns fix)
    assert max(abs(z[1] / z[0] - 1) for z in raw) > 0.5
    assert max(abs(z[2] / z[0] - 1) for z in raw) > 0.05


def test_rho_s_rel_ignores_units_and_origin_to_the_search_resolution(tmp_path):
    poses = [BOX_POSES[1], BOX_POSES[4], BOX_POSES[3]]   # two force-closure, one that slips
    kw = dict(scores="zeta0,rho_s")
    m = _run(tmp_path, "m", BOX, poses, **kw)
    mm = _run(tmp_path, "mm", BOX, poses, scale=1000.0, gripper="franka-mm", **kw)
    moved = _run(tmp_path, "moved", BOX, poses, shift=(0.3, -0.2, 0.5), **kw)
    for a, b, c in zip(m, mm, moved):
        L = a["quality_length"]
        assert a["rho_s_rel"] == pytest.approx(a["rho_s"] / L, rel=1e-12)
        if a["rho_s"] == 0.0:       # not force-closure: 0 in every unit
            assert b["rho_s_rel"] == c["rho_s_rel"] == 0.0
            continue
        # rho^S is found to eps_rho (1 % of the final rho^U of the growing search, at most
        # 0.1 x the diagonal): the relative values agree to that resolution over L
        eps_rel = 0.01 * 0.1 * np.linalg.norm(BOX.extents) / L
        assert abs(b["rho_s_rel"] - a["rho_s_rel"]) <= eps_rel
        assert abs(c["rho_s_rel"] - a["rho_s_rel"]) <= eps_rel
    # the tilted box pinch: rho^S = 0.01 - 0.02 tan 10 deg, over L = 0.02 / cos 10 deg
    alpha = math.radians(10.0)
    exact = (0.01 - 0.02 * math.tan(alpha)) / (0.02 / math.cos(alpha))
    assert m[0]["rho_s_rel"] == pytest.approx(exact, abs=0.03)


def test_quality_of_a_grasp_without_zeta_is_none_and_rank_score_rules():
    assert rank_score(None) is None
    assert rank_score(-0.2) == 0.2
    # with the weight known a force-closure grasp ranks by the load it holds
    assert rank_score(-0.2, gravity=0.5) == 0.5
    assert rank_score(-0.01, gravity=3.0) == 3.0
    assert rank_score(-0.2, gravity=3.0) > rank_score(-0.3, gravity=2.0)
    assert rank_score(0.3, gravity=0.0) == -0.3                   # not force-closure: kept apart
    assert rank_score(0.3, gravity=0.0) < rank_score(-0.2, gravity=0.0) == 0.0
    # the pads' touched shares discount a force-closure grasp by the smaller one
    assert rank_score(-0.2, gravity=3.0, pad_fraction=[1.0, 0.25]) == pytest.approx(0.75)
    assert rank_score(-0.2, pad_fraction=[0.5, 0.8]) == pytest.approx(0.1)
    assert rank_score(-0.2, gravity=3.0, pad_fraction=[1.0, 1.0]) == 3.0
    # a pad on a sliver ranks below the same margin held with the whole pads
    assert rank_score(-0.2, 3.0, [1.0, 0.07]) < rank_score(-0.2, 2.0, [0.9, 0.9])
    # the verdict is kept: a grasp that is not force-closure is not discounted
    assert rank_score(0.3, gravity=0.0, pad_fraction=[0.1, 0.1]) == -0.3
    # not force-closure with the jaws' push known: minus the largest push angle ratio
    assert rank_score(0.3, gravity=3.0, pad_fraction=[0.1, 0.1], push_ratio=1.2) == -1.2
    assert rank_score(0.3, push_ratio=0.5) > rank_score(0.01, push_ratio=2.0)
    assert rank_score(0.3, push_ratio=0.0) == -0.3      # a zero angle: the distance to closure
    assert rank_score(-0.2, gravity=3.0, push_ratio=5.0) == 3.0   # force-closure: no effect
    # shares unknown (a miss, a spec file): no discount
    assert rank_score(-0.2, gravity=3.0, pad_fraction=[float("nan"), 1.0]) == 3.0
    assert rank_score(-0.2, gravity=3.0, pad_fraction=[]) == 3.0


def test_normalization_of_two_contacts_is_half_their_distance():
    from conegrasp.cones.models import Contact
    from conegrasp.grasp import Grasp

    g = Grasp((Contact("SFCe", [0.02, 0.01, 0], [-1, 0, 0], 0.5, 0.003),
               Contact("SFCe", [-0.02, 0.01, 0], [1, 0, 0], 0.5, 0.003)))
    c, L = normalization(g)
    assert np.allclose(c, [0, 0.01, 0]) and L == pytest.approx(0.02)
    q = normalized_zeta(g)
    assert q < 0
    # the same grasp in millimetres (mu_s is a length too), moved
    g2 = Grasp(tuple(Contact("SFCe", 1000 * k.position + [5.0, 7.0, -3.0], k.normal, k.mu,
                             1000 * k.mu_s) for k in g.contacts))
    assert normalized_zeta(g2) == pytest.approx(q, rel=1e-9)


def test_unit_free_columns_on_a_two_worker_local_cluster(tmp_path):
    local = _run(tmp_path, "local", BOX, BOX_POSES[:3], scores="zeta0")
    dist = _run(tmp_path, "dist", BOX, BOX_POSES[:3], scores="zeta0", workers=2)
    assert [r["quality_normalized"] for r in dist] == [r["quality_normalized"] for r in local]
    assert [r["rank_score"] for r in dist] == [r["rank_score"] for r in local]
