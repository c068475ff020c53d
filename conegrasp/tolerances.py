"""Numerical tolerances, all in one place.

Quantities with units of length (positions, radii) are absolute in the grasp's
own length unit; margins ζ are compared after scaling by the grasp's
characteristic length (see :func:`conegrasp.grasp.Grasp.scale`), because a twist
u = [ε; φ] mixes translation and rotation and ζ grows with the lever arms.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    """Tolerances used by the oracle, the searches and the verifiers.

    Attributes
    ----------
    zero_margin : float
        |ζ| below ``zero_margin * scale`` counts as zero: a twist with
        ζ(u) ≥ -zero_margin*scale is accepted as a consistent-motion certificate
        (round-off level, far below solver accuracy).
    decision : float
        A fixed-contact verdict whose deciding quantity (the closure program's
        s*) lies within ``decision`` of zero is reported as undecided (solver
        accuracy level).
    margin_decision : float
        A local answer to Problem 1 whose best ζ lies within
        ``margin_decision * scale`` below zero is undecided rather than
        force-closure (:func:`conegrasp.verdict.decide_local`): ζ is attained
        at a concrete twist and placement, so this is the band in which a
        converged local search cannot tell a degenerate ζ* = 0 from a tiny
        negative one. Algorithms 2 and 3 count such radii as unsafe.
    cone : float
        Allowed violation of a friction cone by certificate forces, relative
        to the normal-force magnitude.
    equilibrium : float
        Allowed residual ||G f - w|| of certificate forces, relative to ||w||.
    barycentric : float
        Force-closure evidence mapped from another frame passes when the
        origin's barycentric coordinates in the realised simplex all exceed this.
    rank : float
        Relative singular-value threshold below which G is rank-deficient.
    unit_normal : float
        Allowed deviation of a given normal's norm from 1 before it is
        rejected (normals are normalised when within it, rejected when zero).
    on_surface : float
        Largest distance (length units) of a placement from its surface that
        still counts as on the surface.
    solver_eps : float
        Absolute/relative gap and feasibility tolerance requested from Clarabel.
    """

    zero_margin: float = 1e-10
    decision: float = 1e-7
    margin_decision: float = 1e-8
    cone: float = 1e-7
    equilibrium: float = 1e-6
    rank: float = 1e-10
    barycentric: float = 1e-9
    unit_normal: float = 1e-6
    on_surface: float = 1e-6
    solver_eps: float = 1e-10


DEFAULT = Tolerances()
