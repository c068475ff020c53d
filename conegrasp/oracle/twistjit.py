"""The ζ* ascent's kernels: ζ of a twist, the twist step (a barrier method for one small
SOCP) and the ascent loop, with the block-ascent round of Algorithm 1.

These are kernels of :mod:`conegrasp.cones.kernels`: compiled by numba when it is installed
and on. Their reference is the conic solver: :func:`ascend` is the one ascent loop, and the
reference ascent (:func:`reference_ascend`) runs that same loop with Clarabel's step
(:meth:`conegrasp.oracle.build.Programs.twist_step`) and numpy's ζ
(:meth:`conegrasp.cones.conic.Layout.margins_scaled`) in place of the compiled ones. A
compiled ascent whose step fails is retried whole by the reference, never handed over in
the middle.

The step (:meth:`conegrasp.oracle.build.Programs.twist_step`) is

    max t  s.t.  ζ_i(v) ≥ t  (every contact),  u0ᵀv = 1,  ‖v‖ ≤ R,

with ζ_i(v) = d_0 − ‖(d_1, …)‖ on the contact's block of scaled movements
d = Ĝ_iᵀv (FPC: d_0; PCwF and SFCe: a second-order cone). On the plane
u0ᵀv = 1, v = u0 + Q w with Q an orthonormal basis of u0's complement, so the
step is a 6-variable problem in (w, t) with one second-order cone per contact
and the ball. It is solved here by the barrier method of Boyd & Vandenberghe
(§11.3): Newton's method with backtracking on

    −τ t − Σ_i log((d_0 − t)² − ‖d_rest‖²) − log(R² − ‖v‖²),

started strictly inside (w = 0, t below every ζ_i(u0)), τ raised 50-fold per
centring until the duality gap ν/τ (ν = 2 per cone, 1 per linear row, 1 for the
ball) is below 1e-11 of the problem's size — tighter than the conic solver it
replaces (gap tolerance 1e-10).

Why not Clarabel here: the step runs a few times per round of every block ascent,
and on a 7-variable program the interior-point solver's fixed cost per call
(~0.1–0.2 ms) was the largest single cost of the search. The answer is not
trusted: the ascent evaluates ζ exactly at the normalised step and keeps it only
if it gains (:func:`ascend`). On any difficulty (a singular Newton system, no
feasible start, the iteration limits) the kernel reports failure, and the caller
runs the whole ascent again by the reference. SFCl contacts (a max law, not one
cone) always take the reference.
"""

from __future__ import annotations

import math

import numpy as np

from ..cones.conic import small_matrix
from ..cones.kernels import compiled, kernel, pure, with_globals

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
def _barrier(x, p, tau, C, Qg, start, size, nb, s_ball_const, grad, hess, Y, S):
    """Gradient and Hessian of the barrier objective at x = (w, t) (into grad, hess), the
    rows' values Y (y0 = d_0 − t, then d_1, …) and each block's slack S (y0, or
    y0² − ‖d_rest‖²; the last entry is the ball's). False outside the domain."""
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
def _change(alpha, p, tau, x, dx, Y, D, S, start, size, nb):
    """f(x + α dx) − f(x), from the rows' values Y, their rates D along dx and the slacks
    S at x, without the cancellation of subtracting two large values of f (−τ t
    dominates f on the central path's far end). inf when x + α dx leaves the domain."""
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
def _centre_path(C, Qg, p, start, size, s_ball, t0, sizeof, gap_goal):
    """The barrier method on x = (w (p,), t) from w = 0, t = t0 (strictly feasible):
    (ok, x) with the duality gap below ``gap_goal``; τ starts at ν/sizeof."""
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
    for _ in range(OUTER_MAX):
        prev = math.inf
        for _ in range(NEWTON_MAX):
            if not _barrier(x, p, tau, C, Qg, start, size, nb, s_ball, grad, hess, Y, S):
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
                if _change(alpha, p, tau, x, dx, Y, D, S, start, size, nb) <= -0.25 * alpha * dec:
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
    ok, x = _centre_path(C, Qg, 5, start, size, s_ball, z0 - 0.5 * sizeof, sizeof,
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
    ok, x = _centre_path(C, Qg, 6, start, size, 1.0, -0.5 * big, big, GAP_REL * big)
    if not ok:
        return False, u, 0.0
    for a in range(6):
        u[a] = x[a]
    return True, u, x[6]


@kernel
def zeta(Gh, start, size, u):
    """ζ(u/‖u‖) = min_i ζ_i from Ĝᵀu (:func:`conegrasp.oracle.zeta_scaled`)."""
    n = math.sqrt(_sumsq(u))
    if not n > 0:
        return -math.inf
    ncol = Gh.shape[1]
    d = np.empty(ncol)
    for j in range(ncol):
        s = 0.0
        for a in range(6):
            s += u[a] * Gh[a, j]
        d[j] = s
    return block_min(d, start, size) / n


@kernel
def block_min(d, start, size):
    """min_i ζ_i of the scaled movement d = Ĝᵀu: d_0 − ‖(d_1, …)‖ on each contact's block
    (FPC: d_0)."""
    z = math.inf
    for i in range(len(start)):
        k = start[i]
        r = 0.0
        for m in range(1, size[i]):
            r += d[k + m] * d[k + m]
        z = min(z, d[k] - math.sqrt(r))
    return z


@kernel
def _sumsq(x):
    s = 0.0
    for a in range(len(x)):
        s += x[a] * x[a]
    return s


@kernel
def _all_finite(x):
    for a in range(len(x)):
        if not math.isfinite(x[a]):
            return False
    return True


@kernel
def _max_dot(V, nv, u):
    """max over the rows V[:nv] of V[r]·u (−inf for none)."""
    top = -math.inf
    for r in range(nv):
        c = 0.0
        for a in range(6):
            c += V[r, a] * u[a]
        top = max(top, c)
    return top


@kernel
def _round_twist(P, N, codes, mu, mu_s, start, size, u0, max_iter, radius):
    """The twist half of a block-ascent round at a placement (P, N), compiled
    (:func:`round_twist`), with its Ĝ and the grasp's size.

    Where ζ(u0) ≥ 0 (not force-closure), the answer is the maximiser of ζ over the unit
    ball (:func:`ball_max`) if it is no worse than u0, as best_twist takes the oracle's.

    Returns (status, u, z, it, Gh, scale): status 0, u is where the ascent ended; 2,
    ζ(u0) ≥ 0 and :func:`ball_max` failed (the caller asks the oracle, as best_twist
    does); 1, the step of iteration ``it`` failed (the caller goes on from u with the
    conic solver)."""
    Gh = small_matrix(P, N, codes, mu, mu_s)
    m = P.shape[0]
    cx = cy = cz = 0.0
    for i in range(m):
        cx += P[i, 0]
        cy += P[i, 1]
        cz += P[i, 2]
    cx, cy, cz = cx / m, cy / m, cz / m
    far = 0.0
    for i in range(m):
        dx, dy, dz = P[i, 0] - cx, P[i, 1] - cy, P[i, 2] - cz
        far = max(far, math.sqrt(dx * dx + dy * dy + dz * dz))
    scale = 1.0 + far
    step_tol = 1e-13 * scale
    nu = 0.0
    for a in range(6):
        nu += u0[a] * u0[a]
    u = u0 / math.sqrt(nu)
    z = zeta(Gh, start, size, u)
    if z >= 0:
        # not force-closure here: the best twist is the maximiser of ζ over the ball (the
        # oracle's distance program, best_twist's answer); kept if it is no worse than u
        ok, ub, tb = ball_max(Gh, start, size)
        if not ok or not tb > 0.0:
            return 2, u, z, 0, Gh, scale
        zb = zeta(Gh, start, size, ub)
        if zb >= z:
            nb = 0.0
            for a in range(6):
                nb += ub[a] * ub[a]
            return 0, ub / math.sqrt(nb), zb, 0, Gh, scale
        return 0, u, z, 0, Gh, scale
    # the ascent from u0 (it normalises u0 as above), without a merge list
    status, u, z, it, _ = ascend(Gh, start, size, u0, max_iter, step_tol, radius,
                                 np.empty((0, 6)), 0, 0.0, False)
    return status, u, z, it, Gh, scale


@kernel
def ascend(Gh, start, size, u0, max_iter, step_tol, radius, V, nv, merge, use_visited):
    """The ascent of ζ on the unit sphere by twist steps from u0 (the one loop of
    :func:`conegrasp.oracle.ascend_twist`, compiled and by the reference), stopping on a
    gain below ``step_tol``, at ζ ≥ 0, or (with
    ``use_visited``) on reaching within ``merge`` (1 − cos) of a row of V[:nv], the
    iterates of earlier ascents; the new iterates are appended to V.

    Returns (status, u, z, it, nv): status 1 when the step of iteration ``it`` failed
    (u is the point reached), else 0.
    """
    u = u0 / math.sqrt(_sumsq(u0))
    z = zeta(Gh, start, size, u)
    for it in range(1, max_iter + 1):
        if z >= 0:
            return 0, u, z, it - 1, nv
        ok, v, t = twist_step(Gh, start, size, u, radius)
        if not ok or not _all_finite(v):
            return 1, u, z, it, nv
        unew = v / math.sqrt(_sumsq(v))
        znew = zeta(Gh, start, size, unew)
        if znew <= z + step_tol:
            if znew > z:
                u, z = unew, znew
            return 0, u, z, it, nv
        u, z = unew, znew
        if use_visited:
            if nv > 0 and _max_dot(V, nv, u) > 1.0 - merge:
                return 0, u, z, it, nv
            if nv < V.shape[0]:
                V[nv, :] = u
                nv += 1
    return 0, u, z, max_iter, nv


#: the one source of the ascent loop (the plain function, for the reference's binding)
_ASCEND_SOURCE = ascend.py_func


def round_twist(P, N, codes, mu, mu_s, start, size, u0, max_iter, radius):
    """The twist half of a block-ascent round at a placement (P, N) of a few FPC/PCwF/SFCe
    contacts (:func:`conegrasp.problem1.local.best_twist` with its Ĝ built here).

    Where ζ(u0) ≥ 0 (not force-closure), the answer is the maximiser of ζ over the unit
    ball (:func:`ball_max`) if it is no worse than u0, as best_twist takes the oracle's.

    Returns (status, u, z, it, Gh, scale): status 0, u is where the ascent ended; 2, the
    caller runs best_twist (the reference: the oracle where ζ ≥ 0, else the ascent) from u,
    the unit u0, whole — where :func:`ball_max` or a compiled step failed, or where the
    compiled kernels are off. (Status 1, an ascent to go on from the step it failed at, is
    no longer returned.)"""
    if compiled():
        status, u, z, it, Gh, scale = _round_twist(P, N, codes, mu, mu_s, start, size, u0,
                                                   max_iter, radius)
        if status == 0:
            return status, u, z, it, Gh, scale
    else:
        Gh = pure(small_matrix)(P.tolist(), N.tolist(), codes.tolist(), mu.tolist(),
                                mu_s.tolist())
        c = P.mean(axis=0)
        scale = 1.0 + float(np.max(np.linalg.norm(P - c, axis=1)))
    u = u0 / np.linalg.norm(u0)
    return 2, u, math.nan, 0, Gh, scale


def reference_ascend(step, zeta_of):
    """:func:`ascend` with the reference's step and ζ: ``step(Gh, start, size, u, radius)``
    → (ok, v, t) (the conic solver) and ``zeta_of(Gh, start, size, u)`` → ζ(u/‖u‖); the same
    source, run on the interpreter with numpy's vector operations."""
    return with_globals(_ASCEND_SOURCE, twist_step=step, zeta=zeta_of, _sumsq=_np_sumsq,
                        _all_finite=_np_all_finite, _max_dot=_np_max_dot)


def _np_sumsq(x):
    return float(x @ x)


def _np_all_finite(x):
    return bool(np.all(np.isfinite(x)))


def _np_max_dot(V, nv, u):
    return float(np.max(V[:nv] @ u)) if nv else -math.inf


def warm() -> None:
    """Load (or, the first time on a machine, compile) this module's kernels now, on a tiny
    two-contact problem, instead of inside the first timed call (a Dask worker's start-up)."""
    P = np.array([[0.05, 0.0, 0.0], [-0.05, 0.0, 0.0]])
    N = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    codes = np.array([3, 3], np.int64)
    start, size = np.array([0, 4], np.int64), np.array([4, 4], np.int64)
    mu, mu_s = np.array([0.5, 0.5]), np.array([0.004, 0.004])
    u = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    _round_twist(P, N, codes, mu, mu_s, start, size, u, 3, 10.0)
    Gh = small_matrix(P, N, codes, mu, mu_s)
    ascend(Gh, start, size, u, 3, 1e-14, 10.0, np.zeros((4, 6)), 0, 1e-10, True)
    ball_max(Gh, start, size)
