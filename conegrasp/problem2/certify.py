"""A proof of ρ^S's lower end over whole regions for a local Algorithm-2 result
(:func:`conegrasp.proof.prove_radius`)."""

from __future__ import annotations

import math

from ..uncertain import UncertainGrasp
from .result import Problem2Result


def certify_result(res: Problem2Result, problem: UncertainGrasp, *,
                   time_limit: float = 10.0) -> Problem2Result:
    """Prove a lower end of ρ^S over whole regions (:func:`conegrasp.proof.prove_radius`).

    The proof starts just below the local ``rho_s`` (or ρ^U when the grasp held up to it).
    Its proven radius becomes ``rho_s_lower_certified``; a verified witness the branching
    meets below ``rho_s_upper_certified`` lowers it, and ``rho_s`` with it, so the result
    never reports a ρ^S above a witness it found, nor above a radius where the branching met
    a plateau (a placement with ζ* = 0 that is neither proven nor strictly separating: unsafe).
    Updates ``res`` in place and returns it.
    """
    from ..proof import prove_radius

    if res.margin > 0 or res.method == "global":
        return res
    top = res.rho_s if res.rho_s > 0 else 0.0
    ceiling = res.rho_s_upper_certified
    proof = prove_radius(problem, res.kappa, top, time_limit=time_limit,
                         ceiling=ceiling if math.isfinite(ceiling) else None)
    res.certificate = proof
    if proof.rho_proven is not None:
        res.rho_s_lower_certified = max(res.rho_s_lower_certified or 0.0, proof.rho_proven)
    w = proof.witness
    if w is not None and w.displacement < res.rho_s_upper_certified:
        res.rho_s_upper_certified = w.displacement
        res.rho_s = min(res.rho_s, w.displacement)
    if proof.plateau < res.rho_s:
        # a placement with ζ* = 0 (neither proven nor strictly separating) counts as unsafe
        res.rho_s = proof.plateau
    if res.rho_s_lower_certified is not None and res.rho_s < res.rho_s_lower_certified:
        res.rho_s = res.rho_s_lower_certified
    return res


BRACKET_STARTS = 8
"""Cold starts of the one Algorithm-1 search of :func:`bracket_two` above Nguyen's radius
(a plain ``check``'s; with no NLP polish: a witness is the oracle's to verify, and on the
planner's capsule the polish found none the starts had not, at twice the cost)."""


def bracket_two(problem: UncertainGrasp, kappa: float = 1.0, *, top: float,
                eps_rel: float = 0.01, rel_tol: float = 2e-3, time_limit: float = 10.0,
                guess: float | None = None, oracle=None,
                searched: list | None = None) -> Problem2Result | None:
    """ρ^S of two soft contacts bracketed by a proof and a witness, with no Algorithm 2.

    1. The largest radius ρ_N ≤ ``top`` at which Nguyen's condition holds on the regions'
       pieces (:func:`conegrasp.proof.nguyen.largest_radius`, to ``rel_tol``; no conic
       program), proven over the regions there by :func:`conegrasp.proof.certify_regions`
       (every product a Nguyen leaf).
    2. One Algorithm-1 search (:func:`~conegrasp.problem1.solve_problem1`) at
       ρ_N (1 + ``eps_rel``): a verified not-force-closure placement there closes the
       bracket [ρ_N, its displacement].

    Then ``rho_s`` = ``rho_s_lower_certified`` = ρ_N (ρ^S to ``eps_rel``, the proven end) and
    ``rho_s_upper_certified`` the witness's displacement; status ``"bracket"``. When the
    condition holds at ``top``, ρ^S ≥ ``top`` is proven (status ``"force-closure up to
    rho^U"``, no witness). None when this route does not answer (the condition does not apply
    or holds nowhere, the proof fails, or the search finds no witness: torsion holds the
    grasp past Nguyen's radius); the caller then runs Algorithm 2 and its proof
    (:func:`conegrasp.batch.score_problem`, ``rho_method="bracket"``), and when the search ran
    and found no witness, its answer is appended to ``searched`` (a list) for Algorithm 2 to
    start from (``growing_problem2(prior=...)``).
    """
    import time

    from ..grasp import check_kappa, check_rho
    from ..oracle import Oracle
    from ..problem1 import solve_problem1
    from ..proof import nguyen
    from ..proof.branch import certify_regions
    from ..proof.results import RadiusProof

    t0 = time.perf_counter()
    kappa = check_kappa(kappa)
    top = check_rho(top, "top")
    g = problem.grasp
    mu, mu_s = g.friction(kappa)
    if g.m != 2 or not nguyen.applicable(g.types, mu, mu_s) or not top > 0:
        return None
    got = nguyen.largest_radius(problem, top, kappa, rel_tol=rel_tol,
                                deadline=t0 + time_limit, guess=guess)
    if got is None or not got[0] > 0:
        return None
    lo, _, at_top = got
    oracle = oracle if oracle is not None else Oracle(value=False)
    left = max(0.05, time_limit - (time.perf_counter() - t0))
    pr = certify_regions(problem, lo, kappa, oracle=oracle, time_limit=left)
    if not pr.proven:
        return None
    attempts = [(lo, pr.status)]
    if at_top:
        proof = RadiusProof(lo, pr, None, math.inf, attempts, "proven (Nguyen's condition "
                            "holds at rho^U)", time.perf_counter() - t0)
        return Problem2Result(lo, [], top, 0.0, kappa, "nguyen-bracket", math.nan, math.nan,
                              "force-closure up to rho^U", lo, math.inf,
                              time.perf_counter() - t0, 0, rho_s_lower_certified=lo,
                              certificate=proof, problem=problem)
    rw = lo * (1.0 + eps_rel)
    w = solve_problem1(problem, kappa, rw, n_starts=BRACKET_STARTS, polish=False)
    if not (w.force_closure is False and w.certified):
        if searched is not None:      # for the caller's Algorithm 2: a lower end to start from
            searched.append(w)
        return None
    up = float(w.displacement())
    if up < lo:       # a verified witness inside a proven radius: a bug, never hidden
        raise RuntimeError(f"a verified witness at {up!r} lies below the proven radius {lo!r}")
    proof = RadiusProof(lo, pr, None, up, attempts, "proven (Nguyen's condition)",
                        time.perf_counter() - t0)
    it = {"loop": 1, "rho1": lo, "rho2": rw, "rho": rw, "zeta_star": float(w.zeta_star),
          "verdict": "not force-closure"}
    return Problem2Result(lo, [it], rw, rw - lo, kappa, "nguyen-bracket", math.nan,
                          float(w.zeta_star), "bracket", lo, rw, time.perf_counter() - t0, 1,
                          witness=w, results=[w], rho_s_upper_certified=up,
                          rho_s_lower_certified=lo, certificate=proof, problem=problem)
