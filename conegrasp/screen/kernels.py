"""The compiled kernels of the two-contact screening (:mod:`conegrasp.screen`'s docstring).

Every kernel is one source: compiled by numba (``@njit``), or run as the same Python when the
kernels are off (``CONEGRASP_JIT=0``, no numba). They live in one module because numba's
cache tracks the source file of each kernel it compiles and not the files of the kernels it
inlines: a kernel calling a kernel of another module would keep a stale compilation. The
apex grids :data:`GRID3`, :data:`GRID4` are module constants (frozen into the compiled code).
"""

from __future__ import annotations

import math

import numpy as np

from ..numerics import kernel_compiler

try:
    njit = kernel_compiler()
except ImportError:  # CONEGRASP_JIT=0 or no numba: the same functions run as Python
    def njit(**_options):
        return lambda func: func

N_STARTS = 4
"""Newton starts per ζ* solve (:func:`starts_two`)."""

NEWTON_MAX = 30
"""Newton iterations per start."""

LINE_SEARCH = 10
"""Step halvings of one Newton step."""

APEX_GRID = 128
"""Grid points on the 2-sphere of the apex twists (:func:`_apex`)."""

APEX_POLISH = 2
"""The grid's best points polished per apex search (×4 on a 4-dimensional kernel)."""

KKT_TOL = 1e-13
"""A Newton run stops when the KKT residual is below this × the largest entry of Ĝ."""

SIGMA_MAX = 1e6
"""μ_min search: friction scales past this are never force-closure (μ_min = inf)."""

SIGMA_REL_TOL = 2e-5
"""μ_min search: relative accuracy of σ*."""


def sphere_grid(q: int) -> np.ndarray:
    """q nearly uniform unit vectors of R³ (a Fibonacci lattice), (q, 3)."""
    i = np.arange(q) + 0.5
    z = 1.0 - 2.0 * i / q
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (1.0 + 5 ** 0.5) * i
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def sphere_grid4(q: int) -> np.ndarray:
    """About q nearly uniform unit vectors of R⁴ (a lattice in Hopf coordinates), (q', 4)."""
    m = max(2, round((q / 4) ** (1 / 3)))
    out = []
    for i in range(m):
        eta = np.arcsin(np.sqrt((i + 0.5) / m))
        for a in np.linspace(0, 2 * np.pi, 2 * m, endpoint=False) + 0.3 * i:
            for b in np.linspace(0, 2 * np.pi, 2 * m, endpoint=False) + 0.7 * i:
                out.append([np.cos(eta) * np.cos(a), np.cos(eta) * np.sin(a),
                            np.sin(eta) * np.cos(b), np.sin(eta) * np.sin(b)])
    return np.array(out)


GRID3 = sphere_grid(APEX_GRID)
"""The apex search's grid on the 2-sphere (a 3-dimensional apex kernel)."""

GRID4 = sphere_grid4(16 * APEX_GRID)
"""The apex search's grid on the 3-sphere (a contact without torsion: a 4-dimensional kernel)."""


@njit(cache=True, nogil=True, error_model="numpy")
def _project(A, k, u):
    """(aᵀu, Bᵀu) of the contact whose four columns of A (n, 8) start at k, at u (n,)."""
    d0 = y0 = y1 = y2 = 0.0
    for a in range(A.shape[0]):
        ua = u[a]
        d0 += A[a, k] * ua
        y0 += A[a, k + 1] * ua
        y1 += A[a, k + 2] * ua
        y2 += A[a, k + 3] * ua
    return d0, y0, y1, y2


@njit(cache=True, nogil=True, error_model="numpy")
def _cone(A, k, u, g, H, want_h):
    """ζ of the contact whose four columns of A (n, 8) start at k, at u (n,): its gradient
    into g and (want_h) its Hessian into H; returns (ζ, ‖Bᵀu‖)."""
    n = A.shape[0]
    d0, y0, y1, y2 = _project(A, k, u)
    nb = math.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
    if nb > 0.0:
        y0 /= nb
        y1 /= nb
        y2 /= nb
    for a in range(n):
        g[a] = A[a, k] - (A[a, k + 1] * y0 + A[a, k + 2] * y1 + A[a, k + 3] * y2)
    if want_h:
        if nb > 1e-300:
            # H = -B (I - yh yh^T) B^T / nb, B yh = A[:, k] - g
            for a in range(n):
                ba = A[a, k] - g[a]
                for b in range(a, n):
                    s = (A[a, k + 1] * A[b, k + 1] + A[a, k + 2] * A[b, k + 2]
                         + A[a, k + 3] * A[b, k + 3])
                    h = -(s - ba * (A[b, k] - g[b])) / nb
                    H[a, b] = h
                    H[b, a] = h
        else:
            H[:, :] = 0.0
    return d0 - nb, nb


@njit(cache=True, nogil=True, error_model="numpy")
def _zeta(A, u):
    """min_i ζ_i(u/‖u‖) (no allocation: the grid's inner loop)."""
    n = A.shape[0]
    uu = 0.0
    for a in range(n):
        uu += u[a] * u[a]
    best = np.inf
    for k in (0, 4):
        d0, y0, y1, y2 = _project(A, k, u)
        z = d0 - math.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
        if z < best:
            best = z
    return best / math.sqrt(uu)


@njit(cache=True, nogil=True, error_model="numpy")
def _residual(A, x, F, J, want_j, G, H):
    """The KKT system F(x) (x = u, λ, z) and its Jacobian J (work arrays G (2, n) for the
    cones' gradients, H (2, n, n) for their Hessians); returns ‖F‖."""
    n = A.shape[0]
    g1, g2, H1, H2 = G[0], G[1], H[0], H[1]
    u = x[:n]
    lam = x[n]
    z = x[n + 1]
    z1, _ = _cone(A, 0, u, g1, H1, want_j)
    z2, _ = _cone(A, 4, u, g2, H2, want_j)
    uu = 0.0
    for a in range(n):
        F[a] = lam * g1[a] + (1.0 - lam) * g2[a] - z * u[a]
        uu += u[a] * u[a]
    F[n] = z1 - z2
    F[n + 1] = 0.5 * (uu - 1.0)
    if want_j:
        for a in range(n):
            for b in range(n):
                J[a, b] = lam * H1[a, b] + (1.0 - lam) * H2[a, b]
            J[a, a] -= z
            J[a, n] = g1[a] - g2[a]
            J[a, n + 1] = -u[a]
            J[n, a] = g1[a] - g2[a]
            J[n + 1, a] = u[a]
        J[n:, n:] = 0.0
    r = 0.0
    for a in range(n + 2):
        r += F[a] * F[a]
    return math.sqrt(r)


@njit(cache=True, nogil=True, error_model="numpy")
def _lu_solve(J, F, W, dx):
    """dx = −J⁻¹F by Gaussian elimination with partial pivoting (LAPACK's gesv, written out
    on the work matrix W so the small systems of the Newton steps allocate nothing); False
    when a pivot is zero (a singular J)."""
    m = F.shape[0]
    for a in range(m):
        dx[a] = -F[a]
        for b in range(m):
            W[a, b] = J[a, b]
    for c in range(m):
        p = c
        big = abs(W[c, c])
        for a in range(c + 1, m):
            v = abs(W[a, c])
            if v > big:
                big = v
                p = a
        if big == 0.0:
            return False
        if p != c:
            for b in range(m):
                t = W[c, b]
                W[c, b] = W[p, b]
                W[p, b] = t
            t = dx[c]
            dx[c] = dx[p]
            dx[p] = t
        inv = 1.0 / W[c, c]
        for a in range(c + 1, m):
            f = W[a, c] * inv
            if f != 0.0:
                for b in range(c + 1, m):
                    W[a, b] -= f * W[c, b]
                dx[a] -= f * dx[c]
    for c in range(m - 1, -1, -1):
        s = dx[c]
        for b in range(c + 1, m):
            s -= W[c, b] * dx[b]
        dx[c] = s / W[c, c]
    return True


@njit(cache=True, nogil=True, error_model="numpy")
def _newton(A, x):
    """Damped Newton on the KKT system from x (in place); True when it converged."""
    n = A.shape[0]
    m = n + 2
    F = np.zeros(m)
    J = np.zeros((m, m))
    Ft = np.zeros(m)
    G = np.zeros((2, n))
    H = np.zeros((2, n, n))
    xt = x.copy()
    W = np.empty((m, m))
    dx = np.empty(m)
    tol = KKT_TOL * max(np.max(np.abs(A)), 1.0)
    r = _residual(A, x, F, J, True, G, H)
    for _ in range(NEWTON_MAX):
        if r < tol:
            return True
        if not np.all(np.isfinite(J)):
            return False
        if not _lu_solve(J, F, W, dx) or not np.all(np.isfinite(dx)):
            return False
        t = 1.0
        ok = False
        for _ls in range(LINE_SEARCH):
            for a in range(m):
                xt[a] = x[a] + t * dx[a]
            rt = _residual(A, xt, Ft, J, False, G, H)
            if rt < (1.0 - 1e-4 * t) * r or rt < tol:
                ok = True
                break
            t *= 0.5
        if not ok:
            return r < 1e3 * tol
        x[:] = xt
        r = _residual(A, x, F, J, True, G, H)
    return r < 1e3 * tol


@njit(cache=True, nogil=True, error_model="numpy")
def _polish(A, u0, u_out):
    """Newton from u0 on the KKT system (both contacts active); the normalised root into
    u_out when λ ∈ [0, 1]; returns min_i ζ_i there (−inf if no valid root)."""
    n = A.shape[0]
    x = np.zeros(n + 2)
    x[:n] = u0 / math.sqrt(np.sum(u0 * u0))
    x[n] = 0.5
    x[n + 1] = _zeta(A, x[:n])
    if not _newton(A, x):
        return -np.inf
    if x[n] < -1e-9 or x[n] > 1.0 + 1e-9:
        return -np.inf
    u_out[:] = x[:n] / math.sqrt(np.sum(x[:n] * x[:n]))
    return _zeta(A, u_out)


@njit(cache=True, nogil=True, error_model="numpy")
def _kernels(A, Q, D):
    """Orthonormal bases of ker B_jᵀ (each contact's apex twists) into Q (2, 6, 4), their
    dimensions into D (3; 4 for a contact without torsion; 0 when neither)."""
    for j in range(2):
        k = 4 * j
        B = np.ascontiguousarray(A[:, k + 1:k + 4].T)      # (3, 6)
        _, sv, Vt = np.linalg.svd(B)
        rank = 3
        while rank > 0 and not sv[rank - 1] > 1e-12 * max(sv[0], 1e-300):
            rank -= 1
        d = 6 - rank
        D[j] = d if d in (3, 4) else 0
        for a in range(6):
            for c in range(4):
                Q[j, a, c] = Vt[rank + c, a] if c < d and D[j] > 0 else 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def _apex(A, j, Q, D, use_grid, u0, u_out):
    """The best twist at which contact j (0 or 1) sits at its cone's apex (B_jᵀu = 0: it only
    moves along its normal, with no spin): max min(ζ_1, ζ_2) over the unit sphere of
    ker B_jᵀ (basis Q[j], dimension D[j]: 3, or 4 for a contact without torsion), from the
    best point of the grid GRID3 (q, 3) or GRID4 (q, 4) (``use_grid``; else from u0 projected on
    ker B_jᵀ), polished by Newton. Into u_out; returns the value (−inf: none)."""
    d = D[j]
    if d == 0:
        return -np.inf
    k = 4 * j
    o = 4 - k
    R = np.zeros((d, 8))
    for a in range(d):
        for b in range(6):
            q = Q[j, b, a]
            R[a, k] += q * A[b, k]
            for c in range(4):
                R[a, o + c] += q * A[b, o + c]
    best = -np.inf
    wb = np.zeros(d)
    if not use_grid:
        for a in range(d):
            for b in range(6):
                wb[a] += Q[j, b, a] * u0[b]
        if not np.sum(wb * wb) > 0.0:
            return -np.inf
        best = _zeta(R, wb)
    else:
        # the grid's best points (APEX_POLISH of them, more on a 4-dimensional kernel),
        # each polished
        G = GRID3 if d == 3 else GRID4
        m = APEX_POLISH if d == 3 else 4 * APEX_POLISH
        top = np.full(m, -np.inf)
        idx = np.zeros(m, np.int64)
        for q in range(G.shape[0]):
            z = _zeta(R, G[q])
            if z > top[m - 1]:
                i = m - 1
                while i > 0 and top[i - 1] < z:
                    top[i] = top[i - 1]
                    idx[i] = idx[i - 1]
                    i -= 1
                top[i] = z
                idx[i] = q
        best = top[0]
        wb[:] = G[idx[0]]
        wp = np.zeros(d)
        for i in range(1, m):
            if top[i] > -np.inf:
                zp = _polish(R, G[idx[i]], wp)
                if zp > best:
                    best = zp
                    wb[:] = wp
    wp = np.zeros(d)
    zp = _polish(R, wb, wp)
    if zp > best:
        best = zp
        wb[:] = wp
    # the other contact alone active: the maximum of its ζ on the kernel's sphere
    zp = _single(R, 1 - j, wb, wp)
    if zp > best:
        best = zp
        wb[:] = wp
    # contact j alone active: its ζ_j = a_jᵀu is linear on the kernel, largest along a_j
    nr = 0.0
    for a in range(d):
        wp[a] = R[a, k]
        nr += wp[a] * wp[a]
    if nr > 0.0:
        zp = _zeta(R, wp)
        if zp > best:
            best = zp
            wb[:] = wp / math.sqrt(nr)
    nw = math.sqrt(np.sum(wb * wb))
    for b in range(6):
        s = 0.0
        for a in range(d):
            s += Q[j, b, a] * wb[a]
        u_out[b] = s / nw
    return best


@njit(cache=True, nogil=True, error_model="numpy")
def _single(A, j, u0, u_out):
    """max ζ_j on the unit sphere (contact j alone active), by Newton on ∇ζ_j = z u,
    ‖u‖ = 1 from u0; into u_out, returns min_i ζ_i there (−inf if no convergence)."""
    n = A.shape[0]
    k = 4 * j
    x = np.zeros(n + 1)
    x[:n] = u0 / math.sqrt(np.sum(u0 * u0))
    g = np.zeros(n)
    H = np.zeros((n, n))
    F = np.zeros(n + 1)
    J = np.zeros((n + 1, n + 1))
    W = np.empty((n + 1, n + 1))
    dx = np.empty(n + 1)
    zk, _ = _cone(A, k, x[:n], g, H, False)
    x[n] = zk
    ok = False
    tol = KKT_TOL * max(1.0, np.max(np.abs(A)))
    for _ in range(NEWTON_MAX):
        zk, _ = _cone(A, k, x[:n], g, H, True)
        for a in range(n):
            F[a] = g[a] - x[n] * x[a]
        F[n] = 0.5 * (np.sum(x[:n] * x[:n]) - 1.0)
        if math.sqrt(np.sum(F * F)) < tol:
            ok = True
            break
        J[:, :] = 0.0
        for a in range(n):
            for b in range(n):
                J[a, b] = H[a, b]
            J[a, a] -= x[n]
            J[a, n] = -x[a]
            J[n, a] = x[a]
        if not _lu_solve(J, F, W, dx) or not np.all(np.isfinite(dx)):
            return -np.inf
        x += dx
    if not ok:
        return -np.inf
    u_out[:] = x[:n] / math.sqrt(np.sum(x[:n] * x[:n]))
    return _zeta(A, u_out)


@njit(cache=True, nogil=True, error_model="numpy")
def _both_apex(A, u_out):
    """The best twist at which both contacts sit at their apexes (B_1ᵀu = B_2ᵀu = 0; a line
    or plane of twists when a contact has no torsion, else none): ζ_i = a_iᵀu are linear
    there. Into u_out; returns the value (−inf: none)."""
    B = np.zeros((6, 6))
    B[:3] = A[:, 1:4].T
    B[3:] = A[:, 5:8].T
    _, sv, Vt = np.linalg.svd(B)
    tol = 1e-12 * max(sv[0], 1e-300)
    r = int(np.sum(sv > tol))
    best = -np.inf
    u = np.zeros(6)
    if r >= 6:
        return best
    m = 1 if r == 5 else 360
    for i in range(2 * m):
        t = math.pi * i / m
        for a in range(6):
            u[a] = math.cos(t) * Vt[r, a]
            if r < 5:
                u[a] += math.sin(t) * Vt[r + 1, a]
        z = _zeta(A, u)
        if z > best:
            best = z
            u_out[:] = u
    return best


@njit(cache=True, nogil=True, error_model="numpy")
def _solve_one(A, Q, D, S, u_out):
    """ζ* of one grasp: the best of the apex twists of either contact (their grids and
    Newton), the maxima of one contact alone (when not force-closure) and the Newton roots
    from the starts S (k, 6); its unit twist into u_out; returns ζ*."""
    best = -np.inf
    ut = np.zeros(6)
    ua = np.zeros(6)
    if D[0] == 4 or D[1] == 4:
        best = _both_apex(A, u_out)
    for j in range(2):
        z = _apex(A, j, Q, D, True, ua, ut)
        if z > best:
            best = z
            u_out[:] = ut
    for s in range(S.shape[0]):
        z = _zeta(A, S[s])
        if z > best:
            best = z
            u_out[:] = S[s] / math.sqrt(np.sum(S[s] * S[s]))
        z = _polish(A, S[s], ut)
        if z > best:
            best = z
            u_out[:] = ut
    return best


@njit(cache=True, nogil=True, error_model="numpy")
def _scaled(A, sigma, out):
    """A with the friction and torsion columns times σ, into out."""
    for a in range(A.shape[0]):
        for k in range(8):
            out[a, k] = A[a, k] if k % 4 == 0 else sigma * A[a, k]


@njit(cache=True, nogil=True, error_model="numpy")
def _track(A, Q, D, u, kind, u_out):
    """ζ* near the twist u, no grid: the polish of one kind (0, 1: the apex of that contact;
    2: both contacts sliding) from u, or of all three when ``kind`` is −1. The best into
    u_out; returns (its value, its kind)."""
    best = _zeta(A, u)
    u_out[:] = u
    bk = -1
    ut = np.zeros(6)
    for j in range(3):
        if kind >= 0 and j != kind:
            continue
        if j < 2:
            z = _apex(A, j, Q, D, False, u, ut)
        else:
            z = _polish(A, u, ut)
        if z > best:
            best = z
            bk = j
            u_out[:] = ut
    return best, bk


@njit(cache=True, nogil=True, error_model="numpy")
def _mu_scale(A, Q, D, S, z1, u1, guess, zt):
    """σ* (the smallest friction scale at which the grasp is force-closure) of one grasp whose
    ζ*(1) = z1 at the twist u1: a bracket from ``guess`` (steps from it of 2 %, 8 %, 32 %,
    then factors 1/2 or 4), then a secant (Illinois) on ζ*(σ) = 0 with ζ* tracked from the last twist
    (:func:`_track`, the kind of root that was best; a bracket end that stays
    force-closure is searched in full), and the
    full search at the force-closure end: a twist with ζ ≥ 0 found there moves the bracket
    and the secant runs again. ζ ≥ −``zt`` counts as ζ ≥ 0 (the oracle's zero margin)."""
    As = np.empty_like(A)
    u = u1.copy()
    ut = np.zeros(6)
    lo, zlo, hi, zhi = -1.0, 0.0, -1.0, 0.0
    kind = -1
    if z1 < -zt:
        hi, zhi = 1.0, z1
    else:
        lo, zlo = 1.0, z1
    s = guess if (guess > 0.0 and np.isfinite(guess)) else 1.0
    for _restart in range(4):
        step = 0.02
        for _ in range(80):
            if lo >= 0.0 and hi >= 0.0:
                break
            # steps away from the known end grow fourfold (σ* is usually near the guess)
            if hi < 0.0 and s <= lo:
                s = lo * (1.0 + step) if step < 3.0 else lo * 4.0
                step *= 4.0
            if lo < 0.0 and s >= hi:
                s = hi * (1.0 - step) if step < 0.5 else hi * 0.5
                step *= 4.0
            if s > SIGMA_MAX:
                return np.inf
            if s < 1e-12:
                return 0.0
            _scaled(A, s, As)
            z, kind = _track(As, Q, D, u, -1, ut)
            u[:] = ut
            if z < -zt and lo < 0.0:
                z = _solve_one(As, Q, D, S, ut)
                if z >= -zt:
                    u[:] = ut
            if z >= -zt:
                lo, zlo = s, z
            else:
                hi, zhi = s, z
        if lo < 0.0 or hi < 0.0:
            return np.inf if hi < 0.0 else 0.0
        side = 0
        for _ in range(100):
            if hi - lo <= SIGMA_REL_TOL * hi:
                break
            s = (lo * zhi - hi * zlo) / (zhi - zlo)
            if not (lo < s < hi):
                s = 0.5 * (lo + hi)
            _scaled(A, s, As)
            z, k2 = _track(As, Q, D, u, kind, ut)
            if k2 < 0:    # the kind tracked lost its root: all three
                z, k2 = _track(As, Q, D, u, -1, ut)
            if k2 >= 0:
                kind = k2
            u[:] = ut
            if z >= -zt:
                lo, zlo = s, z
                if side == -1:
                    zhi *= 0.5
                side = -1
            else:
                hi, zhi = s, z
                if side == 1:
                    zlo *= 0.5
                side = 1
        _scaled(A, hi, As)
        zh = _solve_one(As, Q, D, S, ut)
        if zh < -zt:
            return hi
        lo, zlo = hi, zh
        u[:] = ut
        hi = -1.0
        s = lo * 1.5
    return lo


@njit(cache=True, nogil=True, error_model="numpy")
def _to_normalized(u, c, L, out):
    """The twist of the normalised grasp (positions (r − c)/L, μ_s/L) that moves every contact
    as the raw twist u does: ε' = ε + φ × c, φ' = Lφ (so ζ_i keep their signs)."""
    e0 = u[0] + u[4] * c[2] - u[5] * c[1]
    e1 = u[1] + u[5] * c[0] - u[3] * c[2]
    e2 = u[2] + u[3] * c[1] - u[4] * c[0]
    out[0], out[1], out[2] = e0, e1, e2
    out[3], out[4], out[5] = L * u[3], L * u[4], L * u[5]


@njit(cache=True, nogil=True, error_model="numpy")
def _to_raw(u, c, L, out):
    """The inverse of :func:`_to_normalized`."""
    p0, p1, p2 = u[3] / L, u[4] / L, u[5] / L
    out[0] = u[0] - (p1 * c[2] - p2 * c[1])
    out[1] = u[1] - (p2 * c[0] - p0 * c[2])
    out[2] = u[2] - (p0 * c[1] - p1 * c[0])
    out[3], out[4], out[5] = p0, p1, p2


@njit(cache=True, nogil=True, error_model="numpy")
def screen_batch(AA, SS, C, Ls, guess, zt, want, OUT):
    """Per grasp k: ζ* of the raw grasp AA[k, 0] (into OUT[k, 0], its twist into OUT[k, 3:9])
    and ζ* of the normalised AA[k, 1] (into OUT[k, 1]; centroid C[k], length Ls[k]), from the
    Newton starts SS[k, 0] and SS[k, 1]; each search's best twist, carried to the other
    grasp's coordinates, starts a local search there (:func:`_track`). Then σ* (into
    OUT[k, 2], from ``guess``, ζ ≥ −``zt`` counting as not force-closure) when want[2]."""
    Q = np.zeros((2, 6, 4))
    D = np.zeros(2, np.int64)
    Qn = np.zeros((2, 6, 4))
    Dn = np.zeros(2, np.int64)
    un = np.zeros(6)
    ut = np.zeros(6)
    um = np.zeros(6)
    U = np.zeros(6)
    for k in range(AA.shape[0]):
        A = AA[k, 0]
        An = AA[k, 1]
        _kernels(A, Q, D)
        _kernels(An, Qn, Dn)
        z0 = _solve_one(A, Q, D, SS[k, 0], U)
        qn = _solve_one(An, Qn, Dn, SS[k, 1], un)
        _to_normalized(U, C[k], Ls[k], um)
        z, _ = _track(An, Qn, Dn, um, -1, ut)
        _to_raw(un, C[k], Ls[k], um)
        if z > qn:
            qn = z
            un[:] = ut
        z, _ = _track(A, Q, D, um, -1, ut)
        if z > z0:
            z0 = z
            U[:] = ut
        OUT[k, 0] = z0
        OUT[k, 1] = qn
        OUT[k, 3:9] = U
        if want[2]:
            OUT[k, 2] = _mu_scale(An, Qn, Dn, SS[k, 1], qn, un, guess[k], zt)
