"""Algorithm 1 by sampling and local search around the certified oracle.

``method="sample"`` of :func:`conegrasp.problem1.local.solve_problem1`. Instead of
solving the non-convex program (40) directly, it looks for a placement of the
contacts inside their regions at which the fixed-contact oracle
(:class:`conegrasp.oracle.Oracle`, an SOCP solved by Clarabel, exact cones)
proves non-force-closure:

1. **Sample.** Each round draws points in every region R_i — half uniform by
   area, half on the rim ‖r − r0_i‖ = ρ, where the worst case usually lies
   (ζ_i is concave along a flat face, so for a fixed twist its maximum over
   a disc is on the rim unless it is interior) — and combines them into joint
   placements. Each round also adds, for every twist u found so far, the
   exact per-contact maximiser of ζ_i(u, ·) over R_i (the decoupled inner
   problem).
2. **Screen.** Joint placements are scored by max_u min_i ζ_i(u, r) over the
   twists found so far (a cheap vectorised lower bound on ζ* at that
   placement); the most dangerous ones are checked by the oracle. Every
   oracle answer is certified: a non-force-closure answer comes with a
   consistent twist, which joins the twist pool.
3. **Refine.** From the most dangerous checked placements (and a few random
   twists, :attr:`SampleBudget.random_starts`), block ascent
   (:func:`conegrasp.problem1.local.decoupled_local`: exact best placements for fixed
   u, oracle twist for fixed placements) climbs ζ; the best point is polished
   by the paper's NLP and confirmed by the oracle at r*.

It stops at the first round that yields a verified non-force-closure witness
(after refining that witness, so ζ* is a local maximum, not just any positive
value), or when the :class:`SampleBudget` is spent. A force-closure answer is
"no witness found within the budget": ``certified`` is False.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from ..cones.margin import contact_margins
from ..errors import InputError
from ..grasp import check_kappa, check_rho
from ..oracle import Oracle
from ..uncertain import UncertainGrasp
from .local import decoupled_local, nlp_local
from .placement import Evaluator, random_twist, say, unit
from .result import Problem1Result, confirm, nominal_oracle
from ..numerics import DEFAULT, Tolerances


@dataclass(frozen=True)
class SampleBudget:
    """Work limits of the sampler.

    Attributes
    ----------
    rounds : int
        Sampling rounds at most.
    samples : int
        Joint placements screened per round.
    per_contact : int
        Points drawn in each region per round (half on the rim).
    oracle_checks : int
        Placements checked by the oracle per round (the most dangerous ones).
    refine : int
        Local searches (block ascent) from the most dangerous checked
        placements at the end.
    time_limit : float
        Seconds; no new round starts after it (refinement still runs).
    random_starts : int
        Extra block-ascent starts from random twists (the worst case on a
        faceted mesh often sits where several contacts jump to a neighbouring
        face's normal at once, which the sampled placements rarely combine).
    polish_iter : int
        SLSQP iterations of the final joint NLP polish of (40) (0: none;
        skipped at ρ = 0, where the oracle's answer is already exact).
    """

    rounds: int = 3
    samples: int = 512
    per_contact: int = 64
    oracle_checks: int = 12
    refine: int = 3
    time_limit: float = 60.0
    random_starts: int = 4
    polish_iter: int = 40

    def __post_init__(self):
        for name in ("rounds", "samples", "per_contact", "oracle_checks", "refine", "random_starts",
                     "polish_iter"):
            v = getattr(self, name)
            if int(v) != v or v < (0 if name in ("refine", "random_starts", "polish_iter") else 1):
                raise InputError(f"budget.{name}", "must be a positive integer")
        if not self.time_limit > 0:
            raise InputError("budget.time_limit", "must be > 0 seconds")


def _as_budget(budget) -> SampleBudget:
    if budget is None:
        return SampleBudget()
    if isinstance(budget, SampleBudget):
        return budget
    if isinstance(budget, dict):
        unknown = set(budget) - set(SampleBudget.__dataclass_fields__)
        if unknown:
            raise InputError(f"budget.{sorted(unknown)[0]}", "unknown budget field")
        return SampleBudget(**budget)
    raise InputError("budget", "must be a SampleBudget or a mapping of its fields")


def _score(ev: Evaluator, twists, R, N):
    """max over twists of min_i ζ_i for joint placements R, N of shape (s, m, 3).

    Returns the (s,) scores and the (s,) index of the twist attaining each.
    """
    s, m, _ = R.shape
    Rf, Nf = R.reshape(-1, 3), N.reshape(-1, 3)
    codes = np.tile(ev.codes, s)
    mu, mu_s = np.tile(ev.mu, s), np.tile(ev.mu_s, s)
    Z = np.stack([contact_margins(u, Rf, Nf, codes, mu, mu_s).reshape(s, m).min(axis=1)
                  for u in twists])
    which = np.argmax(Z, axis=0)
    return Z[which, np.arange(s)], which


def solve_problem1_sample(problem: UncertainGrasp, kappa: float = 1.0, rho: float = 0.0, *,
                          rng=0, warm: list | None = None, seeds: list | None = None,
                          tol: Tolerances = DEFAULT, progress: bool = False,
                          budget=None, nominal=None, zeta_bracket: bool = False) -> Problem1Result:
    """Problem 1 by sampling the regions, oracle checks and local search.

    Parameters
    ----------
    problem : UncertainGrasp
    kappa : float
        Friction reduction rate κ ≥ 1.
    rho : float
        Region radius ρ ≥ 0 (length units).
    rng : numpy.random.Generator or int
    warm : list of (6,) float, optional
        Twists to seed the pool (e.g. from a neighbouring ρ).
    seeds : list of conegrasp.problem1.local.Seed, optional
        Placements found earlier, evaluated as candidates by
        :func:`conegrasp.problem1.local.confirm` when they lie in the regions.
    tol : Tolerances
    progress : bool
        One line per round on stderr.
    budget : SampleBudget or dict, optional

    Returns
    -------
    Problem1Result
        ``method == "sample"``; ``extra`` holds ``oracle_checks``,
        ``oracle_time`` (s), ``placements_per_second`` (oracle checks per
        second of oracle time), ``screened``, ``rounds``, ``witness_round``
        (None if no witness) and the budget.
    """
    kappa = check_kappa(kappa)
    rho = check_rho(rho)
    budget = _as_budget(budget)
    rng = np.random.default_rng(rng)
    t_start = time.perf_counter()
    regions = problem.regions(rho)
    ev = Evaluator(problem, kappa, regions)
    m = problem.m
    grasp = problem.grasp
    fast = Oracle(tol=tol, value=False, rng=rng)
    if nominal is None:
        nominal = nominal_oracle(problem, kappa, tol)
    twists = [unit(w) for w in (warm or [])] + [nominal.twist]
    checked = []  # (zeta_lower, u, params list, force_closure)
    n_checks, t_oracle, screened = 0, 0.0, 0
    witness_round = None
    rounds_done = 0

    def check(ps, R, N, z_screen, u_screen):
        nonlocal n_checks, t_oracle
        t0 = time.perf_counter()
        res = fast.test(grasp.placed(R, N), kappa)
        t_oracle += time.perf_counter() - t0
        n_checks += 1
        z, u = float(res.zeta_lower), unit(res.twist)
        if z_screen > z:  # the pool's twist does better than the oracle's quick one
            z, u = z_screen, u_screen
        checked.append((z, u, [np.array(p) for p in ps], res.force_closure))
        if res.force_closure is False:
            twists.append(unit(res.twist))
        return res

    for rnd in range(budget.rounds):
        if rnd > 0 and time.perf_counter() - t_start > budget.time_limit:
            break
        rounds_done += 1
        # exact per-contact maximisers for the most recent twists
        cand = []
        for u in twists[-budget.oracle_checks // 2 or None:] if rnd else twists:
            ps = [rg.best_placement(u, ev.types[i], ev.mu[i], ev.mu_s[i])[0]
                  for i, rg in enumerate(regions)]
            R, N = ev.placement(ps)
            cand.append((float(np.min(ev.zetas(u, ps))), u, ps, R, N))
        # random joint placements, screened by the twist pool
        per = [rg.sample_placements(budget.per_contact, rng) for rg in regions]
        idx = rng.integers(0, budget.per_contact, size=(budget.samples, m))
        R = np.stack([per[i][1][idx[:, i]] for i in range(m)], axis=1)
        N = np.stack([per[i][2][idx[:, i]] for i in range(m)], axis=1)
        score, which = _score(ev, twists, R, N)
        screened += budget.samples
        n_rand = max(budget.oracle_checks - len(cand), budget.oracle_checks // 2)
        top = np.argsort(-score)[:n_rand]
        for s in top:
            ps = [per[i][0][idx[s, i]] for i in range(m)]
            cand.append((float(score[s]), twists[which[s]], ps, R[s], N[s]))
        cand.sort(key=lambda c: -c[0])
        found = False
        for zc, uc, ps, Rc, Nc in cand[:budget.oracle_checks]:
            res = check(ps, Rc, Nc, zc, uc)
            found |= res.force_closure is False
        best_now = max(c[0] for c in checked)
        say(f"  [sample] round {rnd + 1}: {n_checks} oracle checks, best zeta "
                  f"{best_now:.6e}{' (witness)' if found else ''}", progress)
        if found:
            witness_round = rnd + 1
            break

    # refine the most dangerous placements by block ascent (exact inner problems)
    checked.sort(key=lambda c: -c[0])
    n_ref = budget.refine
    best = (checked[0][1], checked[0][2], checked[0][0])
    seen = []
    starts = [(-math.inf, nominal.twist, None, None)] + checked
    picked = []
    for z0, u0, ps0, _ in starts:
        if len(picked) >= n_ref:
            break
        if any(abs(float(u0 @ s)) > 1 - 1e-6 for _, s in picked):
            continue
        picked.append((z0, u0))
    picked += [(-math.inf, random_twist(grasp, rng)) for _ in range(budget.random_starts)]
    for z0, u0 in picked:
        seen.append(u0)
        u, ps, z, _ = decoupled_local(ev, kappa, u0, fast)
        if z > best[2]:
            best = (u, ps, z)
        say(f"  [sample] refine {len(seen)}: zeta {z0:.6e} -> {z:.6e}", progress)
    u, ps, z = best
    if budget.polish_iter and rho > 0:
        u2, ps2, z2 = nlp_local(ev, u, ps, maxiter=budget.polish_iter)
        if z2 > z:
            u, ps, z = u2, ps2, z2
    extra = {"oracle_checks": n_checks, "oracle_time": t_oracle,
             "placements_per_second": n_checks / t_oracle if t_oracle > 0 else math.nan,
             "screened": screened, "rounds": rounds_done, "witness_round": witness_round,
             "refine_starts": len(seen), "budget": asdict(budget)}
    return confirm(problem, ev, kappa, rho, "sample", u, ps, z, tol=tol, rng=rng,
                   t_start=t_start, starts=len(seen), extra=extra, seeds=seeds, nominal=nominal,
                   zeta_bracket=zeta_bracket)
