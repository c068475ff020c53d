"""Compiled (numba) form of the flat-face placement: :func:`conegrasp.surfaces.facemax.face_max`
and the face loop of :meth:`conegrasp.surfaces.mesh.region.MeshRegion._best_flat`.

The same formulas in the same order as the Python-float code they mirror, so the
two agree to round-off (a test compares them on random faces, twists and
regions). The Python code stays the reference and the fallback: where the closed
form declines (its KKT check fails) the kernel says so, and the caller runs the
Python path with its SOCP. Set the environment variable ``CONEGRASP_JIT=0`` to
use the Python path everywhere (benchmarks compare the two side by side).

Compiled on first use and cached on disk (numba's ``cache=True``), so a new
process, such as a Dask worker, loads the machine code instead of compiling it;
where no cache directory is writable the kernels are compiled per process, and a
damaged cache is rebuilt (:func:`conegrasp.numerics.kernel_compiler`).
"""

from __future__ import annotations

import math

import numpy as np

from ..numerics import jit_enabled as enabled  # noqa: F401  (the switch, re-exported)
from ..numerics import kernel_compiler
from .facemax import ACTIVE_REL, CIRCLE_SAMPLES, KKT_REL

# numba's njit with the package's cache fallbacks; ImportError (the importer then runs
# the Python reference) when CONEGRASP_JIT=0, without importing numba, or without numba
njit = kernel_compiler()

_TWO_PI = 2.0 * math.pi


@njit(cache=True, nogil=True, error_model="numpy")
def _value(x, y, a, g0, g1, W00, W01, W10, W11, c0, c1, sg):
    w0 = W00 * x + W01 * y + c0
    w1 = W10 * x + W11 * y + c1
    return a + g0 * x + g1 * y - math.sqrt(w0 * w0 + w1 * w1 + sg * sg)


@njit(cache=True, nogil=True, error_model="numpy")
def _grad(x, y, g0, g1, W00, W01, W10, W11, c0, c1, sg):
    """(ok, ∂f/∂x, ∂f/∂y); ok False at the kink h = 0 of a non-constant W."""
    w0 = W00 * x + W01 * y + c0
    w1 = W10 * x + W11 * y + c1
    h = math.sqrt(w0 * w0 + w1 * w1 + sg * sg)
    if h == 0.0:
        if W00 != 0.0 or W01 != 0.0 or W10 != 0.0 or W11 != 0.0:
            return False, 0.0, 0.0
        return True, g0, g1
    return True, g0 - (W00 * w0 + W10 * w1) / h, g1 - (W01 * w0 + W11 * w1) / h


@njit(cache=True, nogil=True, error_model="numpy")
def _in_half_planes(x, y, lin, slack):
    for k in range(lin.shape[0]):
        if not lin[k, 0] * x + lin[k, 1] * y <= lin[k, 2] + slack:
            return False
    return True


@njit(cache=True, nogil=True, error_model="numpy")
def _kkt_ok(x, y, rho, lin, use_lin, slack, a, g0, g1, W00, W01, W10, W11, c0, c1, sg):
    ok, G0, G1 = _grad(x, y, g0, g1, W00, W01, W10, W11, c0, c1, sg)
    if not ok:
        return False
    nl = lin.shape[0] if use_lin else 0
    rows = np.empty((nl + 1, 2))
    nr = 0
    for k in range(nl):
        a0, a1, b = lin[k, 0], lin[k, 1], lin[k, 2]
        if a0 * x + a1 * y >= b - slack * math.hypot(a0, a1):
            rows[nr, 0] = a0
            rows[nr, 1] = a1
            nr += 1
    if math.hypot(x, y) >= rho - slack:
        rows[nr, 0] = x
        rows[nr, 1] = y
        nr += 1
    ng = math.hypot(G0, G1)
    size = abs(_value(x, y, a, g0, g1, W00, W01, W10, W11, c0, c1, sg)) + ng * rho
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


@njit(cache=True, nogil=True, error_model="numpy")
def _segment_max(a, g0, g1, W00, W01, W10, W11, c0, c1, sg, x0, y0, d0, d1, lo, hi):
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
    vh = _value(x0 + hi * d0, y0 + hi * d1, a, g0, g1, W00, W01, W10, W11, c0, c1, sg)
    vl = _value(x0 + lo * d0, y0 + lo * d1, a, g0, g1, W00, W01, W10, W11, c0, c1, sg)
    return hi if vh >= vl else lo


@njit(cache=True, nogil=True, error_model="numpy")
def _dtheta(t, rho, g0, g1, W00, W01, W10, W11, c0, c1, sg):
    x, y = rho * math.cos(t), rho * math.sin(t)
    ok, G0, G1 = _grad(x, y, g0, g1, W00, W01, W10, W11, c0, c1, sg)
    return ok, (-y * G0 + x * G1)


@njit(cache=True, nogil=True, error_model="numpy")
def _circle_max(rho, a, g0, g1, W00, W01, W10, W11, c0, c1, sg):
    """(ok, x, y): the maximiser of f on the circle ‖p‖ = ρ (facemax._circle_max)."""
    n = CIRCLE_SAMPLES
    step = _TWO_PI / n
    k = 0
    vk = -math.inf
    for i in range(n):
        v = _value(rho * math.cos(i * step), rho * math.sin(i * step), a, g0, g1,
                   W00, W01, W10, W11, c0, c1, sg)
        if v > vk or i == 0:
            k, vk = i, v
    lo, hi = (k - 1) * step, (k + 1) * step
    ok1, f_lo = _dtheta(lo, rho, g0, g1, W00, W01, W10, W11, c0, c1, sg)
    ok2, f_hi = _dtheta(hi, rho, g0, g1, W00, W01, W10, W11, c0, c1, sg)
    if not ok1 or not ok2 or f_lo < 0.0 or f_hi > 0.0:
        return False, 0.0, 0.0
    t = k * step
    ok, Gk0, Gk1 = _grad(rho * math.cos(t), rho * math.sin(t), g0, g1,
                         W00, W01, W10, W11, c0, c1, sg)
    if not ok:
        return False, 0.0, 0.0
    small = 1e-15 * rho * math.hypot(Gk0, Gk1)
    side = 0
    for _ in range(100):
        ok, ft = _dtheta(t, rho, g0, g1, W00, W01, W10, W11, c0, c1, sg)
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


@njit(cache=True, nogil=True, error_model="numpy")
def face_max(code, a, g0, g1, W00, W01, W10, W11, c0, c1, sigma, rho, lin):
    """(ok, x, y, value): :func:`conegrasp.surfaces.facemax.face_max` (ok False where it
    returns None). ``lin`` is an (L, 3) array of half-planes a0 x + a1 y ≤ b (L may be 0)."""
    if code == 2 or not rho > 0:
        return False, 0.0, 0.0, 0.0
    if code == 0:
        W00 = W01 = W10 = W11 = 0.0
        c0 = c1 = sigma = 0.0
    elif code == 1:
        sigma = 0.0
    sg = abs(sigma)
    r2 = rho * rho
    use_lin = lin.shape[0] > 0
    slack = ACTIVE_REL * rho
    inside_disc = False
    det = W00 * W11 - W01 * W10
    wn = max(max(abs(W00), abs(W01)), max(abs(W10), abs(W11)))
    if code == 0 or wn == 0.0:
        if g0 == 0.0 and g1 == 0.0:
            if _in_half_planes(0.0, 0.0, lin, 0.0):
                return True, 0.0, 0.0, _value(0.0, 0.0, a, g0, g1, W00, W01, W10, W11,
                                              c0, c1, sg)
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
                        sg == 0.0 or _kkt_ok(x, y, rho, lin, False, slack, a, g0, g1,
                                             W00, W01, W10, W11, c0, c1, sg)):
                    return True, x, y, _value(x, y, a, g0, g1, W00, W01, W10, W11, c0, c1, sg)
    if use_lin:
        found = False
        bx, by = 0.0, 0.0
        top = -math.inf
        L = lin.shape[0]
        for k in range(L):
            a0, a1, b = lin[k, 0], lin[k, 1], lin[k, 2]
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
                e0, e1, bb = lin[m, 0], lin[m, 1], lin[m, 2]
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
            s = _segment_max(a, g0, g1, W00, W01, W10, W11, c0, c1, sg, x0, y0, d0, d1, lo, hi)
            x, y = x0 + s * d0, y0 + s * d1
            z = _value(x, y, a, g0, g1, W00, W01, W10, W11, c0, c1, sg)
            if z > top:
                top, bx, by = z, x, y
                found = True
        if found and _kkt_ok(bx, by, rho, lin, True, slack, a, g0, g1,
                             W00, W01, W10, W11, c0, c1, sg):
            return True, bx, by, top
    if inside_disc:
        return False, 0.0, 0.0, 0.0
    ok, x, y = _circle_max(rho, a, g0, g1, W00, W01, W10, W11, c0, c1, sg)
    if not ok:
        return False, 0.0, 0.0, 0.0
    if not _in_half_planes(x, y, lin, slack) or not _kkt_ok(x, y, rho, lin, True, slack, a, g0,
                                                            g1, W00, W01, W10, W11, c0, c1, sg):
        return False, 0.0, 0.0, 0.0
    return True, x, y, _value(x, y, a, g0, g1, W00, W01, W10, W11, c0, c1, sg)


@njit(cache=True, nogil=True, error_model="numpy")
def _into_face(x, y, ix, iy, a, lin, slack):
    """MeshRegion._into_face: towards the inner point until triangle ∩ disc holds."""
    dx, dy = ix - x, iy - y
    t = 0.0
    for k in range(lin.shape[0]):
        r0, r1, bb = lin[k, 0], lin[k, 1], lin[k, 2]
        gp = r0 * x + r1 * y - bb + slack
        if gp > 0:
            rate = r0 * dx + r1 * dy
            t = max(t, gp / -rate if rate < 0 else 1.0)
    A2 = dx * dx + dy * dy
    if x * x + y * y > a * a and A2 > 0:
        B = x * dx + y * dy
        C = x * x + y * y - a * a
        disc = B * B - A2 * C
        t_in = (-B - math.sqrt(disc)) / A2 if disc >= 0 else 1.0
        t = max(t, t_in)
    t = min(t, 1.0)
    x, y = x + t * dx, y + t * dy
    nr = math.hypot(x, y)
    if nr > a:
        x, y = x * (a / nr), y * (a / nr)
    return x, y


@njit(cache=True, nogil=True, error_model="numpy")
def _point_margin(code, mu, mu_s, u, rx, ry, rz, nx, ny, nz):
    e0, e1, e2, f0, f1, f2 = u[0], u[1], u[2], u[3], u[4], u[5]
    dx, dy, dz = e0 + (f1 * rz - f2 * ry), e1 + (f2 * rx - f0 * rz), e2 + (f0 * ry - f1 * rx)
    d_n = dx * nx + dy * ny + dz * nz
    tx, ty, tz = dx - d_n * nx, dy - d_n * ny, dz - d_n * nz
    d_t = math.sqrt(tx * tx + ty * ty + tz * tz)
    d_s = nx * f0 + ny * f1 + nz * f2
    fric = mu * d_t
    tors = mu_s * d_s
    if code == 0:
        return d_n
    if code == 1:
        return d_n - fric
    if code == 2:
        return d_n - max(fric, abs(tors))
    return d_n - math.hypot(fric, tors)


@njit(cache=True, nogil=True, error_model="numpy")
def best_flat(code, u, mu, mu_s, best_z, nudge, rows, frame, a_f, lin, pc, rel, inner,
              disc_center, frames, centre):
    """The face loop of MeshRegion._best_flat, compiled.

    Arrays per local face j: ``rows`` (F, 3, 6) = the vectors [n; c×n], [o; c×o],
    [t; c×t]; ``frame`` (F, 3, 3) = n, o, t; ``a_f`` (F,) disc radii; ``lin`` (F, 3, 3)
    edge half-planes; ``pc`` (F, 2) centroids and ``rel`` (F, 3, 2) corners relative to
    them; ``inner`` (F, 2) the inner points; ``disc_center`` (F, 3), ``frames`` (F, 3, 2);
    ``centre`` (6,) the region's centre and its normal. A NaN ``best_z`` stands for the
    margin at the centre (computed here).

    Returns (status, j, z, rx, ry, rz, closed, z_centre): status 1 when a face's closed
    form declined (the caller then runs the Python path); j = −1 when no face beats
    ``best_z``; (rx, ry, rz) the placement on face j and z its margin; closed the
    number of faces answered in closed form; z_centre the margin at the centre (NaN
    unless asked for).
    """
    e0, e1, e2, f0, f1, f2 = u[0], u[1], u[2], u[3], u[4], u[5]
    z_centre = math.nan
    if math.isnan(best_z):
        z_centre = _point_margin(code, mu, mu_s, u, centre[0], centre[1], centre[2],
                                 centre[3], centre[4], centre[5])
        best_z = z_centre
    F = a_f.shape[0]
    bnd = np.empty(F)
    coef = np.empty((F, 7))
    nvalid = 0
    valid = np.empty(F, np.int64)
    for j in range(F):
        af = a_f[j]
        if af <= 0:
            continue
        rn = rows[j, 0]
        ro = rows[j, 1]
        rt = rows[j, 2]
        n = frame[j, 0]
        o = frame[j, 1]
        t = frame[j, 2]
        a = e0 * rn[0] + e1 * rn[1] + e2 * rn[2] + f0 * rn[3] + f1 * rn[4] + f2 * rn[5]
        g0 = -(f0 * t[0] + f1 * t[1] + f2 * t[2])
        g1 = f0 * o[0] + f1 * o[1] + f2 * o[2]
        if code == 0:
            lam = c0 = c1 = sig = 0.0
        else:
            fn = f0 * n[0] + f1 * n[1] + f2 * n[2]
            lam = mu * fn
            c0 = mu * (e0 * ro[0] + e1 * ro[1] + e2 * ro[2] + f0 * ro[3] + f1 * ro[4] + f2 * ro[5])
            c1 = mu * (e0 * rt[0] + e1 * rt[1] + e2 * rt[2] + f0 * rt[3] + f1 * rt[4] + f2 * rt[5])
            sig = mu_s * fn if code == 3 else 0.0
        h = math.sqrt(c0 * c0 + c1 * c1 + sig * sig)
        if h > 0:
            G0, G1 = g0 - lam * c1 / h, g1 + lam * c0 / h
        else:
            G0, G1 = g0, g1
        b1 = a - h + math.sqrt(G0 * G0 + G1 * G1) * af
        px, py = pc[j, 0], pc[j, 1]
        w0, w1 = c0 - lam * py, c1 + lam * px
        h = math.sqrt(w0 * w0 + w1 * w1 + sig * sig)
        if h > 0:
            G0, G1 = g0 - lam * w1 / h, g1 + lam * w0 / h
        else:
            G0, G1 = g0, g1
        m = G0 * rel[j, 0, 0] + G1 * rel[j, 0, 1]
        m = max(m, G0 * rel[j, 1, 0] + G1 * rel[j, 1, 1])
        m = max(m, G0 * rel[j, 2, 0] + G1 * rel[j, 2, 1])
        tri = a + g0 * px + g1 * py - h + m
        bnd[nvalid] = -min(b1, tri)
        coef[j, 0], coef[j, 1], coef[j, 2], coef[j, 3] = a, g0, g1, lam
        coef[j, 4], coef[j, 5], coef[j, 6] = c0, c1, sig
        valid[nvalid] = j
        nvalid += 1
    order = np.argsort(bnd[:nvalid], kind="mergesort")
    bj = -1
    bz = best_z
    brx = bry = brz = 0.0
    closed = 0
    for q in range(nvalid):
        j = valid[order[q]]
        if -bnd[order[q]] <= bz:
            break
        a, g0, g1, lam = coef[j, 0], coef[j, 1], coef[j, 2], coef[j, 3]
        c0, c1, sig = coef[j, 4], coef[j, 5], coef[j, 6]
        af = a_f[j]
        ok, x, y, _ = face_max(code, a, g0, g1, 0.0, -lam, lam, 0.0, c0, c1, sig, af, lin[j])
        if not ok:
            return 1, -1, bz, 0.0, 0.0, 0.0, closed, z_centre
        closed += 1
        nr = math.hypot(x, y)
        if nr > af:
            s = af / nr
            x, y = x * s, y * s
        x, y = _into_face(x, y, inner[j, 0], inner[j, 1], af, lin[j], nudge)
        rx = disc_center[j, 0] + (frames[j, 0, 0] * x + frames[j, 0, 1] * y)
        ry = disc_center[j, 1] + (frames[j, 1, 0] * x + frames[j, 1, 1] * y)
        rz = disc_center[j, 2] + (frames[j, 2, 0] * x + frames[j, 2, 1] * y)
        z = _point_margin(code, mu, mu_s, u, rx, ry, rz, frame[j, 0, 0], frame[j, 0, 1],
                          frame[j, 0, 2])
        if z > bz:
            bj, bz, brx, bry, brz = j, z, rx, ry, rz
    return 0, bj, bz, brx, bry, brz, closed, z_centre


def warm() -> None:
    """Load (or, the first time on a machine, compile) the face kernels now, on one small
    face, instead of inside the first timed call (a Dask worker's start-up)."""
    lin = np.array([[0.0, -1.0, 0.5], [1.0, 1.0, 0.5], [-1.0, 1.0, 0.5]])
    face_max(3, 1.0, 0.1, 0.2, 0.0, -0.1, 0.1, 0.0, 0.1, 0.1, 0.1, 1.0, lin)
    F = 1
    rows = np.zeros((F, 3, 6)); rows[0, 0, 2] = 1.0
    frame = np.zeros((F, 3, 3)); frame[0, 0, 2] = 1.0; frame[0, 1, 0] = 1.0; frame[0, 2, 1] = 1.0
    frames = np.zeros((F, 3, 2)); frames[0, 0, 0] = 1.0; frames[0, 1, 1] = 1.0
    rel = np.array([[[0.0, -0.5], [0.5, 0.5], [-0.5, 0.5]]])
    u = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    best_flat(3, u, 0.5, 0.004, math.nan, 1e-12, rows, frame, np.array([1.0]), lin[None],
              np.zeros((F, 2)), rel, np.zeros((F, 2)), np.zeros((F, 3)), frames,
              np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0]))


@njit(cache=True, nogil=True, error_model="numpy")
def closest(q, disc_center, normals, frames, A, b, tri2d):
    """MeshRegion._closest compiled: (local face j, the closest point of the region's
    triangles to q). The same two paths: the projection into a triangle when it is no
    farther than a lower bound of every other triangle's distance, else every triangle's
    nearest point in its plane (ties to the lowest index)."""
    k = disc_center.shape[0]
    h = np.empty(k)
    p2 = np.empty((k, 2))
    out = np.empty(k)
    for j in range(k):
        rx, ry, rz = q[0] - disc_center[j, 0], q[1] - disc_center[j, 1], q[2] - disc_center[j, 2]
        h[j] = rx * normals[j, 0] + ry * normals[j, 1] + rz * normals[j, 2]
        x = rx * frames[j, 0, 0] + ry * frames[j, 1, 0] + rz * frames[j, 2, 0]
        y = rx * frames[j, 0, 1] + ry * frames[j, 1, 1] + rz * frames[j, 2, 1]
        p2[j, 0], p2[j, 1] = x, y
        o = -math.inf
        for e in range(3):
            o = max(o, A[j, e, 0] * x + A[j, e, 1] * y - b[j, e])
        out[j] = o
    # the fast path
    jin = -1
    for j in range(k):
        if out[j] <= 1e-12 and (jin < 0 or abs(h[j]) < abs(h[jin])):
            jin = j
    if jin >= 0:
        lbmin = math.inf
        for j in range(k):
            if not out[j] <= 1e-12:
                oo = max(out[j], 0.0)
                lbmin = min(lbmin, math.sqrt(h[j] * h[j] + oo * oo))
        if abs(h[jin]) <= lbmin:
            r = np.empty(3)
            for a in range(3):
                r[a] = q[a] - h[jin] * normals[jin, a]
            return jin, r
    # every triangle's nearest point in its plane
    best = math.inf
    bj = 0
    bx = by = 0.0
    for j in range(k):
        x, y = p2[j, 0], p2[j, 1]
        if out[j] <= 1e-12:
            nx, ny, d2 = x, y, 0.0
        else:
            d2 = math.inf
            nx = ny = 0.0
            for e in range(3):
                ax, ay = tri2d[j, e, 0], tri2d[j, e, 1]
                ex, ey = tri2d[j, (e + 1) % 3, 0] - ax, tri2d[j, (e + 1) % 3, 1] - ay
                L2 = ex * ex + ey * ey
                t = ((x - ax) * ex + (y - ay) * ey) / (L2 if L2 > 0 else 1.0)
                t = min(max(t, 0.0), 1.0)
                cx, cy = ax + t * ex, ay + t * ey
                dd = (x - cx) * (x - cx) + (y - cy) * (y - cy)
                if dd < d2:
                    d2, nx, ny = dd, cx, cy
        dist2 = h[j] * h[j] + d2
        if dist2 < best:
            best, bj, bx, by = dist2, j, nx, ny
    r = np.empty(3)
    for a in range(3):
        r[a] = disc_center[bj, a] + (frames[bj, a, 0] * bx + frames[bj, a, 1] * by)
    return bj, r


@njit(cache=True, nogil=True, error_model="numpy")
def barycentric(tri, r):
    """trimesh.triangles.points_to_barycentric (Cramer's rule) of one point r in triangle
    tri (3, 3)."""
    e0 = tri[1] - tri[0]
    e1 = tri[2] - tri[0]
    w = r - tri[0]
    d00 = e0[0] * e0[0] + e0[1] * e0[1] + e0[2] * e0[2]
    d01 = e0[0] * e1[0] + e0[1] * e1[1] + e0[2] * e1[2]
    d02 = e0[0] * w[0] + e0[1] * w[1] + e0[2] * w[2]
    d11 = e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]
    d12 = e1[0] * w[0] + e1[1] * w[1] + e1[2] * w[2]
    inv = 1.0 / (d00 * d11 - d01 * d01)
    out = np.empty(3)
    out[2] = (d00 * d12 - d01 * d02) * inv
    out[1] = (d11 * d02 - d01 * d12) * inv
    out[0] = 1 - out[1] - out[2]
    return out
