"""The gravity score: the multiple of the object's weight a grasp holds with the gripper's force."""

import json
import math

import numpy as np
import pytest
import trimesh

import conegrasp as cg
from conegrasp.batch import read_results
from conegrasp.cli import main
from conegrasp.cones.models import Contact
from conegrasp.errors import InputError
from conegrasp.grasp import Grasp
from conegrasp.gravity import STANDARD_GRAVITY, gravity_program, gravity_score, object_mass

from _acronym import hand_pose, write_box

CUBE = 0.05


def _pinch(mu, mu_s=0.004, half=CUBE / 2, kind="SFCe"):
    return Grasp((Contact(kind, [half, 0, 0], [-1, 0, 0], mu, mu_s),
                  Contact(kind, [-half, 0, 0], [1, 0, 0], mu, mu_s)))


def _closed_form(mu, W, F):
    """Symmetric pinch along x about the centre of mass, each normal force <= F.

    A load λW along (cos θ, sin θ) (θ from the closing axis) needs f2 − f1 = λW cos θ and,
    as the two tangential forces are equal (torque balance about the centre), λW sin θ / 2
    ≤ μ f1 with f1 = F − λW cos θ: λ = F / (W (cos θ + sin θ / (2μ))), smallest at
    tan θ = 1 / (2μ): λ* = F / (W √(1 + 1/(4μ²)))."""
    return F / (W * math.sqrt(1 + 1 / (4 * mu * mu)))


@pytest.mark.parametrize("mu", [0.3, 0.5, 1.0])
def test_symmetric_pinch_of_a_cube_against_the_closed_form(mu):
    W, F = 2.0 * STANDARD_GRAVITY, 70.0
    exact = _closed_form(mu, W, F)
    # the worst direction over the sphere: the sampling and refinement find it from above
    worst = gravity_score(_pinch(mu), [0, 0, 0], W, F)
    assert exact <= worst.value * (1 + 1e-7)
    assert worst.value == pytest.approx(exact, rel=1e-4)
    theta = math.atan(1 / (2 * mu))
    assert abs(abs(worst.direction[0]) - math.cos(theta)) < 0.02
    # that direction given: exact to the solver's tolerance
    d = np.array([[math.cos(theta), math.sin(theta), 0.0]])
    assert gravity_score(_pinch(mu), [0, 0, 0], W, F, d).value == pytest.approx(exact, rel=1e-6)
    # along the closing axis one pad pushes alone (F); along a face the two frictions (2 mu F)
    assert gravity_score(_pinch(mu), [0, 0, 0], W, F, [[1, 0, 0]]).value == pytest.approx(F / W, rel=1e-6)
    assert gravity_score(_pinch(mu), [0, 0, 0], W, F, [[0, 0, -1]]).value == pytest.approx(
        2 * mu * F / W, rel=1e-6)


def test_gravity_is_unit_free_and_follows_the_lever_arm():
    W, F = 5.0, 70.0
    g = _pinch(0.5)
    base = gravity_score(g, [0, 0, 0], W, F, [[0, 0, -1]]).value
    # the same grasp in millimetres (positions and mu_s) and moved: the same multiple
    mm = Grasp(tuple(Contact("SFCe", 1000 * k.position + [3.0, -2.0, 7.0], k.normal, k.mu,
                             1000 * k.mu_s) for k in g.contacts))
    assert gravity_score(mm, [3.0, -2.0, 7.0], W, F, [[0, 0, -1]]).value == pytest.approx(base, rel=1e-6)
    # the centre of mass 3 cm off the pads' line: the weight's torque about that line needs
    # torsion at the pads, and the grasp holds less
    off = gravity_score(g, [0, 0.03, 0], W, F, [[0, 0, -1]]).value
    assert 0 < off < 0.5 * base
    # point contacts without torsion cannot resist that torque at all
    assert gravity_score(_pinch(0.5, kind="PCwF", mu_s=0.0), [0, 0.03, 0], W, F,
                         [[0, 0, -1]]).value == pytest.approx(0.0, abs=1e-6)


def test_gravity_program_is_the_documented_socp():
    prog = gravity_program(_pinch(0.5), [0, 0, 0], 0.1, np.eye(3))
    # 3 directions x 8 scaled variables (two SFCe) + lambda; 3 x 6 equalities
    assert prog["A"].shape[1] == 3 * 8 + 1 and prog["k"] == 3
    assert np.count_nonzero(prog["q"]) == 1 and prog["q"][-1] == -1.0


def test_object_mass_sources_and_errors():
    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    assert object_mass(None, mass=0.3) == 0.3
    assert object_mass(0.7, density=1000.0, mesh=box) == 0.7            # the dataset's first
    assert object_mass(None, density=1000.0, mesh=box) == pytest.approx(1.0)
    for kw, field in (({}, "mass"), ({"mass": -1.0}, "mass"), ({"mass": math.nan}, "mass"),
                      ({"density": 0.0, "mesh": box}, "density")):
        with pytest.raises(InputError, match=field):
            object_mass(None, **kw)
    with pytest.raises(InputError, match="grip_force"):
        gravity_score(_pinch(0.5), [0, 0, 0], 1.0, grip_force=0.0)


def _cube_dataset(tmp_path, mass=None):
    import h5py

    cube = trimesh.creation.box(extents=(CUBE, CUBE, CUBE))
    h5 = write_box(tmp_path, poses=np.array([hand_pose(np.eye(3), (0, 0, 0))]), mesh=cube,
                   name="cube")
    if mass is not None:
        with h5py.File(h5, "a") as f:
            f["object/mass"] = mass
    return h5


def test_batch_gravity_of_a_cube_pinch_with_the_dataset_mass(tmp_path):
    h5 = _cube_dataset(tmp_path, mass=2.0)
    cg.batch(h5, tmp_path / "out", mesh_root=tmp_path, workers=0, scores="zeta0,gravity",
             progress=False, grip_force=70.0)
    row, = read_results(tmp_path / "out").to_pylist()
    assert row["status"] == "scored"
    assert row["gravity"] == pytest.approx(_closed_form(0.5, 2.0 * STANDARD_GRAVITY, 70.0), rel=1e-4)
    assert row["time_gravity"] > 0 and len(row["gravity_direction"]) == 3
    # force-closure with the weight known: the ranking column is the load held, gravity
    assert row["quality_normalized"] < 0 and row["rank_score"] == row["gravity"]
    # a weak gripper (5 N) holds 2 kg less than once: it ranks lower by that ratio
    cg.batch(h5, tmp_path / "weak", mesh_root=tmp_path, workers=0, scores="zeta0,gravity",
             progress=False, grip_force=5.0)
    weak, = read_results(tmp_path / "weak").to_pylist()
    assert weak["gravity"] == pytest.approx(row["gravity"] * 5.0 / 70.0, rel=1e-4) and weak["gravity"] < 1
    assert weak["rank_score"] == weak["gravity"] < row["rank_score"]
    # the dataset's gravity direction (down the closing faces): 2 mu F / W
    cg.batch(h5, tmp_path / "down", mesh_root=tmp_path, workers=0, scores="gravity",
             progress=False, gravity_direction="0,0,-1")
    down, = read_results(tmp_path / "down").to_pylist()
    assert down["gravity"] == pytest.approx(2 * 0.5 * 70.0 / (2.0 * STANDARD_GRAVITY), rel=1e-6)


def test_cli_gravity_bad_input_is_one_line_naming_the_field(tmp_path, capsys):
    h5 = _cube_dataset(tmp_path)              # no object/mass
    base = ["batch", str(h5), "--mesh-root", str(tmp_path), "--workers", "0", "--quiet",
            "--scores", "zeta0,gravity"]
    for k, (extra, field) in enumerate(((["--grip-force", "0"], "grip_force"),
                                        (["--grip-force", "-3"], "grip_force"),
                                        (["--grip-force", "nan"], "grip_force"),
                                        (["--grip-force", "inf"], "grip_force"),
                                        ([], "mass"),
                                        (["--mass", "-1"], "mass"),
                                        (["--density", "0"], "density"),
                                        (["--mass", "1", "--gravity-direction", "0,0"],
                                         "gravity_direction"))):
        rc = main(base + ["--out", str(tmp_path / f"bad{k}")] + extra)
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1, (extra, err)
        assert err[0].startswith(f"conegrasp: error: {field}"), (extra, err)
    # --density with the mesh's volume gives the mass: 1000 kg/m^3 x 1.25e-4 m^3
    rc = main(base + ["--out", str(tmp_path / "ok"), "--density", "1000", "--json"])
    assert rc == 0 and json.loads(capsys.readouterr().out)["scored"] == 1
    row, = read_results(tmp_path / "ok").to_pylist()
    W = 1000 * CUBE ** 3 * STANDARD_GRAVITY
    assert row["gravity"] == pytest.approx(_closed_form(0.5, W, 70.0), rel=1e-4)
