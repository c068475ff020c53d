"""Algorithm 1 by sampling and local search around the certified oracle.

``method="sample"`` of :func:`conegrasp.problem1.solve_problem1`. Instead of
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

import dataclasses
import logging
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
from ..numerics import DEFAULT, Tolerances, say
from ..options import SearchOptions
from .placement import Evaluator, random_twist, unit
from .result import Problem1Result, confirm, nominal_oracle
from .task import Problem1Task

log = logging.getLogger(__name__)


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
                          rng=0, tol: Tolerances = DEFAULT, progress: bool = False,
                          budget=None, options: SearchOptions | None = None) -> Problem1Result:
    """Problem 1 by sampling the regions, oracle checks and local search
    (``solve_problem1(..., method="sample")`` with a budget of its own).

    Parameters
    ----------
    problem, kappa, rho
        The grasp, κ ≥ 1 and ρ ≥ 0, as for :func:`conegrasp.problem1.solve_problem1`.
    rng : numpy.random.Generator or int
    tol : Tolerances
    progress : bool
        One progress line per round (:func:`conegrasp.numerics.say`).
    budget : SampleBudget or dict, optional
    options : SearchOptions, optional
        ``rng``, ``tol`` and ``progress`` as one value (then leave those keywords at their
        defaults).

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
    o = SearchOptions.resolve(options, rng=rng, tol=tol, progress=progress)
    return sample_search(Problem1Task(problem, kappa, rho, o), budget)


def sample_search(task: Problem1Task, budget=None) -> Problem1Result:
    """The sampler on a validated call (:class:`~conegrasp.problem1.task.Problem1Task`: its
    warm twists seed the pool, its seeds are candidates of
    :func:`~conegrasp.problem1.result.confirm`)."""
    return _Sampler(task, _as_budget(budget)).run()


class _Sampler:
    """One run of the sampler: the twist pool, the checked placements and the counts."""

    def __init__(self, task: Problem1Task, budget: SampleBudget):
        self.task, self.budget = task, budget
        self.rng = np.random.default_rng(task.options.rng)
        self.t_start = time.perf_counter()
        self.regions = task.problem.regions(task.rho)
        self.ev = Evaluator(task.problem, task.kappa, self.regions)
        self.fast = Oracle(tol=task.tol, value=False, rng=self.rng)
        if task.nominal is None:
            self.task = task = dataclasses.replace(
                task, nominal=nominal_oracle(task.problem, task.kappa, task.tol))
        self.twists = [unit(w) for w in (task.warm or [])] + [task.nominal.twist]
        self.checked = []  # (zeta_lower, u, params list, force_closure)
        self.n_checks, self.t_oracle, self.screened = 0, 0.0, 0
        self.witness_round = None
        self.rounds_done = 0

    def run(self) -> Problem1Result:
        for rnd in range(self.budget.rounds):
            if rnd > 0 and time.perf_counter() - self.t_start > self.budget.time_limit:
                break
            self.rounds_done += 1
            if self.round(rnd):
                self.witness_round = rnd + 1
                break
        best, n_refined = self.refine()
        u, ps, z = best
        if self.budget.polish_iter and self.task.rho > 0:
            u2, ps2, z2 = nlp_local(self.ev, u, ps, maxiter=self.budget.polish_iter)
            if z2 > z:
                u, ps, z = u2, ps2, z2
        n, t = self.n_checks, self.t_oracle
        extra = {"oracle_checks": n, "oracle_time": t,
                 "placements_per_second": n / t if t > 0 else math.nan,
                 "screened": self.screened, "rounds": self.rounds_done,
                 "witness_round": self.witness_round, "refine_starts": n_refined,
                 "budget": asdict(self.budget)}
        return confirm(self.task, self.ev, "sample", (u, ps, z), rng=self.rng,
                       t_start=self.t_start, starts=n_refined, extra=extra)

    def check(self, ps, R, N, z_screen, u_screen):
        """The oracle at one joint placement; a witness's twist joins the pool."""
        t0 = time.perf_counter()
        res = self.fast.test(self.task.problem.grasp.placed(R, N), self.task.kappa)
        self.t_oracle += time.perf_counter() - t0
        self.n_checks += 1
        z, u = float(res.zeta_lower), unit(res.twist)
        if z_screen > z:  # the pool's twist does better than the oracle's quick one
            z, u = z_screen, u_screen
        self.checked.append((z, u, [np.array(p) for p in ps], res.force_closure))
        if res.force_closure is False:
            self.twists.append(unit(res.twist))
        return res

    def round(self, rnd: int) -> bool:
        """One sampling round (steps 1 and 2 of the module docstring): did it find a
        witness?"""
        ev, budget, regions, rng = self.ev, self.budget, self.regions, self.rng
        m = self.task.problem.m
        # exact per-contact maximisers for the most recent twists
        cand = []
        for u in self.twists[-budget.oracle_checks // 2 or None:] if rnd else self.twists:
            ps = [rg.best_placement(u, ev.types[i], ev.mu[i], ev.mu_s[i])[0]
                  for i, rg in enumerate(regions)]
            R, N = ev.placement(ps)
            cand.append((float(np.min(ev.zetas(u, ps))), u, ps, R, N))
        # random joint placements, screened by the twist pool
        per = [rg.sample_placements(budget.per_contact, rng) for rg in regions]
        idx = rng.integers(0, budget.per_contact, size=(budget.samples, m))
        R = np.stack([per[i][1][idx[:, i]] for i in range(m)], axis=1)
        N = np.stack([per[i][2][idx[:, i]] for i in range(m)], axis=1)
        score, which = _score(ev, self.twists, R, N)
        self.screened += budget.samples
        n_rand = max(budget.oracle_checks - len(cand), budget.oracle_checks // 2)
        top = np.argsort(-score)[:n_rand]
        for s in top:
            ps = [per[i][0][idx[s, i]] for i in range(m)]
            cand.append((float(score[s]), self.twists[which[s]], ps, R[s], N[s]))
        cand.sort(key=lambda c: -c[0])
        found = False
        for zc, uc, ps, Rc, Nc in cand[:budget.oracle_checks]:
            res = self.check(ps, Rc, Nc, zc, uc)
            found |= res.force_closure is False
        best_now = max(c[0] for c in self.checked)
        say(log, f"  [sample] round {rnd + 1}: {self.n_checks} oracle checks, best zeta "
            f"{best_now:.6e}{' (witness)' if found else ''}", self.task.options.progress)
        return found

    def refine(self):
        """Step 3: block ascent from the most dangerous checked placements and a few
        random twists. Returns the best point (u, ps, ζ) and the number of ascents."""
        checked = self.checked
        checked.sort(key=lambda c: -c[0])
        best = (checked[0][1], checked[0][2], checked[0][0])
        starts = [(-math.inf, self.task.nominal.twist, None, None)] + checked
        picked = []
        for z0, u0, ps0, _ in starts:
            if len(picked) >= self.budget.refine:
                break
            if any(abs(float(u0 @ s)) > 1 - 1e-6 for _, s in picked):
                continue
            picked.append((z0, u0))
        picked += [(-math.inf, random_twist(self.task.problem.grasp, self.rng))
                   for _ in range(self.budget.random_starts)]
        for k, (z0, u0) in enumerate(picked):
            u, ps, z, _ = decoupled_local(self.ev, self.task.kappa, u0, self.fast)
            if z > best[2]:
                best = (u, ps, z)
            say(log, f"  [sample] refine {k + 1}: zeta {z0:.6e} -> {z:.6e}",
                self.task.options.progress)
        return best, len(picked)
