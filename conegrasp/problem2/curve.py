"""Algorithm 3: the ρ^S–κ curve (:func:`solve_problem3`), and κ_crit, where the nominal grasp
itself stops being force-closure (:func:`critical_kappa`, with the certified oracle)."""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

from ..errors import InputError
from ..grasp import check_kappa
from ..numerics import DEFAULT, Tolerances, say, single_blas_thread
from ..oracle import Oracle
from ..options import EPS_RHO, SearchOptions
from ..oracle.build import history_free
from ..uncertain import UncertainGrasp
from .front import solve_problem2

log = logging.getLogger(__name__)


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
    method : str
        The Algorithm-1 method of every point.
    margin : float
        The quality margin δ of every point (0: the paper's ρ^S).
    """

    kappa: list
    rho_s: list
    per_kappa: list
    time: float
    form_closure: bool | None = None
    critical_kappa: float | None = None
    method: str = "decoupled"
    margin: float = 0.0
    problem: UncertainGrasp | None = field(default=None, repr=False, compare=False)

    def verify(self) -> list:
        """:meth:`Problem2Result.verify` of every point of the curve."""
        return [r.verify() for r in self.per_kappa]

    def to_dict(self, problem: UncertainGrasp | None = None) -> dict:
        """The JSON object of ``conegrasp curve --json``, JSON-ready (κ = ∞ as ``"inf"``):
        ``kappa``, ``rho_s``, ``form_closure``, ``critical_kappa`` with
        ``critical_kappa_resolved`` and ``kappa_resolution`` (:func:`kappa_resolution`),
        ``method``, ``margin``, ``time`` and ``per_kappa`` (each point's bracket, status,
        evaluations and time). Needs the problem (the result carries it)."""
        from ..jsonable import jsonable

        problem = self.problem if problem is None else problem
        if problem is None:
            raise ValueError("this result does not carry its problem: pass it")
        kres = kappa_resolution(problem)
        ck = self.critical_kappa
        return jsonable({
            "spec": problem.name, "kappa": self.kappa, "rho_s": self.rho_s,
            "form_closure": self.form_closure, "critical_kappa": ck,
            "critical_kappa_resolved": ck is None or math.isinf(ck) or ck <= kres,
            "kappa_resolution": kres, "method": self.method, "time": self.time,
            "margin": self.margin,
            "per_kappa": [{"kappa": r.kappa, "rho_s": r.rho_s, "rho1": r.rho1, "rho2": r.rho2,
                           "status": r.status, "evaluations": r.evaluations, "time": r.time}
                          for r in self.per_kappa]})

    def to_json(self, problem: UncertainGrasp | None = None, indent: int | None = 2) -> str:
        """:meth:`to_dict` as JSON text (what ``conegrasp curve --json`` prints)."""
        import json

        return json.dumps(self.to_dict(problem), indent=indent)

    def _repr_html_(self) -> str:
        from ..display import html_table

        rows = [(f"ρ^S(κ = {k:g})", r) for k, r in zip(self.kappa, self.rho_s)]
        return html_table("CurveResult", rows + [
            ("form-closure", self.form_closure), ("κ_crit", self.critical_kappa),
            ("method", self.method), ("time (s)", self.time)])

    def __repr__(self) -> str:
        pts = ", ".join(f"{k:g}: {r:.4g}" for k, r in zip(self.kappa, self.rho_s))
        ck = "None" if self.critical_kappa is None else f"{self.critical_kappa:.6g}"
        return (f"CurveResult(rho_s={{{pts}}}, form_closure={self.form_closure}, "
                f"critical_kappa={ck}, time={self.time:.3g} s)")


@single_blas_thread
@history_free
def solve_problem3(problem: UncertainGrasp, kappas, rho_upper: float | None = None,
                   eps_rho: float = EPS_RHO, *, method: str = "decoupled", root: str = "bisection",
                   rng=0, with_critical: bool = True, tol: Tolerances = DEFAULT,
                   progress: bool = False, margin: float = 0.0,
                   options: SearchOptions | None = None) -> CurveResult:
    """Algorithm 3: ρ^S at each κ of ``kappas`` (``inf`` allowed).

    Parameters
    ----------
    kappas : sequence of float
        Reduction rates, each ≥ 1.
    with_critical : bool
        Also compute :func:`critical_kappa` (as ``conegrasp curve`` does; a few
        fixed-contact oracle calls).
    options : SearchOptions, optional
        The settings of every point's search (:func:`~conegrasp.problem2.solve_problem2`), as
        one value (then leave ``rng``, ``tol`` and ``progress`` at their defaults).

    The other parameters are those of :func:`~conegrasp.problem2.solve_problem2`.
    """
    o = SearchOptions.resolve(options, rng=rng, tol=tol, progress=progress)
    ks = [check_kappa(k, f"kappa[{i}]") for i, k in enumerate(kappas)]
    if not ks:
        raise InputError("kappa", "give at least one value")
    t0 = time.perf_counter()
    out = []
    for i, k in enumerate(ks):
        say(log, f"Algorithm 3: kappa {i + 1}/{len(ks)} = {k:g}", o.progress)
        out.append(solve_problem2(problem, k, rho_upper, eps_rho, method=method, root=root,
                                  margin=margin, options=o))
    fc = None
    if any(math.isinf(k) for k in ks):
        fc = [r for k, r in zip(ks, out) if math.isinf(k)][0].rho_s > 0
    crit = critical_kappa(problem, tol=o.tol) if with_critical else None
    if fc is None and crit is not None:
        # ρ^S(∞) > 0 exactly when the frictionless nominal grasp is force-closure (Remark 4)
        fc = math.isinf(crit)
    return CurveResult(ks, [r.rho_s for r in out], out, time.perf_counter() - t0, fc, crit,
                       method=method, margin=margin, problem=problem)


#: κ_crit counts as resolved while the reduced friction μ0/κ_crit is at least this many times
#: the oracle's decision tolerance (``Tolerances.decision``, relative to the grasp's size): past
#: that, the friction left changes the closure margin by less than the solver can resolve and
#: a bisection on κ stops at a numerical artefact, not at a property of the grasp
KAPPA_RESOLUTION_FACTOR = 100.0


def kappa_resolution(problem: UncertainGrasp, tol: Tolerances = DEFAULT) -> float:
    """Largest κ_crit the certified oracle can resolve for this grasp.

    κ_crit is where the reduced friction μ0/κ stops sufficing; the oracle
    decides force-closure to ``Tolerances.decision`` relative to the grasp's
    size, so once the largest reduced friction coefficient (μ0, and μs0
    divided by the grasp's size) falls below :data:`KAPPA_RESOLUTION_FACTOR`
    times that tolerance the bisection on κ measures the solver, not the
    grasp. Returns inf for a frictionless grasp.
    """
    g = problem.grasp
    mu, mu_s = g.friction(1.0)
    f = max([0.0] + [float(x) for x in mu] + [float(x) / g.scale() for x in mu_s])
    if f <= 0:
        return math.inf
    return f / (KAPPA_RESOLUTION_FACTOR * tol.decision)


def log_bisect(holds, lo: float, hi: float, rel_tol: float, at_lo: bool | None = None) -> float:
    """Geometric bisection of a monotone predicate between lo < hi (both > 0).

    ``holds(lo)`` and ``holds(hi)`` must differ; the bracket is halved in log
    scale, keeping the two ends on their sides, until hi/lo − 1 ≤ rel_tol.
    ``at_lo`` is ``holds(lo)`` when the caller already knows it (saves a call).
    Returns the geometric midpoint of the final bracket.
    """
    if at_lo is None:
        at_lo = holds(lo)
    while hi / lo - 1 > rel_tol:
        mid = math.sqrt(lo * hi)
        if holds(mid) == at_lo:
            lo = mid
        else:
            hi = mid
    return math.sqrt(lo * hi)


@history_free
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

    def fc(k):  # only a certified force-closure counts (undecided is unsafe)
        return oracle.certifies_closure(g, k)

    if not fc(1.0):
        return 1.0
    if fc(math.inf):
        return math.inf
    lo, hi = 1.0, 2.0
    while fc(hi):
        lo, hi = hi, hi * 2
        if hi > kappa_max:
            return math.inf
    return log_bisect(fc, lo, hi, rel_tol, at_lo=True)
