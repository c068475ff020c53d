"""One mesh path: grasp files and batch load, repair and validate a mesh alike
(:func:`conegrasp.surfaces.mesh.load_object_mesh`), and a surface that crosses itself is
accepted away from the crossing and refused where a contact's region reaches it."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
import trimesh
import yaml

import conegrasp as cg
from conegrasp.batch import (DEFAULT_RHO_CAP_REL, DEFAULT_RHO_START_REL, ScoreOptions,
                             load_object, read_results, score_problem)
from conegrasp.batch_score import OBJECTS
from conegrasp.cli import main
from conegrasp.errors import InputError, RegionError
from conegrasp.io import problem_from_dict
from conegrasp.surfaces.mesh import load_object_mesh, self_intersections

from _acronym import BOX, MU, hand_pose, write_box


def damaged_box() -> trimesh.Trimesh:
    """The ACRONYM test box with a zero-area face (a cap on an edge split at its midpoint)
    and a duplicated face: closed, but refused by the surface checks until repaired."""
    b = trimesh.creation.box(extents=BOX)
    V, F = np.asarray(b.vertices, float), [list(f) for f in np.asarray(b.faces)]
    f0 = 0
    a, c_, c = F[f0]
    g = next(k for k, f in enumerate(F) if k != f0 and {a, c_} <= set(f))
    d = next(x for x in F[g] if x not in (a, c_))
    m = len(V)
    V = np.vstack([V, 0.5 * (V[a] + V[c_])])
    # (a, b, c) and (b, a, d) around edge a-b; a midpoint m splits the first face in two and
    # a cap (m, a, b) of zero area closes the surface again
    F[f0] = [a, m, c]
    F.append([m, c_, c])
    F.append([m, a, c_])
    assert F[g].index(c_) == (F[g].index(a) - 1) % 3          # (b, a, d): the edge is b -> a
    F.append(list(F[5]))                                       # a duplicated face
    mesh = trimesh.Trimesh(V, np.array(F), process=False)
    assert abs(mesh.volume - np.prod(BOX)) < 1e-12
    return mesh


def spiked_box(base=(0.0, 0.03, 0.0125), tip=(0.0205, 0.0, 0.0095)) -> trimesh.Trimesh:
    """The test box (metres) finely triangulated, one vertex of its +y face pulled through
    the box and out of the +x face: one connected, closed surface that crosses itself
    (no body split or union can hide it) where the spike pierces the +x face, about
    (0.02, 0.001, 0.0095)."""
    m = trimesh.creation.box(extents=BOX)
    for _ in range(3):
        m = m.subdivide()
    V = np.asarray(m.vertices).copy()
    k = int(np.argmin(np.linalg.norm(V - np.array(base), axis=1)))
    assert np.allclose(V[k], base)
    V[k] = tip
    return trimesh.Trimesh(V, m.faces, process=False)


@pytest.fixture(autouse=True)
def _fresh_objects():
    OBJECTS.clear()
    yield
    OBJECTS.clear()


def test_repairable_mesh_scores_in_batch_as_in_a_grasp_file(tmp_path, caplog):
    from conegrasp.gripper import close_fingers, get_gripper, torsional_friction

    mesh = damaged_box()
    with pytest.raises(InputError, match="degenerate"):      # what batch used to build on
        cg.surfaces.mesh.MeshSurface(mesh)
    poses = np.array([hand_pose(np.eye(3), (0.0, 0.0, 0.0)),
                      hand_pose(np.eye(3), (0.0, 0.01, -0.015))])
    h5 = write_box(tmp_path, poses=poses, name="dbox", mesh=mesh)
    out = tmp_path / "r.parquet"
    res = cg.batch(h5, out, mesh_root=tmp_path, workers=0, progress=False,
                   scores="zeta0,mu_min,rho_s", certify_time=0)
    # the mesh's notes: warnings of the batch's logger (conegrasp prints them on stderr)
    err = "\n".join(r.getMessage() for r in caplog.records if r.name == "conegrasp.batch")
    rows = read_results(out).to_pylist()
    assert [r["status"] for r in rows] == ["scored", "scored"], [r["error"] for r in rows]
    assert any("duplicate face" in n for n in res.mesh_notes)
    assert any("zero-area" in n for n in res.mesh_notes)
    assert err.count("batch: note: mesh:") == len(res.mesh_notes) == 2

    # the same grasps as grasp files on the same mesh file: the same object, the same scores
    mesh_file = tmp_path / "meshes" / "dbox.obj"
    got = load_object_mesh(mesh_file)
    obj = load_object(mesh_file)
    assert got.notes == obj.notes == res.mesh_notes
    grip = get_gripper("franka")
    for row, pose in zip(rows, poses):
        jc, = close_fingers(grip, obj.mesh, pose[None])
        mu_s = torsional_friction(MU, grip.pad_radius) * np.asarray(jc.torsion_scale, float)
        spec = {"units": "m", "object": {"mesh": str(mesh_file)},
                "contacts": [{"type": "SFCe", "position": list(map(float, p)), "mu": MU,
                              "mu_s": float(s)} for p, s in zip(row["contact_positions"], mu_s)]}
        problem = problem_from_dict(yaml.safe_load(yaml.safe_dump(spec)), tmp_path)
        surf = problem.surfaces[0]
        assert np.array_equal(surf.mesh.faces, obj.surface.mesh.faces)
        assert np.array_equal(surf.mesh.vertices, obj.surface.mesh.vertices)
        assert list(problem.mesh_repairs) == res.mesh_notes
        np.testing.assert_allclose(problem.grasp.normals, row["contact_normals"], atol=1e-12)
        mine = {"rho_s": math.nan, "gravity": None}
        score_problem(problem, ScoreOptions(("zeta0", "mu_min", "rho_s"), certify_time=0),
                      mine, rho_cap=DEFAULT_RHO_CAP_REL * obj.diag, eps_rho=None,
                      rho_start=DEFAULT_RHO_START_REL * obj.diag)
        assert mine["zeta0"] == pytest.approx(row["zeta0"], rel=1e-9, abs=1e-15)
        assert mine["rho_s"] == pytest.approx(row["rho_s"], rel=1e-9)
        assert row["rho_s"] == pytest.approx(0.01, rel=0.02)      # the pinch's closed form


def _spike_spec(tmp_path, z_mm: float, name: str):
    m = spiked_box()
    m.apply_scale(1000.0)                                     # millimetres for the grasp file
    m.export(tmp_path / "spike.stl")
    spec = {"units": "mm", "object": {"mesh": "spike.stl"},
            "contacts": [{"type": "SFCe", "position": [x, 0.0, z_mm], "mu": 0.5, "mu_s": 1.0}
                         for x in (20.0, -20.0)]}
    path = tmp_path / name
    path.write_text(yaml.safe_dump(spec))
    return path


def test_self_crossing_mesh_is_accepted_with_a_note_naming_the_faces(tmp_path):
    m = spiked_box()
    pairs = self_intersections(m, limit=None)
    assert len(pairs) > 0
    assert len(m.split(only_watertight=False)) == 1          # one body: no union hides it
    m.export(tmp_path / "spike.obj")
    got = load_object_mesh(tmp_path / "spike.obj")
    assert np.array_equal(got.crossing_faces, pairs)
    assert np.array_equal(got.surface.crossing_faces, pairs)
    note = got.notes[-1]
    assert "crosses itself" in note and f"{len(pairs)} pair" in note
    assert f"{pairs[0][0]}/{pairs[0][1]}" in note
    # the crossing lies where the spike pierces the +x face
    seg = got.surface._crossing_seg.reshape(-1, 3)
    assert np.allclose(seg[:, 0], 0.02) and np.all(np.abs(seg[:, 2] - 0.0095) < 0.001)


def test_check_far_from_the_crossing_works_and_at_it_is_refused(tmp_path, capsys):
    far = _spike_spec(tmp_path, -30.0, "far.yaml")
    assert main(["check", str(far), "--rho", "5", "--json"]) == 0
    cap = capsys.readouterr()
    assert "crosses itself" in cap.err and "force-closure" in cap.out
    assert main(["tolerance", str(far), "--quiet", "--json"]) == 0
    assert main(["show", str(far), "--rho", "5", "--out", str(tmp_path / "far.png")]) == 0
    assert (tmp_path / "far.png").stat().st_size > 0
    near = _spike_spec(tmp_path, 0.0, "near.yaml")
    assert main(["check", str(near), "--rho", "5"]) == 0      # 9.3 mm short of the crossing
    capsys.readouterr()
    assert main(["check", str(near), "--rho", "12"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("conegrasp: error: contacts[0].rho: radius 12 mm reaches where the "
                          "mesh surface crosses itself (faces ")
    pairs = self_intersections(spiked_box(), limit=None)
    assert any(f"faces {a} and {b}" in err for a, b in pairs)
    # the same refusal from the regions themselves, as a RegionError naming the contact
    with open(near) as fh:
        problem = problem_from_dict(yaml.safe_load(fh), tmp_path)
    with pytest.raises(RegionError) as exc:
        problem.regions(12.0)
    assert exc.value.field == "contacts[0].rho" and 9.0 < exc.value.rho_upper < 9.5
    assert len(problem.regions(9.0)) == 2


def test_contact_on_buried_surface_is_refused(tmp_path):
    """The spike is a dent pulled through the +x face: the bit of that face inside the dent
    lies in no solid (winding number -1 just off it), so a contact there is refused even at
    rho = 0; the dent's walls inside the box are real surface and are accepted."""
    m = spiked_box()
    m.export(tmp_path / "spike.obj")
    surf = load_object_mesh(tmp_path / "spike.obj").surface
    hole = surf._crossing_seg.reshape(-1, 3).mean(axis=0)     # inside the pierced outline
    pt, n, d, f = surf.closest_face(hole)
    assert d < 1e-9 and np.allclose(n, [-1, 0, 0])
    with pytest.raises(InputError, match="buried inside the object") as exc:
        surf.region(pt, 0.0, "contacts[1]")
    assert exc.value.field == "contacts[1].position"
    tip, base = np.array([0.0205, 0.0, 0.0095]), np.array([0.0, 0.03, 0.0125])
    wall, _, _, _ = surf.closest_face(base + 0.5 * (tip - base))   # the dent, inside the box
    assert len(surf.region(wall, 0.0).faces) >= 1
    assert len(surf.region(np.array([0.02, 0.0, -0.03]), 0.0).faces) >= 1


def test_batch_row_at_the_crossing_is_an_error_row(tmp_path, caplog):
    poses = np.array([hand_pose(np.eye(3), (0.0, 0.0, -0.03)),   # far from the crossing
                      hand_pose(np.eye(3), (0.0, 0.0, 0.0))])    # 9.3 mm from it
    h5 = write_box(tmp_path, poses=poses, name="spike", mesh=spiked_box())
    out = tmp_path / "s.parquet"
    res = cg.batch(h5, out, mesh_root=tmp_path, workers=0, progress=False,
                   scores="zeta0,rho_s", certify_time=0)
    assert any("crosses itself" in n for n in res.mesh_notes)
    assert any(r.levelno == logging.WARNING and "batch: note: mesh: the surface crosses itself"
               in r.getMessage() for r in caplog.records)
    rows = sorted(read_results(out).to_pylist(), key=lambda r: r["grasp"])
    assert rows[0]["status"] == "scored" and rows[0]["rho_s"] == pytest.approx(0.01, rel=0.02)
    assert rows[1]["status"] == "error"
    assert rows[1]["rho_s"] is None or math.isnan(rows[1]["rho_s"])
    assert "contacts[0].rho" in rows[1]["error"] and "crosses itself" in rows[1]["error"]
    assert "faces " in rows[1]["error"]
