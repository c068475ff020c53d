"""Two contacts with friction, one of them soft: Nguyen's geometric certificate over pieces.

**The fact.** Two contacts at distinct points p_1, p_2 with friction (μ_1, μ_2 > 0), at least
one of them a soft finger with μ_s > 0, form a force-closure grasp when the segment between
them lies strictly inside both friction cones (Nguyen, "Constructing force-closure grasps",
1988): with d = (p_2 − p_1)/‖p_2 − p_1‖, angle(d, n_1) < atan μ_1 and angle(−d, n_2) < atan μ_2.
Proof: a squeeze f_1 = λd, f_2 = −λd (zero torsion) is an internal force (Σ wrenches = 0)
strictly inside the product of cones, and G is onto R^6 (the two point forces span every
wrench but the torque about the line p_1p_2, which the soft contact's torsion about n_i gives
because n_i·d ≠ 0); a grasp map onto R^6 with an internal force inside the cones is
force-closure (Murray, Li & Sastry, Prop. 5.2). The condition ignores what torsion adds, so
it is sufficient, not necessary.

**Over two pieces.** The condition "p_2 − p_1 lies in the open cone of axis n_1 and half-angle
α_1" is convex in (p_1, p_2): g_1(x) = ‖x − (n_1·x) n_1‖ − tan α_1 (n_1·x) < 0 with x = p_2 − p_1
is a convex function, so its maximum over the Minkowski difference of two convex polygons is
attained at a difference of vertices. The pieces' outer polygons (:mod:`.pieces`) contain the
pieces, so checking all vertex pairs proves the condition for every placement of the product.
A normal that turns by at most δ_i on its piece shrinks the half-angle to α_i = atan μ_i − δ_i.
A curved piece (a patch cell) is known by its centre and radius: g is (1/cos α)-Lipschitz, so
the slack at the centres' difference, less (s_1 + s_2)/cos α, bounds it over the cell pair.
"""

from __future__ import annotations

import math

import numpy as np

from ..cones.models import ContactType

STRICT = 1e-9
"""The cone condition must hold with g ≤ −STRICT·‖x‖ (strictly inside, beyond round-off)."""


def applicable(types, mu, mu_s) -> bool:
    """Does the certificate apply: two contacts with μ > 0, at least one soft with μ_s > 0?"""
    if len(types) != 2:
        return False
    if any(t is ContactType.FPC or m <= 0 for t, m in zip(types, mu)):
        return False
    return any(t.is_soft and s > 0 for t, s in zip(types, mu_s))


def margin(p1, p2, mu1: float, mu2: float) -> float:
    """The worst normalised cone slack over a product of two pieces (> 0: proven).

    Returns min over vertex pairs and both contacts of (tan α_i (n_i·x) − ‖x_⊥‖)/‖x‖, with
    x = v_2 − v_1 for contact 1 and v_1 − v_2 for contact 2 (the sine-like margin of the
    segment inside the cone); −inf if a cone has no opening left after the normal's turn.
    """
    V1, V2 = p1.points(), p2.points()
    slack = 0.0
    if V1 is None or V2 is None:
        # a curved piece: only its centre and radius are known; g is (1/cos α)-Lipschitz
        V1 = (p1.center if V1 is None else V1).reshape(-1, 3)
        V2 = (p2.center if V2 is None else V2).reshape(-1, 3)
        slack = (p1.radius if p1.points() is None else 0.0) + \
            (p2.radius if p2.points() is None else 0.0)
    X = V2[None, :, :] - V1[:, None, :]                      # (k1, k2, 3)
    out = math.inf
    for x, piece, mu in ((X, p1, mu1), (-X, p2, mu2)):
        ang = math.atan(mu) - piece.normal_dev
        if ang <= 0:
            return -math.inf
        n = piece.normal
        xn = x @ n
        perp = np.linalg.norm(x - xn[..., None] * n, axis=-1)
        nx = np.linalg.norm(x, axis=-1)
        if np.any(nx <= 0):
            return -math.inf
        g = math.tan(ang) * xn - perp - slack / math.cos(ang)
        out = min(out, float(np.min(g / (nx + slack))))
    return out


def proves(p1, p2, mu1: float, mu2: float) -> bool:
    """Nguyen's condition holds for every placement of the two pieces."""
    return margin(p1, p2, mu1, mu2) > STRICT


def region_margin(problem, rho: float, kappa: float = 1.0, *, max_products: int = 4000) -> float:
    """The worst :func:`margin` over the products of the initial pieces of the regions of
    radius ρ (:func:`~conegrasp.proof.pieces.region_pieces`, as
    :func:`~conegrasp.proof.certify_regions` starts them): > :data:`STRICT` when Nguyen's
    condition holds for every placement, so that ``certify_regions`` at ρ proves every
    product by it, with no conic program and no split. NaN when the certificate does not
    apply, a region is not supported or the products exceed ``max_products`` (the
    branching says why).

    The margin does not grow with ρ (a region of a smaller radius lies in the larger one's
    pieces), so the largest radius it proves is bracketed by a root search
    (:func:`~conegrasp.proof.prove_radius`)."""
    from ..errors import InputError, RegionError
    from .pieces import UnsupportedRegion, region_pieces

    g = problem.grasp
    mu, mu_s = g.friction(kappa)
    if not applicable(g.types, mu, mu_s):
        return math.nan
    try:
        cover = [region_pieces(i, reg) for i, reg in enumerate(problem.regions(rho))]
    except (UnsupportedRegion, RegionError, InputError):
        return math.nan
    if len(cover[0]) * len(cover[1]) > max_products:
        return math.nan
    out = math.inf
    for a in cover[0]:
        for b in cover[1]:
            out = min(out, margin(a, b, float(mu[0]), float(mu[1])))
    return out
