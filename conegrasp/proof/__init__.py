"""Proofs of force-closure over whole regions: branch and bound over products of pieces.

:func:`certify_regions` answers Problem 1 *with a proof* at one radius ρ: every region R_i
is covered by flat convex pieces (:mod:`.pieces`); for each product of one piece per contact
a certificate is sought —

1. for two contacts with friction, one of them soft, Nguyen's geometric condition
   (:mod:`.nguyen`: the segment between the contacts inside both cones at every placement);
2. otherwise, or where that fails, the affine-force-policy SOCP of :mod:`.affine` (contact
   forces that adapt linearly to the placement realise 12 wrenches around the origin with an
   error bound below the inradius).

A product that neither proves is tested at its centre placement by the certified
fixed-contact oracle: a verified not-force-closure there is a **witness** (the placement lies
in the regions: the answer is "not force-closure", proven); an undecided centre (ζ* = 0
within the band, as where contacts can merge into an antipodal pair) makes the answer
**undecided** (a plateau counts as unsafe); otherwise the piece that contributes most to the
error bound is split in two (:func:`.pieces.split`) and both products are queued, the worst
first. The answer is **proven** when every product is; ``time_limit`` and ``max_products``
bound the work (the answer is then undecided, with the reason).

How many-contact grasps are handled: a product is split one piece at a time (the piece the
error bound blames), so the work grows with how close ρ is to ρ^S, not as pieces^m; the
affine policy makes the error second order in the piece size on flat pieces, so few splits
are needed away from ρ^S.

:func:`prove_radius` finds the largest radius it can prove below a given upper end (the
local search's ρ^S or its witness radius), lowering that upper end whenever the branching
meets a witness below it.

Evidence (:meth:`RegionProof.verify`) is re-checked in numpy: each leaf product's Nguyen
margin or (x0, K) with its error bound and residuals, and the witness's twist against the
dual cones at its placement (the oracle's own check).
"""

from __future__ import annotations

from .branch import MAX_PRODUCTS, MIN_PIECE_REL, certify_regions  # noqa: F401
from .radius import FIRST_GAP, TIGHTEN_SHARE, prove_radius  # noqa: F401
from .results import RadiusProof, RegionProof, TwistPart, Witness  # noqa: F401

__all__ = ["certify_regions", "prove_radius", "RegionProof", "RadiusProof", "Witness",
           "TwistPart"]
