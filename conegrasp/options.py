"""How the local searches run, as one value: :class:`SearchOptions` (beside
:class:`~conegrasp.numerics.Tolerances`, which says when a number counts as zero).

``solve_problem1`` and ``solve_problem2`` take ``options=SearchOptions(...)`` in place of
their loose keywords (which keep working); either way the settings are checked once, here,
when the value is built.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .numerics import DEFAULT, Tolerances


#: ε_ρ of Algorithms 2 and 3 when none is given: the final bracket width, length units (the
#: library's functions and ``conegrasp tolerance``/``curve`` with a local method)
EPS_RHO = 1e-4
#: ε_ρ of ``conegrasp tolerance --method global`` when none is given (each proof near ρ^S is
#: costly; the library's :func:`~conegrasp.problem2.solve_problem2_global` keeps :data:`EPS_RHO`)
EPS_RHO_GLOBAL_CLI = 1e-3


def _count(value, field_name: str, minimum: int, optional: bool) -> None:
    if optional and value is None:
        return
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) \
            or value < minimum:
        raise InputError(field_name, f"must be an integer >= {minimum}, got {value!r}")


@dataclass(frozen=True)
class SearchOptions:
    """Settings of the Algorithm-1 searches and of the Algorithm-2 search built on them.

    Attributes
    ----------
    n_starts : int, optional
        Cold local searches of each Algorithm-1 run (None: the method's default, 8 for
        ``decoupled``, 24 for ``nlp``).
    n_starts_warm : int
        Algorithm 2: worst twists of the nearest evaluated radii added to the cold starts.
    n_starts_probe : int, optional
        Algorithm 2: cold starts of a quick secant probe next to an evaluated radius (None:
        every evaluation is a full one; the batch's quick steering sets it).
    recheck_boost : int
        Algorithm 2: the final ρ1 is re-checked by a cold search with this many times the
        starts and another seed (0 skips the re-check).
    polish : bool
        ``decoupled``: polish the best start by the joint NLP.
    rng : int or numpy.random.Generator
        Seed of the random starts.
    tol : Tolerances
        When a number counts as zero.
    time_limit : float, optional
        Seconds for ``method="global"`` of Algorithm 1 (SCIP).
    progress : bool
        One progress line per step (:func:`conegrasp.numerics.say`: a log record,
        on stderr where logging is not set up).
    """

    n_starts: int | None = None
    n_starts_warm: int = 2
    n_starts_probe: int | None = None
    recheck_boost: int = 3
    polish: bool = True
    rng: object = 0
    tol: Tolerances = DEFAULT
    time_limit: float | None = None
    progress: bool = False

    def __post_init__(self):
        _count(self.n_starts, "starts", 1, optional=True)
        _count(self.n_starts_warm, "n_starts_warm", 0, optional=False)
        _count(self.n_starts_probe, "n_starts_probe", 1, optional=True)
        _count(self.recheck_boost, "recheck_boost", 0, optional=False)
        if not isinstance(self.tol, Tolerances):
            raise InputError("tol", f"must be a Tolerances, got {type(self.tol).__name__}")
        object.__setattr__(self, "polish", bool(self.polish))
        object.__setattr__(self, "progress", bool(self.progress))

    @classmethod
    def resolve(cls, options: "SearchOptions | None", **given) -> "SearchOptions":
        """The options of one call: ``options`` when given (then every loose keyword in
        ``given`` must be left at its default), else the value built from ``given``."""
        if options is None:
            return cls(**given)
        if not isinstance(options, cls):
            raise InputError("options", f"must be a SearchOptions, got {type(options).__name__}")
        defaults = {f.name: f.default for f in dataclasses.fields(cls)}
        clash = sorted(k for k, v in given.items() if not same_value(v, defaults[k]))
        if clash:
            raise InputError("options", f"give {', '.join(clash)} in the options or as keywords, "
                             "not both")
        return options


def same_value(a, b) -> bool:
    """a is b, or a == b where that comparison is a plain truth value."""
    try:
        return a is b or bool(a == b)
    except (TypeError, ValueError):
        return False
