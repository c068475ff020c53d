"""Example 2 (L-shaped pipe): Algorithms 1-3 on curved regions against the paper's numbers.

The paper's values come from conegrasp/data/paper.py (Section 6, Table 2).
"""

import io
import json
import math
from contextlib import redirect_stdout

import numpy as np
import pytest

from conegrasp.cones.models import ContactType
from conegrasp.data.examples import example, pipe_problem
from conegrasp.io import problem_from_dict
from conegrasp.problem1 import solve_problem1
from conegrasp.data.paper import PIPE, TABLE2, WEDGE

TOL_ZETA = 2e-5


@pytest.fixture(scope="module")
def pipe():
    return pipe_problem()


@pytest.fixture(scope="module")
def at3(pipe):
    return solve_problem1(pipe, 1.0, 3.0, method="decoupled", rng=0)


def _mirror(R, u):
    M = np.diag([-1.0, 1.0, 1.0])
    return R @ M, np.concatenate([M @ u[:3], -(M @ u[3:])])


def _assert_evidence(problem, res):
    """A not-force-closure answer: oracle-certified at r*, r* on the surfaces within rho."""
    assert res.force_closure is False and res.certified
    v = res.verify(problem)
    assert v["placements_in_regions"] and v["certificate"].ok
    for c, s, r in zip(problem.grasp.contacts, problem.surfaces, res.placement):
        assert np.linalg.norm(r - c.position) <= res.rho + 1e-7
        assert s.closest(r)[2] < 1e-9


def test_pipe_example_data(pipe):
    assert example("pipe").name == "pipe"
    assert [c.type for c in pipe.grasp.contacts] == [ContactType.PCWF] * 3
    assert np.allclose(pipe.grasp.friction(1.0)[0], PIPE["mu0"])
    assert np.allclose(pipe.grasp.positions, PIPE["r0"]["value"], atol=5e-5)
    assert pipe.default_rho_upper() == 3.0
    assert pipe.rho_upper_regular() == pytest.approx(10.0)
    # normals point into the tube (towards its centre line, 10 away)
    for c, s in zip(pipe.grasp.contacts, pipe.surfaces):
        assert s.closest(c.position + 10 * c.normal)[2] == pytest.approx(10.0)


def test_zeta_rho0(pipe):
    res = solve_problem1(pipe, 1.0, 0.0, method="decoupled")
    assert res.zeta_star == pytest.approx(PIPE["zeta_rho0"]["value"], abs=TOL_ZETA)
    assert res.force_closure is True


def test_zeta_rho3_placement_and_twist(pipe, at3):
    assert at3.zeta_star == pytest.approx(PIPE["zeta_rho3"]["value"], abs=TOL_ZETA)
    _assert_evidence(pipe, at3)
    R, u = np.asarray(at3.placement), np.asarray(at3.twist)
    if np.sign(R[0, 0]) != np.sign(PIPE["r_star_rho3"]["value"][0][0]):
        R, u = _mirror(R, u)          # the pipe is symmetric in x = 0
    assert np.allclose(R, PIPE["r_star_rho3"]["value"], atol=1e-2)
    assert np.allclose(u, PIPE["u_star_rho3"]["value"], atol=5e-4)
    assert np.linalg.norm(u) == pytest.approx(1.0)


def test_table2_radii(pipe, at3):
    rows = {r[3]: r[4] * 1e-1 for r in TABLE2}
    for rho in (1.5, 2.25, 1.875):
        res = solve_problem1(pipe, 1.0, rho, method="decoupled", n_starts=3, warm=[at3.twist])
        assert res.zeta_star == pytest.approx(rows[rho], abs=TOL_ZETA)
        if res.zeta_star > 0:
            _assert_evidence(pipe, res)
        else:
            assert res.force_closure is True


def test_nlp_method_finds_the_same_maximum(pipe, at3):
    res = solve_problem1(pipe, 1.0, 3.0, method="nlp", n_starts=6, rng=3)
    assert res.zeta_star == pytest.approx(at3.zeta_star, abs=1e-7)
    _assert_evidence(pipe, res)


def test_no_sampled_placement_beats_zeta_star(pipe, at3):
    """Random placements in the regions: the fixed-contact ζ* never exceeds our ζ*(ρ = 3)."""
    from conegrasp.oracle import Oracle

    rng = np.random.default_rng(11)
    regions = pipe.regions(3.0)
    oracle = Oracle(value=True)
    best = -math.inf
    for _ in range(25):
        R, N = [], []
        for rg in regions:
            r, n, _, _ = rg.evaluate(rg.sample(2, rng)[rng.integers(2)])
            R.append(r); N.append(n)
        best = max(best, oracle.test(pipe.grasp.placed(np.array(R), np.array(N)), 1.0).zeta_lower)
    assert best <= at3.zeta_star + 1e-9


def test_zeta_monotone_in_rho(pipe, at3):
    vals = [solve_problem1(pipe, 1.0, rho, n_starts=2, warm=[at3.twist]).zeta_star
            for rho in (0.0, 0.75, 1.5)]
    assert vals[0] < vals[1] < vals[2] < at3.zeta_star


def test_algorithm2_coarse(pipe):
    from conegrasp.problem2 import solve_problem2

    r = solve_problem2(pipe, 1.0, eps_rho=0.1, method="decoupled", n_starts=3)
    assert r.rho1 <= PIPE["rho_s"]["value"] <= r.rho2 + 1e-4
    assert r.rho2 - r.rho1 <= 0.1
    # the first loops follow Table 2
    for it, row in zip(r.iterations, TABLE2):
        assert it["rho"] == pytest.approx(row[3], abs=1e-4)
        assert it["zeta_star"] == pytest.approx(row[4] * 1e-1, abs=TOL_ZETA)
    _assert_evidence(pipe, r.witness)


def test_critical_kappa(pipe):
    from conegrasp.problem2 import critical_kappa, solve_problem2

    kc = critical_kappa(pipe)
    assert 11.2 < kc < 11.4          # the paper's "increases to 13" is a coarse sampling
    assert solve_problem1(pipe, kc * 0.99, 0.0).zeta_star < 0
    above = solve_problem1(pipe, kc * 1.01, 0.0)
    assert above.zeta_star > 0 and above.force_closure is False
    assert solve_problem2(pipe, 13.0).rho_s == 0.0
    assert solve_problem2(pipe, math.inf).rho_s == 0.0   # not form-closure


def test_pipe_from_grasp_file(at3):
    data = {"name": "pipe-file", "rho_upper": 3.0, "contacts": [
        {"type": "PCwF", "position": [0, 30, 50], "mu": 0.4,
         "surface": {"type": "cylinder", "center": [0, 0, 40], "axis": [0, 1, 0], "radius": 10,
                     "x_dir": [1, 0, 0], "y_dir": [0, 0, 1], "length_range": [0, 40]}},
        {"type": "PCwF", "position": [0, -21.2132034356, 21.2132034356], "mu": 0.4,
         "normal": [0, -1, 1],
         "surface": {"type": "torus", "center": [0, 0, 0], "axis": [1, 0, 0], "major_radius": 40,
                     "minor_radius": 10, "x_dir": [0, 1, 0], "y_dir": [0, 0, 1],
                     "sweep_range": [math.pi / 2, math.pi]}},
        {"type": "PCwF", "position": [0, -50, -40], "mu": 0.4,
         "surface": {"type": "cylinder", "center": [0, -40, 0], "axis": [0, 0, 1], "radius": 10,
                     "length_range": [-50, 0]}},
    ]}
    prob = problem_from_dict(data)
    assert prob.default_rho_upper() == 3.0
    res = solve_problem1(prob, 1.0, 3.0, n_starts=2, warm=[at3.twist])
    assert res.zeta_star == pytest.approx(PIPE["zeta_rho3"]["value"], abs=TOL_ZETA)
    _assert_evidence(prob, res)


def test_cli_check_pipe_json():
    from conegrasp.cli import main

    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = main(["check", "pipe", "--rho", "3", "--json"])
    assert rc == 0
    d = json.loads(buf.getvalue())
    assert d["force_closure"] is False
    assert d["zeta_star"] == pytest.approx(PIPE["zeta_rho3"]["value"], abs=TOL_ZETA)
    R, u = np.array(d["contacts"]), np.array(d["twist"])
    if np.sign(R[0, 0]) != np.sign(PIPE["r_star_rho3"]["value"][0][0]):
        R, u = _mirror(R, u)
    assert np.allclose(R, PIPE["r_star_rho3"]["value"], atol=1e-2)
    assert np.allclose(u, PIPE["u_star_rho3"]["value"], atol=5e-4)


def test_wedge_still_holds():
    w = example("wedge")
    z0 = solve_problem1(w, 1.0, 0.0, n_starts=3).zeta_star
    assert z0 == pytest.approx(WEDGE["zeta_rho0"]["value"], abs=2e-6)
    r4 = solve_problem1(w, 1.0, 4.0, n_starts=3)
    assert r4.zeta_star == pytest.approx(WEDGE["zeta_rho4"]["value"], abs=2e-6)
    assert np.allclose(r4.twist, WEDGE["u_star_rho4"]["value"], atol=1e-4)


@pytest.mark.slow
def test_cli_tolerance_pipe_full():
    """Algorithm 2 with the paper's settings (ρ^U = 3, ε_ρ = 1e-4): Table 2 and ρ^S = 1.8880."""
    from conegrasp.cli import main

    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = main(["tolerance", "pipe", "--json"])
    assert rc == 0
    d = json.loads(buf.getvalue())
    assert d["rho_s"] == pytest.approx(PIPE["rho_s"]["value"], abs=3e-4)
    its = d["iterations"]
    assert len(its) == len(TABLE2)
    for it, row in zip(its, TABLE2):
        assert it["rho"] == pytest.approx(row[3], abs=1e-4)
        assert it["zeta_star"] == pytest.approx(row[4] * 1e-1, abs=2.5e-5)


@pytest.mark.slow
def test_curve_pipe_falls_to_zero():
    from conegrasp.cli import main

    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = main(["curve", "pipe", "--kappa", "1", "4", "8", "11", "12", "13", "--json",
                   "--root", "secant"])
    assert rc == 0
    d = json.loads(buf.getvalue())
    rs = d["rho_s"]
    assert all(a >= b - 2e-4 for a, b in zip(rs, rs[1:]))
    assert rs[0] == pytest.approx(PIPE["rho_s"]["value"], abs=3e-4)
    assert rs[-1] == 0.0 and rs[-2] == 0.0 and rs[3] > 0


def _moved_pipe(R, t):
    """The pipe after the rigid motion x -> R x + t (surfaces and contacts)."""
    from conegrasp.data.examples import pipe_surfaces
    from conegrasp.uncertain import UncertainGrasp
    from conegrasp.surfaces.parametric import Cylinder, Torus

    base = pipe_problem()
    surfs = []
    for s in pipe_surfaces():
        kw = dict(center=R @ s.center + t, axis=R @ s.axis, x_dir=R @ s.x_dir, y_dir=R @ s.y_dir,
                  side=s.side)
        if isinstance(s, Torus):
            surfs.append(Torus(major_radius=s.major_radius, minor_radius=s.minor_radius,
                               sweep_range=s.sweep_range, **kw))
        else:
            surfs.append(Cylinder(radius=s.radius, length_range=s.length_range, **kw))
    return UncertainGrasp(base.grasp.transformed(R, t), tuple(surfs), rho_upper_hint=3.0)


def test_rigid_motion_keeps_zeta_and_verdict(at3):
    """A rotation keeps ζ* (u rotates with the scene); a translation keeps the verdict."""
    from scipy.spatial.transform import Rotation

    for seed in (1, 2):
        R = Rotation.random(random_state=seed).as_matrix()
        moved = _moved_pipe(R, np.zeros(3))
        res = solve_problem1(moved, 1.0, 3.0, rng=seed)
        assert res.zeta_star == pytest.approx(at3.zeta_star, abs=1e-7)
        _assert_evidence(moved, res)
    moved = _moved_pipe(np.eye(3), np.array([5.0, -3.0, 2.0]))
    r0 = solve_problem1(moved, 1.0, 0.0)
    assert r0.force_closure is True and r0.zeta_star < 0
    assert solve_problem1(moved, 1.0, 3.0).force_closure is False
