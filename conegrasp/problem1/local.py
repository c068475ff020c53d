"""Algorithm 1 (Problem 1): the worst placement in the contact regions.

    ζ* = max  min_i ζ_i(u, r_i)   subject to  ‖u‖ = 1,  r_i ∈ R_i        (40)

Two searches are provided; both finish by confirming their verdict with the
certified fixed-contact oracle at the placement r* they found.

``method="nlp"`` — the paper's formulation (40) in epigraph form
    (maximise t s.t. ζ_i(u, r_i(p_i)) ≥ t, ‖u‖² = 1, p_i ∈ R_i), solved by
    SLSQP with exact gradients from several starts (multistart local NLP).

``method="decoupled"`` — block ascent that exploits the structure: for a fixed
    u the maximisation over placements decouples per contact,
    max_r min_i ζ_i = min_i max_{r_i ∈ R_i} ζ_i(u, r_i), and on a plane each
    inner problem is a small exact SOCP; for fixed placements the best u is
    the fixed-contact ζ* (exact distance SOCP when not force-closure, sphere
    ascent by SOCP steps otherwise). Alternating the two never decreases ζ;
    an ascent that stops below 0 lets the oracle decide at its placement
    (:func:`_decide_at`); the best point is polished by the NLP.

A force-closure answer from a local search is *not* a proof over the whole
regions (``certified`` is False); the global method of
:mod:`conegrasp.problem1.global_` gives one. A not-force-closure answer is certified by
the oracle's twist at r*.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from typing import NamedTuple

import numpy as np

from ..cones.conic import layout_of, scaled_matrix, scaled_small, small_layout
from ..cones.margin import margin_grad
from ..grasp import Grasp, positions_scale
from ..numerics import jit_enabled, say
from ..oracle import Oracle, ascend_twist
from ..oracle import zeta_scaled
from ..oracle.build import programs
from .placement import Evaluator, cold_starts, unit
from .result import Problem1Result, confirm, nominal_oracle
from .task import Problem1Task

try:  # the compiled twist round (numba)
    from ..oracle import twistjit as _twjit
except ImportError:  # pragma: no cover - numba is a dependency
    _twjit = None

log = logging.getLogger(__name__)

#: block ascent stops when a round gains less than STALL × the grasp's size; the NLP polish
#: of the best point then converges the rest (a KKT point of (40))
STALL = 1e-8


def nlp_scales(ev: Evaluator, u0, ps0) -> tuple[np.ndarray, float]:
    """Variable scales of the epigraph NLP: (per-parameter scale, scale of t).

    SLSQP starts from the identity as its Hessian, so its first steps have
    length about one in every variable; unscaled, a region of radius 1e-3
    (metres) is left at once and t jumps by orders of magnitude, and the run
    ends at the iteration limit. Parameters are scaled by their box half-width
    where the box is finite (angles of a parametric patch) and by the region
    radius otherwise (length parameters: planes, meshes); t by the largest
    gradient of ζ_i in u at the start, the size by which a unit step in u can
    change ζ.
    """
    sp = []
    for rg in ev.regions:
        if not rg.dim:
            continue
        for lo, hi in rg.bounds():
            if lo is not None and hi is not None and math.isfinite(hi - lo) and hi > lo:
                sp.append(0.5 * (hi - lo))
            else:
                sp.append(float(rg.rho) if rg.rho > 0 else 1.0)
    u0 = unit(u0)
    g = 0.0
    for i, (rg, p) in enumerate(zip(ev.regions, ps0)):
        r, n, _, _ = rg.evaluate(np.asarray(p, float))
        _, gu, _, _ = margin_grad(ev.types[i], ev.mu[i], ev.mu_s[i], u0, r, n)
        g = max(g, float(np.linalg.norm(gu)))
    st = g if math.isfinite(g) and g > 0 else 1.0
    return np.array(sp, float), st


def nlp_local(ev: Evaluator, u0, ps0, maxiter: int = 300, scaled: bool = True,
              exact_gradients: bool = True):
    """One local solve of the epigraph NLP from (u0, p0). Returns (u, ps, zeta).

    The NLP is solved in scaled variables (:func:`nlp_scales`) unless ``scaled``
    is False, with the exact gradients of ζ_i unless ``exact_gradients`` is False
    (then SLSQP differentiates by finite differences). The two switches give
    the paper's formulation as a plain solver would take it, a baseline of the
    benchmark (:mod:`conegrasp.report.bench`) and of experiments."""
    m = len(ev.regions)
    npar = ev.np
    moving = [rg for rg in ev.regions if rg.dim]
    if scaled:
        sp, st = nlp_scales(ev, u0, ps0)
        # the ball constraint ρ² − ‖r − r0‖² in units of ρ² (1 where ρ² underflows or is 0)
        rho2 = np.array([float(rg.rho) ** 2 if float(rg.rho) ** 2 > 0 else 1.0 for rg in moving])
    else:
        sp, st, rho2 = np.ones(npar), 1.0, np.ones(len(moving))

    def unpack(z):
        return z[:6], ev.split(z[6:6 + npar] * sp), z[-1] * st

    def cons_zeta(z):
        u, ps, t = unpack(z)
        return (ev.zetas(u, ps) - t) / st

    def cons_zeta_jac(z):
        u, ps, t = unpack(z)
        J = np.zeros((m, z.size))
        for i, (rg, p) in enumerate(zip(ev.regions, ps)):
            r, n, dr, dn = rg.evaluate(p)
            _, gu, gr, gn = margin_grad(ev.types[i], ev.mu[i], ev.mu_s[i], u, r, n)
            J[i, :6] = gu / st
            if rg.dim:
                sl = slice(ev.offsets[i], ev.offsets[i + 1])
                J[i, 6 + sl.start:6 + sl.stop] = (gr @ dr + gn @ dn) * sp[sl] / st
            J[i, -1] = -1.0
        return J

    def cons_ball(z):
        _, ps, _ = unpack(z)
        return np.array([rg.ball_gap(p)[0] for rg, p in zip(ev.regions, ps) if rg.dim]) / rho2

    def cons_ball_jac(z):
        _, ps, _ = unpack(z)
        rows = []
        k = 0
        for i, (rg, p) in enumerate(zip(ev.regions, ps)):
            if rg.dim:
                row = np.zeros(z.size)
                sl = slice(ev.offsets[i], ev.offsets[i + 1])
                row[6 + sl.start:6 + sl.stop] = rg.ball_gap(p)[1] * sp[sl] / rho2[k]
                rows.append(row)
                k += 1
        return np.array(rows).reshape(-1, z.size)

    cons = [{"type": "ineq", "fun": cons_zeta, "jac": cons_zeta_jac},
            {"type": "eq", "fun": lambda z: np.array([z[:6] @ z[:6] - 1.0]),
             "jac": lambda z: np.concatenate([2 * z[:6], np.zeros(z.size - 6)])[None, :]}]
    if any(rg.dim for rg in ev.regions):
        cons.append({"type": "ineq", "fun": cons_ball, "jac": cons_ball_jac})
    if not exact_gradients:
        cons = [{k: v for k, v in c.items() if k != "jac"} for c in cons]
    bounds = [(None, None)] * 6
    k = 0
    for rg in ev.regions:
        for lo, hi in rg.bounds():
            bounds.append((None if lo is None else lo / sp[k], None if hi is None else hi / sp[k]))
            k += 1
    bounds.append((None, None))
    u0 = unit(u0)
    p0 = np.concatenate([np.asarray(p, float) for p in ps0]) if npar else np.zeros(0)
    t0 = float(np.min(ev.zetas(u0, ev.split(p0))))
    z0 = np.concatenate([u0, p0 / sp, [t0 / st]])
    obj = np.zeros(z0.size); obj[-1] = -1.0
    from scipy.optimize import minimize  # loaded on first use: a fixed-contact check never needs it
    res = minimize(lambda z: -z[-1], z0, jac=(lambda z: obj) if exact_gradients else None,
                   method="SLSQP", bounds=bounds,
                   constraints=cons, options={"maxiter": maxiter, "ftol": 1e-15})
    u, ps, _ = unpack(res.x)
    u = unit(u)
    ps = [np.asarray(p, float) for p in ps]
    # keep the parameters feasible (tiny SLSQP violations)
    ps = [rg.pull_inside(p) for rg, p in zip(ev.regions, ps)]
    return u, ps, float(np.min(ev.zetas(u, ps)))


# ---------------------------------------------------------------------------
# decoupled block ascent
# ---------------------------------------------------------------------------

def best_placements(ev: Evaluator, u, ps_start=None):
    """Per-contact maximisation of ζ_i(u, r_i) over R_i (the decoupled inner problem)."""
    return best_placements_with_values(ev, u, ps_start)[0]


def best_placements_with_values(ev: Evaluator, u, ps_start=None):
    """:func:`best_placements` and the ζ_i(u, r_i) each region reports at its maximiser."""
    out, zs = [], []
    for i, rg in enumerate(ev.regions):
        p, z = rg.best_placement(u, ev.types[i], ev.mu[i], ev.mu_s[i],
                                 None if ps_start is None else ps_start[i])
        out.append(np.asarray(p, float))
        zs.append(float(z))
    return out, zs


def best_twist(grasp: Grasp, kappa: float, u0, oracle: Oracle, ascent_iter: int = 3,
               Gh=None, scale: float | None = None):
    """Improve u for fixed contacts: exact when not force-closure, SOCP ascent otherwise.
    ``Gh`` (the grasp's scaled matrix at κ) and ``scale`` (its size) when at hand."""
    # Ĝ once: ζ at u0 from it (the value of grasp.margin), and the ascent's program rows
    if Gh is None:
        Gh = scaled_matrix(grasp, kappa)
    u0 = unit(u0)
    z0 = zeta_scaled(layout_of(grasp), Gh, u0)
    if z0 >= 0:
        res = oracle.test(grasp, kappa)
        if res.force_closure is False and res.zeta_lower >= z0:
            return res.twist, res.zeta_lower
        return u0, z0
    u, z, _ = ascend_twist(grasp, kappa, u0, max_iter=ascent_iter, tol=oracle.tol, Gh=Gh,
                           scale=scale)
    return u, z


class _CompiledRound(NamedTuple):
    """What the compiled twist round of a block ascent needs beside the placement: the
    contacts' friction after κ (``codes``, ``mu``, ``mu_s``) and their cone blocks."""

    friction: tuple
    blocks: tuple


def _twist_round(ev: Evaluator, kappa: float, placement, u, oracle: Oracle,
                 kern: _CompiledRound, ascent_iter: int = 3):
    """:func:`best_twist` at the placement (R, N) of a few FPC/PCwF/SFCe contacts, with Ĝ,
    ζ and the ascent's steps compiled (:func:`conegrasp.oracle.twistjit.round_twist`);
    the reference (the oracle where ζ(u) ≥ 0, else the conic solver's ascent), whole, from
    the unit u where the compiled round declines."""
    R, N = placement
    status, u2, z2, it, Gh, scale = _twjit.round_twist(
        (R, N), kern.friction, kern.blocks, np.asarray(u, float), (ascent_iter, 10.0))
    if status == 0:
        return u2
    g = ev.grasp.placed(R, N, trusted=True)
    if status == 2:
        return best_twist(g, kappa, u2, oracle, Gh=Gh, scale=scale)[0]
    # a compiled step failed: the rest of the ascent with the conic solver
    return ascend_twist(g, kappa, u2, max_iter=ascent_iter - it + 1, tol=oracle.tol, Gh=Gh,
                        scale=scale)[0]


#: a start whose twist comes within this angle (1 − cos) of a point an earlier start
#: passed through follows that start's path; its ascent stops there
MERGE = 1e-10


def decoupled_local(ev: Evaluator, kappa: float, u0, oracle: Oracle, max_iter: int = 40,
                    visited: list | None = None):
    """Block ascent from u0. Returns (u, ps, zeta, iterations).

    ``visited`` (a list of unit twists) collects the iterates; when given,
    the ascent stops as soon as it reaches a twist already visited by an
    earlier start (from there the path, and so the result, is the same).
    """
    u = unit(u0)
    # ζ_i at the maximisers as the regions report them (the values ev.zetas gives there)
    ps, zs = best_placements_with_values(ev, u)
    z = min(zs)
    stall = STALL * ev.grasp.scale()
    it = 0
    path = []
    merged = False
    V = np.array(visited) if visited else None
    layout = layout_of(ev.grasp)
    small = small_layout(layout)
    compiled = small and _twjit is not None and jit_enabled()
    if compiled:
        kern = _CompiledRound((ev.codes, np.asarray(ev.mu, float), np.asarray(ev.mu_s, float)),
                              programs(layout).cone_blocks)
    for it in range(1, max_iter + 1):
        R, N = ev.placement(ps)
        if compiled:
            u_new = _twist_round(ev, kappa, (R, N), u, oracle, kern)
        else:
            g = ev.grasp.placed(R, N, trusted=True)
            # Ĝ from the placement and the evaluator's friction after κ (scaled_matrix of g)
            Gh = scaled_small(layout, R, N, ev.mu, ev.mu_s) if small else None
            u_new, _ = best_twist(g, kappa, u, oracle, Gh=Gh, scale=positions_scale(R))
        if V is not None and it > 1 and float(np.max(np.abs(V @ u_new))) > 1 - MERGE:
            merged = True
            break
        path.append(u_new)
        ps_new, zs = best_placements_with_values(ev, u_new, ps)
        z_new = min(zs)
        if z_new <= z + stall:
            if z_new > z:
                u, ps, z = u_new, ps_new, z_new
            break
        u, ps, z = u_new, ps_new, z_new
    if visited is not None:
        visited.extend(path)
    if z < 0 and not merged:
        u, ps, z = _decide_at(ev, kappa, oracle, u, ps, z)
    return u, ps, z, it


def _decide_at(ev: Evaluator, kappa: float, oracle: Oracle, u, ps, z):
    """Let the exact fixed-contact oracle decide at the placement a block ascent ended on.

    A round's twist step is a 3-step ascent, so the ascent can stop with ζ < 0 at a
    placement that is not force-closure (seen on faceted meshes: both contacts on a face's
    rim, the grasp line a hair outside a friction cone). The closure program settles it;
    when it certifies no closure, the oracle's consistent twist (ζ ≥ 0 there) replaces u
    and the placements answer that twist. Returns (u, ps, z), never with a lower z.
    (The closure program alone, not :meth:`Oracle.test`, in the common force-closure case:
    it is cheaper and draws nothing from the oracle's random generator, which the search
    shares.)
    """
    R, N = ev.placement(ps)
    g = ev.grasp.placed(R, N, trusted=True)
    if oracle.certifies_closure(g, kappa):
        return u, ps, z
    res = oracle.test(g, kappa)
    if res.force_closure is not False or not res.zeta_lower > z:
        return u, ps, z
    u2 = unit(res.twist)
    ps2 = best_placements(ev, u2, ps)
    z2 = float(np.min(ev.zetas(u2, ps2)))
    if z2 >= res.zeta_lower:
        return u2, ps2, z2
    return u2, ps, float(np.min(ev.zetas(u2, ps)))


def default_starts(method: str) -> int:
    """Cold starts of Algorithm 1 by a local method when ``n_starts`` is not given."""
    return 8 if method == "decoupled" else 24


def solve_local(task: Problem1Task, method: str = "decoupled") -> Problem1Result:
    """Algorithm 1 by a local method (``decoupled`` or ``nlp``), multistart, confirmed by
    :func:`~conegrasp.problem1.result.confirm`. ``task`` as
    :func:`conegrasp.problem1.solve_problem1` validated it."""
    o = task.options
    rng = np.random.default_rng(o.rng)
    t_start = time.perf_counter()
    regions = task.problem.regions(task.rho)
    ev = Evaluator(task.problem, task.kappa, regions)
    oracle = Oracle(tol=o.tol, value=False, rng=rng)
    n_starts = default_starts(method) if o.n_starts is None else o.n_starts
    if task.nominal is None:
        task = dataclasses.replace(task, nominal=nominal_oracle(task.problem, task.kappa, o.tol))
    starts = cold_starts(ev, n_starts, rng, task.warm, task.nominal.twist)
    best = (None, None, -math.inf)
    visited: list = []
    for k, u0 in enumerate(starts):
        if method == "decoupled":
            u, ps, z, _ = decoupled_local(ev, task.kappa, u0, oracle, visited=visited)
        else:
            ps0 = [rg.initial() if k == 0 or rg.dim == 0 else rg.sample(1, rng)[0] for rg in regions]
            u, ps, z = nlp_local(ev, u0, ps0)
        if z > best[2]:
            best = (u, ps, z)
        say(log, f"  [{method}] start {k + 1}/{len(starts)}: zeta = {z:.6e} (best {best[2]:.6e})",
            o.progress)
    movable = [rg for rg in regions if rg.dim and rg.rho > 0]
    if method == "decoupled" and movable and o.polish:
        # joint polish of the best point (a KKT point of (40)); kept only if it improves.
        # With every contact fixed (ρ = 0) there is nothing to place: the twist ascent of
        # the starts is the oracle's, converged to 1e-13 of the grasp's size
        budget = max(rg.polish_iterations for rg in movable)
        polished = nlp_local(ev, best[0], best[1], maxiter=budget)
        if polished[2] > best[2]:
            best = polished
    return confirm(task, ev, method, best, rng=rng, t_start=t_start, starts=len(starts))
