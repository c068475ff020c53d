"""Algorithm 2 with a quality margin δ: ρ^S(δ), the largest radius at which every placement
keeps ζ* ≤ −δ (issue 8, item 6). δ = 0 is the paper's ρ^S."""

import math

import numpy as np
import pytest

import conegrasp as cg
from conegrasp.cones.margin import contact_margins

EPS = 1e-2


@pytest.fixture(scope="module")
def curves(wedge):
    return {d: cg.solve_problem2(wedge, 1.0, 4.0, EPS, margin=d) for d in (0.0, 0.005, 0.01)}


def test_zero_margin_is_the_papers_rho_s(wedge, curves):
    plain = cg.solve_problem2(wedge, 1.0, 4.0, EPS)
    a, b = curves[0.0].iterations, plain.iterations
    assert curves[0.0].rho_s == plain.rho_s and [r["rho"] for r in a] == [r["rho"] for r in b]
    # (cached solvers make ζ* history-dependent at round-off level only)
    assert [r["zeta_star"] for r in a] == pytest.approx([r["zeta_star"] for r in b], abs=1e-12)
    assert [r["verdict"] for r in a] == [r["verdict"] for r in b]
    assert curves[0.0].margin == 0.0 and "margin_met" not in plain.iterations[0]


def test_rho_s_shrinks_as_the_margin_grows(curves):
    r = [curves[d].rho_s for d in (0.0, 0.005, 0.01)]
    assert r[0] > r[1] > r[2] > 0
    assert r[0] == pytest.approx(2.5, abs=EPS)  # the paper's rho^S, as an expectation


def test_every_safe_loop_keeps_the_margin_and_the_witness_refutes_it(wedge, curves):
    for d in (0.005, 0.01):
        res = curves[d]
        for row in res.iterations:
            if row["margin_met"]:
                assert row["verdict"] == "force-closure" and row["zeta_star"] <= -d
        assert res.rho_s <= res.rho_s_upper_certified
        v = res.verify()
        assert v.ok and v.witness is not None and v.witness.ok
        w = res.witness
        g = wedge.grasp
        mu, mu_s = g.friction(1.0)
        u = np.asarray(w.twist) / np.linalg.norm(w.twist)
        z = float(np.min(contact_margins(u, w.placement, w.normals, g.codes, mu, mu_s)))
        assert z > -d and w.displacement() <= res.rho_s_upper_certified + 1e-12
        # at the bracket's lower end the worst placement found keeps the margin
        at1 = cg.solve_problem1(wedge, 1.0, res.rho1)
        assert at1.zeta_star <= -d + 1e-9


def test_margin_witness_verification_can_fail(curves):
    res = curves[0.01]
    # the same witness judged against a smaller margin no longer refutes it
    fake = cg.Problem2Result(**{**res.__dict__, "margin": 1e-6})
    assert not fake.verify().ok


def test_bad_margins(wedge):
    with pytest.raises(cg.InputError, match="margin"):
        cg.solve_problem2(wedge, 1.0, 4.0, EPS, margin=-1.0)
    with pytest.raises(cg.InputError, match="margin"):
        cg.solve_problem2(wedge, 1.0, 4.0, EPS, margin=0.01, root="certified")
    with pytest.raises(cg.InputError, match="margin"):
        cg.solve_problem2(wedge, 1.0, 4.0, EPS, margin=math.nan)


def test_margin_at_rho_zero_not_met(wedge):
    res = cg.solve_problem2(wedge, 1.0, 4.0, EPS, margin=0.1)  # zeta*(0) = -0.0617 > -0.1
    assert res.rho_s == 0.0 and res.status == "quality margin not met at rho = 0"
