"""Algorithm 2 (ρ^S for a given κ) and Algorithm 3 (the ρ^S–κ curve).

ζ*(ρ) from Algorithm 1 is continuous and non-decreasing in ρ on [0, ρ^U]
(Section 5), so ρ^S — the supremum of radii without loss of force-closure —
is the smallest root of ζ*(ρ) = 0. :func:`solve_problem2` follows the paper's
Algorithm 2 step by step (bisection with tolerance ε_ρ, returning the table of
loops as in Tables 1 and 2); ``root="secant"`` probes one radius at a time, 0.45 ε_ρ
below an estimate of the root from straight lines through the answers on
either side (:meth:`_Bracket.estimate`), so that the next probe, 0.9 ε_ρ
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
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError
from .grasp import check_kappa, check_rho
from .oracle import Oracle
from .oracle.build import history_free
from .uncertain import UncertainGrasp
from .numerics import DEFAULT, Tolerances, single_blas_thread
from .options import SearchOptions
from .cones.margin import contact_margins
from .problem1 import Problem1Result, Problem1Verification, Seed, nominal_oracle, solve_problem1
from .problem1.global_ import DECISIONS, decide_sign
from .problem1.local import default_starts
from .problem1.placement import cold_set, say
from .problem1.scip_model import check_regions
from .validate import as_positive, as_scalar
from .verdict import Verdict


@dataclass
class Problem2Result:
    """ρ^S for one κ (Algorithm 2).

    Attributes
    ----------
    rho_s : float
        Supremum radius without loss of force-closure: the midpoint of the
        final bracket (``root="secant"``: or, when lower, where the straight
        line through ζ* at its two ends crosses −δ; see :meth:`_Bracket.crossing`),
        never above ``rho_s_upper_certified``.
    iterations : list of dict
        One entry per loop of the search: ``loop, rho1, rho2, rho, zeta_star, verdict``
        (Tables 1, 2; ``rho1, rho2`` the bracket before the loop).
    rho_upper : float
        ρ^U used.
    eps_rho : float
    zeta0, zeta_upper : float
        ζ*(0) and ζ*(ρ^U) (nan when ρ^U was not evaluated: the secant search, started
        from earlier answers, found an unsafe radius below it first).
    status : str
        ``"bisection"``, ``"secant"``, ``"not force-closure at rho = 0"``,
        ``"undecided at rho = 0"``, ``"force-closure up to rho^U"`` or
        ``"recheck limit"``.
    rho1, rho2 : float
        Final bracket: ρ1 the largest radius answered force-closure (re-checked
        by a cold search with more starts), ρ2 the smallest radius that was not
        (not force-closure or undecided: both count as unsafe).
    witness : Problem1Result or None
        The verified non-force-closure result with the smallest displacement.
    rho_s_upper_certified : float
        Smallest radius within which a verified not-force-closure placement was
        found (``witness.displacement()``): ρ^S ≤ this value is *proven*; inf if none.
    rho_s_lower_certified : float or None
        A radius up to which force-closure is *proven*; None when nothing is
        proven (the local methods' force-closure answers at ρ > 0 are not
        proofs over the regions; 0.0 when only the nominal grasp is certified).
    undecided_from : float or None
        Smallest radius whose answer was undecided (counted as unsafe).
    rechecks : int
        Times the cold re-check of ρ1 refuted it (the search then went on below).
    certificate : conegrasp.proof.RadiusProof or None
        The proof over whole regions (:func:`certify_result`), when asked for: its
        ``rho_proven`` is ``rho_s_lower_certified``.
    recheck_iterations : list of dict
        The cold re-checks of ρ1 (same keys as ``iterations``).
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
    rho_s_upper_certified: float = math.inf
    rho_s_lower_certified: float | None = None
    undecided_from: float | None = None
    rechecks: int = 0
    recheck_iterations: list = field(default_factory=list)
    time_limit_hit: bool = False
    margin: float = 0.0
    certificate: object = field(default=None, repr=False)
    problem: UncertainGrasp | None = field(default=None, repr=False, compare=False)

    @property
    def rho_s_lower(self) -> float:
        """The proven lower end (−inf when not even ρ = 0 is proven)."""
        lo = self.rho_s_lower_certified
        return -math.inf if lo is None else float(lo)

    @property
    def width(self) -> float:
        """Width of the proven bracket [rho_s_lower, rho_s_upper_certified]."""
        return self.rho_s_upper_certified - self.rho_s_lower

    @property
    def proven(self) -> str:
        """Which side of ρ^S is proven, in words."""
        if self.method == "global":
            lo, hi = self.rho_s_lower, self.rho_s_upper_certified
            lo_txt = (f"force-closure proven for every placement up to rho = {lo:.6g}"
                      if math.isfinite(lo) else "force-closure not proven even at rho = 0")
            hi_txt = (f"a verified not-force-closure placement within rho = {hi:.6g}"
                      if math.isfinite(hi) else f"no not-force-closure placement up to rho^U = "
                      f"{self.rho_upper:.6g}")
            return f"{lo_txt}; {hi_txt}"
        what = (f"verified placement with zeta > -{self.margin:g}" if self.margin > 0
                and self.witness is not None and self.witness.verdict is Verdict.FORCE_CLOSURE
                else "verified not-force-closure placement")
        up = (f"rho^S <= {self.rho_s_upper_certified:.6g} proven ({what})"
              if math.isfinite(self.rho_s_upper_certified)
              else "no not-force-closure placement found up to rho^U")
        lo = self.rho_s_lower_certified
        lo_txt = (f"force-closure proven for every placement up to {lo:.6g}"
                  if lo is not None and lo > 0 else
                  "force-closure below rho^S found by local search, not proven over the regions")
        return f"{up}; {lo_txt}"

    def verify(self) -> "Problem2Verification":
        """Re-check in numpy what ρ^S rests on: the witness (its placement lies in the
        regions of its radius and its consistent twist holds) and ρ^S ≤ its radius.
        Needs nothing passed: the witness carries its problem."""
        wv = None if self.witness is None else self.witness.verify()
        below = bool(self.rho_s <= self.rho_s_upper_certified + 1e-12 * max(1.0, self.rho_s))
        if wv is not None and self.margin > 0 and self.witness.verdict is Verdict.FORCE_CLOSURE:
            # a quality-margin witness: its ζ, recomputed in numpy at (u*, r*), exceeds −δ
            w = self.witness
            g = w.problem.grasp
            mu, mu_s = g.friction(self.kappa)
            u = np.asarray(w.twist, float) / np.linalg.norm(w.twist)
            z = float(np.min(contact_margins(u, np.asarray(w.placement), np.asarray(w.normals),
                                             g.codes, mu, mu_s)))
            wv = Problem1Verification(wv.placements_in_regions, wv.per_contact, wv.certificate,
                                      margin_zeta=z, margin=self.margin)
        return Problem2Verification(wv, below)

    def to_dict(self, problem: UncertainGrasp | None = None) -> dict:
        """The JSON object of ``conegrasp tolerance --json``, JSON-ready (lists, str, float,
        bool, None; ±inf as ``"inf"``/``"-inf"``, an unknown end of a bracket as null).

        Local methods: ``rho_s``, the final bracket ``rho1``, ``rho2``, ``iterations`` and
        ``recheck_iterations`` (each row with ``in_band``: |ζ*| within ``decision_band``, where
        a force-closure answer is undecided), ``status``, the proven ends
        ``rho_s_upper_certified`` / ``rho_s_lower_certified`` and ``proven``, the tolerance
        band, ``margin``, with a proof over the regions ``certificate``, ``rho_s_certified``
        and ``bracket_ratio``, the input notes and the ``witness``. ``method="global"``: the
        proven bracket (``rho_s_lower``, ``rho_s_lower_certified``, ``rho_s_upper_certified``,
        ``width``), ``time_limit_hit`` and SCIP's decisions as ``iterations``. Needs the
        problem (the result carries it; ``problem`` is accepted for results built by hand).
        """
        from .jsonable import jsonable, none_if_inf

        problem = self.problem if problem is None else problem
        if problem is None:
            raise ValueError("this result does not carry its problem: pass it")
        if self.method == "global":
            lo = none_if_inf(self.rho_s_lower)
            return jsonable({
                "spec": problem.name, "kappa": self.kappa, "method": "global",
                "rho_s": self.rho_s, "rho_s_lower": lo, "rho_s_lower_certified": lo,
                "rho_s_upper_certified": none_if_inf(self.rho_s_upper_certified),
                "width": none_if_inf(self.width), "rho_upper": self.rho_upper,
                "eps_rho": self.eps_rho, "status": self.status,
                "time_limit_hit": self.time_limit_hit, "proven": self.proven,
                "iterations": self.iterations, "time": self.time, **problem.input_notes()})
        scale = problem.grasp.scale()
        zero_band, dband = scale * DEFAULT.zero_margin, scale * DEFAULT.margin_decision

        def rows(its):
            return [{**it, "in_band": bool(abs(it["zeta_star"]) <= dband)} for it in its]

        out = {
            "spec": problem.name, "rho_s": self.rho_s, "rho1": self.rho1, "rho2": self.rho2,
            "kappa": self.kappa, "rho_upper": self.rho_upper, "eps_rho": self.eps_rho,
            "method": self.method, "status": self.status,
            "zeta_star_at_0": self.zeta0, "zeta_star_at_rho_upper": self.zeta_upper,
            "iterations": rows(self.iterations), "evaluations": self.evaluations,
            "time": self.time,
            "rho_s_upper_certified": none_if_inf(self.rho_s_upper_certified),
            "rho_s_lower_certified": self.rho_s_lower_certified,
            "proven": self.proven, "undecided_from": self.undecided_from,
            "rechecks": self.rechecks, "recheck_iterations": rows(self.recheck_iterations),
            "zero_band": zero_band, "decision_band": dband, "margin": self.margin,
        }
        if self.certificate is not None:
            c = self.certificate
            out["certificate"] = c.to_dict()
            out["rho_s_certified"] = c.rho_proven
            out["bracket_ratio"] = (none_if_inf(self.rho_s_upper_certified / c.rho_proven)
                                    if c.rho_proven else None)
        out.update(problem.input_notes())
        if self.witness is not None:
            w = self.witness
            out["witness"] = {"rho": w.rho, "zeta_star": w.zeta_star, "twist": w.twist,
                              "contacts": w.placement, "verified": w.oracle.verify().ok}
        return jsonable(out)

    def to_json(self, problem: UncertainGrasp | None = None, indent: int | None = 2) -> str:
        """:meth:`to_dict` as JSON text (``conegrasp tolerance --json`` prints it with
        ``rho_upper_source`` added)."""
        import json

        return json.dumps(self.to_dict(problem), indent=indent)

    def _repr_html_(self) -> str:
        from .display import html_table

        return html_table("Problem2Result", [
            ("ρ^S", self.rho_s), ("status", self.status),
            ("bracket [ρ1, ρ2]", [self.rho1, self.rho2]),
            ("proven [lower, upper]", [self.rho_s_lower_certified, self.rho_s_upper_certified]),
            ("ζ*(0)", self.zeta0), ("κ", self.kappa), ("ρ^U", self.rho_upper),
            ("method", self.method), ("evaluations", self.evaluations), ("time (s)", self.time)])

    def __repr__(self) -> str:
        return (f"Problem2Result(rho_s={self.rho_s:.6g}, bracket=[{self.rho1:.6g}, {self.rho2:.6g}], "
                f"kappa={self.kappa:g}, status={self.status!r}, {len(self.iterations)} loops, "
                f"time={self.time:.3g} s)")


@dataclass
class Problem2Verification:
    """Outcome of :meth:`Problem2Result.verify`.

    Attributes
    ----------
    witness : Problem1Verification or None
        The re-check of the witness (None when no witness was found).
    rho_s_below_witness : bool
        ρ^S ≤ ``rho_s_upper_certified``.
    """

    witness: object
    rho_s_below_witness: bool

    @property
    def ok(self) -> bool:
        return self.rho_s_below_witness and (self.witness is None or bool(self.witness.ok))


class _ZetaOfRho:
    """ζ*(ρ) by Algorithm 1.

    Every evaluation runs the cold starts of a plain ``check`` (same seed) with
    the worst twists of the nearest radii *added*, and evaluates every earlier
    placement that lies in the current regions (:class:`~conegrasp.problem1.local.Seed`),
    so a witness is never lost at a larger radius.

    *Quick steering* (``n_starts_probe`` set, as the batch does): a probe of the
    root search (``probe=True``) runs only the first ``n_starts_probe`` of those
    cold starts when an earlier radius lies within :data:`PROBE_NEAR` of it (its
    worst twist is then among the warm starts), and no evaluation but the
    re-checks runs the NLP polish (on mesh regions it seldom moves ζ*). Such
    answers only steer the search: the final ρ1 is re-checked, polished, with the
    boosted cold set plus every cold start of the plain check not yet run at it,
    and any witness found anywhere is verified and kept.
    """

    def __init__(self, problem, kappa, method, rng, tol, n_starts, n_starts_warm, progress,
                 n_starts_probe=None, prior=()):
        self.problem, self.kappa, self.method = problem, kappa, method
        if isinstance(rng, (int, np.integer)):
            self.seed = int(rng)
        else:  # a Generator: one integer seed, reused by every cold set
            self.seed = int(np.random.default_rng(rng).integers(2 ** 31))
        self.tol, self.progress = tol, progress
        self.n_starts, self.n_starts_warm = n_starts, n_starts_warm
        self.n_starts_probe = n_starts_probe
        self.results: list[Problem1Result] = list(prior)
        self.n_prior = len(self.results)
        #: radius -> how many of the plain check's cold starts (this seed) have run there
        self.cold_run: dict[float, int] = {}
        self.nominal = nominal_oracle(problem, kappa, tol) if method != "global" else None

    @property
    def evaluations(self) -> int:
        """Algorithm-1 runs made here (the prior results not counted)."""
        return len(self.results) - self.n_prior

    @property
    def plain_starts(self) -> int:
        """Cold starts of a plain ``check`` (Algorithm 1's default when ``n_starts`` is None)."""
        return self.n_starts or default_starts(self.method)

    def cold_twists(self, n: int) -> list:
        """The first ``n`` cold starts of a plain check with this seed, as
        :func:`~conegrasp.problem1.placement.cold_starts` draws them."""
        return cold_set(self.problem.grasp, n, np.random.default_rng(self.seed),
                        self.nominal.twist)

    def __call__(self, rho: float, boost: int = 1, seed_offset: int = 0,
                 probe: bool = False) -> Problem1Result:
        warm = None
        if self.results and self.n_starts_warm > 0:
            near = sorted(self.results, key=lambda r: abs(r.rho - rho))[:self.n_starts_warm]
            warm = [r.twist for r in near] + [self.results[0].twist]
        seeds = [Seed.of(r) for r in self.results
                 if r.rho <= rho or r.verdict is Verdict.NOT_FORCE_CLOSURE]
        n = self.n_starts
        # quick steering (n_starts_probe set): only the re-checks run the NLP polish
        polish = boost > 1 or self.n_starts_probe is None
        local = self.method in ("decoupled", "nlp")
        if boost > 1:
            n = boost * self.plain_starts
            done = self.cold_run.get(rho, 0)
            if local and done < self.plain_starts:
                # the plain check's starts that a probe left out at this radius
                warm = (warm or []) + self.cold_twists(self.plain_starts)[done:]
        elif (probe and local and self.n_starts_probe is not None
              and self.n_starts_probe < self.plain_starts
              and any(0 < abs(r.rho - rho) <= PROBE_NEAR * rho for r in self.results)):
            n = self.n_starts_probe
        res = solve_problem1(self.problem, self.kappa, rho, method=self.method, n_starts=n,
                             rng=self.seed + seed_offset, warm=warm, seeds=seeds, tol=self.tol,
                             nominal=self.nominal, polish=polish)
        if seed_offset == 0 and boost == 1:
            self.cold_run[rho] = max(self.cold_run.get(rho, 0), n or self.plain_starts)
        self.results.append(res)
        say(f"  rho = {rho:.6f}: zeta* = {res.zeta_star:+.6e} ({res.verdict}, {res.time:.2f} s)",
                  self.progress)
        return res


#: a probe of the root search runs fewer cold starts when an earlier radius lies within this
#: fraction of it (see :class:`_ZetaOfRho`)
PROBE_NEAR = 0.5


class _Bracket:
    """The bracket [ρ1, ρ2] implied by all answers so far (nested regions).

    ρ2 is the smallest unsafe radius (not force-closure or undecided) or
    witness displacement; ρ1 the largest force-closure radius below ρ2.
    Local answers may contradict each other (force-closure at a radius above
    an unsafe one); the bracket then takes the unsafe side.
    """

    def __init__(self, rho_upper: float, margin: float = 0.0):
        self.margin = margin
        self.safe: list[tuple[float, float]] = []      # (rho, zeta*)
        self.unsafe: list[tuple[float, float]] = []    # (radius, zeta*)
        self.witness: Problem1Result | None = None
        self.undecided_from: float | None = None
        self.rho_upper = rho_upper

    def is_safe(self, res: Problem1Result) -> bool:
        """Force-closure, and (with a quality margin δ > 0) ζ* ≤ −δ at the worst placement found."""
        return res.verdict.safe and res.zeta_star <= -self.margin

    def is_witness(self, res: Problem1Result) -> bool:
        """A verified placement that refutes the radius: not force-closure, or (δ > 0) a
        force-closure placement whose ζ, attained at a concrete twist, exceeds −δ."""
        if res.verdict is Verdict.NOT_FORCE_CLOSURE:
            return True
        return (self.margin > 0 and res.verdict is Verdict.FORCE_CLOSURE
                and res.zeta_star > -self.margin)

    def add(self, res: Problem1Result):
        if self.is_safe(res):
            self.safe.append((res.rho, res.zeta_star))
            return
        self.unsafe.append((res.rho, res.zeta_star))
        if self.is_witness(res):
            r_w = res.displacement()
            self.unsafe.append((r_w, res.zeta_star))
            if self.witness is None or r_w < self.witness.displacement():
                self.witness = res
        elif self.undecided_from is None or res.rho < self.undecided_from:
            self.undecided_from = res.rho

    @property
    def rho2(self) -> float:
        return min([r for r, _ in self.unsafe], default=self.rho_upper)

    @property
    def rho1(self) -> float:
        r2 = self.rho2
        return max([r for r, _ in self.safe if r < r2], default=0.0)

    def left(self):
        """Force-closure (ρ, ζ*) below ρ2, by radius."""
        r2 = self.rho2
        return sorted((r, z) for r, z in self.safe if r < r2)

    def z2(self) -> float:
        r2 = self.rho2
        return min((z for r, z in self.unsafe if r == r2), default=0.0)

    def right(self):
        """Unsafe (radius, ζ*) at or above ρ2, by radius, one per ζ* value (a witness enters
        twice, at its radius and at its displacement: the smaller is kept)."""
        out, seen = [], set()
        for r, z in sorted(self.unsafe):
            if r >= self.rho2 and z not in seen:
                seen.add(z)
                out.append((r, z))
        return out

    def estimate(self, z0: float, stale: tuple = (0, 0)) -> float | None:
        """Where ζ*(ρ) crosses −δ inside (ρ1, ρ2), or None when the answers so far do not say.

        Three straight lines give estimates: the secant through the two largest
        force-closure radii (L), the one through the two smallest unsafe ones
        (R), and false position across the bracket (F), the Illinois way: the
        value at an end that ``stale = (k1, k2)`` probes in a row have not moved
        is halved k − 1 times, so that F cannot creep towards a root from one
        side. ζ*(ρ) is piecewise linear in ρ on a mesh, with jumps where a face of
        another normal enters the regions: then L passes ρ2 while R falls below
        ρ1, no line can be trusted, and the answer is None (a bisection step).
        Otherwise the mean of the estimates inside the bracket.
        """
        a, b = self.rho1, self.rho2
        d = self.margin
        left = self.left() or [(0.0, z0)]
        right = self.right()

        def line(p, q, wp=1.0, wq=1.0):
            (r0, g0), (r1, g1) = (p[0], wp * (p[1] + d)), (q[0], wq * (q[1] + d))
            return r0 - g0 * (r1 - r0) / (g1 - g0) if g1 > g0 and r1 != r0 else None

        L = line(left[-2], left[-1]) if len(left) >= 2 else None
        R = line(right[0], right[1]) if len(right) >= 2 else None
        F = (line(left[-1], (b, self.z2()), 0.5 ** max(stale[0] - 1, 0),
                  0.5 ** max(stale[1] - 1, 0)) if right and right[0][0] == b else None)
        if L is not None and R is not None and L >= b and R <= a:
            return None
        inside = [c for c in (L, R, F) if c is not None and math.isfinite(c) and a < c < b]
        return sum(inside) / len(inside) if inside else None

    def extrapolate(self, z0: float) -> float | None:
        """The left secant L alone (see :meth:`estimate`), wherever it falls."""
        left = self.left() or [(0.0, z0)]
        if len(left) < 2:
            return None
        (r0, g0), (r1, g1) = [(r, z + self.margin) for r, z in left[-2:]]
        return r1 - g1 * (r1 - r0) / (g1 - g0) if g1 > g0 else None

    def crossing(self) -> float:
        """The midpoint of [ρ1, ρ2], or, when lower, where the straight line through the
        largest ζ* found at each end crosses −δ (ζ*(ρ) is nearly linear across a
        narrow bracket; the largest values, as ζ* is a maximum, put the crossing
        nearest ρ1). Never above the midpoint: a witness that another search finds
        inside the bracket lies above the root, and so, far more often than not,
        above this value."""
        a, b = self.rho1, self.rho2
        mid = 0.5 * (a + b)
        za = max((z for r, z in self.safe if r == a), default=None)
        zb = max((z for r, z in self.unsafe if r == b), default=None)
        if za is None or zb is None or not za + self.margin < 0 < zb + self.margin:
            return mid
        return min(mid, a - (za + self.margin) * (b - a) / (zb - za))

    @property
    def upper_certified(self) -> float:
        return math.inf if self.witness is None else self.witness.displacement()


#: the secant search probes below ρ^U before evaluating it while the secant through the answers
#: below puts the root under this fraction of ρ^U
DEFER_UPPER = 0.8

#: how many times the cold re-check may refute the final ρ1 before Algorithm 2 gives up
MAX_RECHECKS = 6


#: root finders of Algorithm 2
ROOTS = ("bisection", "secant", "certified")


@single_blas_thread
@history_free
def solve_problem2(problem: UncertainGrasp, kappa: float = 1.0, rho_upper: float | None = None,
                   eps_rho: float = 1e-4, *, method: str = "decoupled", root: str = "bisection",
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
        certified bracket by SCIP sign decisions (:func:`solve_problem2_global`).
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
        within :data:`PROBE_NEAR` of an evaluated one (whose worst twist is a warm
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
    rng, n_starts, n_starts_warm, n_starts_probe = o.rng, o.n_starts, o.n_starts_warm, \
        o.n_starts_probe
    recheck_boost, tol, progress = o.recheck_boost, o.tol, o.progress
    margin = as_scalar(margin, "margin", minimum=0.0)
    if margin > 0 and (root == "certified" or method == "global"):
        raise InputError("margin", "a quality margin is not available with the certified "
                         "(global) root finder; use bisection or secant")
    if root == "certified" or method == "global":
        return solve_problem2_global(problem, kappa, rho_upper, eps_rho, progress=progress,
                                     tol=tol, rng=rng)
    kappa = check_kappa(kappa)
    eps_rho = check_rho(eps_rho, "eps_rho")
    if eps_rho <= 0:
        raise InputError("eps_rho", "must be > 0")
    if root not in ROOTS:
        raise InputError("root", f"unknown root finder {root!r} (expected one of "
                         f"{', '.join(ROOTS)})")
    ru_regular = problem.rho_upper_regular()
    if rho_upper is None:
        rho_upper = problem.default_rho_upper()
    rho_upper = check_rho(rho_upper, "rho_upper")
    if rho_upper > ru_regular * (1 + 1e-12) and not problem.allow_singular:
        raise InputError("rho_upper", f"{rho_upper:g} exceeds the regular bound rho^U = "
                         f"{ru_regular:.6g} of the contact surfaces")
    if not math.isfinite(rho_upper):
        raise InputError("rho_upper", "must be finite")
    prior = list(prior or [])
    for r in prior:
        if not isinstance(r, Problem1Result) or r.kappa != kappa or r.method != method or \
                (r.problem is not None and r.problem is not problem):
            raise InputError("prior", "must be Algorithm-1 results of this problem, kappa and "
                             "method")
    t0 = time.perf_counter()
    f = _ZetaOfRho(problem, kappa, method, rng, tol, n_starts, n_starts_warm, progress,
                   n_starts_probe, prior)
    say(f"Algorithm 2 ({root}, kappa = {kappa:g}, rho^U = {rho_upper:g}, eps = {eps_rho:g})",
              progress)
    br = _Bracket(rho_upper, margin)
    r0 = next((r for r in prior if r.rho == 0), None)
    if r0 is None:
        r0 = f(0.0)
    for r in prior:
        if r.rho <= rho_upper and r is not r0:
            br.add(r)
    br.add(r0)
    common = dict(rho_upper=rho_upper, eps_rho=eps_rho, kappa=kappa, method=method, margin=margin)
    iterations: list = []
    recheck_rows: list = []

    def result(rho_s, status, zeta_upper, rechecks=0, bracket=None):
        lower = 0.0 if (br.is_safe(r0) and r0.certified) else None
        upper = br.upper_certified
        rho1, rho2 = bracket if bracket is not None else (br.rho1, br.rho2)
        return Problem2Result(min(rho_s, upper), iterations, zeta0=r0.zeta_star,
                              zeta_upper=zeta_upper, status=status, rho1=rho1, rho2=rho2,
                              time=time.perf_counter() - t0, evaluations=f.evaluations,
                              witness=br.witness, results=f.results, rho_s_upper_certified=upper,
                              rho_s_lower_certified=lower, undecided_from=br.undecided_from,
                              rechecks=rechecks, recheck_iterations=recheck_rows,
                              problem=problem, **common)

    if not br.is_safe(r0):
        status = ("not force-closure at rho = 0" if r0.verdict is Verdict.NOT_FORCE_CLOSURE
                  else "undecided at rho = 0" if not r0.verdict.safe
                  else "quality margin not met at rho = 0")
        return result(0.0, status, math.nan, bracket=(0.0, 0.0))
    if rho_upper == 0:
        return result(0.0, "force-closure up to rho^U", r0.zeta_star, bracket=(0.0, 0.0))
    loop = 0
    misses = 0
    rechecks = 0
    stale = [0, 0]      # probes in a row that moved neither ρ1 nor ρ2 (for the Illinois step)

    def run(rho, phase="search", **kw):
        nonlocal loop
        rows = iterations if phase == "search" else recheck_rows
        if phase == "search":
            loop += 1
        rho1, rho2 = br.rho1, br.rho2
        res = f(rho, **kw)
        br.add(res)
        if phase == "search":
            stale[0] = 0 if br.rho1 != rho1 else stale[0] + 1
            stale[1] = 0 if br.rho2 != rho2 else stale[1] + 1
        row = {"loop": loop if phase == "search" else len(rows) + 1, "rho1": rho1,
               "rho2": rho2, "rho": rho, "zeta_star": res.zeta_star, "verdict": str(res.verdict)}
        if margin > 0:
            row["margin_met"] = br.is_safe(res)
        rows.append(row)
        return res

    w = 0.45 * eps_rho
    if root == "secant":
        # answers from below ρ^U at hand (a smaller ρ^U's run): while their secant puts the
        # root well inside, probe there first; ρ^U is evaluated only if no probe is unsafe
        s = br.extrapolate(r0.zeta_star)
        while s is not None and s < DEFER_UPPER * rho_upper and len(br.left()) >= 2:
            rho = max(s - w, br.rho1 + 2 * w)
            if rho >= rho_upper - 2 * w:
                break
            if not br.is_safe(run(rho, probe=True)):
                break
            s = br.extrapolate(r0.zeta_star)
    rU = None if br.unsafe else f(rho_upper)
    if rU is not None:
        br.add(rU)
    if rU is not None and br.is_safe(rU):
        zU = rU.zeta_star
        if recheck_boost >= 1 and recheck_upper:
            rc = f(rho_upper, boost=recheck_boost, seed_offset=7919)
            br.add(rc)
            zU = max(zU, rc.zeta_star)
        if br.rho2 >= rho_upper and not br.unsafe:
            return result(rho_upper, "force-closure up to rho^U", zU,
                          bracket=(rho_upper, rho_upper))

    while True:
        while br.rho2 - br.rho1 > eps_rho:
            rho1, rho2 = br.rho1, br.rho2
            if root == "bisection":
                run(0.5 * (rho1 + rho2))
                continue
            # one probe at a time, placed by the estimate of the root (re-estimated after each
            # answer): 0.45 ε below it, so that the next probe, 0.9 ε above, closes the
            # bracket; a probe within 0.9 ε of an end of the bracket sits exactly 0.9 ε from
            # it (its answer either way leaves a bracket of width ≤ ε or moves that end).
            # Two misses in a row (the answer on the other side of the estimate) or no
            # estimate: a bisection step
            s = br.estimate(r0.zeta_star, tuple(stale)) if misses < 2 else None
            if s is None:
                rho, misses = 0.5 * (rho1 + rho2), 0
            elif rho2 - rho1 <= 4 * w:
                rho = rho1 + 2 * w if s - rho1 <= rho2 - s else rho2 - 2 * w
            else:
                rho = min(max(s - w, rho1 + 2 * w), rho2 - 2 * w)
            res = run(rho, probe=True)
            if s is not None:
                hit = br.is_safe(res) == (rho <= s)
                misses = 0 if hit or br.rho2 - br.rho1 <= eps_rho else misses + 1
        # the final ρ1: a cold search with more starts and another seed must agree
        rho1 = br.rho1
        if rho1 <= 0 or rechecks >= MAX_RECHECKS or recheck_boost < 1:
            break
        rc = run(rho1, "recheck", boost=recheck_boost, seed_offset=7919 * (rechecks + 1))
        if br.is_safe(rc):
            break
        rechecks += 1
    status = root if br.rho2 - br.rho1 <= eps_rho else "recheck limit"
    rho_s = br.crossing() if root == "secant" else 0.5 * (br.rho1 + br.rho2)
    return result(rho_s, status, math.nan if rU is None else rU.zeta_star,
                  rechecks)


def certify_result(res: Problem2Result, problem: UncertainGrasp, *,
                   time_limit: float = 10.0) -> Problem2Result:
    """Prove a lower end of ρ^S over whole regions (:func:`conegrasp.proof.prove_radius`).

    The proof starts just below the local ``rho_s`` (or ρ^U when the grasp held up to it).
    Its proven radius becomes ``rho_s_lower_certified``; a verified witness the branching
    meets below ``rho_s_upper_certified`` lowers it, and ``rho_s`` with it, so the result
    never reports a ρ^S above a witness it found. Updates ``res`` in place and returns it.
    """
    from .proof import prove_radius

    if res.margin > 0 or res.method == "global":
        return res
    top = res.rho_s if res.rho_s > 0 else 0.0
    proof = prove_radius(problem, res.kappa, top, time_limit=time_limit)
    res.certificate = proof
    if proof.rho_proven is not None:
        res.rho_s_lower_certified = max(res.rho_s_lower_certified or 0.0, proof.rho_proven)
    w = proof.witness
    if w is not None and w.displacement < res.rho_s_upper_certified:
        res.rho_s_upper_certified = w.displacement
        res.rho_s = min(res.rho_s, w.displacement)
    if res.rho_s_lower_certified is not None and res.rho_s < res.rho_s_lower_certified:
        res.rho_s = res.rho_s_lower_certified
    return res


# ---------------------------------------------------------------------------
# root="certified": a proven bracket of ρ^S by SCIP sign decisions
# ---------------------------------------------------------------------------

#: the local Algorithm 2 that finds the upper end runs to a bracket of this fraction of ρ^U
#: (its witness radius, not its bracket, is what the global search uses)
LOCAL_EPS = 2e-3

#: seconds of one proving decision when no other limit applies
PROOF_TIME_LIMIT = 60.0


@history_free
def solve_problem2_global(problem: UncertainGrasp, kappa: float = 1.0, rho_upper: float | None = None,
                          eps_rho: float = 1e-4, *, progress: bool = False,
                          time_limit: float = PROOF_TIME_LIMIT, screen_time: float = 2.0,
                          total_time_limit: float = 600.0, tol: Tolerances = DEFAULT,
                          rng=0) -> Problem2Result:
    """Certified bracket [rho_s_lower, rho_s_upper_certified] of ρ^S(κ).

    Regions are nested in ρ, so a proof of force-closure at ρ covers every
    smaller radius and a witness lying within radius ρ_w proves ρ^S ≤ ρ_w.
    Witnesses are cheap and proofs are expensive (roughly in proportion to
    1/|ζ*(ρ)|, so hardest near the root), hence:

    1. *Upper end* — the local Algorithm 2 (block ascent, every witness
       re-verified in numpy) gives the smallest radius with a verified
       not-force-closure placement; a SCIP sign decision at ρ^U covers the
       case where it finds none.
    2. *Proofs from below* — force-closure at ρ = 0 is the certified oracle's;
       then SCIP proves force-closure at trial radii that climb from well
       below the upper end towards it (each trial halves the distance to the
       upper end). A trial that runs out of time (``time_limit`` seconds) is
       retried halfway down; a witness that SCIP finds moves the upper end.

    The search stops when the bracket is narrower than ε_ρ, or when
    ``total_time_limit`` is reached (``time_limit_hit``), returning the
    bracket proven so far.

    Parameters
    ----------
    problem : UncertainGrasp
    kappa : float
        κ ≥ 1.
    rho_upper : float, optional
        ρ^U (default :meth:`UncertainGrasp.default_rho_upper`).
    eps_rho : float
        Target bracket width (length units).
    time_limit : float
        Seconds for each proving decision.
    screen_time : float
        Seconds for the decision at ρ^U when the local search found no witness.
    total_time_limit : float
        Seconds for the whole bracket.
    progress : bool
        One line per decision on stderr.

    Returns
    -------
    Problem2Result
        ``method="global"``; ``rho_s`` is the proven lower end, ``rho1``/``rho2`` the proven
        bracket (``rho_s_lower``, ``rho_s_upper_certified``). ``status`` is ``"bracketed"`` when the
        width is ≤ ε_ρ, otherwise it says why not.
    """
    t0 = time.perf_counter()
    kappa = check_kappa(kappa)
    ru = problem.default_rho_upper() if rho_upper is None else check_rho(rho_upper, "rho_upper")
    eps_rho = as_positive(eps_rho, "eps_rho")
    total_time_limit = as_positive(total_time_limit, "time_limit")
    if math.isinf(ru):
        raise InputError("rho_upper", "the global method needs a finite rho^U")
    check_regions(problem.regions(ru))
    st = {"lo": -math.inf, "hi": math.inf, "wit": None}
    iterations = []

    def left() -> float:
        return total_time_limit - (time.perf_counter() - t0)

    def record(rho, decision, zl, zu, t, phase):
        row = {"loop": len(iterations) + 1, "rho1": _finite(st["lo"]), "rho2": _finite(st["hi"]),
               "rho": rho, "zeta_star": zl, "verdict": str(DECISIONS[decision]),
               "decision": decision, "zeta_lower": zl, "zeta_upper": zu, "time": t,
               "phase": phase}
        iterations.append(row)
        if decision == "force-closure":
            st["lo"] = max(st["lo"], rho)
        say(f"  [global rho^S] loop {row['loop']} ({phase}): rho = {rho:.6g} -> "
                  f"{decision} (zeta in [{zl:.3e}, {zu:.3e}], {t:.2f} s); bracket "
                  f"[{st['lo']:.6g}, {st['hi']:.6g}], {max(left(), 0):.0f} s left", progress)

    def decide(rho, limit, phase):
        d = decide_sign(problem, kappa, rho, time_limit=max(0.1, min(limit, left())), tol=tol,
                        rng=rng)
        if d.decision == "witness":
            r_w = min(rho, d.witness.radius)
            if r_w < st["hi"]:
                st["hi"], st["wit"] = r_w, d.witness.as_result(problem, kappa)
        record(rho, d.decision, d.zeta_lower, d.zeta_upper, d.time, phase)
        return d.decision

    # ρ = 0: the certified fixed-contact oracle
    t1 = time.perf_counter()
    o0 = Oracle(tol=tol, value=False, rng=rng).test(problem.grasp, kappa)
    v0 = o0.verify().ok
    dec0 = ("force-closure" if o0.force_closure is True and v0 else
            "witness" if o0.force_closure is False and v0 else "undecided")
    if dec0 == "witness":
        st["hi"] = 0.0
    record(0.0, dec0, o0.zeta_lower, o0.zeta_upper, time.perf_counter() - t1, "oracle")
    status = "bracketed"
    limit_hit = False
    if dec0 == "witness":
        status = "not force-closure at rho = 0"
    elif dec0 == "undecided":
        status = "undecided at rho = 0"
    else:
        # 1. the upper end from the local Algorithm 2 (verified witnesses only)
        t1 = time.perf_counter()
        loc = solve_problem2(problem, kappa, ru, max(eps_rho, LOCAL_EPS * ru), rng=rng,
                             tol=tol, recheck_boost=0)
        if loc.witness is not None and loc.rho_s_upper_certified < st["hi"]:
            st["hi"] = loc.rho_s_upper_certified
            st["wit"] = loc.witness
        record(loc.rho_s_upper_certified, "witness" if loc.witness is not None else "undecided",
               -math.inf if loc.witness is None else loc.witness.zeta_star, math.inf,
               time.perf_counter() - t1, "local")
        if not math.isfinite(st["hi"]) and decide(ru, max(screen_time, time_limit), "end") \
                == "force-closure":
            status = "force-closure up to rho^U"
        # 2. proofs from below, climbing towards the upper end
        cap = st["hi"] if math.isfinite(st["hi"]) else ru
        while status == "bracketed" and st["hi"] - st["lo"] > eps_rho:
            if left() <= 0.1:
                status, limit_hit = "time limit", True
                break
            if len(iterations) > 200:
                status = "iteration limit"
                break
            hi = min(cap, st["hi"]) if math.isfinite(st["hi"]) else cap
            lo = max(st["lo"], 0.0)
            if hi - lo <= eps_rho:  # the proofs stalled just below a failed trial
                status = "proof not reached (time limit per decision, or zeta* within the " \
                         "safety margin)"
                break
            trial = lo + 0.5 * (hi - lo) if hi - lo > 2 * eps_rho else hi - 0.9 * eps_rho
            if math.isfinite(st["hi"]) and st["hi"] - lo <= 2 * eps_rho:
                trial = st["hi"] - 0.9 * eps_rho
            d = decide(trial, time_limit, "proof")
            if d == "undecided":
                cap = trial
            elif d == "witness":
                cap = min(cap, st["hi"])
    lo, hi = st["lo"], st["hi"]
    return Problem2Result(max(lo, 0.0) if math.isfinite(lo) else 0.0, iterations, ru, eps_rho,
                          kappa, "global", float(o0.zeta_lower), math.nan, status,
                          lo, hi, time.perf_counter() - t0, len(iterations), witness=st["wit"],
                          rho_s_upper_certified=hi,
                          rho_s_lower_certified=lo if math.isfinite(lo) else None,
                          time_limit_hit=limit_hit, problem=problem)


def _finite(x: float):
    """x, or None when it is ±inf (an end of the bracket not yet known; JSON-safe)."""
    return float(x) if math.isfinite(x) else None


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
        from .jsonable import jsonable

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
        from .display import html_table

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
                   eps_rho: float = 1e-4, *, method: str = "decoupled", root: str = "bisection",
                   rng=0, with_critical: bool = True, tol: Tolerances = DEFAULT,
                   progress: bool = False, margin: float = 0.0) -> CurveResult:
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
        say(f"Algorithm 3: kappa {i + 1}/{len(ks)} = {k:g}", progress)
        out.append(solve_problem2(problem, k, rho_upper, eps_rho, method=method, root=root,
                                  rng=rng, tol=tol, progress=progress, margin=margin))
    fc = None
    if any(math.isinf(k) for k in ks):
        fc = [r for k, r in zip(ks, out) if math.isinf(k)][0].rho_s > 0
    crit = critical_kappa(problem, tol=tol) if with_critical else None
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
