"""One Algorithm-1 call as one value: :class:`Problem1Task`.

:func:`conegrasp.problem1.solve_problem1` validates its arguments once and hands this value,
whole, to the method it names (:data:`conegrasp.problem1.METHODS`); each method reads what it
needs, and :func:`conegrasp.problem1.result.confirm` reads the rest.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..numerics import Tolerances
from ..oracle import OracleResult
from ..options import SearchOptions
from ..uncertain import UncertainGrasp


@dataclass(frozen=True)
class Problem1Task:
    """A validated Algorithm-1 call: the problem at (κ, ρ), the search's settings, and
    what earlier calls hand over.

    Attributes
    ----------
    problem : UncertainGrasp
    kappa : float
        Friction reduction rate κ ≥ 1 (checked).
    rho : float
        Region radius ρ ≥ 0 (checked).
    options : SearchOptions
        Starts, seed, tolerances, progress, time limit, polish.
    warm : list of (6,) float, optional
        Extra twists to start from (added to the cold starts).
    seeds : list of Seed
        Placements found earlier, evaluated as candidates where they fit the regions.
    nominal : OracleResult, optional
        The fixed-contact oracle at the nominal placement, if at hand.
    zeta_bracket : bool
        At ρ = 0 with a force-closure answer, tighten ζ*'s certified bracket.
    """

    problem: UncertainGrasp
    kappa: float
    rho: float
    options: SearchOptions = field(default_factory=SearchOptions)
    warm: list | None = None
    seeds: list = field(default_factory=list)
    nominal: OracleResult | None = None
    zeta_bracket: bool = False

    @property
    def tol(self) -> Tolerances:
        """The options' tolerances."""
        return self.options.tol
