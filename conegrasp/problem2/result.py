"""What Algorithm 2 returns: :class:`Problem2Result` (ρ^S for one κ, with its bracket, its
proven ends and the evidence) and :class:`Problem2Verification` (its re-check in numpy)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..cones.margin import contact_margins
from ..numerics import DEFAULT
from ..problem1 import Problem1Result, Problem1Verification
from ..uncertain import UncertainGrasp
from ..verdict import Verdict


@dataclass
class Problem2Result:
    """ρ^S for one κ (Algorithm 2).

    Attributes
    ----------
    rho_s : float
        Supremum radius without loss of force-closure: the midpoint of the
        final bracket (``root="secant"``: or, when lower, where the straight
        line through ζ* at its two ends crosses −δ; see :meth:`~conegrasp.problem2.bracket.Bracket.crossing`),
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
        The proof over whole regions (:func:`~conegrasp.problem2.certify.certify_result`), when asked for: its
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
        from ..jsonable import jsonable, none_if_inf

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
        from ..display import html_table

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
