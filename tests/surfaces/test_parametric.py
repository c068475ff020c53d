"""Parametric surfaces: formulas, Jacobians, regions (eq. (11)), ρ^U, grasp-file parsing."""

import math

import numpy as np
import pytest

from conegrasp.cones.models import ContactType
from conegrasp.errors import InputError, RegionError
from conegrasp.data.examples import PIPE_PARAMS, pipe_surfaces
from conegrasp.surfaces import SURFACE_TYPES, parse_surface
from conegrasp.surfaces.parametric import Cylinder, ParametricSurface, PatchRegion, Sphere, Torus


def _shapes():
    s1, s2, s3 = pipe_surfaces()
    return {
        "S1": (s1, np.array([1.3, 12.0])),
        "S2": (s2, np.array([2.5, 2.0])),
        "S3": (s3, np.array([-1.0, -20.0])),
        "sphere": (Sphere((1.0, 2.0, 3.0), 5.0, axis=(0, 1, 1)), np.array([1.0, 0.7])),
        "sphere_in": (Sphere((0, 0, 0), 5.0, side="inside"), np.array([2.0, -0.4])),
        "bore": (Cylinder((0, 0, 0), (0, 0, 1), 3.0, side="inside"), np.array([0.3, 1.0])),
        "torus_in": (Torus((0, 0, 0), (0, 0, 1), 6.0, 2.0, side="inside"), np.array([0.2, 1.0])),
    }


def _general_cylinder(second: bool):
    """S1 of the pipe as a general patch from callables."""
    r = lambda u, v: np.array([10 * math.cos(u), v, 10 * math.sin(u) + 40])
    ru = lambda u, v: np.array([-10 * math.sin(u), 0.0, 10 * math.cos(u)])
    rv = lambda u, v: np.array([0.0, 1.0, 0.0])
    sec = None
    if second:
        sec = (lambda u, v: np.array([-10 * math.cos(u), 0.0, -10 * math.sin(u)]),
               lambda u, v: np.zeros(3), lambda u, v: np.zeros(3))
    return ParametricSurface(r, ru, rv, ((0, 2 * math.pi), (0, 40)), orientation=1,
                             periodic=(True, False), second=sec)


@pytest.mark.parametrize("name", list(_shapes()))
def test_jacobians_match_finite_differences(name):
    s, p = _shapes()[name]
    r, n, dr, dn = s.frame(p)
    h = 1e-6
    for k in range(2):
        e = np.zeros(2); e[k] = h
        rp, np_, _, _ = s.frame(p + e)
        rm, nm, _, _ = s.frame(p - e)
        assert np.allclose((rp - rm) / (2 * h), dr[:, k], atol=1e-6)
        assert np.allclose((np_ - nm) / (2 * h), dn[:, k], atol=1e-6)
    assert abs(np.linalg.norm(n) - 1) < 1e-12
    N = s.orientation * np.cross(dr[:, 0], dr[:, 1])
    assert np.allclose(N / np.linalg.norm(N), n, atol=1e-12)
    assert np.allclose(s.points(p[None, :])[0], r)
    assert np.allclose(s.normals(p[None, :])[0], n)


@pytest.mark.parametrize("name", list(_shapes()))
def test_closest_point_round_trip(name):
    s, p = _shapes()[name]
    r, n, _, _ = s.frame(p)
    pt, n2, d = s.closest(r)
    assert d < 1e-9 and np.allclose(pt, r, atol=1e-9) and np.allclose(n2, n, atol=1e-9)
    # a point off the surface along the normal: the closest point is r, distance 0.2
    pt, _, d = s.closest(r - 0.2 * n)
    assert abs(d - 0.2) < 1e-9 and np.allclose(pt, r, atol=1e-8)


def test_inward_normals_point_into_the_material():
    s, p = _shapes()["sphere"]
    r, n, _, _ = s.frame(p)
    assert (s.center - r) @ n > 0          # solid ball: normal towards the centre
    s, p = _shapes()["sphere_in"]
    r, n, _, _ = s.frame(p)
    assert (s.center - r) @ n < 0          # spherical cavity: away from the centre
    for surf, p0 in zip(pipe_surfaces(), PIPE_PARAMS):
        r, n, _, _ = surf.frame(np.array(p0))
        # the pipe is solid of tube radius 10: stepping 10 along n reaches the centre line
        assert surf.closest(r + 10 * n)[2] == pytest.approx(10.0, abs=1e-9)


@pytest.mark.parametrize("second", [True, False])
def test_general_patch_agrees_with_analytic_cylinder(second):
    g = _general_cylinder(second)
    s1 = pipe_surfaces()[0]
    p = np.array([1.2, 17.0])
    for a, b in zip(g.frame(p), s1.frame(p)):
        assert np.allclose(a, b, atol=1e-8)
    pt, _, d = g.closest(np.array([3.0, 5.0, 52.0]))
    pt2, _, d2 = s1.closest(np.array([3.0, 5.0, 52.0]))
    assert np.allclose(pt, pt2, atol=1e-7) and abs(d - d2) < 1e-7
    c = s1.points(np.array([[math.pi / 2, 30.0]]))[0]
    assert g.rho_upper(c) == pytest.approx(10.0, abs=1e-6)
    rg = g.region(c, 2.0)
    P = rg.sample(50, np.random.default_rng(0))
    assert np.all(np.linalg.norm(g.points(P) - c, axis=1) <= 2.0 + 1e-9)


def test_paper_parametrisations_of_the_pipe():
    """S1-S3 as printed in Example 2, and the paper's r* at the paper's parameters."""
    s1, s2, s3 = pipe_surfaces()
    rng = np.random.default_rng(3)
    for _ in range(5):
        a, b = rng.uniform(0, 2 * math.pi), rng.uniform(0, 40)
        assert np.allclose(s1.points(np.array([[a, b]]))[0],
                           [10 * math.cos(a), b, 10 * math.sin(a) + 40])
        b2 = rng.uniform(math.pi / 2, math.pi)
        assert np.allclose(s2.points(np.array([[a, b2]]))[0],
                           [10 * math.sin(a), (10 * math.cos(a) + 40) * math.cos(b2),
                            (10 * math.cos(a) + 40) * math.sin(b2)])
        b3 = rng.uniform(-50, 0)
        assert np.allclose(s3.points(np.array([[a, b3]]))[0],
                           [10 * math.cos(a), 10 * math.sin(a) - 40, b3])
    # the paper's worst placement at rho = 3 (parameters and points, 4 decimals)
    for s, p, r in [(s1, (1.8675, 30.5122), (-2.9235, 30.5122, 49.5631)),
                    (s2, (2.8405, 2.3573), (2.9659, -21.5549, 21.5078)),
                    (s3, (-1.8656, -40.6085), (-2.9058, -49.5685, -40.6085))]:
        assert np.allclose(s.points(np.array([p]))[0], r, atol=2e-3)


def test_rho_upper_and_region_error():
    s1, s2, s3 = pipe_surfaces()
    centres = [s.points(np.array([p]))[0] for s, p in zip((s1, s2, s3), PIPE_PARAMS)]
    assert s1.rho_upper(centres[0]) == pytest.approx(10.0)
    assert s3.rho_upper(centres[2]) == pytest.approx(10.0)
    # S2: the ball first reaches the end circle phi2 = pi/2 at the inner point (0, 0, 30)
    assert s2.rho_upper(centres[1]) == pytest.approx(math.hypot(21.2132034, 30 - 21.2132034),
                                                     abs=1e-6)
    with pytest.raises(RegionError) as e:
        s1.region(centres[0], 10.5, where="contacts[0]")
    assert e.value.field == "contacts[0].rho" and e.value.rho_upper == pytest.approx(10.0)
    s1.region(centres[0], 10.5, allow_singular=True)
    # sphere: the poles are singular
    sp = Sphere((0, 0, 0), 2.0)
    c = sp.points(np.array([[0.3, 1.0]]))[0]
    assert sp.rho_upper(c) == pytest.approx(2 * 2.0 * math.sin(0.15))
    with pytest.raises(RegionError):
        sp.region(c, 0.7)
    with pytest.raises(InputError) as e:
        s1.region(centres[0] + [0, 0, 1.0], 1.0, where="contacts[0]")
    assert e.value.field == "contacts[0].position"


@pytest.mark.parametrize("name", ["S1", "S2", "S3", "sphere", "torus_in"])
@pytest.mark.parametrize("rho", [0.4, 2.5])
def test_region_sampling_and_box(name, rho):
    s, p = _shapes()[name]
    rg = s.region(s.points(p[None, :])[0], rho)
    assert isinstance(rg, PatchRegion) and rg.dim == 2
    P = rg.sample(60, np.random.default_rng(1))
    d = np.linalg.norm(s.points(P) - rg.center, axis=1)
    assert np.all(d <= rho * (1 + 1e-9))
    assert np.allclose(d[30:], rho, rtol=1e-6)        # half of them on the boundary
    lo = np.array([b[0] for b in rg.bounds()]); hi = np.array([b[1] for b in rg.bounds()])
    assert np.all(P >= lo - 1e-12) and np.all(P <= hi + 1e-12)
    # the parameter box encloses every patch point of the ball (dense grid around p0)
    g = np.linspace(-1.5, 1.5, 301)
    span = hi - lo
    p = rg.p0
    U, V = np.meshgrid(p[0] + g * span[0] * 1.5, p[1] + g * span[1] * 1.5, indexing="ij")
    Q = np.stack([U.ravel(), V.ravel()], axis=1)
    for k in range(2):  # stay in the patch's domain; express periodic parameters around p0
        if s.periodic[k]:
            Q[:, k] = p[k] + (Q[:, k] - p[k] + math.pi) % (2 * math.pi) - math.pi
        else:
            Q = Q[(Q[:, k] >= s.domain[k][0]) & (Q[:, k] <= s.domain[k][1])]
    inside = np.linalg.norm(s.points(Q) - rg.center, axis=1) <= rho
    assert inside.sum() > 100
    assert np.all(Q[inside] >= lo - 1e-9) and np.all(Q[inside] <= hi + 1e-9)
    gap, grad = rg.ball_gap(P[0])
    assert gap == pytest.approx(rho ** 2 - d[0] ** 2)


@pytest.mark.parametrize("ctype", [ContactType.PCWF, ContactType.FPC, ContactType.SFCE])
def test_best_placement_beats_dense_sampling(ctype):
    rng = np.random.default_rng(5)
    for surf, p0 in zip(pipe_surfaces(), PIPE_PARAMS):
        rg = surf.region(surf.points(np.array([p0]))[0], 3.0)
        dense = rg.sample(3000, np.random.default_rng(9))
        for _ in range(8):
            u = rng.standard_normal(6); u /= np.linalg.norm(u)
            p, z = rg.best_placement(u, ctype, 0.4, 0.5)
            assert rg.ball_gap(p)[0] >= -1e-9
            assert z == pytest.approx(rg.margin(u, ctype, 0.4, 0.5, p))
            z_dense = rg._margins_many(u, ctype, 0.4, 0.5, dense).max()
            assert z >= z_dense - 1e-9


def test_grasp_file_parsing():
    assert {"cylinder", "torus", "sphere", "plane"} <= set(SURFACE_TYPES)
    spec = {"type": "cylinder", "center": [0, 0, 40], "axis": [0, 1, 0], "radius": 10,
            "x_dir": [1, 0, 0], "y_dir": [0, 0, 1], "length_range": [0, 40]}
    s = parse_surface(spec, "contacts[0].surface", [0, 30, 50], [0, 0, -1])
    assert isinstance(s, Cylinder) and s.side == "outside"
    assert s.rho_upper(np.array([0, 30, 50.0])) == pytest.approx(10)
    # the side is inferred from the contact's normal (a bore)
    s = parse_surface(spec, "contacts[0].surface", [0, 30, 50], [0, 0, 1])
    assert s.side == "inside"
    with pytest.raises(InputError) as e:
        parse_surface(dict(spec, side="outside"), "contacts[0].surface", [0, 30, 50], [0, 0, 1])
    assert e.value.field == "contacts[0].surface.normal"
    with pytest.raises(InputError) as e:
        parse_surface(dict(spec, radius=-1), "contacts[0].surface", [0, 30, 50], [0, 0, -1])
    assert e.value.field == "contacts[0].surface.radius"
    with pytest.raises(InputError) as e:
        parse_surface({"type": "torus", "center": [0, 0, 0], "axis": [1, 0, 0],
                       "major_radius": 40}, "contacts[1].surface", None, None)
    assert e.value.field == "contacts[1].surface.minor_radius"
    with pytest.raises(InputError) as e:
        parse_surface(dict(spec, colour="red"), "contacts[0].surface", None, None)
    assert e.value.field == "contacts[0].surface.colour"
    t = parse_surface({"type": "torus", "center": [0, 0, 0], "axis": [1, 0, 0],
                       "major_radius": 40, "minor_radius": 10, "x_dir": [0, 1, 0],
                       "y_dir": [0, 0, 1], "sweep_range": [math.pi / 2, math.pi]},
                      "contacts[1].surface", [0, -21.2132034, 21.2132034], [0, -1, 1])
    assert isinstance(t, Torus) and t.to_spec()["sweep_range"] == [math.pi / 2, math.pi]
    sp = parse_surface({"type": "sphere", "center": [0, 0, 0], "radius": 2}, "s", [2, 0, 0],
                       [-1, 0, 0])
    assert isinstance(sp, Sphere)
    # to_spec round trip
    s2 = parse_surface(s.to_spec(), "s", None, None)
    assert np.allclose(s2.frame(np.array([0.3, 4.0]))[0], s.frame(np.array([0.3, 4.0]))[0])


def test_general_patch_finds_singular_points():
    """A sphere from callables: the grid scan finds the poles, so ρ^U is the chord to a pole."""
    R = 2.0
    r = lambda t, p: R * np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])
    rt = lambda t, p: R * np.array([math.cos(t) * math.cos(p), math.cos(t) * math.sin(p), -math.sin(t)])
    rp = lambda t, p: R * np.array([-math.sin(t) * math.sin(p), math.sin(t) * math.cos(p), 0.0])
    g = ParametricSurface(r, rt, rp, ((0.0, math.pi), (0.0, 2 * math.pi)), orientation=-1,
                          periodic=(False, True))
    S = g.singular_points()
    assert len(S) and np.allclose(np.abs(S[:, 2]), R)
    c = r(0.3, 1.0)
    # the domain edges theta = 0, pi are the poles themselves
    assert g.rho_upper(c) == pytest.approx(2 * R * math.sin(0.15), rel=1e-6)
    assert np.allclose(g.frame(np.array([0.3, 1.0]))[1], -c / R)    # inward normal of a ball
    with pytest.raises(RegionError):
        g.region(c, 0.7)


def test_singular_point_scan_on_analytic_shapes():
    s1, s2, _ = pipe_surfaces()
    assert len(s1.singular_points()) == 0 and len(s2.singular_points()) == 0
    S = Sphere((0, 0, 0), 1.0).singular_points()
    assert len(S) and np.allclose(np.abs(S[:, 2]), 1.0)
