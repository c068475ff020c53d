"""How a proof over whole regions runs, as one value: :class:`ProofOptions`.

:func:`~conegrasp.proof.certify_regions` and :func:`~conegrasp.proof.prove_radius` take
``options=ProofOptions(...)``, or the same settings as keywords (``time_limit=5``); either way
they are checked once, here, when the value is built.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ..errors import InputError
from ..validate import as_scalar

MAX_PRODUCTS = 4000
"""Products examined by one :func:`~conegrasp.proof.certify_regions` call unless told
otherwise."""

METHODS = ("auto", "twist", "affine")


@dataclass(frozen=True)
class ProofOptions:
    """Settings of the branching (:func:`~conegrasp.proof.certify_regions`) and of the search
    for the largest proven radius (:func:`~conegrasp.proof.prove_radius`).

    Attributes
    ----------
    time_limit : float
        Seconds of branching (``certify_regions``) or of the whole search (``prove_radius``);
        past it the answer is undecided, or the largest radius proven so far.
    max_products : int
        Products of pieces examined by one branching before its answer becomes undecided.
    nguyen_first : bool
        Try Nguyen's geometric condition first on two-contact products it applies to.
    method : {"auto", "twist", "affine"}
        The certificate of a product (see :func:`~conegrasp.proof.certify_regions`).
    rel_tol : float
        ``prove_radius``: the bisection stops when the proven and the failed radius are this
        close (relative).
    attempt_limit : float, optional
        ``prove_radius``: seconds per attempted radius (default: a share of ``time_limit``).
    tighten : bool
        ``prove_radius``: after the bisection, branch just above the proven radius, where a
        witness lowers the upper end.
    """

    time_limit: float = 60.0
    max_products: int = MAX_PRODUCTS
    nguyen_first: bool = True
    method: str = "auto"
    rel_tol: float = 2e-3
    attempt_limit: float | None = None
    tighten: bool = True

    def __post_init__(self):
        as_scalar(self.time_limit, "time_limit", minimum=0.0, allow_inf=True)
        if self.attempt_limit is not None:
            as_scalar(self.attempt_limit, "attempt_limit", minimum=0.0, allow_inf=True)
        if isinstance(self.max_products, bool) or not isinstance(self.max_products, int) \
                or self.max_products < 1:
            raise InputError("max_products", f"must be an integer >= 1, got "
                                             f"{self.max_products!r}")
        if self.method not in METHODS:
            raise InputError("method", f"must be one of {', '.join(METHODS)}, got "
                                       f"{self.method!r}")
        if not 0 < as_scalar(self.rel_tol, "rel_tol") < 1:
            raise InputError("rel_tol", f"must be in (0, 1), got {self.rel_tol!r}")

    @classmethod
    def build(cls, options: "ProofOptions | None", settings: dict) -> "ProofOptions":
        """``options`` (or the defaults) with the keyword ``settings`` on top."""
        base = cls() if options is None else options
        if not isinstance(base, cls):
            raise InputError("options", f"must be a ProofOptions, got {type(base).__name__}")
        unknown = set(settings) - {f.name for f in dataclasses.fields(cls)}
        if unknown:
            raise TypeError(f"unexpected keyword argument(s): {', '.join(sorted(unknown))}")
        return dataclasses.replace(base, **settings) if settings else base

