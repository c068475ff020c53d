"""The ζ* ascent's kernels: ζ of a twist and the ascent loop, with the block-ascent round of
Algorithm 1 (the twist step, a barrier method for one small SOCP, is :mod:`.barrier`).

These are kernels of :mod:`conegrasp.cones.kernels`: compiled by numba when it is installed
and on. Their reference is the conic solver: :func:`ascend` is the one ascent loop, and the
reference ascent (:func:`reference_ascend`) runs that same loop with Clarabel's step
(:meth:`conegrasp.oracle.build.Programs.twist_step`) and numpy's ζ
(:meth:`conegrasp.cones.conic.Layout.margins_scaled`) in place of the compiled ones. A
compiled ascent whose step fails is retried whole by the reference, never handed over in
the middle.
"""

from __future__ import annotations

import math

import numpy as np

from ..cones.conic import small_matrix
from ..cones.kernels import compiled, kernel, pure, with_globals
from .barrier import ball_max, twist_step

__all__ = ["zeta", "block_min", "ascend", "round_twist", "reference_ascend", "warm",
           "twist_step", "ball_max"]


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
def _round_twist(placement, friction, blocks, u0, limits):
    """The twist half of a block-ascent round at a placement (P, N), compiled
    (:func:`round_twist`, which says what the tuples hold), with its Ĝ and the grasp's size.

    Where ζ(u0) ≥ 0 (not force-closure), the answer is the maximiser of ζ over the unit
    ball (:func:`ball_max`) if it is no worse than u0, as best_twist takes the oracle's.

    Returns (status, u, z, it, Gh, scale): status 0, u is where the ascent ended; 2,
    ζ(u0) ≥ 0 and :func:`ball_max` failed (the caller asks the oracle, as best_twist
    does); 1, the step of iteration ``it`` failed (the caller goes on from u with the
    conic solver)."""
    P, N = placement
    codes, mu, mu_s = friction
    start, size = blocks
    max_iter, radius = limits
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
    status, u, z, it, _ = ascend(Gh, blocks, u0, (max_iter, step_tol, radius),
                                 (np.empty((0, 6)), 0, 0.0, False))
    return status, u, z, it, Gh, scale


@kernel
def ascend(Gh, blocks, u0, limits, memory):
    """The ascent of ζ on the unit sphere by twist steps from u0 (the one loop of
    :func:`conegrasp.oracle.ascend_twist`, compiled and by the reference), for the cone
    blocks ``blocks`` = (start, size) of Gh's columns.

    ``limits`` = (max_iter, step_tol, radius): it stops after ``max_iter`` steps, on a gain
    below ``step_tol``, or at ζ ≥ 0; ``radius`` bounds the step (:func:`twist_step`).
    ``memory`` = (V, nv, merge, use_visited): with ``use_visited`` it also stops on reaching
    within ``merge`` (1 − cos) of a row of V[:nv], the iterates of earlier ascents; the new
    iterates are appended to V.

    Returns (status, u, z, it, nv): status 1 when the step of iteration ``it`` failed
    (u is the point reached), else 0.
    """
    start, size = blocks
    max_iter, step_tol, radius = limits
    V, nv, merge, use_visited = memory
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


def round_twist(placement, friction, blocks, u0, limits):
    """The twist half of a block-ascent round at a placement of a few FPC/PCwF/SFCe
    contacts (:func:`conegrasp.problem1.local.best_twist` with its Ĝ built here).

    ``placement`` = (P, N), the contacts' positions and inward normals, (m, 3) float;
    ``friction`` = (codes, mu, mu_s), their model codes (int64) and friction after κ, (m,);
    ``blocks`` = (start, size), their cone blocks in Ĝ's columns (int64); ``u0`` (6,) the
    twist to start from; ``limits`` = (max_iter, radius), the ascent's steps and the step's
    ball.

    Where ζ(u0) ≥ 0 (not force-closure), the answer is the maximiser of ζ over the unit
    ball (:func:`ball_max`) if it is no worse than u0, as best_twist takes the oracle's.

    Returns (status, u, z, it, Gh, scale): status 0, u is where the ascent ended; 2, the
    caller runs best_twist (the reference: the oracle where ζ ≥ 0, else the ascent) from u,
    the unit u0, whole — where :func:`ball_max` or a compiled step failed, or where the
    compiled kernels are off. (Status 1, an ascent to go on from the step it failed at, is
    no longer returned.)"""
    P, N = placement
    codes, mu, mu_s = friction
    if compiled():
        status, u, z, it, Gh, scale = _round_twist(placement, friction, blocks, u0,
                                                   (int(limits[0]), float(limits[1])))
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
    """:func:`ascend` (same arguments) with the reference's step and ζ:
    ``step(Gh, start, size, u, radius)``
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
    _round_twist((P, N), (codes, mu, mu_s), (start, size), u, (3, 10.0))
    Gh = small_matrix(P, N, codes, mu, mu_s)
    ascend(Gh, (start, size), u, (3, 1e-14, 10.0), (np.zeros((4, 6)), 0, 1e-10, True))
    ball_max(Gh, start, size)
