"""Algorithm 1 on the wedge (paper Example 1): both searches find the global maximum."""

import math

import numpy as np
import pytest

from conegrasp.errors import InputError
from conegrasp.problem1 import solve_problem1

# The paper's values (Example 1, Table 1), as expectations.
PAPER_ZETA = {0.0: -6.1697e-2, 2.0: -1.1853e-2, 2.25: -0.5891e-2, 3.0: 1.8513e-2, 4.0: 5.6618e-2}
PAPER_U_RHO4 = np.array([9.9138, 0.6496, 1.0336, 0.0, -0.4674, 0.0834]) * 1e-1
ZETA_TOL = 2e-5


@pytest.mark.parametrize("method", ["decoupled", "nlp"])
@pytest.mark.parametrize("rho", sorted(PAPER_ZETA))
def test_wedge_zeta_star_matches_paper(wedge, method, rho):
    res = solve_problem1(wedge, 1.0, rho, method=method, rng=1)
    assert abs(res.zeta_star - PAPER_ZETA[rho]) < ZETA_TOL
    # force-closure exactly when zeta* < 0, and the oracle at r* agrees
    assert res.force_closure is (PAPER_ZETA[rho] < 0)
    assert res.oracle.force_closure is res.force_closure
    check = res.verify(wedge)
    assert check["placements_in_regions"]
    assert check["certificate"].ok


def test_wedge_rho4_twist_and_placement(wedge):
    res = solve_problem1(wedge, 1.0, 4.0)
    assert res.force_closure is False and res.certified
    assert np.allclose(res.twist, PAPER_U_RHO4 / np.linalg.norm(PAPER_U_RHO4), atol=2e-4)
    for c, r in zip(wedge.grasp.contacts, res.placement):
        assert np.linalg.norm(r - c.position) <= 4.0 + 1e-8
        # stays in the plane of its face
        assert abs((r - c.position) @ c.normal) < 1e-9
    # the certificate is a consistent twist: every zeta_i >= 0 at r*
    g = wedge.grasp.placed(res.placement, res.normals)
    assert g.margins(res.twist).min() >= -1e-10


def test_larger_rho_never_lowers_zeta(wedge):
    vals = [solve_problem1(wedge, 1.0, rho).zeta_star for rho in (0.5, 1.0, 1.5)]
    assert vals[0] <= vals[1] + 1e-9 <= vals[2] + 2e-9


def test_larger_kappa_never_lowers_zeta(wedge):
    a = solve_problem1(wedge, 1.0, 1.0).zeta_star
    b = solve_problem1(wedge, 2.0, 1.0).zeta_star
    c = solve_problem1(wedge, math.inf, 1.0).zeta_star
    assert a <= b + 1e-9 <= c + 2e-9


def test_bad_inputs(wedge):
    with pytest.raises(InputError, match="rho"):
        solve_problem1(wedge, 1.0, -1.0)
    with pytest.raises(InputError, match="kappa"):
        solve_problem1(wedge, 0.5, 1.0)
    with pytest.raises(InputError, match="method"):
        solve_problem1(wedge, 1.0, 1.0, method="magic")
    with pytest.raises(InputError, match="rho"):
        solve_problem1(wedge, 1.0, 6.0)  # past the wedge's regular bound (5.31: C3 near an edge)


def test_answers_do_not_depend_on_what_ran_before():
    # the oracle's solvers are cached and updated in place; every top-level call starts
    # from fresh ones, so the same call gives the same answer, bit for bit, whatever ran
    # before it in the process (a batch row equals a fresh check or tolerance)
    from _randgrasps import random_plane_problem

    from conegrasp.oracle import Oracle
    from conegrasp.problem2 import solve_problem2

    from _randgrasps import random_rotation

    rng = np.random.default_rng(21)
    a = random_plane_problem(rng)
    b = a.transformed(random_rotation(3), np.array([1.0, -2.0, 0.5]))  # same contact types
    first = solve_problem1(a, 1.0, 0.5)
    first2 = solve_problem2(a, 1.0, 2.0, 1e-2, root="secant")
    for _ in range(2):          # other work in between, with the same contact types too
        solve_problem1(b, 1.0, 0.7)
        solve_problem2(b, 1.0, 2.0, 1e-2, root="secant")
        Oracle().test(a.grasp, 1.3)
    again = solve_problem1(a, 1.0, 0.5)
    again2 = solve_problem2(a, 1.0, 2.0, 1e-2, root="secant")
    assert again.zeta_star == first.zeta_star and again.verdict == first.verdict
    assert np.array_equal(again.twist, first.twist)
    assert again2.rho_s == first2.rho_s and again2.evaluations == first2.evaluations


def test_every_top_level_call_builds_its_own_solvers(monkeypatch):
    # what makes answers history-free: a top-level solve_problem1 / solve_problem2 call
    # starts from new Clarabel solvers for the oracle's cached programs; calls nested
    # inside it share them
    from conegrasp.data.examples import wedge_problem
    from conegrasp.problem2 import solve_problem2
    from conegrasp.solvers import clarabel_

    built = []
    real = clarabel_.DefaultSolver

    def counting(*args, **kwargs):
        built.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(clarabel_, "DefaultSolver", counting)
    w = wedge_problem()
    solve_problem1(w, 1.0, 1.0)
    first = len(built)
    solve_problem1(w, 1.0, 1.0)
    assert first > 0 and len(built) == 2 * first   # the same solvers built again
    built.clear()
    r = solve_problem2(w, 1.0, 4.0, 1e-2, root="secant")
    assert r.evaluations > 3 and len(built) <= 2 * first  # its runs share the solvers


def test_block_ascent_lets_the_oracle_decide_where_it_stops(monkeypatch):
    """Two point contacts with friction are never force-closure (nothing resists a spin
    about the line through them). With the rounds' twist step made useless, every block
    ascent stops at a negative ζ; the exact fixed-contact test at the placement it stopped
    on must still answer with the oracle's consistent twist (ζ ≥ 0 there)."""
    from conegrasp.cones.models import Contact
    from conegrasp.grasp import Grasp
    from conegrasp.oracle import Oracle
    from conegrasp.problem1 import local
    from conegrasp.problem1.placement import Evaluator, random_twist, unit
    from conegrasp.surfaces.plane import Plane
    from conegrasp.uncertain import UncertainGrasp

    cs = (Contact("PCwF", [10.0, 0, 0], [-1.0, 0, 0], 0.5),
          Contact("PCwF", [-10.0, 0, 0], [1.0, 0.2, 0], 0.5))
    g = Grasp(cs)
    problem = UncertainGrasp(g, tuple(Plane(c.position, c.normal) for c in g.contacts))
    ev = Evaluator(problem, 1.0, problem.regions(2.0))
    # the rounds' twist through best_twist (the Python path), made useless
    monkeypatch.setenv("CONEGRASP_JIT", "0")
    monkeypatch.setattr(local, "best_twist",
                        lambda grasp, kappa, u0, oracle, ascent_iter=3, **_:
                        (unit(u0), grasp.margin(unit(u0), kappa)))
    rng = np.random.default_rng(2)
    starts = [random_twist(g, rng) for _ in range(8)]
    tol = 1e-9 * g.scale()
    for u0 in starts:
        u, ps, z, _ = local.decoupled_local(ev, 1.0, u0, Oracle(value=False))
        assert z >= -tol
        assert float(np.min(ev.zetas(u, ps))) == pytest.approx(z, abs=1e-12)
    monkeypatch.setattr(local, "_decide_at", lambda ev, kappa, oracle, u, ps, z: (u, ps, z))
    stopped = [local.decoupled_local(ev, 1.0, u0, Oracle(value=False))[2] for u0 in starts]
    assert min(stopped) < -tol          # without the decision the ascents do stop below 0
