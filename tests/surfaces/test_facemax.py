"""The closed-form placement maximum on a flat piece (conegrasp.surfaces.facemax).

It replaces the placement SOCP wherever its KKT check passes, so it is checked
against that SOCP (the same maximum, or better where the SOCP's answer is a
hair outside the piece), against a dense grid of the piece, and on the
degenerate cases where the closed form must decline or take a special branch.
"""

import math

import numpy as np
import pytest

from conegrasp.cones.models import ContactType, tangent_frame
from conegrasp.surfaces import facemax
from conegrasp.cones.kernels import pure
from conegrasp.surfaces.facemax import face_max
from conegrasp.surfaces.plane import AffinePiece
from conegrasp.surfaces.plane import max_margin_affine as _max_margin_affine


def max_margin_affine(u, ctype, mu, mu_s, r0, E, n, rho, lin_A=None, lin_b=None, exact=True):
    """The placement maximum of a random piece (the test's cases are flat tuples)."""
    return _max_margin_affine(u, ctype, mu, mu_s, AffinePiece(r0, E, n, rho, lin_A, lin_b), exact)

TYPES = [ContactType.FPC, ContactType.PCWF, ContactType.SFCE]


def zeta_grid(u, ctype, mu, mu_s, r0, E, n, P):
    """ζ_i at in-plane points P (k, 2) from the dual cones (36)-(39), in plain numpy."""
    eps, phi = u[:3], u[3:]
    delta = eps + np.cross(phi, r0 + P @ E.T)
    o, t = tangent_frame(n)
    dn, dt, ds = delta @ n, np.hypot(delta @ o, delta @ t), float(n @ phi)
    if ctype is ContactType.FPC:
        return dn
    if ctype is ContactType.PCWF:
        return dn - mu * dt
    return dn - np.sqrt((mu * dt) ** 2 + (mu_s * ds) ** 2)


def triangle_half_planes(V):
    """Half-planes a·p ≤ b of a triangle's three edges (outward a)."""
    A, b = [], []
    for i in range(3):
        p, q, w = V[i], V[(i + 1) % 3], V[(i + 2) % 3]
        a = np.array([q[1] - p[1], p[0] - q[0]])
        if a @ (w - p) > 0:
            a = -a
        A.append(a)
        b.append(a @ p)
    return np.array(A), np.array(b)


def random_piece(rng):
    """A random plane, twist, contact and piece (disc, disc ∩ half-plane, disc ∩ triangle)."""
    n = rng.standard_normal(3)
    n /= np.linalg.norm(n)
    E = np.stack(tangent_frame(n), axis=1)
    r0 = rng.standard_normal(3) * rng.choice([0.01, 1.0, 10.0])
    u = rng.standard_normal(6)
    u /= np.linalg.norm(u)
    if rng.random() < 0.2:
        u[3:] *= 1e-3                       # nearly a pure translation
    ctype = TYPES[rng.integers(3)]
    mu, mu_s = rng.uniform(0.05, 1.5), rng.uniform(0.0, 0.05)
    rho = 10 ** rng.uniform(-3, 1)
    kind = rng.integers(3)
    lin_A = lin_b = None
    if kind == 1:
        a = rng.standard_normal(2)
        a /= np.linalg.norm(a)
        lin_A, lin_b = a[None], np.array([rho * rng.uniform(-0.9, 1.2)])
    elif kind == 2:                         # a triangle meeting the disc
        V = rng.standard_normal((3, 2)) * rho * rng.uniform(0.2, 3.0)
        c = V.mean(axis=0)
        if np.linalg.norm(c) > rho:
            V -= c - 0.5 * rho * c / np.linalg.norm(c)
        lin_A, lin_b = triangle_half_planes(V)
    return u, ctype, mu, mu_s, r0, E, n, rho, lin_A, lin_b


def feasible(p, rho, lin_A, lin_b, rel=1e-12):
    ok = np.linalg.norm(p) <= rho * (1 + rel)
    if lin_A is not None:
        ok &= bool(np.all(lin_A @ p - lin_b <= rel * rho * np.linalg.norm(lin_A, axis=1)))
    return ok


@pytest.mark.parametrize("seed", range(4))
def test_closed_form_matches_the_socp_and_is_used(seed):
    rng = np.random.default_rng(seed)
    before = dict(facemax.STATS)
    n_cases = 400
    for _ in range(n_cases):
        case = random_piece(rng)
        u, ctype, mu, mu_s, r0, E, n, rho, lin_A, lin_b = case
        p, z = max_margin_affine(*case)
        q, zq = max_margin_affine(*case, exact=False)
        scale = 1 + np.linalg.norm(r0) + rho
        assert feasible(p, rho, lin_A, lin_b)
        assert z == pytest.approx(float(zeta_grid(u, ctype, mu, mu_s, r0, E, n, p[None])[0]),
                                  abs=1e-12 * scale)
        # never below the SOCP (whose answer may sit up to ~1e-9 ρ outside the piece)
        assert z >= zq - 1e-8 * scale
    used = facemax.STATS["closed_form"] - before["closed_form"]
    assert used >= 0.95 * n_cases


@pytest.mark.parametrize("seed", range(3))
def test_closed_form_beats_a_dense_grid_of_the_piece(seed):
    rng = np.random.default_rng(100 + seed)
    rad = np.sqrt(np.linspace(0, 1, 150))
    ang = np.linspace(0, 2 * np.pi, 300, endpoint=False)
    unit_grid = np.stack([np.outer(rad, np.cos(ang)).ravel(), np.outer(rad, np.sin(ang)).ravel()], 1)
    for _ in range(60):
        case = random_piece(rng)
        u, ctype, mu, mu_s, r0, E, n, rho, lin_A, lin_b = case
        P = rho * unit_grid
        if lin_A is not None:
            P = P[np.all(P @ lin_A.T <= lin_b, axis=1)]
        if len(P) == 0:
            continue
        p, z = max_margin_affine(*case)
        brute = zeta_grid(u, ctype, mu, mu_s, r0, E, n, P)
        scale = 1 + np.linalg.norm(r0) + rho
        assert z >= brute.max() - 1e-9 * scale
        assert z <= brute.max() + 0.05 * rho * scale    # and the grid comes close to it


def _coeffs(u, ctype, mu, mu_s, r0, E, n):
    """The (a, g, W, c, σ) of f(p) = a + g·p − √(‖Wp + c‖² + σ²) for face_max."""
    o, t = tangent_frame(n)
    eps, phi = u[:3], u[3:]
    d0 = eps + np.cross(phi, r0)
    D = np.cross(phi, E.T).T
    W = mu * np.array([o @ D, t @ D])
    return (float(n @ d0), *(n @ D), tuple(W.ravel()), mu * float(o @ d0), mu * float(t @ d0),
            mu_s * float(n @ phi))


def test_pure_translation_is_linear_and_exact():
    n = np.array([0.0, 0.0, 1.0])
    E = np.stack(tangent_frame(n), axis=1)
    u = np.array([0.3, -0.4, 0.5, 0.0, 0.0, 0.0])
    # φ = 0: the movement is the same everywhere, ζ is constant over the disc
    a, g0, g1, W, c0, c1, s = _coeffs(u, ContactType.SFCE, 0.5, 0.1, np.zeros(3), E, n)
    ans = face_max(3, (a, g0, g1, *W, c0, c1, s), 2.0)
    assert ans is not None and ans[:2] == (0.0, 0.0)
    assert ans[2] == pytest.approx(0.5 - 0.5 * 0.5)
    # FPC: ζ = d_n is linear, the maximum is ρ ĝ on the circle
    u = np.array([0.1, 0.0, 0.2, 0.3, -0.2, 0.4])
    a, g0, g1, W, c0, c1, s = _coeffs(u, ContactType.FPC, 0.5, 0.0, np.zeros(3), E, n)
    x, y, z = face_max(0, (a, g0, g1, *W, c0, c1, s), 2.0)
    gn = math.hypot(g0, g1)
    assert (x, y) == pytest.approx((2.0 * g0 / gn, 2.0 * g1 / gn), abs=1e-12)
    assert z == pytest.approx(a + 2.0 * gn, abs=1e-12)


def test_point_contact_apex_inside_the_piece():
    # PCwF with the sliding-free point (the cone's apex, W p + c = 0) inside the disc and
    # a gradient the cone can absorb: the apex is the maximum, where h has its kink
    W, c0, c1 = (0.0, -2.0, 2.0, 0.0), 0.2, -0.4                 # apex at (0.2, 0.1)
    ans = face_max(1, (0.3, 0.5, -0.5, *W, c0, c1, 0.0), 1.0)
    assert ans is not None
    assert ans[:2] == pytest.approx((0.2, 0.1), abs=1e-15)
    assert ans[2] == pytest.approx(0.3 + 0.5 * 0.2 - 0.5 * 0.1, abs=1e-15)


def test_declines_what_it_cannot_certify():
    W = (0.0, -1.0, 1.0, 0.0)
    assert face_max(2, (0.0, 1.0, 0.0, *W, 0.1, 0.2, 0.3), 1.0) is None      # SFCl: the SOCP
    assert face_max(3, (0.0, 1.0, 0.0, *W, 0.1, 0.2, 0.3), 0.0) is None      # no piece
    # an empty piece: the half-plane p0 ≤ -2 misses the unit disc
    assert face_max(3, (0.0, 1.0, 0.0, *W, 0.1, 0.2, 0.3), 1.0, [(1.0, 0.0, -2.0)]) is None


def test_kkt_check_refuses_a_point_that_is_not_the_maximum():
    W, c0, c1, s = (0.0, -1.0, 1.0, 0.0), 0.1, 0.2, 0.3
    a, g = 0.0, (2.0, 0.5)
    kkt = pure(facemax._kkt_ok)

    def value(x, y):
        w0, w1 = W[0] * x + W[1] * y + c0, W[2] * x + W[3] * y + c1
        return a + g[0] * x + g[1] * y - math.sqrt(w0 * w0 + w1 * w1 + s * s)

    def kkt_ok(x, y):
        return kkt(x, y, 1.0, (), False, 1e-12, (a, *g, *W, c0, c1, s))

    x, y, z = face_max(3, (a, *g, *W, c0, c1, s), 1.0)
    assert kkt_ok(x, y)
    # a point of the circle a little off the maximiser, and the centre, are refused
    t = math.atan2(y, x) + 1e-3
    assert not kkt_ok(math.cos(t), math.sin(t))
    assert not kkt_ok(0.0, 0.0)
    assert value(math.cos(t), math.sin(t)) < z
