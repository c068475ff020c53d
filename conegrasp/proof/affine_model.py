"""The affine certificate's model of a contact and its numpy re-checks (:mod:`.affine`).

:class:`ContactData` is one contact of a product of pieces in the grasp's normalised frame (its
cone's layout, the first-order change of its wrench and the coefficients of its second-order
error bound); :func:`check_solution` recomputes a target's error bound from (x0, K),
:func:`cone_margin` the robust cone inequality, :func:`target_budget` the combined budget. The
derivations are in the docstring of :mod:`.affine`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..cones.models import ContactType, tangent_frame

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
