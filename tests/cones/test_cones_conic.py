"""Scaled conic form: Ĝ, layouts, vectorised assembly and margins (conegrasp.cones.conic)."""

import math

import numpy as np
import pytest
from _randgrasps import random_grasp

from conegrasp.cones.conic import NVARS, Layout, layout_of, scaled_matrix, tangent_frames
from conegrasp.cones.models import ContactType, friction_cone_violation, tangent_frame
from conegrasp.oracle import cone_violations

MIXED = ["SFCe", "PCwF", "FPC", "SFCl", "PCwF", "SFCl", "FPC", "SFCe"]


def test_layout_offsets():
    g = random_grasp(0, types=MIXED)
    lay = layout_of(g)
    assert lay.n == sum(NVARS[t] for t in g.types) == 4 + 3 + 1 + 6 + 3 + 6 + 1 + 4
    assert lay.offsets[0] == 0 and lay.offsets[1] == 4 and lay.offsets[3] == 8
    assert lay is layout_of(g)               # shared per type tuple


@pytest.mark.parametrize("kappa", [1.0, 2.5, math.inf])
def test_scaled_matrix_columns(kappa):
    """Ĝ: normal columns of G, tangential ones times μ, torsional ones times μ_s (eq. (10))."""
    g = random_grasp(1, types=MIXED)
    lay = layout_of(g)
    G = g.grasp_matrix()
    Gh = scaled_matrix(g, kappa)
    mu, mu_s = g.friction(kappa)
    for i, (c, sl) in enumerate(zip(g.contacts, g.block_slices())):
        k = lay.offsets[i]
        assert np.allclose(Gh[:, k], G[:, sl.start])
        if c.type.has_friction:
            assert np.allclose(Gh[:, k + 1:k + 3], mu[i] * G[:, sl.start + 1:sl.start + 3])
        if c.type.is_soft:
            assert np.allclose(Gh[:, k + 3], mu_s[i] * G[:, sl.start + 3])
        if c.type is ContactType.SFCL:
            assert np.all(Gh[:, k + 4:k + 6] == 0)      # auxiliary a, b
    # the vectorised assembly gives the same G and Ĝ
    G2, Gh2 = lay.matrices(g.positions, g.normals, mu, mu_s)
    assert np.allclose(G2, G, atol=1e-14) and np.allclose(Gh2, Gh, atol=1e-14)


def test_tangent_frames_match_scalar():
    rng = np.random.default_rng(2)
    N = rng.standard_normal((50, 3)); N /= np.linalg.norm(N, axis=1, keepdims=True)
    N[0] = [1, 0, 0]; N[1] = [0.9, 0.43588989, 0]
    O, T = tangent_frames(N)
    for n, o, t in zip(N, O, T):
        o2, t2 = tangent_frame(n)
        assert np.allclose(o, o2, atol=1e-15) and np.allclose(t, t2, atol=1e-15)


def test_margins_scaled_match_grasp_margins():
    g = random_grasp(3, types=MIXED)
    lay = layout_of(g)
    rng = np.random.default_rng(3)
    for kappa in (1.0, 4.0, math.inf):
        mu, mu_s = g.friction(kappa)
        _, Gh = lay.matrices(g.positions, g.normals, mu, mu_s)
        U = rng.standard_normal((7, 6))
        Z = lay.margins_scaled(Gh, U)
        assert Z.shape == (7, g.m)
        assert np.allclose(Z, [g.margins(u, kappa) for u in U], atol=1e-12)
        assert np.allclose(lay.margins_scaled(Gh, U[0]), g.margins(U[0], kappa), atol=1e-12)


@pytest.mark.parametrize("ctype", [ContactType.FPC, ContactType.PCWF, ContactType.SFCE,
                                   ContactType.SFCL])
def test_margins_scaled_one_type_fast_path_is_the_gathered_one(ctype):
    """Grasps of one contact type take the reshaped path (SFCl, whose block holds
    auxiliary variables, never does): bitwise the values of the gathered path, which
    mixed layouts take."""
    g = random_grasp(4, types=[ctype] * 5)
    lay = layout_of(g)
    assert (lay.uniform is ctype) == (ctype is not ContactType.SFCL)
    assert layout_of(random_grasp(3, types=MIXED)).uniform is None
    Gh = scaled_matrix(g, 2.0)
    U = np.random.default_rng(6).standard_normal((40, 6))
    assert np.array_equal(lay.margins_scaled(Gh, U), lay._margins_gathered(U @ Gh))
    assert np.array_equal(lay.margins_scaled(Gh, U[0]), lay._margins_gathered(U[:1] @ Gh)[0])
    assert np.allclose(lay.margins_scaled(Gh, U), [g.margins(u, 2.0) for u in U], atol=1e-12)


def test_cone_rows_describe_cones():
    """x feasible for cone_rows ⇔ unscaled forces in the friction cones (16)-(19)."""
    g = random_grasp(4, types=MIXED)
    lay = layout_of(g)
    mu, mu_s = g.friction(1.0)
    nonneg, socs = lay.cone_rows()
    rng = np.random.default_rng(4)

    def feasible(x):
        return (all(r @ x >= -1e-12 for r in nonneg)
                and all(x[i[0]] >= np.linalg.norm(x[i[1:]]) - 1e-12 for i in socs))

    for _ in range(200):
        x = rng.standard_normal(lay.n)
        x[list(lay.offsets)] = np.abs(x[list(lay.offsets)]) * 3
        for i, t in enumerate(lay.types):          # SFCl: tightest auxiliaries
            if t is ContactType.SFCL:
                k = lay.offsets[i]
                x[k + 4] = np.linalg.norm(x[k + 1:k + 3]); x[k + 5] = abs(x[k + 3])
        forces = lay.unscale(x, mu, mu_s)
        in_cones = all(friction_cone_violation(t, f, mu[i], mu_s[i]) <= 1e-12
                       for i, (t, f) in enumerate(zip(lay.types, forces)))
        assert feasible(x) == in_cones
        f_vec = lay.forces_from_scaled(x, mu, mu_s)
        assert np.allclose(f_vec, np.concatenate(forces))


def test_vectorised_cone_violations():
    g = random_grasp(5, types=MIXED)
    lay = layout_of(g)
    rng = np.random.default_rng(5)
    for kappa in (1.0, math.inf):
        mu, mu_s = g.friction(kappa)
        F = rng.standard_normal((9, g.q))
        V = cone_violations(lay, F, mu, mu_s)
        for j in range(9):
            for i, (c, sl) in enumerate(zip(g.contacts, g.block_slices())):
                assert V[j, i] == pytest.approx(friction_cone_violation(c.type, F[j, sl], mu[i], mu_s[i]))


def test_wedge_scaled_form_carries_the_oracle_forces(wedge_grasp):
    """The oracle's force certificate of the wedge, written in scaled variables x, lies in
    the cones of ``cone_rows`` and gives the same wrenches through Ĝ as through G."""
    from conegrasp.oracle import SIMPLEX, Oracle

    g = wedge_grasp
    lay = layout_of(g)
    assert isinstance(lay, Layout) and lay.n == sum(NVARS[t] for t in g.types)
    mu, mu_s = g.friction(1.0)
    G, Gh = lay.matrices(g.positions, g.normals, mu, mu_s)
    r = Oracle().test(g)
    assert r.force_closure is True
    nonneg, socs = lay.cone_rows()
    for f in r.forces:
        x = np.zeros(lay.n)
        for i, (c, sl) in enumerate(zip(g.contacts, g.block_slices())):
            k, fi = lay.offsets[i], f[sl]
            x[k] = fi[0]
            if c.type.has_friction:
                x[k + 1:k + 3] = fi[1:3] / mu[i]
            if c.type.is_soft:
                x[k + 3] = fi[3] / mu_s[i]
            if c.type is ContactType.SFCL:
                x[k + 4], x[k + 5] = np.linalg.norm(x[k + 1:k + 3]), abs(x[k + 3])
        assert np.allclose(lay.forces_from_scaled(x, mu, mu_s), f, atol=1e-14)
        assert np.allclose(Gh @ x, G @ f, atol=1e-12)
        tol = 1e-7 * f[list(lay.index.qn)].sum()
        assert all(row @ x >= -tol for row in nonneg)
        assert all(x[i[0]] >= np.linalg.norm(x[i[1:]]) - tol for i in socs)
    # and those wrenches are the vertices of the simplex around the origin
    assert np.allclose(r.forces @ G.T, SIMPLEX, atol=1e-6)


def test_small_grasp_matrix_on_floats_matches_the_vectorised_one():
    # scaled_matrix builds Ĝ of up to SMALL_GRASP contacts on Python floats; the columns
    # must be those of Layout.matrices, tangents included (normals near the helper switch)
    from conegrasp.cones.conic import SMALL_GRASP, Layout, scaled_small
    from conegrasp.cones.models import ContactType as C
    rng = np.random.default_rng(5)
    kinds = [C.FPC, C.PCWF, C.SFCE]
    for _ in range(300):
        m = int(rng.integers(1, SMALL_GRASP + 1))
        lay = Layout.of(tuple(kinds[i] for i in rng.integers(0, 3, m)))
        P = 10 * rng.standard_normal((m, 3))
        N = rng.standard_normal((m, 3))
        if rng.random() < 0.3:
            N[0] = [0.9 + rng.uniform(-1e-9, 1e-9), 0.3, 0.2]
        N /= np.linalg.norm(N, axis=1)[:, None]
        mu, mu_s = rng.random(m), rng.random(m)
        np.testing.assert_allclose(scaled_small(lay, P, N, mu, mu_s),
                                   lay.matrices(P, N, mu, mu_s)[1], rtol=0, atol=1e-13)


def test_tangent_frames_follow_the_paper_rule():
    # the one frame rule (cones.models.frame), every form of it, against the rule written out
    # in numpy: o = h × n / ‖h × n‖ (h = e_x, e_y where |n_x| ≥ 0.9), t = n × o
    rng = np.random.default_rng(9)
    N = rng.standard_normal((200, 3))
    N[:20, 0] = 50.0 * np.sign(N[:20, 0])
    N /= np.linalg.norm(N, axis=1)[:, None]
    H = np.where((np.abs(N[:, 0]) < 0.9)[:, None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    O = np.cross(H, N)
    O /= np.linalg.norm(O, axis=1)[:, None]
    T = np.cross(N, O)
    O2, T2 = tangent_frames(N)
    np.testing.assert_allclose(O2, O, rtol=0, atol=1e-15)
    np.testing.assert_allclose(T2, T, rtol=0, atol=1e-15)
    for n, o, t in zip(N[:30], O, T):
        o1, t1 = tangent_frame(n)
        np.testing.assert_allclose(o1, o, rtol=0, atol=1e-15)
        np.testing.assert_allclose(t1, t, rtol=0, atol=1e-15)
        np.testing.assert_allclose(np.cross(o1, t1), n, rtol=0, atol=1e-15)
