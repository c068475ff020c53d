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
import logging
import os
import tempfile
import sys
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


_log = logging.getLogger("conegrasp.jit")
_CACHE = {"dir": None, "uncached": False}


def _writable_dir(path: str) -> bool:
    """Can a file be created in ``path`` (made if missing)? numba's own test of a cache dir."""
    try:
        os.makedirs(path, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
        return True
    except OSError:
        return False


def kernel_cache_dirs() -> list[str]:
    """Where the compiled kernels are cached when numba's own places (``$NUMBA_CACHE_DIR``,
    ``__pycache__`` beside the package, ``~/.cache/numba``) are not writable, in order:
    ``$XDG_CACHE_HOME/conegrasp/numba`` (``~/.cache`` when unset), then
    ``<tempdir>/conegrasp-numba-<uid>``."""
    xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    dirs = [os.path.join(xdg, "conegrasp", "numba")]
    try:
        tmp = tempfile.gettempdir()
    except OSError:  # no writable temporary directory at all
        return dirs
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return dirs + [os.path.join(tmp, f"conegrasp-numba-{uid}")]


def kernel_compiler():
    """The decorator the kernel modules compile with (``@njit(cache=True, ...)``).

    It is ``numba.njit``, with three fallbacks so that the package runs wherever it is
    installed: the cache goes where numba puts it if that is writable, else into the first
    writable directory of :func:`kernel_cache_dirs`, else the kernels are compiled in every
    process without a cache (a warning says so once); a cache file that cannot be read
    (truncated, corrupt: ``EOFError``, ``UnpicklingError``, ...) is discarded and rebuilt with
    a warning. Raises ImportError when the kernels are off (``CONEGRASP_JIT=0``: numba is then
    never imported) or numba is missing or broken; the kernel modules' importers then run the
    Python reference code.
    """
    if not jit_enabled():
        raise ImportError("the compiled kernels are off (CONEGRASP_JIT=0)")
    try:
        import numba
    except Exception as exc:  # missing ([jit] extra) or broken (llvmlite, NumPy ABI)
        raise ImportError(f"numba is not usable: {exc}") from exc

    def njit(**options):
        options.pop("cache", None)

        def decorate(func):
            try:
                disp = _cached(numba, func, options)
            except Exception as exc:  # numba refuses the function: the Python path runs
                raise ImportError(f"numba cannot compile {func.__qualname__}: {exc}") from exc
            _guard_cache(disp)
            return disp

        return decorate

    return njit


def _cached(numba, func, options):
    """numba.njit(cache=True) where some cache directory is writable, else without cache."""
    if not _CACHE["uncached"]:
        try:
            return numba.njit(cache=True, **options)(func)
        except RuntimeError as exc:  # "cannot cache function ...: no locator available"
            if "locator" not in str(exc):
                raise
        if _CACHE["dir"] is None:
            for path in kernel_cache_dirs():
                if _writable_dir(path):
                    _CACHE["dir"] = path
                    numba.config.CACHE_DIR = path
                    os.environ["NUMBA_CACHE_DIR"] = path  # Dask workers find the same cache
                    _log.info("conegrasp: note: compiled kernels cached in %s", path)
                    break
        if _CACHE["dir"] is not None:
            try:
                return numba.njit(cache=True, **options)(func)
            except RuntimeError as exc:
                if "locator" not in str(exc):
                    raise
        _CACHE["uncached"] = True
        _log.warning("conegrasp: note: no writable cache directory for the compiled kernels "
                     "(tried numba's, %s); they are compiled in each process (set "
                     "NUMBA_CACHE_DIR, or CONEGRASP_JIT=0 for the Python code)",
                     ", ".join(kernel_cache_dirs()))
    return numba.njit(cache=False, **options)(func)


def _guard_cache(disp) -> None:
    """A dispatcher's cache that cannot be read is discarded (and rebuilt), not raised."""
    cache = getattr(disp, "_cache", None)
    load = getattr(cache, "load_overload", None)
    if load is None or getattr(load, "_conegrasp_guard", False):
        return

    def load_overload(sig, target_context):
        try:
            return load(sig, target_context)
        except Exception as exc:  # EOFError, pickle.UnpicklingError, ...: a damaged file
            where = getattr(cache, "cache_path", "?")
            _log.warning("conegrasp: note: the compiled-kernel cache of %s in %s is unreadable "
                         "(%s: %s); discarded and rebuilt", disp.py_func.__qualname__, where,
                         exc.__class__.__name__, exc)
            try:
                cache.flush()  # an empty index: the kernel is compiled and saved anew
            except Exception:  # a cache we cannot rewrite: compiled for this process only
                pass
            return None

    save = cache.save_overload

    def save_overload(sig, data):
        try:
            save(sig, data)
        except OSError as exc:  # the directory went read-only, the disk is full: no cache
            _log.debug("compiled kernel %s not cached: %s", disp.py_func.__qualname__, exc)

    load_overload._conegrasp_guard = True
    cache.load_overload = load_overload
    cache.save_overload = save_overload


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


# ---------------------------------------------------------------------------
# output streams
# ---------------------------------------------------------------------------

@contextlib.contextmanager
def stdout_to_stderr():
    """Send everything written to stdout, by Python or by native solver code (MKL Pardiso's
    "not positive definite", a solver's work-space failures), to stderr for the duration,
    so that stdout carries only the results (``batch --json``)."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError, AttributeError):   # no usable stdout: nothing to protect
        saved = None
    try:
        if saved is not None:
            os.dup2(2, 1)
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        if saved is not None:
            flush_c_stdio()
            os.dup2(saved, 1)
            os.close(saved)


def flush_c_stdio() -> None:
    """Flush the C library's stdio buffers (a native printf still in the buffer would
    otherwise reach fd 1 after it is restored)."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


#: ``extra`` of a progress line's log record (:func:`say`): the mark by which ``conegrasp``
#: shows these INFO records on stderr (other INFO records, diagnostics, it does not)
PROGRESS = {"progress": True}


def say(log: logging.Logger, msg: str, enabled: bool = True) -> None:
    """One progress line, when ``enabled``: an INFO record of ``log`` (the module's logger),
    marked :data:`PROGRESS`; ``conegrasp`` shows it on stderr. Where logging is not set up
    at all (no handler on the way to the root: a script's ``progress=True``), the line goes
    to stderr, as logging's last resort does for a warning."""
    if not enabled:
        return
    if log.hasHandlers():
        log.info(msg, extra=PROGRESS)
    else:
        print(msg, file=sys.stderr, flush=True)


class StderrLines(logging.Handler):
    """Progress and notes of a command: the message of each warning and progress line
    (:data:`PROGRESS`), one line on the stderr of the moment (``sys.stderr`` as it is when
    the line is written, so a redirection holds)."""

    def filter(self, record):
        return record.levelno >= logging.WARNING or bool(getattr(record, "progress", False))

    def emit(self, record):
        try:
            print(record.getMessage(), file=sys.stderr, flush=True)
        except Exception:  # pragma: no cover - as logging's own handlers do
            self.handleError(record)


@contextlib.contextmanager
def progress_to_stderr():
    """While a command runs (``conegrasp``, ``python -m conegrasp.report.bench``): the
    ``conegrasp`` loggers' warnings and progress lines to stderr (:class:`StderrLines`), not
    passed on to the root logger; the logger as it was after."""
    log = logging.getLogger("conegrasp")
    handler = StderrLines(logging.INFO)
    level, propagate = log.level, log.propagate
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    log.propagate = False
    try:
        yield
    finally:
        log.removeHandler(handler)
        log.setLevel(level)
        log.propagate = propagate


class RateProgress:
    """``<label> done/total<unit> (pct), rate<unit>/s, ETA`` on a stream (stderr by default),
    at most twice a second; ``force`` shows the count now, once per count. With ``overwrite``
    a terminal gets the line rewritten in place (``\\r``) until the forced last one."""

    def __init__(self, label: str, total: int, enabled: bool, *, unit: str = "",
                 stream=None, overwrite: bool = False):
        import time

        self._clock = time.perf_counter
        self.label, self.total, self.enabled, self.unit = label, total, enabled, unit
        self.stream = stream or sys.stderr
        self.t0, self.last, self.done, self.shown = self._clock(), -float("inf"), 0, -1
        self.tty = overwrite and getattr(self.stream, "isatty", lambda: False)()

    def update(self, n: int, force: bool = False) -> None:
        import math

        self.done += n
        now = self._clock()
        if not self.enabled or (not force and now - self.last < 0.5) or self.done == self.shown:
            return
        self.last, self.shown = now, self.done
        dt = now - self.t0
        rate = self.done / dt if dt > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        pct = 100.0 * self.done / self.total if self.total else 100.0
        eta_s = "?" if not math.isfinite(eta) else f"{eta:.0f} s"
        msg = (f"{self.label} {self.done}/{self.total}{self.unit} ({pct:.0f}%), "
               f"{rate:.2f}{self.unit}/s, ETA {eta_s}")
        print(msg, file=self.stream, end="\r" if self.tty and not force else "\n", flush=True)
