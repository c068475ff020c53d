"""The bracket [ρ1, ρ2] of ρ^S that Algorithm 2's answers imply, and the straight lines
through them that place the secant search's probes."""

from __future__ import annotations

import math

from ..problem1 import Problem1Result
from ..verdict import Verdict


class Bracket:
    """The bracket [ρ1, ρ2] implied by all answers so far (nested regions).

    ρ2 is the smallest unsafe radius (not force-closure or undecided) or
    witness displacement; ρ1 the largest force-closure radius below ρ2.
    Local answers may contradict each other (force-closure at a radius above
    an unsafe one); the bracket then takes the unsafe side.
    """

    def __init__(self, rho_upper: float, margin: float = 0.0):
        self.margin = margin
        self.safe: list[tuple[float, float]] = []      # (rho, zeta*)
        self.unsafe: list[tuple[float, float]] = []    # (radius, zeta*)
        self.witness: Problem1Result | None = None
        self.undecided_from: float | None = None
        self.rho_upper = rho_upper

    def is_safe(self, res: Problem1Result) -> bool:
        """Force-closure, and (with a quality margin δ > 0) ζ* ≤ −δ at the worst placement found."""
        return res.verdict.safe and res.zeta_star <= -self.margin

    def is_witness(self, res: Problem1Result) -> bool:
        """A verified placement that refutes the radius: not force-closure, or (δ > 0) a
        force-closure placement whose ζ, attained at a concrete twist, exceeds −δ."""
        if res.verdict is Verdict.NOT_FORCE_CLOSURE:
            return True
        return (self.margin > 0 and res.verdict is Verdict.FORCE_CLOSURE
                and res.zeta_star > -self.margin)

    def add(self, res: Problem1Result):
        if self.is_safe(res):
            self.safe.append((res.rho, res.zeta_star))
            return
        self.unsafe.append((res.rho, res.zeta_star))
        if self.is_witness(res):
            r_w = res.displacement()
            self.unsafe.append((r_w, res.zeta_star))
            if self.witness is None or r_w < self.witness.displacement():
                self.witness = res
        elif self.undecided_from is None or res.rho < self.undecided_from:
            self.undecided_from = res.rho

    @property
    def rho2(self) -> float:
        return min([r for r, _ in self.unsafe], default=self.rho_upper)

    @property
    def rho1(self) -> float:
        r2 = self.rho2
        return max([r for r, _ in self.safe if r < r2], default=0.0)

    def left(self):
        """Force-closure (ρ, ζ*) below ρ2, by radius."""
        r2 = self.rho2
        return sorted((r, z) for r, z in self.safe if r < r2)

    def z2(self) -> float:
        r2 = self.rho2
        return min((z for r, z in self.unsafe if r == r2), default=0.0)

    def right(self):
        """Unsafe (radius, ζ*) at or above ρ2, by radius, one per ζ* value (a witness enters
        twice, at its radius and at its displacement: the smaller is kept)."""
        out, seen = [], set()
        for r, z in sorted(self.unsafe):
            if r >= self.rho2 and z not in seen:
                seen.add(z)
                out.append((r, z))
        return out

    def estimate(self, z0: float, stale: tuple = (0, 0)) -> float | None:
        """Where ζ*(ρ) crosses −δ inside (ρ1, ρ2), or None when the answers so far do not say.

        Three straight lines give estimates: the secant through the two largest
        force-closure radii (L), the one through the two smallest unsafe ones
        (R), and false position across the bracket (F), the Illinois way: the
        value at an end that ``stale = (k1, k2)`` probes in a row have not moved
        is halved k − 1 times, so that F cannot creep towards a root from one
        side. ζ*(ρ) is piecewise linear in ρ on a mesh, with jumps where a face of
        another normal enters the regions: then L passes ρ2 while R falls below
        ρ1, no line can be trusted, and the answer is None (a bisection step).
        Otherwise the mean of the estimates inside the bracket.
        """
        a, b = self.rho1, self.rho2
        d = self.margin
        left = self.left() or [(0.0, z0)]
        right = self.right()

        def line(p, q, wp=1.0, wq=1.0):
            (r0, g0), (r1, g1) = (p[0], wp * (p[1] + d)), (q[0], wq * (q[1] + d))
            return r0 - g0 * (r1 - r0) / (g1 - g0) if g1 > g0 and r1 != r0 else None

        L = line(left[-2], left[-1]) if len(left) >= 2 else None
        R = line(right[0], right[1]) if len(right) >= 2 else None
        F = (line(left[-1], (b, self.z2()), 0.5 ** max(stale[0] - 1, 0),
                  0.5 ** max(stale[1] - 1, 0)) if right and right[0][0] == b else None)
        if L is not None and R is not None and L >= b and R <= a:
            return None
        inside = [c for c in (L, R, F) if c is not None and math.isfinite(c) and a < c < b]
        return sum(inside) / len(inside) if inside else None

    def extrapolate(self, z0: float) -> float | None:
        """The left secant L alone (see :meth:`estimate`), wherever it falls."""
        left = self.left() or [(0.0, z0)]
        if len(left) < 2:
            return None
        (r0, g0), (r1, g1) = [(r, z + self.margin) for r, z in left[-2:]]
        return r1 - g1 * (r1 - r0) / (g1 - g0) if g1 > g0 else None

    def crossing(self) -> float:
        """The midpoint of [ρ1, ρ2], or, when lower, where the straight line through the
        largest ζ* found at each end crosses −δ (ζ*(ρ) is nearly linear across a
        narrow bracket; the largest values, as ζ* is a maximum, put the crossing
        nearest ρ1). Never above the midpoint: a witness that another search finds
        inside the bracket lies above the root, and so, far more often than not,
        above this value."""
        a, b = self.rho1, self.rho2
        mid = 0.5 * (a + b)
        za = max((z for r, z in self.safe if r == a), default=None)
        zb = max((z for r, z in self.unsafe if r == b), default=None)
        if za is None or zb is None or not za + self.margin < 0 < zb + self.margin:
            return mid
        return min(mid, a - (za + self.margin) * (b - a) / (zb - za))

    @property
    def upper_certified(self) -> float:
        return math.inf if self.witness is None else self.witness.displacement()
