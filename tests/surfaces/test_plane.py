"""Planar surfaces (conegrasp.surfaces.plane): face outlines, discs, the exact inner maximum."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from _randgrasps import random_rotation

from conegrasp.cones.models import ContactType, tangent_frame
from conegrasp.errors import InputError, RegionError
from conegrasp.surfaces.plane import AffinePiece, DiscRegion, Plane, check_polygon, max_margin_affine

POINT = np.array([1.0, 2.0, 3.0])
NORMAL = np.array([0.0, 0.0, 1.0])
# a 10 × 6 rectangle in z = 3 around POINT, 2 from its nearest edge (x = -1)
RECT = [[-1.0, -1.0, 3.0], [9.0, -1.0, 3.0], [9.0, 5.0, 3.0], [-1.0, 5.0, 3.0]]


# -- check_polygon --------------------------------------------------------------------------------

def test_polygon_accepted_in_either_orientation():
    P = check_polygon(RECT, POINT, NORMAL)
    assert P.shape == (4, 3) and np.array_equal(P, np.array(RECT))
    assert np.array_equal(check_polygon(RECT[::-1], POINT, NORMAL), np.array(RECT[::-1]))
    # a point on an edge counts as inside
    check_polygon(RECT, np.array([-1.0, 2.0, 3.0]), NORMAL)


@pytest.mark.parametrize("polygon, field, words", [
    ("abc", "f.polygon", "list of [x, y, z] vertices"),
    ({"a": 1}, "f.polygon", "list of [x, y, z] vertices"),
    (3.0, "f.polygon", "list of [x, y, z] vertices"),
    (RECT[:2], "f.polygon", "at least 3 vertices, got 2"),
    ([[0, 0, 3], [1, 0], [0, 1, 3]], "f.polygon[1]", "3 components"),
    ([[0, 0, 3], [1, "x", 3], [0, 1, 3]], "f.polygon[1]", "list of 3 numbers"),
    ([[0, 0, 3], [1, 0, math.nan], [0, 1, 3]], "f.polygon[1]", "finite"),
    ([[1, 2, 3]] * 3, "f.polygon", "coincide"),
    ([[-1, -1, 3], [9, -1, 3], [9, 5, 3.5], [-1, 5, 3]], "f.polygon[2]", "off the contact's plane"),
    ([[-1, -1, 3], [1, 2, 3], [3, 5, 3]], "f.polygon", "zero area"),
    ([[5, 5, 3], [9, 5, 3], [9, 9, 3]], "f.polygon", "does not contain the contact position"),
])
def test_polygon_errors_name_the_field(polygon, field, words):
    with pytest.raises(InputError) as e:
        check_polygon(polygon, POINT, NORMAL, where="f")
    assert e.value.field == field and words in e.value.reason
    assert "\n" not in str(e.value)


# -- Plane ---------------------------------------------------------------------------------------

def test_plane_closest_and_regular_bound():
    pl = Plane(POINT, 2 * NORMAL, RECT)
    assert np.allclose(pl.normal, NORMAL)                     # normalised
    q, n, dist = pl.closest([4.0, 0.5, -1.0])
    assert np.allclose(q, [4.0, 0.5, 3.0]) and np.allclose(n, NORMAL) and dist == pytest.approx(4.0)
    assert pl.rho_upper(POINT) == pytest.approx(2.0)           # nearest edge x = -1
    assert pl.rho_upper(np.array([8.0, 4.5, 3.0])) == pytest.approx(0.5)
    assert math.isinf(Plane(POINT, NORMAL).rho_upper(POINT))   # no outline: unbounded
    assert pl.to_spec() == {"type": "plane", "polygon": RECT}
    assert Plane(POINT, NORMAL).to_spec() == {"type": "plane"}


def test_plane_region_errors():
    pl = Plane(POINT, NORMAL, RECT)
    rg = pl.region(POINT, 2.0, "contacts[0]")
    assert isinstance(rg, DiscRegion) and rg.rho == 2.0
    with pytest.raises(RegionError) as e:
        pl.region(POINT, 2.5, "contacts[0]")
    assert e.value.field == "contacts[0].rho" and e.value.rho_upper == pytest.approx(2.0)
    with pytest.raises(RegionError):  # past a face edge the contact would be off the object
        pl.region(POINT, 2.5, "contacts[0]", allow_singular=True)
    with pytest.raises(InputError) as e:
        pl.region(POINT + [0, 0, 0.5], 1.0, "contacts[1]")
    assert e.value.field == "contacts[1].position" and "away from its plane" in e.value.reason
    with pytest.raises(InputError) as e:
        pl.region(np.array([20.0, 2.0, 3.0]), 1.0, "contacts[2]")
    assert e.value.field == "contacts[2].position" and "outside its face polygon" in e.value.reason
    # an unbounded plane takes any radius
    assert Plane(POINT, NORMAL).region(POINT, 1e5).rho == 1e5


@pytest.mark.parametrize("bad, field", [(dict(point=[1, 2]), "s.point"),
                                        (dict(normal=[0, 0, 0]), "s.normal"),
                                        (dict(polygon=RECT[:2]), "s.polygon")])
def test_plane_input_errors(bad, field):
    kw = dict(point=POINT, normal=NORMAL, polygon=None) | bad
    with pytest.raises(InputError) as e:
        Plane(kw["point"], kw["normal"], kw["polygon"], where="s")
    assert e.value.field == field


def test_plane_rigid_motion():
    R, p = random_rotation(3), np.array([5.0, -2.0, 1.0])
    pl = Plane(POINT, NORMAL, RECT).transformed(R, p)
    assert np.allclose(pl.point, R @ POINT + p) and np.allclose(pl.normal, R @ NORMAL)
    assert np.allclose(pl.polygon, np.array(RECT) @ R.T + p)
    assert pl.rho_upper(pl.point) == pytest.approx(2.0)


# -- DiscRegion ----------------------------------------------------------------------------------

def test_disc_geometry():
    rg = Plane(POINT, [1.0, 1.0, 1.0]).region(POINT, 2.5)
    n = np.ones(3) / math.sqrt(3)
    assert rg.dim == 2 and np.allclose(rg.center, POINT) and np.allclose(rg.center_normal, n)
    assert np.allclose(rg.E.T @ rg.E, np.eye(2)) and np.allclose(rg.E.T @ n, 0)
    p = np.array([0.3, -1.2])
    r, nn, dr, dn = rg.evaluate(p)
    assert np.allclose(r, POINT + rg.E @ p) and np.allclose(nn, n)
    assert np.allclose(dr, rg.E) and np.allclose(dn, 0)
    assert np.array_equal(rg.initial(), np.zeros(2)) and np.allclose(rg.evaluate(rg.initial())[0], POINT)
    gap, grad = rg.ball_gap(p)
    assert gap == pytest.approx(2.5 ** 2 - p @ p) and np.allclose(grad, -2 * p)
    assert rg.contains(POINT + 2.5 * rg.E[:, 0]) and not rg.contains(POINT + 2.6 * rg.E[:, 1])
    S = rg.sample(11, np.random.default_rng(0))
    assert S.shape == (11, 2)
    norms = np.linalg.norm(S, axis=1)
    assert np.all(norms <= 2.5 + 1e-12)
    assert np.sum(np.isclose(norms, 2.5)) >= 6                   # half of them on the rim
    assert np.array_equal(S, rg.sample(11, np.random.default_rng(0)))  # seeded


def test_disc_of_radius_zero_stays_put():
    rg = Plane(POINT, NORMAL).region(POINT, 0.0)
    p, z = rg.best_placement(np.array([1.0, 0, 0.5, 0, 0.2, 0]), ContactType.PCWF, 0.5, 0.0)
    assert np.array_equal(p, np.zeros(2))
    assert z == pytest.approx(rg.margin(np.array([1.0, 0, 0.5, 0, 0.2, 0]), ContactType.PCWF, 0.5, 0.0,
                                        np.zeros(2)))


# -- max_margin_affine against a brute-force maximum over the disc ------------------------------------

def zeta_on_disc(u, ctype, mu, mu_s, r0, E, n, P):
    """ζ_i(u, r0 + E p) for many p (k, 2), from the paper's dual cones (36)-(39)."""
    eps, phi = u[:3], u[3:]
    R = r0 + P @ E.T                                   # (k, 3) contact points
    delta = eps + np.cross(phi, R)                     # velocity of each point
    o, t = tangent_frame(n)
    dn, dt = delta @ n, np.hypot(delta @ o, delta @ t)
    ds = float(n @ phi)
    if ctype is ContactType.FPC:
        return dn
    if ctype is ContactType.PCWF:
        return dn - mu * dt
    if ctype is ContactType.SFCE:
        return dn - np.sqrt((mu * dt) ** 2 + (mu_s * ds) ** 2)
    return dn - np.maximum(mu * dt, mu_s * abs(ds))


def disc_grid(rho, n_r=120, n_a=240):
    rad = rho * np.sqrt(np.linspace(0, 1, n_r))
    ang = np.linspace(0, 2 * np.pi, n_a, endpoint=False)
    return np.stack([np.outer(rad, np.cos(ang)).ravel(), np.outer(rad, np.sin(ang)).ravel()], axis=1)


def _check_max_margin(seed, ctype, rho, cut):
    rng = np.random.default_rng(seed)
    n = rng.standard_normal(3)
    n /= np.linalg.norm(n)
    r0 = 5 * rng.standard_normal(3)
    E = np.stack(tangent_frame(n), axis=1)
    u = rng.standard_normal(6)
    u /= np.linalg.norm(u)
    mu, mu_s = rng.uniform(0.05, 1.0), rng.uniform(0.05, 3.0)
    lin_A = lin_b = None
    P = disc_grid(rho)
    if cut:  # a half-plane through the disc (a mesh triangle's edge)
        a = rng.standard_normal(2)
        a /= np.linalg.norm(a)
        lin_A, lin_b = a[None, :], np.array([rho * rng.uniform(-0.5, 0.9)])
        P = P[P @ a <= lin_b[0]]
    p, z = max_margin_affine(u, ctype, mu, mu_s, AffinePiece(r0, E, n, rho, lin_A, lin_b))
    brute = zeta_on_disc(u, ctype, mu, mu_s, r0, E, n, P)
    scale = 1 + np.linalg.norm(r0) + rho
    # feasible, the value it reports is ζ at p, and no sampled point does better
    assert np.linalg.norm(p) <= rho * (1 + 1e-12)
    if cut:
        assert float(lin_A[0] @ p) <= lin_b[0] + 1e-7 * scale
    assert z == pytest.approx(float(zeta_on_disc(u, ctype, mu, mu_s, r0, E, n, p[None, :])[0]),
                              abs=1e-12 * scale)
    assert z >= brute.max() - 1e-7 * scale
    # and the grid comes close to it (ζ is Lipschitz in p: the grid spacing bounds the gap)
    assert z <= brute.max() + 0.1 * rho * scale


TYPES = st.sampled_from(list(ContactType))


@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2 ** 31 - 1), TYPES, st.floats(0.01, 20.0), st.booleans())
def test_max_margin_affine_beats_every_sampled_point(seed, ctype, rho, cut):
    _check_max_margin(seed, ctype, rho, cut)


@pytest.mark.slow
@settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2 ** 31 - 1), TYPES, st.floats(1e-3, 100.0), st.booleans())
def test_max_margin_affine_beats_every_sampled_point_many(seed, ctype, rho, cut):
    _check_max_margin(seed, ctype, rho, cut)


def test_disc_best_placement_is_the_exact_maximum():
    rg = Plane(POINT, [0.2, -0.3, 1.0]).region(POINT, 3.0)
    u = np.array([0.3, -0.2, 0.8, 0.1, 0.4, -0.2])
    u /= np.linalg.norm(u)
    for ctype in ContactType:
        p, z = rg.best_placement(u, ctype, 0.4, 1.5)
        grid = disc_grid(3.0)
        brute = max(rg.margin(u, ctype, 0.4, 1.5, q) for q in grid[::37])
        assert z >= brute - 1e-9 and z == pytest.approx(rg.margin(u, ctype, 0.4, 1.5, p), abs=1e-12)
