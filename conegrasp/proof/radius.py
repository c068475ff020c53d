"""The largest radius the branching proves below an upper end (:func:`prove_radius`)."""

from __future__ import annotations

import dataclasses
import logging
import math
import time

from ..grasp import check_kappa, check_rho
from ..oracle import Oracle
from . import nguyen
from .branch import certify_regions
from .options import ProofOptions
from .results import RadiusProof

log = logging.getLogger(__name__)

FIRST_GAP = 0.02
""":func:`prove_radius` first tries this fraction below the upper end on grasps of three or
more contacts (the twist branching, on any surface), then bisects upwards."""

LOOK_PRODUCTS = 8
"""Two contacts: products the branching examines at the descent's first radius once Nguyen's
radius below it is proven (:meth:`_Attempts.nguyen_radius`), a look for a witness (the faceted
cone of ``tests/proof``: at the fourth; on the capsule of ``experiments/bench_plan.py`` some
come only after 20 to 30 products, which cost about as much as the rest of the proof)."""

TIGHTEN_SHARE = 0.3
"""The tightening attempts above the proven radius get this share of a regular attempt's time."""


def prove_radius(problem, kappa: float = 1.0, upper: float | None = None, *,
                 options: ProofOptions | None = None, ceiling: float | None = None,
                 **settings) -> RadiusProof:
    """The largest radius below ``upper`` at which :func:`certify_regions` proves force-closure.

    Tries ``upper·(1 − rel_tol)`` first (``upper·(1 − 0.02)`` on grasps of three or
    more contacts, where a proof costs more the closer it is to ρ^S, and on planes the cells it
    proves seed the attempts below), steps
    down when a proof fails (to a witness radius when the branching finds one below), then
    bisects between the largest proven and the smallest failed radius until they are within
    ``rel_tol`` of each other or ``time_limit`` is spent. With ``tighten`` it then branches
    at 1.005, 1.02 and 1.05 times the proven radius, where a witness at a piece centre
    lowers the upper end (``upper``) towards the proven one.

    Two contacts that Nguyen's condition applies to, where it does not hold at the first
    radius: the largest radius where it holds on the regions' pieces is found first, with no
    conic program, and proven; then a short look at the first radius (a witness there, or a
    proof, and the search goes on as before; else it ends at Nguyen's radius:
    :meth:`_Attempts.nguyen_radius`).

    Parameters
    ----------
    upper : float
        An upper end of ρ^S (the local Algorithm 2's ρ^S or witness radius).
    options : ProofOptions, optional
        ``time_limit`` (of the whole search, 60 s), ``rel_tol`` (2e-3), ``attempt_limit``,
        ``tighten``, and the branching's ``method``, ``max_products``, ``nguyen_first``; the
        same settings may be given as keywords.
    ceiling : float, optional
        A verified witness radius above ``upper`` (``rho_s_upper_certified`` when ``upper``
        is the local ρ^S): the tightening branches up to it, so a witness between the two
        lowers the upper end.
    """
    opts = ProofOptions.build(options, settings)
    rel_tol = opts.rel_tol
    kappa = check_kappa(kappa)
    upper = check_rho(upper, "upper")
    s = _Attempts(problem, kappa, upper, opts)
    pr0 = s.attempt(0.0)
    if not pr0.proven:
        return s.answer(None, None, 0.0 if s.witness else upper,
                        f"nominal grasp not proven: {pr0.reason}")
    s.best, s.best_proof = 0.0, pr0
    if upper <= 0:
        return s.answer(0.0, pr0, upper, "proven")
    stopped = s.nguyen_radius(rel_tol) if s.nguyen_two else False
    if stopped is True:                 # the look proved the first radius: no descent
        stopped = None
    elif stopped is False:
        stopped = s.descend(rel_tol)
    if stopped is not None:
        return stopped
    s.bisect(rel_tol)
    if s.best and s.best > 0 and opts.tighten:
        s.tighten(rel_tol, ceiling)
    status = "proven" if s.best and s.best > 0 else "only the nominal grasp proven"
    if s.left() <= 0:
        status += " (time limit)"
    return s.answer(s.best, s.best_proof, s.hi, status)


class _Attempts:
    """The radii :func:`prove_radius` tries, with what they taught: the largest proven, the
    smallest failed, the witness (which lowers the upper end ``hi``), the smallest plateau,
    and the twist cells each attempt proved (seeds for the attempts below it)."""

    def __init__(self, problem, kappa, upper, opts: ProofOptions):
        self.problem, self.kappa, self.opts = problem, kappa, opts
        self.t0, self.time_limit, self.attempt_limit = time.perf_counter(), opts.time_limit, \
            opts.attempt_limit
        self.oracle = Oracle(value=False)
        self.attempts, self.seeds = [], []
        self.best, self.best_proof, self.witness = None, None, None
        self.hi = self.fail = upper
        self.plateau = math.inf
        # plane regions of three or more contacts: one product, proven by the twist branching,
        # whose cells seed the attempts below
        self.seedable = problem.m >= 3 and all(getattr(sf, "kind", None) == "plane" or sf is None
                                               for sf in problem.surfaces)
        # two contacts that Nguyen's condition applies to: its radius first (nguyen_radius)
        mu, mu_s = problem.grasp.friction(kappa)
        self.nguyen_two = opts.nguyen_first and problem.m == 2 and \
            nguyen.applicable(problem.grasp.types, mu, mu_s)

    def left(self) -> float:
        return self.time_limit - (time.perf_counter() - self.t0)

    def answer(self, rho, proof, upper, status) -> RadiusProof:
        return RadiusProof(rho, proof, self.witness, upper, self.attempts, status,
                           time.perf_counter() - self.t0, self.plateau)

    def attempt(self, rho, cap_scale=1.0, max_products=None):
        # the first radius below the upper end gets half the time on seedable grasps: its
        # proven cells seed every attempt below it, so a failure there is not wasted
        first = len(self.attempts) == 1 and rho > 0 and self.seedable
        cap = self.attempt_limit if self.attempt_limit is not None else \
            max(0.5, self.time_limit / (2 if first else 6))
        budget = max(0.05, min(self.left(), cap * cap_scale))
        # cells proven at the smallest larger radius tried stay proven here
        above = [(r, parts) for r, parts in self.seeds if r >= rho and parts]
        seed = min(above, key=lambda x: x[0])[1] if above else None
        opts = dataclasses.replace(self.opts, time_limit=budget)
        if max_products is not None:
            opts = dataclasses.replace(opts, max_products=min(opts.max_products, max_products))
        pr = certify_regions(self.problem, rho, self.kappa, options=opts, oracle=self.oracle,
                             seed=seed)
        if pr.twist_parts:
            self.seeds.append((rho, pr.twist_parts))
        self.attempts.append((rho, pr.status))
        log.info("proof at rho = %.6g: %s (%s)", rho, pr.status, pr.reason)
        if pr.status == "not force-closure":
            if self.witness is None or pr.witness.displacement < self.witness.displacement:
                self.witness = pr.witness
            self.hi = min(self.hi, pr.witness.displacement)
        if not pr.proven:
            self.fail = min(self.fail, rho)
        if pr.plateau:
            self.plateau = min(self.plateau, rho)
        return pr

    def nguyen_radius(self, rel_tol):
        """Two contacts: the largest radius at which Nguyen's condition holds on the regions'
        pieces (:func:`.nguyen.region_margin`: no conic program, no split), bracketed to
        ``rel_tol`` by false position, then proven there by :func:`certify_regions` (every
        product a Nguyen leaf), and a look at the descent's first radius: the branching for
        :data:`LOOK_PRODUCTS` products (a witness at a piece centre is met within its first
        products when the local ρ^S lies above one).

        Returns the answer (Nguyen's radius) when the look met neither a witness nor a
        proof: the branching above Nguyen's radius (the affine policy, splitting the pieces
        near ρ^S) is not pursued, as on two pads it seldom proves more there and a full
        attempt ran to its time limit (``experiments/bench_plan.py``). True when the look
        proved the first radius (the descent is skipped; the bisection and the tightening
        run as usual); False when the usual search is to run: the condition holds at the
        first radius (its attempts are proven by the same leaves), or nowhere (the affine
        policy may prove what it does not), or the look met a witness (the descent goes on
        below it, as after a first attempt that meets one)."""
        top = self.hi * (1 - rel_tol)
        if not top > 0:
            return False
        got = nguyen.largest_radius(self.problem, top, self.kappa, rel_tol=rel_tol,
                                    deadline=self.t0 + self.time_limit,
                                    max_products=self.opts.max_products)
        # it holds at the first radius (its attempts are proven by the same leaves), or
        # nowhere, or does not apply: the usual search
        if got is None or got[2]:
            return False
        lo = got[0]
        if lo <= 0 or self.left() <= 0:
            return False
        pr = self.attempt(lo)
        if not pr.proven:
            return False
        self.best, self.best_proof = lo, pr
        # a short look at the descent's first radius: the branching meets a witness at a
        # piece centre within its first products when the local rho^S is above one (the
        # usual descent then goes on below that witness)
        look = self.attempt(top, max_products=LOOK_PRODUCTS)
        if look.status == "not force-closure":
            return False
        if look.proven:
            self.best, self.best_proof = top, look
            return True
        return self.answer(lo, pr, self.hi, "proven (Nguyen's condition; the branching above "
                           f"it looked at {LOOK_PRODUCTS} products)")

    def descend(self, rel_tol):
        """Just below the upper end first (on seedable grasps 2 % below: a proof costs more the
        closer it is, the twist cells shrink with the gap), stepping down on failures (fast:
        a failure at its time limit costs a whole attempt; the bisection comes back up).
        Returns the final answer when a region is unsupported."""
        many = self.problem.m >= 3        # the twist branching: cells shrink with the gap
        gap = max(rel_tol, FIRST_GAP) if many else rel_tol
        rho = self.hi * (1 - gap)
        steps = (0.95, 0.85, 0.6, 0.3, 0.1, 0.03) if many else \
            (0.99, 0.9, 0.6, 0.3, 0.1, 0.03)
        k = 0
        while self.left() > 0:
            pr = self.attempt(rho)
            if pr.status == "unsupported":
                return self.answer(0.0, self.best_proof, self.hi, f"unsupported: {pr.reason}")
            if pr.proven:
                self.best, self.best_proof = rho, pr
                return None
            if pr.status == "not force-closure":
                rho = self.hi * (1 - gap)
                if rho <= self.best:
                    return None
                continue
            if k >= len(steps):
                return None
            rho = self.hi * steps[k]
            k += 1
        return None

    def bisect(self, rel_tol):
        """Between the largest proven and the smallest failed radius."""
        while self.left() > 0 and self.best is not None:
            top = min(self.fail, self.hi)
            if top - self.best <= 1.01 * rel_tol * top:
                return
            rho = 0.5 * (self.best + top)
            pr = self.attempt(rho)
            if pr.proven:
                self.best, self.best_proof = rho, pr

    def tighten(self, rel_tol, ceiling):
        """Close the bracket from above: the branching just past the proven radius meets a
        witness at a piece or cell centre (its displacement lowers the upper end), up to the
        verified witness radius ``ceiling`` when one is known above ``hi``."""
        top_t = self.hi
        if ceiling is not None and ceiling > self.hi:
            top_t = min(ceiling, self.witness.displacement if self.witness is not None
                        else math.inf)
        for f in (1.005, 1.02, 1.05):
            rho = self.best * f
            if rho >= top_t * (1 - rel_tol) or self.left() <= 0:
                return
            pr = self.attempt(rho, TIGHTEN_SHARE)     # a short look
            if pr.proven:                     # (cells kept from the attempts above it)
                self.best, self.best_proof = rho, pr
            elif pr.status == "not force-closure":
                return
