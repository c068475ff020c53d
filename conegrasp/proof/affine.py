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

from ..cones.models import ContactType, tangent_frame
from ..solvers.clarabel_ import (CSC, NonnegativeCone, SecondOrderCone, ZeroCone, settings,
                                 status_of)
from ..errors import SolverError

#: the unit target wrenches ±e_j
TARGETS = np.concatenate([np.eye(6), -np.eye(6)])

SAFETY = 0.999
"""A product is proven when the combined error budget of :func:`target_budget` is below this."""


def target_budget(targets, errors) -> float:
    """√(Σ_j ε_j²) with ε_j = the larger error bound of the targets ±e_j (inf if any is missing).

    Why this proves closure: realise the scaled targets ±e_j/ε_j (by homogeneity each with an
    error ≤ 1). Their hull, the cross-polytope with semi-axes 1/ε_j, holds the ball of radius
    1/√(Σ ε_j²) about the origin; vertices moved by less than that radius still hold the
    origin inside their hull, so the wrench cone of the realised forces is all of R^6 when
    √(Σ ε_j²) < 1.
    """
    T = np.asarray(targets, float).reshape(-1, 6)
    eps = np.full(6, -1.0)
    for t, e in zip(T, errors):
        j = int(np.argmax(np.abs(t)))
        if not (abs(abs(t[j]) - 1.0) == 0 and np.count_nonzero(t) == 1):
            return math.inf
        eps[j] = max(eps[j], e)
    seen = {(int(np.argmax(np.abs(t))), float(np.sign(t[int(np.argmax(np.abs(t)))]))) for t in T}
    if len(seen) != 12 or np.any(eps < 0):
        return math.inf
    return float(math.sqrt(float(np.sum(eps ** 2))))

CONE_BUFFER = 1e-9
"""Slack demanded of each robust cone inequality in the program (normalised force units),
so that the solver's feasibility tolerance cannot leave a recomputed margin below 0."""

_SETTINGS = settings(1e-9, max_iter=100)


@dataclass
class ContactData:
    """One contact of a product, in the normalised frame.

    The contact's point is r(p) = c + E p + e_r with ‖p‖ ≤ ``radius`` and ‖e_r‖ ≤ ½ M2 ‖p‖²
    (flat pieces: E orthonormal, M2 = 0); the minimal rotation R(p) taking the reference
    normal to the normal at r(p) is I + [W p]× + Q with ‖Q‖ ≤ ``rho2`` (flat pieces: W = 0,
    Q = 0). ``shrink``: the normal turns by up to ``delta`` without a linear model (smooth mesh
    normals): the cone is shrunk by δ and a force along the normal or a torsion pays
    η = 2 sin(δ/2) times its size.
    """

    type: ContactType
    mu: float
    mu_s: float
    center: np.ndarray
    normal: np.ndarray
    E: np.ndarray
    radius: float
    eta: float = 0.0
    W: np.ndarray | None = None
    rho2: float = 0.0
    M2: float = 0.0
    shrink: bool = False
    world: bool = False
    N: np.ndarray | None = None
    N2: float = 0.0

    def cone_shift(self, F: np.ndarray, comps) -> np.ndarray | None:
        """World-frame model (``world``): the force is a fixed vector in space and the cone
        turns with the normal, R(p) ≈ I + [W p]×; in the turned frame the force reads
        y = Rᵀ f ≈ f − [W p]× f, so the cone sees K_ii + D(x0) with
        D[r, k] = −F_rᵀ [W_k]× F x0. Returns D's coefficients on x0, shape (q, d, q)."""
        if not self.world or self.W is None or self.d == 0:
            return None
        q = len(comps)
        out = np.zeros((q, self.d, q))
        for k in range(self.d):
            Wk = _cross_mat(self.W[:, k])
            for r, cn in enumerate(comps):
                if cn != "s":
                    out[r, k] = -(F[:, r] @ Wk @ F)
        return out

    def cone_extra_factor(self, groups) -> float:
        """How much a perturbation of norm 1 of the turned force can eat of the cone margin."""
        return 1.0 + sum(f for _, f in groups)

    def layout(self):
        """Active components and the scaled-norm groups: (comps, Ĝ (6, q), F (3, q), groups).

        comps : list of 'n', 'o', 't', 's'; groups: list of (indices, factor) of the
        tangential and torsion groups, factor = 1/μ or 1/μ_s (after the normal's turn).
        """
        n = self.normal
        o, t = tangent_frame(n)
        c = self.center
        mu, mus = self.mu, self.mu_s
        if self.shrink and self.eta > 0 and mu > 0:     # shrink the cone by the normal's turn
            delta = 2.0 * math.asin(min(1.0, 0.5 * self.eta))
            ang = math.atan(mu) - delta
            mu_eff = math.tan(ang) if ang > 0 else 0.0
            if self.type is ContactType.SFCL:      # ‖f_t‖/μ + |τ|/μ_s ≤ f_n in the turned frame
                mus = mus * max(0.0, math.cos(delta) - math.sin(delta) / mu)
            else:                                  # SFCe: the 4-D cone (f, τμ/μ_s) turns by δ
                mus = mus * (mu_eff / mu)
            mu = mu_eff
        comps, cols, fcols = ["n"], [np.concatenate([n, np.cross(c, n)])], [n]
        groups = []
        friction = self.type is not ContactType.FPC and mu > 0
        if friction:
            comps += ["o", "t"]
            cols += [np.concatenate([o, np.cross(c, o)]), np.concatenate([t, np.cross(c, t)])]
            fcols += [o, t]
            groups.append(([1, 2], 1.0 / mu))
        if self.type.is_soft and mus > 0:
            comps.append("s")
            cols.append(np.concatenate([np.zeros(3), n]))
            fcols.append(np.zeros(3))
            groups.append(([len(comps) - 1], 1.0 / mus))
        return comps, np.stack(cols, axis=1), np.stack(fcols, axis=1), groups

    @property
    def d(self) -> int:
        return 0 if self.radius <= 0 else self.E.shape[1]

    def linear_columns(self, F: np.ndarray, comps) -> list:
        """The first-order change of this contact's wrench per unit p_k, as (6, q) matrices
        acting on x0: the lever (E_k × f0) and, with a rotation model, the turn of the force
        and of the torsion axis (W_k × ...)."""
        out = []
        c = self.center
        tor = np.zeros((3, len(comps)))
        for r, cn in enumerate(comps):
            if cn == "s":
                tor[:, r] = self.normal
        for k in range(self.d):
            M = np.zeros((6, len(comps)))
            M[3:] = _cross_mat(self.E[:, k]) @ F
            if self.world:
                if self.N is not None:                 # the torsion axis turns with n
                    M[3:] += np.outer(self.N[:, k], tor.any(axis=0).astype(float))
            elif self.W is not None:
                Wk = _cross_mat(self.W[:, k])
                M[:3] += Wk @ F
                M[3:] += _cross_mat(c) @ Wk @ F + Wk @ tor
            out.append(M)
        return out

    def bound_coefficients(self):
        """Coefficients (A_kf, A_G, A_ks, A_T) of this contact's second-order error bound
        e_i ≤ A_kf k^f + A_G G + A_ks k^s + A_T T, with k^f = Σ_j r_j ‖K^f_ij‖ (force change),
        G = ‖x0^f‖ + k^f, k^s = Σ_j r_j |K^s_ij| and T = |x0^s| + k^s (see the module
        docstring)."""
        r = self.radius
        cn = float(np.linalg.norm(self.center))
        Eop = float(np.linalg.norm(self.E, 2)) if self.d else 0.0
        if self.world:
            # wrench: the lever (E p) × (F K p), the point's remainder ½ M2 r² × force, the
            # torsion axis' change N p (linear in L_j) times the torsion change, its remainder
            Nop = float(np.linalg.norm(self.N, 2)) if (self.N is not None and self.d) else 0.0
            return Eop * r, 0.5 * self.M2 * r * r, Nop * r, 0.5 * self.N2 * r * r
        Wop = float(np.linalg.norm(self.W, 2)) if (self.W is not None and self.d) else 0.0
        q2 = self.rho2
        A_kf = (1 + cn) * Wop * r + Eop * r
        A_G = (1 + cn) * q2 + Eop * r * (Wop * r + q2) + 0.5 * self.M2 * r * r
        return A_kf, A_G, Wop * r, q2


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


def solve_product(contacts: list[ContactData], targets: np.ndarray = TARGETS) -> ProductCertificate:
    """Try to prove force-closure for every placement of one product of pieces."""
    lays = layout_all(contacts)
    k = len(contacts)
    d = [c.d for c in contacts]
    movable = [j for j in range(k) if d[j] > 0]
    B = _Builder()
    X = [B.var(len(lay[0])) for lay in lays]
    K = [[B.var(len(lays[i][0]) * d[j]).reshape(len(lays[i][0]), d[j]) if d[j] else None
          for j in range(k)] for i in range(k)]
    # equalities: Σ Ĝ_i x0_i = w (const filled per target); linear terms vanish
    eq_rows = []
    for r in range(6):
        cols = np.concatenate([X[i] for i in range(k)])
        coefs = np.concatenate([lays[i][1][r] for i in range(k)])
        eq_rows.append([cols, coefs, 0.0])
    B.add("zero", eq_rows)
    objective = {}

    def obj(idx, w):
        objective[int(idx)] = objective.get(int(idx), 0.0) + w

    # the first-order terms L_j = Σ_i Ĝ_i K_ij + (contact j's own change acting on x0_j);
    # their residual r_j ‖L_j‖_F joins the error bound (L_j = 0 cancels them exactly)
    for j in movable:
        Ms = contacts[j].linear_columns(lays[j][2], lays[j][0])
        lin_rows = []
        for col in range(d[j]):
            for r in range(6):
                cols = [np.concatenate([K[i][j][:, col] for i in range(k)]), X[j]]
                coefs = [np.concatenate([lays[i][1][r] for i in range(k)]), Ms[col][r]]
                lin_rows.append([np.concatenate(cols), np.concatenate(coefs), 0.0])
        ej = B.var()
        B.add("soc", [[ej, [1.0], 0.0]] + lin_rows)
        obj(ej[0], contacts[j].radius)
    # norm auxiliaries and robust cone constraints

    for i in range(k):
        comps, Gh, Fi, groups = lays[i]
        ci = contacts[i]
        s = [contacts[j].radius for j in range(k)]
        kn_terms, kg_terms = [], {gi: [] for gi in range(len(groups))}
        af_terms = []
        f_rows = [r for r, cname in enumerate(comps) if cname != "s"]
        Dx = ci.cone_shift(Fi, comps)
        for j in movable:
            Kij = K[i][j]

            def entry(r, col, j=j, Kij=Kij):
                # the cone sees K_ij, and for j = i (world model) K_ii + D(x0_i)
                if j == i and Dx is not None and np.any(Dx[r, col]):
                    return [[Kij[r, col]] + list(X[i]), [1.0] + list(Dx[r, col]), 0.0]
                return [[Kij[r, col]], [1.0], 0.0]
            # a_n ≥ ‖K_ij[n]‖
            a = B.var()
            B.add("soc", [[a, [1.0], 0.0]] + [entry(0, col) for col in range(d[j])])
            kn_terms.append((a[0], s[j]))
            for gi, (idx, _) in enumerate(groups):
                g = B.var()
                B.add("soc", [[g, [1.0], 0.0]] + [entry(r, col) for r in idx
                                                   for col in range(d[j])])
                kg_terms[gi].append((g[0], s[j]))
            af = B.var()
            B.add("soc", [[af, [1.0], 0.0]] + [[[v], [1.0], 0.0] for v in Kij[f_rows].ravel()])
            af_terms.append((af[0], s[j]))
        A_kf, A_G, A_ks, A_T = ci.bound_coefficients()
        for v, w in af_terms:
            obj(v, (A_kf + A_G) * w)
        bf = None
        if A_G > 0 or (Dx is not None and ci.rho2 > 0):
            bf = B.var()
            B.add("soc", [[bf, [1.0], 0.0]] + [[[X[i][r]], [1.0], 0.0] for r in f_rows])
            if A_G > 0:
                obj(bf[0], A_G)
        tor_g = [gi for gi, (idx, _) in enumerate(groups) if comps[idx[0]] == "s"]
        if tor_g and (A_ks > 0 or A_T > 0):
            gi = tor_g[0]
            for v, w in kg_terms[gi]:
                obj(v, (A_ks + A_T) * w)
            if A_T > 0:
                bt = B.var()
                ti = groups[gi][0][0]
                B.add("nn", [[[bt[0], X[i][ti]], [1.0, -1.0], 0.0],
                             [[bt[0], X[i][ti]], [1.0, 1.0], 0.0]])
                obj(bt[0], A_T)
        if ci.shrink and ci.eta > 0:
            # the normal turns: a force along the normal (no friction) and the torsion axis
            # move with it; friction forces are covered by the cone's shrink
            has_t = any(len(idx) == 2 for idx, _ in groups)
            if not has_t:
                Ci = ci.eta * (1.0 + float(np.linalg.norm(ci.center)) + ci.radius)
                obj(X[i][0], Ci)
                for v, w in kn_terms:
                    obj(v, Ci * w)
            for gi, (idx, _) in enumerate(groups):
                if comps[idx[0]] == "s":
                    bt = B.var()
                    B.add("nn", [[[bt[0], X[i][idx[0]]], [1.0, -1.0], 0.0],
                                 [[bt[0], X[i][idx[0]]], [1.0, 1.0], 0.0]])
                    obj(bt[0], ci.eta)
                    for v, w in kg_terms[gi]:
                        obj(v, ci.eta * w)
        # robust cone constraint: head = x0n − Σ s_j a_n − Σ_g f_g Σ s_j a_g − buffer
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
                g = B.var()
                if len(idx) == 1:
                    B.add("nn", [[[g[0], X[i][idx[0]]], [1.0, -1.0], 0.0],
                                 [[g[0], X[i][idx[0]]], [1.0, 1.0], 0.0]])
                else:
                    B.add("soc", [[g, [1.0], 0.0]] + [[[X[i][r]], [1.0], 0.0] for r in idx])
                extra.append((g[0], fac))
            B.add("nn", [[head_cols + [v for v, _ in extra],
                          head_coefs + [-f for _, f in extra], -CONE_BUFFER]])
        else:
            rows = [[head_cols, head_coefs, -CONE_BUFFER]]
            for idx, fac in groups:
                rows += [[[X[i][r]], [fac], 0.0] for r in idx]
            B.add("soc", rows)
    A, b_base, cones = B.build()
    nz = len(eq_rows)
    q = np.zeros(B.nvar)
    for kk, w in objective.items():
        q[kk] += w
    Acsc = CSC.from_dense(A)
    P = CSC.empty(B.nvar)
    sols = []
    blame = max(movable, key=lambda j: contacts[j].radius) if movable else 0
    status = "proven"
    share = np.zeros(k)
    for w in targets:
        b = b_base.copy()
        b[:nz] = -w                                  # zero rows: −w + Σ Ĝ x0 = 0
        try:
            solver = _new_solver(P, q, Acsc, b, cones)
            sol = solver.solve()
            st = status_of(sol)
        except SolverError as exc:
            status = f"solver: {exc}"
            sols.append(TargetSolution(w, [], [], math.inf, False))
            break
        if st not in ("Solved", "AlmostSolved"):
            status = f"target infeasible ({st})"
            sols.append(TargetSolution(w, [], [], math.inf, False))
            break
        z = np.asarray(sol.x)
        x0 = [z[X[i]] for i in range(k)]
        Ks = [[None if K[i][j] is None else z[K[i][j]] for j in range(k)] for i in range(k)]
        repair(contacts, lays, x0, Ks)
        err, parts = check_solution(contacts, lays, w, x0, Ks)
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


def _cross_mat(e):
    return np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]])


def cone_margin(ci, lay, x0_i, K_i, s, d, i=None):
    """The robust cone inequality of one contact, recomputed: (margin ≥ 0 needed, k^n, [k^g]).

    ``i``: the contact's own index (the world model's turned cone shifts K_ii)."""
    comps, Gh, Fi, groups = lay
    k = len(d)
    Dx = ci.cone_shift(Fi, comps) if i is not None else None
    Kc = list(K_i)
    extra = 0.0
    if Dx is not None:
        Kc[i] = K_i[i] + np.einsum("rcq,q->rc", Dx, x0_i)
        f_rows = [r for r, cn in enumerate(comps) if cn != "s"]
        kf = sum(s[j] * float(np.linalg.norm(K_i[j][f_rows])) for j in range(k) if d[j])
        G = float(np.linalg.norm(x0_i[f_rows])) + kf
        extra = ci.cone_extra_factor(groups) * (float(np.linalg.norm(ci.W, 2)) * ci.radius * kf
                                                + ci.rho2 * G)
    kn = sum(s[j] * float(np.linalg.norm(Kc[j][0])) for j in range(k) if d[j])
    kg = [sum(s[j] * float(np.linalg.norm(Kc[j][idx])) for j in range(k) if d[j])
          for idx, _ in groups]
    head = float(x0_i[0]) - kn - sum(f * g for (idx, f), g in zip(groups, kg)) - extra
    if not groups:
        margin = head
    elif ci.type is ContactType.SFCL and len(groups) == 2:
        margin = head - sum(f * float(np.linalg.norm(x0_i[idx])) for idx, f in groups)
    else:
        v = np.concatenate([f * x0_i[idx] for idx, f in groups])
        margin = head - float(np.linalg.norm(v))
    return margin, kn, kg


def repair(contacts, lays, x0, K) -> None:
    """Raise each contact's nominal normal force by what a solver's round-off left its robust
    cone inequality short (in place). The margin grows one for one with the normal force; the
    change of the resultant is counted in the error bound by :func:`check_solution`."""
    d = [c.d for c in contacts]
    s = np.array([c.radius for c in contacts])
    for i, ci in enumerate(contacts):
        m = cone_margin(ci, lays[i], x0[i], K[i], s, d, i)[0]
        if m < 0:
            x0[i] = x0[i].copy()
            x0[i][0] += -m * (1 + 1e-9) + 1e-15 * max(1.0, abs(float(x0[i][0])))


def check_solution(contacts, lays, w, x0, K) -> tuple[float, np.ndarray]:
    """The error bound of one target's (x0, K), recomputed in numpy (inf if a cone fails).

    Returns the total bound (second-order remainder, normal turn, residuals of the resultant
    and of the first-order terms) and each contact's share (to choose the piece to split).
    """
    k = len(contacts)
    d = [c.d for c in contacts]
    s = np.array([c.radius for c in contacts])
    res = np.zeros(6)
    for i in range(k):
        res += lays[i][1] @ x0[i]
    total = float(np.linalg.norm(res - w))
    parts = np.zeros(k)
    for j in range(k):
        if d[j] == 0:
            continue
        Ms = contacts[j].linear_columns(lays[j][2], lays[j][0])
        L = np.zeros((6, d[j]))
        for i in range(k):
            L += lays[i][1] @ K[i][j]
        for col in range(d[j]):
            L[:, col] += Ms[col] @ x0[j]
        lin = s[j] * float(np.linalg.norm(L))
        total += lin
        parts[j] += lin
    for i in range(k):
        comps, Gh, Fi, groups = lays[i]
        ci = contacts[i]
        f_rows = [r for r, cn in enumerate(comps) if cn != "s"]
        margin, kn, kg = cone_margin(ci, lays[i], x0[i], K[i], s, d, i)
        if not margin >= 0:
            return math.inf, np.where(np.arange(k) == i, 1.0, 0.0)
        kf = sum(s[j] * float(np.linalg.norm(K[i][j][f_rows])) for j in range(k) if d[j])
        G = float(np.linalg.norm(x0[i][f_rows])) + kf
        tor = [gi for gi, (idx, _) in enumerate(groups) if comps[idx[0]] == "s"]
        ks = kg[tor[0]] if tor else 0.0
        T = (abs(float(x0[i][groups[tor[0]][0][0]])) + ks) if tor else 0.0
        A_kf, A_G, A_ks, A_T = ci.bound_coefficients()
        rem = A_kf * kf + A_G * G + A_ks * ks + A_T * T
        turn = 0.0
        if ci.shrink and ci.eta > 0:
            if not any(len(idx) == 2 for idx, _ in groups):     # force along the normal
                turn += ci.eta * (1.0 + float(np.linalg.norm(ci.center)) + ci.radius) * \
                    (abs(float(x0[i][0])) + kn)
            if tor:                                            # torsion about the normal
                turn += ci.eta * T
        parts[i] += rem + turn
        total += rem + turn
        # the displacement of each contact drives the force changes at the others
        for j in range(k):
            if d[j]:
                parts[j] += A_kf * s[j] * float(np.linalg.norm(K[i][j][f_rows]))
    return total, parts
