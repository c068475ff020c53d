"""Input checkers: every number and vector a user gives passes through one of these.

Each raises :class:`~conegrasp.errors.InputError` naming the field, with a
one-line message (the command line prints it and exits 2).
"""

from __future__ import annotations

import math

import numpy as np

from .errors import InputError
from .numerics import DEFAULT

def as_vector(value, n: int, field_name: str) -> np.ndarray:
    """Turn ``value`` into a finite float vector of length ``n`` or raise.

    Raises
    ------
    InputError
        If ``value`` is not numeric, has the wrong length or is not finite.
    """
    if isinstance(value, (str, bytes)):
        raise InputError(field_name, f"must be a list of {n} numbers, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(field_name, f"must be a list of {n} numbers, got {value!r}") from None
    if arr.shape != (n,):
        raise InputError(field_name, f"must have {n} components, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(field_name, "must be finite (no NaN or inf)")
    return arr


def as_scalar(value, field_name: str, minimum: float | None = None, allow_inf: bool = False) -> float:
    """Turn ``value`` into a float, checking finiteness and a lower bound."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(field_name, f"must be a number, got {value!r}")
    x = float(value)
    if math.isnan(x) or (math.isinf(x) and not allow_inf):
        raise InputError(field_name, "must be finite")
    if minimum is not None and x < minimum:
        raise InputError(field_name, f"must be >= {minimum:g}, got {x:g}")
    return x


def unit_normal(value, field_name: str = "normal") -> np.ndarray:
    """Validate and normalise an inward normal.

    Raises
    ------
    InputError
        If the vector is zero (or too short to carry a direction).
    """
    n = as_vector(value, 3, field_name)
    norm = float(np.linalg.norm(n))
    if norm < DEFAULT.zero_normal:
        raise InputError(field_name, "must be a non-zero vector")
    return n / norm


def check_kappa(kappa, field_name: str = "kappa") -> float:
    """Validate a friction reduction rate κ ≥ 1 (``inf`` allowed: frictionless)."""
    k = as_scalar(kappa, field_name, allow_inf=True)
    if not k >= 1.0:
        raise InputError(field_name, f"must be >= 1, got {k:g}")
    return k


MAX_LENGTH = 1e6
"""Largest radius (length units) :func:`check_rho` accepts, the same bound as
every number of a grasp file (:data:`conegrasp.io.MAX_MAGNITUDE`)."""


def check_rho(rho, field_name: str = "rho") -> float:
    """Validate a contact-region radius 0 ≤ ρ ≤ :data:`MAX_LENGTH`."""
    r = as_scalar(rho, field_name, minimum=0.0)
    if r > MAX_LENGTH:
        raise InputError(field_name, f"must be <= {MAX_LENGTH:g} (length units), got {r:g}")
    return r


def as_positive(x, name: str) -> float:
    """A finite number > 0 or :class:`InputError` naming ``name``."""
    v = as_scalar(x, name)
    if not v > 0:
        raise InputError(name, f"must be > 0, got {v:g}")
    return v


MAX_STARTS = 10_000
"""Most local searches (``--starts``) one Algorithm-1 run takes: each is a full ascent, so a
larger number is a typing slip that would run for hours."""

