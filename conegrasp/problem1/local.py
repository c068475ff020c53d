"""Algorithm 1 (Problem 1): the worst placement in the contact regions.

    ζ* = max  min_i ζ_i(u, r_i)   subject to  ‖u‖ = 1,  r_i ∈ R_i        (40)

Two searches are provided; both finish by confirming their verdict with the
certified fixed-contact oracle at the placement r* they found.

``method="nlp"`` — the paper's formulation (40) in epigraph form
    (maximise t s.t. ζ_i(u, r_i(p_i)) ≥ t, ‖u‖² = 1, p_i ∈ R_i), solved by
    SLSQP with exact gradients from several starts (multistart local NLP).

``method="decoupled"`` — block ascent that exploits the structure: for a fixed
    u the maximisation over placements decouples per contact,
    max_r min_i ζ_i = min_i max_{r_i ∈ R_i} ζ_i(u, r_i), and on a plane each
    inner problem is a small exact SOCP; for fixed placements the best u is
    the fixed-contact ζ* (exact distance SOCP when not force-closure, sphere
    ascent by SOCP steps otherwise). Alternating the two never decreases ζ;
    the best point is polished by the NLP.

A force-closure answer from a local search is *not* a proof over the whole
regions (``certified`` is False); the global method of
:mod:`conegrasp.problem1.global_` gives one. A not-force-closure answer is certified by
the oracle's twist at r*.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

from ..cones.margin import contact_margins
from ..errors import InputError
from ..grasp import Grasp, check_kappa, check_rho
from ..cones.margin import margin_grad
from ..oracle import Oracle, OracleResult, ascend_twist
from ..uncertain import UncertainGrasp
from ..surfaces import DiscRegion, FixedRegion
from ..numerics import single_blas_thread
from ..numerics import DEFAULT, Tolerances
from ..verdict import Verdict, decide_local

#: block ascent stops when a round gains less than STALL × the grasp's size; the NLP polish
#: of the best point then converges the rest (a KKT point of (40))
STALL = 1e-8

METHODS = ("decoupled", "nlp", "sample", "global")
"""Algorithm-1 methods: ``sample`` lives in :mod:`conegrasp.problem1.sample`,
``global`` (certified bounds) in :mod:`conegrasp.problem1.global_`."""


@dataclass
class Problem1Result:
    """Answer to Problem 1 for given κ and ρ.

    Attributes
    ----------
    force_closure : bool or None
        True: no placement in the regions found that breaks force-closure;
        False: a verified non-force-closure placement r*; None: undecided.
    certified : bool
        The verdict is proven (always True for a verified False; True for a
        force-closure verdict only when a global method proved it).
    zeta_star : float
        max min_i ζ_i found (ζ* of (40)).
    twist : (6,) float
        u*.
    placement : (m, 3) float
        r*.
    normals : (m, 3) float
        Inward normals at r*.
    params : list of (dim_i,) float
        Local parameters of r* in each region.
    kappa, rho : float
    method : str
    oracle : OracleResult
        Fixed-contact oracle at r* (the confirmation).
    zeta_lower, zeta_upper : float
        Bracket of ζ*: a lower bound attained at (u*, r*); the upper bound is
        +inf for local methods unless the global method ran.
    time : float
        Wall-clock seconds.
    starts : int
        Local searches run.
    """

    force_closure: bool | None
    certified: bool
    zeta_star: float
    twist: np.ndarray
    placement: np.ndarray
    normals: np.ndarray
    params: list
    kappa: float
    rho: float
    method: str
    oracle: OracleResult
    zeta_lower: float
    zeta_upper: float = math.inf
    time: float = 0.0
    starts: int = 0
    extra: dict = field(default_factory=dict)
    problem: UncertainGrasp | None = field(default=None, repr=False, compare=False)

    @property
    def verdict(self) -> Verdict:
        """:class:`~conegrasp.verdict.Verdict` (compares equal to its string)."""
        return Verdict.of(self.force_closure)

    def __repr__(self) -> str:
        cert = ", certified" if self.certified else ""
        return (f"Problem1Result({self.verdict}{cert}, zeta*={self.zeta_star:.6g}, "
                f"kappa={self.kappa:g}, rho={self.rho:g}, method={self.method!r}, "
                f"time={self.time:.3g} s)")

    def displacement(self) -> float:
        """max_i ‖r*_i − r0_i‖: r* lies in the regions of this radius too (length units)."""
        if self.problem is None:
            return self.rho
        d = np.linalg.norm(self.placement - self.problem.grasp.positions, axis=1)
        return float(min(self.rho, np.max(d))) if d.size else 0.0

    def verify(self, problem: UncertainGrasp | None = None, tol: float = 1e-6) -> dict:
        """Re-check in numpy: placements in their regions, oracle certificate at r*.

        ``problem`` defaults to the problem the result was computed for.
        """
        problem = self.problem if problem is None else problem
        if problem is None:
            raise ValueError("verify() needs the problem (this result does not carry it)")
        ok_place = []
        for i, (c, s) in enumerate(zip(problem.grasp.contacts, problem.surfaces)):
            r = self.placement[i]
            dist_ball = float(np.linalg.norm(r - c.position))
            if s is None:
                ok_place.append(dist_ball <= tol)
            else:
                _, _, d_surf = s.closest(r)
                ok_place.append(dist_ball <= self.rho + tol and d_surf <= tol * max(1.0, np.linalg.norm(r)))
        v = self.oracle.verify()
        return {"placements_in_regions": bool(all(ok_place)), "per_contact": ok_place,
                "certificate": v}


# ---------------------------------------------------------------------------
# shared helpers
# ---------------------------------------------------------------------------

class _Evaluator:
    """ζ_i for contacts placed by region parameters; caches the friction arrays."""

    def __init__(self, problem: UncertainGrasp, kappa: float, regions):
        self.problem = problem
        self.grasp = problem.grasp
        self.regions = regions
        self.mu, self.mu_s = self.grasp.friction(kappa)
        self.codes = self.grasp.codes
        self.types = self.grasp.types
        self.dims = [rg.dim for rg in regions]
        self.offsets = np.concatenate([[0], np.cumsum(self.dims)]).astype(int)
        self.np = int(self.offsets[-1])

    def split(self, p):
        return [p[self.offsets[i]:self.offsets[i + 1]] for i in range(len(self.regions))]

    def placement(self, ps):
        R, N = [], []
        for rg, p in zip(self.regions, ps):
            r, n, _, _ = rg.evaluate(p)
            R.append(r); N.append(n)
        return np.array(R), np.array(N)

    def zetas(self, u, ps):
        R, N = self.placement(ps)
        return contact_margins(u, R, N, self.codes, self.mu, self.mu_s)


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _progress(msg: str, enabled: bool):
    if enabled:
        print(msg, file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------
# NLP (paper's formulation)
# ---------------------------------------------------------------------------

def nlp_local(ev: _Evaluator, u0, ps0, maxiter: int = 300):
    """One local solve of the epigraph NLP from (u0, p0). Returns (u, ps, zeta)."""
    m = len(ev.regions)
    npar = ev.np

    def unpack(z):
        return z[:6], ev.split(z[6:6 + npar]), z[-1]

    def cons_zeta(z):
        u, ps, t = unpack(z)
        return ev.zetas(u, ps) - t

    def cons_zeta_jac(z):
        u, ps, t = unpack(z)
        J = np.zeros((m, z.size))
        for i, (rg, p) in enumerate(zip(ev.regions, ps)):
            r, n, dr, dn = rg.evaluate(p)
            _, gu, gr, gn = margin_grad(ev.types[i], ev.mu[i], ev.mu_s[i], u, r, n)
            J[i, :6] = gu
            if rg.dim:
                J[i, 6 + ev.offsets[i]:6 + ev.offsets[i + 1]] = gr @ dr + gn @ dn
            J[i, -1] = -1.0
        return J

    def cons_ball(z):
        _, ps, _ = unpack(z)
        return np.array([rg.ball_gap(p)[0] for rg, p in zip(ev.regions, ps) if rg.dim])

    def cons_ball_jac(z):
        _, ps, _ = unpack(z)
        rows = []
        for i, (rg, p) in enumerate(zip(ev.regions, ps)):
            if rg.dim:
                row = np.zeros(z.size)
                row[6 + ev.offsets[i]:6 + ev.offsets[i + 1]] = rg.ball_gap(p)[1]
                rows.append(row)
        return np.array(rows).reshape(-1, z.size)

    cons = [{"type": "ineq", "fun": cons_zeta, "jac": cons_zeta_jac},
            {"type": "eq", "fun": lambda z: np.array([z[:6] @ z[:6] - 1.0]),
             "jac": lambda z: np.concatenate([2 * z[:6], np.zeros(z.size - 6)])[None, :]}]
    if any(rg.dim for rg in ev.regions):
        cons.append({"type": "ineq", "fun": cons_ball, "jac": cons_ball_jac})
    bounds = [(None, None)] * 6
    for rg in ev.regions:
        bounds += list(rg.bounds())
    bounds.append((None, None))
    u0 = _unit(u0)
    p0 = np.concatenate([np.asarray(p, float) for p in ps0]) if npar else np.zeros(0)
    t0 = float(np.min(ev.zetas(u0, ev.split(p0))))
    z0 = np.concatenate([u0, p0, [t0]])
    obj = np.zeros(z0.size); obj[-1] = -1.0
    res = minimize(lambda z: -z[-1], z0, jac=lambda z: obj, method="SLSQP", bounds=bounds,
                   constraints=cons, options={"maxiter": maxiter, "ftol": 1e-15})
    z = res.x
    u, ps, _ = unpack(z)
    u = _unit(u)
    ps = [np.asarray(p, float) for p in ps]
    # keep the parameters feasible (tiny SLSQP violations)
    ps = [_pull_inside(rg, p) for rg, p in zip(ev.regions, ps)]
    return u, ps, float(np.min(ev.zetas(u, ps)))


def _pull_inside(rg, p):
    if rg.dim == 0:
        return p
    lo = np.array([b[0] if b[0] is not None else -np.inf for b in rg.bounds()])
    hi = np.array([b[1] if b[1] is not None else np.inf for b in rg.bounds()])
    p = np.clip(p, lo, hi)
    if rg.ball_gap(p)[0] >= 0:
        return p
    # bisect towards the centre parameters
    c = rg.initial()
    a, b = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (a + b)
        if rg.ball_gap(c + mid * (p - c))[0] >= 0:
            a = mid
        else:
            b = mid
    return c + a * (p - c)


# ---------------------------------------------------------------------------
# decoupled block ascent
# ---------------------------------------------------------------------------

def best_placements(ev: _Evaluator, u, ps_start=None):
    """Per-contact maximisation of ζ_i(u, r_i) over R_i (the decoupled inner problem)."""
    out = []
    for i, rg in enumerate(ev.regions):
        p, _ = rg.best_placement(u, ev.types[i], ev.mu[i], ev.mu_s[i],
                                 None if ps_start is None else ps_start[i])
        out.append(np.asarray(p, float))
    return out


def best_twist(grasp: Grasp, kappa: float, u0, oracle: Oracle, ascent_iter: int = 3):
    """Improve u for fixed contacts: exact when not force-closure, SOCP ascent otherwise."""
    z0 = grasp.margin(_unit(u0), kappa)
    if z0 >= 0:
        res = oracle.test(grasp, kappa)
        if res.force_closure is False and res.zeta_lower >= z0:
            return res.twist, res.zeta_lower
        return _unit(u0), z0
    u, z, _ = ascend_twist(grasp, kappa, u0, max_iter=ascent_iter, tol=oracle.tol)
    return u, z


#: a start whose twist comes within this angle (1 − cos) of a point an earlier start
#: passed through follows that start's path; its ascent stops there
MERGE = 1e-10


def decoupled_local(ev: _Evaluator, kappa: float, u0, oracle: Oracle, max_iter: int = 40,
                    visited: list | None = None):
    """Block ascent from u0. Returns (u, ps, zeta, iterations).

    ``visited`` (a list of unit twists) collects the iterates; when given,
    the ascent stops as soon as it reaches a twist already visited by an
    earlier start (from there the path, and so the result, is the same).
    """
    u = _unit(u0)
    ps = best_placements(ev, u)
    z = float(np.min(ev.zetas(u, ps)))
    stall = STALL * ev.grasp.scale()
    it = 0
    path = []
    V = np.array(visited) if visited else None
    for it in range(1, max_iter + 1):
        R, N = ev.placement(ps)
        g = ev.grasp.placed(R, N, trusted=True)
        u_new, _ = best_twist(g, kappa, u, oracle)
        if V is not None and it > 1 and float(np.max(np.abs(V @ u_new))) > 1 - MERGE:
            break
        path.append(u_new)
        ps_new = best_placements(ev, u_new, ps)
        z_new = float(np.min(ev.zetas(u_new, ps_new)))
        if z_new <= z + stall:
            if z_new > z:
                u, ps, z = u_new, ps_new, z_new
            break
        u, ps, z = u_new, ps_new, z_new
    if visited is not None:
        visited.extend(path)
    return u, ps, z, it


# ---------------------------------------------------------------------------
# seeds: placements known from earlier radii (regions are nested in ρ)
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Seed:
    """A placement found earlier, in world coordinates, with its twist.

    Regions are nested in ρ: a placement found in the regions of radius
    ``rho`` is a feasible placement for every larger radius. Problem 1 at a
    radius ≥ ``rho`` evaluates every seed it is given, so a verified
    not-force-closure placement can never be lost at a larger radius.

    Attributes
    ----------
    placement, normals : (m, 3) float
    twist : (6,) float
    rho : float
        Radius of the regions the placement was found in.
    oracle : OracleResult, optional
        The fixed-contact oracle at this placement, if already run (reused for the
        same κ instead of testing the placement again).
    """

    placement: np.ndarray
    normals: np.ndarray
    twist: np.ndarray
    rho: float
    oracle: OracleResult | None = None

    @classmethod
    def of(cls, res: "Problem1Result") -> "Seed":
        return cls(np.asarray(res.placement, float), np.asarray(res.normals, float),
                   np.asarray(res.twist, float), float(res.rho), res.oracle)


def _fits(seed: Seed, regions, rho: float, grasp: Grasp, tol: Tolerances) -> bool:
    """Does the seed's placement lie in the regions of radius ρ?

    True when it was found at a radius ≤ ρ (nested regions). Discs and fixed
    contacts are also checked directly (a placement found at a larger radius
    may still lie within ρ of the planned points).
    """
    if seed.placement.shape != (grasp.m, 3):
        return False
    if seed.rho <= rho:
        return True
    eps = tol.on_surface * grasp.scale()
    for rg, r in zip(regions, seed.placement):
        if isinstance(rg, FixedRegion):
            if np.linalg.norm(r - rg.center) > eps:
                return False
        elif isinstance(rg, DiscRegion):
            if np.linalg.norm(r - rg.center) > rho or abs((r - rg.center) @ rg.center_normal) > eps:
                return False
        else:
            return False
    return True


# ---------------------------------------------------------------------------
# driver
# ---------------------------------------------------------------------------

def _starts(ev: _Evaluator, n_starts: int, rng, warm, nominal_twist) -> list:
    """Initial twists: the cold set (the nominal fixed-contact ζ* twist, then random
    twists from ``rng``), with the warm twists *added* (never replacing a cold start)."""
    starts = [np.asarray(nominal_twist, float)]
    while len(starts) < n_starts:
        starts.append(random_twist(ev.grasp, rng))
    for w in warm or []:
        w = np.asarray(w, float)
        nw = float(np.linalg.norm(w))
        if nw > 0 and all(abs(float(w @ s)) / (nw * np.linalg.norm(s)) < 1 - 1e-9 for s in starts):
            starts.append(w / nw)
    return starts


def random_twist(grasp: Grasp, rng) -> np.ndarray:
    """A random unit twist, drawn isotropically in the grasp's own frame.

    The velocity at the contacts' centroid c and the rotation (times the
    grasp's characteristic length L) are standard normal; the twist is then
    expressed at the origin (ε = v_c − φ × c). Starts drawn this way do not
    depend on where the user put the origin.
    """
    c = grasp.positions.mean(axis=0)
    L = grasp.scale()
    v_c, w = rng.standard_normal(3), rng.standard_normal(3) / L
    return _unit(np.concatenate([v_c - np.cross(w, c), w]))


@single_blas_thread
def solve_problem1(problem: UncertainGrasp, kappa: float = 1.0, rho: float = 0.0, *,
                   method: str = "decoupled", n_starts: int | None = None, rng=0,
                   warm: list | None = None, seeds: list | None = None,
                   tol: Tolerances = DEFAULT, progress: bool = False,
                   time_limit: float | None = None, nominal: OracleResult | None = None
                   ) -> Problem1Result:
    """Algorithm 1: is the grasp force-closure for every placement within ρ?

    Parameters
    ----------
    problem : UncertainGrasp
    kappa : float
        Friction reduction rate κ ≥ 1 (``inf``: frictionless).
    rho : float
        Region radius ρ ≥ 0 (length units).
    method : {"decoupled", "nlp", "sample", "global"}
        ``decoupled`` (default) block ascent with exact inner problems,
        ``nlp`` the paper's multistart NLP, ``sample`` region sampling with
        oracle checks (:mod:`conegrasp.problem1.sample`), ``global`` certified bounds
        by SCIP (:mod:`conegrasp.problem1.global_`).
    n_starts : int, optional
        Cold local searches (default 8 for ``decoupled``, 24 for ``nlp``);
        the first starts from the nominal grasp's fixed-contact ζ* twist.
    rng : numpy.random.Generator or int
        Seeds the random starts.
    warm : list of (6,) float, optional
        Extra twists to start from (e.g. from a neighbouring ρ); added to the
        cold starts, never replacing them.
    seeds : list of Seed or Problem1Result, optional
        Placements found earlier; those inside the regions of radius ρ are
        evaluated as candidates (so a witness found at a smaller radius is
        kept; the oracle maximises over u at each of them).
    progress : bool
        Print one line per start on stderr.
    time_limit : float, optional
        Seconds for ``method="global"`` (SCIP).
    nominal : OracleResult, optional
        :func:`nominal_oracle` of this problem and κ, if at hand (saves its solve).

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
    if n_starts is not None and (not isinstance(n_starts, (int, np.integer)) or n_starts < 1):
        raise InputError("starts", f"must be an integer >= 1, got {n_starts!r}")
    seeds = [s if isinstance(s, Seed) else Seed.of(s) for s in (seeds or [])]
    if method == "sample":
        from .sample import solve_problem1_sample
        return solve_problem1_sample(problem, kappa, rho, rng=rng, warm=warm, seeds=seeds,
                                     tol=tol, progress=progress)
    if method == "global":
        from .global_ import DEFAULT_TIME_LIMIT, solve_problem1_global
        return solve_problem1_global(problem, kappa, rho, tol=tol, progress=progress, rng=rng,
                                     time_limit=DEFAULT_TIME_LIMIT if time_limit is None
                                     else time_limit)
    rng = np.random.default_rng(rng)
    t_start = time.perf_counter()
    regions = problem.regions(rho)
    ev = _Evaluator(problem, kappa, regions)
    oracle = Oracle(tol=tol, value=False, rng=rng)
    if n_starts is None:
        n_starts = 8 if method == "decoupled" else 24
    if nominal is None:
        nominal = nominal_oracle(problem, kappa, tol)
    starts = _starts(ev, n_starts, rng, warm, nominal.twist)
    best = (None, None, -math.inf)
    visited: list = []
    for k, u0 in enumerate(starts):
        if method == "decoupled":
            u, ps, z, _ = decoupled_local(ev, kappa, u0, oracle, visited=visited)
        else:
            ps0 = [rg.initial() if k == 0 or rg.dim == 0 else rg.sample(1, rng)[0] for rg in regions]
            u, ps, z = nlp_local(ev, u0, ps0)
        if z > best[2]:
            best = (u, ps, z)
        _progress(f"  [{method}] start {k + 1}/{len(starts)}: zeta = {z:.6e} (best {best[2]:.6e})",
                  progress)
    u, ps, z = best
    if method == "decoupled":
        # joint polish of the best point (a KKT point of (40)); kept only if it improves
        u2, ps2, z2 = nlp_local(ev, u, ps)
        if z2 > z:
            u, ps, z = u2, ps2, z2
    return confirm(problem, ev, kappa, rho, method, u, ps, z, tol=tol, rng=rng,
                   t_start=t_start, starts=len(starts), seeds=seeds, nominal=nominal)


def nominal_oracle(problem: UncertainGrasp, kappa: float, tol: Tolerances = DEFAULT) -> OracleResult:
    """The fixed-contact oracle (with ζ*) at the nominal placement: the first start of
    every local search and a candidate every answer must beat. Deterministic (seed 0)."""
    return Oracle(tol=tol, value=True, rng=0).test(problem.grasp, kappa)


def confirm(problem: UncertainGrasp, ev: _Evaluator, kappa: float, rho: float, method: str,
            u, ps, z: float, *, tol: Tolerances = DEFAULT, rng=0, t_start: float | None = None,
            starts: int = 0, extra: dict | None = None, seeds: list | None = None,
            nominal=None) -> Problem1Result:
    """Finish a local search: confirm its answer with the oracle and state the verdict.

    The candidates are the search's best point (u, r*), the nominal placement
    (with the nominal fixed-contact ζ* twist) and every seed that lies in the
    regions of radius ρ. The fixed-contact oracle tests each candidate
    placement (its maximum over u can only improve ζ). The verdict follows
    the one rule of :func:`conegrasp.verdict.decide_local`: a verified
    consistent twist at any candidate is not force-closure; otherwise the best
    candidate decides. With every contact fixed (ρ = 0 or no surfaces) the
    oracle's certified verdict at the nominal placement is the answer, and a
    force-closure answer is then ``certified``.
    """
    grasp = problem.grasp
    scale = grasp.scale()
    full = Oracle(tol=tol, value=True, rng=rng)
    quick = Oracle(tol=tol, value=False, rng=rng)
    R, N = ev.placement(ps)
    cands = [(float(z), np.asarray(u, float), list(ps), R, N, "search", None)]
    if nominal is None:
        nominal = nominal_oracle(problem, kappa, tol)
    p0 = [rg.initial() for rg in ev.regions]
    R0, N0 = ev.placement(p0)
    cands.append((float(nominal.zeta_lower), _unit(nominal.twist), p0, R0, N0, "nominal", nominal))
    for k, sd in enumerate(seeds or []):
        if _fits(sd, ev.regions, rho, grasp, tol):
            zs = float(np.min(contact_margins(_unit(sd.twist), sd.placement, sd.normals, ev.codes,
                                       ev.mu, ev.mu_s)))
            known = sd.oracle if sd.oracle is not None and sd.oracle.kappa == kappa else None
            cands.append((zs, _unit(sd.twist), None, sd.placement, sd.normals, f"seed {k}", known))
    # the oracle at each candidate placement: the search's own with its ζ* value and twist as
    # hint; the nominal and the seeds reuse the result already computed at their placement
    scored = []
    for zc, uc, pc, Rc, Nc, src, known in cands:
        orc = full if src == "search" else quick
        conf = known if known is not None else orc.test(grasp.placed(Rc, Nc), kappa, hints=[uc])
        if conf.zeta_lower > zc:
            uc, zc = _unit(conf.twist), float(conf.zeta_lower)
        witness = conf.force_closure is False and conf.verify().ok
        scored.append((zc, uc, pc, Rc, Nc, src, conf, witness))
    wits = [c for c in scored if c[7]]
    pick = max(wits or scored, key=lambda c: c[0])
    zc, uc, pc, Rc, Nc, src, conf, witness = pick
    if src not in ("search", "nominal") and not witness:
        conf = full.test(grasp.placed(Rc, Nc), kappa, hints=[uc])
        if conf.zeta_lower > zc:
            uc, zc = _unit(conf.twist), float(conf.zeta_lower)
    if pc is None:  # a seed: parameters in the regions it was found in are not ours
        pc = [np.full(rg.dim, np.nan) for rg in ev.regions]
    fixed = all(rg.dim == 0 for rg in ev.regions) or rho == 0
    closure_ok = conf.force_closure is True and conf.verify().ok
    if fixed:
        verdict = (Verdict.NOT_FORCE_CLOSURE if witness else
                   Verdict.FORCE_CLOSURE if closure_ok else Verdict.UNDECIDED)
        certified = verdict is not Verdict.UNDECIDED
    else:
        verdict = decide_local(witness, closure_ok, zc, scale, tol)
        certified = verdict is Verdict.NOT_FORCE_CLOSURE
    elapsed = 0.0 if t_start is None else time.perf_counter() - t_start
    info = {"source": src, "candidates": len(scored), "witness_candidates": len(wits),
            "zeta_nominal": float(nominal.zeta_lower)}
    info.update(extra or {})
    # with every contact fixed, the oracle's certified bracket is a bracket of ζ* itself
    upper = float(max(conf.zeta_upper, zc)) if fixed and verdict is not Verdict.UNDECIDED else math.inf
    return Problem1Result(verdict.force_closure, certified, float(zc), uc, Rc, Nc, pc, kappa, rho,
                          method, conf, zeta_lower=float(zc), zeta_upper=upper, time=elapsed,
                          starts=starts, extra=info, problem=problem)
