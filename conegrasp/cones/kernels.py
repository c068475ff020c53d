"""The backend of the scalar kernels: compiled (numba) or plain Python, chosen here.

Every scalar kernel of the package (the tangent frame and Ĝ of a few contacts,
:mod:`conegrasp.cones.conic`; the flat-face placement, :mod:`conegrasp.surfaces.facemax`
and :mod:`conegrasp.surfaces.facejit`; ζ, the twist step and the ζ* ascent,
:mod:`conegrasp.oracle.twistjit`) is written once, as a Python function in the subset
numba compiles, and decorated with :func:`kernel`. Which form runs is decided in one
place, :func:`compiled`:

* with numba installed (the ``[jit]`` extra) and ``CONEGRASP_JIT`` not "0", the
  decorator returns numba's dispatcher (cached on disk,
  :func:`conegrasp.numerics.kernel_compiler`) and callers take :func:`pick`'s
  compiled kernel;
* otherwise the same function runs as Python: :func:`pick` returns its *pure* form,
  whose calls to other kernels are to their pure forms too (never a compiled kernel
  from inside a Python one). On a core install (no numba) the decorator returns
  the function itself.

The kernels are written so that the same source is quick in both forms: they index
``a[i][k]`` and take ``len(a)``, so the Python form can be handed nested lists and
tuples of floats (far cheaper to index than numpy arrays on the interpreter), the
compiled form C-contiguous arrays.

The numpy and Clarabel programs (``Layout.matrices``, ``Layout.margins_scaled``,
``MeshRegion._best_by_bounds``, ``Programs.twist_step``) are *not* kernels: they are the
independent reference the tests compare the kernels with, and the path a caller
retries whole when a compiled call declines or fails.
"""

from __future__ import annotations

import types

from ..numerics import jit_enabled, kernel_compiler

__all__ = ["kernel", "compiled", "pick", "pure", "with_globals"]

try:  # numba's njit with the package's cache fallbacks, or none (CONEGRASP_JIT=0, no numba)
    _NJIT = kernel_compiler()
except ImportError:
    _NJIT = None

#: compiled dispatcher -> the plain function it was made from (every kernel)
_SOURCES: dict = {}
#: plain function -> its pure form (globals bound to the other kernels' pure forms)
_PURE: dict = {}
#: module globals dict -> the same with every kernel replaced by its pure form
_PURE_GLOBALS: dict = {}


def kernel(func):
    """Decorate a scalar kernel: numba's dispatcher when compiled kernels are available,
    else ``func`` itself. Either way ``.py_func`` is the plain function."""
    if _NJIT is None:
        func.py_func = func
        return func
    disp = _NJIT(cache=True, nogil=True, error_model="numpy")(func)
    _SOURCES[id(disp)] = func
    return disp


def available() -> bool:
    """Did numba compile the kernels (numba installed and ``CONEGRASP_JIT`` not "0" at
    import)?"""
    return _NJIT is not None


def compiled() -> bool:
    """The one switch: do the compiled kernels run now? (numba available and
    ``CONEGRASP_JIT`` not "0"; tests and benchmarks set the variable to compare the
    two forms in one process.)"""
    return _NJIT is not None and jit_enabled()


def with_globals(func, **names):
    """``func`` (a plain function) with some of its global names bound to other objects:
    one source run with another callee (the reference ascent runs the one ascent loop
    with the conic solver's step)."""
    g = dict(_pure_globals(func.__globals__))
    g.update(names)
    return types.FunctionType(func.__code__, g, func.__name__, func.__defaults__,
                              func.__closure__)


def _pure_globals(g: dict) -> dict:
    out = _PURE_GLOBALS.get(id(g))
    if out is None:
        out = _PURE_GLOBALS[id(g)] = dict(g)
        for k, v in g.items():
            if id(v) in _SOURCES:
                out[k] = pure(v)
    return out


def pure(k):
    """The Python form of kernel ``k``: its source run on the interpreter, calling the
    other kernels' Python forms."""
    src = _SOURCES.get(id(k))
    if src is None:          # not compiled (core install): already plain Python
        return k
    f = _PURE.get(id(src))
    if f is None:
        f = _PURE[id(src)] = types.FunctionType(src.__code__, _pure_globals(src.__globals__),
                                                src.__name__, src.__defaults__, src.__closure__)
        f.py_func = f
    return f


def pick(k):
    """Kernel ``k`` in the form that runs now (:func:`compiled`)."""
    return k if compiled() else pure(k)
