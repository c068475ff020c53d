"""conegrasp batch: scores per grasp, the Parquet store, resume, a real 2-worker LocalCluster."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh

import conegrasp as cg
from conegrasp.batch import read_results
from conegrasp.problem2 import minimum_friction, two_contact_mu_hint
from conegrasp.cli import main
from conegrasp.cones.models import Contact
from conegrasp.errors import InputError
from conegrasp.grasp import Grasp
from conegrasp.uncertain import UncertainGrasp
from conegrasp.problem2 import critical_kappa

from _acronym import box_cases, hand_pose, rot_y, write_box

ROOT = Path(__file__).resolve().parents[2]


def _rows(out):
    return read_results(out).to_pylist()


def _expected_rho_s(alpha):
    """ρ^S of a pinch tilted by α on the 0.04-wide box, μ = 0.5, two soft pads.

    The pads sit on parallel faces 0.04 apart, offset in the face by 0.04 tan α;
    the worst placement adds 2ρ to the offset, and the pair is force-closure
    while the offset is below 0.04 μ = 0.02: ρ^S = 0.01 − 0.02 tan α.
    """
    return 0.01 - 0.02 * math.tan(alpha)


# ---------------------------------------------------------------------------
# the scores' building blocks
# ---------------------------------------------------------------------------

def test_minimum_friction_two_contact_guess_agrees_with_critical_kappa():
    rng = np.random.default_rng(5)
    kept = []
    for _ in range(6):
        p = rng.normal(size=(2, 3))
        d = (p[1] - p[0]) / np.linalg.norm(p[1] - p[0])
        n = np.array([d + 0.4 * rng.normal(size=3), -d + 0.4 * rng.normal(size=3)])
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        g = Grasp(tuple(Contact("SFCe", p[i], n[i], 0.8, 0.05) for i in range(2)))
        hint = two_contact_mu_hint(p, n)
        guided = minimum_friction(g, hint=hint)
        general = minimum_friction(g)
        kept.append(guided == hint)
        assert guided == pytest.approx(general, rel=3e-4)
        if hint < 0.8:  # force-closure at the nominal friction: mu0 / kappa_crit
            kc = critical_kappa(UncertainGrasp(g), rel_tol=1e-6)
            assert guided == pytest.approx(0.8 / kc, rel=3e-4)
    # both paths ran: the guess certified as is, and soft contacts holding a little below it
    assert any(kept) and not all(kept)


def test_minimum_friction_of_two_point_contacts_is_infinite():
    g = Grasp((Contact("PCwF", [0.02, 0, 0], [-1, 0, 0], 0.5), Contact("PCwF", [-0.02, 0, 0], [1, 0, 0], 0.5)))
    assert math.isinf(minimum_friction(g))


# ---------------------------------------------------------------------------
# a real 2-worker LocalCluster
# ---------------------------------------------------------------------------

def _check_box_rows(rows, with_rho):
    poses, outcome, mu_min = box_cases()
    alphas = [a for a in np.radians([0.0, 8.0, 15.0, 22.0, 35.0, 45.0]) for _ in range(2)]
    for r in rows:
        k = r["grasp"]
        o, m = outcome[k], mu_min[k]
        assert r["object_in_gripper"] == (1.0 if o == "fc" else 0.0)
        assert np.allclose(r["pose"], poses[k].reshape(-1))
        if o in ("miss", "inside"):
            assert r["status"] == "miss" and r["zeta0"] is None and r["rho_s"] is None
            assert ("inside" in r["error"]) == (o == "inside")
            continue
        assert r["status"] == "scored" and r["error"] is None
        assert np.allclose(np.abs(np.array(r["contact_positions"])[:, 0]), 0.02)
        assert r["force_closure"] is (o == "fc")
        assert (r["zeta0"] < 0) == (o == "fc")
        if m > 1e-3:
            assert r["mu_min"] == pytest.approx(m, rel=1e-3)
        else:  # antipodal pinch: force-closure at any mu > 0 (down to the oracle's resolution)
            assert 0 <= r["mu_min"] < 1e-3
        if not with_rho:
            assert r["rho_s"] is None
        elif o == "fc":
            exp = _expected_rho_s(alphas[k])
            assert r["rho_s"] == pytest.approx(exp, abs=5e-4 + 1e-6)
            assert r["rho_s_upper_certified"] >= exp - 1e-6   # certified: never below the truth
            assert r["rho_s"] <= r["rho_s_upper_certified"]
        else:
            assert r["rho_s"] == 0.0 and r["rho_s_upper_certified"] == 0.0


def test_batch_box_on_a_two_worker_local_cluster(tmp_path):
    h5 = write_box(tmp_path)
    n = len(box_cases()[0])
    out = tmp_path / "results.parquet"
    res = cg.batch(h5, out, mesh_root=tmp_path, workers=2, chunk_size=3, scores="zeta0,mu_min",
                   progress=False)
    assert res.workers == 2 and res.selected == n and res.skipped == 0
    # the scoring alone: after the start-up, before the shutdown
    assert 0 < res.scoring < res.time - res.startup
    rows = _rows(out)
    assert [r["grasp"] for r in rows] == list(range(n))
    _check_box_rows(rows, with_rho=False)
    # a second run over the same out finds every row done
    again = cg.batch(h5, out, mesh_root=tmp_path, workers=0, scores="zeta0,mu_min", progress=False)
    assert again.skipped == n and again.scored == 0 and again.scoring == 0.0
    assert len(_rows(out)) == n


def test_rho_s_of_box_pinches_has_the_closed_form(tmp_path):
    poses, _, _ = box_cases()
    pick = [0, 4, 8]   # alpha = 0, 15 (force-closure) and 35 degrees (slips)
    h5 = write_box(tmp_path, poses=poses[pick])
    out = tmp_path / "o"
    cg.batch(h5, out, mesh_root=tmp_path, workers=0, eps_rho=5e-4, progress=False)
    rows = _rows(out)
    for r, k in zip(rows, pick):
        r["grasp"], r["object_in_gripper"] = k, 1.0 if k < 8 else 0.0
    _check_box_rows(rows, with_rho=True)
    # the proven lower end: the closed form from below, never above the witness
    df = read_results(out, as_pandas=True)
    assert list(df["grasp"]) == [0, 1, 2]
    fc = df[df["rho_s"] > 0]
    assert len(fc) == 2 and (fc["rho_s_certified"] > 0).all()
    assert (fc["rho_s_certified"] <= fc["rho_s_upper_certified"]).all()
    assert (fc["rho_s"] <= fc["rho_s_upper_certified"]).all()


@pytest.mark.parametrize("budget", ["search", "fixed"])
def test_the_proof_gets_the_search_time_or_a_fixed_time(tmp_path, monkeypatch, budget):
    # certify_budget="search": each grasp's proof gets the time its rho^S search took (at
    # least CERTIFY_FLOOR, at most certify_time); "fixed": certify_time
    import conegrasp.batch_score as bs
    import conegrasp.problem2 as p2
    limits, real = [], p2.certify_result

    def spy(res, problem, time_limit):
        limits.append(time_limit)
        return real(res, problem, time_limit=time_limit)
    monkeypatch.setattr(p2, "certify_result", spy)   # (batch_score imports it at the call)
    poses, _, _ = box_cases()
    h5 = write_box(tmp_path, poses=poses[[0, 4]])
    cg.batch(h5, tmp_path / "o", mesh_root=tmp_path, workers=0, eps_rho=5e-4, progress=False,
             certify_time=3.0, certify_budget=budget)
    rows = _rows(tmp_path / "o")
    assert len(limits) == 2
    for lim, r in zip(limits, rows):
        if budget == "fixed":
            assert lim == 3.0
        else:
            search = r["time_rho_s"] - r["time_certificate"]
            assert bs.CERTIFY_FLOOR <= lim <= 3.0 and lim <= max(bs.CERTIFY_FLOOR, search) + 1e-9
    with pytest.raises(InputError, match="certify_budget"):
        cg.batch(h5, tmp_path / "p", mesh_root=tmp_path, workers=0, certify_budget="all")
    with pytest.raises(InputError, match="rho_method"):
        cg.batch(h5, tmp_path / "p", mesh_root=tmp_path, workers=0, rho_method="global")


@pytest.mark.slow
def test_batch_box_all_scores_on_a_two_worker_local_cluster(tmp_path):
    h5 = write_box(tmp_path)
    out = tmp_path / "results.parquet"
    cg.batch(h5, out, mesh_root=tmp_path, workers=2, chunk_size=4, eps_rho=5e-4, progress=False)
    rows = _rows(out)
    assert [r["grasp"] for r in rows] == list(range(len(box_cases()[0])))
    _check_box_rows(rows, with_rho=True)


def _kill_after_first_part(cmd, out):
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if list(out.glob("part-*.parquet")):
                break
            time.sleep(0.02)
        assert proc.poll() is None, proc.stderr.read().decode()[-2000:]
        os.killpg(proc.pid, signal.SIGKILL)   # the run and the cluster it started
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
        proc.stderr.close()


def _pinches(n):
    rng = np.random.default_rng(0)
    alphas = rng.uniform(0.0, 0.6, n)
    shifts = np.column_stack([np.zeros(n), rng.uniform(-0.02, 0.02, n), rng.uniform(-0.02, 0.02, n)])
    return alphas, np.array([hand_pose(rot_y(a), s) for a, s in zip(alphas, shifts)])


@pytest.mark.parametrize("scores", ["zeta0,mu_min", pytest.param("rho_s", marks=pytest.mark.slow)])
def test_kill_and_resume(tmp_path, scores):
    """Kill a 2-worker run after its first chunk; the rerun adds exactly the missing rows."""
    n = 60 if scores != "rho_s" else 8
    alphas, poses = _pinches(n)
    h5 = write_box(tmp_path, poses=poses, labels=np.ones(n))
    out = tmp_path / "r.parquet"
    opts = ["--scores", scores, "--chunk-size", "2" if scores != "rho_s" else "1", "--eps-rho", "5e-4"]
    _kill_after_first_part([sys.executable, "-m", "conegrasp", "batch", str(h5), "--out", str(out),
                            "--mesh-root", str(tmp_path), "--workers", "2", "--quiet"] + opts, out)
    before = [r["grasp"] for r in _rows(out)]
    assert 1 <= len(before) < n and len(set(before)) == len(before)
    res = cg.batch(h5, out, mesh_root=tmp_path, workers=0, scores=scores, eps_rho=5e-4,
                   chunk_size=int(opts[3]), progress=False)
    assert res.skipped == len(before) and res.scored == n - len(before)
    rows = _rows(out)
    assert [r["grasp"] for r in rows] == list(range(n))
    assert not list(out.glob(".*.tmp"))
    for r in rows:
        if scores == "rho_s":
            assert r["rho_s"] <= r["rho_s_upper_certified"]
        else:
            assert r["mu_min"] == pytest.approx(math.tan(alphas[r["grasp"]]), rel=1e-3, abs=1e-3)


# ---------------------------------------------------------------------------
# in-process runs (workers=0)
# ---------------------------------------------------------------------------

def test_bad_grasps_never_stop_the_run(tmp_path):
    poses, _, _ = box_cases()
    bad = poses[:4].copy()
    bad[1, 0, 0] = 3.0            # not a rotation
    bad[2, 1, 3] = np.nan         # non-finite
    h5 = write_box(tmp_path, poses=bad)
    out = tmp_path / "o"
    res = cg.batch(h5, out, mesh_root=tmp_path, workers=0, scores="zeta0,mu_min", progress=False)
    rows = _rows(out)
    assert [r["status"] for r in rows] == ["scored", "error", "error", "scored"]
    assert "rotation" in rows[1]["error"] and "non-finite" in rows[2]["error"]
    assert res.errors == 2 and res.scored == 2
    assert rows[0]["rho_s"] is None   # not asked for


def test_open_mesh_still_gives_fixed_contact_scores(tmp_path):
    box = trimesh.creation.box(extents=(0.04, 0.06, 0.1))
    keep = np.ones(len(box.faces), bool)
    drop = np.flatnonzero(box.face_normals[:, 2] > 0.5)   # the +z face: the pads do not touch it
    assert len(drop) == 2
    keep[drop] = False
    open_box = trimesh.Trimesh(box.vertices, box.faces[keep], process=False)
    poses, _, _ = box_cases()
    h5 = write_box(tmp_path, poses=poses[:1], mesh=open_box)
    out = tmp_path / "o"
    cg.batch(h5, out, mesh_root=tmp_path, workers=0, progress=False)
    row, = _rows(out)
    assert row["status"] == "error" and "rho_s" in row["error"] and "not closed" in row["error"]
    assert row["zeta0"] < 0 and row["force_closure"] is True and row["mu_min"] < 1e-3


def test_resume_limit_then_all_and_sample(tmp_path):
    h5 = write_box(tmp_path)
    n = len(box_cases()[0])
    out = tmp_path / "o"
    kw = dict(mesh_root=tmp_path, workers=0, scores=["zeta0"], progress=False, chunk_size=3)
    a = cg.batch(h5, out, limit=5, **kw)
    assert a.scored + a.misses == 5
    b = cg.batch(h5, out, **kw)
    assert b.skipped == 5 and b.selected == n
    ids = [r["grasp"] for r in _rows(out)]
    assert ids == list(range(n))
    with pytest.raises(InputError, match=r"out: .*\(differs in scores\)"):
        cg.batch(h5, out, mesh_root=tmp_path, workers=0, scores="mu_min", progress=False)
    out2 = tmp_path / "s"
    cg.batch(h5, out2, sample=4, seed=1, **kw)
    from conegrasp.datasets import select
    assert [r["grasp"] for r in _rows(out2)] == select(n, sample=4, seed=1).tolist()


def test_pcwf_pads_are_never_force_closure(tmp_path):
    h5 = write_box(tmp_path)
    out = tmp_path / "o"
    cg.batch(h5, out, mesh_root=tmp_path, workers=0, contact="PCwF", mu=1.0, limit=4,
             progress=False)
    for r in _rows(out):
        assert r["force_closure"] is False and r["zeta0"] >= 0 and math.isinf(r["mu_min"])
        assert r["rho_s"] == 0.0


def test_jsonl_specs_wedge_and_a_bad_line(tmp_path):
    w = cg.example("wedge")
    spec = {"contacts": [{"type": c.type.value, "position": c.position.tolist(),
                          "normal": c.normal.tolist(), "mu": c.mu, "mu_s": c.mu_s,
                          "surface": "plane"} for c in w.grasp.contacts]}
    bad = {"contacts": [{"type": "XYZ", "position": [0, 0, 0], "normal": [0, 0, 1]}]}
    (tmp_path / "g.jsonl").write_text(json.dumps({**spec, "label": 1}) + "\n" + json.dumps(bad) + "\n")
    out = tmp_path / "o"
    cg.batch(tmp_path / "g.jsonl", out, workers=0, scores="zeta0,mu_min", progress=False)
    good, worse = _rows(out)
    assert good["zeta0"] == pytest.approx(-6.1697e-2, abs=1e-5)   # the paper's zeta*(0), Example 1
    assert good["label"] == 1 and good["force_closure"] is True
    kc = critical_kappa(w, rel_tol=1e-6)
    assert good["mu_min"] == pytest.approx(max(c.mu for c in w.grasp.contacts) / kc, rel=2e-4)
    assert worse["status"] == "error" and "contacts[0].type" in worse["error"]


def test_cli_batch(tmp_path, capsys):
    h5 = write_box(tmp_path)
    out = tmp_path / "c"
    rc = main(["batch", str(h5), "--out", str(out), "--mesh-root", str(tmp_path), "--workers", "0",
               "--scores", "zeta0,mu_min", "--limit", "3", "--json"])
    captured = capsys.readouterr()
    assert rc == 0
    d = json.loads(captured.out)
    assert d["scored"] == 3 and d["selected"] == 3
    assert "grasps/s" in captured.err and "ETA" in captured.err
    for argv, field in ((["--scores", "zeta9"], "scores"), (["--mu", "-1"], "mu"),
                        (["--gripper", "nope"], "gripper"), (["--contact", "FPC"], "contact")):
        rc = main(["batch", str(h5), "--out", str(tmp_path / "x"), "--mesh-root", str(tmp_path),
                   "--workers", "0"] + argv)
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and err[0].startswith(f"conegrasp: error: {field}")
    rc = main(["batch", str(tmp_path / "missing.h5"), "--out", str(tmp_path / "y")])
    assert rc == 2 and "dataset: file not found" in capsys.readouterr().err
    # --settle scores where the squeeze leaves the object (a flat pinch: where it first touched)
    rc = main(["batch", str(h5), "--out", str(tmp_path / "s"), "--mesh-root", str(tmp_path),
               "--workers", "0", "--scores", "zeta0,mu_min", "--limit", "1", "--settle",
               "--json"])
    assert rc == 0 and json.loads(capsys.readouterr().out)["scored"] == 1
    assert _rows(tmp_path / "s")[0]["zeta0"] == pytest.approx(_rows(out)[0]["zeta0"], abs=1e-9)
