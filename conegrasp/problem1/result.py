"""The one answer to Problem 1 (:class:`Problem1Result`) and the one rule that states
its verdict (:func:`confirm`, applying :func:`conegrasp.verdict.decide_local`).

Every Algorithm-1 method (decoupled, nlp, sample, global) ends here: its best
point, the nominal placement and every earlier placement that lies in the
regions (:class:`Seed`) are tested by the certified fixed-contact oracle, and
a witness wins.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..cones.margin import contact_margins
from ..grasp import Grasp
from ..numerics import DEFAULT, Tolerances
from ..oracle import Oracle, OracleResult, zeta_star_bracket
from ..uncertain import UncertainGrasp
from ..verdict import Verdict, decide_local
from .placement import Evaluator, unit
from .task import Problem1Task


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

    def to_dict(self, problem: UncertainGrasp | None = None) -> dict:
        """The JSON object of ``conegrasp check --json``, JSON-ready (lists, str, float, bool,
        None; ±inf as ``"inf"``/``"-inf"``, an unknown upper end of ζ* as null).

        Keys: the verdict and its evidence (``force_closure``, ``verdict``, ``certified``,
        ``zeta_star`` with its bracket, ``twist`` u*, ``contacts`` r*, ``normals``), the
        inputs (``kappa``, ``rho``, ``method``), ``per_contact`` (ζ_i, displacement, region
        check), ``oracle`` (:meth:`OracleResult.to_dict` at r*), the tolerance band
        (``zero_band``, ``decision_band``, in ζ units), the input notes (``units``,
        ``mesh_repairs``), ``quality_normalized`` (:mod:`conegrasp.quality`) and the method's
        extra fields. Needs the problem (the result carries it; ``problem`` is accepted for
        results built by hand).
        """
        from ..jsonable import jsonable, none_if_inf
        from ..quality import normalized_quality

        problem = self._problem(problem)
        ver = self.verify(problem)
        g = problem.grasp
        mu, mu_s = g.friction(self.kappa)
        zi = contact_margins(self.twist, self.placement, self.normals, g.codes, mu, mu_s)
        per = [{"name": c.name, "type": c.type.value, "planned": c.position,
                "placed": self.placement[i], "normal": self.normals[i],
                "displacement": float(np.linalg.norm(self.placement[i] - c.position)),
                "zeta_i": float(zi[i]), "in_region": bool(ver.per_contact[i])}
               for i, c in enumerate(g.contacts)]
        out = {
            "spec": problem.name, "force_closure": self.force_closure, "verdict": self.verdict,
            "certified": self.certified, "zeta_star": self.zeta_star,
            "zeta_star_lower": self.zeta_lower, "zeta_star_upper": none_if_inf(self.zeta_upper),
            "twist": self.twist, "contacts": self.placement, "normals": self.normals,
            "kappa": self.kappa, "rho": self.rho, "method": self.method, "time": self.time,
            "starts": self.starts, "per_contact": per,
            "oracle": self.oracle.to_dict(ver.certificate),
            "placements_in_regions": ver.placements_in_regions,
            "zero_band": g.scale() * self.oracle.tol.zero_margin,
            "decision_band": g.scale() * self.oracle.tol.margin_decision,
        }
        out.update(problem.input_notes())
        out.update(normalized_quality(problem, self.placement, self.normals, self.kappa))
        out.update({k: v for k, v in self.extra.items() if k not in out})
        return jsonable(out)

    def to_json(self, problem: UncertainGrasp | None = None, indent: int | None = 2) -> str:
        """:meth:`to_dict` as JSON text (what ``conegrasp check --json`` prints)."""
        import json

        return json.dumps(self.to_dict(problem), indent=indent)

    def _repr_html_(self) -> str:
        from ..display import html_table

        return html_table("Problem1Result", [
            ("verdict", f"{self.verdict}" + (" (certified)" if self.certified else "")),
            ("ζ*", self.zeta_star), ("ρ", self.rho), ("κ", self.kappa),
            ("method", self.method), ("time (s)", self.time)])

    def _problem(self, problem):
        problem = self.problem if problem is None else problem
        if problem is None:
            raise ValueError("this result does not carry its problem: pass it")
        return problem

    def displacement(self) -> float:
        """max_i ‖r*_i − r0_i‖: r* lies in the regions of this radius too (length units)."""
        if self.problem is None:
            return self.rho
        d = np.linalg.norm(self.placement - self.problem.grasp.positions, axis=1)
        return float(min(self.rho, np.max(d))) if d.size else 0.0

    def verify(self, problem: UncertainGrasp | None = None,
               tol: Tolerances = DEFAULT) -> "Problem1Verification":
        """Re-check in numpy: every r*_i lies in its region (within ρ of the planned point,
        on its surface to ``tol.on_surface``), and the oracle's certificate at r* holds.

        Needs nothing passed: the result carries its problem. (``problem`` is accepted for
        results built by hand.)
        """
        problem = self.problem if problem is None else problem
        if problem is None:
            raise ValueError("verify() needs the problem (this result does not carry it)")
        ok_place = placements_in_regions(problem, self.placement, self.rho, tol)
        return Problem1Verification(bool(all(ok_place)), ok_place, self.oracle.verify())


def placements_in_regions(problem: UncertainGrasp, placement, rho: float,
                          tol: Tolerances = DEFAULT) -> list:
    """Per contact: does r_i lie in its region of radius ρ (within ρ of the planned point,
    on its surface to ``tol.on_surface``; a fixed contact at its planned point)?"""
    eps = tol.on_surface if isinstance(tol, Tolerances) else float(tol)
    ok_place = []
    for i, (c, s) in enumerate(zip(problem.grasp.contacts, problem.surfaces)):
        r = np.asarray(placement[i], float)
        dist_ball = float(np.linalg.norm(r - c.position))
        if s is None:
            ok_place.append(dist_ball <= eps)
        else:
            _, _, d_surf = s.closest(r)
            ok_place.append(bool(dist_ball <= rho + eps and
                                 d_surf <= eps * max(1.0, np.linalg.norm(r))))
    return ok_place


@dataclass
class Problem1Verification:
    """Outcome of :meth:`Problem1Result.verify` (also readable as a dict, as before).

    Attributes
    ----------
    placements_in_regions : bool
    per_contact : list of bool
    certificate : Verification
        The oracle's certificate at r*, re-checked in numpy.
    margin_zeta, margin : float
        For a quality-margin witness of Algorithm 2 (``margin`` > 0): ζ recomputed at
        (u*, r*), which must exceed −margin.
    """

    placements_in_regions: bool
    per_contact: list
    certificate: object
    margin_zeta: float | None = None
    margin: float = 0.0

    @property
    def ok(self) -> bool:
        """Placements in their regions and the certificate proves the verdict (for a
        quality-margin witness: ζ recomputed at (u*, r*) exceeds −margin)."""
        if self.margin_zeta is not None:
            return self.placements_in_regions and self.margin_zeta > -self.margin
        return self.placements_in_regions and bool(self.certificate.ok)

    def __getitem__(self, key: str):
        return getattr(self, key)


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


def seed_fits(seed: Seed, regions, rho: float, grasp: Grasp, tol: Tolerances) -> bool:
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
    # a region that cannot tell without a search (None) counts as not holding the placement
    return all(rg.holds(r, rho, eps) is True for rg, r in zip(regions, seed.placement))


def nominal_oracle(problem: UncertainGrasp, kappa: float, tol: Tolerances = DEFAULT) -> OracleResult:
    """The fixed-contact oracle (with ζ*) at the nominal placement: the first start of
    every local search and a candidate every answer must beat. Deterministic (seed 0)."""
    return Oracle(tol=tol, value=True, rng=0).test(problem.grasp, kappa)


def confirm(task: Problem1Task, ev: Evaluator, method: str, best: tuple, *, rng=0,
            t_start: float | None = None, starts: int = 0,
            extra: dict | None = None) -> Problem1Result:
    """Finish a local search: confirm its answer with the oracle and state the verdict.

    ``best`` is the search's best point (u, params, ζ); ``task`` the call
    (:class:`~conegrasp.problem1.task.Problem1Task`: the problem at (κ, ρ), the tolerances,
    the seeds, the nominal oracle if at hand, whether to tighten ζ*'s bracket at ρ = 0);
    ``rng`` the search's generator (the oracle's extra starts draw from it).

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
    problem, kappa, rho, tol = task.problem, task.kappa, task.rho, task.tol
    u, ps, z = best
    grasp = problem.grasp
    scale = grasp.scale()
    full = Oracle(tol=tol, value=True, rng=rng)
    quick = Oracle(tol=tol, value=False, rng=rng)
    R, N = ev.placement(ps)
    cands = [(float(z), np.asarray(u, float), list(ps), R, N, "search", None)]
    nominal = task.nominal if task.nominal is not None else nominal_oracle(problem, kappa, tol)
    p0 = [rg.initial() for rg in ev.regions]
    R0, N0 = ev.placement(p0)
    cands.append((float(nominal.zeta_lower), unit(nominal.twist), p0, R0, N0, "nominal", nominal))
    for k, sd in enumerate(task.seeds or []):
        if seed_fits(sd, ev.regions, rho, grasp, tol):
            zs = float(np.min(contact_margins(unit(sd.twist), sd.placement, sd.normals, ev.codes,
                                       ev.mu, ev.mu_s)))
            known = sd.oracle if sd.oracle is not None and sd.oracle.kappa == kappa else None
            cands.append((zs, unit(sd.twist), None, sd.placement, sd.normals, f"seed {k}", known))
    # the oracle at each candidate placement: the search's own with its ζ* value and twist as
    # hint; the nominal and the seeds reuse the result already computed at their placement
    scored = []
    for zc, uc, pc, Rc, Nc, src, known in cands:
        orc = full if src == "search" else quick
        conf = known if known is not None else orc.test(grasp.placed(Rc, Nc), kappa, hints=[uc])
        if conf.zeta_lower > zc:
            uc, zc = unit(conf.twist), float(conf.zeta_lower)
        # a witness is a verified consistent twist at a placement of the regions (the
        # search's placements are, by construction; checked here all the same, as the
        # result's verify() does)
        witness = (conf.force_closure is False and conf.verify().ok
                   and all(placements_in_regions(problem, Rc, rho, tol)))
        scored.append((zc, uc, pc, Rc, Nc, src, conf, witness))
    wits = [c for c in scored if c[7]]
    pick = max(wits or scored, key=lambda c: c[0])
    zc, uc, pc, Rc, Nc, src, conf, witness = pick
    if src not in ("search", "nominal") and not witness:
        conf = full.test(grasp.placed(Rc, Nc), kappa, hints=[uc])
        if conf.zeta_lower > zc:
            uc, zc = unit(conf.twist), float(conf.zeta_lower)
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
    if task.zeta_bracket and fixed and verdict is Verdict.FORCE_CLOSURE:
        # the tight certified bracket: an inner polytope of the wrench set, re-checked in numpy
        zb = zeta_star_bracket(conf)
        info["zeta_bracket"] = {"verified": zb.verified, "upper": zb.upper,
                                "relative_gap": zb.relative_gap if zb.verified else None,
                                "points": len(zb.points), "iterations": zb.iterations,
                                "time": zb.time}
        lower = getattr(zb, "lower", None)
        if lower is not None and getattr(zb, "twist", None) is not None and lower > zc:
            # the bracket's lower end rose above a local maximum of the ascent: its twist
            # attains it exactly (ζ(−n) = −h_K(n) at a facet normal, re-checked)
            uc, zc = np.asarray(zb.twist, float), float(lower)
        if zb.verified:
            upper = float(min(upper, max(zb.upper, zc)))
    return Problem1Result(verdict.force_closure, certified, float(zc), uc, Rc, Nc, pc, kappa, rho,
                          method, conf, zeta_lower=float(zc), zeta_upper=upper, time=elapsed,
                          starts=starts, extra=info, problem=problem)
