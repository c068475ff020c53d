"""Conic form of the contact cones, shared by the Clarabel and cvxpy backends.

Contact forces are written in *scaled* variables so that every friction cone
becomes a standard second-order (or non-negative) cone, whatever μ is:

* FPC  : x = [f_n]                        f_n ≥ 0
* PCwF : x = [f_n, g_o, g_t]              ‖(g_o, g_t)‖ ≤ f_n,            f_o,t = μ g_o,t
* SFCe : x = [f_n, g_o, g_t, g_s]         ‖(g_o, g_t, g_s)‖ ≤ f_n,       f_s = μ_s g_s
* SFCl : x = [f_n, g_o, g_t, g_s, a, b]   ‖(g_o, g_t)‖ ≤ a, |g_s| ≤ b, a + b ≤ f_n

The wrench is w = Ĝ x with the *scaled grasp matrix* Ĝ whose tangential
columns are multiplied by μ and torsional columns by μ_s. The same Ĝ gives the
scaled functional movement Ĝᵀu = [d_n, μd_o, μd_t, μ_s d_s], in which the dual
cones (36)-(39) are again standard cones. μ = 0 (the frictionless limit
κ → ∞) simply zeroes the tangential columns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .contacts import ContactType, grasp_block, tangent_frame
from .grasp import Grasp

#: number of scaled variables per contact type
NVARS = {ContactType.FPC: 1, ContactType.PCWF: 3, ContactType.SFCE: 4, ContactType.SFCL: 6}


@dataclass(frozen=True)
class Layout:
    """Where each contact's scaled variables live in the vector x.

    Attributes
    ----------
    types : tuple of ContactType
    offsets : (m,) int
        Start of each contact's block in x.
    n : int
        Length of x for one force vector.
    normal_index : (m,) int
        Index of f_n of each contact.
    """

    types: tuple
    offsets: tuple
    n: int

    @classmethod
    def of(cls, types) -> "Layout":
        offsets, k = [], 0
        for t in types:
            offsets.append(k)
            k += NVARS[t]
        return cls(tuple(types), tuple(offsets), k)

    @property
    def normal_index(self) -> np.ndarray:
        return np.array(self.offsets, dtype=int)

    def scaled_matrix(self, positions: np.ndarray, normals: np.ndarray, frames,
                      mu: np.ndarray, mu_s: np.ndarray) -> np.ndarray:
        """(6, n) float: the scaled grasp matrix Ĝ."""
        G = np.zeros((6, self.n))
        for i, t in enumerate(self.types):
            o, tt = frames[i]
            B = grasp_block(t, positions[i], normals[i], o, tt)
            k = self.offsets[i]
            G[:, k] = B[:, 0]
            if t.has_friction:
                G[:, k + 1:k + 3] = mu[i] * B[:, 1:3]
            if t.is_soft:
                G[:, k + 3] = mu_s[i] * B[:, 3]
        return G

    def unscale(self, x: np.ndarray, mu: np.ndarray, mu_s: np.ndarray) -> list[np.ndarray]:
        """Physical contact forces f_i (length q_i each) from scaled x."""
        out = []
        for i, t in enumerate(self.types):
            k = self.offsets[i]
            if t is ContactType.FPC:
                out.append(np.array([x[k]]))
            elif t is ContactType.PCWF:
                out.append(np.array([x[k], mu[i] * x[k + 1], mu[i] * x[k + 2]]))
            else:
                out.append(np.array([x[k], mu[i] * x[k + 1], mu[i] * x[k + 2], mu_s[i] * x[k + 3]]))
        return out

    def cone_rows(self):
        """Constraint rows making x feasible, in Clarabel's s = b - A x form.

        Returns
        -------
        nonneg : list of (n,) rows
            Each row r means r·x ≥ 0.
        socs : list of list of int
            Each list of indices [i0, i1, ...] means x[i0] ≥ ‖x[i1:]‖.
        """
        nonneg, socs = [], []
        for i, t in enumerate(self.types):
            k = self.offsets[i]
            if t is ContactType.FPC:
                r = np.zeros(self.n); r[k] = 1.0
                nonneg.append(r)
            elif t in (ContactType.PCWF, ContactType.SFCE):
                socs.append(list(range(k, k + NVARS[t])))
            else:  # SFCl: (a, g_o, g_t) in SOC, b ± g_s ≥ 0, f_n - a - b ≥ 0
                socs.append([k + 4, k + 1, k + 2])
                for sign in (1.0, -1.0):
                    r = np.zeros(self.n); r[k + 5] = 1.0; r[k + 3] = sign
                    nonneg.append(r)
                r = np.zeros(self.n); r[k] = 1.0; r[k + 4] = -1.0; r[k + 5] = -1.0
                nonneg.append(r)
        return nonneg, socs


def layout_of(grasp: Grasp) -> Layout:
    return Layout.of(grasp.types)


def scaled_matrix(grasp: Grasp, kappa: float, positions=None, normals=None) -> np.ndarray:
    """Ĝ of a grasp (optionally at other positions/normals) with friction after κ."""
    mu, mu_s = grasp.friction(kappa)
    P = grasp.positions if positions is None else positions
    N = grasp.normals if normals is None else normals
    frames = [tangent_frame(n) for n in N]
    return layout_of(grasp).scaled_matrix(P, N, frames, mu, mu_s)
