"""Algorithm 2 (ρ^S for a given κ) and Algorithm 3 (the ρ^S–κ curve).

ζ*(ρ) from Algorithm 1 is continuous and non-decreasing in ρ on [0, ρ^U]
(Section 5), so ρ^S — the supremum of radii without loss of force-closure —
is the smallest root of ζ*(ρ) = 0. :func:`solve_problem2` follows the paper's
Algorithm 2 step by step (bisection with tolerance ε_ρ, returning the table of
loops as in Tables 1 and 2); ``root="secant"`` evaluates ζ* at a pair of radii
0.9 ε_ρ apart around the false-position estimate of the root, which brackets
the same ρ^S to the same width with far fewer evaluations of Algorithm 1
because ζ*(ρ) is nearly piecewise linear (falling back to bisection steps when
the estimate misses twice).

Each evaluation of Algorithm 1 inside the bisection is warm-started from the
worst twists found at the bracket ends, so fewer fresh starts are needed.

:func:`solve_problem3` runs Algorithm 2 over a list of κ, including κ = inf
(frictionless: the form-closure limit of Remark 4), and
:func:`critical_kappa` finds, with the certified fixed-contact oracle, the
reduction rate at which the nominal grasp itself stops being force-closure
(where ρ^S reaches 0).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError
from .grasp import check_kappa, check_rho
from .oracle import Oracle
from .problem import UncertainGrasp
from .search import Problem1Result, _progress, solve_problem1
from .threads import single_blas_thread
from .tolerances import DEFAULT, Tolerances


@dataclass
class Problem2Result:
    """ρ^S for one κ (Algorithm 2).

    Attributes
    ----------
    rho_s : float
        Supremum radius without loss of force-closure.
    iterations : list of dict
        One entry per loop: ``loop, rho1, rho2, rho, zeta_star, verdict`` (Tables 1, 2).
    rho_upper : float
        ρ^U used.
    eps_rho : float
    zeta0, zeta_upper : float
        ζ*(0) and ζ*(ρ^U).
    status : str
        ``"bisection"``, ``"secant"``, ``"not force-closure at rho = 0"`` or
        ``"force-closure up to rho^U"``.
    rho1, rho2 : float
        Final bracket (ζ*(ρ1) < 0 ≤ ζ*(ρ2)).
    witness : Problem1Result or None
        The verified non-force-closure result at ρ2 (proves ρ^S ≤ ρ2).
    """

    rho_s: float
    iterations: list
    rho_upper: float
    eps_rho: float
    kappa: float
    method: str
    zeta0: float
    zeta_upper: float
    status: str
    rho1: float
    rho2: float
    time: float
    evaluations: int
    witness: Problem1Result | None = None
    results: list = field(default_factory=list, repr=False)

    def __repr__(self) -> str:
        return (f"Problem2Result(rho_s={self.rho_s:.6g}, bracket=[{self.rho1:.6g}, {self.rho2:.6g}], "
                f"kappa={self.kappa:g}, status={self.status!r}, {len(self.iterations)} loops, "
                f"time={self.time:.3g} s)")


class _ZetaOfRho:
    """ζ*(ρ) by Algorithm 1, warm-started from earlier worst twists."""

    def __init__(self, problem, kappa, method, rng, tol, n_starts, n_starts_warm, progress):
        self.problem, self.kappa, self.method = problem, kappa, method
        self.rng = np.random.default_rng(rng)
        self.tol, self.progress = tol, progress
        self.n_starts, self.n_starts_warm = n_starts, n_starts_warm
        self.results: list[Problem1Result] = []

    def __call__(self, rho: float, fresh: bool = False) -> Problem1Result:
        warm = None
        n = self.n_starts
        if self.results and self.method in ("decoupled", "nlp", "sample") and not fresh:
            # worst twists at the two nearest radii and at rho = 0, plus fresh random starts
            near = sorted(self.results, key=lambda r: abs(r.rho - rho))[:2]
            warm = [r.twist for r in near] + [self.results[0].twist]
            n = len(warm) + self.n_starts_warm
        res = solve_problem1(self.problem, self.kappa, rho, method=self.method, n_starts=n,
                             rng=self.rng, warm=warm, tol=self.tol)
        self.results.append(res)
        _progress(f"  rho = {rho:.6f}: zeta* = {res.zeta_star:+.6e} ({res.verdict}, {res.time:.2f} s)",
             self.progress)
        return res


def _negative(res: Problem1Result, problem: UncertainGrasp, tol: Tolerances) -> bool:
    """ζ*(ρ) < 0 beyond round-off (the paper's test "ζ*(ρ) < 0"; ζ* = 0 is not force-closure)."""
    return res.zeta_star < -tol.zero_margin * problem.grasp.scale()


@single_blas_thread
def solve_problem2(problem: UncertainGrasp, kappa: float = 1.0, rho_upper: float | None = None,
                   eps_rho: float = 1e-4, *, method: str = "decoupled", root: str = "bisection",
                   rng=0, n_starts: int | None = None, n_starts_warm: int = 2,
                   tol: Tolerances = DEFAULT, progress: bool = False) -> Problem2Result:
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
        Algorithm-1 method (see :func:`conegrasp.search.solve_problem1`).
    root : {"bisection", "secant"}
        The paper's bisection, or the straddling false-position search.
    rng : seed or Generator
    n_starts, n_starts_warm : int
        Starts of the first evaluation; random starts added to the warm ones
        (worst twists at the nearest radii and at ρ = 0) in later evaluations.

    Returns
    -------
    Problem2Result
    """
    kappa = check_kappa(kappa)
    eps_rho = check_rho(eps_rho, "eps_rho")
    if eps_rho <= 0:
        raise InputError("eps_rho", "must be > 0")
    if root not in ("bisection", "secant"):
        raise InputError("root", f"unknown root finder {root!r} (expected bisection or secant)")
    ru_regular = problem.rho_upper_regular()
    if rho_upper is None:
        rho_upper = problem.default_rho_upper()
    rho_upper = check_rho(rho_upper, "rho_upper")
    if rho_upper > ru_regular * (1 + 1e-12) and not problem.allow_singular:
        raise InputError("rho_upper", f"{rho_upper:g} exceeds the regular bound rho^U = "
                         f"{ru_regular:.6g} of the contact surfaces")
    t0 = time.perf_counter()
    f = _ZetaOfRho(problem, kappa, method, rng, tol, n_starts, n_starts_warm, progress)
    _progress(f"Algorithm 2 ({root}, kappa = {kappa:g}, rho^U = {rho_upper:g}, eps = {eps_rho:g})",
         progress)
    r0 = f(0.0)
    common = dict(rho_upper=rho_upper, eps_rho=eps_rho, kappa=kappa, method=method)
    if not _negative(r0, problem, tol):
        return Problem2Result(0.0, [], zeta0=r0.zeta_star, zeta_upper=math.nan,
                              status="not force-closure at rho = 0", rho1=0.0, rho2=0.0,
                              time=time.perf_counter() - t0, evaluations=1, witness=r0,
                              results=f.results, **common)
    if rho_upper == 0:
        return Problem2Result(0.0, [], zeta0=r0.zeta_star, zeta_upper=r0.zeta_star,
                              status="force-closure up to rho^U", rho1=0.0, rho2=0.0,
                              time=time.perf_counter() - t0, evaluations=1, results=f.results,
                              **common)
    rU = f(rho_upper, fresh=True)
    if _negative(rU, problem, tol):
        return Problem2Result(rho_upper, [], zeta0=r0.zeta_star, zeta_upper=rU.zeta_star,
                              status="force-closure up to rho^U", rho1=rho_upper, rho2=rho_upper,
                              time=time.perf_counter() - t0, evaluations=2, results=f.results,
                              **common)
    rho1, rho2 = 0.0, rho_upper
    witness = rU
    iterations = []
    if root == "bisection":
        loop = 0
        while rho2 - rho1 > eps_rho:
            loop += 1
            rho = 0.5 * (rho1 + rho2)
            res = f(rho)
            iterations.append({"loop": loop, "rho1": rho1, "rho2": rho2, "rho": rho,
                               "zeta_star": res.zeta_star, "verdict": res.verdict})
            if _negative(res, problem, tol):
                rho1 = rho
            else:
                rho2, witness = rho, res
    else:
        loop = 0
        left = [(0.0, r0.zeta_star)]
        z2 = rU.zeta_star
        misses = 0
        while rho2 - rho1 > eps_rho:
            # secant through the two largest radii known to be force-closure (ζ* is smooth
            # there), else false position across the bracket; then probe s ± 0.45 ε
            if len(left) >= 2 and misses < 2:
                (ra, za), (rb, zb) = left[-2], left[-1]
                s = rb - zb * (rb - ra) / (zb - za) if zb != za else 0.5 * (rho1 + rho2)
            elif misses < 2:
                s = rho1 - left[-1][1] * (rho2 - rho1) / (z2 - left[-1][1])
            else:
                s = 0.5 * (rho1 + rho2)
            w = 0.45 * eps_rho
            lo = min(max(s - w, rho1 + 0.05 * eps_rho), rho2 - 2 * w)
            probes = [0.5 * (rho1 + rho2)] if misses >= 2 else [lo, lo + 2 * w]
            sides = set()
            for rho in probes:
                if not rho1 < rho < rho2:
                    continue
                loop += 1
                res = f(rho)
                iterations.append({"loop": loop, "rho1": rho1, "rho2": rho2, "rho": rho,
                                   "zeta_star": res.zeta_star, "verdict": res.verdict})
                if _negative(res, problem, tol):
                    rho1 = rho
                    left.append((rho, res.zeta_star))
                    sides.add("left")
                else:
                    rho2, z2, witness = rho, res.zeta_star, res
                    sides.add("right")
                    break
            misses = 0 if (len(sides) == 2 or len(probes) == 1) else misses + 1
    return Problem2Result(0.5 * (rho1 + rho2), iterations, zeta0=r0.zeta_star,
                          zeta_upper=rU.zeta_star, status=root, rho1=rho1, rho2=rho2,
                          time=time.perf_counter() - t0, evaluations=len(f.results),
                          witness=witness, results=f.results, **common)


@dataclass
class CurveResult:
    """The ρ^S–κ curve (Algorithm 3).

    Attributes
    ----------
    kappa : list of float
    rho_s : list of float
    per_kappa : list of Problem2Result
    form_closure : bool or None
        ρ^S(κ → ∞) > 0 (Remark 4): from the curve when κ = inf is on it, else from
        :func:`critical_kappa` when it was computed.
    critical_kappa : float or None
        κ at which the nominal grasp stops being force-closure (if computed).
    """

    kappa: list
    rho_s: list
    per_kappa: list
    time: float
    form_closure: bool | None = None
    critical_kappa: float | None = None

    def __repr__(self) -> str:
        pts = ", ".join(f"{k:g}: {r:.4g}" for k, r in zip(self.kappa, self.rho_s))
        ck = "None" if self.critical_kappa is None else f"{self.critical_kappa:.6g}"
        return (f"CurveResult(rho_s={{{pts}}}, form_closure={self.form_closure}, "
                f"critical_kappa={ck}, time={self.time:.3g} s)")


@single_blas_thread
def solve_problem3(problem: UncertainGrasp, kappas, rho_upper: float | None = None,
                   eps_rho: float = 1e-4, *, method: str = "decoupled", root: str = "bisection",
                   rng=0, with_critical: bool = True, tol: Tolerances = DEFAULT,
                   progress: bool = False) -> CurveResult:
    """Algorithm 3: ρ^S at each κ of ``kappas`` (``inf`` allowed).

    Parameters
    ----------
    kappas : sequence of float
        Reduction rates, each ≥ 1.
    with_critical : bool
        Also compute :func:`critical_kappa` (as ``conegrasp curve`` does; a few
        fixed-contact oracle calls).
    """
    ks = [check_kappa(k, f"kappa[{i}]") for i, k in enumerate(kappas)]
    if not ks:
        raise InputError("kappa", "give at least one value")
    t0 = time.perf_counter()
    out = []
    for i, k in enumerate(ks):
        _progress(f"Algorithm 3: kappa {i + 1}/{len(ks)} = {k:g}", progress)
        out.append(solve_problem2(problem, k, rho_upper, eps_rho, method=method, root=root,
                                  rng=rng, tol=tol, progress=progress))
    fc = None
    if any(math.isinf(k) for k in ks):
        fc = [r for k, r in zip(ks, out) if math.isinf(k)][0].rho_s > 0
    crit = critical_kappa(problem, tol=tol) if with_critical else None
    if fc is None and crit is not None:
        # ρ^S(∞) > 0 exactly when the frictionless nominal grasp is force-closure (Remark 4)
        fc = math.isinf(crit)
    return CurveResult(ks, [r.rho_s for r in out], out, time.perf_counter() - t0, fc, crit)


def critical_kappa(problem: UncertainGrasp, *, kappa_max: float = 1e8, rel_tol: float = 1e-9,
                   tol: Tolerances = DEFAULT) -> float:
    """κ at which the nominal grasp stops being force-closure (ρ^S reaches 0).

    Force-closure is monotone in κ (a smaller friction cone is contained in the
    larger one), so bisection on log κ with the certified fixed-contact
    oracle finds the threshold. Returns 1.0 if the grasp is not force-closure
    at κ = 1 and ``inf`` if it is force-closure without friction
    (form-closure).
    """
    oracle = Oracle(tol=tol, value=False)
    g = problem.grasp

    def fc(k):
        return oracle.test(g, k).force_closure is True

    if not fc(1.0):
        return 1.0
    if fc(math.inf):
        return math.inf
    lo, hi = 1.0, 2.0
    while fc(hi):
        lo, hi = hi, hi * 2
        if hi > kappa_max:
            return math.inf
    while hi / lo - 1 > rel_tol:
        mid = math.sqrt(lo * hi)
        if fc(mid):
            lo = mid
        else:
            hi = mid
    return math.sqrt(lo * hi)
