"""Dataset readers: ACRONYM HDF5, .npz/.csv poses, JSONL specs, grasp selection."""

import json

import pytest

h5py = pytest.importorskip("h5py")   # the [batch] extra
import numpy as np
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
    # bad lines are bad grasps, not a bad dataset: each becomes an error row
    (tmp_path / "b.jsonl").write_text(json.dumps(spec) + "\n{oops\n[1, 2]\n"
                                      + '{"contacts": [], "contacts": []}\n'
                                      + json.dumps({**spec, "label": "yes"}) + "\n")
    ds = read_dataset(tmp_path / "b.jsonl")
    assert ds.n == 5 and ds.specs[0] == spec and ds.specs[1:] == [None] * 4
    assert sorted(ds.row_errors) == [1, 2, 3, 4]
    assert ds.row_errors[1].startswith("dataset: b.jsonl line 2: malformed JSON")
    assert "line 3: must be a JSON object" in ds.row_errors[2]
    assert ds.row_errors[3].startswith("contacts: b.jsonl line 4: duplicate key")
    assert ds.row_errors[4].startswith("label: b.jsonl line 5: must be a finite number")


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


def test_csv_bad_rows_become_row_errors(tmp_path):
    write_box(tmp_path)
    poses, _, _ = box_cases()
    lines = ["x,y,z,qw,qx,qy,qz,width"]
    for k, T in enumerate(poses[:4]):
        q = Rotation.from_matrix(T[:3, :3]).as_quat()
        vals = [repr(float(v)) for v in [*T[:3, 3], q[3], q[0], q[1], q[2], 0.08]]
        if k == 1:
            vals[2] = "abc"
        if k == 2:
            vals[3:7] = ["0", "0", "0", "0"]
        if k == 3:
            vals[7] = "-1"
        lines.append(",".join(vals))
    (tmp_path / "q.csv").write_text("\n".join(lines) + "\n")
    ds = read_dataset(tmp_path / "q.csv", mesh=tmp_path / "meshes" / "box.obj")
    assert ds.n == 4 and sorted(ds.row_errors) == [1, 2, 3]
    assert ds.row_errors[1] == "z: row 2: not a number: 'abc'"
    assert "quaternion is zero" in ds.row_errors[2] and ds.row_errors[3].startswith("width: row 4")
    assert np.allclose(ds.poses[0], poses[0], atol=1e-12)


def test_mesh_path_confined_to_the_mesh_root(tmp_path):
    write_box(tmp_path)
    poses, _, _ = box_cases()
    for rel in ("../outside.obj", "/etc/passwd", "meshes/../../x.obj"):
        h5 = tmp_path / "esc.h5"
        with h5py.File(h5, "w") as f:
            f["grasps/transforms"] = poses
            f["object/file"] = rel
        with pytest.raises(InputError, match="object/file: .* leads outside the mesh root"):
            read_dataset(h5, mesh_root=tmp_path)
    (tmp_path / "outside").mkdir()
    write_box(tmp_path / "outside")
    with h5py.File(h5, "w") as f:
        f["grasps/transforms"] = poses
        f["object/file"] = "../outside/meshes/box.obj"
    ds = read_dataset(h5, mesh_root=tmp_path / "meshes", allow_outside=True)
    assert ds.mesh_path == (tmp_path / "outside" / "meshes" / "box.obj").resolve()
    # relative roots are made absolute here, on the client
    import os
    cwd = os.getcwd()
    try:
        os.chdir(tmp_path)
        ds = read_dataset("grasps/box.h5", mesh_root=".")
    finally:
        os.chdir(cwd)
    assert ds.mesh_path.is_absolute() and ds.mesh_path == (tmp_path / "meshes" / "box.obj").resolve()


@pytest.mark.parametrize("store, match", [
    (lambda f: f.create_group("grasps/transforms"), "grasps/transforms: must be an array, got an HDF5 group"),
    (lambda f: f.__setitem__("grasps/transforms", np.array([b"abc"] * 16).reshape(1, 4, 4)),
     "grasps/transforms: must be a real .*not numbers"),
    (lambda f: f.__setitem__("grasps/transforms", np.tile(np.eye(4), (2, 1, 1)) * (1 + 1j)),
     "grasps/transforms: must be a real .*complex"),
])
def test_acronym_transforms_of_the_wrong_kind(tmp_path, store, match):
    bad = tmp_path / "bad.h5"
    with h5py.File(bad, "w") as f:
        store(f)
        f["object/file"] = "meshes/box.obj"
    with pytest.raises(InputError, match=match):
        read_dataset(bad, mesh_root=tmp_path)


@pytest.mark.parametrize("key, value, field", [
    ("object/friction", 1e308, "object/friction"), ("object/friction", np.nan, "object/friction"),
    ("object/friction", -0.1, "object/friction"), ("object/scale", 1e300, "object/scale"),
    ("object/scale", 0.0, "object/scale"), ("object/scale", np.array([1.0, 2.0]), "object/scale"),
])
def test_acronym_friction_and_scale_are_range_checked(tmp_path, key, value, field):
    write_box(tmp_path)
    h5 = tmp_path / "grasps" / "box.h5"
    with h5py.File(h5, "a") as f:
        del f[key]
        f[key] = value
    with pytest.raises(InputError) as exc:
        read_dataset(h5, mesh_root=tmp_path)
    assert exc.value.field == field and "\n" not in str(exc.value)


def test_mesh_that_is_a_directory_or_a_fifo(tmp_path):
    import os
    write_box(tmp_path)
    np.savez(tmp_path / "p.npz", poses=box_cases()[0])
    with pytest.raises(InputError, match="is a directory"):
        read_dataset(tmp_path / "p.npz", mesh=tmp_path / "meshes")
    os.mkfifo(tmp_path / "fifo.obj")
    with pytest.raises(InputError, match="not a regular file"):
        read_dataset(tmp_path / "p.npz", mesh=tmp_path / "fifo.obj")


def test_select_refuses_a_negative_seed():
    with pytest.raises(InputError, match="seed: must be an integer >= 0"):
        select(10, sample=2, seed=-1)


def test_jsonl_mesh_outside_the_root_is_an_error_row(tmp_path):
    spec = {"contacts": [{"type": "PCwF", "position": [0, 0, 1], "normal": [0, 0, -1], "mu": 0.5}]}
    lines = [dict(spec, object={"mesh": "meshes/box.obj"}), dict(spec, object={"mesh": "../x.obj"}),
             dict(spec, object={"mesh": "/etc/passwd"})]
    (tmp_path / "g.jsonl").write_text("".join(json.dumps(d) + "\n" for d in lines))
    ds = read_dataset(tmp_path / "g.jsonl")
    assert sorted(ds.row_errors) == [1, 2]
    assert ds.row_errors[1].startswith("object.mesh: g.jsonl line 2: '../x.obj' leads outside")
    assert not read_dataset(tmp_path / "g.jsonl", allow_outside=True).row_errors
