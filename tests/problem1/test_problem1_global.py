"""Tests of conegrasp.problem1.global_: certified ζ* bounds (SCIP) and the certified ρ^S bracket."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from conegrasp.problem1.global_ import decide_sign, solve_problem1_global, verify_witness
from conegrasp.problem2 import solve_problem2_global
from conegrasp.problem1.scip_model import build_global_model
from conegrasp.cones.margin import contact_margins
from conegrasp.cones.models import Contact, tangent_frame
from conegrasp.errors import InputError
from conegrasp.grasp import Grasp
from conegrasp.uncertain import UncertainGrasp

pytest.importorskip("pyscipopt")

# the paper's Table 1 (Example 1), as expectations
WEDGE_ZETA = {2.0: -1.1853e-2, 3.0: 1.8513e-2}
WEDGE_RHO_S = 2.5


def _fix(gm, u=None, ps=()):
    """Fix the model's twist (and region parameters), solve, return the optimal t."""
    m = gm.model
    for x, v in zip(gm.u if u is not None else [], u if u is not None else []):
        m.fixVar(x, float(v))
    for p, pv in zip(gm.p, ps):
        for x, v in zip(p, pv):
            m.fixVar(x, float(v))
    m.setParam("limits/time", 60.0)
    m.optimize()
    assert m.getStatus() == "optimal"
    return float(m.getObjVal())


def _random_point(regions, rho, seed):
    """A unit twist and parameters of a placement in discs of radius ρ."""
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(6)
    ps = []
    for _ in regions:
        v = rng.standard_normal(2)
        ps.append(v * rng.uniform(0.0, rho) / np.linalg.norm(v))
    return u / np.linalg.norm(u), ps


def _margins_at(problem, kappa, regions, u, ps):
    R = np.array([rg.evaluate(p)[0] for rg, p in zip(regions, ps)])
    N = np.array([rg.evaluate(p)[1] for rg, p in zip(regions, ps)])
    mu, mu_s = problem.grasp.friction(kappa)
    return contact_margins(u, R, N, problem.grasp.codes, mu, mu_s)


def test_model_is_inspectable(wedge):
    gm = build_global_model(wedge, 1.0, 2.0)
    names = {v.name for v in gm.model.getVars()}
    assert {f"u{j}" for j in range(6)} <= names and "t" in names
    # every contact of the wedge slides in its face: two parameters each
    assert [len(p) for p in gm.p] == [2] * 7
    cons = {c.name for c in gm.model.getConss()}
    assert {"unit_le", "unit_ge", "cone0", "cone1", "cone2", "zeta3"} <= cons
    assert gm.bound > 0


@pytest.mark.parametrize("kappa, seed", [(1.0, 0), (1.0, 1), (3.0, 2), (math.inf, 3)])
def test_model_zeta_at_a_fixed_point_is_the_cone_law(wedge, kappa, seed):
    """With u and every p_i fixed, the model's optimal t is min_i ζ_i(u, r(p)) (cones.margin)."""
    gm = build_global_model(wedge, kappa, 2.0)
    u, ps = _random_point(gm.regions, 2.0, seed)
    z = _margins_at(wedge, kappa, gm.regions, u, ps)
    assert abs(float(z.min())) > 1e-3          # a point that tells the ζ_i apart from 0
    assert _fix(gm, u, ps) == pytest.approx(float(z.min()), abs=1e-7)
    # the balanced frame with the world normalisation has the same t at the same point
    gb = build_global_model(wedge, kappa, 2.0, balanced=True, world_norm=True)
    assert _fix(gb, gb.twist_map() @ u, [p / gb.length for p in ps]) == pytest.approx(
        float(z.min()), abs=1e-7)


def test_balanced_frame_maps_back(wedge):
    gm = build_global_model(wedge, 1.0, 2.0, balanced=True)
    rng = np.random.default_rng(1)
    u = rng.standard_normal(6)
    ut = gm.twist_map() @ u
    back, _ = gm.to_world(ut, [])
    assert np.allclose(back, u)


@pytest.mark.parametrize("rho", [2.0, 3.0])
def test_wedge_problem1_bounds_contain_paper(wedge, rho):
    res = solve_problem1_global(wedge, 1.0, rho, time_limit=60)
    assert res.method == "global"
    assert res.zeta_lower <= res.zeta_upper
    z = WEDGE_ZETA[rho]
    assert res.zeta_lower <= z + 5e-7 and z - 5e-7 <= res.zeta_upper
    assert res.zeta_upper - res.zeta_lower < 1e-4
    assert res.certified
    if rho == 2.0:
        assert res.force_closure is True and res.zeta_upper < 0
    else:
        assert res.force_closure is False
        assert res.oracle.verify().ok
        chk = res.verify(wedge)
        assert chk["placements_in_regions"]
    # the lower bound is attained at the reported twist and placement
    g = wedge.grasp.placed(res.placement, res.normals)
    assert g.margin(res.twist) == pytest.approx(res.zeta_lower, abs=1e-12)
    assert np.linalg.norm(res.twist) == pytest.approx(1.0)


def test_wedge_rho_s_bracket(wedge):
    res = solve_problem2_global(wedge, 1.0, eps_rho=1e-3, time_limit=60)
    assert res.status == "bracketed"
    assert res.rho_s_lower <= WEDGE_RHO_S <= res.rho_s_upper_certified + 1e-9
    assert res.width <= 1e-3
    assert res.witness is not None and res.witness.force_closure is False and res.witness.certified
    assert res.witness.displacement() <= res.rho_s_upper_certified + 1e-12
    for row in res.iterations:
        assert {"loop", "rho1", "rho2", "rho", "decision", "zeta_lower", "zeta_upper",
                "time"} <= set(row)


def test_sign_decisions_agree_with_bounds(wedge):
    assert decide_sign(wedge, 1.0, 2.4).decision == "force-closure"
    d = decide_sign(wedge, 1.0, 2.6)
    assert d.decision == "witness" and d.zeta_lower >= 0


def test_witness_is_projected_into_regions(wedge):
    rho = 3.0
    ps = [np.array([10.0, 0.0])] * 7  # far outside the discs
    w = verify_witness(wedge, 1.0, rho, np.ones(6), ps, polish=False)
    assert all(np.linalg.norm(p) <= rho + 1e-12 for p in w.params)
    g = wedge.grasp.placed(w.placement, w.normals)
    assert g.margin(w.twist) == pytest.approx(w.zeta, abs=1e-12)


# ---------------------------------------------------------------------------
# fixed contacts: an independent bracket from qhull on polygonal cones
# ---------------------------------------------------------------------------

def _qhull_bracket(grasp: Grasp, k: int = 48):
    """[−d_out, −d_in]: ζ* from inscribed / circumscribed k-gon cones (PCwF/FPC only)."""
    def dist(scale):
        pts = []
        for c in grasp.contacts:
            n, r = c.normal, c.position
            if c.mu == 0:
                f_list = [n]
            else:
                o, t = tangent_frame(n)
                th = 2 * np.pi * np.arange(k) / k
                f_list = [n + scale * c.mu * (np.cos(a) * o + np.sin(a) * t) for a in th]
            pts += [np.concatenate([f, np.cross(r, f)]) for f in f_list]
        hull = ConvexHull(np.array(pts))
        off = -hull.equations[:, -1]  # unit normals: a·x + b ≤ 0 inside, distance of 0 is −b
        return float(np.min(off))
    d_in, d_out = dist(1.0), dist(1.0 / math.cos(math.pi / k))
    return -d_out, -d_in


def _random_fc_grasp(seed):
    rng = np.random.default_rng(seed)
    while True:
        m = int(rng.integers(4, 7))
        contacts = []
        for i in range(m):
            r = rng.normal(size=3)
            r *= 2.0 / np.linalg.norm(r)
            n = -r / np.linalg.norm(r) + 0.3 * rng.normal(size=3)
            typ = "FPC" if rng.random() < 0.3 else "PCwF"
            contacts.append(Contact(typ, r, n, mu=float(rng.uniform(0.2, 0.8)), name=f"C{i}"))
        g = Grasp(tuple(contacts))
        lo, hi = _qhull_bracket(g, k=8)
        if hi < -1e-3:  # force-closure with some margin
            return g


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fixed_contacts_contain_qhull_bracket(seed):
    g = _random_fc_grasp(seed)
    prob = UncertainGrasp(g, (None,) * g.m)
    res = solve_problem1_global(prob, 1.0, 0.0, time_limit=30, gap=1e-6, abs_gap=1e-9)
    q_lo, q_hi = _qhull_bracket(g)
    # both brackets hold ζ*: the verified value is below the circumscribed-hull
    # value, the proven bound above the inscribed-hull value
    assert res.zeta_lower <= q_hi + 1e-9
    assert res.zeta_upper >= q_lo - 1e-9
    assert res.zeta_lower >= q_lo - 1e-6  # and SCIP's witness is essentially optimal
    assert res.force_closure is True and res.certified


def test_unsupported_region_raises():
    from conegrasp.surfaces.parametric import Sphere
    sph = Sphere(center=(0.0, 0.0, 0.0), radius=10.0)
    r, n, _, _ = sph.frame(np.array([math.pi / 2, 0.0]))
    c = Contact("PCwF", r, n, mu=0.5, name="C1")
    prob = UncertainGrasp(Grasp((c,)), (sph,))
    with pytest.raises(InputError) as exc:
        build_global_model(prob, 1.0, 1.0)
    assert exc.value.field == "method"


# the paper's Example 2 (L-pipe: cylinder and torus patches), as expectations
PIPE_ZETA = {0.0: -1.4525e-1, 3.0: 1.4032e-1}


@pytest.mark.parametrize("rho", [0.0, 3.0])
def test_pipe_problem1_bounds_contain_paper(rho):
    from conegrasp.data.examples import pipe_problem
    pipe = pipe_problem()
    res = solve_problem1_global(pipe, 1.0, rho, time_limit=60)
    z = PIPE_ZETA[rho]
    assert res.zeta_lower <= z + 5e-6 and z - 5e-6 <= res.zeta_upper
    assert res.zeta_upper - res.zeta_lower < 1e-3
    assert res.certified and res.force_closure is (rho == 0.0)
    assert res.verify(pipe)["placements_in_regions"]


def test_pipe_model_has_circle_variables():
    from conegrasp.data.examples import pipe_problem
    gm = build_global_model(pipe_problem(), 1.0, 1.0)
    names = {v.name for v in gm.model.getVars()}
    assert {"cyl0_c", "cyl0_s", "tor1_tube_c", "tor1_sweep_s", "tor1_w1", "cyl2_len"} <= names


def test_pipe_model_with_fixed_twist_is_the_decoupled_maximum():
    """With u fixed, the curved model's optimum is min_i max over R_i of ζ_i (the
    maximisation decouples per contact); its placement gives that value by cones.margin."""
    from conegrasp.data.examples import pipe_problem
    pipe = pipe_problem()
    gm = build_global_model(pipe, 1.0, 1.0)
    u, _ = _random_point(gm.regions, 1.0, 0)
    t = _fix(gm, u)
    m = gm.model
    sol = m.getBestSol()
    uw, ps = gm.to_world(np.array([m.getSolVal(sol, x) for x in gm.u]),
                         [np.array([m.getSolVal(sol, x) for x in p]) for p in gm.p])
    assert np.allclose(uw, u)
    regions = pipe.regions(1.0)
    z = _margins_at(pipe, 1.0, regions, u, ps)
    assert float(z.min()) == pytest.approx(t, abs=1e-6 * (1 + abs(t)))
    # no sampled placement of any contact does better than the model's maximum
    mu, mu_s = pipe.grasp.friction(1.0)
    best = []
    for i, (c, rg) in enumerate(zip(pipe.grasp.contacts, regions)):
        samples = rg.sample(2000, np.random.default_rng(i))
        best.append(max(rg.margin(u, c.type, mu[i], mu_s[i], p) for p in samples))
    assert t >= min(best) - 1e-6 * (1 + abs(t))
    assert t <= min(best) + 1e-3 * (1 + abs(t))        # and dense samples come close


def test_bad_eps_rho(wedge):
    with pytest.raises(InputError) as exc:
        solve_problem2_global(wedge, 1.0, eps_rho=0.0)
    assert exc.value.field == "eps_rho"


@pytest.mark.slow
def test_direct_rho_s_model_brackets_paper(wedge):
    from conegrasp.problem1.scip_run import run_scip
    gm = build_global_model(wedge, 1.0, 0.0, rho_variable=True, rho_max=4.0)
    out = run_scip(gm, time_limit=60, gap=0.0, abs_gap=1e-2)
    assert out.dual_bound <= WEDGE_RHO_S + 1e-6
    assert out.primal is not None and out.primal[2] >= WEDGE_RHO_S - 1e-2


@pytest.mark.slow
def test_pipe_rho_s_bracket():
    from conegrasp.data.examples import pipe_problem
    res = solve_problem2_global(pipe_problem(), 1.0, eps_rho=1e-3, time_limit=300)
    assert res.status == "bracketed" and res.width <= 1e-3
    # the paper prints 1.8880: its value lies in [1.88795, 1.88805], which the proven
    # bracket must meet (its upper end is a verified witness radius: ρ^S is at most that)
    assert res.rho_s_lower <= 1.88805 and 1.88795 <= res.rho_s_upper_certified


@pytest.mark.parametrize("kappa", [2.0, math.inf])
def test_local_search_never_beats_the_certified_bound(wedge, kappa):
    from conegrasp.problem1 import solve_problem1
    g = solve_problem1_global(wedge, kappa, 1.0, time_limit=60)
    loc = solve_problem1(wedge, kappa, 1.0, method="decoupled", rng=0)
    assert loc.zeta_star <= g.zeta_upper + 1e-12
    assert g.zeta_lower <= g.zeta_upper
    assert g.zeta_lower >= loc.zeta_star - 1e-6  # the witness is as good as the local optimum
