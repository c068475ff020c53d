"""Never overstate safety: laws every verdict and every ρ^S must obey.

The grasps here are constructed for the tests (random plane grasps, merging
pairs with a degenerate loss of closure, scaled and rotated copies); none is
one of the paper's examples.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conegrasp import Oracle, solve_problem1, solve_problem2
from conegrasp.cones.models import Contact
from conegrasp.grasp import Grasp
from conegrasp.oracle import cvxpy_closure as _cvxpy_closure
from conegrasp.problem1 import Seed
from conegrasp.verdict import Verdict, decide_local
from conegrasp.numerics import DEFAULT

from _randgrasps import (force_closure_plane_problems, merging_pairs_problem, random_grasp,
                         random_rotation)


# --- the one verdict -------------------------------------------------------------

def test_verdict_vocabulary():
    assert Verdict.of(True) is Verdict.FORCE_CLOSURE and Verdict.of(None) is Verdict.UNDECIDED
    assert Verdict.NOT_FORCE_CLOSURE == "not force-closure" and str(Verdict.UNDECIDED) == "undecided"
    assert f"{Verdict.FORCE_CLOSURE:>14}" == " force-closure"
    assert [v.safe for v in Verdict] == [True, False, False]
    assert [v.force_closure for v in Verdict] == [True, False, None]


def test_decision_rule_band():
    L = 10.0
    band = DEFAULT.margin_decision * L
    assert decide_local(True, True, -1.0, L, DEFAULT) is Verdict.NOT_FORCE_CLOSURE
    assert decide_local(False, True, -2 * band, L, DEFAULT) is Verdict.FORCE_CLOSURE
    assert decide_local(False, True, -0.5 * band, L, DEFAULT) is Verdict.UNDECIDED
    assert decide_local(False, False, -1.0, L, DEFAULT) is Verdict.UNDECIDED


# --- degenerate plateau: two pairs that merge ------------------------------------

@pytest.fixture(scope="module")
def merging():
    return merging_pairs_problem(gap_a=16.0, gap_b=12.0)


def test_plateau_is_never_force_closure(merging):
    # once both pairs can merge (ρ ≥ 8) the grasp is two point contacts: ζ* = 0 exactly
    r = solve_problem1(merging, 1.0, 9.0, n_starts=4)
    assert r.verdict is not Verdict.FORCE_CLOSURE
    assert r.zeta_star >= -DEFAULT.margin_decision * merging.grasp.scale()
    assert r.zeta_star >= r.extra["zeta_nominal"]


@pytest.mark.slow
def test_plateau_rho_s(merging):
    for root in ("bisection", "secant"):
        t = solve_problem2(merging, 1.0, 14.0, 0.05, root=root)
        assert t.rho_s <= 8.0 + 0.05, root
        assert t.rho_s <= t.rho_s_upper_certified
        assert t.rho_s > 4.0          # force-closure well inside (ζ*(4) ≈ −0.29)
        assert solve_problem1(merging, 1.0, 0.9 * t.rho_s).verdict is Verdict.FORCE_CLOSURE


# --- monotone by construction -----------------------------------------------------

def test_witness_is_kept_at_larger_radius():
    probs = force_closure_plane_problems(6, seed=3)
    kept = 0
    for p in probs:
        L = p.grasp.scale()
        a = solve_problem1(p, 1.0, 0.3 * L, n_starts=3)
        if a.verdict is not Verdict.NOT_FORCE_CLOSURE:
            continue
        # one cold start only: the seed alone must carry the verdict over
        b = solve_problem1(p, 1.0, 0.45 * L, n_starts=1, seeds=[a])
        assert b.verdict is Verdict.NOT_FORCE_CLOSURE
        assert b.zeta_star >= a.zeta_star - 1e-12
        kept += 1
    assert kept >= 1   # the corpus does exercise the law


def test_seed_outside_the_regions_is_ignored():
    p = force_closure_plane_problems(1, seed=5)[0]
    L = p.grasp.scale()
    far = solve_problem1(p, 1.0, 0.6 * L, n_starts=2)
    moved = far.displacement()
    small = 0.25 * moved
    r = solve_problem1(p, 1.0, small, n_starts=2, seeds=[Seed.of(far)])
    assert r.displacement() <= small + 1e-9
    assert r.verify()["placements_in_regions"]


def test_never_below_the_nominal_placement():
    for p in force_closure_plane_problems(3, seed=11):
        z0 = Oracle().test(p.grasp).zeta_lower
        for method in ("decoupled", "nlp"):
            r = solve_problem1(p, 1.0, 0.2 * p.grasp.scale(), method=method, n_starts=2)
            assert r.zeta_star >= z0 - 1e-12, method


def _monotone(n, starts):
    # a verified witness at a means no force-closure answer at any b > a
    for p in force_closure_plane_problems(n, seed=7):
        L = p.grasp.scale()
        seen_witness = False
        for f in (0.1, 0.25, 0.4):
            r = solve_problem1(p, 1.0, f * L, n_starts=starts)
            if seen_witness:
                assert r.verdict is not Verdict.FORCE_CLOSURE
            seen_witness |= r.verdict is Verdict.NOT_FORCE_CLOSURE


def test_nested_regions_monotone_corpus():
    _monotone(4, 2)


@pytest.mark.slow
def test_nested_regions_monotone_corpus_large():
    _monotone(40, 8)


def _below_witness(n):
    for p in force_closure_plane_problems(n, seed=21):
        L = p.grasp.scale()
        t = solve_problem2(p, 1.0, 0.5 * L, 0.02 * L)
        assert t.rho_s <= t.rho_s_upper_certified
        assert t.rho1 <= t.rho_s <= t.rho2
        if t.witness is not None:
            assert t.witness.verify()["certificate"].ok
        for f in (0.15, 0.3, 0.5):
            if solve_problem1(p, 1.0, f * L).verdict is Verdict.NOT_FORCE_CLOSURE:
                assert t.rho_s <= f * L + 1e-9
                break


def test_rho_s_below_check_witness():
    p = force_closure_plane_problems(1, seed=21)[0]
    L = p.grasp.scale()
    t = solve_problem2(p, 1.0, 0.5 * L, 0.05 * L, n_starts=3)
    assert t.rho_s <= t.rho_s_upper_certified and t.rho1 <= t.rho_s <= t.rho2
    assert (t.witness is None) == math.isinf(t.rho_s_upper_certified)


@pytest.mark.slow
def test_rho_s_below_check_witness_corpus():
    _below_witness(12)


# --- invariance and solver fallbacks ----------------------------------------------

def _scaled(g, s):
    return Grasp(tuple(Contact(c.type, c.position * s, c.normal, c.mu, c.mu_s * s) for c in g.contacts))


@pytest.mark.parametrize("seed", range(6))
def test_oracle_verdict_invariant_under_scale_and_rigid_motion(seed):
    g = random_grasp(seed + 100, m=5)
    base = Oracle().test(g, 1.0).force_closure
    Rm = random_rotation(seed)
    for kappa in (1.0, math.inf):
        ref = Oracle().test(g, kappa).force_closure
        for s in (1e-3, 1e3):
            r = Oracle().test(_scaled(g, s), kappa)
            assert r.force_closure == ref and (r.force_closure is None or r.verify().ok)
        moved = g.transformed(Rm, np.array([30.0, -5.0, 12.0]))
        assert Oracle().test(moved, 1.0).force_closure == base


def test_rescaled_fallback_evidence_verifies_on_the_original():
    o = Oracle()
    done = {True: 0, False: 0}
    for seed in range(20):
        g = _scaled(random_grasp(seed), 250.0)
        r = o._rescaled(g, 1.0, [])
        if r.force_closure is not None:
            assert r.grasp is g and r.verify().ok
            done[r.force_closure] += 1
    assert done[True] and done[False]


def test_cvxpy_fallback_closure_evidence():
    g = Oracle().test  # noqa: F841  (the direct path, for comparison below)
    for seed in range(6):
        gr = random_grasp(seed)
        ref = Oracle().test(gr).force_closure
        r = _cvxpy_closure(gr, 1.0, DEFAULT)
        if r.force_closure is True:
            assert ref is True and r.verify().ok
        else:
            assert r.force_closure is None


def test_no_state_between_calls():
    g = random_grasp(112)
    a = Oracle().test(_scaled(g, 1000.0), 1.0)
    Oracle().test(g, 1.0)
    b = Oracle().test(_scaled(g, 1000.0), 1.0)
    assert a.force_closure == b.force_closure and b.verify().ok


def test_nearly_parallel_normals_answer():
    rng = np.random.default_rng(4)
    for eps in (1e-3, 1e-6, 1e-8):
        cs = [Contact("PCwF", rng.standard_normal(3) * 10,
                      (1 if i < 4 else -1) * np.array([0, 0, 1.0]) + eps * rng.standard_normal(3), 0.5)
              for i in range(5)]
        r = Oracle().test(Grasp(tuple(cs)), math.inf)
        assert r.force_closure is not True
        assert r.force_closure is None or r.verify().ok


def test_faceted_cylinder_witnesses_lie_on_the_mesh():
    # a two-finger soft grasp on the side of a 40-section cylinder (faces at 9° to each other):
    # every witness Algorithm 2 keeps, and the worst placement of each run, must be a placement
    # of the regions (on the mesh, within rho), and rho^S below the witness. Release fe83c8d
    # nudged face maxima off their triangles here and kept an off-surface witness
    import trimesh

    from conegrasp.problem2 import growing_problem2
    from conegrasp.surfaces.mesh import MeshSurface
    from conegrasp.uncertain import UncertainGrasp

    s = MeshSurface(trimesh.creation.cylinder(radius=0.03, height=0.08, sections=40))
    P = np.array([[-0.02784752033884063, -0.010922263639919131, -0.021813588275485914],
                  [0.028805649605953266, -0.008129421831967836, -0.016421220828445025]])
    N = np.array([[0.9238793541756101, 0.3826838629052152, 0.0],
                  [-0.9723701961211225, 0.2334442153821118, 0.0]])
    g = Grasp(tuple(Contact("SFCe", P[i], N[i], 0.5, 0.0026666666666666666) for i in range(2)))
    prob = UncertainGrasp(g, (s, s))
    res, _ = growing_problem2(prob, 1.0, rho_cap=0.01166, rho_start=0.001166, eps_rel=0.01)
    assert res.witness is not None and res.witness.verify().ok
    assert res.rho_s <= res.rho_s_upper_certified
    for r in res.results:
        assert r.verify().placements_in_regions, (r.rho, r.verdict)
