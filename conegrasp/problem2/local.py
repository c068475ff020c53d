"""The local bracket search of Algorithm 2: ζ*(ρ) by Algorithm 1 (:mod:`.zeta`), the bracket
its answers imply (:mod:`.bracket`), probes placed by a strategy (:mod:`.strategies`) and the
final ρ1 re-checked by a cold search with more starts.

Safety comes first. Only a force-closure answer moves ρ1; an undecided answer counts on the
unsafe side, like a not-force-closure one. ``rho_s_upper_certified`` is the smallest
displacement of a verified not-force-closure placement, and ρ^S never exceeds it.
"""

from __future__ import annotations

import logging
import dataclasses
import math
import time
from dataclasses import dataclass

from ..errors import InputError
from ..grasp import check_kappa, check_rho
from ..numerics import say, single_blas_thread
from ..options import SearchOptions
from ..oracle.build import history_free
from ..problem1 import Problem1Result
from ..uncertain import UncertainGrasp
from ..verdict import Verdict
from .bracket import Bracket
from .result import Problem2Result
from .strategies import ROOTS, STRATEGIES
from .zeta import ZetaOfRho

log = logging.getLogger(__name__)

#: how many times the cold re-check may refute the final ρ1 before Algorithm 2 gives up
MAX_RECHECKS = 6

#: seed offset of the cold re-checks (the k-th re-check of ρ1 uses k times it)
RECHECK_SEED = 7919


@dataclass(frozen=True)
class LocalTask:
    """What one local Algorithm-2 run searches (the arguments of
    :func:`~conegrasp.problem2.solve_problem2` but its options; see there)."""

    kappa: float
    rho_upper: float | None
    eps_rho: float
    method: str = "decoupled"
    root: str = "bisection"
    margin: float = 0.0
    recheck_upper: bool = True
    prior: tuple = ()

    def check(self, problem: UncertainGrasp) -> "LocalTask":
        """The task with its values checked (κ, ε_ρ, the root finder, ρ^U against the regular
        bound of the contact surfaces, the prior results); ρ^U defaulted."""
        kappa = check_kappa(self.kappa)
        eps_rho = check_rho(self.eps_rho, "eps_rho")
        if eps_rho <= 0:
            raise InputError("eps_rho", "must be > 0")
        if self.root not in ROOTS:
            raise InputError("root", f"unknown root finder {self.root!r} (expected one of "
                             f"{', '.join(ROOTS)})")
        ru_regular = problem.rho_upper_regular()
        rho_upper = self.rho_upper
        if rho_upper is None:
            rho_upper = problem.default_rho_upper()
        rho_upper = check_rho(rho_upper, "rho_upper")
        if rho_upper > ru_regular * (1 + 1e-12) and not problem.allow_singular:
            raise InputError("rho_upper", f"{rho_upper:g} exceeds the regular bound rho^U = "
                             f"{ru_regular:.6g} of the contact surfaces")
        if not math.isfinite(rho_upper):
            raise InputError("rho_upper", "must be finite")
        prior = tuple(self.prior or ())
        for r in prior:
            if not isinstance(r, Problem1Result) or r.kappa != kappa or r.method != self.method \
                    or (r.problem is not None and r.problem is not problem):
                raise InputError("prior", "must be Algorithm-1 results of this problem, kappa "
                                 "and method")
        return dataclasses.replace(self, kappa=kappa, rho_upper=rho_upper, eps_rho=eps_rho,
                                   prior=prior)


@single_blas_thread
@history_free
def bracket_search(problem: UncertainGrasp, task: LocalTask,
                   options: SearchOptions) -> Problem2Result:
    """Algorithm 2 by a local root finder (``task.root``: ``bisection`` or ``secant``) on a
    checked task (:meth:`LocalTask.check`). Undecided radii count as unsafe; ``rho_s`` is
    never above ``rho_s_upper_certified``."""
    search = LocalSearch(problem, task, options)
    strategy = STRATEGIES[task.root](task.eps_rho)
    out = search.start()
    if out is None:
        out = search.upper_end(strategy)
    if out is None:
        out = search.narrow(strategy)
    return out


class LocalSearch:
    """One run of the local bracket search: ζ*(ρ), the bracket and the tables of loops.

    Attributes
    ----------
    f : ZetaOfRho
    br : Bracket
    r0 : Problem1Result
        The answer at ρ = 0.
    stale : list of 2 int
        Probes in a row that moved neither ρ1 nor ρ2 (for the secant's Illinois step).
    """

    def __init__(self, problem: UncertainGrasp, task: LocalTask, options: SearchOptions):
        self.problem, self.task, self.recheck_boost = problem, task, options.recheck_boost
        self.t0 = time.perf_counter()
        self.f = ZetaOfRho(problem, task.kappa, task.method, options, task.prior)
        say(log, f"Algorithm 2 ({task.root}, kappa = {task.kappa:g}, rho^U = {task.rho_upper:g}, "
            f"eps = {task.eps_rho:g})", options.progress)
        self.br = Bracket(task.rho_upper, task.margin)
        r0 = next((r for r in task.prior if r.rho == 0), None)
        if r0 is None:
            r0 = self.f(0.0)
        for r in task.prior:
            if r.rho <= task.rho_upper and r is not r0:
                self.br.add(r)
        self.br.add(r0)
        self.r0 = r0
        self.iterations: list = []
        self.recheck_rows: list = []
        self.loop = 0
        self.rechecks = 0
        self.stale = [0, 0]
        self.rU = None

    def result(self, rho_s, status, zeta_upper, bracket=None) -> Problem2Result:
        br, r0, t = self.br, self.r0, self.task
        lower = 0.0 if (br.is_safe(r0) and r0.certified) else None
        upper = br.upper_certified
        rho1, rho2 = bracket if bracket is not None else (br.rho1, br.rho2)
        return Problem2Result(min(rho_s, upper), self.iterations, zeta0=r0.zeta_star,
                              zeta_upper=zeta_upper, status=status, rho1=rho1, rho2=rho2,
                              time=time.perf_counter() - self.t0, evaluations=self.f.evaluations,
                              witness=br.witness, results=self.f.results,
                              rho_s_upper_certified=upper, rho_s_lower_certified=lower,
                              undecided_from=br.undecided_from, rechecks=self.rechecks,
                              recheck_iterations=self.recheck_rows, problem=self.problem,
                              rho_upper=t.rho_upper, eps_rho=t.eps_rho, kappa=t.kappa,
                              method=t.method, margin=t.margin)

    def run(self, rho, phase="search", **kw) -> Problem1Result:
        """ζ*(ρ) (keywords of :meth:`ZetaOfRho.__call__`), added to the bracket and, as a row,
        to the table of loops (``phase="search"``) or of re-checks."""
        br = self.br
        rows = self.iterations if phase == "search" else self.recheck_rows
        if phase == "search":
            self.loop += 1
        rho1, rho2 = br.rho1, br.rho2
        res = self.f(rho, **kw)
        br.add(res)
        if phase == "search":
            self.stale[0] = 0 if br.rho1 != rho1 else self.stale[0] + 1
            self.stale[1] = 0 if br.rho2 != rho2 else self.stale[1] + 1
        row = {"loop": self.loop if phase == "search" else len(rows) + 1, "rho1": rho1,
               "rho2": rho2, "rho": rho, "zeta_star": res.zeta_star, "verdict": str(res.verdict)}
        if self.task.margin > 0:
            row["margin_met"] = br.is_safe(res)
        rows.append(row)
        return res

    def start(self) -> Problem2Result | None:
        """The result when ρ = 0 already decides (unsafe there, or ρ^U = 0), else None."""
        r0 = self.r0
        if not self.br.is_safe(r0):
            status = ("not force-closure at rho = 0" if r0.verdict is Verdict.NOT_FORCE_CLOSURE
                      else "undecided at rho = 0" if not r0.verdict.safe
                      else "quality margin not met at rho = 0")
            return self.result(0.0, status, math.nan, bracket=(0.0, 0.0))
        if self.task.rho_upper == 0:
            return self.result(0.0, "force-closure up to rho^U", r0.zeta_star, bracket=(0.0, 0.0))
        return None

    def upper_end(self, strategy) -> Problem2Result | None:
        """ρ^U (after the strategy's probes below it), re-checked when force-closure: the
        result when the grasp holds up to ρ^U, else None."""
        br, f, rho_upper = self.br, self.f, self.task.rho_upper
        strategy.before_upper(self)
        rU = None if br.unsafe else f(rho_upper)
        self.rU = rU
        if rU is not None:
            br.add(rU)
        if rU is not None and br.is_safe(rU):
            zU = rU.zeta_star
            if self.recheck_boost >= 1 and self.task.recheck_upper:
                rc = f(rho_upper, boost=self.recheck_boost, seed_offset=RECHECK_SEED)
                br.add(rc)
                zU = max(zU, rc.zeta_star)
            if br.rho2 >= rho_upper and not br.unsafe:
                return self.result(rho_upper, "force-closure up to rho^U", zU,
                                   bracket=(rho_upper, rho_upper))
        return None

    def narrow(self, strategy) -> Problem2Result:
        """Probes until the bracket is narrower than ε_ρ; then the final ρ1 is re-checked by a
        cold search with more starts and another seed, which must agree (else the search
        goes on below, at most :data:`MAX_RECHECKS` times)."""
        br, eps_rho = self.br, self.task.eps_rho
        while True:
            while br.rho2 - br.rho1 > eps_rho:
                strategy.step(self)
            rho1 = br.rho1
            if rho1 <= 0 or self.rechecks >= MAX_RECHECKS or self.recheck_boost < 1:
                break
            rc = self.run(rho1, "recheck", boost=self.recheck_boost,
                          seed_offset=RECHECK_SEED * (self.rechecks + 1))
            if br.is_safe(rc):
                break
            self.rechecks += 1
        status = strategy.name if br.rho2 - br.rho1 <= eps_rho else "recheck limit"
        rU = self.rU
        return self.result(strategy.rho_s(br), status, math.nan if rU is None else rU.zeta_star)
