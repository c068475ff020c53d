"""The certified bracket of ζ* for force-closure grasps with fixed contacts (issue 8, item 5):
an inner polytope of the wrench set K, built by support points and re-checked in numpy."""

import numpy as np
import pytest

import conegrasp as cg
from conegrasp.oracle import verify_inner, zeta_star_bracket
from conegrasp.oracle.inner import support_points

from _randgrasps import force_closure_plane_problems


def _zeta(grasp, kappa, U):
    return np.array([grasp.margin(u / np.linalg.norm(u), kappa) for u in U])


@pytest.mark.parametrize("name, paper", [("wedge", -6.1697e-2), ("pipe", -1.4525e-1)])
def test_paper_examples_to_1e6(name, paper):
    g = cg.example(name).grasp
    o = cg.Oracle(rng=0).test(g, 1.0)
    b = zeta_star_bracket(o)
    assert b.verified and b.lower == o.zeta_lower <= b.upper
    assert b.relative_gap <= 1e-6                       # ζ* to 1e-6 relative, certified
    assert b.iterations < 60                             # converged, not stopped by the budget
    assert b.upper < o.zeta_upper                        # tighter than the simplex bound
    assert b.lower <= paper + 1e-6 and paper - 1e-6 <= b.upper + 1e-6  # the paper's value inside


def test_random_corpus_brackets_contain_every_twist():
    rng = np.random.default_rng(11)
    for P in force_closure_plane_problems(6, seed=3):
        g = P.grasp
        o = cg.Oracle(rng=0).test(g, 1.0)
        b = zeta_star_bracket(o, max_iter=60)
        assert b.verified, "the inner polytope should verify on these grasps"
        assert b.lower <= b.upper <= o.zeta_upper + 1e-12
        # no twist does better than the certified upper bound (random and near u*)
        U = np.vstack([rng.standard_normal((300, 6)),
                       o.twist + 0.05 * rng.standard_normal((300, 6))])
        assert float(np.max(_zeta(g, 1.0, U))) <= b.upper + 1e-12


def test_tampered_evidence_fails():
    g = cg.example("wedge").grasp
    o = cg.Oracle(rng=0).test(g, 1.0)
    b = zeta_star_bracket(o)
    ok, r, _ = verify_inner(g, 1.0, b.points, b.forces, b.facets, b.normals)
    assert ok and r > 0 and -r == pytest.approx(b.upper)
    P = b.points.copy(); P[0] *= 1.5                     # a point not realised by its forces
    assert not verify_inner(g, 1.0, P, b.forces, b.facets, b.normals)[0]
    assert not verify_inner(g, 1.0, b.points, b.forces, b.facets[1:], b.normals[1:])[0]
    F = b.forces.copy(); F[0, 1] += 10.0                 # outside its friction cone
    assert not verify_inner(g, 1.0, b.points, F, b.facets, b.normals)[0]
    N = b.normals.copy(); N[0] = N[0] + 0.1 * N[1]       # a facet tilted off its vertices
    assert not verify_inner(g, 1.0, b.points, b.forces, b.facets, N)[0]


def test_support_points_are_extreme():
    g = cg.example("pipe").grasp
    rng = np.random.default_rng(0)
    V = rng.standard_normal((50, 6))
    W, F, h = support_points(g, 1.0, V)
    assert np.allclose(np.einsum("kd,kd->k", W, V), h)
    assert np.allclose(F @ g.grasp_matrix().T, W)
    # h_K(v) = −ζ(−v): the support value is the margin of the opposite twist
    for v, hv in zip(V[:10], h[:10]):
        assert hv == pytest.approx(-g.margin(-v, 1.0), rel=1e-12, abs=1e-12)


def test_not_force_closure_has_no_inner_bracket():
    g = cg.Grasp((cg.Contact("PCwF", [0, 0, 10], [0, 0, -1], 0.5),
                  cg.Contact("PCwF", [0, 0, -10], [0, 0, 1], 0.5)))   # spins about the axis
    o = cg.Oracle(rng=0).test(g, 1.0)
    assert o.force_closure is False
    b = zeta_star_bracket(o)
    assert not b.verified and np.isnan(b.upper)


def test_check_reports_the_tight_bracket(capsys):
    from conegrasp.cli import main

    import json
    assert main(["check", "wedge", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    zb = d["zeta_bracket"]
    assert zb["verified"] and zb["relative_gap"] <= 1e-6
    assert d["zeta_star_lower"] <= d["zeta_star"] <= d["zeta_star_upper"] < 0
    assert (d["zeta_star_upper"] - d["zeta_star_lower"]) <= 1e-6 * abs(d["zeta_star"])
