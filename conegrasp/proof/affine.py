"""Force-closure of a whole product of pieces: affine force policies (one SOCP per target wrench).

**What is proven.** Let each contact i slide on a flat piece (:mod:`.pieces`): its point is
r_i = c_i + E_i p_i with ‖p_i‖ ≤ s_i, its normal within an angle δ_i of n̄_i. Write its
contact force in the local frame B̄_i = [n̄_i o_i t_i] (and torsion about the normal) as a
vector x_i in its cone K_i (eqs. (16)–(19), with μ = μ0/κ). The wrench of contact i is
G_i(r_i) x_i. The grasp is force-closure at a placement r when its wrench cone is all of R^6,
i.e. when the 12 targets ±e_j are the resultants of forces in the cones up to errors ε_j
with √(Σ_j ε_j²) < 1 (:func:`target_budget`): then the realised points' hull still holds the
origin inside.

We let the forces **adapt to the placement**: x_i(p) = x_i0 + Σ_j K_ij p_j (an affinely
adjustable robust counterpart). On a flat piece the normal is constant and

    G_i(c_i + E_i p_i) x = Ĝ_i x + [0; (E_i p_i) × F_i x],

with Ĝ_i = G_i(c_i) and F_i the force columns of B̄_i. So the resultant

    Σ_i G_i x_i(p) = Σ_i Ĝ_i x_i0                                              (= w_j)
                   + Σ_j (Σ_i Ĝ_i K_ij + [0; [E_j]× F_j x_j0]) p_j               (= 0)
                   + Σ_i [0; (E_i p_i) × F_i Σ_j K_ij p_j]                     (remainder)

where ``[E_j]×`` takes each column e of E_j to the matrix f ↦ e × f. The first two lines
are linear in (x0, K): the first is an equality, the second's residual (‖L_j‖_F s_j, zero when
the policy cancels the first-order change exactly) joins the error bound; the remainder by
Σ_i s_i Σ_j s_j ‖K^f_ij‖_F (K^f the force rows; F_i has orthonormal columns). A normal that
turns on the piece (smooth mesh normals) rotates the cone's frame by R with
‖R − I‖ ≤ η_i = 2 sin(δ_i/2); the wrench then moves by at most η_i (2 + ‖r_i‖) ‖x_i(p)‖, which
is added to the error bound for a force along the normal (FPC, or no friction left) and for
the torsion about it; a friction force is a free vector in space, its wrench does not depend
on the normal, and the cone's turn is covered by shrinking the cone (below). On curved
patches a piece's displacement is 3-D (E_i = I), the same expansion.

The forces must lie in their cones for *every* p: with k^g_i = Σ_j s_j ‖K_ij[g, :]‖ the
largest change of the rows of group g (normal, tangential, torsion), it suffices that

* FPC: x_i0,n − k^n_i ≥ 0;
* PCwF / SFCe: ‖(x_i0,t/μ, x_i0,s/μ_s)‖ ≤ x_i0,n − k^n_i − k^t_i/μ − k^s_i/μ_s
  (the triangle inequality of the cone's norm);
* SFCl: ‖x_i0,t‖/μ + |x_i0,s|/μ_s ≤ x_i0,n − k^n_i − k^t_i/μ − k^s_i/μ_s;

and for a normal that turns by δ_i, the half-angle of the cone is taken smaller by δ_i (a
vector within angle α − δ of n̄ is within α of the turned normal): μ → tan(atan μ − δ) and
μ_s → μ_s·tan(atan μ − δ)/μ.

All of this is a second-order cone program in (x0, K) per target: minimise the error bound
subject to the equalities and the robust cone constraints. The product is **proven** when
the targets' bounds, recomputed in numpy from the solution together with the equality
residuals (:func:`check_solution`), pass :func:`target_budget`. Everything is
computed in the grasp's normalised frame (origin at the planned contacts' centroid, lengths
divided by the grasp's length), where forces and torques are commensurate and the result
is free of the unit and origin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..cones.models import ContactType
from ..solvers.clarabel_ import (CSC, NonnegativeCone, SecondOrderCone, ZeroCone, settings,
                                 status_of)
from ..errors import SolverError
from .affine_model import (SAFETY, ContactData, check_solution, cone_margin,  # noqa: F401
                           repair, target_budget)

#: the unit target wrenches ±e_j
TARGETS = np.concatenate([np.eye(6), -np.eye(6)])

CONE_BUFFER = 1e-9
"""Slack demanded of each robust cone inequality in the program (normalised force units),
so that the solver's feasibility tolerance cannot leave a recomputed margin below 0."""

_SETTINGS = settings(1e-9, max_iter=100)


class _Builder:
    """Rows of Clarabel's A z + s = b, grouped by cone (zero, nonnegative, SOCs)."""

    def __init__(self):
        self.nvar = 0
        self.blocks = []        # (cone kind, dim, rows: list of (dict col->coef, const))

    def var(self, k: int = 1) -> np.ndarray:
        idx = np.arange(self.nvar, self.nvar + k)
        self.nvar += k
        return idx

    def add(self, kind: str, rows):
        """rows: list of (cols, coefs, const) meaning the cone's entry is const + coefs·z."""
        self.blocks.append((kind, rows))

    def build(self):
        order = {"zero": 0, "nn": 1, "soc": 2}
        blocks = sorted(self.blocks, key=lambda b: order[b[0]])
        nrows = sum(len(r) for _, r in blocks)
        A = np.zeros((nrows, self.nvar))
        b = np.zeros(nrows)
        cones = []
        k = 0
        zero = nn = 0
        for kind, rows in blocks:
            for cols, coefs, const in rows:
                np.add.at(A[k], cols, -np.asarray(coefs, float))   # s = b − A z = const + coefs·z
                b[k] = const
                k += 1
            if kind == "zero":
                zero += len(rows)
            elif kind == "nn":
                nn += len(rows)
            else:
                cones.append(len(rows))
        cone_list = []
        if zero:
            cone_list.append(ZeroCone(zero))
        if nn:
            cone_list.append(NonnegativeCone(nn))
        cone_list += [SecondOrderCone(d) for d in cones]
        return A, b, cone_list


@dataclass
class TargetSolution:
    """(x0, K) of one target: ``x0[i]`` (q_i,), ``K[i][j]`` (q_i, d_j) or None."""

    target: np.ndarray
    x0: list
    K: list
    error: float
    ok: bool


@dataclass
class ProductCertificate:
    """The evidence for one product of pieces.

    ``solutions`` holds one :class:`TargetSolution` per target tried (all 12 when proven; the
    first failing one ends the list otherwise). ``error`` is the largest recomputed error
    bound (proven when below ``SAFETY × INRADIUS``); ``blame`` the contact whose piece
    contributes most to it (the one to split next).
    """

    contacts: list
    solutions: list
    proven: bool
    error: float
    blame: int
    status: str = ""


def layout_all(contacts):
    return [c.layout() for c in contacts]


class _Program:
    """The SOCP of one product (see the module docstring), built row by row: the variables
    (x0_i, K_ij), the objective's weights, and the rows of Clarabel's A z + s = b."""

    def __init__(self, contacts):
        self.contacts = contacts
        self.lays = layout_all(contacts)
        self.k = k = len(contacts)
        self.d = d = [c.d for c in contacts]
        self.movable = [j for j in range(k) if d[j] > 0]
        self.s = [c.radius for c in contacts]
        self.B = B = _Builder()
        self.X = [B.var(len(lay[0])) for lay in self.lays]
        self.K = [[B.var(len(self.lays[i][0]) * d[j]).reshape(len(self.lays[i][0]), d[j])
                   if d[j] else None for j in range(k)] for i in range(k)]
        self.objective = {}
        self.eq_rows = self._balance()
        self._first_order()
        for i in range(k):
            self._contact(i)

    def obj(self, idx, w):
        self.objective[int(idx)] = self.objective.get(int(idx), 0.0) + w

    def _gh_row(self, r):
        return np.concatenate([self.lays[i][1][r] for i in range(self.k)])

    def _balance(self):
        """Σ Ĝ_i x0_i = w (the constant is filled per target)."""
        cols = np.concatenate([self.X[i] for i in range(self.k)])
        rows = [[cols, self._gh_row(r), 0.0] for r in range(6)]
        self.B.add("zero", rows)
        return rows

    def _first_order(self):
        """L_j = Σ_i Ĝ_i K_ij + (contact j's own change acting on x0_j): its residual
        r_j ‖L_j‖_F joins the error bound (L_j = 0 cancels the first-order terms exactly)."""
        B, K, X, k = self.B, self.K, self.X, self.k
        for j in self.movable:
            Ms = self.contacts[j].linear_columns(self.lays[j][2], self.lays[j][0])
            lin_rows = []
            for col in range(self.d[j]):
                for r in range(6):
                    cols = [np.concatenate([K[i][j][:, col] for i in range(k)]), X[j]]
                    coefs = [self._gh_row(r), Ms[col][r]]
                    lin_rows.append([np.concatenate(cols), np.concatenate(coefs), 0.0])
            ej = B.var()
            B.add("soc", [[ej, [1.0], 0.0]] + lin_rows)
            self.obj(ej[0], self.contacts[j].radius)

    def _norms(self, i, Dx):
        """Epigraph variables of the force changes at contact i driven by each movable
        contact j: (k^n terms, k^g terms per group, k^f terms) as (variable, weight s_j)."""
        B, lays, X = self.B, self.lays, self.X
        comps, _, _, groups = lays[i]
        f_rows = [r for r, cname in enumerate(comps) if cname != "s"]
        kn_terms, kg_terms, af_terms = [], {gi: [] for gi in range(len(groups))}, []
        for j in self.movable:
            Kij = self.K[i][j]

            def entry(r, col, j=j, Kij=Kij):
                # the cone sees K_ij, and for j = i (world model) K_ii + D(x0_i)
                if j == i and Dx is not None and np.any(Dx[r, col]):
                    return [[Kij[r, col]] + list(X[i]), [1.0] + list(Dx[r, col]), 0.0]
                return [[Kij[r, col]], [1.0], 0.0]
            a = B.var()                                    # a_n ≥ ‖K_ij[n]‖
            B.add("soc", [[a, [1.0], 0.0]] + [entry(0, col) for col in range(self.d[j])])
            kn_terms.append((a[0], self.s[j]))
            for gi, (idx, _) in enumerate(groups):
                g = B.var()
                B.add("soc", [[g, [1.0], 0.0]] + [entry(r, col) for r in idx
                                                   for col in range(self.d[j])])
                kg_terms[gi].append((g[0], self.s[j]))
            af = B.var()
            B.add("soc", [[af, [1.0], 0.0]] + [[[v], [1.0], 0.0] for v in Kij[f_rows].ravel()])
            af_terms.append((af[0], self.s[j]))
        return kn_terms, kg_terms, af_terms

    def _abs_var(self, x):
        """A variable b ≥ |x| (two nonnegative rows)."""
        b = self.B.var()
        self.B.add("nn", [[[b[0], x], [1.0, -1.0], 0.0], [[b[0], x], [1.0, 1.0], 0.0]])
        return b[0]

    def _remainder(self, i, terms, Dx):
        """The second-order remainder of contact i (and its normal's turn) in the objective;
        returns the variable bounding ‖x0_i^f‖ when one is needed (else None)."""
        B, ci, X = self.B, self.contacts[i], self.X
        comps, _, _, groups = self.lays[i]
        kn_terms, kg_terms, af_terms = terms
        f_rows = [r for r, cname in enumerate(comps) if cname != "s"]
        A_kf, A_G, A_ks, A_T = ci.bound_coefficients()
        for v, w in af_terms:
            self.obj(v, (A_kf + A_G) * w)
        bf = None
        if A_G > 0 or (Dx is not None and ci.rho2 > 0):
            bf = B.var()
            B.add("soc", [[bf, [1.0], 0.0]] + [[[X[i][r]], [1.0], 0.0] for r in f_rows])
            if A_G > 0:
                self.obj(bf[0], A_G)
        tor_g = [gi for gi, (idx, _) in enumerate(groups) if comps[idx[0]] == "s"]
        if tor_g and (A_ks > 0 or A_T > 0):
            gi = tor_g[0]
            for v, w in kg_terms[gi]:
                self.obj(v, (A_ks + A_T) * w)
            if A_T > 0:
                self.obj(self._abs_var(X[i][groups[gi][0][0]]), A_T)
        if ci.shrink and ci.eta > 0:
            # the normal turns: a force along the normal (no friction) and the torsion axis
            # move with it; friction forces are covered by the cone's shrink
            if not any(len(idx) == 2 for idx, _ in groups):
                Ci = ci.eta * (1.0 + float(np.linalg.norm(ci.center)) + ci.radius)
                self.obj(X[i][0], Ci)
                for v, w in kn_terms:
                    self.obj(v, Ci * w)
            for gi, (idx, _) in enumerate(groups):
                if comps[idx[0]] == "s":
                    self.obj(self._abs_var(X[i][idx[0]]), ci.eta)
                    for v, w in kg_terms[gi]:
                        self.obj(v, ci.eta * w)
        return bf

    def _contact(self, i):
        """Contact i's robust cone constraint and its error terms: head = x0n − Σ s_j a_n −
        Σ_g f_g Σ s_j a_g − buffer (− the turned force's rest in the world model) ≥ the
        cone's norm of x0's rest."""
        B, ci, X = self.B, self.contacts[i], self.X
        comps, _, Fi, groups = self.lays[i]
        Dx = ci.cone_shift(Fi, comps)
        terms = self._norms(i, Dx)
        kn_terms, kg_terms, af_terms = terms
        bf = self._remainder(i, terms, Dx)
        head_cols = [X[i][0]] + [v for v, _ in kn_terms]
        head_coefs = [1.0] + [-w for _, w in kn_terms]
        if Dx is not None:
            # the turned force's second-order rest: ‖W‖ r k^f + ρ2 (‖x0^f‖ + k^f), times what a
            # unit perturbation can eat of the margin
            fac = ci.cone_extra_factor(groups)
            Wop = float(np.linalg.norm(ci.W, 2))
            for v, w in af_terms:
                head_cols.append(v)
                head_coefs.append(-fac * (Wop * ci.radius + ci.rho2) * w)
            if bf is not None and ci.rho2 > 0:
                head_cols.append(bf[0])
                head_coefs.append(-fac * ci.rho2)
        for gi, (idx, fac) in enumerate(groups):
            head_cols += [v for v, _ in kg_terms[gi]]
            head_coefs += [-fac * w for _, w in kg_terms[gi]]
        if not groups:
            B.add("nn", [[head_cols, head_coefs, -CONE_BUFFER]])
        elif ci.type is ContactType.SFCL and len(groups) == 2:
            extra = []
            for idx, fac in groups:
                if len(idx) == 1:
                    g = self._abs_var(X[i][idx[0]])
                else:
                    g = B.var()[0]
                    B.add("soc", [[[g], [1.0], 0.0]] + [[[X[i][r]], [1.0], 0.0] for r in idx])
                extra.append((g, fac))
            B.add("nn", [[head_cols + [v for v, _ in extra],
                          head_coefs + [-f for _, f in extra], -CONE_BUFFER]])
        else:
            rows = [[head_cols, head_coefs, -CONE_BUFFER]]
            for idx, fac in groups:
                rows += [[[X[i][r]], [fac], 0.0] for r in idx]
            B.add("soc", rows)

    def solution(self, z):
        """(x0, K) of a solution vector, repaired (:func:`repair`)."""
        k = self.k
        x0 = [z[self.X[i]] for i in range(k)]
        Ks = [[None if self.K[i][j] is None else z[self.K[i][j]] for j in range(k)]
              for i in range(k)]
        repair(self.contacts, self.lays, x0, Ks)
        return x0, Ks


def solve_product(contacts: list[ContactData], targets: np.ndarray = TARGETS) -> ProductCertificate:
    """Try to prove force-closure for every placement of one product of pieces: one SOCP per
    target wrench (:class:`_Program`), each answer re-checked by :func:`check_solution`."""
    prog = _Program(contacts)
    A, b_base, cones = prog.B.build()
    nz = len(prog.eq_rows)
    q = np.zeros(prog.B.nvar)
    for kk, w in prog.objective.items():
        q[kk] += w
    Acsc = CSC.from_dense(A)
    P = CSC.empty(prog.B.nvar)
    k, movable = prog.k, prog.movable
    sols = []
    blame = max(movable, key=lambda j: contacts[j].radius) if movable else 0
    status = "proven"
    share = np.zeros(k)
    for w in targets:
        b = b_base.copy()
        b[:nz] = -w                                  # zero rows: −w + Σ Ĝ x0 = 0
        try:
            sol = _new_solver(P, q, Acsc, b, cones).solve()
            st = status_of(sol)
        except SolverError as exc:
            status = f"solver: {exc}"
            sols.append(TargetSolution(w, [], [], math.inf, False))
            break
        if st not in ("Solved", "AlmostSolved"):
            status = f"target infeasible ({st})"
            sols.append(TargetSolution(w, [], [], math.inf, False))
            break
        x0, Ks = prog.solution(np.asarray(sol.x))
        err, parts = check_solution(contacts, prog.lays, w, x0, Ks)
        sols.append(TargetSolution(w, x0, Ks, err, err < 1.0))
        share = np.maximum(share, parts)
        if not err < SAFETY:                         # one axis alone exceeds the budget
            status = f"error bound {err:.3g} >= 1 on one target"
            break
    total = target_budget([s_.target for s_ in sols], [s_.error for s_ in sols])
    proven = len(sols) == len(targets) and total < SAFETY
    if not proven and status == "proven":
        status = f"combined error {total:.3g} >= 1"
    if movable and np.any(share[movable] > 0) and math.isfinite(total):
        blame = movable[int(np.argmax(share[movable]))]
    return ProductCertificate(contacts, sols, proven, total, blame, status)


def _new_solver(P, q, A, b, cones):
    import clarabel
    return clarabel.DefaultSolver(P, q, A, b, cones, _SETTINGS)
