"""ρ^S in the batch (issue 11): the growing ρ^U reuses every earlier Algorithm-1 answer, the
secant search's probes steer and the final ρ1 keeps its full-strength cold re-check."""

import math

import numpy as np
import pytest
import trimesh

import conegrasp.problem2.zeta as Z
from conegrasp.batch import load_object
from conegrasp.cones.models import Contact
from conegrasp.errors import InputError
from conegrasp.grasp import Grasp
from conegrasp.gripper import torsional_friction
from conegrasp.problem1 import solve_problem1
from conegrasp.options import SearchOptions
from conegrasp.problem2 import PROBE_STARTS, Bracket, ZetaOfRho, growing_problem2, solve_problem2
from conegrasp.uncertain import UncertainGrasp
from conegrasp.verdict import Verdict

from _acronym import BOX, MU


def _pinch(surface, alpha):
    """Two soft pads on the box's ±x faces, the line between them tilted by α."""
    off = 0.02 * math.tan(alpha)
    p = np.array([[-0.02, 0.0, -off], [0.02, 0.0, off]])
    n = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    cs = tuple(Contact("SFCe", p[i], n[i], MU, torsional_friction(MU, 0.008)) for i in range(2))
    return UncertainGrasp(Grasp(cs), (surface, surface))


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    path = tmp_path_factory.mktemp("box") / "box.obj"
    trimesh.creation.box(extents=BOX).export(path)
    return load_object(path)


@pytest.fixture(scope="module")
def capsule(tmp_path_factory):
    path = tmp_path_factory.mktemp("capsule") / "capsule.obj"
    m = trimesh.creation.capsule(height=0.06, radius=0.03, count=[16, 16])
    m.apply_scale([1.0, 0.75, 1.0])
    m.export(path)
    return load_object(path)


def _traced(monkeypatch):
    """Record (rho, n_starts, polish, warm) of every Algorithm-1 run of Algorithm 2."""
    calls = []
    orig = Z.solve_problem1

    def spy(problem, kappa, rho, **kw):
        res = orig(problem, kappa, rho, **kw)
        calls.append((rho, kw.get("n_starts"), kw.get("polish", True), kw.get("warm"), res))
        return res

    monkeypatch.setattr(Z, "solve_problem1", spy)
    return calls


def _growing(problem, diag, **kw):
    return growing_problem2(problem, 1.0, rho_cap=0.1 * diag, rho_start=0.01 * diag,
                            eps_rel=0.01, **kw)


def test_growing_rho_upper_evaluates_each_radius_once(box, monkeypatch):
    # rho^S = 0.01 - 0.02 tan 15° = 4.64e-3 needs three runs (rho^U 1.2e-3, 4.7e-3, 1.2e-2)
    calls = _traced(monkeypatch)
    prob = _pinch(box.surface, math.radians(15))
    res, evals = _growing(prob, box.diag)
    radii = [c[0] for c in calls if c[1] is None or c[1] < 24]   # the re-checks aside
    assert radii.count(0.0) == 1
    assert len(radii) == len(set(radii))
    assert 0.04 * box.diag in radii                 # it grew twice
    assert evals == len(calls) == len(res.results)
    assert res.rho_s == pytest.approx(0.01 - 0.02 * math.tan(math.radians(15)),
                                      abs=res.eps_rho)
    assert res.rho_s <= res.rho_s_upper_certified


@pytest.mark.parametrize("alpha", [0.0, 15.0, 22.0])
def test_growing_rho_s_has_the_closed_form_and_stays_below_its_witness(box, alpha):
    prob = _pinch(box.surface, math.radians(alpha))
    exact = 0.01 - 0.02 * math.tan(math.radians(alpha))
    for probe in (PROBE_STARTS, None):
        res, _ = _growing(prob, box.diag, n_starts_probe=probe)
        assert res.status == "secant"
        assert res.rho1 <= exact + 1e-9 and res.rho_s <= res.rho_s_upper_certified
        assert res.rho_s == pytest.approx(exact, abs=res.eps_rho)
        assert res.witness is not None and res.verify().ok


@pytest.mark.slow
def test_capsule_quick_probes_agree_with_full_evaluations(capsule):
    # a curved mesh: rho^S of quick steering within eps_rho of full evaluations at every
    # probe, and neither above the other's witness by more than one eps_rho
    for x in (0.0, 0.004):
        p = np.array([[-0.03, 0.0, x], [0.03, 0.0, -x]])
        n = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
        cs = tuple(Contact("SFCe", p[i], n[i], MU, torsional_friction(MU, 0.008))
                   for i in range(2))
        prob = UncertainGrasp(Grasp(cs), (capsule.surface, capsule.surface))
        quick, _ = _growing(prob, capsule.diag)
        full, _ = _growing(prob, capsule.diag, n_starts_probe=None)
        eps = max(quick.eps_rho, full.eps_rho)
        assert quick.rho_s <= quick.rho_s_upper_certified
        assert quick.rho_s <= full.rho_s_upper_certified + 1e-12
        assert abs(quick.rho_s - full.rho_s) <= 1.5 * eps


def test_recheck_runs_the_plain_starts_a_probe_left_out(box, monkeypatch):
    calls = _traced(monkeypatch)
    prob = _pinch(box.surface, math.radians(15))
    res, _ = _growing(prob, box.diag)
    f = ZetaOfRho(prob, 1.0, "decoupled", SearchOptions(rng=0))
    plain = f.cold_twists(f.plain_starts)
    rechecks = [c for c in calls if c[1] == 24]
    assert rechecks and all(c[2] for c in rechecks)          # polished
    probes = [c for c in calls if c[1] == PROBE_STARTS]
    assert probes and not any(c[2] for c in probes)          # quick
    added = 0
    for rho, _, _, warm, _ in rechecks:
        done = max([c[1] or 8 for c in calls if c[0] == rho and c[1] != 24], default=0)
        extra = plain[done:]
        assert all(any(np.allclose(w, t) for w in warm) for t in extra)
        added += len(extra)
    assert added > 0     # the final rho1 came from a quick probe here


def test_cold_twists_are_the_starts_solve_local_draws(box):
    # the plain check's starts given again as warm twists add nothing: the same twists
    prob = _pinch(box.surface, math.radians(15))
    f = ZetaOfRho(prob, 1.0, "decoupled", SearchOptions(rng=3))
    res = solve_problem1(prob, 1.0, 1e-3, n_starts=8, rng=3, warm=f.cold_twists(8))
    assert res.starts == 8
    other = ZetaOfRho(prob, 1.0, "decoupled", SearchOptions(rng=4))
    res = solve_problem1(prob, 1.0, 1e-3, n_starts=8, rng=3, warm=other.cold_twists(8))
    assert res.starts == 8 + 7


def test_prior_results_join_the_bracket_and_are_not_evaluated_again(box, monkeypatch):
    prob = _pinch(box.surface, math.radians(15))
    first = solve_problem2(prob, 1.0, 1e-3, 1e-5, root="secant", recheck_upper=False)
    assert first.status == "force-closure up to rho^U"
    calls = _traced(monkeypatch)
    res = solve_problem2(prob, 1.0, 8e-3, 8e-5, root="secant", prior=first.results)
    assert 0.0 not in [c[0] for c in calls] and 1e-3 not in [c[0] for c in calls]
    assert res.evaluations == len(calls)
    assert res.results[:len(first.results)] == first.results
    assert res.zeta0 == first.zeta0
    with pytest.raises(InputError, match="prior"):
        solve_problem2(prob, 2.0, 8e-3, 8e-5, root="secant", prior=first.results)
    with pytest.raises(InputError, match="n_starts_probe"):
        solve_problem2(prob, 1.0, 8e-3, 8e-5, root="secant", n_starts_probe=0)


# ---------------------------------------------------------------------------
# the root step
# ---------------------------------------------------------------------------

class _R:
    """Just what Bracket.add reads of a Problem1Result."""

    def __init__(self, rho, zeta):
        self.rho, self.zeta_star = rho, zeta
        self.verdict = Verdict.FORCE_CLOSURE if zeta < 0 else Verdict.NOT_FORCE_CLOSURE

    def displacement(self):
        return self.rho


def _bracket(points, rho_upper=10.0):
    br = Bracket(rho_upper)
    for r, z in points:
        br.add(_R(r, z))
    return br


def test_estimate_is_exact_on_a_line_and_none_at_a_jump():
    line = lambda r: 0.5 * (r - 3.21)
    br = _bracket([(r, line(r)) for r in (0.0, 1.0, 6.0, 7.0)])
    assert br.estimate(line(0.0)) == pytest.approx(3.21)
    # a jump between 2 and 3: the secant from the left passes rho2, the one from the right
    # falls below rho1
    step = lambda r: -1.0 + 0.01 * r if r < 2.5 else 1.0 + 0.01 * r
    br = _bracket([(r, step(r)) for r in (0.0, 2.0, 3.0, 4.0)])
    assert br.estimate(step(0.0)) is None


def test_illinois_weight_moves_false_position_to_the_stale_end():
    br = _bracket([(0.0, -1.0), (5.0, 100.0)])
    f0 = br.estimate(-1.0)
    f2 = br.estimate(-1.0, stale=(0, 3))
    assert 0 < f0 < f2 < 5.0 and f2 == pytest.approx(-(-1.0) * 5.0 / (25.0 + 1.0))


def test_crossing_is_on_the_line_and_never_above_the_midpoint():
    br = _bracket([(0.0, -1.0), (1.0, -0.1), (1.1, 0.9)])
    assert br.crossing() == pytest.approx(1.01)
    br = _bracket([(0.0, -1.0), (1.0, -0.9), (1.1, 0.1)])
    assert br.crossing() == pytest.approx(1.05)      # the midpoint


@pytest.mark.parametrize("alpha", [0.0, 15.0])
def test_batch_rho_s_certified_is_the_closed_form_from_below(box, alpha):
    # the proof over whole regions (Nguyen's condition on the two pads) proves the closed
    # form's radius to within its tolerance and never more than the witness
    from conegrasp.batch import ScoreOptions, score_problem
    from conegrasp.batch_score import empty_row

    prob = _pinch(box.surface, math.radians(alpha))
    exact = 0.01 - 0.02 * math.tan(math.radians(alpha))
    row = score_problem(prob, ScoreOptions(scores=("rho_s",)), empty_row(0),
                        rho_cap=0.1 * box.diag, eps_rho=None)
    lo, up = row["rho_s_certified"], row["rho_s_upper_certified"]
    assert row["rho_s_certificate"] == "proven"
    assert exact * 0.99 <= lo <= up and row["rho_s"] <= up
    assert row["rho_s_bracket_ratio"] == pytest.approx(up / lo)


def test_two_pads_beyond_nguyens_radius_prove_it_in_a_fraction_of_the_budget(tmp_path):
    # a pad pair of the planner's capsule (experiments/bench_plan.py, candidate 0): the local
    # rho^S lies above the largest radius where Nguyen's condition holds on the pieces; the
    # branching just below rho^S ran to its time limit and proved only the nominal grasp.
    # Nguyen's radius is proven first now, with no conic program
    from conegrasp.problem2 import certify_result
    from conegrasp.proof import nguyen

    from _randgrasps import capsule_pad_problem

    prob, obj = capsule_pad_problem(tmp_path)
    res, _ = growing_problem2(prob, rho_cap=0.1 * obj.diag, rho_start=0.01 * obj.diag)
    local = res.rho_s
    assert not nguyen.region_margin(prob, 0.998 * local) > nguyen.STRICT
    certify_result(res, prob, time_limit=2.0)
    c = res.certificate
    assert c.status.startswith("proven") and "time limit" not in c.status
    assert c.proof.verify()
    assert 0.95 * local <= c.rho_proven <= res.rho_s_upper_certified
    assert nguyen.region_margin(prob, c.rho_proven) > nguyen.STRICT
    assert c.time < 1.0          # (the old first attempt alone took its whole budget)
