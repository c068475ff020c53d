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
A face group is covered by the hull of its faces' clipped polygons (:func:`cover`); a curved
piece (a patch cell) is known by its centre and radius: g is (1/cos α)-Lipschitz, so the slack
at the centres' difference, less (s_1 + s_2)/cos α, bounds it over the cell pair (and any
cover's slack s_i the same way).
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


HULL_POINTS = 5000
"""A face group with more hull points than this is covered by its ball (centre and radius)."""


def cover(piece) -> tuple[np.ndarray, float]:
    """(V, s): points whose convex hull comes within s of every point of the piece.

    A flat piece: its outer polygon (s = 0). A face group (:class:`~.pieces.FaceGroup`): the
    vertices of the hull of its faces' clipped polygons (s = 0; a flat group's are found in
    its plane, s then twice the corners' largest distance from that plane), which is exact
    where the ball of its centre and radius loses up to 1/cos α − 1 (12 % of the radius at
    μ = 0.5). Any other piece (a patch cell, a group past :data:`HULL_POINTS`): its centre,
    s its radius. Computed once per piece. :func:`margin` tries the ball first (one point per
    group) and the hull only where the ball does not prove: on 36 random antipodal pad pairs of
    a capsule, a 32-gon cylinder and a box the proven radii are the same and bracket_two takes
    5–18 % more CPU; on a cylinder's end pinch the hull proves the regular radius 14.93 where
    the ball stopped at 13.06."""
    hull = getattr(piece, "hull", None)   # only a face group has one
    if hull is None or not 0 < len(hull) <= HULL_POINTS:
        return _ball(piece)
    got = getattr(piece, "_nguyen_cover", None)
    if got is None:
        got = _hull_vertices(np.asarray(hull, float)) or _ball(piece)
        try:
            object.__setattr__(piece, "_nguyen_cover", got)
        except (AttributeError, TypeError):
            pass
    return got


def _hull_vertices(V: np.ndarray):
    """(the vertices of hull(V), slack) or None (see :func:`cover`)."""
    from scipy.spatial import ConvexHull, QhullError

    if len(V) <= 4:
        return V, 0.0
    try:
        return V[ConvexHull(V).vertices], 0.0
    except (QhullError, ValueError):
        pass
    c = V.mean(axis=0)
    Wt = np.linalg.svd(V - c, full_matrices=False)[2]
    off = float(np.max(np.abs((V - c) @ Wt[2])))
    try:
        idx = ConvexHull((V - c) @ Wt[:2].T).vertices
    except (QhullError, ValueError):
        return None
    return V[idx], 2.0 * off


def margin(p1, p2, mu1: float, mu2: float) -> float:
    """The worst normalised cone slack over a product of two pieces (> 0: proven).

    Returns min over vertex pairs and both contacts of (tan α_i (n_i·x) − ‖x_⊥‖)/‖x‖, with
    x = v_2 − v_1 for contact 1 and v_1 − v_2 for contact 2 (the sine-like margin of the
    segment inside the cone); −inf if a cone has no opening left after the normal's turn.
    """
    ball = _margin(p1, p2, mu1, mu2, _ball(p1), _ball(p2))
    if ball > STRICT or (p1.points() is not None and p2.points() is not None):
        return ball
    # a face group's hull is exact where its ball is not (and costs its vertex pairs): both
    # bound the slack from below, so the larger one does
    return max(ball, _margin(p1, p2, mu1, mu2, cover(p1), cover(p2)))


def _ball(piece) -> tuple[np.ndarray, float]:
    """(V, s) of a piece's polygon (s = 0), else of its centre and radius."""
    V = piece.points()
    if V is not None:
        return np.asarray(V, float).reshape(-1, 3), 0.0
    return np.asarray(piece.center, float).reshape(-1, 3), float(piece.radius)


def _margin(p1, p2, mu1: float, mu2: float, c1, c2) -> float:
    """:func:`margin` over the covers (V, s) ``c1``, ``c2`` of the two pieces."""
    (V1, s1), (V2, s2) = c1, c2
    slack = s1 + s2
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


def largest_radius(problem, top: float, kappa: float = 1.0, *, rel_tol: float = 2e-3,
                   deadline: float = math.inf, max_products: int = 4000,
                   guess: float | None = None):
    """Bracket the largest radius in [0, ``top``] at which :func:`region_margin` proves
    Nguyen's condition (no conic program).

    Returns (lo, hi, at_top): the condition proven at ``lo`` (0.0 when not even at ρ = 0)
    and failing at ``hi``, with hi − lo ≤ ``rel_tol``·hi unless the deadline passed;
    (top, top, True) when it holds at ``top``; None when the certificate does not apply (a
    NaN margin: not two soft contacts with friction, an unsupported region, too many
    products).

    The margin falls about linearly with ρ, so the probes follow the secant through the
    last two answers (from ρ = 0 with the slope −2(1 + μ)/D, D the contacts' distance; at
    most doubling the radius; the first probe at ``guess`` when one is given) until the root
    is bracketed, then false position with the Illinois weight, each probe at least half the
    tolerance inside the bracket; ``top`` itself is probed only when the secant reaches it (a
    large region costs the most to cut)."""
    import time

    def slack(r):
        return region_margin(problem, r, kappa, max_products=max_products) - STRICT

    f0 = slack(0.0)
    if math.isnan(f0):
        return None
    if not f0 > 0:
        return 0.0, top, False
    # the first slope: each end moving by ρ turns the segment by up to 2ρ/D, which costs
    # the normalised margin about (1 + μ) per radian
    g = problem.grasp
    D = float(np.linalg.norm(g.positions[1] - g.positions[0]))
    slope0 = -2.0 * (1.0 + float(np.max(g.friction(kappa)[0]))) / max(D, 1e-300)
    lo, flo = 0.0, f0
    hi, fhi = top, None                 # fhi unknown until a probe fails (or top is probed)
    last = (0.0, f0)
    side = 0
    for k in range(60):
        if time.perf_counter() > deadline:
            break
        if fhi is not None and (hi - lo <= rel_tol * hi or hi <= rel_tol * top):
            break
        w = 0.5 * rel_tol * hi
        if fhi is None:                 # not bracketed yet: extrapolate along the secant
            if k == 0 and guess is not None and 0 < guess < top:
                r = float(guess)
            else:
                r0, f0_ = last
                slope = (flo - f0_) / (lo - r0) if lo > r0 else slope0
                r = lo - flo / slope if slope < 0 else 2.0 * max(lo, 1e-3 * top)
                r = min(r * (1 + rel_tol), 2.0 * lo if lo > 0 else r, top)
            if r >= top * (1 - 0.5 * rel_tol):
                r = top
        elif math.isfinite(flo) and math.isfinite(fhi) and fhi < flo:
            r = (lo * fhi - hi * flo) / (fhi - flo)
            r = min(max(r, lo + w), hi - w)
        else:
            r = min(max(0.5 * (lo + hi), lo + w), hi - w)
        f = slack(r)
        if math.isnan(f):
            return None
        if f > 0:
            if r >= top:
                return top, top, True
            last = (lo, flo)
            lo, flo = r, f
            if side == 1 and fhi is not None:
                fhi *= 0.5
            side = 1
        else:
            hi, fhi = r, f
            if side == -1:
                flo *= 0.5
            side = -1
    return lo, (hi if fhi is not None else top), False
