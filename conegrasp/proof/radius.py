"""The largest radius the branching proves below an upper end (:func:`prove_radius`)."""

from __future__ import annotations

import logging
import math
import time

from ..grasp import check_kappa, check_rho
from ..oracle import Oracle
from .branch import certify_regions
from .results import RadiusProof

log = logging.getLogger(__name__)

FIRST_GAP = 0.02
""":func:`prove_radius` first tries this fraction below the upper end on plane grasps of three or
more contacts (the twist branching), then bisects upwards."""

TIGHTEN_SHARE = 0.3
"""The tightening attempts above the proven radius get this share of a regular attempt's time."""


def prove_radius(problem, kappa: float = 1.0, upper: float | None = None, *,
                 time_limit: float = 60.0, rel_tol: float = 2e-3,
                 attempt_limit: float | None = None, tighten: bool = True,
                 method: str = "auto", ceiling: float | None = None) -> RadiusProof:
    """The largest radius below ``upper`` at which :func:`certify_regions` proves force-closure.

    Tries ``upper·(1 − rel_tol)`` first (``upper·(1 − 0.02)`` on plane grasps of three or
    more contacts, where a proof costs more the closer it is to ρ^S and the cells it proves
    seed the attempts below), steps
    down when a proof fails (to a witness radius when the branching finds one below), then
    bisects between the largest proven and the smallest failed radius until they are within
    ``rel_tol`` of each other or ``time_limit`` is spent. With ``tighten`` it then branches
    at 1.005, 1.02 and 1.05 times the proven radius, where a witness at a piece centre
    lowers the upper end (``upper``) towards the proven one.

    Parameters
    ----------
    upper : float
        An upper end of ρ^S (the local Algorithm 2's ρ^S or witness radius).
    method : str
        The certificate of the products (:func:`certify_regions`).
    ceiling : float, optional
        A verified witness radius above ``upper`` (``rho_s_upper_certified`` when ``upper``
        is the local ρ^S): the tightening branches up to it, so a witness between the two
        lowers the upper end.
    """
    t0 = time.perf_counter()
    kappa = check_kappa(kappa)
    upper = check_rho(upper, "upper")
    oracle = Oracle(value=False)
    attempts = []
    best, best_proof, witness = None, None, None
    hi = upper
    fail = upper
    seeds = []
    plateau = math.inf
    # plane regions of three or more contacts: one product, proven by the twist branching,
    # whose cells seed the attempts below
    seedable = problem.m >= 3 and all(getattr(sf, "kind", None) == "plane" or sf is None
                                      for sf in problem.surfaces)

    def left():
        return time_limit - (time.perf_counter() - t0)

    def attempt(rho, cap_scale=1.0):
        nonlocal witness, hi, fail, plateau
        # the first radius below the upper end gets half the time: its proven cells seed
        # every attempt below it, so a failure there is not wasted
        first = len(attempts) == 1 and rho > 0 and seedable
        cap = attempt_limit if attempt_limit is not None else \
            max(0.5, time_limit / (2 if first else 6))
        cap *= cap_scale
        budget = max(0.05, min(left(), cap))
        # cells proven at the smallest larger radius tried stay proven here
        above = [(r, parts) for r, parts in seeds if r >= rho and parts]
        seed = min(above, key=lambda x: x[0])[1] if above else None
        pr = certify_regions(problem, rho, kappa, time_limit=budget, oracle=oracle, seed=seed,
                             method=method)
        if pr.twist_parts:
            seeds.append((rho, pr.twist_parts))
        attempts.append((rho, pr.status))
        log.info("proof at rho = %.6g: %s (%s)", rho, pr.status, pr.reason)
        if pr.status == "not force-closure":
            if witness is None or pr.witness.displacement < witness.displacement:
                witness = pr.witness
            hi = min(hi, pr.witness.displacement)
        if not pr.proven:
            fail = min(fail, rho)
        if pr.plateau:
            plateau = min(plateau, rho)
        return pr

    pr0 = attempt(0.0)
    if not pr0.proven:
        return RadiusProof(None, None, witness, 0.0 if witness else upper, attempts,
                           f"nominal grasp not proven: {pr0.reason}", time.perf_counter() - t0)
    best, best_proof = 0.0, pr0
    if upper <= 0:
        return RadiusProof(0.0, pr0, witness, upper, attempts, "proven", time.perf_counter() - t0)
    # first just below the upper end (a proof there costs more the closer it is: the twist
    # branching's cells shrink with the gap), then bisect upwards
    gap = max(rel_tol, FIRST_GAP) if seedable else rel_tol
    rho = hi * (1 - gap)
    # (failures that stop at their time limit cost a whole attempt each: step down fast, the
    # bisection brings the proven radius back up)
    steps = (0.95, 0.85, 0.6, 0.3, 0.1, 0.03) if seedable else (0.99, 0.9, 0.6, 0.3, 0.1, 0.03)
    k = 0
    while left() > 0:
        pr = attempt(rho)
        if pr.status == "unsupported":
            return RadiusProof(0.0, pr0, witness, hi, attempts, f"unsupported: {pr.reason}",
                               time.perf_counter() - t0)
        if pr.proven:
            best, best_proof = rho, pr
            break
        if pr.status == "not force-closure":
            rho = hi * (1 - gap)
            if rho <= best:
                break
            continue
        if k >= len(steps):
            break
        rho = hi * steps[k]
        k += 1
    # bisect between the largest proven and the smallest failed radius
    while left() > 0 and best is not None:
        top = min(fail, hi)
        if top - best <= 1.01 * rel_tol * top:
            break
        rho = 0.5 * (best + top)
        pr = attempt(rho)
        if pr.proven:
            best, best_proof = rho, pr
    # close the bracket from above: the branching just past the proven radius meets a
    # witness at a piece centre (its displacement lowers the upper end)
    if best and best > 0 and tighten:
        top_t = hi
        if ceiling is not None and ceiling > hi:      # up to the verified witness radius
            top_t = min(ceiling, witness.displacement if witness is not None else math.inf)
        for f in (1.005, 1.02, 1.05):
            rho = best * f
            if rho >= top_t * (1 - rel_tol) or left() <= 0:
                break
            # a short look: the witness, when there is one, sits at a piece centre or a cell
            # centre the first splits reach
            pr = attempt(rho, TIGHTEN_SHARE)
            if pr.proven:                     # (cells kept from the attempts above it)
                best, best_proof = rho, pr
            elif pr.status == "not force-closure":
                break
    status = "proven" if best and best > 0 else "only the nominal grasp proven"
    if left() <= 0:
        status += " (time limit)"
    return RadiusProof(best, best_proof, witness, hi, attempts, status, time.perf_counter() - t0,
                       plateau)
