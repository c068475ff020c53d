"""Sampler + local search around the certified oracle (method "sample")."""

from __future__ import annotations

import numpy as np
import pytest

from conegrasp.errors import InputError
from conegrasp.data.test_objects import box_mesh, mesh_problem
from conegrasp.problem1.sample import SampleBudget, solve_problem1_sample
from conegrasp.problem1 import solve_problem1

# paper, Example 1 (expectations only)
ZETA_WEDGE_0 = -6.1698e-2
ZETA_WEDGE_2 = -1.1853e-2
ZETA_WEDGE_4 = 5.6618e-2
RHO_S_WEDGE = 2.5000


def test_rho_zero_is_the_fixed_contact_value(wedge_planes_or_mesh):
    r = solve_problem1_sample(wedge_planes_or_mesh, 1.0, 0.0)
    # at ρ = 0 the contacts are fixed: the oracle's verified forces are a proof
    assert r.method == "sample" and r.force_closure is True and r.certified
    assert r.zeta_star == pytest.approx(ZETA_WEDGE_0, abs=1e-5)


def test_witness_at_rho_4(wedge_planes_or_mesh):
    r = solve_problem1_sample(wedge_planes_or_mesh, 1.0, 4.0, rng=5)
    assert r.force_closure is False and r.certified
    assert r.zeta_star == pytest.approx(ZETA_WEDGE_4, abs=1e-5)
    ver = r.verify(wedge_planes_or_mesh)
    assert ver["placements_in_regions"] and ver["certificate"].ok
    assert np.all(np.linalg.norm(r.placement - wedge_planes_or_mesh.grasp.positions, axis=1) <= 4.0 + 1e-9)
    # it stopped at the first round with a witness and counted its oracle checks
    assert r.extra["witness_round"] == 1
    assert r.extra["oracle_checks"] >= 1 and r.extra["placements_per_second"] > 0


def test_force_closure_at_rho_2_matches_paper(wedge_planes_or_mesh):
    r = solve_problem1_sample(wedge_planes_or_mesh, 1.0, 2.0)
    assert r.force_closure is True and not r.certified
    assert r.zeta_star == pytest.approx(ZETA_WEDGE_2, abs=1e-5)
    assert r.extra["witness_round"] is None
    assert r.extra["rounds"] == SampleBudget().rounds


def test_sign_change_around_rho_s(wedge_on_mesh):
    P = wedge_on_mesh
    below = solve_problem1_sample(P, 1.0, RHO_S_WEDGE - 5e-3)
    above = solve_problem1_sample(P, 1.0, RHO_S_WEDGE + 5e-3)
    assert below.force_closure is True and above.force_closure is False
    assert below.zeta_star < 0 < above.zeta_star


def test_dispatch_and_reproducible(wedge):
    P = wedge
    a = solve_problem1(P, 1.0, 3.0, method="sample", rng=11)
    b = solve_problem1_sample(P, 1.0, 3.0, rng=11)
    assert a.method == "sample" and a.force_closure is False
    # same seed, same search (Clarabel's cached programs may differ in the last bits)
    assert a.zeta_star == pytest.approx(b.zeta_star, abs=1e-12)
    assert np.allclose(a.placement, b.placement, atol=1e-9)
    assert a.extra["oracle_checks"] == b.extra["oracle_checks"]


def test_budget_limits_and_validation(wedge):
    P = wedge
    r = solve_problem1_sample(P, 1.0, 2.0, budget={"rounds": 1, "oracle_checks": 3, "refine": 1})
    assert r.extra["oracle_checks"] == 3 and r.extra["rounds"] == 1
    for bad in ({"rounds": 0}, {"samples": 2.5}, {"time_limit": 0}, {"nope": 1}):
        with pytest.raises(InputError) as e:
            solve_problem1_sample(P, 1.0, 2.0, budget=bad)
        assert e.value.field.startswith("budget")
    with pytest.raises(InputError):
        solve_problem1_sample(P, 1.0, -1.0)


def test_mixed_types_on_a_box_crossing_edges():
    # a box held by mixed contacts near its edges; regions may cross the edges
    P = mesh_problem(box_mesh((60.0, 40.0, 30.0)), [
        {"type": "SFCe", "position": [-30.0, 0.0, 12.0], "mu": 0.3, "mu_s": 0.3},
        {"type": "PCwF", "position": [30.0, 5.0, 12.0], "mu": 0.3},
        {"type": "PCwF", "position": [30.0, -5.0, -12.0], "mu": 0.3},
        {"type": "FPC", "position": [0.0, 0.0, -15.0]},
        {"type": "SFCl", "position": [0.0, 20.0, 0.0], "mu": 0.3, "mu_s": 0.3},
    ], allow_singular=True)
    assert P.rho_upper_per_contact()[0] == pytest.approx(3.0)
    r0 = solve_problem1_sample(P, 1.0, 0.0)
    assert r0.force_closure is True
    r = solve_problem1_sample(P, 1.0, 6.0)
    assert r.force_closure is False and r.verify(P)["certificate"].ok
    # placements past the edges carry their own faces' normals
    faces = {tuple(np.round(n, 9)) for n in r.normals}
    assert len(faces) >= 3
    for rr, c in zip(r.placement, P.grasp.positions):
        assert np.linalg.norm(rr - c) <= 6.0 + 1e-9 and P.surfaces[0].closest(rr)[2] < 1e-9


def test_rho_s_wedge_mesh_with_sampler(wedge_on_mesh):
    from conegrasp.problem2 import solve_problem2
    res = solve_problem2(wedge_on_mesh, 1.0, eps_rho=1e-3, method="sample")
    assert res.rho_s == pytest.approx(RHO_S_WEDGE, abs=2e-3)


def test_smooth_pipe_mesh_witness_uses_phong_normals():
    from conegrasp.data.test_objects import pipe_mesh_problem
    P = pipe_mesh_problem(16, normals="smooth")
    r = solve_problem1_sample(P, 1.0, 3.0, rng=0)
    d = solve_problem1(P, 1.0, 3.0, method="decoupled", rng=0)
    assert r.force_closure is False and r.certified
    assert r.zeta_star >= d.zeta_star - 1e-6 * P.grasp.scale()
    surf = P.surfaces[0]
    for rr, nn in zip(r.placement, r.normals):
        pt, n, dist = surf.closest(rr)
        assert dist < 1e-9 and nn == pytest.approx(n, abs=1e-7)
    # Phong normals, not face normals (the worst case lies off the facet centres)
    assert not all(np.any(np.all(np.isclose(surf.inward, nn, atol=1e-9), axis=1))
                   for nn in r.normals)
