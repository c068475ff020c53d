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
from functools import cached_property

import numpy as np

from ..numerics import cross

from .kernels import compiled, kernel, pure
from .models import TYPE_CODES, ContactType, frame, grasp_block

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

    # -- vectorised hot path (used by the oracle) ----------------------------
    @cached_property
    def index(self) -> "LayoutIndex":
        """Index arrays of this layout, computed once (see :class:`LayoutIndex`)."""
        return LayoutIndex.of(self.types, self.offsets)

    def matrices(self, positions: np.ndarray, normals: np.ndarray, mu: np.ndarray,
                 mu_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The grasp matrix G (3)-(5) and the scaled Ĝ in one vectorised pass.

        The tangents are those of :func:`conegrasp.cones.models.tangent_frame`, so
        G equals :meth:`conegrasp.grasp.Grasp.grasp_matrix` (to round-off).

        Parameters
        ----------
        positions, normals : (m, 3) float
            Contact points and unit inward normals.
        mu, mu_s : (m,) float
            Effective friction (after κ, eq. (10)).

        Returns
        -------
        G : (6, q) float
        Gh : (6, n) float
        """
        ix = self.index
        P = np.asarray(positions, dtype=float)
        N = np.asarray(normals, dtype=float)
        O, T = tangent_frames(N)
        G = np.zeros((6, ix.q))
        G[:3, ix.qn] = N.T
        G[3:, ix.qn] = cross_rows(P, N).T
        fr = ix.fric
        if fr.size:
            Pf = P[fr]
            G[:3, ix.qo] = O[fr].T
            G[3:, ix.qo] = cross_rows(Pf, O[fr]).T
            G[:3, ix.qt] = T[fr].T
            G[3:, ix.qt] = cross_rows(Pf, T[fr]).T
        if ix.soft.size:
            G[3:, ix.qs] = N[ix.soft].T
        Gh = np.zeros((6, self.n))
        Gh[:, ix.x_of_q] = G * ix.column_scale(mu, mu_s)
        return G, Gh

    def margins_scaled(self, Gh: np.ndarray, U: np.ndarray) -> np.ndarray:
        """ζ_i for one or many twists, from the scaled movement Ĝᵀu.

        Ĝᵀu = [d_n, μd_o, μd_t, μ_s d_s] per contact, so (Algorithm 1, step 2)
        ζ_i = d_n − ‖(μd_o, μd_t)‖ (PCwF), d_n − ‖(μd_o, μd_t, μ_s d_s)‖ (SFCe),
        d_n − max(‖(μd_o, μd_t)‖, μ_s|d_s|) (SFCl), d_n (FPC); the same values as
        :func:`conegrasp.cones.models.margins`.

        Parameters
        ----------
        Gh : (6, n) float
        U : (6,) or (k, 6) float
            Twists (not normalised here).

        Returns
        -------
        (m,) or (k, m) float
        """
        U = np.asarray(U, dtype=float)
        D = np.atleast_2d(U) @ Gh
        t = self.uniform
        if t is not None:      # one block layout for every contact: reshape, no gathers
            V = D.reshape(len(D), len(self.types), NVARS[t])
            if t is ContactType.FPC:
                Z = V[:, :, 0].copy()
            else:
                pen = np.hypot(V[:, :, 1], V[:, :, 2])
                Z = V[:, :, 0] - (np.hypot(pen, V[:, :, 3]) if t is ContactType.SFCE else pen)
        else:
            Z = self._margins_gathered(D)
        return Z[0] if U.ndim == 1 else Z

    @cached_property
    def uniform(self):
        """The contact type if every contact has the same one, with its variables in one
        block [f_n, f_o, f_t, f_s] (FPC, PCwF, SFCe; SFCl's block holds auxiliary variables),
        else None."""
        t = self.types[0] if self.types else None
        if t is None or t is ContactType.SFCL or any(k is not t for k in self.types):
            return None
        return t

    def _margins_gathered(self, D: np.ndarray) -> np.ndarray:
        """(k, m) ζ_i from scaled movements D (k, n), any layout (index gathers)."""
        ix = self.index
        Z = D[:, ix.xn].copy()
        if ix.fric.size:
            tang = np.hypot(D[:, ix.xo], D[:, ix.xt])
            pen = tang
            if ix.soft.size:
                pen = tang.copy()
                ds = D[:, ix.xs]
                pen[:, ix.soft_in_fric_e] = np.hypot(tang[:, ix.soft_in_fric_e], ds[:, ix.e_in_soft])
                pen[:, ix.soft_in_fric_l] = np.maximum(tang[:, ix.soft_in_fric_l],
                                                       np.abs(ds[:, ix.l_in_soft]))
            Z[:, ix.fric] -= pen
        return Z

    def forces_from_scaled(self, X: np.ndarray, mu: np.ndarray, mu_s: np.ndarray) -> np.ndarray:
        """Physical forces (…, q) from scaled variables (…, n); vectorised :meth:`unscale`."""
        ix = self.index
        return np.asarray(X)[..., ix.x_of_q] * ix.column_scale(mu, mu_s)


cross_rows = cross
"""Row-wise cross product of (m, 3) arrays (:func:`conegrasp.numerics.cross`)."""


def tangent_frames(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`conegrasp.cones.models.tangent_frame` row by row: (m, 3) normals → O, T (m, 3)."""
    N = np.asarray(normals, dtype=float).reshape(-1, 3)
    if compiled():
        return frames_of(np.ascontiguousarray(N))
    F = np.array([pure(frame)(nx, ny, nz) for nx, ny, nz in N.tolist()]).reshape(-1, 6)
    return F[:, :3].copy(), F[:, 3:].copy()


@kernel
def frames_of(N):
    """(O, T): :func:`~conegrasp.cones.models.frame` of each row of N (m, 3)."""
    m = len(N)
    O = np.empty((m, 3))
    T = np.empty((m, 3))
    for i in range(m):
        O[i, 0], O[i, 1], O[i, 2], T[i, 0], T[i, 1], T[i, 2] = frame(N[i][0], N[i][1], N[i][2])
    return O, T


@dataclass(frozen=True)
class LayoutIndex:
    """Index arrays of a layout, for vectorised assembly.

    Attributes
    ----------
    q : int
        Number of physical force components (columns of G).
    qn, qo, qt, qs : int arrays
        Columns of G holding n-, o-, t- and torsion columns (qo, qt for the
        frictional contacts ``fric``; qs for the soft contacts ``soft``).
    xn, xo, xt, xs : int arrays
        The same columns in Ĝ / the scaled variables x.
    x_of_q : (q,) int
        Column of Ĝ of each column of G.
    fric, soft : int arrays
        Contacts with friction / soft contacts.
    """

    q: int
    qn: np.ndarray
    qo: np.ndarray
    qt: np.ndarray
    qs: np.ndarray
    xn: np.ndarray
    xo: np.ndarray
    xt: np.ndarray
    xs: np.ndarray
    x_of_q: np.ndarray
    fric: np.ndarray
    soft: np.ndarray
    soft_in_fric_e: np.ndarray
    soft_in_fric_l: np.ndarray
    e_in_soft: np.ndarray
    l_in_soft: np.ndarray

    @classmethod
    def of(cls, types, offsets) -> "LayoutIndex":
        qn, qo, qt, qs, xn, xo, xt, xs, x_of_q = ([] for _ in range(9))
        fric, soft, se, sl, e_s, l_s = [], [], [], [], [], []
        qk = 0
        for i, (t, k) in enumerate(zip(types, offsets)):
            qn.append(qk); xn.append(k); x_of_q.append(k)
            if t.has_friction:
                if t.is_soft:
                    (se if t is ContactType.SFCE else sl).append(len(fric))
                    (e_s if t is ContactType.SFCE else l_s).append(len(soft))
                    soft.append(i)
                    qs.append(qk + 3); xs.append(k + 3)
                fric.append(i)
                qo.append(qk + 1); qt.append(qk + 2); xo.append(k + 1); xt.append(k + 2)
                x_of_q += [k + 1, k + 2] + ([k + 3] if t.is_soft else [])
            qk += t.q
        a = lambda v: np.array(v, dtype=int)  # noqa: E731
        return cls(qk, a(qn), a(qo), a(qt), a(qs), a(xn), a(xo), a(xt), a(xs), a(x_of_q),
                   a(fric), a(soft), a(se), a(sl), a(e_s), a(l_s))

    def column_scale(self, mu: np.ndarray, mu_s: np.ndarray) -> np.ndarray:
        """(q,) float: 1 on normal columns, μ_i on tangential, μ_si on torsional ones."""
        s = np.ones(self.q)
        mu = np.asarray(mu, dtype=float)
        s[self.qo] = mu[self.fric]
        s[self.qt] = mu[self.fric]
        s[self.qs] = np.asarray(mu_s, dtype=float)[self.soft]
        return s


_LAYOUTS: dict = {}


def layout_of(grasp) -> Layout:
    """The (shared, immutable) layout of a grasp's contact types.

    ``grasp`` is a :class:`conegrasp.grasp.Grasp` (anything with ``types``; the cones
    layer does not import the grasp layer above it)."""
    types = grasp.types
    lay = _LAYOUTS.get(types)
    if lay is None:
        lay = _LAYOUTS[types] = Layout.of(types)
    return lay


#: up to this many contacts, :func:`scaled_matrix` builds Ĝ on Python floats
#: (:func:`scaled_small`): the searches rebuild it for every placement of a few contacts,
#: where the vectorised :meth:`Layout.matrices` is mostly numpy's per-call cost
SMALL_GRASP = 4


def small_layout(layout: Layout) -> bool:
    """Does :func:`scaled_small` take this layout (at most SMALL_GRASP contacts, no SFCl)?"""
    return len(layout.types) <= SMALL_GRASP and ContactType.SFCL not in layout.types


def scaled_small(layout: Layout, P: np.ndarray, N: np.ndarray, mu, mu_s) -> np.ndarray:
    """Ĝ of a few FPC/PCwF/SFCe contacts (:func:`small_matrix`, compiled or on Python floats):
    the same columns as :meth:`Layout.matrices`, to round-off."""
    m = len(layout.types)
    codes = _CODES.get(layout.types)
    if codes is None:
        codes = _CODES[layout.types] = np.array([TYPE_CODES[t] for t in layout.types], np.int64)
    mu = np.broadcast_to(np.asarray(mu, float), (m,))
    mu_s = np.broadcast_to(np.asarray(mu_s, float), (m,))
    if compiled():
        return small_matrix(np.ascontiguousarray(P, dtype=float),
                            np.ascontiguousarray(N, dtype=float), codes,
                            np.ascontiguousarray(mu), np.ascontiguousarray(mu_s))
    return pure(small_matrix)(np.asarray(P, float).tolist(), np.asarray(N, float).tolist(),
                              codes.tolist(), mu.tolist(), mu_s.tolist())


_CODES: dict = {}


@kernel
def small_matrix(P, N, codes, mu, mu_s):
    """Ĝ (6, n) of a few FPC/PCwF/SFCe contacts (type ``codes``: 0, 1, 3) at positions P and
    unit normals N with friction mu, mu_s after κ, column by column: [n; r×n], μ[o; r×o],
    μ[t; r×t] (tangents by :func:`~conegrasp.cones.models.frame`), μ_s[0; n]."""
    m = len(P)
    ncol = 0
    for i in range(m):
        ncol += 1 if codes[i] == 0 else (3 if codes[i] == 1 else 4)
    G = np.empty((6, ncol))
    c = 0
    for i in range(m):
        rx, ry, rz = P[i][0], P[i][1], P[i][2]
        nx, ny, nz = N[i][0], N[i][1], N[i][2]
        G[0, c], G[1, c], G[2, c] = nx, ny, nz
        G[3, c], G[4, c], G[5, c] = ry * nz - rz * ny, rz * nx - rx * nz, rx * ny - ry * nx
        c += 1
        if codes[i] == 0:
            continue
        ox, oy, oz, tx, ty, tz = frame(nx, ny, nz)
        mm = mu[i]
        G[0, c], G[1, c], G[2, c] = mm * ox, mm * oy, mm * oz
        G[3, c] = mm * (ry * oz - rz * oy)
        G[4, c] = mm * (rz * ox - rx * oz)
        G[5, c] = mm * (rx * oy - ry * ox)
        c += 1
        G[0, c], G[1, c], G[2, c] = mm * tx, mm * ty, mm * tz
        G[3, c] = mm * (ry * tz - rz * ty)
        G[4, c] = mm * (rz * tx - rx * tz)
        G[5, c] = mm * (rx * ty - ry * tx)
        c += 1
        if codes[i] == 3:
            ms = mu_s[i]
            G[0, c], G[1, c], G[2, c] = 0.0, 0.0, 0.0
            G[3, c], G[4, c], G[5, c] = ms * nx, ms * ny, ms * nz
            c += 1
    return G


def scaled_matrix(grasp, kappa: float, positions=None, normals=None) -> np.ndarray:
    """Ĝ of a grasp (optionally at other positions/normals) with friction after κ.

    Normals passed here are used as given (unit length expected), as before.
    """
    mu, mu_s = grasp.friction(kappa)
    P = grasp.positions if positions is None else np.asarray(positions, dtype=float)
    N = grasp.normals if normals is None else np.asarray(normals, dtype=float)
    layout = layout_of(grasp)
    if small_layout(layout):
        return scaled_small(layout, P, N, mu, mu_s)
    return layout.matrices(P, N, mu, mu_s)[1]
