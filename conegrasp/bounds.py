"""Certified bounds on ζ* over whole contact regions (global Problem 1 and 2).

Algorithm 1 of the paper is a local search: when it reports force-closure, a
worse placement may exist elsewhere in the regions. This module *proves*
bounds instead. Problem (40) in epigraph form,

    maximise t  subject to  ζ_i(u, r_i) ≥ t  (i = 1..m),  ‖u‖² = 1,  r_i ∈ R_i,

is a small non-convex quadratically constrained program (QCQP) when the
regions are planar discs: the movement δ_i = ε + φ × r_i (12) is bilinear in
(u, r_i), and each ζ_i ≥ t is written in smooth quadratic form,

    FPC   d_n − t ≥ 0                                           (36)
    PCwF  s = d_n − t ≥ 0,  μ²(d_o² + d_t²) ≤ s²                  (37)
    SFCl  s ≥ 0,  μ²(d_o² + d_t²) ≤ s²,  μ_s|d_s| ≤ s             (38)
    SFCe  s ≥ 0,  μ²(d_o² + d_t²) + μ_s² d_s² ≤ s²                (39)

with d_v = v·ε + (r0×v)·φ + Σ_j p_j (E_j×v)·φ for the region point
r = r0 + E p, ‖p‖ ≤ ρ. SCIP (through ``pyscipopt``), a spatial
branch-and-bound solver, solves it globally. What each bound rests on:

* **Upper bound** ``zeta_upper`` — SCIP's dual bound, which covers every unit
  twist and every placement in the regions. It is exact up to SCIP's own
  floating-point tolerances (feasibility tolerance :data:`SCIP_FEASTOL`,
  absolute/relative gap :data:`SCIP_GAP`); it is not an interval-arithmetic
  proof. To cover constraint violations up to the feasibility tolerance, the
  reported bound adds the safety margin :data:`SAFETY` × (1 + B), B the bound
  on |t| from Cauchy–Schwarz. Force-closure over the whole regions is declared
  (``certified=True``) only when this padded upper bound is below zero.
* **Lower bound** ``zeta_lower`` — a witness re-verified in numpy: SCIP's (or a
  local search's) twist is normalised, its placement is projected into the
  regions, and min_i ζ_i is recomputed with :func:`conegrasp.contacts.margins`.
  A non-negative witness is confirmed by the fixed-contact oracle
  (:class:`conegrasp.oracle.Oracle`) at that placement, whose certificate is
  itself checked in numpy.

Problem 2 (ρ^S) is handled by :func:`solve_problem2_global` through *sign
decisions*: at each radius SCIP only needs to prove ζ* < 0 (objective limit
just below zero, nothing better can exist) or to exhibit a placement with
ζ ≥ 0 (stop at the first such solution), which is much faster than closing
the gap. Nested regions make both answers monotone in ρ: a proof at ρ covers
every smaller radius (``rho_s_lower``), a witness at ρ bounds ρ^S from above
(``rho_s_upper``).

Where the method applies: contacts that stay fixed (:class:`FixedRegion`) and
planar discs (:class:`~conegrasp.surfaces.plane.DiscRegion`). Other regions
raise :class:`~conegrasp.errors.InputError` on the field ``method``.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from .contacts import ContactType, margins as _margins, tangent_frame
from .errors import InputError, SolverError
from .grasp import check_kappa, check_rho
from .oracle import Oracle
from .problem import UncertainGrasp
from .search import Problem1Result, _Evaluator, _pull_inside, decoupled_local
from .surfaces import DiscRegion, FixedRegion
from .tolerances import DEFAULT, Tolerances

SCIP_FEASTOL = 1e-9
"""SCIP ``numerics/feastol``: allowed violation of each constraint."""

SCIP_GAP = 1e-9
"""SCIP ``limits/gap`` and ``limits/absgap`` (relative / absolute)."""

SAFETY = 1e-8
"""Relative safety margin added to SCIP's dual bound, times (1 + B)."""

DEFAULT_TIME_LIMIT = 120.0
"""Seconds SCIP may spend on one model."""


def _progress(msg: str, enabled: bool):
    if enabled:
        print(msg, file=sys.stderr, flush=True)


def _require_scip():
    try:
        import pyscipopt  # noqa: F401
    except ImportError as exc:  # pragma: no cover - installed in the project
        raise InputError("method", "the global method needs SCIP: pip install pyscipopt") from exc
    return pyscipopt


# ---------------------------------------------------------------------------
# model
# ---------------------------------------------------------------------------

@dataclass
class GlobalModel:
    """The SCIP model of (40) in epigraph form, with handles to its variables.

    Attributes
    ----------
    model : pyscipopt.Model
    u : list of 6 pyscipopt.Variable
        Twist [ε; φ].
    t : pyscipopt.Variable
        Epigraph variable (the objective, maximised) — or ``None`` when the
        model minimises the radius (``rho_variable=True``).
    p : list of (list of pyscipopt.Variable)
        Region parameters of each contact (empty for fixed contacts).
    rho_var : pyscipopt.Variable or None
        The radius as a variable (direct ρ^S model).
    regions : list of Region
    bound : float
        B, the a-priori bound |t| ≤ B (Cauchy–Schwarz).
    kappa, rho : float
    """

    model: object
    u: list
    t: object
    p: list
    rho_var: object
    regions: list
    bound: float
    kappa: float
    rho: float
    problem: UncertainGrasp = field(repr=False, default=None)


def _check_regions(regions):
    for i, rg in enumerate(regions):
        if isinstance(rg, FixedRegion):
            continue
        if isinstance(rg, DiscRegion) or (getattr(rg, "dim", None) == 0):
            continue
        raise InputError("method", f"the global method supports fixed contacts and planar discs; "
                         f"contact {i} lies on a {type(rg).__name__}")


def _t_bound(regions, mu, mu_s, rho_max: float) -> float:
    """B ≥ |ζ_i(u, r)| for ‖u‖ ≤ 1 and r in the regions (Cauchy–Schwarz)."""
    B = 0.0
    for rg, m, ms in zip(regions, mu, mu_s):
        R = float(np.linalg.norm(rg.center)) + rho_max
        B = max(B, (1.0 + m) * math.sqrt(1.0 + R * R) + ms)
    return B


def build_global_model(problem: UncertainGrasp, kappa: float = 1.0, rho: float = 0.0, *,
                       rho_variable: bool = False, rho_max: float | None = None,
                       zeta_floor: float = 0.0, verbose: bool = False) -> GlobalModel:
    """Build the SCIP model of Problem 1 (epigraph form of (40)) without solving it.

    Parameters
    ----------
    problem : UncertainGrasp
    kappa : float
        Friction reduction rate κ ≥ 1 (eq. (10)).
    rho : float
        Region radius ρ ≥ 0 (length units). With ``rho_variable`` it is only
        used to build the regions' geometry (any radius > 0 will do).
    rho_variable : bool
        Build the direct ρ^S model instead: minimise ρ subject to
        ζ_i(u, r_i) ≥ ``zeta_floor`` for all i, ‖u‖² = 1, ‖p_i‖ ≤ ρ ≤ ``rho_max``.
    rho_max : float, optional
        Upper bound on the radius variable (default: ``rho``).
    zeta_floor : float
        Right-hand side of ζ_i ≥ zeta_floor in the direct model.
    verbose : bool
        Let SCIP print its log.

    Returns
    -------
    GlobalModel

    Raises
    ------
    InputError
        If a region is neither fixed nor a planar disc (field ``method``).
    """
    pyscipopt = _require_scip()
    kappa = check_kappa(kappa)
    rho = check_rho(rho)
    rmax = rho if rho_max is None else check_rho(rho_max, "rho_max")
    regions = problem.regions(rmax if rho_variable else rho)
    _check_regions(regions)
    grasp = problem.grasp
    mu, mu_s = grasp.friction(kappa)
    B = _t_bound(regions, mu, mu_s, rmax)

    m = pyscipopt.Model("conegrasp-global")
    if not verbose:
        m.hideOutput()
    m.setParam("numerics/feastol", SCIP_FEASTOL)
    m.setParam("limits/gap", SCIP_GAP)
    m.setParam("limits/absgap", SCIP_GAP)

    u = [m.addVar(f"u{j}", lb=-1.0, ub=1.0) for j in range(6)]
    eps, phi = u[:3], u[3:]
    m.addCons(pyscipopt.quicksum(x * x for x in u) <= 1.0, name="unit_le")
    m.addCons(pyscipopt.quicksum(x * x for x in u) >= 1.0, name="unit_ge")
    if rho_variable:
        t = None
        rho_var = m.addVar("rho", lb=0.0, ub=rmax)
        m.setObjective(rho_var, sense="minimize")
    else:
        rho_var = None
        t = m.addVar("t", lb=-B, ub=B)
        m.setObjective(t, sense="maximize")

    ps = []
    for i, (c, rg) in enumerate(zip(grasp.contacts, regions)):
        n = np.asarray(rg.center_normal, float)
        r0 = np.asarray(rg.center, float)
        movable = isinstance(rg, DiscRegion) and (rho_variable or rg.rho > 0)
        if movable:
            lim = rmax if rho_variable else rg.rho
            p = [m.addVar(f"p{i}_{j}", lb=-lim, ub=lim) for j in range(2)]
            if rho_variable:
                m.addCons(p[0] * p[0] + p[1] * p[1] <= rho_var * rho_var, name=f"ball{i}")
            else:
                m.addCons(p[0] * p[0] + p[1] * p[1] <= rg.rho ** 2, name=f"ball{i}")
            E = rg.E
        else:
            p, E = [], np.zeros((3, 0))
        ps.append(p)
        R = float(np.linalg.norm(r0)) + (rmax if movable else 0.0)
        dbound = math.sqrt(1.0 + R * R)

        def movement(v, name):
            expr = pyscipopt.quicksum(float(v[a]) * eps[a] for a in range(3))
            w = np.cross(r0, v)
            expr += pyscipopt.quicksum(float(w[a]) * phi[a] for a in range(3))
            for j, pj in enumerate(p):
                cj = np.cross(E[:, j], v)
                expr += pyscipopt.quicksum(float(cj[a]) * pj * phi[a] for a in range(3)
                                           if cj[a] != 0.0)
            d = m.addVar(name, lb=-dbound, ub=dbound)
            m.addCons(d == expr, name=f"def_{name}")
            return d

        dn = movement(n, f"dn{i}")
        lhs = dn if t is None else dn - t
        floor = zeta_floor if t is None else 0.0
        if c.type is ContactType.FPC:
            m.addCons(lhs >= floor, name=f"zeta{i}")
            continue
        o, tt = tangent_frame(n)
        do = movement(o, f"do{i}")
        dt = movement(tt, f"dt{i}")
        s = m.addVar(f"s{i}", lb=0.0, ub=2 * B + dbound)
        m.addCons(s == lhs - floor, name=f"slack{i}")
        quad = mu[i] ** 2 * (do * do + dt * dt)
        ds = pyscipopt.quicksum(float(n[a]) * phi[a] for a in range(3))
        if c.type is ContactType.SFCE:
            dsv = m.addVar(f"ds{i}", lb=-1.0, ub=1.0)
            m.addCons(dsv == ds, name=f"def_ds{i}")
            quad = quad + mu_s[i] ** 2 * dsv * dsv
        m.addCons(quad <= s * s, name=f"cone{i}")
        if c.type is ContactType.SFCL:
            m.addCons(mu_s[i] * ds <= s, name=f"tors{i}+")
            m.addCons(-mu_s[i] * ds <= s, name=f"tors{i}-")
    return GlobalModel(m, u, t, ps, rho_var, regions, B, kappa, rho, problem)


def safety_margin(gm: GlobalModel) -> float:
    """Absolute padding added to SCIP's dual bound: :data:`SAFETY` × (1 + B)."""
    return SAFETY * (1.0 + gm.bound)


# ---------------------------------------------------------------------------
# solving and witnesses
# ---------------------------------------------------------------------------

@dataclass
class ScipOutcome:
    """What one SCIP run returned.

    Attributes
    ----------
    status : str
        SCIP status (``optimal``, ``gaplimit``, ``timelimit``, ``infeasible``, ``sollimit``...).
    dual_bound : float
        SCIP's dual bound (an upper bound on t, or a lower bound on ρ in the
        direct model), not padded; ±inf when none.
    primal : tuple (u, ps, value) or None
        SCIP's best solution: twist (6,), region parameters, objective value.
    nodes : int
    time : float
    gap : float
    """

    status: str
    dual_bound: float
    primal: tuple | None
    nodes: int
    time: float
    gap: float


def run_scip(gm: GlobalModel, *, time_limit: float = DEFAULT_TIME_LIMIT, gap: float | None = None,
             abs_gap: float | None = None, objlimit: float | None = None,
             solution_limit: int | None = None) -> ScipOutcome:
    """Solve (or continue solving) a :class:`GlobalModel` with SCIP.

    Parameters
    ----------
    time_limit : float
        Seconds.
    gap, abs_gap : float, optional
        Relative and absolute gap at which to stop (default :data:`SCIP_GAP`).
    objlimit : float, optional
        Only solutions better than this are of interest (a sign decision).
    solution_limit : int, optional
        Stop after this many improving solutions.
    """
    m = gm.model
    m.setParam("limits/time", float(time_limit))
    if gap is not None:
        m.setParam("limits/gap", float(gap))
    if abs_gap is not None:
        m.setParam("limits/absgap", float(abs_gap))
    if objlimit is not None:
        m.setObjlimit(float(objlimit))
    if solution_limit is not None:
        m.setParam("limits/solutions", int(solution_limit))
    t0 = time.perf_counter()
    try:
        m.optimize()
    except Exception as exc:  # SCIP raises plain Exceptions on internal errors
        raise SolverError("scip", "error", str(exc)) from exc
    elapsed = time.perf_counter() - t0
    status = str(m.getStatus())
    maximise = gm.t is not None
    if status == "infeasible":
        dual = -math.inf if maximise else math.inf
    else:
        dual = float(m.getDualbound())
        if abs(dual) >= 1e19:
            dual = math.inf if maximise else -math.inf
    primal = None
    if m.getNSols() > 0:
        sol = m.getBestSol()
        u = np.array([m.getSolVal(sol, x) for x in gm.u])
        ps = [np.array([m.getSolVal(sol, x) for x in p]) for p in gm.p]
        primal = (u, ps, float(m.getSolObjVal(sol)))
    try:
        g = float(m.getGap())
    except Exception:
        g = math.inf
    return ScipOutcome(status, dual, primal, int(m.getNNodes()), elapsed, g)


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
    ev = _Evaluator(problem, kappa, regions)
    u = np.asarray(u, float)
    u = u / np.linalg.norm(u)
    ps = [_pull_inside(rg, p) for rg, p in zip(regions, _region_params(regions, ps))]
    z = float(np.min(ev.zetas(u, ps)))
    if polish:
        oracle = Oracle(tol=tol, value=False, rng=rng)
        u2, ps2, z2, _ = decoupled_local(ev, kappa, u, oracle, max_iter=20)
        ps2 = [_pull_inside(rg, p) for rg, p in zip(regions, ps2)]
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
                          tol: Tolerances = DEFAULT, progress: bool = False,
                          time_limit: float = DEFAULT_TIME_LIMIT, gap: float = 1e-3,
                          abs_gap: float = 1e-6, rng=0) -> Problem1Result:
    """Proven bounds on ζ*(κ, ρ) over whole regions (Problem 1, eq. (40)).

    Parameters
    ----------
    problem : UncertainGrasp
    kappa : float
        Friction reduction rate κ ≥ 1.
    rho : float
        Region radius ρ ≥ 0 (length units).
    time_limit : float
        Seconds for SCIP; on timeout the bounds reached so far are returned.
    gap, abs_gap : float
        Relative / absolute gap between the bounds at which SCIP stops.
    progress : bool
        One line on stderr when done.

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
    gm = build_global_model(problem, kappa, rho)
    pad = safety_margin(gm)
    out = run_scip(gm, time_limit=time_limit, gap=gap, abs_gap=abs_gap)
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
    _progress(f"  [global] rho={rho:g}: zeta* in [{w.zeta:.6e}, {upper:.6e}] "
              f"({out.status}, {out.nodes} nodes, {elapsed:.2f} s)", progress)
    extra = {"scip_status": out.status, "scip_nodes": out.nodes, "scip_time": out.time,
             "scip_dual_bound": out.dual_bound, "scip_gap": out.gap,
             "scip_primal": None if out.primal is None else out.primal[2],
             "safety_margin": pad, "feastol": SCIP_FEASTOL, "gap_limit": gap,
             "abs_gap_limit": abs_gap, "t_bound": gm.bound}
    return Problem1Result(verdict, certified, float(w.zeta), w.twist, w.placement, w.normals,
                          w.params, kappa, rho, "global", w.oracle, zeta_lower=float(w.zeta),
                          zeta_upper=float(upper), time=elapsed, starts=1, extra=extra)
