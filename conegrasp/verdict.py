"""One verdict vocabulary and one rule deciding it.

Every answer of the package — the fixed-contact oracle, Problem 1 (all
methods), Algorithm 2's iterations, Algorithm 3 and :func:`critical_kappa` —
states its verdict as a :class:`Verdict`. Anything that cannot be promised is
:attr:`Verdict.UNDECIDED`, and the searches over radii (Algorithms 2 and 3)
count an undecided radius on the *unsafe* side: a tolerance is only reported
where force-closure was found.

The rule for a local answer to Problem 1 (:func:`decide_local`) is:

* **not force-closure** when some placement inside the regions carries a
  consistent-twist certificate that re-verifies in numpy (a witness);
* **force-closure** when the best placement found has verified
  force-closure forces *and* its ζ lies below ``−margin_decision·L``
  (L the grasp's characteristic length): the worst placement the search
  found is clearly force-closure;
* **undecided** otherwise — in particular when ζ* lies within the band
  (|ζ*| tiny: a degenerate loss of closure such as two contacts that merge
  into an antipodal pair), or when the oracle could not certify either way.
"""

from __future__ import annotations

from enum import Enum


class Verdict(str, Enum):
    """Force-closure verdict (compares equal to its string value)."""

    FORCE_CLOSURE = "force-closure"
    NOT_FORCE_CLOSURE = "not force-closure"
    UNDECIDED = "undecided"

    def __str__(self) -> str:  # "force-closure", not "Verdict.FORCE_CLOSURE"
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)

    @property
    def force_closure(self) -> bool | None:
        """True / False / None (undecided): the JSON ``force_closure`` field."""
        return {Verdict.FORCE_CLOSURE: True, Verdict.NOT_FORCE_CLOSURE: False,
                Verdict.UNDECIDED: None}[self]

    @property
    def safe(self) -> bool:
        """Can force-closure be promised? (Only a force-closure verdict is safe.)"""
        return self is Verdict.FORCE_CLOSURE

    @classmethod
    def of(cls, force_closure: bool | None) -> "Verdict":
        """The verdict for a ``force_closure`` value True / False / None."""
        return {True: cls.FORCE_CLOSURE, False: cls.NOT_FORCE_CLOSURE, None: cls.UNDECIDED}[
            None if force_closure is None else bool(force_closure)]


def decide_local(witness_verified: bool, closure_verified: bool, zeta: float, scale: float,
                 tol) -> Verdict:
    """The verdict of a local answer to Problem 1 (see the module docstring).

    Parameters
    ----------
    witness_verified : bool
        Some candidate placement inside the regions has a numpy-verified
        consistent twist (not force-closure there).
    closure_verified : bool
        The oracle's force-closure forces at the best placement re-verify.
    zeta : float
        The best ζ found over the candidates (attained at a concrete twist and placement).
    scale : float
        The grasp's characteristic length L (:meth:`Grasp.scale`).
    tol : Tolerances
        Reads ``margin_decision``.
    """
    if witness_verified:
        return Verdict.NOT_FORCE_CLOSURE
    if closure_verified and zeta < -tol.margin_decision * scale:
        return Verdict.FORCE_CLOSURE
    return Verdict.UNDECIDED
