"""The variants of Algorithms 2 and 3 that a dataset's scores use (:mod:`conegrasp.batch`):
ρ^S with a growing ρ^U (:func:`growing_problem2`) and the smallest friction at which the
nominal grasp is force-closure (:func:`minimum_friction`, with the two-contact guess
:func:`two_contact_mu_hint`)."""

from __future__ import annotations

import math

import numpy as np

from ..cones.models import Contact
from ..grasp import Grasp
from ..numerics import DEFAULT
from ..oracle import Oracle
from ..uncertain import UncertainGrasp
from .curve import critical_kappa, log_bisect
from .front import solve_problem2

PROBE_STARTS = 2
"""Cold starts of a probe of the batch's secant search next to an evaluated radius
(``n_starts_probe`` of :func:`~conegrasp.problem2.solve_problem2`; a full evaluation runs 8):
the final ρ1 is re-checked with 24 cold starts of another seed plus the remaining 6."""

MU_MIN_REL_TOL = 1e-4
"""Relative accuracy of ``mu_min`` (bracket width of the certified search)."""

MU_MIN_MAX_SCALE = 1e6
"""Friction scale-up beyond which a grasp counts as never force-closure (mu_min = inf)."""


def rho_upper_cap(problem, rho_cap: float | None = None) -> float:
    """The largest ρ^U a dataset's ρ^S search uses: the contacts' regular bound (unless the
    problem allows singular regions), at most ``rho_cap``; the problem's default ρ^U when
    neither is finite."""
    ru_max = math.inf if problem.allow_singular else problem.rho_upper_regular()
    if rho_cap is not None:
        ru_max = min(ru_max, rho_cap)
    if not math.isfinite(ru_max):
        ru_max = problem.default_rho_upper()
    return ru_max


def growing_problem2(problem, kappa: float = 1.0, *, rho_cap: float | None = None,
                     rho_start: float | None = None, eps_rho: float | None = None,
                     eps_rel: float = 0.01, n_starts_probe: int | None = PROBE_STARTS,
                     prior: list | None = None):
    """Algorithm 2 with a growing ρ^U: ρ^S below a small radius costs small regions.

    Runs :func:`~conegrasp.problem2.solve_problem2` (secant root) with ρ^U =
    ``rho_start``, 4·``rho_start``, ... (never past ``rho_cap`` nor the
    regular bound of the contacts) until the grasp is not force-closure at
    ρ^U, so that the regions searched stay near the size of ρ^S; ρ^S ≥ the
    final ρ^U is reported as ``force-closure up to rho^U``. Each run takes
    every Algorithm-1 result of the runs before it (``prior``): ρ = 0 and the
    smaller ρ^U are not evaluated again, and their answers, twists and
    placements join the bracket and the warm starts.

    Parameters
    ----------
    eps_rho : float, optional
        ε_ρ; default ``eps_rel`` × the final ρ^U.
    n_starts_probe : int, optional
        Cold starts of a secant probe next to an evaluated radius (default
        :data:`PROBE_STARTS`; None: the full cold set).
    prior : list of Problem1Result, optional
        Algorithm-1 answers already at hand (e.g. :func:`~conegrasp.problem2.bracket_two`'s
        search above Nguyen's radius): they join the first run's bracket and warm starts.

    Returns
    -------
    (Problem2Result, int)
        The last run and the Algorithm-1 evaluations of all runs.
    """
    ru_max = rho_upper_cap(problem, rho_cap)
    r = ru_max if rho_start is None else min(rho_start, ru_max)
    evals = 0
    prior = list(prior or [])
    while True:
        eps = eps_rho if eps_rho is not None else max(eps_rel * r, 1e-12)
        # a force-closure answer at a ρ^U below the cap is not kept (ρ^U grows), so it is not
        # re-checked; the run that ends the search re-checks its answer
        res = solve_problem2(problem, kappa, rho_upper=r, eps_rho=min(eps, r) if r > 0 else eps,
                             root="secant", recheck_upper=r >= ru_max,
                             n_starts_probe=n_starts_probe, prior=prior)
        evals += int(res.evaluations)
        if res.status != "force-closure up to rho^U" or r >= ru_max:
            return res, evals
        prior = res.results
        r = min(4.0 * r, ru_max)


def two_contact_mu_hint(positions, normals) -> float:
    """max_i tan θ_i for two contacts: θ_i between n_i and the line to the other contact.

    Two contacts squeezing along the line that joins them are force-closure
    when that line lies inside both friction cones (μ above this value, inf if
    a normal points away from the other contact) and soft contacts can resist
    the rotation about it. Torsion about normals not aligned with the line can
    let soft contacts hold a little below it, so this is only a guess that the
    oracle then certifies or rejects (:func:`minimum_friction`).
    """
    p, n = np.asarray(positions, float), np.asarray(normals, float)
    d = p[1] - p[0]
    L = float(np.linalg.norm(d))
    if L == 0:
        return math.inf
    d /= L
    out = 0.0
    for c in (float(n[0] @ d), float(-n[1] @ d)):
        if c <= 0:
            return math.inf
        out = max(out, math.sqrt(max(0.0, 1.0 - c * c)) / c)
    return out


def scaled_grasp(grasp: Grasp, s: float) -> Grasp:
    """The grasp with every μ and μ_s scaled by ``s``."""
    return Grasp(tuple(Contact(c.type, c.position, c.normal, c.mu * s, c.mu_s * s, name=c.name)
                       for c in grasp.contacts), grasp.name)


def minimum_friction(grasp, *, hint: float | None = None, rel_tol: float = MU_MIN_REL_TOL,
                     tol=None) -> float:
    """Smallest μ (of the contact with the largest μ0, all μ, μ_s scaled together)
    at which the fixed grasp is force-closure.

    Parameters
    ----------
    grasp : Grasp
    hint : float, optional
        A guess (e.g. :func:`two_contact_mu_hint`); accepted only if the oracle
        certifies force-closure at hint·(1 + rel_tol) and finds none at
        hint·(1 − rel_tol). When the grasp is force-closure below it, the
        threshold is bracketed by steps down from it and bisected (force-closure
        is monotone in the friction scale); without a usable guess,
        :func:`~conegrasp.problem2.critical_kappa` does the search.
    rel_tol : float
        Relative accuracy.

    Returns
    -------
    float
        μ_min (0 for form-closure, inf if never force-closure up to
        :data:`MU_MIN_MAX_SCALE` × μ0).
    """
    tol = DEFAULT if tol is None else tol
    oracle = Oracle(tol=tol, value=False)
    mu_ref = max(c.mu for c in grasp.contacts)
    if mu_ref <= 0:
        return 0.0 if oracle.certifies_closure(grasp, 1.0) else math.inf

    def fc(s):
        return oracle.certifies_closure(scaled_grasp(grasp, s), 1.0)

    s = 1.0
    if hint is not None and math.isfinite(hint) and hint > 0:
        s_hint = hint / mu_ref
        if fc(s_hint * (1 + rel_tol)):
            hi = s_hint * (1 - rel_tol)
            if not fc(hi):
                return float(hint)
            # force-closure below the guess (soft contacts' torsion helps a little): step down
            # by growing factors to a scale that is not, then bisect that bracket in log s
            step, lo = 4 * rel_tol, None
            while step < 0.5:
                cand = s_hint * (1 - step)
                if not fc(cand):
                    lo = cand
                    break
                hi, step = cand, 4 * step
            if lo is not None:
                return mu_ref * log_bisect(fc, lo, hi, rel_tol, at_lo=False)
            s = hi
    while not fc(s):
        s *= 8.0
        if s > MU_MIN_MAX_SCALE:
            return math.inf
    kc = critical_kappa(UncertainGrasp(scaled_grasp(grasp, s)), rel_tol=rel_tol, tol=tol)
    return 0.0 if math.isinf(kc) else mu_ref * s / kc
