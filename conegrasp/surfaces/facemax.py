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

The formulas are one kernel (:func:`piece_max`, with the helpers below it, in the subset
numba compiles; :mod:`conegrasp.cones.kernels` decides whether it runs compiled or on the
interpreter): this runs once per face and twist in Algorithm 1's inner loop, where numpy's
per-call overhead on 2-vectors would dominate. :func:`face_max` is its Python interface.
"""

from __future__ import annotations

import math

import numpy as np

from ..cones.kernels import compiled, kernel, pure

#: the accepted optimality gap, relative to f's size on the piece (|f| + ‖∇f‖ ρ); the
#: SOCP it replaces is solved to a relative gap of 1e-11 (placement_solver_eps)
KKT_REL = 1e-11

#: samples of the circle for the maximiser over the disc (step 3)
CIRCLE_SAMPLES = 8

#: a constraint counts as active within this distance, relative to ρ
ACTIVE_REL = 1e-12

#: how many pieces were answered here and how many went to the SOCP (for tests and
#: benchmarks; plain integers, not thread-safe counts)
STATS = {"closed_form": 0, "socp": 0}

_TWO_PI = 2.0 * math.pi
_NO_LIN = np.zeros((0, 3))


def face_max(code: int, coef, rho: float, lin=None):
    """max of f over K (module docstring), or None if the closed form cannot certify it.

    Parameters
    ----------
    code : int
        Contact type code (FPC 0, PCwF 1, SFCl 2, SFCe 3); SFCl returns None.
    coef : 10-tuple of float
        ``(a, g0, g1, W00, W01, W10, W11, c0, c1, sigma)``: d_n(p) = a + g·p and
        h(p) = √(‖W p + c‖² + σ²), W row by row.
    rho : float
        Disc radius (> 0).
    lin : sequence of (a0, a1, b), optional
        Half-planes a0 p0 + a1 p1 ≤ b.

    Returns
    -------
    (p0, p1, value) or None
    """
    if compiled():
        arr = _NO_LIN if lin is None or len(lin) == 0 else np.asarray(lin, float).reshape(-1, 3)
        a, g0, g1, W00, W01, W10, W11, c0, c1, sigma = coef
        ok, x, y, v = piece_max(int(code), (float(a), float(g0), float(g1), float(W00),
                                            float(W01), float(W10), float(W11), float(c0),
                                            float(c1), float(sigma)), float(rho), arr)
    else:
        ok, x, y, v = pure(piece_max)(code, tuple(coef), rho, () if lin is None else lin)
    if not ok:
        return None
    STATS["closed_form"] += 1
    return x, y, v


# The kernels below take the piece's function as one tuple
# f = (a, g0, g1, W00, W01, W10, W11, c0, c1, σ) with σ ≥ 0 (module docstring).

@kernel
def _value(x, y, f):
    a, g0, g1, W00, W01, W10, W11, c0, c1, sg = f
    w0 = W00 * x + W01 * y + c0
    w1 = W10 * x + W11 * y + c1
    return a + g0 * x + g1 * y - math.sqrt(w0 * w0 + w1 * w1 + sg * sg)


@kernel
def _grad(x, y, f):
    """(ok, ∂f/∂x, ∂f/∂y); ok False at the kink h = 0 of a non-constant W."""
    _, g0, g1, W00, W01, W10, W11, c0, c1, sg = f
    w0 = W00 * x + W01 * y + c0
    w1 = W10 * x + W11 * y + c1
    h = math.sqrt(w0 * w0 + w1 * w1 + sg * sg)
    if h == 0.0:
        if W00 != 0.0 or W01 != 0.0 or W10 != 0.0 or W11 != 0.0:
            return False, 0.0, 0.0
        return True, g0, g1
    return True, g0 - (W00 * w0 + W10 * w1) / h, g1 - (W01 * w0 + W11 * w1) / h


@kernel
def _in_half_planes(x, y, lin, slack):
    for k in range(len(lin)):
        if not lin[k][0] * x + lin[k][1] * y <= lin[k][2] + slack:
            return False
    return True


@kernel
def _kkt_ok(x, y, rho, lin, use_lin, slack, f):
    """Do nonnegative multipliers of the constraints active at (x, y) (the half-planes of
    ``lin`` when ``use_lin``, the circle) reproduce ∇f, up to :data:`KKT_REL` of f's size?"""
    ok, G0, G1 = _grad(x, y, f)
    if not ok:
        return False
    nl = len(lin) if use_lin else 0
    rows = np.empty((nl + 1, 2))
    nr = 0
    for k in range(nl):
        a0, a1, b = lin[k][0], lin[k][1], lin[k][2]
        if a0 * x + a1 * y >= b - slack * math.hypot(a0, a1):
            rows[nr, 0] = a0
            rows[nr, 1] = a1
            nr += 1
    if math.hypot(x, y) >= rho - slack:
        rows[nr, 0] = x
        rows[nr, 1] = y
        nr += 1
    ng = math.hypot(G0, G1)
    size = abs(_value(x, y, f)) + ng * rho
    tol = KKT_REL * size / (2.0 * rho)
    if ng <= tol:
        return True
    best = math.inf
    for i in range(nr):
        n0, n1 = rows[i, 0], rows[i, 1]
        nn = math.hypot(n0, n1)
        nu = (G0 * n0 + G1 * n1) / (nn * nn)
        if nu >= 0:
            best = min(best, math.hypot(G0 - nu * n0, G1 - nu * n1))
        for m in range(i + 1, nr):
            m0, m1 = rows[m, 0], rows[m, 1]
            det = n0 * m1 - n1 * m0
            if abs(det) <= 1e-12 * nn * math.hypot(m0, m1):
                continue
            nu1 = (G0 * m1 - G1 * m0) / det
            nu2 = (n0 * G1 - n1 * G0) / det
            if nu1 >= 0 and nu2 >= 0:
                return True
    return best <= tol


@kernel
def _segment_max(f, x0, y0, d0, d1, lo, hi):
    """The maximiser s ∈ [lo, hi] of f on the segment (x0, y0) + s (d0, d1)."""
    _, g0, g1, W00, W01, W10, W11, c0, c1, sg = f
    B = g0 * d0 + g1 * d1
    q0 = W00 * x0 + W01 * y0 + c0
    q1 = W10 * x0 + W11 * y0 + c1
    e0 = W00 * d0 + W01 * d1
    e1 = W10 * d0 + W11 * d1
    alpha = e0 * e0 + e1 * e1
    beta = q0 * e0 + q1 * e1
    gamma = q0 * q0 + q1 * q1 + sg * sg
    if alpha > B * B and alpha > 0.0:
        D = max(alpha * gamma - beta * beta, 0.0)
        s = (B * math.sqrt(D / (alpha - B * B)) - beta) / alpha
        return min(max(s, lo), hi)
    vh = _value(x0 + hi * d0, y0 + hi * d1, f)
    vl = _value(x0 + lo * d0, y0 + lo * d1, f)
    return hi if vh >= vl else lo


@kernel
def _dtheta(t, rho, f):
    x, y = rho * math.cos(t), rho * math.sin(t)
    ok, G0, G1 = _grad(x, y, f)
    return ok, (-y * G0 + x * G1)


@kernel
def _circle_max(rho, f):
    """(ok, x, y): the maximiser of f on the circle ‖p‖ = ρ: the best of CIRCLE_SAMPLES angles,
    refined by the Illinois method on the tangential derivative between the neighbouring
    samples; ok False if the derivative does not change sign around the best sample."""
    n = CIRCLE_SAMPLES
    step = _TWO_PI / n
    k = 0
    vk = -math.inf
    for i in range(n):
        v = _value(rho * math.cos(i * step), rho * math.sin(i * step), f)
        if v > vk or i == 0:
            k, vk = i, v
    lo, hi = (k - 1) * step, (k + 1) * step
    ok1, f_lo = _dtheta(lo, rho, f)
    ok2, f_hi = _dtheta(hi, rho, f)
    if not ok1 or not ok2 or f_lo < 0.0 or f_hi > 0.0:
        return False, 0.0, 0.0
    t = k * step
    ok, Gk0, Gk1 = _grad(rho * math.cos(t), rho * math.sin(t), f)
    if not ok:
        return False, 0.0, 0.0
    small = 1e-15 * rho * math.hypot(Gk0, Gk1)
    side = 0
    for _ in range(100):
        ok, ft = _dtheta(t, rho, f)
        if not ok:
            return False, 0.0, 0.0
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
    return True, rho * math.cos(t), rho * math.sin(t)


@kernel
def _lines_max(f, rho, lin):
    """(found, x, y, value): the best point of the half-planes' lines inside K (step 2)."""
    r2 = rho * rho
    found = False
    bx, by = 0.0, 0.0
    top = -math.inf
    L = len(lin)
    for k in range(L):
        a0, a1, b = lin[k][0], lin[k][1], lin[k][2]
        nn = a0 * a0 + a1 * a1
        if nn == 0.0:
            continue
        x0, y0 = b * a0 / nn, b * a1 / nn
        d0, d1 = -a1, a0
        room = r2 - (x0 * x0 + y0 * y0)
        if room < 0:
            continue
        half = math.sqrt(room / nn)
        lo, hi = -half, half
        for m in range(L):
            if m == k:
                continue
            e0, e1, bb = lin[m][0], lin[m][1], lin[m][2]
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
        s = _segment_max(f, x0, y0, d0, d1, lo, hi)
        x, y = x0 + s * d0, y0 + s * d1
        z = _value(x, y, f)
        if z > top:
            top, bx, by = z, x, y
            found = True
    return found, bx, by, top


@kernel
def piece_max(code, coef, rho, lin):
    """(ok, x, y, value): the kernel of :func:`face_max` (ok False where that returns None).
    ``coef`` is :func:`face_max`'s 10-tuple of floats; ``lin`` holds L rows (a0, a1, b) of
    half-planes a0 x + a1 y ≤ b (L may be 0): an (L, 3) array for the compiled form, any
    sequence of triples for the Python form."""
    a, g0, g1, W00, W01, W10, W11, c0, c1, sigma = coef
    if code == 2 or not rho > 0:
        return False, 0.0, 0.0, 0.0
    if code == 0:
        W00 = W01 = W10 = W11 = 0.0
        c0 = c1 = sigma = 0.0
    elif code == 1:
        sigma = 0.0
    sg = abs(sigma)
    f = (a, g0, g1, W00, W01, W10, W11, c0, c1, sg)
    r2 = rho * rho
    use_lin = len(lin) > 0
    slack = ACTIVE_REL * rho
    inside_disc = False
    det = W00 * W11 - W01 * W10
    wn = max(max(abs(W00), abs(W01)), max(abs(W10), abs(W11)))
    if code == 0 or wn == 0.0:
        if g0 == 0.0 and g1 == 0.0:
            if _in_half_planes(0.0, 0.0, lin, 0.0):
                return True, 0.0, 0.0, _value(0.0, 0.0, f)
            return False, 0.0, 0.0, 0.0
    elif abs(det) > 1e-12 * wn * wn:
        v0 = (W11 * g0 - W10 * g1) / det
        v1 = (-W01 * g0 + W00 * g1) / det
        nv2 = v0 * v0 + v1 * v1
        if nv2 < 1.0 or (sg == 0.0 and nv2 <= 1.0):
            h = sg / math.sqrt(1.0 - nv2) if sg > 0 else 0.0
            w0, w1 = h * v0 - c0, h * v1 - c1
            x = (W11 * w0 - W01 * w1) / det
            y = (-W10 * w0 + W00 * w1) / det
            if x * x + y * y <= r2:
                inside_disc = True
                if _in_half_planes(x, y, lin, 0.0) and (
                        sg == 0.0 or _kkt_ok(x, y, rho, lin, False, slack, f)):
                    return True, x, y, _value(x, y, f)
    if use_lin:
        found, bx, by, top = _lines_max(f, rho, lin)
        if found and _kkt_ok(bx, by, rho, lin, True, slack, f):
            return True, bx, by, top
    if inside_disc:
        return False, 0.0, 0.0, 0.0
    ok, x, y = _circle_max(rho, f)
    if not ok:
        return False, 0.0, 0.0, 0.0
    if not _in_half_planes(x, y, lin, slack) or not _kkt_ok(x, y, rho, lin, True, slack, f):
        return False, 0.0, 0.0, 0.0
    return True, x, y, _value(x, y, f)
