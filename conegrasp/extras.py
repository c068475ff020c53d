"""Optional dependencies: which extra of ``pip install "conegrasp[...]"`` brings what.

The core install (numpy, scipy, cvxpy, clarabel, trimesh, pyyaml, threadpoolctl, networkx,
manifold3d, xxhash) answers ``check``, ``tolerance`` and ``curve`` on every surface, meshes
included. The rest is optional:

========  ===========================================  =====================================
extra     modules                                      needed by
========  ===========================================  =====================================
batch     dask, distributed, pyarrow, h5py, pandas,    ``conegrasp batch``, ``read_results``
          rtree
global    pyscipopt                                    ``--method global`` (certified bounds)
view      matplotlib                                   ``show`` to .png/.pdf/.svg, ``--plot``,
                                                       ``reproduce``
jit       numba                                        the compiled inner loops (faster)
========  ===========================================  =====================================

:func:`require` checks for a module without importing it and raises :class:`MissingExtra`
(a :class:`~conegrasp.errors.ConegraspError`: the command line prints it as one line and
exits 2) naming the extra to install.
"""

from __future__ import annotations

import importlib.util

from .errors import ConegraspError

#: extra -> the top-level modules it installs
EXTRAS = {
    "batch": ("dask", "distributed", "pyarrow", "h5py", "pandas", "rtree"),
    "global": ("pyscipopt",),
    "view": ("matplotlib",),
    "jit": ("numba",),
}


class MissingExtra(ConegraspError):
    """A feature needs an optional dependency that is not installed.

    Attributes
    ----------
    what : str
        The feature (``"batch"``, ``"--method global"``, ...).
    extra : str
        The extra that installs it.
    module : str
        The missing module.
    """

    def __init__(self, what: str, extra: str, module: str):
        self.what, self.extra, self.module = what, extra, module
        super().__init__(f'{what} needs the [{extra}] extra: pip install "conegrasp[{extra}]"')


def installed(module: str) -> bool:
    """Is ``module`` importable (found on the path; not imported)?"""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def require(what: str, extra: str, modules=None) -> None:
    """Raise :class:`MissingExtra` unless every module of ``extra`` (or ``modules``) is
    installed.

    Parameters
    ----------
    what : str
        The feature, as the message names it (``"batch"``, ``"show --out x.png"``).
    extra : str
        A key of :data:`EXTRAS`.
    modules : sequence of str, optional
        The modules the feature needs; default all of the extra's.
    """
    for module in (EXTRAS[extra] if modules is None else modules):
        if not installed(module):
            raise MissingExtra(what, extra, module)


def for_command(args) -> None:
    """Check the extras a parsed command line needs, before any work (the CLI's entry)."""
    cmd = getattr(args, "command", None)
    if cmd == "batch":
        require("batch", "batch", ("dask", "distributed", "pyarrow", "rtree"))
        if any(str(d).lower().endswith((".h5", ".hdf5")) for d in _as_list(args, "dataset")):
            require("batch on HDF5 (ACRONYM) files", "batch", ("h5py",))
    if cmd == "reproduce":  # its figures, also with --render-only
        require("reproduce", "view")
    if getattr(args, "method", None) == "global" or getattr(args, "root", None) == "certified":
        require("--method global", "global")
    if getattr(args, "plot", None):
        require(f"{cmd} --plot", "view")
    if cmd == "show":
        out = str(getattr(args, "out", "") or "")
        if not out.lower().endswith((".glb", ".ply")):
            require("show (images)", "view")


def _as_list(args, name) -> list:
    value = getattr(args, name, None)
    if value is None:
        return []
    return list(value) if isinstance(value, (list, tuple)) else [value]
