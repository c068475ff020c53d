"""``root="certified"``: a proven bracket of ρ^S by SCIP sign decisions
(:func:`conegrasp.problem1.global_.decide_sign`), its upper end from the local search."""

from __future__ import annotations

import logging
import math
import time
from typing import NamedTuple

from ..errors import InputError
from ..grasp import check_kappa, check_rho
from ..numerics import DEFAULT, Tolerances, say
from ..options import EPS_RHO, SearchOptions
from ..oracle import Oracle
from ..oracle.build import history_free
from ..problem1.global_ import DECISIONS, decide_sign
from ..problem1.scip_model import check_regions
from ..uncertain import UncertainGrasp
from ..validate import as_positive
from .local import LocalTask, bracket_search
from .result import Problem2Result

log = logging.getLogger(__name__)

#: the local Algorithm 2 that finds the upper end runs to a bracket of this fraction of ρ^U
#: (its witness radius, not its bracket, is what the global search uses)
LOCAL_EPS = 2e-3

#: seconds of one proving decision when no other limit applies
PROOF_TIME_LIMIT = 60.0

#: more decisions than this stop the climb ("iteration limit")
MAX_DECISIONS = 200


@history_free
def solve_problem2_global(problem: UncertainGrasp, kappa: float = 1.0, rho_upper: float | None = None,
                          eps_rho: float = EPS_RHO, *, progress: bool = False,
                          time_limit: float = PROOF_TIME_LIMIT, screen_time: float = 2.0,
                          total_time_limit: float = 600.0, tol: Tolerances = DEFAULT,
                          rng=0, options: SearchOptions | None = None) -> Problem2Result:
    """Certified bracket [rho_s_lower, rho_s_upper_certified] of ρ^S(κ).

    Regions are nested in ρ, so a proof of force-closure at ρ covers every
    smaller radius and a witness lying within radius ρ_w proves ρ^S ≤ ρ_w.
    Witnesses are cheap and proofs are expensive (roughly in proportion to
    1/|ζ*(ρ)|, so hardest near the root), hence:

    1. *Upper end* — the local Algorithm 2 (block ascent, every witness
       re-verified in numpy) gives the smallest radius with a verified
       not-force-closure placement; a SCIP sign decision at ρ^U covers the
       case where it finds none.
    2. *Proofs from below* — force-closure at ρ = 0 is the certified oracle's;
       then SCIP proves force-closure at trial radii that climb from well
       below the upper end towards it (each trial halves the distance to the
       upper end). A trial that runs out of time (``time_limit`` seconds) is
       retried halfway down; a witness that SCIP finds moves the upper end.

    The search stops when the bracket is narrower than ε_ρ, or when
    ``total_time_limit`` is reached (``time_limit_hit``), returning the
    bracket proven so far.

    Parameters
    ----------
    problem : UncertainGrasp
    kappa : float
        κ ≥ 1.
    rho_upper : float, optional
        ρ^U (default :meth:`UncertainGrasp.default_rho_upper`).
    eps_rho : float
        Target bracket width (length units).
    time_limit : float
        Seconds for each proving decision.
    screen_time : float
        Seconds for the decision at ρ^U when the local search found no witness.
    total_time_limit : float
        Seconds for the whole bracket.
    progress : bool
        One progress line per decision (:func:`conegrasp.numerics.say`).
    tol, rng
        Tolerances and the seed of the oracle and of the local search.
    options : SearchOptions, optional
        ``rng``, ``tol`` and ``progress`` as one value (then leave those keywords at their
        defaults); the other settings of the local searches have no role here.

    Returns
    -------
    Problem2Result
        ``method="global"``; ``rho_s`` is the proven lower end, ``rho1``/``rho2`` the proven
        bracket (``rho_s_lower``, ``rho_s_upper_certified``). ``status`` is ``"bracketed"`` when the
        width is ≤ ε_ρ, otherwise it says why not.
    """
    o = SearchOptions.resolve(options, rng=rng, tol=tol, progress=progress)
    t0 = time.perf_counter()
    kappa = check_kappa(kappa)
    ru = problem.default_rho_upper() if rho_upper is None else check_rho(rho_upper, "rho_upper")
    eps_rho = as_positive(eps_rho, "eps_rho")
    total_time_limit = as_positive(total_time_limit, "time_limit")
    if math.isinf(ru):
        raise InputError("rho_upper", "the global method needs a finite rho^U")
    check_regions(problem.regions(ru))
    search = CertifiedSearch(problem, kappa, ru, eps_rho, o,
                             Budget(time_limit, screen_time, total_time_limit, t0))
    status = search.at_zero()
    limit_hit = False
    if status == "bracketed":
        status = search.upper_end()
    if status == "bracketed":
        status, limit_hit = search.climb()
    return search.result(status, limit_hit)


def finite_or_none(x: float):
    """x, or None when it is ±inf (an end of the bracket not yet known; JSON-safe)."""
    return float(x) if math.isfinite(x) else None


class Budget(NamedTuple):
    """Seconds of the certified search: each proving decision, the decision at ρ^U when the
    local search found no witness, the whole bracket; and when it started."""

    decision: float
    screen: float
    total: float
    t0: float


class CertifiedSearch:
    """The state of one certified bracket: the proven ends ``lo`` (force-closure proven up
    to it) and ``hi`` (a verified witness within it) and SCIP's decisions as rows."""

    def __init__(self, problem: UncertainGrasp, kappa: float, rho_upper: float,
                 eps_rho: float, options: SearchOptions, budget: Budget):
        self.problem, self.kappa, self.rho_upper, self.eps_rho = problem, kappa, rho_upper, eps_rho
        self.tol, self.rng, self.progress = options.tol, options.rng, options.progress
        self.budget = budget
        self.lo, self.hi, self.witness = -math.inf, math.inf, None
        self.iterations: list = []
        self.o0 = None

    def left(self) -> float:
        """Seconds left of the whole bracket's budget."""
        return self.budget.total - (time.perf_counter() - self.budget.t0)

    def record(self, rho, decision, zl, zu, t, phase):
        row = {"loop": len(self.iterations) + 1, "rho1": finite_or_none(self.lo),
               "rho2": finite_or_none(self.hi),
               "rho": rho, "zeta_star": zl, "verdict": str(DECISIONS[decision]),
               "decision": decision, "zeta_lower": zl, "zeta_upper": zu, "time": t,
               "phase": phase}
        self.iterations.append(row)
        if decision == "force-closure":
            self.lo = max(self.lo, rho)
        say(log, f"  [global rho^S] loop {row['loop']} ({phase}): rho = {rho:.6g} -> "
            f"{decision} (zeta in [{zl:.3e}, {zu:.3e}], {t:.2f} s); bracket "
            f"[{self.lo:.6g}, {self.hi:.6g}], {max(self.left(), 0):.0f} s left", self.progress)

    def decide(self, rho, limit, phase) -> str:
        """A SCIP sign decision at ``rho`` within ``limit`` seconds (and the budget left)."""
        d = decide_sign(self.problem, self.kappa, rho,
                        time_limit=max(0.1, min(limit, self.left())), tol=self.tol, rng=self.rng)
        if d.decision == "witness":
            r_w = min(rho, d.witness.radius)
            if r_w < self.hi:
                self.hi, self.witness = r_w, d.witness.as_result(self.problem, self.kappa)
        self.record(rho, d.decision, d.zeta_lower, d.zeta_upper, d.time, phase)
        return d.decision

    def at_zero(self) -> str:
        """ρ = 0 by the certified fixed-contact oracle: ``"bracketed"`` when force-closure."""
        t1 = time.perf_counter()
        o0 = Oracle(tol=self.tol, value=False, rng=self.rng).test(self.problem.grasp, self.kappa)
        self.o0 = o0
        v0 = o0.verify().ok
        dec0 = ("force-closure" if o0.force_closure is True and v0 else
                "witness" if o0.force_closure is False and v0 else "undecided")
        if dec0 == "witness":
            self.hi = 0.0
        self.record(0.0, dec0, o0.zeta_lower, o0.zeta_upper, time.perf_counter() - t1, "oracle")
        if dec0 == "witness":
            return "not force-closure at rho = 0"
        if dec0 == "undecided":
            return "undecided at rho = 0"
        return "bracketed"

    def upper_end(self) -> str:
        """1. The upper end from the local Algorithm 2 (verified witnesses only); without a
        witness, a sign decision at ρ^U."""
        ru = self.rho_upper
        t1 = time.perf_counter()
        task = LocalTask(self.kappa, ru, max(self.eps_rho, LOCAL_EPS * ru)).check(self.problem)
        loc = bracket_search(self.problem, task,
                             SearchOptions(rng=self.rng, tol=self.tol, recheck_boost=0))
        if loc.witness is not None and loc.rho_s_upper_certified < self.hi:
            self.hi = loc.rho_s_upper_certified
            self.witness = loc.witness
        self.record(loc.rho_s_upper_certified,
                    "witness" if loc.witness is not None else "undecided",
                    -math.inf if loc.witness is None else loc.witness.zeta_star, math.inf,
                    time.perf_counter() - t1, "local")
        b = self.budget
        if not math.isfinite(self.hi) and self.decide(ru, max(b.screen, b.decision), "end") \
                == "force-closure":
            return "force-closure up to rho^U"
        return "bracketed"

    def climb(self) -> tuple:
        """2. Proofs from below, climbing towards the upper end: (status, time limit hit)."""
        eps_rho = self.eps_rho
        cap = self.hi if math.isfinite(self.hi) else self.rho_upper
        while self.hi - self.lo > eps_rho:
            if self.left() <= 0.1:
                return "time limit", True
            if len(self.iterations) > MAX_DECISIONS:
                return "iteration limit", False
            hi = min(cap, self.hi) if math.isfinite(self.hi) else cap
            lo = max(self.lo, 0.0)
            if hi - lo <= eps_rho:  # the proofs stalled just below a failed trial
                return ("proof not reached (time limit per decision, or zeta* within the "
                        "safety margin)"), False
            trial = lo + 0.5 * (hi - lo) if hi - lo > 2 * eps_rho else hi - 0.9 * eps_rho
            if math.isfinite(self.hi) and self.hi - lo <= 2 * eps_rho:
                trial = self.hi - 0.9 * eps_rho
            d = self.decide(trial, self.budget.decision, "proof")
            if d == "undecided":
                cap = trial
            elif d == "witness":
                cap = min(cap, self.hi)
        return "bracketed", False

    def result(self, status: str, limit_hit: bool) -> Problem2Result:
        lo, hi = self.lo, self.hi
        return Problem2Result(max(lo, 0.0) if math.isfinite(lo) else 0.0, self.iterations,
                              self.rho_upper, self.eps_rho, self.kappa, "global",
                              float(self.o0.zeta_lower), math.nan, status, lo, hi,
                              time.perf_counter() - self.budget.t0, len(self.iterations),
                              witness=self.witness, rho_s_upper_certified=hi,
                              rho_s_lower_certified=lo if math.isfinite(lo) else None,
                              time_limit_hit=limit_hit, problem=self.problem)
