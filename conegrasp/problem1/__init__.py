"""Problem 1 (Algorithm 1): is the grasp force-closure for every placement in the regions?

    ζ* = max  min_i ζ_i(u, r_i)   subject to  ‖u‖ = 1,  r_i ∈ R_i        (40)

One entry point, :func:`solve_problem1`, validates its arguments and hands
them, all of them, to the method named in :data:`METHODS`:

==============  ===========================================  ====================================
method          what it does                                 module
==============  ===========================================  ====================================
``decoupled``   block ascent: exact per-contact best          :mod:`conegrasp.problem1.local`
                placements, fixed-contact ζ* twists, NLP
                polish (default)
``nlp``         the paper's formulation (40) by multistart    :mod:`conegrasp.problem1.local`
                SLSQP with exact gradients
``sample``      region sampling with oracle checks, then      :mod:`conegrasp.problem1.sample`
                local refinement
``global``      certified bounds on ζ* by SCIP (searches the  :mod:`conegrasp.problem1.global_`
                whole regions: ``n_starts``, ``warm`` and
                ``seeds`` have no role; ``rng`` seeds the
                oracle and the witness polish)
==============  ===========================================  ====================================

Every method ends in :func:`conegrasp.problem1.result.confirm`, which states
the verdict by the one rule of :mod:`conegrasp.verdict`, and returns the one
result type :class:`~conegrasp.problem1.result.Problem1Result`.
"""

from __future__ import annotations

from ..errors import InputError
from ..grasp import check_kappa, check_rho
from ..numerics import DEFAULT, Tolerances, single_blas_thread
from ..oracle import OracleResult
from ..oracle.build import history_free
from ..options import SearchOptions
from ..uncertain import UncertainGrasp
from .global_ import DEFAULT_TIME_LIMIT, solve_problem1_global
from .local import solve_local
from .result import Problem1Result, Problem1Verification, Seed, confirm, nominal_oracle
from .sample import solve_problem1_sample

__all__ = ["METHODS", "Problem1Result", "Problem1Verification", "Seed", "solve_problem1",
           "nominal_oracle", "confirm"]


def _decoupled(problem, kappa, rho, **kw):
    return solve_local(problem, kappa, rho, method="decoupled", **kw)


def _nlp(problem, kappa, rho, **kw):
    return solve_local(problem, kappa, rho, method="nlp", **kw)


def _sample(problem, kappa, rho, *, n_starts=None, time_limit=None, nominal=None, polish=True,
            **kw):
    return solve_problem1_sample(problem, kappa, rho, nominal=nominal, **kw)


def _global(problem, kappa, rho, *, n_starts=None, warm=None, seeds=None, time_limit=None,
            nominal=None, zeta_bracket=False, polish=True, **kw):
    # SCIP searches the whole regions: starts, warm twists and seeds have no role there
    return solve_problem1_global(problem, kappa, rho, time_limit=DEFAULT_TIME_LIMIT
                                 if time_limit is None else time_limit, **kw)


#: Algorithm-1 methods: name → function(problem, kappa, rho, **settings)
METHODS = {"decoupled": _decoupled, "nlp": _nlp, "sample": _sample, "global": _global}


@single_blas_thread
@history_free
def solve_problem1(problem: UncertainGrasp, kappa: float = 1.0, rho: float = 0.0, *,
                   method: str = "decoupled", n_starts: int | None = None, rng=0,
                   warm: list | None = None, seeds: list | None = None,
                   tol: Tolerances = DEFAULT, progress: bool = False,
                   time_limit: float | None = None, nominal: OracleResult | None = None,
                   zeta_bracket: bool = False, polish: bool = True,
                   options: SearchOptions | None = None) -> Problem1Result:
    """Algorithm 1: is the grasp force-closure for every placement within ρ?

    Parameters
    ----------
    problem : UncertainGrasp
    kappa : float
        Friction reduction rate κ ≥ 1 (``inf``: frictionless).
    rho : float
        Region radius ρ ≥ 0 (length units).
    method : {"decoupled", "nlp", "sample", "global"}
        See :data:`METHODS` (the table in the module docstring).
    n_starts : int, optional
        Cold local searches (default 8 for ``decoupled``, 24 for ``nlp``);
        the first starts from the nominal grasp's fixed-contact ζ* twist.
    rng : numpy.random.Generator or int
        Seeds the random starts (and the oracle's extra starts).
    warm : list of (6,) float, optional
        Extra twists to start from (e.g. from a neighbouring ρ); added to the
        cold starts, never replacing them.
    seeds : list of Seed or Problem1Result, optional
        Placements found earlier; those inside the regions of radius ρ are
        evaluated as candidates (so a witness found at a smaller radius is
        kept; the oracle maximises over u at each of them).
    tol : Tolerances
    progress : bool
        Print one line per start on stderr.
    time_limit : float, optional
        Seconds for ``method="global"`` (SCIP; default
        :data:`~conegrasp.problem1.global_.DEFAULT_TIME_LIMIT`).
    nominal : OracleResult, optional
        :func:`nominal_oracle` of this problem and κ, if at hand (saves its solve).
    zeta_bracket : bool
        With every contact fixed (ρ = 0) and a force-closure answer, tighten ``zeta_upper``
        to a certified bracket of ζ* (:func:`conegrasp.oracle.zeta_star_bracket`, up to
        about 2 s; ``extra["zeta_bracket"]`` says how tight). ``conegrasp check`` sets it.
    polish : bool
        ``decoupled`` only: polish the best start by the joint NLP (default). False
        skips it, for a quick answer that only steers a search (the probes of
        Algorithm 2's secant search; a witness found is verified all the same).
    options : SearchOptions, optional
        ``n_starts``, ``rng``, ``tol``, ``progress``, ``time_limit`` and ``polish`` as one
        value (then leave those keywords at their defaults).

    Returns
    -------
    Problem1Result
        Its ζ* is never below ζ* of the nominal placement nor below any seed
        inside the regions. See :mod:`conegrasp.verdict` for the verdict rule.
    """
    kappa = check_kappa(kappa)
    rho = check_rho(rho)
    if method not in METHODS:
        raise InputError("method", f"unknown method {method!r} (expected one of {', '.join(METHODS)})")
    o = SearchOptions.resolve(options, n_starts=n_starts, rng=rng, tol=tol, progress=progress,
                              time_limit=time_limit, polish=polish)
    seeds = [s if isinstance(s, Seed) else Seed.of(s) for s in (seeds or [])]
    return METHODS[method](problem, kappa, rho, n_starts=o.n_starts, rng=o.rng, warm=warm,
                           seeds=seeds, tol=o.tol, progress=o.progress, time_limit=o.time_limit,
                           nominal=nominal, zeta_bracket=zeta_bracket, polish=o.polish)
