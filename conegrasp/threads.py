"""BLAS threading policy of the solvers.

The searches call BLAS on tiny matrices (SLSQP on ~20 variables, 6×q grasp
matrices). A multi-threaded OpenBLAS then spends most of its time waking its
threads: on a 2-core machine SLSQP ran about 10× slower with 2 BLAS threads
than with 1. The package's entry points therefore run with one BLAS thread,
through threadpoolctl (which knows every BLAS that numpy and scipy may have
loaded), and restore the caller's setting on return.
"""

from __future__ import annotations

import functools

from threadpoolctl import threadpool_limits


def single_blas_thread(func):
    """Decorator: run ``func`` with BLAS limited to one thread."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with threadpool_limits(limits=1, user_api="blas"):
            return func(*args, **kwargs)

    return wrapper
