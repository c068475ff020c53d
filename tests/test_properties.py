"""Laws of the problem, checked as properties (hypothesis) on random corpora.

* nested regions: ζ*(ρ) never decreases in ρ, and a verified not-force-closure
  placement at ρ stays one at every larger ρ (the search's seeds);
* friction: less friction never helps — force-closure at κ2 implies force-closure
  at κ1 < κ2 (fixed contacts, the oracle);
* a similarity x → sRx + p of the whole scene keeps the verdict, and ζ* maps as
  ζ_i does (the twist (v, ω) ↦ (Rv − (Rω/s) × p, Rω/s) keeps every ζ_i);
* ρ^S is never above the displacement of a verified not-force-closure witness;
* every force-closure verdict's forces re-verify in plain numpy: G f = w for
  wrenches w around the origin, each f_i in its friction cone (16)–(19).

The checks below rebuild G (eqs. (3)–(5)) and ζ_i from the paper's formulas in
numpy, independently of the package's vectorised code. The default run keeps
few examples per law; ``-m slow`` runs the same laws on more.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from _randgrasps import random_grasp, random_plane_problem, random_rotation
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import conegrasp as cg
from conegrasp.cones.models import tangent_frame
from conegrasp.oracle import SIMPLEX

SEEDS = st.integers(min_value=0, max_value=2 ** 31 - 1)
_COMMON = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow])


def fast(n):
    """Few examples, the same ones every run (the default suite)."""
    return settings(max_examples=n, derandomize=True, **_COMMON)


def many(n):
    """More examples, drawn afresh (``-m slow``)."""
    return settings(max_examples=n, **_COMMON)


# -- the paper's formulas in plain numpy -------------------------------------------------------

def np_grasp_matrix(grasp):
    """(6, q) float: G = [G_1 … G_m] from eqs. (3)-(5), in the package's tangent frames."""
    cols = []
    for c in grasp.contacts:
        r, n = c.position, c.normal
        if c.type.value == "FPC":
            cols.append(np.concatenate([n, np.cross(r, n)]))
            continue
        o, t = tangent_frame(n)
        assert np.allclose([o @ o, t @ t, o @ t, n @ o], [1, 1, 0, 0], atol=1e-12)
        assert np.allclose(np.cross(o, t), n, atol=1e-12)  # n = o × t
        cols += [np.concatenate([v, np.cross(r, v)]) for v in (n, o, t)]
        if c.type.value in ("SFCl", "SFCe"):
            cols.append(np.concatenate([np.zeros(3), n]))
    return np.array(cols).T


def friction(c, kappa):
    """μ = μ0/κ, μ_s = μ_s0/κ (eq. (10)); κ = inf is frictionless."""
    return (0.0, 0.0) if math.isinf(kappa) else (c.mu / kappa, c.mu_s / kappa)


def np_zetas(grasp, u, kappa=1.0):
    """(m,) float: ζ_i(u) from d = Gᵀu and the dual cones (36)-(39)."""
    d = np_grasp_matrix(grasp).T @ np.asarray(u, float)
    out, k = [], 0
    for c in grasp.contacts:
        mu, mus = friction(c, kappa)
        di = d[k:k + c.q]
        k += c.q
        if c.type.value == "FPC":
            out.append(di[0])
        elif c.type.value == "PCwF":
            out.append(di[0] - mu * math.hypot(di[1], di[2]))
        elif c.type.value == "SFCl":
            out.append(di[0] - max(mu * math.hypot(di[1], di[2]), mus * abs(di[3])))
        else:
            out.append(di[0] - math.sqrt(mu ** 2 * (di[1] ** 2 + di[2] ** 2) + mus ** 2 * di[3] ** 2))
    return np.array(out)


def cone_shortfall(c, f, kappa):
    """How much normal force f_i lacks to lie in its friction cone (16)-(19); 0 inside."""
    mu, mus = friction(c, kappa)
    fn = f[0]
    if c.type.value == "FPC":
        return max(0.0, -fn)
    ft = math.hypot(f[1], f[2])
    a = ft / mu if mu > 0 else (math.inf if ft > 0 else 0.0)
    if c.type.value == "PCwF":
        need = a
    else:
        b = abs(f[3]) / mus if mus > 0 else (math.inf if f[3] != 0 else 0.0)
        need = a + b if c.type.value == "SFCl" else math.hypot(a, b)
    return max(0.0, -fn, need - fn)


def forces_prove_closure(grasp, kappa, forces, cone_tol=1e-6):
    """Plain-numpy proof of force-closure from the oracle's forces (7, q).

    Each row f^(j) must lie in the cones (up to ``cone_tol`` of its total normal
    force; the shortfall is then added to f_n) and realise a wrench w_j = G f^(j);
    the origin must have positive barycentric coordinates in the seven w_j, so
    that they positively span R^6: every wrench is resisted. (The oracle aims
    w_j at the vertices of a regular simplex; ``residual`` says how close.)

    Returns
    -------
    ok : bool
    message : str
    residual : float
        max_j ‖w_j − simplex vertex j‖.
    """
    F = np.array(forces, dtype=float)
    if F.shape != (SIMPLEX.shape[0], sum(c.q for c in grasp.contacts)):
        return False, f"forces have shape {F.shape}", math.inf
    G = np_grasp_matrix(grasp)
    starts = np.cumsum([0] + [c.q for c in grasp.contacts])[:-1]
    totals = F[:, starts].sum(axis=1)
    for c, k in zip(grasp.contacts, starts):
        for j in range(F.shape[0]):
            short = cone_shortfall(c, F[j, k:k + c.q], kappa)
            if not short <= cone_tol * max(totals[j], 1e-300):
                return False, f"row {j}, {c.where}: outside its cone by {short:.3g}", math.inf
            F[j, k] += short
    W = F @ G.T
    residual = float(np.max(np.linalg.norm(W - SIMPLEX, axis=1)))
    M = np.vstack([W.T, np.ones(W.shape[0])])
    if not np.linalg.cond(M) < 1e12:
        return False, "the realised wrenches are affinely dependent", residual
    lam = np.linalg.solve(M, np.concatenate([np.zeros(6), [1.0]]))
    if not np.min(lam) > 1e-9:
        return False, f"origin not inside the realised wrenches (min barycentric {np.min(lam):.3g})", \
            residual
    return True, "ok", residual


def twist_proves_no_closure(grasp, kappa, u, tol=1e-9):
    """A unit twist with every ζ_i(u) ≥ −tol·L is a consistent motion (Theorem 3)."""
    u = np.asarray(u, float)
    return abs(np.linalg.norm(u) - 1) < 1e-9 and np_zetas(grasp, u, kappa).min() >= -tol * grasp.scale()


def assert_evidence(res, kappa):
    """The evidence of an oracle result re-checks in numpy (whatever the verdict)."""
    if res.force_closure is True:
        ok, msg, _ = forces_prove_closure(res.grasp, kappa, res.forces)
        assert ok, msg
    elif res.force_closure is False:
        assert twist_proves_no_closure(res.grasp, kappa, res.twist)


# -- corpora -----------------------------------------------------------------------------------

def closure_grasp(seed):
    """A random grasp of 4-7 contacts (often force-closure)."""
    return random_grasp(seed, m=int(np.random.default_rng(seed).integers(4, 8)))


def fc_grasp(seed):
    """The first :func:`closure_grasp` from ``seed`` on that is force-closure at κ = 1."""
    rng = np.random.default_rng(seed)
    while True:
        g = closure_grasp(int(rng.integers(2 ** 31)))
        if cg.Oracle(value=False).test(g).force_closure is True:
            return g


def fc_plane_problem(seed, m=None):
    """The first random plane problem from ``seed`` that is force-closure at ρ = 0."""
    rng = np.random.default_rng(seed)
    while True:
        p = random_plane_problem(rng, m)
        if cg.Oracle(value=False).test(p.grasp).force_closure is True:
            return p


def similar_grasp(grasp, s, R, p):
    """The grasp after x → sRx + p (μ_s has length units: it scales by s)."""
    return cg.Grasp(tuple(cg.Contact(c.type, s * (R @ c.position) + p, R @ c.normal, c.mu,
                                     s * c.mu_s, where=c.where) for c in grasp.contacts))


def map_twist(u, s, R, p):
    """The twist of the moved scene that moves every contact as u moved it: ζ_i kept."""
    v, w = np.asarray(u[:3], float), np.asarray(u[3:], float)
    w2 = R @ w / s
    return np.concatenate([R @ v - np.cross(w2, p), w2])


# -- the numpy checks themselves ------------------------------------------------------------------

def test_numpy_margins_match_the_package():
    for seed in range(20):
        g = random_grasp(seed)
        u = np.random.default_rng(seed).standard_normal(6)
        for kappa in (1.0, 2.5, math.inf):
            assert np.allclose(np_zetas(g, u, kappa), g.margins(u, kappa), atol=1e-12)
        assert np.allclose(np_grasp_matrix(g), g.grasp_matrix(), atol=1e-12)


def test_numpy_force_check_can_fail(wedge_grasp):
    r = cg.Oracle().test(wedge_grasp)
    assert r.force_closure is True
    ok, _, residual = forces_prove_closure(wedge_grasp, 1.0, r.forces)
    assert ok and residual < 1e-6            # G f^(j) = w_j, the simplex vertices
    F = r.forces.copy()
    F[0, 1] += 10 * (abs(F[0, 0]) + 1)                      # a tangential force past the cone
    assert not forces_prove_closure(wedge_grasp, 1.0, F)[0]
    F = r.forces.copy()
    F[0] = F[1]                                             # two equal wrenches: no longer a span
    assert not forces_prove_closure(wedge_grasp, 1.0, F)[0]
    F = r.forces.copy()
    F[0] = -F[0]                                            # pulling on the object
    assert not forces_prove_closure(wedge_grasp, 1.0, F)[0]
    assert not forces_prove_closure(wedge_grasp, 1.0, r.forces[:, :-1])[0]
    # without friction the same forces leave their cones
    assert not forces_prove_closure(wedge_grasp, math.inf, r.forces)[0]
    # and a twist that moves a contact into the object is no proof of anything
    assert not twist_proves_no_closure(wedge_grasp, 1.0, r.twist)


# -- ζ*(ρ) on nested regions ----------------------------------------------------------------------

def _check_nested(seed, a, b, n_starts):
    p = fc_plane_problem(seed)
    L = p.grasp.scale()
    rho1, rho2 = sorted((a * L, b * L))
    r1 = cg.solve_problem1(p, 1.0, rho1, n_starts=n_starts, rng=seed)
    r2 = cg.solve_problem1(p, 1.0, rho2, n_starts=n_starts, rng=seed + 1, seeds=[r1])
    nominal = cg.Oracle(rng=0).test(p.grasp)  # the nominal candidate of every search
    event(f"verdicts at rho1, rho2: {r1.verdict}, {r2.verdict}")
    # a larger region holds every placement of the smaller one (and the nominal one)
    assert r2.zeta_star >= r1.zeta_star - 1e-7 * L
    assert r2.zeta_star >= nominal.zeta_lower - 1e-7 * L
    assert r1.zeta_star >= nominal.zeta_lower - 1e-7 * L
    if r1.force_closure is False:
        assert r2.force_closure is False and r2.certified
    if r2.force_closure is True:
        assert r1.force_closure is True
    for r, rho in ((r1, rho1), (r2, rho2)):
        disp = r.placement - p.grasp.positions
        assert np.all(np.linalg.norm(disp, axis=1) <= rho * (1 + 1e-9) + 1e-9 * L)
        assert np.all(np.abs(np.einsum("ij,ij->i", disp, p.grasp.normals)) <= 1e-7 * L)
        # ζ* is attained at (u*, r*): recompute it from the placement in numpy
        placed = p.grasp.placed(r.placement, r.normals)
        assert np_zetas(placed, r.twist).min() == pytest.approx(r.zeta_star, abs=1e-8 * L)
        assert_evidence(r.oracle, 1.0)


@fast(3)
@given(SEEDS, st.floats(0.02, 0.4), st.floats(0.02, 0.4))
def test_larger_rho_never_lowers_zeta(seed, a, b):
    _check_nested(seed, a, b, n_starts=2)


@pytest.mark.slow
@many(30)
@given(SEEDS, st.floats(0.0, 0.5), st.floats(0.0, 0.5))
def test_larger_rho_never_lowers_zeta_many(seed, a, b):
    _check_nested(seed, a, b, n_starts=4)


# -- less friction never helps (fixed contacts) -------------------------------------------------

def _check_kappa(seed, k1, k2):
    k1, k2 = sorted((k1, k2))
    g = fc_grasp(seed)
    a, b = cg.Oracle().test(g, k1), cg.Oracle().test(g, k2)
    event(f"force-closure at k1, k2: {a.force_closure}, {b.force_closure}")
    if b.force_closure is True:
        assert a.force_closure is True
    if a.force_closure is False:
        assert b.force_closure is False
    # pointwise, ζ_i(u) does not decrease with κ: the κ1 twist does as well at κ2
    for u in (a.twist, b.twist, np.random.default_rng(seed).standard_normal(6)):
        assert np.all(np_zetas(g, u, k2) >= np_zetas(g, u, k1) - 1e-12)
    assert b.zeta_upper >= np_zetas(g, a.twist, k1).min() - 1e-9 * g.scale()
    assert_evidence(a, k1)
    assert_evidence(b, k2)


KAPPAS = st.one_of(st.floats(1.0, 8.0), st.just(math.inf))


@fast(12)
@given(SEEDS, KAPPAS, KAPPAS)
def test_less_friction_never_makes_closure(seed, k1, k2):
    _check_kappa(seed, k1, k2)


@pytest.mark.slow
@many(300)
@given(SEEDS, KAPPAS, KAPPAS)
def test_less_friction_never_makes_closure_many(seed, k1, k2):
    _check_kappa(seed, k1, k2)


# -- similarities of the whole scene ----------------------------------------------------------------

def _check_similarity(seed, rseed, s, shift):
    g = closure_grasp(seed)
    R = random_rotation(rseed)
    p = np.random.default_rng(rseed).normal(scale=shift, size=3)
    h = similar_grasp(g, s, R, p)
    # the algebra: ζ_i of the moved grasp at the mapped twist are those of g at u
    for u in np.random.default_rng(seed).standard_normal((3, 6)):
        assert np.allclose(h.margins(map_twist(u, s, R, p)), g.margins(u),
                           atol=1e-9 * np.linalg.norm(u) * (1 + np.abs(g.margins(u)).max()))
    a, b = cg.Oracle().test(g), cg.Oracle().test(h)
    event(f"force-closure: {a.force_closure}")
    assert a.force_closure == b.force_closure
    assert_evidence(a, 1.0)
    assert_evidence(b, 1.0)
    # ζ* maps as ζ_i does: each one's attained twist, mapped and normalised, bounds the other's ζ*
    inv = (1 / s, R.T, -(R.T @ p) / s)
    for (x, X, fwd), (y, Y) in (((a, g, (s, R, p)), (b, h)), ((b, h, inv), (a, g))):
        mapped = map_twist(x.twist, *fwd)
        attained = X.margin(x.twist)
        assert Y.margin(mapped) == pytest.approx(attained, abs=1e-9 * (1 + abs(attained)))
        assert y.zeta_upper >= attained / np.linalg.norm(mapped) - 1e-7 * Y.scale()
    if shift == 0:
        # about the origin, ‖(v, Rω/s)‖ lies between min(1, 1/s) and max(1, 1/s) for a unit u:
        # ζ*(sRg) lies between ζ*(g)·min(1, s) and ζ*(g)·max(1, s), whatever its sign
        lo = min(a.zeta_lower, s * a.zeta_lower)
        hi = max(a.zeta_upper, s * a.zeta_upper)
        tol = 1e-7 * max(1.0, s) * g.scale()
        assert b.zeta_upper >= lo - tol and b.zeta_lower <= hi + tol


SCALES = st.floats(0.05, 20.0)


@fast(8)
@given(SEEDS, SEEDS, SCALES, st.sampled_from([0.0, 5.0]))
def test_similarity_keeps_verdict_and_maps_zeta(seed, rseed, s, shift):
    _check_similarity(seed, rseed, s, shift)


@pytest.mark.slow
@many(200)
@given(SEEDS, SEEDS, SCALES, st.sampled_from([0.0, 1.0, 50.0]))
def test_similarity_keeps_verdict_and_maps_zeta_many(seed, rseed, s, shift):
    _check_similarity(seed, rseed, s, shift)


@pytest.mark.slow
@many(6)
@given(SEEDS, SEEDS, SCALES)
def test_similarity_carries_problem1_witnesses(seed, rseed, s):
    """With regions: a verified not-force-closure placement at radius ρ, moved by
    x → sRx + p, is a verified not-force-closure placement of the moved scene at s·ρ
    (and back)."""
    P = fc_plane_problem(seed)
    L = P.grasp.scale()
    R = random_rotation(rseed)
    p = np.random.default_rng(rseed).normal(scale=L, size=3)
    moved = cg.UncertainGrasp(similar_grasp(P.grasp, s, R, p),
                              tuple(type(sf)(s * (R @ c.position) + p, R @ c.normal)
                                    for sf, c in zip(P.surfaces, P.grasp.contacts)))
    back = (1 / s, R.T, -(R.T @ p) / s)
    for frac in (0.05, 0.3):
        a = cg.solve_problem1(P, 1.0, frac * L, rng=seed)
        b = cg.solve_problem1(moved, 1.0, s * frac * L, rng=seed)
        event(f"verdicts: {a.verdict}, {b.verdict}")
        for res, other, (k, Q, q), rho in ((a, moved, (s, R, p), s * frac * L),
                                           (b, P, back, frac * L)):
            if res.force_closure is not False:
                continue
            placement = k * res.placement @ Q.T + q
            normals = res.normals @ Q.T
            assert np.all(np.linalg.norm(placement - other.grasp.positions, axis=1)
                          <= rho * (1 + 1e-9) + 1e-9 * other.grasp.scale())
            o = cg.Oracle().test(other.grasp.placed(placement, normals))
            assert o.force_closure is False and o.verify().ok
            assert_evidence(o, 1.0)


# -- ρ^S and the witnesses --------------------------------------------------------------------

def _check_rho_s(seed, **kw):
    p = fc_plane_problem(seed)
    L = p.grasp.scale()
    res = cg.solve_problem2(p, 1.0, 0.4 * L, 0.05 * L, root="secant", rng=seed, **kw)
    assert res.rho_s <= res.rho_s_upper_certified
    assert res.rho1 <= res.rho_s <= res.rho2 + 1e-12
    assert res.verify().ok                      # the result's own re-check agrees
    witnesses = [r for r in res.results if r.force_closure is False]
    event(f"{len(witnesses)} witness(es) in {len(res.results)} evaluations, status {res.status}")
    for r in res.results:
        assert_evidence(r.oracle, 1.0)          # every verdict's evidence, in numpy
        assert r.verify()["placements_in_regions"]
    for w in witnesses:
        placed = p.grasp.placed(w.placement, w.normals)
        assert twist_proves_no_closure(placed, 1.0, w.twist)
        disp = float(np.max(np.linalg.norm(w.placement - p.grasp.positions, axis=1)))
        assert w.displacement() == pytest.approx(min(disp, w.rho), abs=1e-12 * L)
        assert res.rho_s <= w.displacement() + 1e-12 * L       # ρ^S ≤ any witness's radius
        assert res.rho_s_upper_certified <= w.displacement() + 1e-12 * L
    if witnesses:
        assert res.witness is not None
        assert res.rho_s_upper_certified == pytest.approx(res.witness.displacement(), abs=0)
        assert res.rho2 <= res.rho_s_upper_certified + 1e-12 * L
        # at the certified radius the witness lies in the regions: not force-closure again
        again = cg.solve_problem1(p, 1.0, res.rho_s_upper_certified, n_starts=1, rng=seed,
                                  seeds=[res.witness])
        assert again.force_closure is False and again.certified
        assert again.zeta_star >= res.witness.zeta_star - 1e-9 * L
    else:
        assert math.isinf(res.rho_s_upper_certified)
    # ρ2 is unsafe: no answer at ρ2 (or above it) was force-closure with ρ2 < ρ^U
    at_rho2 = [r for r in res.results if r.rho == res.rho2]
    assert all(r.force_closure is not True for r in at_rho2) or res.rho2 == res.rho_upper


@fast(1)
@given(SEEDS)
def test_rho_s_never_above_a_witness(seed):
    _check_rho_s(seed, n_starts=2, recheck_boost=0)


@pytest.mark.slow
@many(10)
@given(SEEDS)
def test_rho_s_never_above_a_witness_many(seed):
    _check_rho_s(seed)


# -- force-closure evidence in numpy --------------------------------------------------------------

def _check_evidence(seed, kappa, closure):
    g = fc_grasp(seed) if closure else closure_grasp(seed)
    r = cg.Oracle().test(g, kappa)
    event(f"force-closure: {r.force_closure}")
    assert_evidence(r, kappa)
    assert r.verify().ok == (r.force_closure is not None)


@fast(15)
@given(SEEDS, st.sampled_from([1.0, 1.5, 4.0]), st.booleans())
def test_every_force_closure_verdict_reverifies(seed, kappa, closure):
    _check_evidence(seed, kappa, closure)


@pytest.mark.slow
@many(500)
@given(SEEDS, KAPPAS, st.booleans())
def test_every_force_closure_verdict_reverifies_many(seed, kappa, closure):
    _check_evidence(seed, kappa, closure)
