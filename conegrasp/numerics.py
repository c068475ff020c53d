"""Numerics, all in one place: the tolerances, the 3-vector kernels, the BLAS policy.

**Tolerances.** 
Quantities with units of length (positions, radii) are absolute in the grasp's
own length unit; margins ζ are compared after scaling by the grasp's
characteristic length (see :func:`conegrasp.grasp.Grasp.scale`), because a twist
u = [ε; φ] mixes translation and rotation and ζ grows with the lever arms.
"""

from __future__ import annotations

import contextlib
import functools
import os
import threading
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits


@dataclass(frozen=True)
class Tolerances:
    """Tolerances used by the oracle, the searches and the verifiers.

    Attributes
    ----------
    zero_margin : float
        |ζ| below ``zero_margin * scale`` counts as zero: a twist with
        ζ(u) ≥ -zero_margin*scale is accepted as a consistent-motion certificate
        (round-off level, far below solver accuracy).
    decision : float
        A fixed-contact verdict whose deciding quantity (the closure program's
        s*) lies within ``decision`` of zero is reported as undecided (solver
        accuracy level).
    margin_decision : float
        A local answer to Problem 1 whose best ζ lies within
        ``margin_decision * scale`` below zero is undecided rather than
        force-closure (:func:`conegrasp.verdict.decide_local`): ζ is attained
        at a concrete twist and placement, so this is the band in which a
        converged local search cannot tell a degenerate ζ* = 0 from a tiny
        negative one. Algorithms 2 and 3 count such radii as unsafe.
    equilibrium : float
        Force-closure forces pass when each realised wrench G f^(j) lies within
        this fraction of the reference simplex's inradius of its vertex (so the
        origin is inside their hull).
    barycentric : float
        Force-closure evidence mapped from another frame passes when the
        origin's barycentric coordinates in the realised simplex all exceed this.
    twist_norm : float
        A consistent-twist certificate must have |‖u‖ − 1| below this.
    rank : float
        Relative singular-value threshold below which G is rank-deficient.
    zero_normal : float
        A given normal shorter than this is rejected as zero
        (:func:`conegrasp.validate.unit_normal`); any other is normalised.
    on_surface : float
        Largest distance (length units) of a placement from its surface that
        still counts as on the surface.
    solver_eps : float
        Absolute/relative gap and feasibility tolerance requested from Clarabel.
    placement_solver_eps : float
        The same tolerance for the best-placement SOCP of a disc or mesh face
        (:func:`conegrasp.surfaces.plane.max_margin_affine`); tighter than
        ``solver_eps`` because its maximiser is used as a contact placement and
        ζ_i is recomputed there.
    """

    zero_margin: float = 1e-10
    decision: float = 1e-7
    margin_decision: float = 1e-8
    equilibrium: float = 0.5
    twist_norm: float = 1e-9
    rank: float = 1e-10
    barycentric: float = 1e-9
    zero_normal: float = 1e-9
    on_surface: float = 1e-6
    solver_eps: float = 1e-10
    placement_solver_eps: float = 1e-11


DEFAULT = Tolerances()


# ---------------------------------------------------------------- kernels
# Small dense linear-algebra kernels used in the hot loops.
# 
# ``numpy.cross`` spends most of its time in argument handling (axis moves and
# broadcasting checks) for 3-vectors; the searches call it hundreds of
# thousands of times, so this module writes the product out once.

def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of 3-vectors along the last axis (broadcasting like ``np.cross``).

    Parameters
    ----------
    a, b : (..., 3) float

    Returns
    -------
    (..., 3) float
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.ndim == 1 and b.ndim == 1:
        a0, a1, a2 = a.tolist()
        b0, b1, b2 = b.tolist()
        return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def skew(v) -> np.ndarray:
    """The cross-product matrix [v]×, with [v]× w = v × w."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


# ---------------------------------------------------------------- compiled kernels

def jit_enabled() -> bool:
    """Are the compiled (numba) inner loops on? They are unless the environment variable
    ``CONEGRASP_JIT`` is "0", which selects the Python reference code they mirror (for
    benchmarks that compare the two side by side, and for tests)."""
    return os.environ.get("CONEGRASP_JIT", "1") != "0"


# ---------------------------------------------------------------- BLAS policy
# BLAS threading policy of the solvers.
# 
# The searches call BLAS on tiny matrices (SLSQP on ~20 variables, 6×q grasp
# matrices). A multi-threaded OpenBLAS then spends most of its time waking its
# threads: on a 2-core machine SLSQP ran about 10× slower with 2 BLAS threads
# than with 1. The package's entry points therefore run with one BLAS thread,
# through threadpoolctl (which knows every BLAS that numpy and scipy may have
# loaded), and restore the caller's setting on return.

class _Held(threading.local):
    """Per thread: the limits of the enclosing :func:`blas_threads` blocks."""

    def __init__(self):
        self.stack: list = []


_BLAS_HELD = _Held()


@contextlib.contextmanager
def blas_threads(n: int | None = 1):
    """Context manager: BLAS limited to ``n`` threads inside the block.

    Parameters
    ----------
    n : int or None
        Threads per BLAS library (>= 1); None leaves the setting alone.
        The caller's setting is restored on exit.
    """
    if n is None:
        yield
        return
    if int(n) != n or n < 1:
        raise ValueError(f"blas_threads: n must be an integer >= 1 or None, got {n!r}")
    held = _BLAS_HELD.stack
    if held and held[-1] == int(n):
        # already limited to n by an enclosing block of this thread (Algorithm 2 calls
        # Algorithm 1 dozens of times): threadpoolctl's scan of the loaded libraries costs
        # milliseconds per entry, and the setting is already the one asked for
        yield
        return
    with threadpool_limits(limits=int(n), user_api="blas"):
        held.append(int(n))
        try:
            yield
        finally:
            held.pop()


def single_blas_thread(func):
    """Decorator: run ``func`` with BLAS limited to one thread (:func:`blas_threads`)."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with blas_threads(1):
            return func(*args, **kwargs)

    return wrapper
