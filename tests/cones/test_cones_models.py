"""Contact models: cones (16)-(19), dual cones (36)-(39), margins ζ_i, input checks."""

import math

import numpy as np
import pytest

from conegrasp.cones.margin import dual_cone_violation, margin_from_movement, margins
from conegrasp.cones.models import (TYPE_CODES, Contact, ContactType, friction_cone_violation,
                                    grasp_block, tangent_frame)
from conegrasp.errors import InputError

ALL = list(ContactType)


def sample_unit_normal_forces(ctype, mu, mu_s, k, rng):
    """k forces of the cone section f_n = 1, dense near the boundary: (k, q)."""
    if ctype is ContactType.FPC:
        return np.ones((k, 1))
    th = rng.uniform(0, 2 * np.pi, k)
    if ctype is ContactType.PCWF:
        rad = mu * np.sqrt(rng.uniform(0, 1, k)) ** 0.1
        return np.column_stack([np.ones(k), rad * np.cos(th), rad * np.sin(th)])
    # s in [0,1] share of the tangential budget; boundary of (18)/(19)
    s = rng.uniform(0, 1, k)
    sg = rng.choice([-1.0, 1.0], k)
    if ctype is ContactType.SFCL:
        a, b = s, 1 - s
    else:
        a, b = np.sin(s * np.pi / 2), np.cos(s * np.pi / 2)
    return np.column_stack([np.ones(k), mu * a * np.cos(th), mu * a * np.sin(th), mu_s * b * sg])


def test_q_and_flags():
    assert [t.q for t in ALL] == [1, 3, 4, 4]
    assert [t.has_friction for t in ALL] == [False, True, True, True]
    assert [t.is_soft for t in ALL] == [False, False, True, True]
    assert ContactType.parse("pcwf") is ContactType.PCWF
    assert ContactType.parse(" SFCE ") is ContactType.SFCE


@pytest.mark.parametrize("n", [[0, 0, 1], [1, 0, 0], [0.95, 0.1, 0.3], [-1, 2, 3]])
def test_tangent_frame_right_handed(n):
    n = np.asarray(n, float) / np.linalg.norm(n)
    o, t = tangent_frame(n)
    assert np.allclose(np.cross(o, t), n, atol=1e-14)
    assert abs(o @ n) < 1e-14 and abs(t @ n) < 1e-14
    assert math.isclose(np.linalg.norm(o), 1) and math.isclose(np.linalg.norm(t), 1)


@pytest.mark.parametrize("ctype", ALL)
def test_grasp_block_columns(ctype):
    """Eqs. (3)-(5): columns [n; r×n], [o; r×o], [t; r×t] and [0; n] for SFC."""
    r = np.array([1.0, -2.0, 0.5])
    n = np.array([0.0, 0.6, 0.8])
    o, t = tangent_frame(n)
    B = grasp_block(ctype, r, n, o, t)
    assert B.shape == (6, ctype.q)
    assert np.allclose(B[:, 0], np.r_[n, np.cross(r, n)])
    if ctype.has_friction:
        assert np.allclose(B[:, 1], np.r_[o, np.cross(r, o)])
        assert np.allclose(B[:, 2], np.r_[t, np.cross(r, t)])
    if ctype.is_soft:
        assert np.allclose(B[:, 3], np.r_[0, 0, 0, n])


@pytest.mark.parametrize("ctype", ALL)
def test_margin_is_min_over_cone_section(ctype):
    """ζ_i(d) = min over unit-normal-force cone forces of fᵀd (never below, attained)."""
    rng = np.random.default_rng(3)
    mu, mu_s = 0.4, 0.3
    F = sample_unit_normal_forces(ctype, mu, mu_s, 4000, rng)
    assert max(friction_cone_violation(ctype, f, mu, mu_s) for f in F[:200]) < 1e-12
    for _ in range(20):
        d = rng.standard_normal(ctype.q)
        z = margin_from_movement(ctype, d, mu, mu_s)
        vals = F @ d
        assert vals.min() >= z - 1e-12            # ζ_i is a lower bound ...
        assert vals.min() <= z + 0.02 * np.linalg.norm(d)  # ... and (nearly) attained


@pytest.mark.parametrize("ctype", ALL)
def test_margin_sign_is_dual_cone_membership(ctype):
    """ζ_i ≥ 0 ⇔ d_i in the dual cone (36)-(39), written out explicitly."""
    rng = np.random.default_rng(4)
    mu, mu_s = 0.5, 0.2
    for _ in range(300):
        d = rng.standard_normal(ctype.q)
        dt = math.hypot(*d[1:3]) if ctype.has_friction else 0.0
        if ctype is ContactType.FPC:
            member = d[0] >= 0
        elif ctype is ContactType.PCWF:
            member = mu * dt <= d[0]
        elif ctype is ContactType.SFCL:
            member = mu * dt <= d[0] and mu_s * abs(d[3]) <= d[0]
        else:
            member = math.sqrt(mu ** 2 * dt ** 2 + mu_s ** 2 * d[3] ** 2) <= d[0]
        z = margin_from_movement(ctype, d, mu, mu_s)
        assert (z >= 0) == member
        assert dual_cone_violation(ctype, d, mu, mu_s) == pytest.approx(max(0.0, -z))


@pytest.mark.parametrize("ctype", [ContactType.PCWF, ContactType.SFCL, ContactType.SFCE])
def test_friction_cone_violation(ctype):
    """Cones (16)-(19): boundary forces have zero violation, pushed-out ones positive."""
    mu, mu_s = 0.3, 0.1
    rng = np.random.default_rng(5)
    F = sample_unit_normal_forces(ctype, mu, mu_s, 50, rng)
    for f in F:
        assert friction_cone_violation(ctype, 2.5 * f, mu, mu_s) <= 1e-12
        ft = math.hypot(f[1], f[2])
        if ctype is ContactType.PCWF:
            need = ft / mu
        elif ctype is ContactType.SFCL:
            need = ft / mu + abs(f[3]) / mu_s
        else:
            need = math.hypot(ft / mu, f[3] / mu_s)
        g = f.copy(); g[0] = 0.5
        assert friction_cone_violation(ctype, g, mu, mu_s) == pytest.approx(max(0.0, need - 0.5))
    assert friction_cone_violation(ctype, np.r_[-1.0, np.zeros(ctype.q - 1)], mu, mu_s) == 1.0


def test_vectorised_margins_match_scalar():
    rng = np.random.default_rng(6)
    m = 40
    types = [ALL[i % 4] for i in range(m)]
    P = rng.standard_normal((m, 3))
    N = rng.standard_normal((m, 3)); N /= np.linalg.norm(N, axis=1, keepdims=True)
    mu, mu_s = rng.uniform(0, 1, m), rng.uniform(0, 1, m)
    codes = np.array([TYPE_CODES[t] for t in types])
    for _ in range(10):
        u = rng.standard_normal(6)
        z = margins(u, P, N, codes, mu, mu_s)
        for i, t in enumerate(types):
            d = grasp_block(t, P[i], N[i]).T @ u      # d_i = G_iᵀ u, eq. (14)
            assert z[i] == pytest.approx(margin_from_movement(t, d, mu[i], mu_s[i]), abs=1e-12)


def test_margin_positively_homogeneous_and_concave():
    rng = np.random.default_rng(7)
    for t in ALL:
        for _ in range(50):
            a, b = rng.standard_normal(t.q), rng.standard_normal(t.q)
            za, zb = (margin_from_movement(t, x, 0.3, 0.2) for x in (a, b))
            assert margin_from_movement(t, 2.5 * a, 0.3, 0.2) == pytest.approx(2.5 * za)
            assert margin_from_movement(t, 0.5 * (a + b), 0.3, 0.2) >= 0.5 * (za + zb) - 1e-12


# -- input validation ---------------------------------------------------------

def field_of(excinfo):
    return excinfo.value.field


def test_unknown_type_names_field():
    with pytest.raises(InputError) as e:
        Contact("PCWX", [0, 0, 0], [0, 0, 1], 0.2, where="contacts[2]")
    assert field_of(e) == "contacts[2].type"
    with pytest.raises(InputError):
        ContactType.parse(3)


@pytest.mark.parametrize("normal", [[0, 0, 0], [1e-12, 0, 0], [0, 0], [1, 2, 3, 4],
                                    [np.nan, 0, 1], [np.inf, 0, 0], "up"])
def test_bad_normal_names_field(normal):
    with pytest.raises(InputError) as e:
        Contact("PCwF", [0, 0, 0], normal, 0.2, where="contacts[1]")
    assert field_of(e) == "contacts[1].normal"
    assert str(e.value).startswith("contacts[1].normal: ")


@pytest.mark.parametrize("pos", [[0, 0], [np.nan, 0, 0], None])
def test_bad_position_names_field(pos):
    with pytest.raises(InputError) as e:
        Contact("FPC", pos, [0, 0, 1], where="c")
    assert field_of(e) == "c.position"


def test_negative_friction_names_field():
    with pytest.raises(InputError) as e:
        Contact("PCwF", [0, 0, 0], [0, 0, 1], -0.1, where="contacts[0]")
    assert field_of(e) == "contacts[0].mu"
    with pytest.raises(InputError) as e:
        Contact("SFCe", [0, 0, 0], [0, 0, 1], 0.1, -1.0, where="contacts[0]")
    assert field_of(e) == "contacts[0].mu_s"
    with pytest.raises(InputError):
        Contact("SFCl", [0, 0, 0], [0, 0, 1], float("nan"), 0.1)


def test_normal_is_normalised_and_fpc_ignores_friction():
    c = Contact("FPC", [1, 2, 3], [0, 0, 5], mu=-3)    # μ ignored for FPC
    assert np.allclose(c.normal, [0, 0, 1]) and c.mu == 0.0
    c = Contact("PCwF", [1, 2, 3], [0, 3, 4], mu=0.2, mu_s=-1)  # μ_s ignored for PCwF
    assert np.allclose(c.normal, [0, 0.6, 0.8]) and c.mu_s == 0.0
