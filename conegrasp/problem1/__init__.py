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
from .global_ import solve_problem1_global
from .local import solve_local
from .result import Problem1Result, Problem1Verification, Seed, confirm, nominal_oracle
from .sample import sample_search
from .task import Problem1Task

__all__ = ["METHODS", "Problem1Result", "Problem1Verification", "Problem1Task", "Seed",
           "solve_problem1", "nominal_oracle", "confirm"]


def _decoupled(task: Problem1Task) -> Problem1Result:
    return solve_local(task, "decoupled")


def _nlp(task: Problem1Task) -> Problem1Result:
    return solve_local(task, "nlp")


def _sample(task: Problem1Task) -> Problem1Result:
    return sample_search(task)


def _global(task: Problem1Task) -> Problem1Result:
    # SCIP searches the whole regions: starts, warm twists and seeds have no role there
    return solve_problem1_global(task.problem, task.kappa, task.rho, options=task.options)


#: Algorithm-1 methods: name → function(task) (a :class:`~.task.Problem1Task`)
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
        One progress line per start (:func:`conegrasp.numerics.say`: a log record of
        the method's module; on stderr where logging is not set up).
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
    task = Problem1Task(problem, kappa, rho, o, warm, seeds, nominal, bool(zeta_bracket))
    return METHODS[method](task)
