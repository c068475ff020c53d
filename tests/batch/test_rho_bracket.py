"""rho_method="bracket": two soft pads' ρ^S proven at Nguyen's radius, refuted just above it."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

import conegrasp as cg
from conegrasp.batch import ScoreOptions, score_problem
from conegrasp.batch_score import empty_row
from conegrasp.problem2 import bracket_two, certify_result
from conegrasp.proof import nguyen

from _randgrasps import (antipodal_pads, capsule_pad_problem, faceted_mesh, mesh_pinch,
                         random_plane_problem, refuted_by_sampling)

BOX = trimesh.creation.box(extents=(40, 60, 100))


def box_pinch(offset=5.0):
    """Two soft pads 40 apart, offset by 5 (μ = 0.5): Nguyen's condition holds on the box's
    faces up to 2ρ = 0.5·40 − 5, ρ = 7.5."""
    return mesh_pinch(BOX, [-20, 0, 0], [20, offset, 0])


def test_largest_radius_brackets_nguyens_radius():
    pb = box_pinch()
    lo, hi, at_top = nguyen.largest_radius(pb, 12.0, rel_tol=2e-3)
    # (the pieces' outer polygons circumscribe the discs: a little below 7.5, never above)
    assert not at_top and 7.5 * 0.99 <= lo <= hi <= 7.5 * (1 + 1e-9) and hi - lo <= 2e-3 * hi
    assert nguyen.region_margin(pb, lo) > nguyen.STRICT
    assert not nguyen.region_margin(pb, hi) > nguyen.STRICT
    # a guess next to the answer brackets it in fewer probes
    calls = []
    orig = nguyen.region_margin

    def counted(*a, **k):
        calls.append(a[1])
        return orig(*a, **k)

    nguyen.region_margin = counted
    try:
        nguyen.largest_radius(pb, 12.0, rel_tol=2e-3)
        cold = len(calls)
        calls.clear()
        got = nguyen.largest_radius(pb, 12.0, rel_tol=2e-3, guess=7.49)
    finally:
        nguyen.region_margin = orig
    assert 7.5 * 0.99 <= got[0] <= got[1] <= 7.5 * (1 + 1e-9) and len(calls) <= cold
    assert nguyen.largest_radius(pb, 5.0) == (5.0, 5.0, True)


def test_face_groups_are_covered_by_their_hull_not_their_ball():
    """Two pads at the centres of a 32-gon cylinder's flat ends (60 apart, μ = 0.5): Nguyen's
    condition holds up to ρ = 15, beyond the ends' inscribed radius 14.93 (the regular radius).
    Each end region (32 faces) is one face group; covered by its ball, the condition could be
    proven only to 13.06 (the ball's Lipschitz bound loses 1/cos α); covered by the hull of its
    faces' clipped polygons, it is proven at the regular radius, and the proof re-checks."""
    from conegrasp.proof.branch import certify_regions
    from conegrasp.proof.pieces import region_pieces

    m = trimesh.creation.cylinder(radius=15, height=60, sections=32)
    pb = mesh_pinch(m, [0, 0, 30], [0, 0, -30])
    top = pb.rho_upper_regular()
    assert top == pytest.approx(15 * math.cos(math.pi / 32))
    assert [type(p).__name__ for p in region_pieces(0, pb.regions(14.0)[0])] == ["FaceGroup"]
    assert nguyen.largest_radius(pb, top) == (top, top, True)
    pr = certify_regions(pb, 0.999 * top, time_limit=20)
    assert pr.proven and pr.verify()
    # μ = 0.4, the pads 2 apart sideways: the segment leaves the cones at 2ρ = 0.4·60 − 2,
    # ρ = 11, inside the regions' regular radius 13.93
    off = mesh_pinch(m, [1, 0, 30], [-1, 0, -30], mu=0.4)
    lo, hi, at_top = nguyen.largest_radius(off, off.rho_upper_regular(), rel_tol=2e-3)
    assert not at_top and 11 * 0.99 <= lo <= hi <= 11 * (1 + 1e-9)


def test_largest_radius_does_not_apply_beyond_two_soft_contacts():
    assert nguyen.largest_radius(random_plane_problem(3, m=3), 5.0) is None
    hard = mesh_pinch(BOX, [-20, 0, 0], [20, 5, 0], contact="PCwF")
    assert nguyen.largest_radius(hard, 5.0) is None


def test_bracket_of_the_box_pinch_holds_the_closed_form():
    pb = box_pinch()
    res = bracket_two(pb, top=12.0)
    assert res is not None and res.status == "bracket" and res.method == "nguyen-bracket"
    lo, up = res.rho_s_lower_certified, res.rho_s_upper_certified
    assert res.rho_s == lo == res.certificate.rho_proven
    assert 7.5 * 0.99 <= lo <= 7.5 * (1 + 1e-9) and lo <= up <= lo * 1.01 * (1 + 1e-12)
    assert res.certificate.proof.verify()          # the proof, re-checked
    assert res.witness.verify().ok                 # the witness, re-checked
    assert res.verify().ok and res.evaluations == 1


def test_bracket_rows_of_score_problem_and_the_local_route_agree():
    pb = box_pinch()
    rows = {}
    for how in ("local", "bracket"):
        rows[how] = score_problem(pb, ScoreOptions(scores=("rho_s",), rho_method=how),
                                  empty_row(0), rho_cap=12.0, eps_rho=None)
    b, loc = rows["bracket"], rows["local"]
    assert b["rho_s_status"] == "bracket" and b["rho_s_evaluations"] == 1
    assert b["rho_s"] == b["rho_s_certified"] and b["rho_s_certificate"].startswith("proven")
    assert b["rho_s_bracket_ratio"] == pytest.approx(b["rho_s_upper_certified"] / b["rho_s"])
    assert b["rho_s_bracket_ratio"] <= 1.01 * (1 + 1e-12)
    # neither route's proven radius lies above the other's verified witness
    assert b["rho_s_certified"] <= loc["rho_s_upper_certified"] * (1 + 1e-9)
    assert loc["rho_s_certified"] <= b["rho_s_upper_certified"] * (1 + 1e-9)
    assert loc["rho_s"] == pytest.approx(b["rho_s"], rel=0.02)


def test_no_certify_time_means_the_local_route():
    row = score_problem(box_pinch(), ScoreOptions(scores=("rho_s",), rho_method="bracket",
                                                  certify_time=0.0),
                        empty_row(0), rho_cap=12.0, eps_rho=None)
    assert row["rho_s_status"] != "bracket" and row.get("rho_s_certified") is None


from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(shape=st.sampled_from(["cylinder", "cone", "capsule", "box"]),
       sections=st.integers(12, 40), mu=st.floats(0.3, 0.8), seed=st.integers(0, 10 ** 6))
def test_law_bracket_proven_radius_below_every_witness(shape, sections, mu, seed):
    """On random antipodal pads of faceted objects: what the bracket proves, a sampler, the
    local search and the local route's witness do not refute; its witness verifies."""
    mesh = faceted_mesh(shape, sections)
    pads = antipodal_pads(mesh, seed, mu)
    if pads is None:
        return
    try:
        p = mesh_pinch(mesh, pads[0], pads[1], mu=mu)
        top = min(p.rho_upper_regular(), 12.0)
        res = bracket_two(p, top=top, time_limit=5)
    except cg.InputError:                       # a pad on a sharp edge: no region to prove
        return
    if res is None:
        return
    lo, up = res.rho_s_lower_certified, res.rho_s_upper_certified
    assert res.certificate.proof.verify() and 0 < lo <= up
    if res.witness is not None:
        assert res.witness.verify().ok and up <= lo * 1.01 * (1 + 1e-12)
    assert not refuted_by_sampling(p, lo, n=150, rng=seed)
    assert cg.solve_problem1(p, 1.0, lo).force_closure is not False
    tol = cg.solve_problem2(p, rho_upper=top, eps_rho=0.02 * top, root="secant")
    certify_result(tol, p, time_limit=3)
    assert lo <= tol.rho_s_upper_certified * (1 + 1e-9)
    assert (tol.rho_s_lower_certified or 0.0) <= up * (1 + 1e-9)


def _box_pinch_case(rng):
    """A random box, a random pinch across one of its dimensions and its exact ρ^S.

    Two soft pads on opposite faces (normals n and −n): an internal force of two contacts is
    along the segment joining them (torsion about ±n cannot balance a moment about an axis
    that is not perpendicular to n), and a grasp is force-closure iff an internal force lies
    strictly inside the cones (Murray, Li & Sastry, Prop. 5.4). Regions of radius ρ tilt the
    segment at most to (|δ0| + 2ρ)/h, so ρ_F = (μh − |δ0|)/2; the regions stay on the faces up
    to ρ_reg, each pad's distance to its face's edges. ρ^S = min(ρ_F, ρ_reg) ≤ μL (L half the
    pads' distance): no pinch of a box has ρ^S/L above μ."""
    ext = rng.uniform(20.0, 80.0, 3)
    k = int(rng.integers(3))
    mu = float(rng.uniform(0.3, 0.8))
    h = ext[k]
    lat = [j for j in range(3) if j != k]
    P = np.zeros((2, 3))
    P[0, k], P[1, k] = h / 2, -h / 2
    for i in range(2):
        P[i, lat] = rng.uniform(-0.3, 0.3, 2) * ext[lat]
    d0 = float(np.linalg.norm(P[0, lat] - P[1, lat]))
    rho_f = (mu * h - d0) / 2
    rho_reg = min(min(ext[j] / 2 - abs(P[i, j]) for j in lat) for i in range(2))
    return trimesh.creation.box(extents=ext), P, mu, rho_f, rho_reg, d0, h


def _scored_to_closed_form(prob, exact, method):
    """The batch's row of ``prob`` (ρ^S with its proof by ``method``, no cap), checked against
    the exact ρ^S: the proven end never above it, the witness never below, the estimate
    within 2 %."""
    row = score_problem(prob, ScoreOptions(scores=("zeta0", "rho_s"), certify_time=5.0,
                                           rho_method=method),
                        empty_row(0), rho_cap=math.inf, eps_rho=None, rho_start=0.05 * exact)
    lo, up = row["rho_s_certified"], row["rho_s_upper_certified"]
    assert lo is not None and 0 < lo <= exact * (1 + 1e-9), row
    assert up >= exact * (1 - 1e-9), row
    assert row["rho_s"] == pytest.approx(exact, rel=0.02), row
    return row


@settings(max_examples=16, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10 ** 6), scale=st.sampled_from([1.0, 1e-3, 25.4]),
       method=st.sampled_from(["bracket", "local"]))
def test_law_box_pinches_have_their_closed_form_after_any_rigid_motion(seed, scale, method):
    """Random pinches of random boxes, moved by a random rigid motion and scaled: the proven
    lower end never above the exact ρ^S, every verified witness at or above it, the estimate
    within 2 %; ρ^S/L never above μ."""
    from _randgrasps import random_rotation

    rng = np.random.default_rng(seed)
    mesh, P, mu, rho_f, rho_reg, d0, h = _box_pinch_case(rng)
    if rho_f <= 0.02 * h:                    # not force-closure, or nearly: nothing to bracket
        return
    exact = min(rho_f, rho_reg) * scale
    T = np.eye(4)
    T[:3, :3] = random_rotation(rng)
    T[:3, 3] = rng.uniform(-100, 100, 3)
    mesh.apply_transform(T)
    mesh.apply_scale(scale)
    Q = (P @ T[:3, :3].T + T[:3, 3]) * scale
    prob = mesh_pinch(mesh, Q[0], Q[1], mu=mu, pad=8.0 * scale)
    assert prob.rho_upper_regular() == pytest.approx(rho_reg * scale, rel=1e-6)
    L = 0.5 * float(np.linalg.norm(Q[0] - Q[1]))
    assert exact / L <= mu * (1 + 1e-12)
    row = _scored_to_closed_form(prob, exact, method)
    lo, up = row["rho_s_certified"], row["rho_s_upper_certified"]
    if rho_f < rho_reg * 0.98:                   # the friction ends it: a witness closes it
        assert math.isfinite(up) and lo >= 0.95 * exact, row
    else:                                        # the face's edge ends it: no witness
        assert row["rho_s_status"] == "force-closure up to rho^U", row
    assert row["rho_s_rel"] <= mu * 1.02


@settings(max_examples=10, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10 ** 6), sections=st.integers(17, 64),
       method=st.sampled_from(["bracket", "local"]))
def test_law_end_pinches_of_faceted_cylinders_have_the_closed_form(seed, sections, method):
    """Two pads on a faceted cylinder's flat ends (each end a fan of more than 16 triangles:
    one face group): the box's closed form, ρ^S = min((μh − |δ0|)/2, the regular radius)."""
    rng = np.random.default_rng(seed)
    R, h, mu = rng.uniform(10, 30), rng.uniform(20, 80), float(rng.uniform(0.3, 0.8))
    m = trimesh.creation.cylinder(radius=R, height=h, sections=sections)
    xy = rng.uniform(-0.35, 0.35, (2, 2)) * R
    P = np.array([[*xy[0], h / 2], [*xy[1], -h / 2]])
    prob = mesh_pinch(m, P[0], P[1], mu=mu)
    rho_f = (mu * h - float(np.linalg.norm(xy[0] - xy[1]))) / 2
    if rho_f <= 0.02 * h:
        return
    exact = min(rho_f, prob.rho_upper_regular())
    row = _scored_to_closed_form(prob, exact, method)
    assert row["rho_s_certified"] >= 0.95 * exact, row


def test_bracket_is_unit_free():
    """The bracket scales with the object (mm → m): the same radii over 1000, the same status."""
    a = bracket_two(box_pinch(), top=12.0)
    m = BOX.copy()
    m.apply_scale(1e-3)
    pm = mesh_pinch(m, [-0.02, 0, 0], [0.02, 0.005, 0], pad=8e-3)
    b = bracket_two(pm, top=12e-3)
    assert b is not None and b.status == a.status
    assert b.rho_s_lower_certified == pytest.approx(a.rho_s_lower_certified * 1e-3, rel=3e-3)
    assert math.isfinite(b.rho_s_upper_certified)
    assert np.isfinite(b.rho_s) and b.rho_s <= b.rho_s_upper_certified


def test_past_nguyens_radius_the_local_route_starts_from_the_search(tmp_path):
    """A pad pair of the planner's capsule whose ρ^S lies above Nguyen's radius (torsion holds
    it): no witness just above ρ_N, so Algorithm 2 runs, started from that search's answer, and
    gives the local route's ρ^S; the proof still brackets it."""
    prob, obj = capsule_pad_problem(tmp_path)
    searched = []
    assert bracket_two(prob, top=0.1 * obj.diag, searched=searched) is None
    assert len(searched) == 1 and searched[0].force_closure is not False
    rows = {how: score_problem(prob, ScoreOptions(scores=("rho_s",), rho_method=how),
                               empty_row(0), rho_cap=0.1 * obj.diag, eps_rho=None,
                               rho_start=0.01 * obj.diag)
            for how in ("local", "bracket")}
    b, loc = rows["bracket"], rows["local"]
    assert b["rho_s_status"] != "bracket" and b["rho_s"] > searched[0].rho
    assert b["rho_s"] == pytest.approx(loc["rho_s"], rel=0.02)
    assert b["rho_s_certified"] <= b["rho_s"] <= b["rho_s_upper_certified"]
    assert b["rho_s_certified"] <= loc["rho_s_upper_certified"] * (1 + 1e-9)
