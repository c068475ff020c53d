"""How the local bracket search of Algorithm 2 places its probes: the paper's bisection and
the secant search (:data:`STRATEGIES`, by the name of ``solve_problem2``'s ``root``).

A strategy sees the running search (:class:`~conegrasp.problem2.local.LocalSearch`): its
bracket ``br``, the answer at ρ = 0 ``r0``, the probes in a row that moved neither end
``stale``, and ``run(rho, probe=...)``, which evaluates ζ*(ρ) and adds the answer to the
bracket and to the table of loops.
"""

from __future__ import annotations

#: root finders of Algorithm 2: the local strategies below and ``certified``, the proven
#: bracket by SCIP sign decisions (:func:`conegrasp.problem2.global_.solve_problem2_global`)
ROOTS = ("bisection", "secant", "certified")

#: the secant search probes below ρ^U before evaluating it while the secant through the answers
#: below puts the root under this fraction of ρ^U
DEFER_UPPER = 0.8


class Bisection:
    """The paper's Algorithm 2: a probe at the middle of the bracket; ρ^S its midpoint."""

    name = "bisection"

    def __init__(self, eps_rho: float):
        self.eps_rho = eps_rho

    def before_upper(self, search) -> None:
        """Nothing to probe before ρ^U."""

    def step(self, search) -> None:
        br = search.br
        search.run(0.5 * (br.rho1 + br.rho2))

    def rho_s(self, br) -> float:
        return 0.5 * (br.rho1 + br.rho2)


class Secant:
    """One probe at a time, 0.45 ε_ρ below an estimate of the root from straight lines
    through the answers on either side (:meth:`~conegrasp.problem2.bracket.Bracket.estimate`),
    so that the next probe, 0.9 ε_ρ above, closes the bracket; a bisection step where the
    lines disagree or after two misses. ρ^S: :meth:`~conegrasp.problem2.bracket.Bracket.crossing`.
    """

    name = "secant"

    def __init__(self, eps_rho: float):
        self.eps_rho = eps_rho
        self.w = 0.45 * eps_rho
        self.misses = 0     # probes in a row whose answer fell on the other side of the estimate

    def before_upper(self, search) -> None:
        """Answers from below ρ^U at hand (a smaller ρ^U's run): while their secant puts the
        root well inside, probe there first; ρ^U is evaluated only if no probe is unsafe."""
        br, w, z0 = search.br, self.w, search.r0.zeta_star
        rho_upper = br.rho_upper
        s = br.extrapolate(z0)
        while s is not None and s < DEFER_UPPER * rho_upper and len(br.left()) >= 2:
            rho = max(s - w, br.rho1 + 2 * w)
            if rho >= rho_upper - 2 * w:
                break
            if not br.is_safe(search.run(rho, probe=True)):
                break
            s = br.extrapolate(z0)

    def step(self, search) -> None:
        # one probe at a time, placed by the estimate of the root (re-estimated after each
        # answer): 0.45 ε below it, so that the next probe, 0.9 ε above, closes the
        # bracket; a probe within 0.9 ε of an end of the bracket sits exactly 0.9 ε from
        # it (its answer either way leaves a bracket of width ≤ ε or moves that end).
        # Two misses in a row (the answer on the other side of the estimate) or no
        # estimate: a bisection step
        br, w = search.br, self.w
        rho1, rho2 = br.rho1, br.rho2
        s = br.estimate(search.r0.zeta_star, tuple(search.stale)) if self.misses < 2 else None
        if s is None:
            rho, self.misses = 0.5 * (rho1 + rho2), 0
        elif rho2 - rho1 <= 4 * w:
            rho = rho1 + 2 * w if s - rho1 <= rho2 - s else rho2 - 2 * w
        else:
            rho = min(max(s - w, rho1 + 2 * w), rho2 - 2 * w)
        res = search.run(rho, probe=True)
        if s is not None:
            hit = br.is_safe(res) == (rho <= s)
            self.misses = 0 if hit or br.rho2 - br.rho1 <= self.eps_rho else self.misses + 1

    def rho_s(self, br) -> float:
        return br.crossing()


#: the local strategies by name
STRATEGIES = {"bisection": Bisection, "secant": Secant}
