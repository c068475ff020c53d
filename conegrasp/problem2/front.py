"""The front of Algorithm 2, :func:`solve_problem2`: its settings checked once, then the
local bracket search (:func:`~conegrasp.problem2.local.bracket_search`, bisection or secant)
or the certified bracket (:func:`~conegrasp.problem2.global_.solve_problem2_global`)."""

from __future__ import annotations

from ..errors import InputError
from ..numerics import DEFAULT, Tolerances, single_blas_thread
from ..options import EPS_RHO, SearchOptions
from ..oracle.build import history_free
from ..uncertain import UncertainGrasp
from ..validate import as_scalar
from .global_ import solve_problem2_global
from .local import LocalTask, bracket_search
from .result import Problem2Result
from .strategies import ROOTS

__all__ = ["ROOTS", "solve_problem2"]


@single_blas_thread
@history_free
def solve_problem2(problem: UncertainGrasp, kappa: float = 1.0, rho_upper: float | None = None,
                   eps_rho: float = EPS_RHO, *, method: str = "decoupled", root: str = "bisection",
                   rng=0, n_starts: int | None = None, n_starts_warm: int = 2,
                   recheck_boost: int = 3, recheck_upper: bool = True,
                   tol: Tolerances = DEFAULT, progress: bool = False,
                   margin: float = 0.0, n_starts_probe: int | None = None,
                   prior: list | None = None,
                   options: SearchOptions | None = None) -> Problem2Result:
    """Algorithm 2: ρ^S for a given κ.

    Parameters
    ----------
    problem : UncertainGrasp
    kappa : float
        κ ≥ 1 (``inf`` for frictionless).
    rho_upper : float, optional
        ρ^U; default :meth:`UncertainGrasp.default_rho_upper`.
    eps_rho : float
        Termination tolerance ε_ρ on the bracket width.
    method : str
        Algorithm-1 method (see :func:`conegrasp.problem1.solve_problem1`); ``"global"``
        means ``root="certified"``.
    root : {"bisection", "secant", "certified"}
        The paper's bisection, the straddling false-position search, or the
        certified bracket by SCIP sign decisions (:func:`~conegrasp.problem2.global_.solve_problem2_global`).
    rng : seed or Generator
        Seed of the cold starts (each evaluation uses the cold starts that
        ``check --seed`` would use).
    n_starts : int, optional
        Cold starts of each evaluation (Algorithm 1's default when None).
    n_starts_warm : int
        Worst twists of the nearest evaluated radii *added* to the cold starts.
    recheck_boost : int
        The final ρ1 (and a force-closure answer at ρ^U) is re-checked by a
        cold search with this many times the starts and another seed; if that
        refutes it, the search goes on below. 0 skips the re-check (used by the
        global method, which proves the lower end by other means).
    recheck_upper : bool
        Re-check a force-closure answer at ρ^U (with ``recheck_boost``). False
        for a caller that, on "force-closure up to rho^U", searches again with
        a larger ρ^U (the batch's growing ρ^U): the answer at this ρ^U is then
        not reported, and the final run re-checks its own.
    margin : float
        Quality margin δ ≥ 0 (units of ζ): ρ^S(δ) is the largest radius at which every
        placement keeps ζ* ≤ −δ (δ = 0, the default, is the paper's ρ^S). A radius is
        refuted by a verified placement whose ζ exceeds −δ (its twist and placement
        re-check in numpy). Not available with ``root="certified"``.
    n_starts_probe : int, optional
        Quick steering: cold starts of a probe of the secant search at a radius
        within :data:`~conegrasp.problem2.zeta.PROBE_NEAR` of an evaluated one (whose worst twist is a warm
        start); and only the re-checks run the NLP polish. None (default): every
        evaluation is a full one. These answers only steer the search: the
        final ρ1 is re-checked with the boosted cold set *and* every start of the
        full cold set not yet run there, and any witness a probe finds is kept.
    prior : list of Problem1Result, optional
        Algorithm-1 results of this problem and κ from an earlier run (the
        batch's growing ρ^U): those at radii ≤ ρ^U join the bracket, all of
        them give warm twists and seed placements, and ρ = 0 is not evaluated
        again when among them. ``evaluations`` counts only the new runs;
        ``results`` holds the prior ones too.
    options : SearchOptions, optional
        ``rng``, ``n_starts``, ``n_starts_warm``, ``n_starts_probe``, ``recheck_boost``,
        ``tol`` and ``progress`` as one value (then leave those keywords at their defaults).

    Returns
    -------
    Problem2Result
        Undecided radii count as unsafe; ``rho_s`` is never above
        ``rho_s_upper_certified``.
    """
    o = SearchOptions.resolve(options, rng=rng, n_starts=n_starts, n_starts_warm=n_starts_warm,
                              n_starts_probe=n_starts_probe, recheck_boost=recheck_boost,
                              tol=tol, progress=progress)
    margin = as_scalar(margin, "margin", minimum=0.0)
    if root == "certified" or method == "global":
        if margin > 0:
            raise InputError("margin", "a quality margin is not available with the certified "
                             "(global) root finder; use bisection or secant")
        return solve_problem2_global(problem, kappa, rho_upper, eps_rho, options=o)
    task = LocalTask(kappa, rho_upper, eps_rho, method=method, root=root, margin=margin,
                     recheck_upper=recheck_upper, prior=tuple(prior or ()))
    return bracket_search(problem, task.check(problem), o)
