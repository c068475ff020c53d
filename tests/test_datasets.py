"""Dataset readers: ACRONYM HDF5, .npz/.csv poses, JSONL specs, grasp selection."""

import json

import h5py
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conegrasp.datasets import pose_problem, read_dataset, select
from conegrasp.errors import InputError

from _acronym import MU, box_cases, write_box


def test_acronym_layout(tmp_path):
    h5 = write_box(tmp_path)
    poses, outcome, _ = box_cases()
    ds = read_dataset(h5, mesh_root=tmp_path)
    assert ds.kind == "poses" and ds.n == len(poses)
    assert np.allclose(ds.poses, poses)
    assert ds.mesh_path == tmp_path / "meshes" / "box.obj"
    assert ds.mesh_scale == 1.0 and ds.friction == MU
    assert list(ds.labels) == ["object_in_gripper"]
    assert ds.labels["object_in_gripper"].tolist() == [1.0 if o == "fc" else 0.0 for o in outcome]


def test_acronym_mesh_root_and_errors(tmp_path):
    h5 = write_box(tmp_path)
    # default mesh root is the file's directory (grasps/), where meshes/ is not
    with pytest.raises(InputError, match="mesh-root"):
        read_dataset(h5)
    bad = tmp_path / "bad.h5"
    with h5py.File(bad, "w") as f:
        f["grasps/qualities/flex/object_in_gripper"] = np.zeros(3)
    with pytest.raises(InputError, match="grasps/transforms"):
        read_dataset(bad, mesh_root=tmp_path)
    with h5py.File(bad, "w") as f:
        f["grasps/transforms"] = np.zeros((3, 3, 3))
    with pytest.raises(InputError, match=r"grasps/transforms: must have shape \(N, 4, 4\)"):
        read_dataset(bad, mesh_root=tmp_path)
    with h5py.File(bad, "w") as f:
        f["grasps/transforms"] = np.tile(np.eye(4), (2, 1, 1))
        f["object/file"] = "meshes/box.obj"
        f["object/scale"] = -2.0
    with pytest.raises(InputError, match="object/scale"):
        read_dataset(bad, mesh_root=tmp_path)
    (tmp_path / "junk.h5").write_text("not hdf5")
    with pytest.raises(InputError, match="dataset: cannot read junk.h5"):
        read_dataset(tmp_path / "junk.h5")
    with pytest.raises(InputError, match="dataset: file not found"):
        read_dataset(tmp_path / "nope.h5")
    with pytest.raises(InputError, match="unknown dataset format"):
        read_dataset(tmp_path / "meshes" / "box.obj")


def test_npz_poses_width_and_labels(tmp_path):
    write_box(tmp_path)
    poses, _, _ = box_cases()
    n = len(poses)
    np.savez(tmp_path / "p.npz", transforms=poses, width=np.full(n, 0.07), label=np.arange(n) % 2,
             score=np.linspace(0, 1, n), mesh="meshes/box.obj", friction=0.3)
    ds = read_dataset(tmp_path / "p.npz")
    assert ds.n == n and np.allclose(ds.widths, 0.07) and ds.friction == 0.3
    assert sorted(ds.labels) == ["label", "score"]
    np.savez(tmp_path / "q.npz", poses=poses, width=np.full(n - 1, 0.07))
    with pytest.raises(InputError, match="width"):
        read_dataset(tmp_path / "q.npz", mesh=tmp_path / "meshes" / "box.obj")
    np.savez(tmp_path / "r.npz", poses=poses)
    with pytest.raises(InputError, match="mesh: r.npz names no object mesh"):
        read_dataset(tmp_path / "r.npz")


def test_csv_matrix_and_quaternion_forms_agree(tmp_path):
    write_box(tmp_path)
    poses, _, _ = box_cases()
    mesh = tmp_path / "meshes" / "box.obj"
    cols = [f"m{i}{j}" for i in range(4) for j in range(4)]
    lines = [",".join(cols + ["label"])]
    lines += [",".join([repr(float(v)) for v in T.reshape(-1)] + [str(k % 2)]) for k, T in enumerate(poses)]
    (tmp_path / "m.csv").write_text("\n".join(lines) + "\n")
    q = Rotation.from_matrix(poses[:, :3, :3]).as_quat()  # x, y, z, w
    lines = ["x,y,z,qw,qx,qy,qz,width,name"]
    lines += [",".join(repr(float(v)) for v in [*T[:3, 3], qq[3], qq[0], qq[1], qq[2], 0.08]) + ",g"
              for T, qq in zip(poses, q)]
    (tmp_path / "q.csv").write_text("\n".join(lines) + "\n")
    a = read_dataset(tmp_path / "m.csv", mesh=mesh)
    b = read_dataset(tmp_path / "q.csv", mesh=mesh)
    assert np.allclose(a.poses, poses) and np.allclose(b.poses, poses, atol=1e-12)
    assert list(a.labels) == ["label"] and b.labels == {} and np.allclose(b.widths, 0.08)
    (tmp_path / "bad.csv").write_text("x,y\n1,2\n")
    with pytest.raises(InputError, match="need columns"):
        read_dataset(tmp_path / "bad.csv", mesh=mesh)


def test_jsonl_specs(tmp_path):
    spec = {"contacts": [{"type": "PCwF", "position": [0, 0, 1], "normal": [0, 0, -1], "mu": 0.5}]}
    text = "# a comment\n" + json.dumps({**spec, "label": 1}) + "\n\n" + json.dumps(spec) + "\n"
    (tmp_path / "g.jsonl").write_text(text)
    ds = read_dataset(tmp_path / "g.jsonl")
    assert ds.kind == "specs" and ds.n == 2
    assert ds.labels["label"][0] == 1 and np.isnan(ds.labels["label"][1])
    assert "label" not in ds.specs[0]
    (tmp_path / "b.jsonl").write_text(json.dumps(spec) + "\n{oops\n")
    with pytest.raises(InputError, match="line 2: malformed JSON"):
        read_dataset(tmp_path / "b.jsonl")


def test_pose_problem():
    assert pose_problem(np.eye(4)) is None
    T = np.eye(4); T[0, 0] = 2.0
    assert "rotation" in pose_problem(T)
    T = np.eye(4); T[3, 0] = 1.0
    assert "last row" in pose_problem(T)
    T = np.eye(4); T[0, 3] = np.nan
    assert "non-finite" in pose_problem(T)
    T = np.diag([1.0, 1.0, -1.0, 1.0])
    assert "rotation" in pose_problem(T)


def test_select():
    assert select(10).tolist() == list(range(10))
    assert select(10, limit=3).tolist() == [0, 1, 2]
    assert select(10, limit=30).tolist() == list(range(10))
    a, b = select(100, sample=7, seed=3), select(100, sample=7, seed=3)
    assert a.tolist() == b.tolist() and len(set(a.tolist())) == 7 and a.tolist() == sorted(a.tolist())
    assert select(100, sample=7, seed=4).tolist() != a.tolist()
    with pytest.raises(InputError, match="sample"):
        select(10, limit=2, sample=2)
    with pytest.raises(InputError, match="limit"):
        select(10, limit=-1)
