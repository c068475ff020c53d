"""Local maxima of a smooth function on a triangle ∩ disc, along the boundary.

The smooth-normal margin ζ_i of one mesh face (:meth:`MeshRegion._polish_smooth
<conegrasp.surfaces.mesh.region.MeshRegion._polish_smooth>`) is a small
perturbation of a concave function whose exact maximiser over the face's
piece, triangle ∩ disc, is known: almost always on an edge, on the disc's arc,
or at a corner of the piece. :func:`boundary_max` follows that boundary from
the known point — a one-dimensional search for a zero of the derivative along
it — and accepts its answer only at a first-order (KKT) point of the
two-dimensional problem: the gradient in the cone of the outward normals of
the active constraints, or, where the cone law has a kink on the boundary,
a point across which the derivative along it turns from rising to falling
while the gradient points out of the piece. The search turns at corners (up
to :data:`MAX_LEGS` boundary pieces); where it cannot end at such a point (an
interior maximum, the evaluation budget spent) it says so, and the caller
runs its general solver.

In-face coordinates: the piece is ``{p : A p ≤ b, ‖p‖ ≤ a}`` with unit rows of
A (three edges) and the disc centred at the origin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

ACTIVE_TOL = 1e-9
"""A constraint is active at p within this fraction of the disc radius."""

KKT_TOL = 1e-7
"""Multipliers and tangential derivatives are accepted down to −KKT_TOL·‖g‖."""

STEP_TOL = 1e-10
"""The 1-D search stops when its bracket is this fraction of the boundary piece."""

MAX_EVALS = 60
"""Function evaluations of one search."""

ARC_STEP = math.pi / 8
"""Longest step of the march along an arc before the 1-D search brackets a maximum."""

MAX_LEGS = 4
"""Boundary pieces one search may follow (each turn of the active set starts one)."""


@dataclass
class BoundaryMax:
    """Result of :func:`boundary_max`: the point, its value, and whether it is a KKT
    point (``ok``); ``evaluations`` counts calls of the function."""
    p: np.ndarray
    z: float
    ok: bool
    evaluations: int


def _edge_piece(A, b, a, i):
    """Edge i as q(t) = b_i A_i + t d_i: (base, direction, t_lo, t_hi), or None if empty."""
    (A0, A1), bi = (float(A[i, 0]), float(A[i, 1])), float(b[i])
    w2 = a * a - bi * bi
    if w2 < 0:
        return None
    lo, hi = -math.sqrt(w2), math.sqrt(w2)
    bx, by = bi * A0, bi * A1                       # base; direction (−A1, A0)
    for k in range(len(b)):
        if k == i:
            continue
        Ak0, Ak1 = float(A[k, 0]), float(A[k, 1])
        s = Ak1 * A0 - Ak0 * A1
        rhs = float(b[k]) - (Ak0 * bx + Ak1 * by)
        if abs(s) < 1e-15:
            if rhs < -ACTIVE_TOL * a:
                return None
            continue
        if s > 0:
            hi = min(hi, rhs / s)
        else:
            lo = max(lo, rhs / s)
    return (np.array([bx, by]), np.array([-A1, A0]), lo, hi) if lo <= hi else None


def piece_corners(A, b, a: float) -> np.ndarray:
    """(m, 2) corners of the piece {A p ≤ b, ‖p‖ ≤ a}: triangle vertices inside the disc
    and the points where an edge leaves the disc (inside the other edges)."""
    tol = ACTIVE_TOL * max(a, 1e-300)
    rows, rhs = np.asarray(A, float).tolist(), np.asarray(b, float).tolist()
    out = []
    for i in range(len(rhs)):
        for k in range(i + 1, len(rhs)):
            (a0, a1), (c0, c1) = rows[i], rows[k]
            det = a0 * c1 - a1 * c0
            if abs(det) < 1e-14:
                continue
            vx = (rhs[i] * c1 - a1 * rhs[k]) / det       # Cramer's rule
            vy = (a0 * rhs[k] - rhs[i] * c0) / det
            if (vx * vx + vy * vy <= a * a * (1 + 2 * ACTIVE_TOL)
                    and all(r0 * vx + r1 * vy - bb <= tol for (r0, r1), bb in zip(rows, rhs))):
                out.append((vx, vy))
        piece = _edge_piece(A, b, a, i)
        if piece is not None:
            base, d, lo, hi = piece
            for t in (lo, hi):
                vx, vy = float(base[0] + t * d[0]), float(base[1] + t * d[1])
                if abs(vx * vx + vy * vy - a * a) <= 2 * tol * a:
                    out.append((vx, vy))
    return np.array(out, float).reshape(-1, 2)


def _arc_limits(A, b, a, theta0):
    """The arc of the circle ‖q‖ = a inside every edge half-plane around θ0: (lo, hi)."""
    ups, downs = [], []
    for k in range(len(b)):
        if abs(b[k]) >= a:
            continue
        phi, w = math.atan2(A[k, 1], A[k, 0]), math.acos(b[k] / a)
        for beta in (phi - w, phi + w):
            up = (beta - theta0) % (2 * math.pi)
            ups.append(up if up > 1e-9 else 2 * math.pi)
            down = (theta0 - beta) % (2 * math.pi)
            downs.append(down if down > 1e-9 else 2 * math.pi)
    if not ups:
        return theta0 - math.pi, theta0 + math.pi
    return theta0 - min(downs), theta0 + min(ups)


def _kkt(g, normals) -> bool:
    """g in the cone of the outward normals (one or two of them; any pair of more)."""
    g0, g1 = float(g[0]), float(g[1])
    gn = math.hypot(g0, g1)
    tol = KKT_TOL * max(gn, 1e-300)
    if gn == 0:
        return True
    ns = [(float(n[0]), float(n[1])) for n in normals]
    if len(ns) == 1:
        n0, n1 = ns[0]
        return g0 * n0 + g1 * n1 >= -tol and abs(g0 * n1 - g1 * n0) <= tol
    for x in range(len(ns)):
        for y in range(x + 1, len(ns)):
            (a0, a1), (c0, c1) = ns[x], ns[y]
            det = a0 * c1 - c0 * a1                   # of the columns n_x, n_y
            if abs(det) < 1e-12:
                if _kkt(g, [normals[x]]):
                    return True
                continue
            lx = (g0 * c1 - c0 * g1) / det            # g = lx n_x + ly n_y (Cramer)
            ly = (a0 * g1 - g0 * a1) / det
            if lx >= -KKT_TOL * gn and ly >= -KKT_TOL * gn:
                return True
    return False


def _active(A, b, a, p):
    """Outward unit normals of the constraints active at p, with their names."""
    tol = ACTIVE_TOL * a
    act = [(("edge", i), A[i]) for i in range(len(b)) if float(A[i] @ p - b[i]) >= -tol]
    r = float(np.linalg.norm(p))
    if r >= a - tol and r > 0:
        act.append((("disc", None), p / r))
    return act


def boundary_max(f, A, b, a: float, p0) -> BoundaryMax | None:
    """Follow the boundary of {A p ≤ b, ‖p‖ ≤ a} uphill from p0 to a local maximum of f.

    Parameters
    ----------
    f : callable
        f(p) -> (value, gradient (2,)) at in-face coordinates p (2,).
    A : (3, 2) float
        Unit outward normals of the edges.
    b : (3,) float
    a : float
        Disc radius (> 0).
    p0 : (2,) float
        A feasible point on the boundary (an interior p0 gives None).

    Returns
    -------
    BoundaryMax or None
        None when p0 is interior or the boundary cannot be followed; else the
        point reached, with ``ok`` only if it is a KKT point.
    """
    A, b, p = np.asarray(A, float), np.asarray(b, float), np.asarray(p0, float)
    if not a > 0 or not _active(A, b, a, p):
        return None
    z, g = f(p)
    evals = 1
    for _ in range(MAX_LEGS):
        act = _active(A, b, a, p)
        if _kkt(g, [n for _, n in act]):
            return BoundaryMax(p, float(z), True, evals)
        leg = _leg(f, A, b, a, p, g, act, MAX_EVALS - evals)
        if leg is None:
            break
        p_new, z_new, g_new, n, kink = leg
        evals += n
        if not z_new >= z:       # uphill only (a leg that loses ends the search)
            break
        p, z, g = p_new, z_new, g_new
        if kink is not None and float(g @ kink) >= -KKT_TOL * float(np.linalg.norm(g)):
            # the derivative along the boundary jumps from + to − across p (a kink of the
            # cone law) and the gradient points out of the piece: a local maximum
            return BoundaryMax(p, float(z), True, evals)
        if evals >= MAX_EVALS:
            break
    return BoundaryMax(p, float(z), _kkt(g, [n for _, n in _active(A, b, a, p)]), evals)


def _leg(f, A, b, a, p0, g0, act, budget):
    """One leg: slide from p0 along the active boundary whose feasible tangent rises
    fastest, to the first zero of the derivative or the end of that boundary piece.
    Returns (p, value, gradient, evaluations, kink) or None if no boundary rises;
    ``kink`` is the outward normal of the boundary followed when the leg ended in
    a shrunk bracket of a sign change of the derivative (else None)."""
    evals = 0
    best = None
    for name, n in act:
        tau = np.array([-n[1], n[0]])
        for sgn in (1.0, -1.0):
            t = sgn * tau
            if all(float(m @ t) <= 1e-12 for nm, m in act if nm != name) and float(g0 @ t) > 0:
                if best is None or float(g0 @ t) > best[0]:
                    best = (float(g0 @ t), name, sgn)
    if best is None:
        return None
    _, (kind, i), sgn = best
    if kind == "edge":
        piece = _edge_piece(A, b, a, i)
        if piece is None:
            return None
        base, d, lo, hi = piece
        s0 = float(np.clip(d @ p0, lo, hi))

        def q(s):
            return base + s * d, d
    else:
        theta0 = math.atan2(p0[1], p0[0])
        lo, hi = _arc_limits(A, b, a, theta0)
        s0 = theta0

        def q(s):
            c, sn = math.cos(s), math.sin(s)
            return np.array([a * c, a * sn]), np.array([-a * sn, a * c])
    # d (edge) and the counter-clockwise tangent (arc) are the +tau of the constraint's
    # normal, so sgn > 0 means increasing s
    s_end = hi if sgn > 0 else lo

    def h(s):
        nonlocal evals
        p, dp = q(s)
        z, g = f(p)
        evals += 1
        return float(z), sgn * float(g @ dp), p, g      # h' > 0: still rising towards s_end

    # march towards s_end (an arc in steps of at most ARC_STEP: ζ_i along a long arc need not
    # rise or fall only once) until h' turns negative
    steps = max(1, math.ceil(abs(s_end - s0) / ARC_STEP)) if kind == "disc" else 1
    prev, f_prev = s0, best[0] * float(np.linalg.norm(q(s0)[1]))
    converged = False       # the bracket of a sign change of h' shrank to STEP_TOL
    for k in range(1, steps + 1):
        s_k = s0 + (s_end - s0) * k / steps
        z_e, dh_e, p_e, g_e = h(s_k)
        p_star, z_star, g_star = p_e, z_e, g_e
        if dh_e < 0 or evals >= budget:
            break
        prev, f_prev = s_k, dh_e
    if dh_e < 0:
        # h' changes sign between prev (rising) and s_k: Illinois false position on h'
        x0, f0, x1, f1 = prev, f_prev, s_k, dh_e
        width = abs(s_k - prev)
        while evals < budget and abs(x1 - x0) > STEP_TOL * width:
            x = x1 - f1 * (x1 - x0) / (f1 - f0)
            if not min(x0, x1) < x < max(x0, x1):
                x = 0.5 * (x0 + x1)
            z_x, f_x, p_x, g_x = h(x)
            p_star, z_star, g_star = p_x, z_x, g_x
            if f_x == 0:
                break
            if (f_x > 0) != (f1 > 0):
                x0, f0 = x1, f1
            else:
                f0 *= 0.5
            x1, f1 = x, f_x
        else:
            # (f0 and f1 keep opposite signs throughout: a sign change lies in the bracket)
            converged = abs(x1 - x0) <= STEP_TOL * width
    kink = None
    if converged:
        kink = A[i] if kind == "edge" else p_star / max(float(np.linalg.norm(p_star)), 1e-300)
    return np.asarray(p_star, float), float(z_star), g_star, evals, kink
