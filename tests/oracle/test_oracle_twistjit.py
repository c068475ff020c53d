"""The ζ* ascent's kernels (conegrasp.oracle.twistjit) against their reference: the twist
step against Clarabel on the same SOCP, the compiled ascent against the same loop run with
Clarabel's step and numpy's ζ; a failed compiled ascent is retried whole by the reference."""

import math

import numpy as np
import pytest

from conegrasp.cones.conic import layout_of, scaled_matrix
from conegrasp.cones.models import Contact
from conegrasp.grasp import Grasp
from conegrasp.numerics import DEFAULT
from conegrasp.cones import kernels
from conegrasp.oracle import ascend_twist, twistjit, zeta_scaled
from conegrasp.oracle.build import programs

# the compiled form: absent without the [jit] extra (numba) or with CONEGRASP_JIT=0
needs_compiled = pytest.mark.skipif(not kernels.available(),
                                    reason="the compiled kernels are off or numba is missing")


def _grasp(rng, ctype, m):
    """m contacts around the origin, normals roughly inward (often force-closure)."""
    P = rng.standard_normal((m, 3)) * 0.05
    N = -P / np.linalg.norm(P, axis=1)[:, None] + 0.3 * rng.standard_normal((m, 3))
    N /= np.linalg.norm(N, axis=1)[:, None]
    mu_s = 0.004 if ctype in ("SFCe", "SFCl") else 0.0
    return Grasp(tuple(Contact(ctype, P[i], N[i], 0.5, mu_s) for i in range(m)))


@needs_compiled
@pytest.mark.parametrize("ctype", ["SFCe", "PCwF", "FPC"])
def test_twist_step_matches_clarabel(ctype):
    rng = np.random.default_rng({"SFCe": 1, "PCwF": 2, "FPC": 3}[ctype])
    solved = 0
    for trial in range(150):
        g = _grasp(rng, ctype, int(rng.integers(2, 5)))
        Gh = scaled_matrix(g, 1.0)
        lay = layout_of(g)
        prog = programs(lay)
        u = rng.standard_normal(6); u /= np.linalg.norm(u)
        start, size = prog.cone_blocks
        ok, v, t = twistjit.twist_step(Gh, start, size, u, 10.0)
        vc, tc, status = prog.twist_step(Gh, u, DEFAULT)
        if not ok:
            continue
        solved += 1
        size_t = max(1.0, abs(tc))
        # feasible: on the plane, in the ball, and every contact's ζ_i(v) at least t
        assert abs(u @ v - 1.0) <= 1e-12
        assert np.linalg.norm(v) <= 10.0 * (1 + 1e-12)
        z = np.min(lay.margins_scaled(Gh, v))
        assert z >= t - 1e-12 * size_t
        # optimal: as good as the conic solver's answer (to its tolerance), never far above
        if status == "Solved":
            assert t >= tc - 1e-9 * size_t
            assert t <= tc + 1e-8 * size_t
    assert solved >= 140


@needs_compiled
def test_ascent_with_compiled_step_reaches_the_same_zeta(monkeypatch):
    rng = np.random.default_rng(5)
    checked = 0
    for trial in range(80):
        g = _grasp(rng, "SFCe", 3 + trial % 2)
        u0 = rng.standard_normal(6)
        monkeypatch.setenv("CONEGRASP_JIT", "1")
        u1, z1, _ = ascend_twist(g, 1.0, u0, max_iter=200)
        monkeypatch.setenv("CONEGRASP_JIT", "0")
        u2, z2, _ = ascend_twist(g, 1.0, u0, max_iter=200)
        if z1 >= 0 or z2 >= 0:
            continue                      # not force-closure: the ascent stops at once
        checked += 1
        assert z1 == pytest.approx(z2, rel=1e-7, abs=1e-9)
        assert z1 == pytest.approx(zeta_scaled(layout_of(g), scaled_matrix(g, 1.0), u1), abs=1e-15)
    assert checked >= 25


@needs_compiled
def test_twist_step_declines_bad_input_and_sfcl_goes_to_clarabel():
    rng = np.random.default_rng(9)
    g = _grasp(rng, "SFCe", 2)
    Gh = scaled_matrix(g, 1.0)
    start, size = programs(layout_of(g)).cone_blocks
    assert not twistjit.twist_step(Gh, start, size, np.zeros(6), 10.0)[0]
    assert not twistjit.twist_step(Gh, start, size, np.full(6, np.nan), 10.0)[0]
    bad = Gh.copy(); bad[0, 0] = np.inf
    assert not twistjit.twist_step(bad, start, size, np.eye(6)[0], 10.0)[0]
    # SFCl's max law is not one cone: always the conic solver
    gl = _grasp(rng, "SFCl", 2)
    prog = programs(layout_of(gl))
    assert prog.cone_blocks is None
    before = prog.twist_stats["clarabel"]
    v, t, status = prog.twist_step(scaled_matrix(gl, 1.0), np.eye(6)[2], DEFAULT)
    assert prog.twist_stats["clarabel"] == before + 1 and math.isfinite(t)


@needs_compiled
def test_ball_max_is_the_oracles_zeta_where_not_force_closure():
    # the not-force-closure twist of the searches' rounds: max ζ over the unit ball equals
    # the oracle's certified ζ* (the distance program), and is 0 on force-closure grasps
    from conegrasp.oracle import Oracle
    rng = np.random.default_rng(11)
    seen = {True: 0, False: 0}
    for trial in range(120):
        g = _grasp(rng, ["SFCe", "PCwF", "FPC"][trial % 3], int(rng.integers(2, 5)))
        Gh = scaled_matrix(g, 1.0)
        start, size = programs(layout_of(g)).cone_blocks
        ok, u, t = twistjit.ball_max(Gh, start, size)
        res = Oracle(value=False).test(g, 1.0)
        if not ok or res.force_closure is None:
            continue
        seen[res.force_closure] += 1
        if res.force_closure:
            assert abs(t) <= 1e-9
        else:
            assert np.linalg.norm(u) <= 1 + 1e-12
            assert t == pytest.approx(res.zeta_lower, rel=1e-7, abs=1e-10)
            un = u / np.linalg.norm(u)
            assert twistjit.zeta(Gh, start, size, un) == pytest.approx(
                zeta_scaled(layout_of(g), Gh, un), abs=1e-13)
    assert seen[True] >= 10 and seen[False] >= 30


def test_rho_s_on_a_mesh_is_the_same_with_and_without_the_compiled_loops(monkeypatch):
    # end to end, on a faceted capsule: Algorithm 2 as the batch runs it, once on the compiled
    # kernels and once on the Python/Clarabel reference; the same ρ^S (to the search's
    # round-off), and neither above the other's certified witness radius
    import trimesh
    from conegrasp.batch import growing_problem2
    from conegrasp.surfaces.mesh import MeshSurface
    from conegrasp.uncertain import UncertainGrasp
    s = MeshSurface(trimesh.creation.capsule(height=0.06, radius=0.03, count=[16, 16]))
    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(3):
        d = rng.standard_normal(3); d[2] *= 0.05; d /= np.linalg.norm(d)   # near the waist
        P = np.array([s.closest(0.05 * d)[0], s.closest(-0.05 * d)[0]])
        N = np.array([s.closest(p)[1] for p in P])
        g = Grasp(tuple(Contact("SFCe", P[i], N[i], 0.5, 0.004) for i in range(2)))
        out = {}
        for mode in ("1", "0"):
            monkeypatch.setenv("CONEGRASP_JIT", mode)
            res, _ = growing_problem2(UncertainGrasp(g, (s, s)), 1.0, rho_cap=0.012,
                                      rho_start=0.0012, eps_rel=0.01)
            out[mode] = res
        a, b = out["1"], out["0"]
        assert a.rho_s == pytest.approx(b.rho_s, rel=1e-6)
        assert a.rho_s <= b.rho_s_upper_certified and b.rho_s <= a.rho_s_upper_certified
        checked += a.rho_s > 0
    assert checked >= 2


@needs_compiled
def test_a_failed_compiled_ascent_is_retried_whole_by_the_reference(monkeypatch):
    # the compiled ascent reports a failed step: ascend_twist runs the whole ascent again by
    # the reference (from u0, with the visited list as it was), not on from where it failed
    rng = np.random.default_rng(21)
    g = _grasp(rng, "SFCe", 3)
    while ascend_twist(g, 1.0, np.eye(6)[0])[1] >= 0:
        g = _grasp(rng, "SFCe", 3)
    u0 = rng.standard_normal(6)
    monkeypatch.setenv("CONEGRASP_JIT", "0")
    ref_visited = [np.eye(6)[5]]
    u_ref, z_ref, it_ref = ascend_twist(g, 1.0, u0, visited=ref_visited)
    monkeypatch.setenv("CONEGRASP_JIT", "1")
    calls = []

    def failing(Gh, blocks, u, limits, memory):
        V, nv = memory[:2]
        calls.append(1)
        V[nv] = np.eye(6)[1]         # an iterate the failed ascent wrote: discarded
        return 1, u / np.linalg.norm(u), -1.0, 2, nv + 1

    monkeypatch.setattr(twistjit, "ascend", failing)
    visited = [np.eye(6)[5]]
    u, z, it = ascend_twist(g, 1.0, u0, visited=visited)
    assert calls == [1]
    # (the same to the conic solver's round-off: its warm state differs between the runs)
    assert z == pytest.approx(z_ref, rel=1e-10) and np.allclose(u, u_ref, rtol=0, atol=1e-8)
    assert not any(np.array_equal(v, np.eye(6)[1]) for v in visited)
    assert len(visited) == len(ref_visited) and np.array_equal(visited[0], np.eye(6)[5])


def test_the_round_hands_failures_to_the_reference_whole(monkeypatch):
    # the block-ascent round of Algorithm 1 answers (0, …) or (2, unit u0, …): the caller
    # runs the reference round from u0 — never on from a step in the middle (status 1)
    rng = np.random.default_rng(22)
    for mode in ("1", "0"):
        monkeypatch.setenv("CONEGRASP_JIT", mode)
        for _ in range(30):
            g = _grasp(rng, "SFCe", 2)
            lay = layout_of(g)
            start, size = programs(lay).cone_blocks
            mu, mu_s = g.friction(1.0)
            u0 = rng.standard_normal(6)
            status, u, z, it, Gh, scale = twistjit.round_twist(
                (g.positions, g.normals),
                (np.array([3, 3], np.int64), np.asarray(mu, float), np.asarray(mu_s, float)),
                (start, size), u0, (3, 10.0))
            assert status in (0, 2)
            np.testing.assert_allclose(Gh, scaled_matrix(g, 1.0), rtol=0, atol=1e-15)
            assert scale == pytest.approx(g.scale(), rel=1e-15)
            if status == 2:
                assert np.allclose(u, u0 / np.linalg.norm(u0), rtol=0, atol=1e-15)
            if mode == "0":
                assert status == 2
