"""Algorithms 2 and 3 on the wedge (paper Example 1, Table 1, Figure 10)."""

import math

import numpy as np
import pytest

from conegrasp.errors import InputError
from conegrasp.data.examples import wedge_problem
from conegrasp.problem2 import critical_kappa, solve_problem2, solve_problem3

PAPER_RHO_S = 2.5000
PAPER_FORM_CLOSURE_LIMIT = 1.3175
# Table 1: (rho1, rho2, rho) of the first loops; loop 9 prints rho1 = 2.8444, a typo for 2.4844
PAPER_TABLE1 = [(0, 4, 2.0), (2.0, 4, 3.0), (2.0, 3.0, 2.5), (2.0, 2.5, 2.25), (2.25, 2.5, 2.375),
                (2.375, 2.5, 2.4375), (2.4375, 2.5, 2.4688), (2.4688, 2.5, 2.4844),
                (2.4844, 2.5, 2.4922), (2.4922, 2.5, 2.4961)]


@pytest.fixture(scope="module")
def bisection(wedge):
    return solve_problem2(wedge, 1.0, 4.0, 1e-4)


def test_rho_s_bisection(bisection):
    assert abs(bisection.rho_s - PAPER_RHO_S) < 2e-4
    assert bisection.rho2 - bisection.rho1 <= 1e-4
    assert len(bisection.iterations) == 16
    assert bisection.witness is not None and bisection.witness.oracle.verify().ok


def test_iteration_table_follows_table1(bisection):
    for it, (r1, r2, r) in zip(bisection.iterations, PAPER_TABLE1):
        assert it["rho1"] == pytest.approx(r1, abs=1e-4)
        assert it["rho2"] == pytest.approx(r2, abs=1e-4)
        assert it["rho"] == pytest.approx(r, abs=1e-4)
    # zeta* values of Table 1 (units 1e-2) at rho = 2, 3, 2.25
    z = {round(it["rho"], 4): it["zeta_star"] for it in bisection.iterations}
    assert z[2.0] == pytest.approx(-1.1853e-2, abs=2e-5)
    assert z[3.0] == pytest.approx(1.8513e-2, abs=2e-5)
    assert z[2.25] == pytest.approx(-0.5891e-2, abs=2e-5)


def test_secant_same_answer_fewer_runs(wedge, bisection):
    res = solve_problem2(wedge, 1.0, 4.0, 1e-4, root="secant")
    assert abs(res.rho_s - bisection.rho_s) < 1e-4
    assert res.rho2 - res.rho1 <= 1e-4
    assert res.evaluations < bisection.evaluations


def test_form_closure_limit(wedge):
    res = solve_problem2(wedge, 1e4, 4.0, 1e-4, root="secant")
    assert abs(res.rho_s - PAPER_FORM_CLOSURE_LIMIT) < 5e-4
    assert critical_kappa(wedge) == math.inf


def test_curve_non_increasing(wedge):
    res = solve_problem3(wedge, [1.0, 2.0, 5.0, math.inf], 4.0, 1e-3, root="secant")
    assert all(a >= b - 1e-3 for a, b in zip(res.rho_s, res.rho_s[1:]))
    assert res.form_closure is True


def test_bad_inputs(wedge):
    with pytest.raises(InputError, match="rho_upper"):
        solve_problem2(wedge, 1.0, 10.0)
    with pytest.raises(InputError, match="eps_rho"):
        solve_problem2(wedge, 1.0, 4.0, 0.0)
    with pytest.raises(InputError, match="kappa"):
        solve_problem3(wedge, [1.0, 0.2])


from hypothesis import given, settings, strategies as st
from scipy.spatial.transform import Rotation


@settings(max_examples=3, deadline=None)
@given(st.integers(min_value=0, max_value=2**31 - 1))
def test_rigid_motion_keeps_rho_s(seed):
    """ζ* depends on the origin (u mixes translation and rotation), its sign does not:
    ρ^S is invariant under a rigid motion of the whole scene."""
    rng = np.random.default_rng(seed)
    R = Rotation.random(random_state=seed).as_matrix()
    p = rng.uniform(-100, 100, 3)
    base = solve_problem2(wedge_problem(), 1.0, 4.0, 1e-3, root="secant")
    moved = solve_problem2(wedge_problem().transformed(R, p), 1.0, 4.0, 1e-3, root="secant")
    assert abs(moved.rho_s - base.rho_s) <= 1e-3


def test_recheck_upper_only_skips_the_recheck_at_rho_upper(wedge):
    # force-closure at rho^U = 1 (rho^S = 2.5): with recheck_upper the answer at rho^U is
    # re-checked by a boosted cold search (one more evaluation), without it it is not
    a = solve_problem2(wedge, 1.0, 1.0, 1e-2, root="secant")
    b = solve_problem2(wedge, 1.0, 1.0, 1e-2, root="secant", recheck_upper=False)
    assert a.status == b.status == "force-closure up to rho^U"
    assert a.rho_s == b.rho_s == 1.0
    assert b.evaluations == a.evaluations - 1
    # below rho^U the final rho1 is still re-checked
    c = solve_problem2(wedge, 1.0, 4.0, 1e-2, root="secant", recheck_upper=False)
    assert len(c.recheck_iterations) >= 1 and c.rho_s == pytest.approx(2.5, abs=1e-2)
