"""The two-contact screening (conegrasp.screen) against the oracle, on random two-contact grasps.

The oracle's ``zeta0`` is a best local ascent (attained by its twist, below its certified
``zeta_upper``); the screening's is the best of its own searches. They must agree on the
force-closure grasps, or the screening's be the higher (a better twist) and still below the
oracle's certified upper end. ``mu_min`` must agree to the oracle's search accuracy
(``MU_MIN_REL_TOL``), and the verdicts must agree on every grasp.
"""

from __future__ import annotations

import numpy as np
import pytest

try:  # the μ_min search's home (conegrasp.problem2 after its split into a package)
    from conegrasp.problem2 import MU_MIN_REL_TOL, minimum_friction, two_contact_mu_hint
except ImportError:
    from conegrasp.batch import MU_MIN_REL_TOL, minimum_friction, two_contact_mu_hint
from conegrasp.cones.models import Contact
from conegrasp.grasp import Grasp
from conegrasp.oracle import Oracle
from conegrasp.quality import normalized_grasp
from conegrasp import screen


def random_pairs(n: int, seed: int, model: str):
    """Near-antipodal two-contact grasps of random size, place, μ and μ_s (SFCe: one in four
    with a contact without torsion, as a pad that touches only at its rim)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        L = rng.uniform(5, 80)
        c = rng.uniform(-50, 50, 3)
        d = rng.standard_normal(3)
        d /= np.linalg.norm(d)
        s = rng.uniform(0, 0.6)

        def normal(v):
            v = v + s * rng.standard_normal(3)
            return v / np.linalg.norm(v)

        mu = rng.uniform(0.2, 1.0)
        ms = [0.0, 0.0]
        if model == "SFCe":
            ms = [rng.uniform(0.005, 0.1) * L, rng.uniform(0.005, 0.1) * L]
            if rng.random() < 0.25:
                ms[rng.integers(2)] = 0.0
        out.append(Grasp((Contact(model, c - 0.5 * L * d, normal(d), mu, ms[0]),
                          Contact(model, c + 0.5 * L * d, normal(-d), mu, ms[1]))))
    return out


def arrays(grasps):
    P = np.array([g.positions for g in grasps])
    N = np.array([g.normals for g in grasps])
    mu = np.array([[c.mu for c in g.contacts] for g in grasps])
    ms = np.array([[c.mu_s for c in g.contacts] for g in grasps])
    return P, N, mu, ms


def _agree(mine, result, rel=1e-7):
    """The screening's ζ* equals the oracle's, or is higher and within its certified upper end."""
    z = result.zeta_star
    if abs(mine - z) <= rel * max(1.0, abs(z)):
        return True
    return mine > z and mine <= result.zeta_upper + rel * max(1.0, abs(z))


@pytest.mark.parametrize("model,seed", [("SFCe", 1), ("SFCe", 2), ("PCwF", 3)])
def test_screen_agrees_with_the_oracle(model, seed):
    """Verdicts on every grasp; ζ* (raw and normalised) on at least 85 % of the force-closure
    grasps (to 1e-7), within 10 % on all, never above the oracle's certified upper end; μ_min
    on at least 95 % (a
    search, not a proof: the misses seen are grasps with a contact without torsion whose
    maximiser lies on a narrow ridge of its 4-dimensional apex set, and grasps whose μ_min is
    far above the line-in-cone guess)."""
    grasps = random_pairs(40 if model == "SFCe" else 15, seed, model)
    got = screen.screen_two(*arrays(grasps))
    n_fc, mu_bad, z_bad = 0, [], []
    for k, g in enumerate(grasps):
        r = Oracle().test(g)
        assert r.force_closure is not None
        assert bool(got["force_closure"][k]) == r.force_closure, k
        hint = two_contact_mu_hint(g.positions, g.normals) if model == "SFCe" else None
        ref_mu = minimum_friction(g, hint=hint)
        m = got["mu_min"][k]
        if np.isinf(ref_mu):
            assert np.isinf(m), k
        elif not abs(m - ref_mu) <= 2 * MU_MIN_REL_TOL * ref_mu:
            mu_bad.append((k, m, ref_mu))
        if r.force_closure:
            n_fc += 1
            rn = Oracle().test(normalized_grasp(g))
            for mine, ref in ((got["zeta0"][k], r), (got["quality_normalized"][k], rn)):
                assert mine <= ref.zeta_upper + 1e-9 * max(1.0, abs(ref.zeta_upper)), k
                if not _agree(mine, ref):
                    z_bad.append((k, mine, ref.zeta_star))
                    assert abs(mine - ref.zeta_star) <= 0.1 * abs(ref.zeta_star), k
            # the twist attains the value reported
            assert g.margin(got["twist"][k]) == pytest.approx(got["zeta0"][k], rel=1e-9,
                                                              abs=1e-12)
    assert len(mu_bad) <= 0.05 * len(grasps), mu_bad
    assert len(z_bad) <= max(1, 0.15 * 2 * n_fc), z_bad
    if model == "SFCe":
        assert n_fc >= 5          # the set exercises force-closure grasps
    else:
        assert n_fc == 0          # two point contacts with friction never close


def test_pinch_closed_forms():
    """An antipodal pinch of half-width a: ζ* of the normalised grasp is −min(μ, μ_s/a, ...)
    as the oracle finds it, and μ_min is 0 (torsion and the line inside both cones)."""
    a, mu, ms = 10.0, 0.5, 1.0
    g = Grasp((Contact("SFCe", [-a, 0, 0], [1, 0, 0], mu, ms),
               Contact("SFCe", [a, 0, 0], [-1, 0, 0], mu, ms)))
    got = screen.screen_two(*arrays([g]))
    r = Oracle().test(normalized_grasp(g))
    assert got["force_closure"][0]
    assert got["quality_normalized"][0] == pytest.approx(r.zeta_star, rel=1e-9)
    assert got["mu_min"][0] <= 1e-6


def test_empty_and_shapes():
    got = screen.screen_two(np.zeros((0, 2, 3)), np.zeros((0, 2, 3)), 0.5, 0.1)
    assert got["zeta0"].shape == (0,) and got["mu_min"].shape == (0,)
    with pytest.raises(ValueError, match="positions and normals"):
        screen.screen_two(np.zeros((3, 3)), np.zeros((3, 3)), 0.5, 0.1)
