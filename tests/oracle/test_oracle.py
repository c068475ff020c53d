"""Fixed-contact oracle: paper values, certificates, cvxpy cross-check, invariances."""

import math

import numpy as np
import pytest
from _randgrasps import random_grasp, random_rotation
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conegrasp.cones.conic import scaled_matrix
from conegrasp.cones.models import Contact
from conegrasp.errors import InputError
from conegrasp.grasp import Grasp
from conegrasp.oracle import (SIMPLEX, Oracle, OracleResult, ascend_twist, build_closure_problem,
                              verify_certificate)

# Paper, Example 1 (expectations, not inputs)
PAPER_ZETA_RHO0 = -6.1697e-2
PAPER_ZETA_RHO4 = 5.6618e-2
PAPER_U_RHO4 = np.array([9.9138, 0.6496, 1.0336, 0.0, -0.4674, 0.0834]) * 1e-1
# the paper's r* at rho = 4, with r6* = (-2.5999, ...) read as x6 = -4.0000 (a typo in the
# paper: with x6 = -2.5999 the point lies 1.4 inside the region's boundary, unlike all the others)
PAPER_R_RHO4 = np.array([[-25.0, 24.2974, 11.0622], [25.0, 28.5222, 23.1580],
                         [25.0, 50.7033, 18.9377], [-1.0, 0.0, 15.0003],
                         [-1.0, 25.0002, 0.0], [-4.0, 25.9808, 35.0],
                         [-4.0, 60.6219, 14.9999]])


@pytest.fixture(scope="module")
def wedge_rho4(wedge_grasp):
    return wedge_grasp.placed(PAPER_R_RHO4)


def antipodal_pcwf(mu=0.5):
    return Grasp((Contact("PCwF", [1, 0, 0], [-1, 0, 0], mu),
                  Contact("PCwF", [-1, 0, 0], [1, 0, 0], mu)))


def test_wedge_rho0_paper_value(wedge_grasp):
    r = Oracle().test(wedge_grasp)
    assert r.force_closure is True
    assert r.zeta_star == pytest.approx(PAPER_ZETA_RHO0, abs=2e-5)
    assert r.zeta_lower <= r.zeta_star <= r.zeta_upper < 0
    assert r.closure_margin > 0 and r.forces.shape == (7, wedge_grasp.q)
    v = r.verify()
    assert v.ok and v.kind == "forces" and v.wrench_residual < 1e-6 and v.cone_violation < 1e-7
    # the twist attains ζ_lower
    assert np.linalg.norm(r.twist) == pytest.approx(1.0)
    assert wedge_grasp.margin(r.twist) == pytest.approx(r.zeta_lower, abs=1e-12)


def test_wedge_at_paper_rho4_placement(wedge_rho4):
    r = Oracle().test(wedge_rho4)
    assert r.force_closure is False
    assert r.zeta_star == pytest.approx(PAPER_ZETA_RHO4, abs=2e-5)
    assert r.zeta_lower <= r.zeta_star <= r.zeta_upper + 1e-12
    v = r.verify()
    assert v.ok and v.kind == "twist" and v.twist_margin >= 0
    assert np.allclose(r.twist, PAPER_U_RHO4, atol=2e-4)
    assert r.forces is None


def test_value_false_gives_same_verdict(wedge_grasp, wedge_rho4):
    for g in (wedge_grasp, wedge_rho4):
        a, b = Oracle(value=False).test(g), Oracle(value=True).test(g)
        assert a.force_closure == b.force_closure and a.verify().ok
        assert a.zeta_lower <= b.zeta_star + 1e-12     # value=False only has a lower bound


def test_frictionless_wedge_is_form_closure(wedge_grasp):
    """The paper: G0 is also form-closure (ρ^S(κ → ∞) ≈ 1.3175 > 0)."""
    r = Oracle().test(wedge_grasp, math.inf)
    assert r.force_closure is True and r.verify().ok
    assert Oracle().test(wedge_grasp, 1.0).zeta_star <= r.zeta_star < 0   # less friction, less margin


def test_antipodal_pcwf_is_rank_deficient():
    """Two antipodal point contacts cannot resist torque about their common line."""
    g = antipodal_pcwf()
    r = Oracle().test(g)
    assert r.force_closure is False
    assert r.zeta_star == 0.0 and r.zeta_upper == pytest.approx(0.0, abs=1e-12)
    v = r.verify()
    assert v.ok and abs(v.twist_margin) <= 1e-12
    # the consistent motion is the rotation about the x-axis (either sign)
    assert abs(abs(r.twist[3]) - 1.0) < 1e-9


def test_single_contact_not_closure():
    g = Grasp((Contact("SFCe", [0, 0, 0], [0, 0, 1], 0.5, 0.5),))
    r = Oracle().test(g)
    assert r.force_closure is False and r.verify().ok and r.zeta_star >= 0


def test_tampered_force_certificate_fails(wedge_grasp):
    r = Oracle().test(wedge_grasp)
    assert r.verify().ok
    F = r.forces.copy()
    F[0, 0] += 5.0                     # an SFCe normal force changed: wrench no longer matches
    assert not verify_certificate(wedge_grasp, 1.0, True, None, F).ok
    F = r.forces.copy()
    F[3] = 0.0                         # one simplex vertex no longer realised
    assert not verify_certificate(wedge_grasp, 1.0, True, None, F).ok
    assert not verify_certificate(wedge_grasp, 1.0, True, None, r.forces[:5]).ok     # wrong shape
    assert not verify_certificate(wedge_grasp, 1.0, True, None, None).ok
    # the same forces do not certify a grasp with less friction... nor another placement
    assert not verify_certificate(wedge_grasp.placed(PAPER_R_RHO4), 1.0, True, None, r.forces).ok


def test_tampered_twist_certificate_fails(wedge_grasp, wedge_rho4):
    r = Oracle().test(wedge_rho4)
    assert r.verify().ok
    assert not verify_certificate(wedge_grasp, 1.0, False, r.twist, None).ok   # wrong grasp
    assert not verify_certificate(wedge_rho4, 1.0, False, 2 * r.twist, None).ok  # not unit
    assert not verify_certificate(wedge_rho4, 1.0, False, -r.twist, None).ok
    assert not verify_certificate(wedge_rho4, 1.0, False, None, None).ok
    assert not verify_certificate(wedge_rho4, 1.0, None, r.twist, None).ok      # undecided


def test_verify_with_given_G_matches_default(wedge_grasp):
    r = Oracle().test(wedge_grasp)
    a = verify_certificate(wedge_grasp, 1.0, True, None, r.forces)
    b = verify_certificate(wedge_grasp, 1.0, True, None, r.forces, G=wedge_grasp.grasp_matrix())
    assert a.ok and b.ok and a.wrench_residual == pytest.approx(b.wrench_residual, abs=1e-15)


def test_cvxpy_formulation_agrees_and_resolves_without_rebuild(wedge_grasp, wedge_rho4):
    cp = pytest.importorskip("cvxpy")
    prob, Gp, s = build_closure_problem(wedge_grasp, 1.0)
    assert prob.is_dpp()
    prob.solve(solver=cp.CLARABEL)
    r = Oracle(value=False).test(wedge_grasp)
    assert s.value == pytest.approx(r.closure_margin, rel=1e-5, abs=1e-8)
    # another placement: assign the parameter, re-solve the same Problem object
    Gp.value = scaled_matrix(wedge_rho4, 1.0)
    prob.solve(solver=cp.CLARABEL)
    r4 = Oracle(value=False).test(wedge_rho4)
    assert s.value == pytest.approx(r4.closure_margin, abs=1e-7)
    assert s.value <= 1e-7              # not force-closure: no simplex vertex margin
    Gp.value = scaled_matrix(wedge_grasp, 1.0)
    prob.solve(solver=cp.CLARABEL)
    assert s.value == pytest.approx(r.closure_margin, rel=1e-5)


def test_ascent_never_decreases(wedge_grasp):
    rng = np.random.default_rng(9)
    for _ in range(5):
        u0 = rng.standard_normal(6)
        z0 = wedge_grasp.margin(u0 / np.linalg.norm(u0))
        u, z, it = ascend_twist(wedge_grasp, 1.0, u0)
        assert z >= z0 - 1e-15 and np.linalg.norm(u) == pytest.approx(1.0)
        assert wedge_grasp.margin(u) == pytest.approx(z, abs=1e-12)


def test_bad_kappa_raises(wedge_grasp):
    for bad in (0.99, -1, float("nan")):
        with pytest.raises(InputError) as e:
            Oracle().test(wedge_grasp, bad)
        assert e.value.field == "kappa"


def test_random_grasps_certificates_verify():
    """Every decided verdict on random grasps of all types carries a valid certificate."""
    seen = set()
    for seed in range(40):
        g = random_grasp(seed)
        for kappa in (1.0, 3.0):
            r = Oracle(value=False).test(g, kappa)
            assert isinstance(r, OracleResult)
            assert r.force_closure is not None, (seed, kappa, r.status)
            assert r.verify().ok, (seed, kappa)
            seen.add(r.force_closure)
    assert seen == {True, False}


# -- property tests -------------------------------------------------------------

SEEDS = st.integers(min_value=0, max_value=10 ** 6)
PROP = settings(max_examples=12, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])


def closure_grasp(seed):
    """A random grasp with enough contacts to be force-closure fairly often."""
    return random_grasp(seed, m=int(np.random.default_rng(seed).integers(4, 8)))


@PROP
@given(SEEDS, SEEDS)
def test_rotation_about_origin_keeps_verdict_and_zeta(seed, rseed):
    """ζ* is invariant under rotations about the origin: u → [Rε; Rφ] maps margins exactly.

    (A translation mixes ε and φ and does change ζ*; see the next test.)
    """
    g = closure_grasp(seed)
    h = g.transformed(random_rotation(rseed), np.zeros(3))
    a, b = Oracle().test(g), Oracle().test(h)
    assert a.force_closure == b.force_closure
    assert b.zeta_star == pytest.approx(a.zeta_star, abs=1e-6 * g.scale())


@PROP
@given(SEEDS, SEEDS)
def test_rigid_motion_keeps_verdict(seed, rseed):
    """Any rigid motion (rotation + translation) keeps the force-closure verdict."""
    g = closure_grasp(seed)
    p = np.random.default_rng(rseed).normal(scale=3.0, size=3)
    h = g.transformed(random_rotation(rseed), p)
    a, b = Oracle(value=False).test(g), Oracle(value=False).test(h)
    assert a.force_closure == b.force_closure
    assert b.verify().ok


@PROP
@given(SEEDS, st.floats(min_value=1.0, max_value=5.0), st.floats(min_value=1.0, max_value=5.0))
def test_larger_kappa_never_lowers_zeta(seed, k1, k2):
    """For fixed contacts less friction (larger κ) never lowers ζ* (ζ_i decrease in μ)."""
    k1, k2 = sorted((k1, k2))
    g = closure_grasp(seed)
    a, b = Oracle().test(g, k1), Oracle().test(g, k2)
    assert b.zeta_star >= a.zeta_star - 1e-6 * g.scale()
    if b.force_closure:
        assert a.force_closure
    # pointwise: the twist found at κ1 does at least as well at κ2
    assert g.margin(a.twist, k2) >= g.margin(a.twist, k1) - 1e-12


def test_simplex_geometry():
    assert SIMPLEX.shape == (7, 6)
    assert np.allclose(SIMPLEX.sum(axis=0), 0, atol=1e-14)
    assert np.allclose(np.linalg.norm(SIMPLEX, axis=1), 1)


def test_csc_holder_matches_dense_and_scipy():
    import scipy.sparse as sp

    from conegrasp.solvers.clarabel_ import CSC, as_csc, dense_csc

    rng = np.random.default_rng(3)
    A = rng.normal(size=(5, 4)) * (rng.random((5, 4)) < 0.5)
    for M in (CSC.from_dense(A), as_csc(sp.csc_matrix(A)), dense_csc(A)):
        assert np.array_equal(M.toarray(), A)
        S = sp.csc_matrix((M.data, M.indices, M.indptr), shape=M.shape)
        assert S.has_canonical_format and np.array_equal(S.toarray(), A)
    assert CSC.from_dense(A).nnz == np.count_nonzero(A) and dense_csc(A).nnz == A.size
    assert CSC.empty(3).toarray().shape == (3, 3) and CSC.empty(3).nnz == 0
    with pytest.raises(ValueError, match="2-D"):
        CSC.from_dense(np.ones(3))


def test_certifies_closure_is_the_tests_yes():
    # the shortcut used by minimum friction and critical kappa must answer exactly
    # "test() certified force-closure", on force-closure, not and borderline grasps
    from conegrasp.data.examples import pipe_problem, wedge_problem

    o = Oracle(value=False)
    seen = set()
    for seed in range(40):
        g = random_grasp(seed)
        for kappa in (1.0, 3.0, math.inf):
            want = o.test(g, kappa).force_closure is True
            assert o.certifies_closure(g, kappa) is want, (seed, kappa)
            seen.add(want)
    assert seen == {True, False}
    w, p = wedge_problem().grasp, pipe_problem().grasp
    assert o.certifies_closure(w, math.inf)       # the wedge is form-closure
    assert o.certifies_closure(p, 1.0) and not o.certifies_closure(p, 20.0)
    with pytest.raises(InputError, match="kappa"):
        o.certifies_closure(w, 0.5)


def test_ascent_merging_keeps_zeta_star(monkeypatch):
    # an ascent that reaches a point an earlier ascent passed through stops there; the
    # largest end over all ascents must not move (beyond solver noise) for that
    import conegrasp.oracle as oracle_mod

    grasps = [g for g in (random_grasp(s) for s in range(30))
              if Oracle(value=False).test(g).force_closure]
    assert len(grasps) >= 8
    # a start on an earlier path stops after one step
    visited: list = []
    oracle_mod.ascend_twist(grasps[0], 1.0, np.ones(6), visited=visited)
    assert len(visited) >= 2
    n_before = len(visited)
    _, _, it = oracle_mod.ascend_twist(grasps[0], 1.0, visited[0], visited=visited)
    assert it == 1 and len(visited) == n_before
    merged = [Oracle().test(g).zeta_star for g in grasps]
    monkeypatch.setattr(oracle_mod, "ASCENT_MERGE", 0.0)       # never merge
    full = [Oracle().test(g).zeta_star for g in grasps]
    for g, a, b in zip(grasps, merged, full):
        assert a == pytest.approx(b, abs=1e-9 * g.scale())
