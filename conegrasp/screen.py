"""Fast screening of two-contact grasps: ζ*, its unit-free form and μ_min for many pairs at once.

The planner's hot path (:mod:`conegrasp.plan`, step 2) scores hundreds of two-pad
candidates with the fixed-contact scores ``zeta0``, ``quality_normalized`` and ``mu_min``.
The oracle (:class:`conegrasp.oracle.Oracle`) answers each with conic programs and their
certificates; for two contacts this module computes the same values from the structure of
the problem, compiled (numba) and batched over the candidates.

The problem
    With Ĝ_i = [a_i, B_i] the scaled wrench columns of contact i (a_i = (n_i, r_i × n_i),
    B_i the friction and torsion columns times μ, μ_s), ζ_i(u) = a_iᵀu − ‖B_iᵀu‖ and
    ζ* = max over ‖u‖ = 1 of min(ζ_1, ζ_2)(u) (DESIGN.md; the oracle's ``zeta_star``).

ζ* for two contacts (:func:`screen_two`, :func:`_solve_one`)
    The maximiser has one of three shapes, each searched on its own and the best value kept
    (a twist attains it, so it is a lower bound of ζ*, as the oracle's is):

    * *an apex*: contact j sits at its cone's apex (B_jᵀu = 0: it only moves along its
      normal, with no spin) — the pivots about a contact that are the weakest motions of most
      pinches. The twists form ker B_jᵀ (3-dimensional; 4 for a contact without torsion),
      where ζ_j is linear: the unit sphere of the kernel is searched on a grid
      (:data:`APEX_GRID` points) and its best points polished by Newton
      (:func:`_apex`); a contact without torsion also gives twists with both contacts at
      their apexes (:func:`_both_apex`);
    * *both contacts sliding*: a root of the Karush–Kuhn–Tucker system in (u, λ, z)

          λ∇ζ_1(u) + (1 − λ)∇ζ_2(u) = z u,   ζ_1(u) = ζ_2(u),   ‖u‖² = 1,   λ ∈ [0, 1]

      (a symmetric Jacobian from the cones' Hessians −B(I − ŷŷᵀ)Bᵀ/‖Bᵀu‖), by damped Newton
      from :data:`N_STARTS` twists about the contact line (:func:`starts_two`);
    * *one contact alone active* (only when not force-closure; :func:`_single`).

    When force-closure (ζ* < 0) one active contact alone is never a local maximum: its set
    {ζ_i ≥ t} contains the lines of a 2-dimensional kernel, along which the norm grows.
    The raw and the normalised grasp (``quality_normalized``) move their contacts alike
    under a change of twist coordinates (:func:`_to_normalized`), so each search's best twist
    starts a local search in the other.

μ_min for two contacts (:func:`_mu_scale`)
    With the friction scale σ (μ, μ_s → σμ, σμ_s), ζ*(σ) falls with σ and μ_min = σ*·μ at
    ζ*(σ*) = 0: a bracket from the line-in-cone guess
    (:func:`conegrasp.problem2.two_contact_mu_hint`), then a secant (Illinois) on ζ*(σ)
    with ζ* tracked from the last twist, and the full search at the bracket's force-closure
    end (a twist with ζ ≥ 0 there moves the bracket and the secant runs again).

What is checked
    ``tests/test_screen.py`` compares the values with the oracle's (``Oracle.test`` for
    ``zeta0`` and ``quality_normalized``, ``minimum_friction`` for ``mu_min``) on random
    two-contact grasps, SFCe and PCwF, the contact models of a parallel jaw's pads: the
    verdicts agree on every grasp; the values on most, the others' ζ* within 10 % (the
    misses seen: a contact without torsion whose maximiser lies on a narrow ridge of its
    apex set; μ_min far above the line-in-cone guess). ``experiments/bench_plan.py`` measures
    the agreement on the planner's own candidates. These values rank candidates; they are
    not certified: the planner scores the grasps it keeps with the oracle and the proofs.
"""

from __future__ import annotations

import math

import numpy as np

from .numerics import DEFAULT, kernel_compiler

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
"""The grid's best points polished per apex search (four times as many on a 4-dimensional
kernel, whose grid is 16 times as large)."""

KKT_TOL = 1e-13
"""A Newton run stops when the KKT residual is below this × the largest entry of Ĝ
(twists are unit)."""

SIGMA_MAX = 1e6
"""μ_min search: friction scales past this are never force-closure (μ_min = inf)."""

SIGMA_REL_TOL = 2e-5
"""μ_min search: relative accuracy of σ*."""

MODELS = ("SFCe", "PCwF")
"""Contact models the screening computes (a parallel jaw's pads)."""


# ---------------------------------------------------------------------------
# the scaled wrench columns of many two-contact grasps
# ---------------------------------------------------------------------------

def scaled_columns(positions, normals, mu, mu_s) -> np.ndarray:
    """Ĝ of many two-contact grasps, as the oracle builds it (tangents aside, which ζ ignores).

    Parameters
    ----------
    positions, normals : (g, 2, 3) float
        Contact points and unit inward normals.
    mu : float, (g,) or (g, 2) float
    mu_s : float, (g,) or (g, 2) float
        Torsional friction (a length; 0 for PCwF).

    Returns
    -------
    (g, 6, 8) float
        Per contact four columns: the normal wrench a_i, μ × two tangent wrenches,
        μ_s × the torsion wrench.
    """
    P = np.asarray(positions, float)
    N = np.asarray(normals, float)
    if P.ndim != 3 or P.shape[1:] != (2, 3) or N.shape != P.shape:
        raise ValueError("positions and normals must be (g, 2, 3)")
    g = P.shape[0]
    mu = _per_contact(mu, g)
    mu_s = _per_contact(mu_s, g)
    helper = np.zeros_like(N)
    use_x = np.abs(N[..., 0]) < 0.9
    helper[use_x, 0] = 1.0
    helper[~use_x, 1] = 1.0
    O = np.cross(helper, N)
    O /= np.linalg.norm(O, axis=-1, keepdims=True)
    T = np.cross(N, O)
    A = np.zeros((g, 6, 8))
    for i in range(2):
        k = 4 * i
        p, n, o, t = P[:, i], N[:, i], O[:, i], T[:, i]
        A[:, :3, k], A[:, 3:, k] = n, np.cross(p, n)
        m = mu[:, i, None]
        A[:, :3, k + 1], A[:, 3:, k + 1] = m * o, m * np.cross(p, o)
        A[:, :3, k + 2], A[:, 3:, k + 2] = m * t, m * np.cross(p, t)
        A[:, 3:, k + 3] = mu_s[:, i, None] * n
    return A


def _per_contact(v, g: int) -> np.ndarray:
    v = np.asarray(v, float)
    if v.ndim == 1:
        v = v[:, None]
    return np.broadcast_to(v, (g, 2)).astype(float)


def starts_two(positions) -> np.ndarray:
    """:data:`N_STARTS` unit starting twists per grasp, (g, N_STARTS, 6).

    In the frame of the contact line (x from contact 1 to 2, y, z perpendicular), about the
    contacts' centroid c (a rotation φ about c is the twist (−φ × c, φ)): the rotations ±x
    about the contact line, and that rotation mixed with a translation along ±x. The
    maximisers where both contacts slide (not at an apex, :func:`_apex`) were reached from
    these on the test grasps (``tests/test_screen.py``).
    """
    P = np.asarray(positions, float)
    g = P.shape[0]
    c = P.mean(axis=1)
    x = P[:, 1] - P[:, 0]
    L = np.linalg.norm(x, axis=1)
    x /= np.where(L > 0, L, 1.0)[:, None]
    helper = np.where((np.abs(x[:, :1]) < 0.9), np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    y = np.cross(x, helper)
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    z = np.cross(x, y)
    h = 0.5 * np.where(L > 0, L, 1.0)[:, None]

    def rot(w):
        return np.concatenate([-np.cross(w, c), w], axis=1)

    def trans(v):
        return np.concatenate([v, np.zeros_like(v)], axis=1)

    S = [rot(x), rot(-x), trans(x) + rot(x), trans(x) - rot(x)]
    S = np.stack(S, axis=1)
    assert S.shape == (g, N_STARTS, 6)
    return S / np.linalg.norm(S, axis=2, keepdims=True)


# ---------------------------------------------------------------------------
# the compiled kernels
# ---------------------------------------------------------------------------

@njit(cache=True, nogil=True, error_model="numpy")
def _cone(A, k, u, g, H, want_h):
    """ζ of the contact whose four columns of A (n, 8) start at k, at u (n,): its gradient
    into g and (want_h) its Hessian into H; returns (ζ, ‖Bᵀu‖)."""
    n = A.shape[0]
    d0 = 0.0
    y0 = 0.0
    y1 = 0.0
    y2 = 0.0
    for a in range(n):
        ua = u[a]
        d0 += A[a, k] * ua
        y0 += A[a, k + 1] * ua
        y1 += A[a, k + 2] * ua
        y2 += A[a, k + 3] * ua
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
            for a in range(n):
                for b in range(n):
                    H[a, b] = 0.0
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
        d0 = 0.0
        y0 = 0.0
        y1 = 0.0
        y2 = 0.0
        for a in range(n):
            ua = u[a]
            d0 += A[a, k] * ua
            y0 += A[a, k + 1] * ua
            y1 += A[a, k + 2] * ua
            y2 += A[a, k + 3] * ua
        z = d0 - math.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
        if z < best:
            best = z
    return best / math.sqrt(uu)


@njit(cache=True, nogil=True, error_model="numpy")
def _residual(A, x, F, J, want_j, g1, g2, H1, H2):
    """The KKT system F(x) (x = u, λ, z) and its Jacobian J (work arrays g1, g2, H1, H2);
    returns ‖F‖."""
    n = A.shape[0]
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
        for a in range(n, n + 2):
            for b in range(n, n + 2):
                J[a, b] = 0.0
    r = 0.0
    for a in range(n + 2):
        r += F[a] * F[a]
    return math.sqrt(r)


@njit(cache=True, nogil=True, error_model="numpy")
def _newton(A, x):
    """Damped Newton on the KKT system from x (in place); True when it converged."""
    n = A.shape[0]
    m = n + 2
    F = np.zeros(m)
    J = np.zeros((m, m))
    Ft = np.zeros(m)
    g1 = np.zeros(n)
    g2 = np.zeros(n)
    H1 = np.zeros((n, n))
    H2 = np.zeros((n, n))
    xt = x.copy()
    scale = 0.0
    for a in range(n):
        for b in range(8):
            scale = max(scale, abs(A[a, b]))
    tol = KKT_TOL * max(scale, 1.0)
    r = _residual(A, x, F, J, True, g1, g2, H1, H2)
    for _ in range(NEWTON_MAX):
        if r < tol:
            return True
        if not np.all(np.isfinite(J)):
            return False
        try:
            dx = np.linalg.solve(J, -F)
        except Exception:
            return False
        if not np.all(np.isfinite(dx)):
            return False
        t = 1.0
        ok = False
        for _ls in range(LINE_SEARCH):
            for a in range(m):
                xt[a] = x[a] + t * dx[a]
            rt = _residual(A, xt, Ft, J, False, g1, g2, H1, H2)
            if rt < (1.0 - 1e-4 * t) * r or rt < tol:
                ok = True
                break
            t *= 0.5
        if not ok:
            return r < 1e3 * tol
        x[:] = xt
        r = _residual(A, x, F, J, True, g1, g2, H1, H2)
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
def _apex(A, j, Q, D, W, W4, use_grid, u0, u_out):
    """The best twist at which contact j (0 or 1) sits at its cone's apex (B_jᵀu = 0: it only
    moves along its normal, with no spin): max min(ζ_1, ζ_2) over the unit sphere of
    ker B_jᵀ (basis Q[j], dimension D[j]: 3, or 4 for a contact without torsion), from the
    best point of the grid W (q, 3) or W4 (q, 4) (``use_grid``; else from u0 projected on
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
        G = W if d == 3 else W4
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
        for a in range(n + 1):
            for b in range(n + 1):
                J[a, b] = 0.0
        for a in range(n):
            for b in range(n):
                J[a, b] = H[a, b]
            J[a, a] -= x[n]
            J[a, n] = -x[a]
            J[n, a] = x[a]
        try:
            dx = np.linalg.solve(J, -F)
        except Exception:
            return -np.inf
        if not np.all(np.isfinite(dx)):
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
    for j in range(3):
        for a in range(6):
            B[j, a] = A[a, 1 + j]
            B[3 + j, a] = A[a, 5 + j]
    _, sv, Vt = np.linalg.svd(B)
    tol = 1e-12 * max(sv[0], 1e-300)
    r = 0
    for i in range(6):
        if sv[i] > tol:
            r += 1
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
def _solve_one(A, Q, D, S, W, W4, u_out):
    """ζ* of one grasp: the best of the apex twists of either contact (their grids and
    Newton), the maxima of one contact alone (when not force-closure) and the Newton roots
    from the starts S (k, 6); its unit twist into u_out; returns ζ*."""
    best = -np.inf
    ut = np.zeros(6)
    ua = np.zeros(6)
    if D[0] == 4 or D[1] == 4:
        best = _both_apex(A, u_out)
    for j in range(2):
        z = _apex(A, j, Q, D, W, W4, True, ua, ut)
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
def _track(A, Q, D, u, W, W4, kind, u_out):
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
            z = _apex(A, j, Q, D, W, W4, False, u, ut)
        else:
            z = _polish(A, u, ut)
        if z > best:
            best = z
            bk = j
            u_out[:] = ut
    return best, bk


@njit(cache=True, nogil=True, error_model="numpy")
def _mu_scale(A, Q, D, S, W, W4, z1, u1, guess, zt):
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
            z, kind = _track(As, Q, D, u, W, W4, -1, ut)
            u[:] = ut
            if z < -zt and lo < 0.0:
                z = _solve_one(As, Q, D, S, W, W4, ut)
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
            z, k2 = _track(As, Q, D, u, W, W4, kind, ut)
            if k2 < 0:    # the kind tracked lost its root: all three
                z, k2 = _track(As, Q, D, u, W, W4, -1, ut)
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
        zh = _solve_one(As, Q, D, S, W, W4, ut)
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
def _screen_batch(A, S, An, Sn, C, Ls, W, W4, guess, zt, want, Z, QN, MU, U):
    """Per grasp k: ζ* of A[k] (into Z, its twist into U) and ζ* of the normalised An[k]
    (into QN; centroid C[k], length Ls[k]); each search's best twist, carried to the other
    grasp's coordinates, starts a local search there (:func:`_track`). Then σ* (into MU, from
    ``guess``, ζ ≥ −``zt`` counting as not force-closure) when want[2]."""
    Q = np.zeros((2, 6, 4))
    D = np.zeros(2, np.int64)
    Qn = np.zeros((2, 6, 4))
    Dn = np.zeros(2, np.int64)
    un = np.zeros(6)
    ut = np.zeros(6)
    um = np.zeros(6)
    for k in range(A.shape[0]):
        _kernels(A[k], Q, D)
        _kernels(An[k], Qn, Dn)
        Z[k] = _solve_one(A[k], Q, D, S[k], W, W4, U[k])
        QN[k] = _solve_one(An[k], Qn, Dn, Sn[k], W, W4, un)
        _to_normalized(U[k], C[k], Ls[k], um)
        z, _ = _track(An[k], Qn, Dn, um, W, W4, -1, ut)
        _to_raw(un, C[k], Ls[k], um)
        if z > QN[k]:
            QN[k] = z
            un[:] = ut
        z, _ = _track(A[k], Q, D, um, W, W4, -1, ut)
        if z > Z[k]:
            Z[k] = z
            U[k] = ut
        if want[2]:
            MU[k] = _mu_scale(An[k], Qn, Dn, Sn[k], W, W4, QN[k], un, guess[k], zt)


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


_GRID3 = sphere_grid(APEX_GRID)
_GRID4 = sphere_grid4(16 * APEX_GRID)


# ---------------------------------------------------------------------------
# public front
# ---------------------------------------------------------------------------

def screen_two(positions, normals, mu, mu_s, *, zeta0: bool = True, quality: bool = True,
               mu_min: bool = True) -> dict:
    """The screening scores of many two-contact grasps (module docstring).

    Parameters
    ----------
    positions, normals : (g, 2, 3) float
        Contact points and unit inward normals.
    mu, mu_s : float, (g,) or (g, 2) float
        Friction μ and torsional friction μ_s (a length; 0 for PCwF).
    zeta0, quality, mu_min : bool
        Which scores to compute.

    Returns
    -------
    dict of (g,) float arrays
        ``zeta0`` (ζ*; with ``twist`` (g, 6), its unit twist), ``quality_normalized`` (ζ* of
        the grasp in units of L from the contacts' centroid, :mod:`conegrasp.quality`),
        ``mu_min`` (inf when never force-closure) and ``force_closure`` (ζ* below minus the
        oracle's zero margin, :class:`~conegrasp.numerics.Tolerances`; from
        ``quality_normalized`` when ``zeta0`` is off), as asked.
    """
    P = np.asarray(positions, float)
    N = np.asarray(normals, float)
    A = scaled_columns(P, N, mu, mu_s)
    g = len(P)
    C = P.mean(axis=1)
    Ls = np.max(np.linalg.norm(P - C[:, None], axis=2), axis=1)
    Ls = np.where(Ls > 0, Ls, 1.0)
    muc = _per_contact(mu, g)
    msc = _per_contact(mu_s, g)
    Pn, msn = normalized(P, msc)
    An = scaled_columns(Pn, N, muc, msn)
    mu_ref = muc.max(axis=1)
    guess = _hint(P, N) / np.where(mu_ref > 0, mu_ref, 1.0)
    Z, QN, MU = np.full(g, np.nan), np.full(g, np.nan), np.full(g, np.nan)
    U = np.full((g, 6), np.nan)
    want = np.array([zeta0, quality or mu_min, mu_min])
    if g:
        _screen_batch(np.ascontiguousarray(A), np.ascontiguousarray(starts_two(P)),
                      np.ascontiguousarray(An), np.ascontiguousarray(starts_two(Pn)),
                      np.ascontiguousarray(C), Ls, _GRID3, _GRID4, guess, 2.0 * DEFAULT.zero_margin, want, Z, QN, MU, U)
    out = {}
    if zeta0:
        out["zeta0"], out["twist"] = Z, U
    if quality:
        out["quality_normalized"] = QN
    if mu_min:
        no_torsion = ~np.any(msc > 0, axis=1)      # two point contacts: never force-closure
        out["mu_min"] = np.where(no_torsion | (mu_ref <= 0), np.inf, MU * mu_ref)
    # the oracle's zero margin: ζ ≥ −zero_margin × scale is a consistent motion
    size = 1.0 + np.max(np.linalg.norm(P - P.mean(axis=1, keepdims=True), axis=2), axis=1)
    out["force_closure"] = (Z < -DEFAULT.zero_margin * size if zeta0
                            else QN < -2.0 * DEFAULT.zero_margin)
    return out


def zeta_two(positions, normals, mu, mu_s) -> tuple[np.ndarray, np.ndarray]:
    """ζ* of many two-contact grasps and its unit twists: ((g,), (g, 6)) (:func:`screen_two`)."""
    r = screen_two(positions, normals, mu, mu_s, quality=False, mu_min=False)
    return r["zeta0"], r["twist"]


def mu_min_two(positions, normals, mu, mu_s) -> np.ndarray:
    """μ_min of many two-contact grasps (:func:`screen_two`): the smallest μ of the contact
    with the largest μ0, all μ and μ_s scaled together, at which the grasp is force-closure
    (as :func:`conegrasp.batch.minimum_friction`); inf when never."""
    return screen_two(positions, normals, mu, mu_s, zeta0=False, quality=False)["mu_min"]


def _hint(P, N) -> np.ndarray:
    """max_i tan θ_i, θ_i between n_i and the line to the other contact (inf if a normal
    points away): :func:`conegrasp.batch.two_contact_mu_hint`, batched."""
    d = P[:, 1] - P[:, 0]
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    c = np.stack([np.einsum("ij,ij->i", N[:, 0], d), -np.einsum("ij,ij->i", N[:, 1], d)], 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(c > 0, np.sqrt(np.maximum(0.0, 1 - c * c)) / np.where(c > 0, c, 1.0), np.inf)
    return t.max(axis=1)


def normalized(positions, mu_s) -> tuple[np.ndarray, np.ndarray]:
    """Positions and μ_s in units of L from the contacts' centroid
    (:func:`conegrasp.quality.normalized_grasp`, batched): ((g, 2, 3), (g, 2))."""
    P = np.asarray(positions, float)
    c = P.mean(axis=1, keepdims=True)
    L = np.max(np.linalg.norm(P - c, axis=2), axis=1)
    L = np.where(L > 0, L, 1.0)
    return (P - c) / L[:, None, None], _per_contact(mu_s, len(P)) / L[:, None]
