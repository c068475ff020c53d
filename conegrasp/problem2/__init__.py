"""Algorithm 2 (ρ^S for a given κ) and Algorithm 3 (the ρ^S–κ curve).

ζ*(ρ) from Algorithm 1 is continuous and non-decreasing in ρ on [0, ρ^U]
(Section 5), so ρ^S — the supremum of radii without loss of force-closure —
is the smallest root of ζ*(ρ) = 0. :func:`solve_problem2` follows the paper's
Algorithm 2 step by step (bisection with tolerance ε_ρ, returning the table of
loops as in Tables 1 and 2); ``root="secant"`` probes one radius at a time, 0.45 ε_ρ
below an estimate of the root from straight lines through the answers on
either side (:meth:`Bracket.estimate <conegrasp.problem2.bracket.Bracket.estimate>`), so that the next probe, 0.9 ε_ρ
above, closes the bracket: the same ρ^S to the same width with far fewer
evaluations of Algorithm 1, because ζ*(ρ) is nearly piecewise linear (a
bisection step where the lines disagree, as at a jump of ζ*(ρ) on a mesh, or
after two misses).

Safety comes first. Only a force-closure answer moves ρ1; an undecided
answer counts on the unsafe side, like a not-force-closure one. Each
evaluation of Algorithm 1 runs the same cold starts as a plain ``check`` with
the worst twists of the nearest radii *added*, and re-evaluates every
placement found at smaller radii (regions are nested in ρ), so a verified
witness is never lost at a larger radius (with ``n_starts_probe``, the batch's
quick steering, a probe next to an evaluated radius runs fewer cold starts and
no NLP polish: its answer only steers). The final ρ1 is re-checked by a cold
search with more starts and another seed, polished, plus every start of the
plain check not yet run there; ``rho_s_upper_certified`` is the smallest
displacement of a verified not-force-closure placement, and ρ^S never exceeds it.

:func:`solve_problem3` runs Algorithm 2 over a list of κ, including κ = inf
(frictionless: the form-closure limit of Remark 4), and
:func:`critical_kappa` finds, with the certified fixed-contact oracle, the
reduction rate at which the nominal grasp itself stops being force-closure
(where ρ^S reaches 0).

==================  =====================================================================
module              what it holds
==================  =====================================================================
:mod:`.front`       :func:`solve_problem2`: the settings checked once, the root finder chosen
:mod:`.local`       the local bracket search (:func:`~.local.bracket_search`): ζ*(ρ) at the
                    probes, the upper end, the re-checks of the final ρ1
:mod:`.strategies`  where the probes go: :class:`~.strategies.Bisection`,
                    :class:`~.strategies.Secant`
:mod:`.bracket`     the bracket [ρ1, ρ2] the answers imply, and the secant lines through them
:mod:`.zeta`        ζ*(ρ) by Algorithm 1 with warm twists and seed placements
:mod:`.global_`     ``root="certified"``: the proven bracket by SCIP sign decisions
:mod:`.certify`     :func:`certify_result`: a proof of the lower end over whole regions;
                    :func:`bracket_two`: two soft contacts' ρ^S by a proof and a witness
:mod:`.result`      :class:`Problem2Result`, :class:`Problem2Verification`
:mod:`.curve`       Algorithm 3 (:func:`solve_problem3`), :func:`critical_kappa`
:mod:`.dataset`     the dataset scores' variants: :func:`growing_problem2`,
                    :func:`minimum_friction`
==================  =====================================================================
"""
from __future__ import annotations

from .bracket import Bracket
from .certify import bracket_two, certify_result
from .curve import (KAPPA_RESOLUTION_FACTOR, CurveResult, critical_kappa, kappa_resolution,
                    log_bisect, solve_problem3)
from .dataset import (MU_MIN_MAX_SCALE, MU_MIN_REL_TOL, PROBE_STARTS, growing_problem2,
                      minimum_friction, rho_upper_cap, scaled_grasp, two_contact_mu_hint)
from .front import solve_problem2
from .global_ import LOCAL_EPS, PROOF_TIME_LIMIT, solve_problem2_global
from .local import MAX_RECHECKS, LocalTask, bracket_search
from .result import Problem2Result, Problem2Verification
from .strategies import DEFER_UPPER, ROOTS, STRATEGIES, Bisection, Secant
from .zeta import PROBE_NEAR, ZetaOfRho

__all__ = [
    "solve_problem2", "solve_problem2_global", "certify_result", "bracket_two", "solve_problem3",
    "critical_kappa", "kappa_resolution", "log_bisect", "growing_problem2", "rho_upper_cap",
    "minimum_friction",
    "two_contact_mu_hint", "scaled_grasp", "Problem2Result", "Problem2Verification",
    "CurveResult", "Bracket", "ZetaOfRho", "LocalTask", "bracket_search", "Bisection", "Secant",
    "STRATEGIES", "ROOTS", "DEFER_UPPER", "MAX_RECHECKS", "PROBE_NEAR", "LOCAL_EPS",
    "PROOF_TIME_LIMIT", "KAPPA_RESOLUTION_FACTOR", "PROBE_STARTS", "MU_MIN_REL_TOL",
    "MU_MIN_MAX_SCALE",
]
