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
