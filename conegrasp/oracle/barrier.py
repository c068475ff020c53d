"""The twist step of the ζ* ascent, a barrier method for one small SOCP (kernels of
:mod:`conegrasp.cones.kernels`; the ascent and its round are in :mod:`.twistjit`).

The step (its reference: :meth:`conegrasp.oracle.build.Programs.twist_step`, Clarabel) is

    max t  s.t.  ζ_i(v) ≥ t  (every contact),  u0ᵀv = 1,  ‖v‖ ≤ R,

with ζ_i(v) = d_0 − ‖(d_1, …)‖ on the contact's block of scaled movements
d = Ĝ_iᵀv (FPC: d_0; PCwF and SFCe: a second-order cone). On the plane
u0ᵀv = 1, v = u0 + Q w with Q an orthonormal basis of u0's complement, so the
step is a 6-variable problem in (w, t) with one second-order cone per contact
and the ball. It is solved here by the barrier method of Boyd & Vandenberghe
(§11.3): Newton's method with backtracking on

    −τ t − Σ_i log((d_0 − t)² − ‖d_rest‖²) − log(R² − ‖v‖²),

started strictly inside (w = 0, t below every ζ_i(u0)), τ raised :data:`MU`-fold per
centring until the duality gap ν/τ (ν = 2 per cone, 1 per linear row, 1 for the
ball) is below :data:`GAP_REL` of the problem's size — tighter than the conic solver it
replaces (gap tolerance 1e-10).

Why not Clarabel here: the step runs a few times per round of every block ascent,
and on a 7-variable program the interior-point solver's fixed cost per call
(~0.1–0.2 ms) was the largest single cost of the search. The answer is not
trusted: the ascent evaluates ζ exactly at the normalised step and keeps it only
if it gains (:func:`conegrasp.oracle.twistjit.ascend`). On any difficulty (a singular
Newton system, no feasible start, the iteration limits) the kernel reports failure, and
the caller runs the whole ascent again by the reference. SFCl contacts (a max law, not one
cone) always take the reference.
"""

from __future__ import annotations

import math

import numpy as np

from ..cones.kernels import kernel

#: τ is multiplied by this per centring
MU = 200.0
#: the duality gap at which the step stops, relative to the problem's size
GAP_REL = 1e-11
#: a centring ends when half the Newton decrement is below this
NEWTON_TOL = 1e-10
#: or when it is below this and no longer falls fourfold per step (round-off at large τ)
STALL_DEC = 1e-5
#: Newton iterations per centring, and centrings
NEWTON_MAX = 60
OUTER_MAX = 40


@kernel
def _barrier(x, tau, prog, work):
    """Gradient and Hessian of the barrier objective at x = (w, t) (into grad, hess), the
    rows' values Y (y0 = d_0 − t, then d_1, …) and each block's slack S (y0, or
    y0² − ‖d_rest‖²; the last entry is the ball's). False outside the domain.

    ``prog`` is the step's program (C, Qg, start, size, s_ball) of :func:`_centre_path`,
    ``work`` its arrays (grad, hess, Y, S)."""
    C, Qg, start, size, s_ball_const = prog
    grad, hess, Y, S = work
    p = Qg.shape[1]
    nb = start.shape[0]
    n = p + 1
    t = x[p]
    for a in range(n):
        grad[a] = 0.0
        for b in range(n):
            hess[a, b] = 0.0
    grad[p] = -tau
    for j in range(C.shape[0]):
        y = C[j]
        for a in range(p):
            y += Qg[j, a] * x[a]
        Y[j] = y
    gs = np.empty(n)
    for i in range(nb):
        k = start[i]
        q = size[i]
        y0 = Y[k] - t
        Y[k] = y0
        if not y0 > 0.0:
            return False
        if q == 1:
            S[i] = y0
            inv = 1.0 / y0
            for a in range(p):
                grad[a] -= Qg[k, a] * inv
            grad[p] += inv
            inv2 = inv * inv
            for a in range(n):
                aa = Qg[k, a] if a < p else -1.0
                for b in range(n):
                    bb = Qg[k, b] if b < p else -1.0
                    hess[a, b] += aa * bb * inv2
            continue
        r2 = 0.0
        for m in range(1, q):
            r2 += Y[k + m] * Y[k + m]
        s = (y0 - math.sqrt(r2)) * (y0 + math.sqrt(r2))
        if not s > 0.0:
            return False
        S[i] = s
        # ∇s = 2 y0 a0 − 2 Σ y_m a_m, ∇²s = 2 a0 a0ᵀ − 2 Σ a_m a_mᵀ (a0 = (Qg_k, −1))
        for a in range(p):
            v = y0 * Qg[k, a]
            for m in range(1, q):
                v -= Y[k + m] * Qg[k + m, a]
            gs[a] = 2.0 * v
        gs[p] = -2.0 * y0
        inv = 1.0 / s
        for a in range(n):
            grad[a] -= gs[a] * inv
        inv2 = inv * inv
        for a in range(n):
            a0a = Qg[k, a] if a < p else -1.0
            for b in range(a, n):
                a0b = Qg[k, b] if b < p else -1.0
                h2 = a0a * a0b
                if a < p and b < p:
                    for m in range(1, q):
                        h2 -= Qg[k + m, a] * Qg[k + m, b]
                val = gs[a] * gs[b] * inv2 - 2.0 * h2 * inv
                hess[a, b] += val
                if b != a:
                    hess[b, a] += val
    ww = 0.0
    for a in range(p):
        ww += x[a] * x[a]
    sb = s_ball_const - ww
    if not sb > 0.0:
        return False
    S[nb] = sb
    inv = 1.0 / sb
    for a in range(p):
        grad[a] += 2.0 * x[a] * inv
    inv2 = inv * inv
    for a in range(p):
        for b in range(p):
            hess[a, b] += 4.0 * x[a] * x[b] * inv2
        hess[a, a] += 2.0 * inv
    return True


@kernel
def _change(alpha, tau, x, dx, blocks, rows):
    """f(x + α dx) − f(x), from the rows' values Y, their rates D along dx and the slacks
    S at x (``rows`` = (Y, D, S); ``blocks`` = (start, size)), without the cancellation of
    subtracting two large values of f (−τ t dominates f on the central path's far end).
    inf when x + α dx leaves the domain."""
    start, size = blocks
    Y, D, S = rows
    p = x.shape[0] - 1
    nb = start.shape[0]
    df = -tau * alpha * dx[p]
    for i in range(nb):
        k = start[i]
        q = size[i]
        d0 = alpha * D[k]
        if not Y[k] + d0 > 0.0:
            return math.inf
        if q == 1:
            df -= math.log1p(d0 / Y[k])
            continue
        ds = d0 * (2.0 * Y[k] + d0)
        for m in range(1, q):
            dm = alpha * D[k + m]
            ds -= dm * (2.0 * Y[k + m] + dm)
        rel = ds / S[i]
        if not rel > -1.0:
            return math.inf
        df -= math.log1p(rel)
    # the ball: sb − (2 w·dw α + α² ‖dw‖²)
    dd = 0.0
    for a in range(p):
        dd += alpha * dx[a] * (2.0 * x[a] + alpha * dx[a])
    rel = -dd / S[nb]
    if not rel > -1.0:
        return math.inf
    df -= math.log1p(rel)
    return df


@kernel
def _solve_pd(H, b, out):
    """out = H⁻¹ b by Cholesky (H symmetric 6×6); False if a pivot is not positive."""
    n = H.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        d = H[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return False
        L[j, j] = math.sqrt(d)
        for i in range(j + 1, n):
            s = H[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * out[k]
        out[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, n):
            s -= L[k, i] * out[k]
        out[i] = s / L[i, i]
    return True


@kernel
def _centre_path(prog, t0, sizeof, gap_goal):
    """The barrier method on x = (w (p,), t) from w = 0, t = t0 (strictly feasible):
    (ok, x) with the duality gap below ``gap_goal``; τ starts at ν/sizeof.

    ``prog`` = (C, Qg, start, size, s_ball): the rows' values at w = 0 (C), their rates in w
    (Qg, (ncol, p)), the cone blocks and the ball's constant R² − ‖v0‖²."""
    C, Qg, start, size, s_ball = prog
    p = Qg.shape[1]
    n = p + 1
    nb = start.shape[0]
    ncol = C.shape[0]
    nu_bar = 1.0
    for i in range(nb):
        nu_bar += 1.0 if size[i] == 1 else 2.0
    x = np.zeros(n)
    x[p] = t0
    tau = nu_bar / sizeof
    grad = np.empty(n)
    hess = np.empty((n, n))
    rhs = np.empty(n)
    dx = np.empty(n)
    Y = np.empty(ncol)
    D = np.empty(ncol)
    S = np.empty(nb + 1)
    work = (grad, hess, Y, S)
    blocks = (start, size)
    rows = (Y, D, S)
    for _ in range(OUTER_MAX):
        prev = math.inf
        for _ in range(NEWTON_MAX):
            if not _barrier(x, tau, prog, work):
                return False, x
            for a in range(n):
                rhs[a] = -grad[a]
            if not _solve_pd(hess, rhs, dx):
                return False, x
            dec = 0.0
            for a in range(n):
                dec -= grad[a] * dx[a]
            if not math.isfinite(dec) or dec < 0.0:
                return False, x
            if 0.5 * dec <= NEWTON_TOL:
                break
            if 0.5 * dec <= STALL_DEC and dec > 0.25 * prev:
                break           # no longer converging quadratically: round-off
            prev = dec
            for j in range(ncol):
                r = 0.0
                for a in range(p):
                    r += Qg[j, a] * dx[a]
                D[j] = r
            for i in range(nb):
                D[start[i]] -= dx[p]
            alpha = 1.0
            ok = False
            for _ in range(60):
                if _change(alpha, tau, x, dx, blocks, rows) <= -0.25 * alpha * dec:
                    ok = True
                    break
                alpha *= 0.5
            if not ok:
                break           # no descent at this τ to round-off: go on to the next τ
            for a in range(n):
                x[a] += alpha * dx[a]
        if nu_bar / tau <= gap_goal:
            return True, x
        tau *= MU
    return False, x


@kernel
def _margins_at(C, start, size):
    """min_i ζ_i of the rows' values C (d per column) and whether they are finite."""
    z0 = math.inf
    for i in range(start.shape[0]):
        kk = start[i]
        q = size[i]
        if q == 1:
            zi = C[kk]
        else:
            r = 0.0
            for m in range(1, q):
                r += C[kk + m] * C[kk + m]
            zi = C[kk] - math.sqrt(r)
        z0 = min(z0, zi)
    return z0


@kernel
def twist_step(Gh, start, size, u0, radius):
    """(ok, v (6,), t): the twist step (module docstring) for the cone blocks given by
    ``start``/``size`` (columns of Gh; size 1 = FPC, 3 = PCwF, 4 = SFCe)."""
    v = np.zeros(6)
    uu = 0.0
    for a in range(6):
        uu += u0[a] * u0[a]
    if not uu > 0.0 or not math.isfinite(uu):
        return False, v, 0.0
    # v0 = u0/‖u0‖² (u0ᵀv0 = 1); the Householder reflection H (H e_k ∥ u0): its other
    # columns are an orthonormal basis Q of u0's complement
    nu = math.sqrt(uu)
    e = u0 / nu
    k = 0
    for a in range(6):
        if abs(e[a]) > abs(e[k]):
            k = a
    hh = e.copy()
    sgn = 1.0 if e[k] >= 0.0 else -1.0
    hh[k] += sgn
    hn = 0.0
    for a in range(6):
        hn += hh[a] * hh[a]
    Q = np.empty((6, 5))
    col = 0
    for c in range(6):
        if c == k:
            continue
        for a in range(6):
            Q[a, col] = (1.0 if a == c else 0.0) - 2.0 * hh[a] * hh[c] / hn
        col += 1
    v0 = u0 / uu
    ncol = Gh.shape[1]
    C = np.empty(ncol)
    Qg = np.empty((ncol, 5))
    big = 0.0
    for j in range(ncol):
        s = 0.0
        for a in range(6):
            s += Gh[a, j] * v0[a]
            big = max(big, abs(Gh[a, j]))
        C[j] = s
        for c in range(5):
            s = 0.0
            for a in range(6):
                s += Gh[a, j] * Q[a, c]
            Qg[j, c] = s
    s_ball = radius * radius - 1.0 / uu
    if not s_ball > 0.0 or not big > 0.0 or not math.isfinite(big):
        return False, v, 0.0
    # ζ_i at v0 and a strictly feasible t below all of them
    z0 = _margins_at(C, start, size)
    if not math.isfinite(z0):
        return False, v, 0.0
    sizeof = max(abs(z0), 1e-3 * big)
    ok, x = _centre_path((C, Qg, start, size, s_ball), z0 - 0.5 * sizeof, sizeof,
                         GAP_REL * max(abs(z0), big))
    if not ok:
        return False, v, 0.0
    for a in range(6):
        s = v0[a]
        for c in range(5):
            s += Q[a, c] * x[c]
        v[a] = s
    return True, v, x[5]


@kernel
def ball_max(Gh, start, size):
    """(ok, u (6,), t): max t s.t. ζ_i(u) ≥ t, ‖u‖ ≤ 1 — a convex program (ζ_i concave),
    whose value is ζ* where the grasp is not force-closure (and 0, at u = 0, where it
    is). The not-force-closure twist of the searches' rounds."""
    u = np.zeros(6)
    ncol = Gh.shape[1]
    big = 0.0
    for j in range(ncol):
        for a in range(6):
            big = max(big, abs(Gh[a, j]))
    if not big > 0.0 or not math.isfinite(big):
        return False, u, 0.0
    C = np.zeros(ncol)
    Qg = np.empty((ncol, 6))
    for j in range(ncol):
        for a in range(6):
            Qg[j, a] = Gh[a, j]
    ok, x = _centre_path((C, Qg, start, size, 1.0), -0.5 * big, big, GAP_REL * big)
    if not ok:
        return False, u, 0.0
    for a in range(6):
        u[a] = x[a]
    return True, u, x[6]
