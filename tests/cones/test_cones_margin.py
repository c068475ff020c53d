"""conegrasp.cones.margin.margin_grad: values and analytic gradients vs finite differences."""

import numpy as np
import pytest

from conegrasp.cones.margin import margin_from_movement
from conegrasp.cones.models import ContactType, grasp_block
from conegrasp.cones.margin import margin_grad

ALL = list(ContactType)
H = 1e-6


def value(ctype, mu, mu_s, u, r, n):
    """ζ_i from the block formula d_i = G_iᵀu (independent of margin_grad)."""
    o, t = _frame(n)
    return margin_from_movement(ctype, grasp_block(ctype, r, n, o, t).T @ u, mu, mu_s)


def _frame(n):
    # any orthonormal (o, t) ⟂ n works: ζ_i depends only on ‖(d_o, d_t)‖;
    # n itself is *not* renormalised, matching margin_grad's treatment of n as free
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    m = n / np.linalg.norm(n)
    o = np.cross(a, m); o /= np.linalg.norm(o)
    return o, np.cross(m, o)


def fd(f, x, h=H):
    g = np.zeros_like(x)
    for k in range(x.size):
        e = np.zeros_like(x); e[k] = h
        g[k] = (f(x + e) - f(x - e)) / (2 * h)
    return g


def smooth_point(ctype, rng, mu, mu_s):
    """A random (u, r, n) away from the kinks (d_t = 0, SFCl switch)."""
    while True:
        u, r = rng.standard_normal(6), rng.standard_normal(3)
        n = rng.standard_normal(3); n /= np.linalg.norm(n)
        if ctype is ContactType.SFCL:
            eps, phi = u[:3], u[3:]
            delta = eps + np.cross(phi, r)
            dt = np.linalg.norm(delta - (n @ delta) * n)
            if abs(mu * dt - mu_s * abs(n @ phi)) < 0.05:
                continue
        return u, r, n


@pytest.mark.parametrize("ctype", ALL)
def test_value_matches_block_formula(ctype):
    rng = np.random.default_rng(1)
    mu, mu_s = 0.35, 0.25
    for _ in range(20):
        u, r, n = smooth_point(ctype, rng, mu, mu_s)
        z, *_ = margin_grad(ctype, mu, mu_s, u, r, n)
        assert z == pytest.approx(value(ctype, mu, mu_s, u, r, n), abs=1e-12)


@pytest.mark.parametrize("ctype", ALL)
@pytest.mark.parametrize("mus", [0.25, 1.5])   # SFCl: both branches of the max are hit
def test_gradients_match_finite_differences(ctype, mus):
    rng = np.random.default_rng(2)
    mu = 0.35
    n_check = 0
    for _ in range(15):
        u, r, n = smooth_point(ctype, rng, mu, mus)
        z, gu, gr, gn = margin_grad(ctype, mu, mus, u, r, n)
        f_u = lambda x: margin_grad(ctype, mu, mus, x, r, n)[0]   # noqa: E731
        f_r = lambda x: margin_grad(ctype, mu, mus, u, x, n)[0]   # noqa: E731
        f_n = lambda x: margin_grad(ctype, mu, mus, u, r, x)[0]   # noqa: E731
        assert np.allclose(gu, fd(f_u, u), atol=1e-6, rtol=1e-5)
        assert np.allclose(gr, fd(f_r, r), atol=1e-6, rtol=1e-5)
        # n is treated as a free 3-vector (the NLP keeps it on the surface)
        assert np.allclose(gn, fd(f_n, n), atol=1e-6, rtol=1e-5)
        n_check += 1
    assert n_check == 15


def test_sfcl_both_branches_occur():
    """The SFCl test above really visits both branches of max(μ d_t, μ_s |d_s|)."""
    rng = np.random.default_rng(2)
    seen = set()
    for mus in (0.25, 1.5):
        for _ in range(15):
            u, r, n = smooth_point(ContactType.SFCL, rng, 0.35, mus)
            eps, phi = u[:3], u[3:]
            delta = eps + np.cross(phi, r)
            dt = np.linalg.norm(delta - (n @ delta) * n)
            seen.add(0.35 * dt >= mus * abs(n @ phi))
    assert seen == {True, False}


@pytest.mark.parametrize("ctype", ALL)
def test_gradient_is_supergradient_at_kink(ctype):
    """At d_t = 0 the returned (sub)gradient in u is a supergradient of the concave ζ_i(u)."""
    rng = np.random.default_rng(3)
    r = np.array([0.0, 0.0, 0.0])
    n = np.array([0.0, 0.0, 1.0])
    u = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])   # pure normal push: d_t = 0, d_s = 0
    z, gu, _, _ = margin_grad(ctype, 0.4, 0.3, u, r, n)
    for _ in range(50):
        v = rng.standard_normal(6)
        zv = margin_grad(ctype, 0.4, 0.3, v, r, n)[0]
        assert zv <= z + gu @ (v - u) + 1e-12
