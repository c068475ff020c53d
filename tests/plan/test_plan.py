"""conegrasp.plan: candidates, screening, ρ^S with its proof, refinement, output (workers = 0)."""

import json
import math
import time

import numpy as np
import pytest
import yaml

trimesh = pytest.importorskip("trimesh")
pq = pytest.importorskip("pyarrow.parquet")

from conegrasp.cli import main  # noqa: E402
from conegrasp.gripper import get_gripper  # noqa: E402
from conegrasp.plan import (sort_key, contact_distance, hand_collides, load_plan_object,  # noqa: E402
                            plan)

GRIP = "franka-mm"   # the Panda hand in mm: opening 82 mm, 8 mm pads
FAST = dict(gripper=GRIP, n=3, n_candidates=12, rho_candidates=4, certify_time=0.5,
            refine_steps=1, time_limit=120.0, progress=False)
TIMING = ("time", "time_zeta0", "time_mu_min", "time_rho_s", "time_certificate", "spec")


@pytest.fixture(scope="module")
def meshes(tmp_path_factory):
    d = tmp_path_factory.mktemp("plan_meshes")
    trimesh.creation.box(extents=[40, 30, 60]).export(d / "box.stl")
    trimesh.creation.box(extents=[200, 200, 200]).export(d / "big.stl")
    trimesh.creation.box(extents=[40, 90, 90]).export(d / "slab.stl")
    trimesh.creation.cylinder(radius=15, height=60, sections=24).export(d / "cyl.stl")
    open_box = trimesh.creation.box(extents=[40, 30, 60])
    open_box.update_faces(np.arange(len(open_box.faces)) > 1)   # one side left open
    open_box.export(d / "open.stl")
    return d


@pytest.fixture(scope="module")
def box_plan(meshes, tmp_path_factory):
    out = tmp_path_factory.mktemp("plan_out")
    res = plan(meshes / "box.stl", out / "plan.parquet", emit_specs=out / "specs", seed=3, **FAST)
    return res, out


def test_returned_grasps_are_force_closure_ranked_and_diverse(box_plan, meshes):
    res, out = box_plan
    rows = pq.read_table(out / "plan.parquet").to_pylist()
    assert 1 <= len(rows) <= 3 and not res.time_limit_hit
    assert [r["rank"] for r in rows] == list(range(1, len(rows) + 1))
    for r in rows:
        assert r["force_closure"] is True and r["zeta0"] < 0 and r["rank_score"] > 0
        assert r["quality_normalized"] == pytest.approx(-r["rank_score"])
        assert r["rho_s"] is not None and r["rho_s_certified"] is not None
        # the proven lower end never exceeds the estimate nor a verified witness
        assert r["rho_s_certified"] <= r["rho_s"] * (1 + 1e-9) <= r["rho_s_upper_certified"] * (1 + 1e-9)
        assert r["plan_score"] == r["rho_s_certified"] and r["plan_score_source"] == "proven"
        assert r["hand"] == "parallel-jaw" and len(r["pose"]) == 16
        # the screening's proxy is capped by the contacts' regular radius, as rho_s is
        assert r["screen_score"] <= r["rho_upper_regular"] * (1 + 1e-12)
        assert r["rho_s"] <= r["rho_upper_regular"] * (1 + 1e-9)
    assert rows == sorted(rows, key=sort_key)
    assert [r["plan_score"] for r in rows] == sorted((r["plan_score"] for r in rows), reverse=True)
    diag = float(np.linalg.norm([40, 30, 60]))
    for i in range(len(rows)):
        for j in range(i):
            assert contact_distance(rows[i]["contact_positions"],
                                    rows[j]["contact_positions"]) >= 0.08 * diag


def test_returned_poses_are_collision_free_within_the_opening(box_plan, meshes):
    res, _ = box_plan
    obj = load_plan_object(meshes / "box.stl")
    grip = get_gripper(GRIP)
    for r in res.rows:
        T = np.asarray(r["pose"]).reshape(4, 4)
        p = np.asarray(r["contact_positions"])
        assert r["width"] == pytest.approx(np.linalg.norm(p[0] - p[1]))
        assert r["width"] < 2 * grip.half_opening
        closed_x = (p - T[:3, 3]) @ T[:3, 0]
        assert not hand_collides(obj.mesh, T, grip, closed_x=closed_x)
        # the pads close along the hand's x axis onto the contacts, at the pad depth
        assert abs((p.mean(axis=0) - T[:3, 3]) @ T[:3, 2] - grip.depth) < grip.pad_radius + 1e-9


def test_hand_collides_sees_a_palm_inside_and_a_clear_hand():
    box = trimesh.creation.box(extents=[40, 30, 60])
    grip = get_gripper(GRIP)
    T = np.eye(4)
    T[2, 3] = -grip.depth            # pads at the box centre: the fingers (open) clear the box
    assert not hand_collides(box, T, grip)   # open hand around a 40 mm box, fingers at ±41
    T2 = T.copy()
    T2[2, 3] = -0.5 * grip.depth + 10   # the palm box reaches into the box
    assert hand_collides(box, T2, grip)
    T3 = np.eye(4)
    T3[0, 3] = 30.0   # the open − finger (x = 30 − 41 − [0, 4]) inside the box
    T3[2, 3] = -grip.depth
    assert hand_collides(box, T3, grip)


def test_contact_distance_is_the_best_matching():
    a = [[0, 0, 0], [10, 0, 0]]
    assert contact_distance(a, a[::-1]) == 0.0
    assert contact_distance(a, [[10, 1, 0], [0, 0, 2]]) == pytest.approx(2.0)


def test_seeded_run_is_reproducible(box_plan, meshes, tmp_path):
    res, _ = box_plan
    again = plan(meshes / "box.stl", tmp_path / "again.parquet", seed=3, **FAST)
    strip = [{k: v for k, v in r.items() if k not in TIMING} for r in res.rows]
    assert strip == [{k: v for k, v in r.items() if k not in TIMING} for r in again.rows]
    other = plan(meshes / "box.stl", None, seed=4, **{**FAST, "refine_steps": 0, "n": 1})
    assert other.rows[0]["contact_positions"] != res.rows[0]["contact_positions"]


def test_emitted_specs_load_check_and_rescore(box_plan, capsys, tmp_path):
    res, out = box_plan
    assert len(res.specs) == len(res.rows)
    r = res.rows[0]
    assert main(["check", r["spec"], "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["force_closure"] is True
    # the spec is the problem the planner scored: the same fixed-contact numbers (check closes
    # the ζ* bracket to 1e-7 relative, zeta_star_bracket; the batch's ascent lies within it)
    assert d["zeta_star"] == pytest.approx(r["zeta0"], rel=1e-7, abs=1e-12)
    assert d["quality_normalized"] == pytest.approx(r["quality_normalized"], rel=1e-7, abs=1e-12)
    assert main(["tolerance", r["spec"], "--json", "--quiet"]) == 0
    t = json.loads(capsys.readouterr().out)
    # a verified witness of tolerance never lies below what the plan's proof proved
    up = t["rho_s_upper_certified"]
    assert up is None or up >= r["rho_s_certified"] * (1 - 1e-9)
    assert t["rho_s"] >= 0.9 * r["rho_s_certified"]
    scene = tmp_path / "g.glb"   # a 3D scene: show without the [view] extra
    assert main(["show", r["spec"], "--out", str(scene)]) == 0 and scene.stat().st_size > 0
    capsys.readouterr()


def test_rows_rescore_through_batch(box_plan, tmp_path):
    """The emitted grasp files, as a JSONL dataset, give the rows' fixed-contact scores in batch."""
    from conegrasp.batch import batch, read_results
    from conegrasp.io import parse_text

    res, _ = box_plan
    specs = [parse_text(open(r["spec"]).read(), ".yaml") for r in res.rows]
    (tmp_path / "g.jsonl").write_text("".join(json.dumps(d) + "\n" for d in specs))
    batch(tmp_path / "g.jsonl", tmp_path / "b.parquet", scores="zeta0,mu_min", workers=0,
          progress=False, allow_outside=True, certify_time=0)
    rows = sorted(read_results(tmp_path / "b.parquet").to_pylist(), key=lambda r: r["grasp"])
    assert len(rows) == len(res.rows)
    for r, b in zip(res.rows, rows):
        assert b["status"] == "scored" and b["force_closure"] is True
        assert b["zeta0"] == pytest.approx(r["zeta0"], rel=1e-9, abs=1e-12)
        assert b["quality_normalized"] == pytest.approx(r["quality_normalized"], rel=1e-9)
        assert b["mu_min"] == pytest.approx(r["mu_min"], rel=3e-4)   # both to 1e-4 relative


def test_cylinder_and_grasp_file_object(meshes, tmp_path):
    spec = tmp_path / "g.yaml"
    spec.write_text(f"units: mm\nobject: {{mesh: {meshes / 'cyl.stl'}}}\ncontacts:\n"
                    "  - {type: PCwF, position: [15, 0, 0], mu: 0.5}\n")
    res = plan(spec, None, seed=0, **{**FAST, "n": 1, "refine_steps": 0})
    r = res.rows[0]
    assert r["force_closure"] is True and r["plan_score"] > 0
    # both contacts on the cylinder's curved side or its caps, within the opening
    assert r["width"] < 82


def test_fingertips(meshes):
    res = plan(meshes / "box.stl", None, fingers=3, seed=1, gripper=None, n=2, n_candidates=20,
               rho_candidates=3, certify_time=0.5, refine_steps=0, time_limit=120.0,
               progress=False)
    assert res.rows and all(r["hand"] == "fingertips" for r in res.rows)
    box = trimesh.creation.box(extents=[40, 30, 60])
    for r in res.rows:
        p = np.asarray(r["contact_positions"])
        assert p.shape == (3, 3) and r["force_closure"] is True and r["pose"] is None
        _, dist, _ = trimesh.proximity.closest_point(box, p)
        assert np.all(dist < 1e-6)


def test_box_pinch_near_its_closed_form(meshes):
    """A 40 x 90 x 90 box fits the 82 mm hand only across x: two pads on the x faces, planned
    δ apart sideways, tolerate ρ^S = (μ·40 − δ)/2 (μ = 0.5: at most 10 mm, the centred pinch;
    the sharp edges 45 mm away and the cap 0.1 × diagonal = 13.3 mm do not bind there)."""
    res = plan(meshes / "slab.stl", None, seed=0, gripper=GRIP, n=1, n_candidates=40,
               rho_candidates=6, certify_time=1.0, refine_steps=4, time_limit=120.0,
               progress=False)
    r = res.rows[0]
    p, nrm = np.asarray(r["contact_positions"]), np.asarray(r["contact_normals"])
    assert np.allclose(np.abs(p[:, 0]), 20) and np.allclose(np.abs(nrm[:, 0]), 1)
    delta = float(np.linalg.norm((p[0] - p[1])[1:]))
    closed = (0.5 * 40 - delta) / 2
    assert r["plan_score_source"] == "proven"
    assert r["plan_score"] <= closed * (1 + 1e-6) + 1e-9      # a proof never passes the truth
    assert r["plan_score"] >= 0.97 * closed                   # and is tight on a pinch
    assert r["plan_score"] >= 8.0                             # the planner found a near-centred one


def test_no_rho_cap_finds_the_end_to_end_pinch_of_a_cylinder(meshes, tmp_path):
    """Two pads on a 24-gon cylinder's flat ends (radius 15, 60 apart, μ = 0.5) tolerate up to
    min(μ·30 − δ/2, the ends' inscribed radius 14.87 − the offset): far above the batch's cap
    0.1 × diagonal = 7.35 that the planner had, which ranked them with the side pinches."""
    diag = float(np.linalg.norm(trimesh.load(meshes / "cyl.stl").extents))
    res = plan(meshes / "cyl.stl", None, seed=0, gripper=GRIP, n=1, n_candidates=150,
               rho_candidates=6, certify_time=1.0, refine_steps=0, time_limit=120.0,
               progress=False, emit_specs=tmp_path / "specs")
    r = res.rows[0]
    p = np.asarray(r["contact_positions"])
    assert np.allclose(np.abs(p[:, 2]), 30)                       # on the ends
    assert r["plan_score_source"] == "proven" and r["rho_s_certified"] > 0.1 * diag
    assert "rho_upper" not in yaml.safe_load(open(r["spec"]))
    capped = plan(meshes / "cyl.stl", None, seed=0, gripper=GRIP, n=1, n_candidates=30,
                  rho_candidates=2, certify_time=0.3, refine_steps=0, time_limit=120.0,
                  progress=False, rho_upper=5.0)
    assert capped.rows[0]["rho_s"] <= 5.0 * (1 + 1e-12)


def test_relative_objective_ranks_by_nguyens_radius(meshes):
    """With --objective relative the screening's predictor (rank_score) rates the cylinder's end
    pinches (L = 30) below its side pinches (L = 15), though their ρ^S/L is larger; the Nguyen
    radius orders the ρ^S phase, so the planner proves an end pinch. A Nguyen radius is never
    above a verified witness."""
    res = plan(meshes / "cyl.stl", None, seed=0, gripper=GRIP, n=3, n_candidates=150,
               rho_candidates=6, certify_time=1.0, refine_steps=0, time_limit=120.0,
               progress=False, objective="relative")
    r = res.rows[0]
    assert np.allclose(np.abs(np.asarray(r["contact_positions"])[:, 2]), 30)
    assert r["plan_score"] > 0.3 and r["rho_nguyen"] is not None
    for r in res.rows:
        if r["rho_nguyen"] is not None:
            assert r["rho_nguyen"] <= r["rho_s_upper_certified"] * (1 + 1e-9)
            assert r["rho_nguyen"] <= r["rho_upper_regular"] * (1 + 1e-9)


def test_time_limit_is_respected(meshes):
    t = time.perf_counter()
    res = plan(meshes / "box.stl", None, seed=0, gripper=GRIP, n=2, n_candidates=400,
               time_limit=6.0, certify_time=0.5, progress=False)
    # a phase stops starting grasps past its share; one grasp may finish after the limit
    assert time.perf_counter() - t < 6.0 + 8.0
    assert res.rows


@pytest.mark.parametrize("argv, field", [
    (["--time-limit", "0"], "time_limit"),
    (["--fingers", "1"], "fingers"),
    (["--mu", "-1"], "mu"),
    (["--gripper", "nope"], "gripper"),
    (["--contact", "FPC"], "contact"),
    (["--rho-upper", "0"], "rho_upper"),
    (["--rho-upper", "nan"], "rho_upper"),
])
def test_bad_options_one_line(meshes, tmp_path, capsys, argv, field):
    code = main(["plan", str(meshes / "box.stl"), "--out", str(tmp_path / "p.parquet"), *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith(f"conegrasp: error: {field}")


def test_bad_objects_one_line(meshes, tmp_path, capsys):
    for obj, words in ((tmp_path / "none.stl", "not found"),
                       (meshes / "open.stl", "object"),
                       (meshes / "big.stl", "no grasp found")):
        code = main(["plan", str(obj), "--out", str(tmp_path / "p.parquet"), "--gripper", GRIP,
                     "--candidates", "10", "--quiet"])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and words in err[0], err
    assert not (tmp_path / "p.parquet").exists()


def test_cli_json(meshes, tmp_path, capsys):
    code = main(["plan", str(meshes / "box.stl"), "--out", str(tmp_path / "p.parquet"),
                 "--gripper", GRIP, "--n", "1", "--candidates", "8", "--certify-time", "0.3",
                 "--rho-candidates", "2", "--refine-steps", "1",
                 "--quiet", "--json", "--seed", "2"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0 and d["returned"] == 1 and d["grasps"][0]["rank"] == 1
    assert math.isfinite(d["grasps"][0]["plan_score"])
    assert len(pq.read_table(tmp_path / "p.parquet")) == 1


def test_local_cluster_gives_the_rows_of_the_in_process_run(meshes, tmp_path):
    pytest.importorskip("distributed")
    kw = {**FAST, "n": 2, "n_candidates": 8, "refine_steps": 0}
    local = plan(meshes / "box.stl", None, seed=5, workers=0, **kw)
    dask = plan(meshes / "box.stl", None, seed=5, workers=2, **kw)
    assert dask.workers == 2
    strip = lambda rows: [{k: v for k, v in r.items() if k not in TIMING} for r in rows]  # noqa: E731
    assert strip(dask.rows) == strip(local.rows)


def test_show_writes_pictures_of_the_top_grasps(meshes, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    import matplotlib

    backend = matplotlib.get_backend()
    code = main(["plan", str(meshes / "box.stl"), "--out", str(tmp_path / "p.parquet"),
                 "--gripper", GRIP, "--n", "2", "--candidates", "8", "--certify-time", "0.3",
                 "--rho-candidates", "2", "--refine-steps", "0", "--show", "2",
                 "--quiet", "--json", "--seed", "2"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0 and len(d["pictures"]) == min(2, d["returned"]) >= 1
    for p in d["pictures"]:
        assert p.endswith(".png") and (tmp_path / p.split("/")[-1]).stat().st_size > 10_000
    assert matplotlib.get_backend() == backend   # the package never switches the backend


def test_fast_screening_ranks_as_the_oracle_screening(meshes):
    """screen='fast' and screen='oracle' screen the same candidates to the same verdicts and
    (force-closure) zeta0; the returned rows carry the oracle's values either way."""
    from conegrasp.plan import score_candidates, screen_fast
    from conegrasp.plan_candidates import antipodal_candidates
    from conegrasp.plan import PlanOptions, DEFAULT_RHO_CAP_REL
    from conegrasp.gripper import torsional_friction

    grip = get_gripper(GRIP)
    obj = load_plan_object(meshes / "cyl.stl", units="mm")
    mus = torsional_friction(0.5, grip.pad_radius)
    opts = PlanOptions(gripper=grip, mu=0.5, mu_s=mus, n=1, n_candidates=12, spread=0.0)
    cands = antipodal_candidates(obj, opts, np.random.default_rng(0), time.perf_counter() + 60, {})
    for k, c in enumerate(cands):
        c["id"] = k
    fast = screen_fast(obj.surface, cands, "SFCe", 0.5, mus)
    ref = score_candidates({"object": obj.spec, "units": "mm", "contact": "SFCe", "mu": 0.5,
                            "mu_s": mus, "rho_cap": DEFAULT_RHO_CAP_REL * obj.diag,
                            "rho_start": 0.01 * obj.diag, "certify_time": 0.0,
                            "scores": ["zeta0", "mu_min"], "cands": cands})
    assert len(fast) == len(ref) >= 6
    for a, b in zip(ref, fast):
        assert a["force_closure"] == b["force_closure"]
        assert np.allclose(a["contact_normals"], b["contact_normals"], atol=1e-12)
        assert a["mu_min"] == pytest.approx(b["mu_min"], rel=2e-4)
        if a["force_closure"]:
            assert b["zeta0"] == pytest.approx(a["zeta0"], rel=1e-6) or b["zeta0"] > a["zeta0"]


def test_fill_time_spends_the_limit_on_the_refinement(meshes):
    """fill_time: the refinement goes on past refine_steps, so the run takes about its limit
    (minus what the final proofs did not need), and its best grasp is proven."""
    t = time.perf_counter()
    res = plan(meshes / "box.stl", None, seed=1, gripper=GRIP, n=1, n_candidates=20,
               rho_candidates=1, certify_time=0.3, refine_steps=1, time_limit=6.0,
               progress=False, fill_time=True, objective="relative")
    took = time.perf_counter() - t
    assert 0.6 * 6.0 <= took < 6.0 + 5.0
    assert set(res.phase_times) == {"candidates", "screening", "rho_s", "refine", "final"}
    assert res.phase_times["refine"] > 0.3 * 6.0 and res.refined_steps >= 1
    top = res.rows[0]
    assert top["plan_score_source"] == "proven"
    assert top["plan_score"] == pytest.approx(top["rho_s_certified"] / top["quality_length"])
