"""ζ*(0) is the global value (issue 24, item 5): the certified bracket of a force-closure
grasp with fixed contacts closes to 1e-3 relative, and the value it closes on is the
oracle's reported ζ*, not a local maximum of the sphere ascent.

Checked on random 3–6 contact grasps of every contact model against an independent
qhull estimate: the hull of K's support points in many random directions is inside K (so
minus its inradius is above ζ*), and the twists of its facet normals, scored with the
cone margins (:meth:`conegrasp.grasp.Grasp.margin`), are below ζ*.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings, strategies as st
from scipy.spatial import ConvexHull

from conegrasp.oracle import Oracle, zeta_star_bracket
from conegrasp.oracle.inner import support_points

from _randgrasps import TYPES, random_grasp


def _qhull_estimate(grasp, kappa, n_dirs=300, seed=0):
    """(lower, upper, size) estimate of ζ*: the best facet twist of a dense inner hull, minus
    that hull's inradius, and the size of its points (qhull's joggle is relative to it)."""
    rng = np.random.default_rng(seed)
    D = rng.standard_normal((n_dirs, 6))
    D /= np.linalg.norm(D, axis=1)[:, None]
    W, _, _ = support_points(grasp, kappa, D)
    hull = ConvexHull(W, qhull_options="QJ")
    off = -hull.equations[:, -1]
    normals = hull.equations[:, :6]
    near = np.argsort(off)[:200]
    low = max(grasp.margin(-n / np.linalg.norm(n), kappa) for n in normals[near])
    return float(low), float(-np.min(off)), float(np.max(np.abs(W)))


@settings(max_examples=14, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), m=st.integers(3, 6),
       kinds=st.lists(st.sampled_from(TYPES), min_size=6, max_size=6))
def test_the_bracket_closes_on_the_global_value(seed, m, kinds):
    g = random_grasp(seed, types=kinds[:m])
    res = Oracle().test(g, 1.0)
    assume(res.force_closure is True and res.zeta_lower < -1e-6 * g.scale())
    ascent = res.zeta_star
    zb = zeta_star_bracket(res, rel_tol=1e-3, max_iter=400)
    assert zb.verified
    assert zb.relative_gap <= 1e-3
    # the value the bracket closes on is the one reported, attained by the reported twist
    assert res.zeta_star == res.zeta_lower == zb.lower >= ascent
    assert np.array_equal(res.twist, zb.twist)
    assert g.margin(zb.twist, 1.0) == pytest.approx(zb.lower, rel=1e-12, abs=1e-15)
    # and it agrees with the independent qhull estimate: no sampled twist does better, and
    # it is below minus the dense hull's inradius
    # (to qhull's joggle, which grows on nearly degenerate input: 1e-6 of the points' size,
    # far below a local maximum's distance)
    low, up, size = _qhull_estimate(g, 1.0)
    assert low <= zb.lower + 1e-12 * size
    assert zb.lower <= up + 1e-6 * size


def test_a_local_maximum_of_the_ascent_is_raised_to_the_global_value():
    # the ascent from a start near a local maximum stops there; the bracket's facet twists
    # find the global one and the result reports it
    g = random_grasp(4, types=["SFCe", "PCwF", "SFCe", "PCwF"])
    res = Oracle().test(g, 1.0)
    assert res.force_closure is True
    best = res.zeta_star
    # pretend the ascent had stopped lower: a twist some way from the maximiser
    rng = np.random.default_rng(3)
    for _ in range(50):
        u = rng.standard_normal(6)
        u /= np.linalg.norm(u)
        z = g.margin(u, 1.0)
        if best - 0.3 * abs(best) > z > best - abs(best):
            break
    res.zeta_star = res.zeta_lower = z
    res.twist = u
    zb = zeta_star_bracket(res, rel_tol=1e-3, max_iter=400)
    assert zb.verified and zb.relative_gap <= 1e-3
    assert res.zeta_star == zb.lower >= best - 1e-3 * abs(best)


def test_the_ascents_local_maximum_on_a_four_contact_grasp_is_raised():
    # a random four-contact grasp on which the oracle's sphere ascent stops at a local
    # maximum (−0.26115); the bracket closes on the global value above it
    g = random_grasp(12, m=4)
    res = Oracle().test(g, 1.0)
    ascent = res.zeta_star
    zb = zeta_star_bracket(res, rel_tol=1e-3, max_iter=400)
    assert zb.verified and zb.relative_gap <= 1e-3
    assert res.zeta_star == zb.lower
    low, up, size = _qhull_estimate(g, 1.0)
    assert low <= zb.lower + 1e-12 * size and zb.lower <= up + 1e-6 * size
    if ascent < zb.upper - 1e-3 * abs(zb.upper):    # the ascent's end lay outside the bracket
        assert zb.lower > ascent
