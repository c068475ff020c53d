"""Grasp: grasp matrix (3)-(5), d = Gᵀu (14), κ scaling (10), rigid motions, input checks."""

import math

import numpy as np
import pytest
from _randgrasps import random_grasp, random_rotation

from conegrasp.cones.margin import margin_from_movement
from conegrasp.cones.models import Contact, ContactType, grasp_block
from conegrasp.errors import InputError
from conegrasp.data.examples import wedge_problem
from conegrasp.grasp import Grasp, check_kappa, check_rho


def test_wedge_shapes():
    g = wedge_problem().grasp
    assert g.m == 7 and g.q == 4 + 3 + 3 + 4 * 1
    G = g.grasp_matrix()
    assert G.shape == (6, 14)
    assert [s.stop - s.start for s in g.block_slices()] == [4, 3, 3, 1, 1, 1, 1]
    assert g.positions.shape == (7, 3) and g.normals.shape == (7, 3)
    assert np.allclose(np.linalg.norm(g.normals, axis=1), 1)


def test_grasp_matrix_is_concatenation_of_blocks():
    """G = [G_1 ... G_m] with the blocks of eqs. (3)-(5) in each contact's frame."""
    g = random_grasp(11, types=["SFCe", "FPC", "PCwF", "SFCl", "FPC"])
    G = g.grasp_matrix()
    for c, sl, (o, t) in zip(g.contacts, g.block_slices(), g.frames()):
        assert np.array_equal(G[:, sl], grasp_block(c.type, c.position, c.normal, o, t))
        # the wrench of a pure normal force is [n; r × n]
        assert np.allclose(G[:3, sl.start], c.normal)
        assert np.allclose(G[3:, sl.start], np.cross(c.position, c.normal))


def test_movement_and_margins():
    """d = Gᵀu (14); ζ_i computed from d_i block by block equals Grasp.margins."""
    g = random_grasp(12, types=["SFCe", "FPC", "PCwF", "SFCl"])
    rng = np.random.default_rng(0)
    for kappa in (1.0, 3.0, math.inf):
        mu, mu_s = g.friction(kappa)
        for _ in range(5):
            u = rng.standard_normal(6)
            d = g.movement(u)
            assert np.allclose(d, g.grasp_matrix().T @ u)
            expect = [margin_from_movement(c.type, d[sl], mu[i], mu_s[i])
                      for i, (c, sl) in enumerate(zip(g.contacts, g.block_slices()))]
            assert np.allclose(g.margins(u, kappa), expect, atol=1e-12)
            assert g.margin(u, kappa) == pytest.approx(min(expect), abs=1e-12)


def test_kappa_scaling_eq10():
    g = Grasp((Contact("SFCe", [0, 0, 0], [0, 0, 1], 0.4, 0.2),
               Contact("FPC", [1, 0, 0], [-1, 0, 0]),
               Contact("PCwF", [0, 1, 0], [0, -1, 0], 0.6)))
    mu, mu_s = g.friction(2.0)
    assert np.allclose(mu, [0.2, 0.0, 0.3]) and np.allclose(mu_s, [0.1, 0.0, 0.0])
    mu, mu_s = g.friction(math.inf)
    assert np.all(mu == 0) and np.all(mu_s == 0)
    assert np.allclose(g.friction(1.0)[0], [0.4, 0.0, 0.6])


@pytest.mark.parametrize("bad", [0.5, 0.0, -1.0, float("nan"), "2", None, True])
def test_kappa_below_one_rejected(bad):
    with pytest.raises(InputError) as e:
        check_kappa(bad)
    assert e.value.field == "kappa"
    g = wedge_problem().grasp
    with pytest.raises(InputError):
        g.friction(bad)


def test_rho_checks():
    assert check_rho(0) == 0.0 and check_rho(2.5) == 2.5
    for bad in (-1e-9, float("nan"), "x"):
        with pytest.raises(InputError) as e:
            check_rho(bad)
        assert e.value.field == "rho"


def test_empty_or_wrong_contacts():
    with pytest.raises(InputError) as e:
        Grasp(())
    assert e.value.field == "contacts"
    with pytest.raises(InputError) as e:
        Grasp((Contact("FPC", [0, 0, 0], [0, 0, 1]), "not a contact"))
    assert e.value.field == "contacts[1]"


def test_rigid_motion_maps_grasp_matrix():
    """After x → Rx + p, wrenches map by [R 0; [p]×R R] (and d = Gᵀu accordingly)."""
    g = random_grasp(13, types=["SFCl", "PCwF", "FPC", "SFCe"])
    R = random_rotation(1)
    p = np.array([0.3, -2.0, 1.0])
    h = g.transformed(R, p)
    px = np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
    T = np.block([[R, np.zeros((3, 3))], [px @ R, R]])
    rng = np.random.default_rng(2)
    for _ in range(5):
        # the margin of each contact is frame-independent: ζ_i^h(T⁻ᵀu) = ζ_i^g(u)
        u = rng.standard_normal(6)
        v = np.linalg.solve(T.T, u)
        assert np.allclose(h.margins(v), g.margins(u), atol=1e-10)
    assert np.allclose(h.normals, g.normals @ R.T)
    assert h.types == g.types


def test_placed_keeps_models():
    g = wedge_problem().grasp
    P = g.positions + 1.0
    h = g.placed(P)
    assert np.allclose(h.positions, P) and np.allclose(h.normals, g.normals)
    assert [c.mu for c in h.contacts] == [c.mu for c in g.contacts]
    assert h.types == g.types and h.types[0] is ContactType.SFCE
