"""Independent qhull Ferrari–Canny bracket (conegrasp.cones.linearized) and the cross-check of
the conic oracle against it on fixed grasps of every contact type."""

import ast
import inspect
import math

import numpy as np
import pytest
from _randgrasps import TYPES, random_grasp
from scipy.spatial import ConvexHull

import conegrasp.cones.linearized as lin
from conegrasp.cones.models import Contact, ContactType, friction_cone_violation
from conegrasp.errors import InputError
from conegrasp.data.examples import wedge_problem
from conegrasp.grasp import Grasp
from conegrasp.cones.linearized import (ball_polytope, bicone_polytope, disc_polygon,
                                  ferrari_canny_bracket, section_polytope, signed_distance,
                                  wrench_points)
from conegrasp.oracle import Oracle

PAPER_ZETA_RHO0 = -6.1697e-2
PAPER_ZETA_RHO4 = 5.6618e-2
PAPER_R_RHO4 = np.array([[-25.0, 24.2974, 11.0622], [25.0, 28.5222, 23.1580],
                         [25.0, 50.7033, 18.9377], [-1.0, 0.0, 15.0003],
                         [-1.0, 25.0002, 0.0], [-4.0, 25.9808, 35.0],
                         [-4.0, 60.6219, 14.9999]])


def inside_hull(hull_pts, x, tol=1e-12):
    eq = ConvexHull(hull_pts).equations
    return np.all(x @ eq[:, :-1].T + eq[:, -1] <= tol, axis=-1)


def test_module_is_independent_of_the_conic_solvers():
    tree = ast.parse(inspect.getsource(lin))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module.split(".")[0])
    assert not names & {"cvxpy", "clarabel"}
    assert "oracle" not in names and "conic" not in names


# -- polytopes and their containment proofs, numerically ----------------------------

@pytest.mark.parametrize("N", [3, 4, 8, 16])
def test_disc_polygons(N):
    inner, outer = disc_polygon(N, False), disc_polygon(N, True)
    assert np.allclose(np.linalg.norm(inner, axis=1), 1)
    mid = 0.5 * (outer + np.roll(outer, -1, axis=0))
    assert np.allclose(np.linalg.norm(mid, axis=1), 1)          # edges tangent to the circle
    th = np.linspace(0, 2 * np.pi, 500)
    circle = np.column_stack([np.cos(th), np.sin(th)])
    assert inside_hull(outer, circle).all()


@pytest.mark.parametrize("N", [4, 8, 16])
def test_ball_polytopes(N):
    inner, outer = ball_polytope(N, False), ball_polytope(N, True)
    assert np.allclose(np.linalg.norm(inner, axis=1), 1)
    eq = ConvexHull(outer).equations
    assert np.min(-eq[:, -1]) == pytest.approx(1.0)             # inradius exactly 1
    rng = np.random.default_rng(N)
    s = rng.standard_normal((2000, 3)); s /= np.linalg.norm(s, axis=1, keepdims=True)
    assert inside_hull(outer, s).all()


@pytest.mark.parametrize("N", [4, 8, 16])
def test_bicone_polytopes(N):
    inner, outer = bicone_polytope(N, False), bicone_polytope(N, True)
    assert np.all(np.linalg.norm(inner[:, :2], axis=1) + np.abs(inner[:, 2]) <= 1 + 1e-12)
    rng = np.random.default_rng(N)
    th, c = rng.uniform(0, 2 * np.pi, 2000), rng.uniform(-1, 1, 2000)
    rad = 1 - np.abs(c)                                           # boundary of D
    pts = np.column_stack([rad * np.cos(th), rad * np.sin(th), c])
    assert inside_hull(outer, pts).all()


@pytest.mark.parametrize("ctype", [ContactType.PCWF, ContactType.SFCL, ContactType.SFCE])
def test_sections_bracket_the_exact_cone(ctype):
    mu, mu_s = 0.4, 0.25
    inner = section_polytope(ctype, mu, mu_s, 8, False)
    outer = section_polytope(ctype, mu, mu_s, 8, True)
    for v in inner:        # inscribed: vertices on the exact cone (16)-(19) at f_n = 1
        assert friction_cone_violation(ctype, np.r_[1.0, v], mu, mu_s) <= 1e-12
    # circumscribed: any unit-normal-force boundary force of the exact cone is inside
    rng = np.random.default_rng(1)
    th, s = rng.uniform(0, 2 * np.pi, 3000), rng.uniform(0, 1, 3000)
    if ctype is ContactType.PCWF:
        pts = mu * np.column_stack([np.cos(th), np.sin(th)])
    else:
        a, b = (s, 1 - s) if ctype is ContactType.SFCL else (np.sin(s * np.pi / 2), np.cos(s * np.pi / 2))
        sg = rng.choice([-1.0, 1.0], 3000)
        pts = np.column_stack([mu * a * np.cos(th), mu * a * np.sin(th), mu_s * b * sg])
    assert inside_hull(outer, pts, tol=1e-12).all()
    assert section_polytope(ContactType.FPC, mu, mu_s, 8, True).shape == (1, 0)


# -- signed distance -------------------------------------------------------------------

def test_signed_distance_known_sets():
    E = np.vstack([np.eye(6), -np.eye(6)])                       # cross-polytope
    s, k = signed_distance(E)
    assert k == 6 and s == pytest.approx(-1 / math.sqrt(6))
    cube = np.array(np.meshgrid(*[[1.0, 2.0]] * 6)).reshape(6, -1).T
    s, k = signed_distance(cube)                                 # nearest point (1, ..., 1)
    assert k == 6 and s == pytest.approx(math.sqrt(6))
    s, _ = signed_distance(cube - 1.5)
    assert s == pytest.approx(-0.5)
    s, k = signed_distance(np.array([[3.0, 4, 0, 0, 0, 0]]))
    assert k == 0 and s == pytest.approx(5.0)


def test_signed_distance_flat_sets():
    sq = np.array([[x, y, 0, 0, 0, 2.0] for x in (-1, 1) for y in (-1, 1)])
    s, k = signed_distance(sq)
    assert k == 2 and s == pytest.approx(2.0)                    # origin projects inside
    s, k = signed_distance(sq + [3, 0, 0, 0, 0, -2])             # in the plane, 2 away
    assert k == 2 and s == pytest.approx(2.0)
    s, k = signed_distance(sq[[0, 3]] + [0, 0, 0, 0, 0, -2])     # a segment through 0
    assert k == 1 and s == pytest.approx(0.0, abs=1e-15)
    with pytest.raises(InputError):
        signed_distance(np.zeros((0, 6)))


# -- the wedge -----------------------------------------------------------------------

def test_wedge_bracket_contains_paper_and_oracle(wedge_grasp):
    b = ferrari_canny_bracket(wedge_grasp, 1.0, 16)
    z = Oracle().test(wedge_grasp).zeta_star
    assert b.force_closure is True and b.force_closure_inscribed
    assert b.lower <= PAPER_ZETA_RHO0 <= b.upper
    assert b.lower <= z <= b.upper
    assert b.upper - b.lower < 2e-3
    assert b.quality_inscribed == -b.upper and b.rank_inscribed == 6


def test_wedge_rho4_placement_bracket(wedge_grasp):
    g = wedge_grasp.placed(PAPER_R_RHO4)
    b = ferrari_canny_bracket(g, 1.0, 16)
    z = Oracle().test(g).zeta_star
    assert b.force_closure is False and not b.force_closure_circumscribed
    assert b.contains(PAPER_ZETA_RHO4) and b.contains(z)


def test_bracket_narrows_with_edges(wedge_grasp):
    w4 = ferrari_canny_bracket(wedge_grasp, 1.0, 4)
    w16 = ferrari_canny_bracket(wedge_grasp, 1.0, 16)
    assert (w16.upper - w16.lower) < (w4.upper - w4.lower)
    assert w4.points_inscribed < w16.points_inscribed


def test_wrench_points_unit_normal_force(wedge_grasp):
    W = wrench_points(wedge_grasp, 1.0, 8)
    G = wedge_grasp.grasp_matrix()
    # the force part of every primitive wrench has unit normal component along some n_i
    N = wedge_grasp.normals
    assert np.all(np.min(np.abs(W[:, :3] @ N.T - 1.0), axis=1) < 1e-12)
    assert W.shape[1] == 6 and G.shape[0] == 6


# -- degenerate grasps ---------------------------------------------------------------

def test_antipodal_pcwf_degenerate():
    g = Grasp((Contact("PCwF", [1, 0, 0], [-1, 0, 0], 0.5),
               Contact("PCwF", [-1, 0, 0], [1, 0, 0], 0.5)))
    b = ferrari_canny_bracket(g, 1.0, 8)
    r = Oracle().test(g)
    assert b.force_closure is False and b.rank_inscribed == 5 and b.rank_circumscribed == 5
    assert b.lower == pytest.approx(0.0, abs=1e-12) and b.upper == pytest.approx(0.0, abs=1e-12)
    assert b.contains(r.zeta_star, 1e-12)


def test_planar_and_single_contact_degenerate():
    # four FPC pushing along z at coplanar points: wrenches span only (f_z, τ_x, τ_y)
    g = Grasp(tuple(Contact("FPC", [x, y, 0], [0, 0, 1]) for x in (-1, 1) for y in (-1, 1)))
    b = ferrari_canny_bracket(g, 1.0, 8)
    r = Oracle().test(g)
    assert b.rank_inscribed < 6 and b.force_closure is False and r.force_closure is False
    assert b.contains(r.zeta_star, 1e-9)
    one = Grasp((Contact("FPC", [0, 0, 1], [0, 0, 1]),))
    b = ferrari_canny_bracket(one, 1.0, 8)
    assert b.rank_inscribed == 0 and b.lower == pytest.approx(1.0)   # |[n; r×n]| = 1
    assert Oracle().test(one).zeta_star == pytest.approx(1.0, abs=1e-7)


def test_bad_input():
    g = wedge_problem().grasp
    for bad in (2, 0, 3.5, "8", True):
        with pytest.raises(InputError) as e:
            ferrari_canny_bracket(g, 1.0, bad)
        assert e.value.field == "edges"
    with pytest.raises(InputError) as e:
        ferrari_canny_bracket(g, 0.5)
    assert e.value.field == "kappa"


# -- the cross-check of issue #2 -------------------------------------------------------

def _check_against_bracket(g, kappa, edges):
    b = ferrari_canny_bracket(g, kappa, edges)
    r = Oracle().test(g, kappa)
    tol = 1e-7 * g.scale()
    assert r.force_closure is not None and r.verify().ok
    if b.force_closure is True:
        assert r.force_closure is True
    if b.force_closure is False:
        assert r.force_closure is False
    # ζ* (exact when not force-closure; a local ascent value ≤ the true ζ* otherwise)
    assert b.lower - tol <= r.zeta_star <= b.upper + tol, (r.zeta_star, b)
    # the oracle's certified bracket is consistent with the linearized one
    assert r.zeta_lower <= b.upper + tol and r.zeta_upper >= b.lower - tol
    return b, r


@pytest.mark.parametrize("ctype", TYPES)
def test_cross_check_single_type(ctype):
    """Grasps whose contacts are all of one type (random, seeded)."""
    verdicts = []
    for seed in range(8):
        m = {"FPC": 7, "PCwF": 3, "SFCl": 3, "SFCe": 2}[ctype] + seed % 3
        g = random_grasp(100 * seed + len(ctype), types=[ctype] * m)
        for kappa in (1.0, 2.0):
            b, r = _check_against_bracket(g, kappa, 8)
            verdicts.append(r.force_closure)
    assert len(verdicts) == 16


def test_cross_check_mixed_types():
    verdicts = set()
    for seed in range(25):
        g = random_grasp(seed)
        kappa = (1.0, 1.5, math.inf)[seed % 3]
        b, r = _check_against_bracket(g, kappa, 8)
        verdicts.add(r.force_closure)
    assert verdicts == {True, False}


def test_cross_check_wedge_variants(wedge_grasp):
    """The wedge under several κ and with rank-deficient subsets of its contacts."""
    for kappa in (1.0, 2.0, 10.0, math.inf):
        _check_against_bracket(wedge_grasp, kappa, 8)
    for keep, expect in (([0, 1, 2], None), ([3, 4, 5, 6], False), ([0, 3], False)):
        sub = Grasp(tuple(wedge_grasp.contacts[i] for i in keep))
        b, r = _check_against_bracket(sub, 1.0, 8)
        if expect is not None:        # fewer than 7 unilateral FPC / two non-opposed contacts
            assert r.force_closure is expect


def test_frictionless_cube_is_exact():
    """With FPC only there is nothing to linearize: both hulls coincide with K and the
    bracket collapses onto the exact ζ*, which the oracle's ascent must reach."""
    cs = []
    for ax in range(3):
        for sg in (1.0, -1.0):
            for off in (-0.5, 0.5):
                p = np.zeros(3); p[ax] = sg
                q = p.copy(); q[(ax + 1) % 3] = off; q[(ax + 2) % 3] = 0.6 * sg * off
                cs.append(Contact("FPC", q, -p))
    g = Grasp(tuple(cs))
    b = ferrari_canny_bracket(g, 1.0, 8)
    r = Oracle().test(g)
    assert b.force_closure is True and r.force_closure is True
    assert b.lower == pytest.approx(b.upper, abs=1e-12)
    assert r.zeta_star == pytest.approx(b.upper, abs=1e-9)


@pytest.mark.slow
def test_cross_check_many_grasps_16_edges():
    """The issue's 16-edge cones on many more random grasps (slow: pytest -m slow)."""
    decided = 0
    for seed in range(1000, 1060):
        g = random_grasp(seed)
        b, r = _check_against_bracket(g, (1.0, 2.0)[seed % 2], 16)
        decided += b.force_closure is not None
    assert decided >= 55
