"""The placement maximum on one flat piece in closed form, with a KKT certificate.

On a plane (a disc region, or one mesh triangle cut by the ball) the contact
point is r = r0 + E p with p ∈ R², the normal is fixed, and for a fixed twist
the margin of contact i is

    f(p) = d_n(p) − h(p),   d_n(p) = a + g·p,   h(p) = √(‖W p + c‖² + σ²)

with W = μ [o t]ᵀ(dδ/dp) (2×2), c = μ (o·δ0, t·δ0), σ = μ_s |n·φ| for SFCe
(0 for PCwF; W = 0 and σ = 0 for FPC). f is concave, and the piece

    K = {‖p‖ ≤ ρ} ∩ {A p ≤ b}

is convex, so a point satisfying the KKT conditions is the global maximum.
:func:`face_max` finds it without an iterative conic solver:

1. the unconstrained maximiser, in closed form (W⁻ᵀg inside the unit disc);
   if it lies in K it is the answer;
2. else the best point of the half-planes' lines inside K: on each line's
   segment, f is linear minus the root of a quadratic in the segment's
   parameter, so its maximum is in closed form. This is the maximum over K
   whenever no maximiser over the disc lies in K (a concave f whose
   maximisers over a larger convex set all violate a constraint attains its
   maximum over the smaller set on that constraint's boundary);
3. else the maximiser over the disc alone, on the circle (the unconstrained
   maximiser is outside the disc), by sampling and the Illinois method on
   the tangential derivative; it must lie in the half-planes (K ⊆ disc).

A candidate of step 2 or 3 is *checked*, not trusted: the active constraints at
it must carry nonnegative multipliers that reproduce ∇f, and the gap this
leaves — the most any point of K can gain, 2ρ times the residual — must be
below :data:`KKT_REL` of f's size. When the check fails (a degenerate piece,
the kink of the cone at h = 0 on a constraint, SFCl's max law) the function
returns None and the caller solves the SOCP instead
(:func:`conegrasp.surfaces.plane.max_margin_affine`).

Everything is written on Python floats: this runs once per face and twist in
Algorithm 1's inner loop, where numpy's per-call overhead on 2-vectors would
dominate.
"""

from __future__ import annotations

import math

#: the accepted optimality gap, relative to f's size on the piece (|f| + ‖∇f‖ ρ); the
#: SOCP it replaces is solved to a relative gap of 1e-11 (placement_solver_eps)
KKT_REL = 1e-11

#: samples of the circle for the maximiser over the disc (step 2)
CIRCLE_SAMPLES = 8

#: a constraint counts as active within this distance, relative to ρ
ACTIVE_REL = 1e-12

#: how many pieces were answered here and how many went to the SOCP (for tests and
#: benchmarks; plain integers, not thread-safe counts)
STATS = {"closed_form": 0, "socp": 0}


def face_max(code: int, a: float, g0: float, g1: float, W, c0: float, c1: float,
             sigma: float, rho: float, lin=None):
    """max of f over K (module docstring), or None if the closed form cannot certify it.

    Parameters
    ----------
    code : int
        Contact type code (FPC 0, PCwF 1, SFCl 2, SFCe 3); SFCl returns None.
    a, g0, g1 : float
        d_n(p) = a + g·p.
    W : 4-tuple of float
        (W00, W01, W10, W11), row by row.
    c0, c1, sigma : float
        h(p) = √(‖W p + c‖² + σ²).
    rho : float
        Disc radius (> 0).
    lin : sequence of (a0, a1, b), optional
        Half-planes a0 p0 + a1 p1 ≤ b.

    Returns
    -------
    (p0, p1, value) or None
    """
    if code == 2 or not rho > 0:
        return None
    if code == 0:
        W00 = W01 = W10 = W11 = 0.0
        c0 = c1 = sigma = 0.0
    else:
        W00, W01, W10, W11 = W
        if code == 1:
            sigma = 0.0
    sigma = abs(sigma)
    lin = () if lin is None else lin
    r2 = rho * rho

    def value(x, y):
        w0 = W00 * x + W01 * y + c0
        w1 = W10 * x + W11 * y + c1
        return a + g0 * x + g1 * y - math.sqrt(w0 * w0 + w1 * w1 + sigma * sigma)

    def grad(x, y):
        """∇f at (x, y), or None at the kink h = 0."""
        w0 = W00 * x + W01 * y + c0
        w1 = W10 * x + W11 * y + c1
        h = math.sqrt(w0 * w0 + w1 * w1 + sigma * sigma)
        if h == 0.0:
            return None if (W00 or W01 or W10 or W11) else (g0, g1)
        return g0 - (W00 * w0 + W10 * w1) / h, g1 - (W01 * w0 + W11 * w1) / h

    def in_half_planes(x, y, slack):
        return all(a0 * x + a1 * y <= b + slack for a0, a1, b in lin)

    slack = ACTIVE_REL * rho
    # 1. the unconstrained maximiser: W^T w / h = g, w = W p + c
    inside_disc = False
    det = W00 * W11 - W01 * W10
    wn = max(abs(W00), abs(W01), abs(W10), abs(W11))
    if code == 0 or wn == 0.0:
        if g0 == 0.0 and g1 == 0.0:      # f constant: the centre (if in K) is a maximiser
            if in_half_planes(0.0, 0.0, 0.0):
                STATS["closed_form"] += 1
                return 0.0, 0.0, value(0.0, 0.0)
            return None
    elif abs(det) > 1e-12 * wn * wn:
        # v = W^{-T} g; a maximiser exists iff ‖v‖ < 1 (‖v‖ ≤ 1 at the apex when σ = 0)
        v0 = (W11 * g0 - W10 * g1) / det
        v1 = (-W01 * g0 + W00 * g1) / det
        nv2 = v0 * v0 + v1 * v1
        if nv2 < 1.0 or (sigma == 0.0 and nv2 <= 1.0):
            h = sigma / math.sqrt(1.0 - nv2) if sigma > 0 else 0.0
            w0, w1 = h * v0 - c0, h * v1 - c1
            x = (W11 * w0 - W01 * w1) / det
            y = (-W10 * w0 + W00 * w1) / det
            if x * x + y * y <= r2:
                inside_disc = True
                # a stationary point (checked: the gradient vanishes to round-off, where h
                # is smooth; at the apex of PCwF's cone, ‖v‖ ≤ 1 is the optimality condition)
                if in_half_planes(x, y, 0.0) and (sigma == 0.0 or _kkt_ok(value, grad, x, y, rho,
                                                                          (), slack)):
                    STATS["closed_form"] += 1
                    return x, y, value(x, y)
    # 2. on the half-planes' lines, inside K: kept if it passes the KKT check (the
    # maximum is there whenever no maximiser over the disc lies in K)
    if lin:
        best, top = None, -math.inf
        for k, (a0, a1, b) in enumerate(lin):
            nn = a0 * a0 + a1 * a1
            if nn == 0.0:
                continue
            # x = x0 + s d on the line a·x = b, d ⟂ a; inside the disc
            # nn s² + ‖x0‖² ≤ ρ² (x0 ∥ a), and inside the other half-planes
            x0, y0 = b * a0 / nn, b * a1 / nn
            d0, d1 = -a1, a0
            room = r2 - (x0 * x0 + y0 * y0)
            if room < 0:
                continue
            half = math.sqrt(room / nn)
            lo, hi = -half, half
            for m, (e0, e1, bb) in enumerate(lin):
                if m == k:
                    continue
                rate = e0 * d0 + e1 * d1
                rest = bb - (e0 * x0 + e1 * y0)
                if rate > 0:
                    hi = min(hi, rest / rate)
                elif rate < 0:
                    lo = max(lo, rest / rate)
                elif rest < 0:
                    lo, hi = 1.0, 0.0
            if lo > hi:
                continue
            s = _segment_max(value, g0, g1, W00, W01, W10, W11, c0, c1, sigma,
                             x0, y0, d0, d1, lo, hi)
            x, y = x0 + s * d0, y0 + s * d1
            z = value(x, y)
            if z > top:
                top, best = z, (x, y)
        # (no segment: no line crosses the disc inside K, and K is the disc or empty)
        if best is not None and _kkt_ok(value, grad, best[0], best[1], rho, lin, slack):
            STATS["closed_form"] += 1
            return best[0], best[1], top
    if inside_disc:
        # the unconstrained maximiser is in the disc but not in K: the maximum is on a
        # line, so the check above failed on round-off or a kink (or K is empty); the
        # SOCP decides
        return None
    # 3. the maximiser over the disc, on the circle (K ⊆ disc: if it is in K, it is the
    # maximum over K)
    dm = _circle_max(value, grad, rho)
    if dm is None:
        return None
    x, y = dm
    if not in_half_planes(x, y, slack) or not _kkt_ok(value, grad, x, y, rho, lin, slack):
        return None
    STATS["closed_form"] += 1
    return x, y, value(x, y)


def _segment_max(value, g0, g1, W00, W01, W10, W11, c0, c1, sigma, x0, y0, d0, d1, lo, hi):
    """argmax over s ∈ [lo, hi] of f(x0 + s d) = A + B s − √(α s² + 2β s + γ)."""
    B = g0 * d0 + g1 * d1
    q0 = W00 * x0 + W01 * y0 + c0          # w at s = 0
    q1 = W10 * x0 + W11 * y0 + c1
    e0 = W00 * d0 + W01 * d1               # dw/ds
    e1 = W10 * d0 + W11 * d1
    alpha = e0 * e0 + e1 * e1
    beta = q0 * e0 + q1 * e1
    gamma = q0 * q0 + q1 * q1 + sigma * sigma
    if alpha > B * B and alpha > 0.0:
        D = max(alpha * gamma - beta * beta, 0.0)
        s = (B * math.sqrt(D / (alpha - B * B)) - beta) / alpha
        return min(max(s, lo), hi)
    # f is monotone along the line (or linear): the better end
    return hi if value(x0 + hi * d0, y0 + hi * d1) >= value(x0 + lo * d0, y0 + lo * d1) else lo


def _circle_max(value, grad, rho):
    """The maximiser of f on the circle ‖p‖ = ρ (that of the disc, when the unconstrained
    maximiser is outside it): the best of CIRCLE_SAMPLES angles, refined by safeguarded
    Newton on the tangential derivative between the neighbouring samples. None if the
    derivative does not change sign around the best sample."""
    n = CIRCLE_SAMPLES
    step = 2.0 * math.pi / n
    vals = [value(rho * math.cos(k * step), rho * math.sin(k * step)) for k in range(n)]
    k = max(range(n), key=vals.__getitem__)

    def dtheta(t):
        x, y = rho * math.cos(t), rho * math.sin(t)
        gr = grad(x, y)
        return None if gr is None else (-y * gr[0] + x * gr[1])

    lo, hi = (k - 1) * step, (k + 1) * step
    f_lo, f_hi = dtheta(lo), dtheta(hi)
    if f_lo is None or f_hi is None or f_lo < 0.0 or f_hi > 0.0:
        return None
    # Illinois (modified regula falsi) on the derivative, f_lo ≥ 0 ≥ f_hi, until it is
    # zero to round-off (relative to ρ‖∇f‖) or the bracket closes
    t = k * step
    gk = grad(rho * math.cos(t), rho * math.sin(t))
    if gk is None:
        return None
    small = 1e-15 * rho * math.hypot(gk[0], gk[1])
    side = 0
    for _ in range(100):
        ft = dtheta(t)
        if ft is None:
            return None
        if ft > 0.0:
            lo, f_lo = t, ft
            if side == 1:
                f_hi *= 0.5
            side = 1
        elif ft < 0.0:
            hi, f_hi = t, ft
            if side == -1:
                f_lo *= 0.5
            side = -1
        if abs(ft) <= small:
            break
        if hi - lo <= 1e-15 * (1.0 + abs(t)):
            break
        t = lo - f_lo * (hi - lo) / (f_hi - f_lo) if f_hi != f_lo else 0.5 * (lo + hi)
        if not lo < t < hi:
            t = 0.5 * (lo + hi)
    return rho * math.cos(t), rho * math.sin(t)


def _kkt_ok(value, grad, x, y, rho, lin, slack) -> bool:
    """Do nonnegative multipliers of the constraints active at (x, y) reproduce ∇f, so
    that no point of K gains more than KKT_REL of f's size?"""
    gr = grad(x, y)
    if gr is None:
        return False
    G0, G1 = gr
    rows = [(a0, a1) for a0, a1, b in lin if a0 * x + a1 * y >= b - slack * math.hypot(a0, a1)]
    if math.hypot(x, y) >= rho - slack:
        rows.append((x, y))
    ng = math.hypot(G0, G1)
    size = abs(value(x, y)) + ng * rho
    tol = KKT_REL * size / (2.0 * rho)       # allowed residual: gap = 2ρ ‖residual‖
    if ng <= tol:
        return True
    best = math.inf
    for i, (n0, n1) in enumerate(rows):
        nn = math.hypot(n0, n1)
        nu = (G0 * n0 + G1 * n1) / (nn * nn)
        if nu >= 0:
            best = min(best, math.hypot(G0 - nu * n0, G1 - nu * n1))
        for m0, m1 in rows[i + 1:]:
            det = n0 * m1 - n1 * m0
            if abs(det) <= 1e-12 * nn * math.hypot(m0, m1):
                continue
            nu1 = (G0 * m1 - G1 * m0) / det
            nu2 = (n0 * G1 - n1 * G0) / det
            if nu1 >= 0 and nu2 >= 0:
                return True
    return best <= tol
