"""The ``global`` method of Problem 1: certified bounds on ζ* over whole regions (SCIP).

The model and the solver run are in :mod:`.scip_model` and :mod:`.scip_run` (see there for what
each bound rests on). This module turns SCIP's answer into evidence: witnesses are
re-verified in numpy and by the fixed-contact oracle (:func:`verify_witness`), and
:func:`decide_sign` proves ζ*(κ, ρ) < 0 or exhibits a verified placement with ζ ≥ 0.

Problem 2 (ρ^S) is handled by :func:`conegrasp.problem2.solve_problem2` (``root="certified"``) through *sign
decisions* (:func:`decide_sign`): at each radius SCIP only needs to prove
ζ* < 0 (objective limit −2·pad, "infeasible" is the proof) or to exhibit a
placement with ζ ≥ 0 (stop at the first such solution), which is much faster
than closing the gap. The sign does not depend on how twists are normalised
or where the origin is, so sign decisions use a *balanced frame* (origin at
the contacts' centroid, lengths in units of :meth:`Grasp.scale`), in which
SCIP's proofs near ρ^S are much faster (``experiments/bench_global.py`` measures them). Nested regions make both answers monotone in ρ: a
proof at ρ covers every smaller radius (``rho_s_lower``), a witness at ρ
bounds ρ^S from above (``rho_s_upper_certified``).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np

from ..errors import SolverError
from ..grasp import check_kappa, check_rho
from ..numerics import DEFAULT, Tolerances, say
from ..oracle import Oracle
from ..options import SearchOptions
from .scip_model import (DEFAULT_TIME_LIMIT, SCIP_FEASTOL, SCIP_FEASTOL_CURVED_SIGN,
                         build_global_model, curved_kind, safety_margin)
from .scip_run import run_scip
from ..uncertain import UncertainGrasp
from .local import decoupled_local
from .placement import Evaluator
from ..verdict import Verdict
from .result import Problem1Result

log = logging.getLogger(__name__)


@dataclass
class Witness:
    """A placement and twist re-verified in numpy.

    Attributes
    ----------
    twist : (6,) float
        Unit twist u.
    params : list of (dim_i,) float
        Region parameters (inside the regions).
    placement, normals : (m, 3) float
    zeta : float
        min_i ζ_i(u, r) recomputed in numpy — a proven lower bound on ζ*.
    radius : float
        max_i ‖r_i − r0_i‖: the witness also lies in every region of this radius.
    oracle : OracleResult
        Fixed-contact oracle at the placement.
    non_force_closure : bool
        The oracle certified (and re-verified) that the placement is not force-closure.
    """

    twist: np.ndarray
    params: list
    placement: np.ndarray
    normals: np.ndarray
    zeta: float
    radius: float
    oracle: object
    non_force_closure: bool

    def as_result(self, problem: UncertainGrasp, kappa: float) -> Problem1Result:
        """The witness as the one Problem-1 result type (a certified not-force-closure
        answer at radius ``radius`` when ``non_force_closure``)."""
        fc = False if self.non_force_closure else None
        return Problem1Result(fc, self.non_force_closure, float(self.zeta), self.twist,
                              self.placement, self.normals, self.params, kappa, self.radius,
                              "global", self.oracle, zeta_lower=float(self.zeta),
                              extra={"source": "witness"}, problem=problem)


def _region_params(regions, ps):
    out = []
    for rg, p in zip(regions, ps):
        if rg.dim == 0:
            out.append(np.zeros(0))
        elif len(p) == 0:
            out.append(rg.initial())
        else:
            out.append(np.asarray(p, float))
    return out


def verify_witness(problem: UncertainGrasp, kappa: float, rho: float, u, ps, *,
                   tol: Tolerances = DEFAULT, polish: bool = True, rng=0) -> Witness:
    """Turn a candidate (u, p) into a verified lower bound on ζ*(κ, ρ).

    The twist is normalised and every p_i projected into its region; ζ is
    recomputed in numpy. With ``polish``, block ascent (per-contact exact
    placement for the twist, then the best twist for the placement) starts
    from u and is kept when it improves ζ. The fixed-contact oracle then
    tests the final placement.

    Parameters
    ----------
    u : (6,) float
    ps : list of (dim_i,) float
        Region parameters (empty lists for fixed contacts).

    Returns
    -------
    Witness
    """
    regions = problem.regions(rho)
    ev = Evaluator(problem, kappa, regions)
    u = np.asarray(u, float)
    u = u / np.linalg.norm(u)
    ps = [rg.pull_inside(p) for rg, p in zip(regions, _region_params(regions, ps))]
    z = float(np.min(ev.zetas(u, ps)))
    if polish:
        oracle = Oracle(tol=tol, value=False, rng=rng)
        u2, ps2, z2, _ = decoupled_local(ev, kappa, u, oracle, max_iter=20)
        ps2 = [rg.pull_inside(p) for rg, p in zip(regions, ps2)]
        u2 = u2 / np.linalg.norm(u2)
        z2 = float(np.min(ev.zetas(u2, ps2)))
        if z2 > z:
            u, ps, z = u2, ps2, z2
    R, N = ev.placement(ps)
    conf = Oracle(tol=tol, value=True, rng=rng).test(problem.grasp.placed(R, N), kappa)
    if conf.zeta_lower > z:
        zu = float(np.min(ev.zetas(conf.twist / np.linalg.norm(conf.twist), ps)))
        if zu > z:
            u, z = conf.twist / np.linalg.norm(conf.twist), zu
    nfc = conf.force_closure is False and bool(conf.verify().ok)
    radius = float(max([np.linalg.norm(r - rg.center) for r, rg in zip(R, regions)] + [0.0]))
    return Witness(u, ps, R, N, z, min(radius, rho), conf, nfc)


# ---------------------------------------------------------------------------
# Problem 1
# ---------------------------------------------------------------------------

def solve_problem1_global(problem: UncertainGrasp, kappa: float = 1.0, rho: float = 0.0, *,
                          time_limit: float | None = None, gap: float = 1e-3,
                          abs_gap: float = 1e-6, balanced: bool = True,
                          options: SearchOptions | None = None) -> Problem1Result:
    """Proven bounds on ζ*(κ, ρ) over whole regions (Problem 1, eq. (40)).

    Parameters
    ----------
    problem : UncertainGrasp
    kappa : float
        Friction reduction rate κ ≥ 1.
    rho : float
        Region radius ρ ≥ 0 (length units).
    time_limit : float, optional
        Seconds for SCIP (default :data:`~conegrasp.problem1.scip_model.DEFAULT_TIME_LIMIT`);
        on timeout the bounds reached so far are returned.
    gap, abs_gap : float
        Relative / absolute gap between the bounds at which SCIP stops.
    balanced : bool
        Pose the model in the balanced frame with the world normalisation
        (see :func:`build_global_model`); the bounds are on ζ* either way.
    options : SearchOptions, optional
        ``rng`` (the oracle's and the witness polish's seed), ``tol``, ``progress`` (one progress
        line when done) and ``time_limit``; the starts have no role here.

    Returns
    -------
    Problem1Result
        ``method="global"``; ``zeta_lower`` is attained by the verified
        witness (u*, r*); ``zeta_upper`` is SCIP's dual bound plus
        :func:`safety_margin`. ``force_closure`` is True (and ``certified``)
        only when ``zeta_upper < 0``; False when the oracle certifies that r*
        is not force-closure; None otherwise. ``extra`` holds the SCIP status,
        nodes, raw dual bound, the padding and SCIP's tolerances.
    """
    t_start = time.perf_counter()
    kappa = check_kappa(kappa)
    rho = check_rho(rho)
    o = SearchOptions.resolve(options, time_limit=time_limit)
    tol, rng = o.tol, o.rng
    time_limit = DEFAULT_TIME_LIMIT if o.time_limit is None else o.time_limit
    gm = build_global_model(problem, kappa, rho, balanced=balanced, world_norm=True)
    pad = safety_margin(gm)
    out = run_scip(gm, time_limit=time_limit, gap=gap, abs_gap=abs_gap)
    if out.status == "infeasible":  # (40) always has feasible points: a numerical failure
        raise SolverError("scip", out.status, "the epigraph model of (40) cannot be infeasible")
    if out.primal is None:  # no SCIP solution: start from the nominal twist
        u0 = Oracle(tol=tol, value=True, rng=rng).test(problem.grasp, kappa).twist
        cand = (u0, [rg.initial() for rg in gm.regions])
    else:
        cand = out.primal[:2]
    w = verify_witness(problem, kappa, rho, cand[0], cand[1], tol=tol, rng=rng)
    upper = out.dual_bound + pad
    upper = max(upper, w.zeta)  # a verified point can never exceed a valid bound
    if upper < 0:
        verdict, certified = True, True
    elif w.non_force_closure:
        verdict, certified = False, True
    else:
        verdict, certified = None, False
    elapsed = time.perf_counter() - t_start
    hit = " - time limit reached, bounds not closed" if out.status == "timelimit" else ""
    say(log, f"  [global] rho={rho:g}: zeta* in [{w.zeta:.6e}, {upper:.6e}] "
        f"({out.status}, {out.nodes} nodes, {elapsed:.2f} s{hit})", o.progress)
    extra = {"scip_status": out.status, "scip_nodes": out.nodes, "scip_time": out.time,
             "scip_dual_bound": out.dual_bound, "scip_gap": out.gap,
             "scip_primal": None if out.primal is None else out.primal[2],
             "safety_margin": pad, "feastol": gm.model.getParam("numerics/feastol"),
             "gap_limit": gap,
             "abs_gap_limit": abs_gap, "t_bound": gm.bound,
             "time_limit": time_limit, "time_limit_hit": out.status == "timelimit"}
    return Problem1Result(verdict, certified, float(w.zeta), w.twist, w.placement, w.normals,
                          w.params, kappa, rho, "global", w.oracle, zeta_lower=float(w.zeta),
                          zeta_upper=float(upper), time=elapsed, starts=1, extra=extra,
                          problem=problem)


# ---------------------------------------------------------------------------
# Problem 2: sign decisions
# ---------------------------------------------------------------------------

#: a sign decision's ``decision`` in the package's one vocabulary (``"witness"``: a
#: verified not-force-closure placement)
DECISIONS = {"force-closure": Verdict.FORCE_CLOSURE, "witness": Verdict.NOT_FORCE_CLOSURE,
             "undecided": Verdict.UNDECIDED}


@dataclass
class SignDecision:
    """Outcome of deciding the sign of ζ*(κ, ρ) globally.

    Attributes
    ----------
    rho : float
    decision : str
        ``"force-closure"`` (proved: padded ζ* upper bound < 0 over the whole
        regions), ``"witness"`` (a verified non-force-closure placement) or
        ``"undecided"`` (time limit, or |ζ*| within the safety margin).
    zeta_lower, zeta_upper : float
        What is proven about ζ*(ρ): the witness value (or -inf) and the padded
        bound (or +inf).
    witness : Witness or None
    time : float
    scip_status : str
    nodes : int
    """

    rho: float
    decision: str
    zeta_lower: float
    zeta_upper: float
    witness: Witness | None
    time: float
    scip_status: str
    nodes: int

    @property
    def verdict(self) -> Verdict:
        """The decision in the package's one vocabulary (:class:`~conegrasp.verdict.Verdict`):
        ``"witness"`` is a certified not-force-closure."""
        return DECISIONS[self.decision]


def decide_sign(problem: UncertainGrasp, kappa: float, rho: float, *,
                time_limit: float = DEFAULT_TIME_LIMIT, tol: Tolerances = DEFAULT,
                balanced: bool = True, rng=0) -> SignDecision:
    """Prove ζ*(κ, ρ) < 0 or exhibit a verified placement with ζ ≥ 0.

    SCIP runs with the objective limit −2·pad (pad = :func:`safety_margin`):
    "infeasible" then proves ζ* ≤ −2·pad, i.e. the padded bound −pad < 0; any
    solution found stops the search and is re-verified (:func:`verify_witness`);
    if it is not a non-force-closure witness, SCIP continues from where it
    stopped until the next better solution.
    """
    t0 = time.perf_counter()
    regions = problem.regions(rho)
    curved = any(curved_kind(rg) is not None and rg.rho > 0 for rg in regions)
    gm = build_global_model(problem, kappa, rho, balanced=balanced,
                            feastol=SCIP_FEASTOL_CURVED_SIGN if curved else SCIP_FEASTOL)
    pad = safety_margin(gm)
    limit = -2.0 * pad
    nsol = 1
    lower, upper, wit = -math.inf, math.inf, None
    remaining = time_limit
    while True:
        out = run_scip(gm, time_limit=max(remaining, 0.01),
                       objlimit=limit if nsol == 1 else None, solution_limit=nsol)
        remaining = time_limit - (time.perf_counter() - t0)
        if out.status == "infeasible":
            upper = min(upper, gm.world_bound(limit + pad))
            decision = "force-closure"
            break
        if out.primal is not None:
            w = verify_witness(problem, kappa, rho, out.primal[0], out.primal[1], tol=tol, rng=rng)
            if w.zeta > lower:
                lower, wit = w.zeta, w
            if w.non_force_closure:
                decision = "witness"
                break
        if out.status != "sollimit" or remaining <= 0:
            if math.isfinite(out.dual_bound):
                upper = min(upper, gm.world_bound(out.dual_bound + pad))
            decision = "force-closure" if upper < 0 else "undecided"
            break
        nsol += 1
    return SignDecision(rho, decision, lower, max(upper, lower), wit,
                        time.perf_counter() - t0, out.status, out.nodes)
