"""Proofs of force-closure over whole regions: branch and bound over products of pieces.

:func:`certify_regions` answers Problem 1 *with a proof* at one radius ρ: every region R_i
is covered by pieces (:mod:`.pieces`: flat convex cells of planes and mesh faces, groups of
faces, parameter cells of cylinders, spheres and tori); for each product of one piece per
contact a certificate is sought —

1. for two contacts with friction, one of them soft, Nguyen's geometric condition
   (:mod:`.nguyen`: the segment between the contacts inside both cones at every placement);
2. the twist certificate (:mod:`.twist`, with :mod:`.cells`, :mod:`.twist_model`,
   :mod:`.twist_programs`): a placement fails exactly when some twist separates it, and for a
   fixed rotation axis the contacts decouple, so the proof branches over the 2-sphere of axes,
   one small SOCP per cell (three or more contacts on planes and meshes);
3. the affine-force-policy SOCP of :mod:`.affine` (contact forces that adapt linearly to the
   placement realise 12 wrenches around the origin with an error bound below the inradius;
   two contacts, and parameter cells of curved patches).

A product that does not prove is tested at its centre placement by the certified
fixed-contact oracle: a verified not-force-closure there is a **witness** (the placement lies
in the regions: the answer is "not force-closure", proven); an undecided centre or a twist cell
at the smallest size that is neither proven nor separating is a **plateau** (unsafe);
otherwise the piece the error bound blames is split (:func:`.pieces.split`) and the products
are queued. The answer is **proven** when every product is; :class:`ProofOptions`
(``time_limit``, ``max_products``, ``method``) bounds the work and says how.

:func:`prove_radius` (:mod:`.radius`) finds the largest radius it can prove below a given upper
end (the local search's ρ^S or its witness radius), lowering that upper end whenever the
branching meets a witness below it; :mod:`.branch` holds the branching, :mod:`.results` the
answers and their numpy re-checks (:meth:`RegionProof.verify`: each leaf's Nguyen margin,
twist cells or (x0, K) with its error bound and residuals, and the witness's twist against the
dual cones at its placement).
"""

from __future__ import annotations

from .branch import MIN_PIECE_REL, certify_regions  # noqa: F401
from .options import MAX_PRODUCTS, ProofOptions  # noqa: F401
from .radius import FIRST_GAP, TIGHTEN_SHARE, prove_radius  # noqa: F401
from .results import RadiusProof, RegionProof, TwistPart, Witness  # noqa: F401

__all__ = ["certify_regions", "prove_radius", "ProofOptions", "RegionProof", "RadiusProof", "Witness",
           "TwistPart"]
