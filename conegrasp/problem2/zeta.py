"""ζ*(ρ) by Algorithm 1, as Algorithm 2 evaluates it: the same cold starts at every radius,
the worst twists of the nearest radii added, every placement found before re-evaluated."""

from __future__ import annotations

import logging

import numpy as np

from ..numerics import say
from ..options import SearchOptions
from ..problem1 import Problem1Result, Seed, nominal_oracle, solve_problem1
from ..problem1.local import default_starts
from ..problem1.placement import cold_set
from ..uncertain import UncertainGrasp
from ..verdict import Verdict

log = logging.getLogger(__name__)


class ZetaOfRho:
    """ζ*(ρ) by Algorithm 1.

    ``options`` gives the seed, the cold and warm starts, the probes' starts, the
    tolerances and the progress lines (:class:`~conegrasp.options.SearchOptions`).

    Every evaluation runs the cold starts of a plain ``check`` (same seed) with
    the worst twists of the nearest radii *added*, and evaluates every earlier
    placement that lies in the current regions (:class:`~conegrasp.problem1.local.Seed`),
    so a witness is never lost at a larger radius.

    *Quick steering* (``n_starts_probe`` set, as the batch does): a probe of the
    root search (``probe=True``) runs only the first ``n_starts_probe`` of those
    cold starts when an earlier radius lies within :data:`PROBE_NEAR` of it (its
    worst twist is then among the warm starts), and no evaluation but the
    re-checks runs the NLP polish (on mesh regions it seldom moves ζ*). Such
    answers only steer the search: the final ρ1 is re-checked, polished, with the
    boosted cold set plus every cold start of the plain check not yet run at it,
    and any witness found anywhere is verified and kept.
    """

    def __init__(self, problem: UncertainGrasp, kappa: float, method: str,
                 options: SearchOptions, prior=()):
        self.problem, self.kappa, self.method = problem, kappa, method
        rng = options.rng
        if isinstance(rng, (int, np.integer)):
            self.seed = int(rng)
        else:  # a Generator: one integer seed, reused by every cold set
            self.seed = int(np.random.default_rng(rng).integers(2 ** 31))
        self.tol, self.progress = options.tol, options.progress
        self.n_starts, self.n_starts_warm = options.n_starts, options.n_starts_warm
        self.n_starts_probe = options.n_starts_probe
        self.results: list[Problem1Result] = list(prior)
        self.n_prior = len(self.results)
        #: radius -> how many of the plain check's cold starts (this seed) have run there
        self.cold_run: dict[float, int] = {}
        self.nominal = nominal_oracle(problem, kappa, self.tol) if method != "global" else None

    @property
    def evaluations(self) -> int:
        """Algorithm-1 runs made here (the prior results not counted)."""
        return len(self.results) - self.n_prior

    @property
    def plain_starts(self) -> int:
        """Cold starts of a plain ``check`` (Algorithm 1's default when ``n_starts`` is None)."""
        return self.n_starts or default_starts(self.method)

    def cold_twists(self, n: int) -> list:
        """The first ``n`` cold starts of a plain check with this seed, as
        :func:`~conegrasp.problem1.placement.cold_starts` draws them."""
        return cold_set(self.problem.grasp, n, np.random.default_rng(self.seed),
                        self.nominal.twist)

    def __call__(self, rho: float, boost: int = 1, seed_offset: int = 0,
                 probe: bool = False) -> Problem1Result:
        warm = None
        if self.results and self.n_starts_warm > 0:
            near = sorted(self.results, key=lambda r: abs(r.rho - rho))[:self.n_starts_warm]
            warm = [r.twist for r in near] + [self.results[0].twist]
        seeds = [Seed.of(r) for r in self.results
                 if r.rho <= rho or r.verdict is Verdict.NOT_FORCE_CLOSURE]
        n = self.n_starts
        # quick steering (n_starts_probe set): only the re-checks run the NLP polish
        polish = boost > 1 or self.n_starts_probe is None
        local = self.method in ("decoupled", "nlp")
        if boost > 1:
            n = boost * self.plain_starts
            done = self.cold_run.get(rho, 0)
            if local and done < self.plain_starts:
                # the plain check's starts that a probe left out at this radius
                warm = (warm or []) + self.cold_twists(self.plain_starts)[done:]
        elif (probe and local and self.n_starts_probe is not None
              and self.n_starts_probe < self.plain_starts
              and any(0 < abs(r.rho - rho) <= PROBE_NEAR * rho for r in self.results)):
            n = self.n_starts_probe
        res = solve_problem1(self.problem, self.kappa, rho, method=self.method, n_starts=n,
                             rng=self.seed + seed_offset, warm=warm, seeds=seeds, tol=self.tol,
                             nominal=self.nominal, polish=polish)
        if seed_offset == 0 and boost == 1:
            self.cold_run[rho] = max(self.cold_run.get(rho, 0), n or self.plain_starts)
        self.results.append(res)
        say(log, f"  rho = {rho:.6f}: zeta* = {res.zeta_star:+.6e} ({res.verdict}, {res.time:.2f} s)",
                  self.progress)
        return res


#: a probe of the root search runs fewer cold starts when an earlier radius lies within this
#: fraction of it (see :class:`ZetaOfRho`)
PROBE_NEAR = 0.5
