"""Exceptions of conegrasp.

Every error the package raises on purpose derives from :class:`ConegraspError`.
Bad user input raises :class:`InputError`, which names the offending field so
that the command line can print one line such as
``contacts[2].normal: must be non-zero``.
"""

from __future__ import annotations


class ConegraspError(Exception):
    """Base class of all conegrasp errors."""


class InputError(ConegraspError, ValueError):
    """Invalid user input.

    Attributes
    ----------
    field : str
        Dotted path of the offending field, e.g. ``"contacts[3].mu"``.
    reason : str
        What is wrong with it.
    """

    def __init__(self, field: str, reason: str):
        self.field = field
        self.reason = reason
        super().__init__(f"{field}: {reason}")


class SolverError(ConegraspError, RuntimeError):
    """A numerical backend failed in a way that leaves no usable answer.

    Attributes
    ----------
    solver : str
        Backend name (``"clarabel"``, ``"scip"``, ...).
    status : str
        Status reported by the backend.
    """

    def __init__(self, solver: str, status: str, detail: str = ""):
        self.solver = solver
        self.status = status
        msg = f"{solver} failed with status {status}"
        super().__init__(msg + (f": {detail}" if detail else ""))


class RegionError(InputError):
    """A contact region leaves the regular part of its surface (rho > rho^U).

    Attributes
    ----------
    rho_upper : float
        The largest radius for which the region stays regular.
    """

    def __init__(self, field: str, reason: str, rho_upper: float):
        self.rho_upper = float(rho_upper)
        super().__init__(field, reason)
