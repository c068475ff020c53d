"""The compiled kernels of the pieces' plane geometry (:mod:`conegrasp.proof.pieces`).

A mesh face's piece is its triangle clipped by the polygon circumscribed about the region's
disc (:func:`~conegrasp.proof.pieces.clip_convex`, Sutherland–Hodgman over the polygon's
sixty-four edges) and centred by Bădoiu–Clarkson iterations
(:func:`~conegrasp.proof.pieces.enclosing_center`): a few thousand small numpy calls per
face on the interpreter, the most of a proof attempt that Nguyen's condition settles. These
are the same two loops, step for step, as :mod:`conegrasp.cones.kernels` kernels (compiled
when numba is on; :mod:`.pieces` runs its numpy loops, the reference, when not). They live
in one module and call no kernel of another (numba's cache tracks one source file).
"""

from __future__ import annotations

import math

import numpy as np

from ..cones.kernels import kernel


@kernel
def clip_convex_k(poly, window):
    """``poly`` (k, 2) ∩ the counter-clockwise convex polygon ``window`` (m, 2), clipped by
    each of the window's edges in turn (the loop of :func:`~conegrasp.proof.pieces.clip`)."""
    n = poly.shape[0]
    m = window.shape[0]
    cap = n + m + 2
    A = np.empty((cap, 2))
    B = np.empty((cap, 2))
    d = np.empty(cap)
    for i in range(n):
        A[i, 0] = poly[i, 0]
        A[i, 1] = poly[i, 1]
    k = n
    for w in range(m):
        if k == 0:
            break
        p0, p1 = window[w, 0], window[w, 1]
        q0, q1 = window[(w + 1) % m, 0], window[(w + 1) % m, 1]
        a0 = q1 - p1                      # outward normal of a ccw edge
        a1 = -(q0 - p0)
        b = a0 * p0 + a1 * p1
        for i in range(k):
            d[i] = (A[i, 0] * a0 + A[i, 1] * a1) - b
        kk = 0
        for i in range(k):
            j = (i + 1) % k
            dp, dq = d[i], d[j]
            if dp <= 0:
                B[kk, 0] = A[i, 0]
                B[kk, 1] = A[i, 1]
                kk += 1
            if (dp < 0 < dq) or (dq < 0 < dp):
                t = dp / (dp - dq)
                B[kk, 0] = A[i, 0] + t * (A[j, 0] - A[i, 0])
                B[kk, 1] = A[i, 1] + t * (A[j, 1] - A[i, 1])
                kk += 1
        A, B = B, A
        k = kk
    return A[:k].copy()


@kernel
def enclosing_center_k(P, c0, iters):
    """Bădoiu–Clarkson iterations from ``c0`` about the points P (k, dim): each step moves
    the centre 1/(k+1) of the way to the farthest point (the first of equals)."""
    k, dim = P.shape
    c = c0.copy()
    for it in range(1, iters + 1):
        best = -1.0
        far = 0
        for i in range(k):
            s = 0.0
            for a in range(dim):
                x = P[i, a] - c[a]
                s += x * x
            r = math.sqrt(s)
            if r > best:
                best = r
                far = i
        for a in range(dim):
            c[a] = c[a] + (P[far, a] - c[a]) / (it + 1)
    return c
