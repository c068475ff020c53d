"""The mesh region's face loop, as kernels (:mod:`conegrasp.cones.kernels`): the best
flat-face placement of :meth:`conegrasp.surfaces.mesh.region.MeshRegion._best_flat`, the
chart's closest point and barycentric coordinates.

One source for both forms: compiled by numba when it is installed and on (cached on disk,
so a new process such as a Dask worker loads the machine code; :func:`warm` loads it ahead
of the first timed call), else run on the interpreter with nested lists of floats. Where a
face's closed form declines (its KKT check fails), :func:`best_flat` says so and the region
retries the whole placement with its numpy/SOCP reference
(:meth:`~conegrasp.surfaces.mesh.region.MeshRegion._best_by_bounds`).
"""

from __future__ import annotations

import math

import numpy as np

from ..cones.kernels import kernel
from .facemax import piece_max


@kernel
def into_face(x, y, ix, iy, a, lin, slack):
    """The point nearest (x, y) on the segment towards the inner point (ix, iy) where every
    half-plane of ``lin`` holds with ``slack`` and the disc of radius ``a`` holds
    (:meth:`conegrasp.surfaces.mesh.region.MeshRegion._into_face`)."""
    dx, dy = ix - x, iy - y
    t = 0.0
    for k in range(len(lin)):
        r0, r1, bb = lin[k][0], lin[k][1], lin[k][2]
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


@kernel
def _point_margin(law, u, rx, ry, rz, nx, ny, nz):
    """ζ_i of a contact with ``law`` = (type code, μ, μ_s) at the point (rx, ry, rz) with
    inward normal (nx, ny, nz)."""
    code, mu, mu_s = law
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


@kernel
def best_flat(code, u, mu, mu_s, best_z, nudge, faces):
    """The face loop of MeshRegion._best_flat.

    ``faces`` is the tuple of per-local-face data (arrays for the compiled form, nested
    lists for the Python form; :meth:`MeshRegion._flat_arrays`): ``rows`` (F, 3, 6) = the
    vectors [n; c×n], [o; c×o], [t; c×t]; ``frame`` (F, 3, 3) = n, o, t; ``a_f`` (F,) disc
    radii; ``lin`` (F, 3, 3) edge half-planes; ``pc`` (F, 2) centroids and ``rel`` (F, 3, 2)
    corners relative to them; ``inner`` (F, 2) the inner points; ``disc_center`` (F, 3),
    ``frames`` (F, 3, 2); ``centre`` (6,) the region's centre and its normal. A NaN
    ``best_z`` stands for the margin at the centre (computed here).

    Per face, the coefficients of ζ_i(p) = a + g·p − √(‖Wp + c‖² + σ²) (W = λ times a
    quarter turn) and the smaller of two supergradient bounds (at the disc centre over the
    disc, at the centroid over the triangle) order the faces; :func:`_best_face` then
    solves them best bound first.

    Returns (status, j, z, rx, ry, rz, closed, z_centre): status 1 when a face's closed
    form declined (the caller then retries the whole placement with its numpy/SOCP
    reference); j = −1 when no face beats
    ``best_z``; (rx, ry, rz) the placement on face j and z its margin; closed the
    number of faces answered in closed form; z_centre the margin at the centre (NaN
    unless asked for).
    """
    rows, frame, a_f, _, pc, rel, _, _, _, centre = faces
    e0, e1, e2, f0, f1, f2 = u[0], u[1], u[2], u[3], u[4], u[5]
    z_centre = math.nan
    if math.isnan(best_z):
        z_centre = _point_margin((code, mu, mu_s), u, centre[0], centre[1], centre[2],
                                 centre[3], centre[4], centre[5])
        best_z = z_centre
    F = len(a_f)
    bnd = np.empty(F)
    coef = np.empty((F, 7))
    nvalid = 0
    valid = np.empty(F, np.int64)
    for j in range(F):
        af = a_f[j]
        if af <= 0:
            continue
        rn = rows[j][0]
        ro = rows[j][1]
        rt = rows[j][2]
        n = frame[j][0]
        o = frame[j][1]
        t = frame[j][2]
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
        px, py = pc[j][0], pc[j][1]
        w0, w1 = c0 - lam * py, c1 + lam * px
        h = math.sqrt(w0 * w0 + w1 * w1 + sig * sig)
        if h > 0:
            G0, G1 = g0 - lam * w1 / h, g1 + lam * w0 / h
        else:
            G0, G1 = g0, g1
        m = G0 * rel[j][0][0] + G1 * rel[j][0][1]
        m = max(m, G0 * rel[j][1][0] + G1 * rel[j][1][1])
        m = max(m, G0 * rel[j][2][0] + G1 * rel[j][2][1])
        tri = a + g0 * px + g1 * py - h + m
        bnd[nvalid] = -min(b1, tri)
        coef[j, 0], coef[j, 1], coef[j, 2], coef[j, 3] = a, g0, g1, lam
        coef[j, 4], coef[j, 5], coef[j, 6] = c0, c1, sig
        valid[nvalid] = j
        nvalid += 1
    order = np.argsort(bnd[:nvalid], kind="mergesort")
    status, bj, bz, brx, bry, brz, closed = _best_face((code, mu, mu_s), u, nudge, best_z, coef,
                                                       (bnd, order, valid), faces)
    return status, bj, bz, brx, bry, brz, closed, z_centre


@kernel
def _best_face(law, u, nudge, best_z, coef, ranked, faces):
    """The faces of :func:`best_flat` solved in closed form best bound first (``ranked`` =
    (negated bounds, their order, the faces they belong to)), until no bound beats the
    best margin: (status, j, z, rx, ry, rz, closed) as there."""
    code, mu, mu_s = law
    bnd, order, valid = ranked
    _, frame, a_f, lin, _, _, inner, disc_center, frames, _ = faces
    bj = -1
    bz = best_z
    brx = bry = brz = 0.0
    closed = 0
    for q in range(len(order)):
        j = valid[order[q]]
        if -bnd[order[q]] <= bz:
            break
        a, g0, g1, lam = coef[j, 0], coef[j, 1], coef[j, 2], coef[j, 3]
        c0, c1, sig = coef[j, 4], coef[j, 5], coef[j, 6]
        af = a_f[j]
        ok, x, y, _ = piece_max(code, (a, g0, g1, 0.0, -lam, lam, 0.0, c0, c1, sig), af, lin[j])
        if not ok:
            return 1, -1, bz, 0.0, 0.0, 0.0, closed
        closed += 1
        nr = math.hypot(x, y)
        if nr > af:
            s = af / nr
            x, y = x * s, y * s
        x, y = into_face(x, y, inner[j][0], inner[j][1], af, lin[j], nudge)
        rx = disc_center[j][0] + (frames[j][0][0] * x + frames[j][0][1] * y)
        ry = disc_center[j][1] + (frames[j][1][0] * x + frames[j][1][1] * y)
        rz = disc_center[j][2] + (frames[j][2][0] * x + frames[j][2][1] * y)
        z = _point_margin(law, u, rx, ry, rz, frame[j][0][0], frame[j][0][1], frame[j][0][2])
        if z > bz:
            bj, bz, brx, bry, brz = j, z, rx, ry, rz
    return 0, bj, bz, brx, bry, brz, closed


def warm() -> None:
    """Load (or, the first time on a machine, compile) the face kernels now, on one small
    face, instead of inside the first timed call (a Dask worker's start-up)."""
    lin = np.array([[0.0, -1.0, 0.5], [1.0, 1.0, 0.5], [-1.0, 1.0, 0.5]])
    piece_max(3, (1.0, 0.1, 0.2, 0.0, -0.1, 0.1, 0.0, 0.1, 0.1, 0.1), 1.0, lin)
    F = 1
    rows = np.zeros((F, 3, 6)); rows[0, 0, 2] = 1.0
    frame = np.zeros((F, 3, 3)); frame[0, 0, 2] = 1.0; frame[0, 1, 0] = 1.0; frame[0, 2, 1] = 1.0
    frames = np.zeros((F, 3, 2)); frames[0, 0, 0] = 1.0; frames[0, 1, 1] = 1.0
    rel = np.array([[[0.0, -0.5], [0.5, 0.5], [-0.5, 0.5]]])
    u = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    best_flat(3, u, 0.5, 0.004, math.nan, 1e-12,
              (rows, frame, np.array([1.0]), lin[None], np.zeros((F, 2)), rel, np.zeros((F, 2)),
               np.zeros((F, 3)), frames, np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])))


@kernel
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


@kernel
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
