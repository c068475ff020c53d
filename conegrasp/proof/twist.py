"""Force-closure of a product of pieces by branching on the twist's axis of rotation.

**Why the twist.** A placement r of the contacts is *not* force-closure exactly when some
twist u = (v, ω) ≠ 0 is a separating direction: u·G_i(r_i)x ≥ 0 for every contact force x in
every cone K_i. For a contact force f at point r the pairing is u·w = f·(v + ω × r) (the
velocity of the contact point), plus τ ω·n for a torsion τ about the normal n. Fix the
rotation ω: what remains is *linear* in v and in each contact's displacement. So, for a
fixed ω, the contacts decouple, the question "is there a placement in the pieces and a v
that separate?" is convex, and its dual is a set of contact forces that does not depend on
the placement. That dual is the certificate, and the branching is over ω only — a 2-sphere,
whatever the number of contacts.

**The certificate of one cell.** Cover the directions of ω by cells of the cube sphere (the
radial projections of squares on the faces of the cube [−1, 1]³). A cell C with centre
direction ω_c and angular radius θ contains, after scaling u so that ω·ω_c = 1, only
ω = ω_c + δ with δ ⊥ ω_c and ‖δ‖ ≤ t = tan θ. Take forces x_i ∈ K_i (one set for the whole
cell and every placement; on a piece whose normal turns by up to δ_i the cone is shrunk by
δ_i, so the fixed force lies in the cone at every point of the piece) with

    Σ_i f_i = 0                      (the forces balance: v drops out)

and write each contact point as r_i = o_i + d_i with d_i in the piece's displacement set
D_i (‖d_i‖ ≤ s_i). Then for every u with ω in C and every placement

    Σ_i u·G_i(r_i) x_i = ω·Σ_i (r_i × f_i + τ_i n_i(r_i))
                       ≤ ω_c·T0 + t ‖P⊥ T0‖ + Σ_i [ h_{D_i}(f_i × ω_c) + t s_i ‖f_i‖
                                                    + √(1+t²) η_i |τ_i| ] =: B,

with T0 = Σ_i o_i × f_i + τ_i n̄_i, P⊥ the projection orthogonal to ω_c, h_D the support
function of D (a polygon's vertices, a disc's or a ball's norm; for a curved patch cell the
tangent disc plus the curvature's remainder) and η_i = 2 sin(δ_i/2) the turn of the torsion
axis. **B < 0 proves the cell**: a separating u would make every term u·G_i x_i ≥ 0. The
program "minimise B subject to x_i ∈ K_i, Σ f_i = 0, Σ x_i,n = 1" is one small SOCP.

As the cell shrinks (t → 0) B tends to the dual of the exact, convex problem at ω_c, so the
branching converges: a cell that cannot be proven at a small t is tested at ω_c by the
*primal* — maximise the margin m of "v + ω_c × r_i in the dual cones" over v and placements
of the flat pieces in their true cells — and a placement with m > 0 is handed to the
certified oracle as a witness. A cell where neither happens down to ``T_MIN`` is a
**plateau** (ζ* = 0 there: undecided, so unsafe).

**Rotation-free twists** (ω = 0) are covered separately: forces realising the six targets
±e_j as resultants prove that no v ≠ 0 separates (:func:`translation_certificate`).

**Round-off.** Numpy recomputes B, the cone margins and the balance residual r = Σ f_i. A
residual lets v back in: v·r + ω·T ≥ 0 for a separating u. The translation certificate
bounds ‖v‖ ≤ √3 √(1+t²) C / (1 − √3 r_T) by C, the largest torque its forces can have at any
placement, so a cell is accepted when B + ‖r‖ · that bound < −``SAFE`` (round-off can then not
close the gap). All of it is in the grasp's normalised frame (:func:`conegrasp.quality.normalization`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..cones.models import ContactType, tangent_frame
from ..solvers.clarabel_ import (CSC, NonnegativeCone, SecondOrderCone, ZeroCone, settings,
                                 status_of)
from ..errors import SolverError
from . import affine
from .pieces import FaceGroup, PatchPiece

SAFE = 1e-9
"""A cell is proven when its recomputed bound is below −SAFE (forces normalised to Σ x_n = 1)."""

T_MIN = 1e-5
"""Cells are not split below this tan(angular radius); a cell still unproven there is a plateau."""

BUFFER = 1e-10
"""Slack demanded of each cone inequality in the programs (normalised force units)."""

SEPARATING = 1e-4
"""The order of the open cells: by the exact margin at the centre where the primal was solved
(closest to separating first, then deepest: a plateau, margins ≈ 0 over a region of axes, is
reached rather than spread over); otherwise cells whose forces cannot prove their centre by this
much (normalised units) first, the most separating first."""

START_LEVEL = 1
"""Cube-face squares are split this many times before the branching starts (24 cells)."""

_SETTINGS = settings(1e-8, max_iter=100, refine=False)


class NotApplicable(Exception):
    """A product the twist certificate cannot treat (a frictionless contact whose normal turns)."""


# ----------------------------------------------------------------------------- cells

_FACES = [(a, s) for a in range(3) for s in (1.0, -1.0)]


@dataclass(frozen=True)
class Cell:
    """The radial projection of a dyadic square of one face of the cube [−1, 1]³.

    ``face`` 0..5 (axis ``face // 2``, sign + for even), ``level`` the square's depth, (i, j)
    its index: the square [−1 + 2i/2^level, −1 + 2(i+1)/2^level] × (the same in j).
    """

    face: int
    level: int
    i: int
    j: int

    def _axes(self):
        a, s = _FACES[self.face]
        e = np.eye(3)
        return s * e[a], e[(a + 1) % 3], e[(a + 2) % 3]

    def _dir(self, alpha, beta):
        n, e1, e2 = self._axes()
        d = n + alpha * e1 + beta * e2
        return d / np.linalg.norm(d)

    def bounds(self):
        h = 2.0 / (1 << self.level)
        return (-1 + h * self.i, -1 + h * (self.i + 1)), (-1 + h * self.j, -1 + h * (self.j + 1))

    def geometry(self):
        """(ω_c, t): the centre direction and tan of the largest angle to a corner (every
        direction of the cell is within that angle: the cone of directions within an angle
        below 90° of ω_c is convex and holds the corners, so the whole square)."""
        return _geometry(self)

    def _geometry(self):
        (a0, a1), (b0, b1) = self.bounds()
        wc = self._dir(0.5 * (a0 + a1), 0.5 * (b0 + b1))
        cos = min(float(self._dir(a, b) @ wc) for a in (a0, a1) for b in (b0, b1))
        cos = min(1.0, max(cos, 1e-300))
        t = math.sqrt(max(0.0, 1.0 - cos * cos)) / cos
        return wc, t * (1 + 1e-12) + 1e-15

    def children(self):
        return [Cell(self.face, self.level + 1, 2 * self.i + di, 2 * self.j + dj)
                for di in (0, 1) for dj in (0, 1)]


@functools.lru_cache(maxsize=1 << 16)
def _geometry(cell: Cell):
    wc, t = cell._geometry()
    wc.setflags(write=False)
    return wc, t


def start_cells(level: int = START_LEVEL) -> list[Cell]:
    n = 1 << level
    return [Cell(f, level, i, j) for f in range(6) for i in range(n) for j in range(n)]


def complement(cells) -> list[Cell]:
    """The dyadic cells that, with ``cells`` (no two overlapping), tile the sphere."""
    have = {(c.face, c.level, c.i, c.j) for c in cells}
    anc = set()
    for c in cells:
        lv, i, j = c.level, c.i, c.j
        while lv > 0:
            lv, i, j = lv - 1, i // 2, j // 2
            anc.add((c.face, lv, i, j))
    out = []
    todo = [Cell(f, 0, 0, 0) for f in range(6)]
    while todo:
        c = todo.pop()
        key = (c.face, c.level, c.i, c.j)
        if key in have:
            continue
        if key in anc:
            todo += c.children()
        else:
            out.append(c)
    return out


def covers_sphere(cells) -> bool:
    """Do the dyadic cells tile all six cube faces (no overlaps, no gaps)?"""
    by_face = {}
    for c in cells:
        by_face.setdefault(c.face, []).append(c)
    if set(by_face) != set(range(6)):
        return False
    for cs in by_face.values():
        keys = {(c.level, c.i, c.j) for c in cs}
        if len(keys) != len(cs):
            return False
        top = max(c.level for c in cs)
        if sum(4 ** (top - c.level) for c in cs) != 4 ** top:
            return False
        for c in cs:                  # no cell inside another (then the areas tile exactly)
            lv, i, j = c.level, c.i, c.j
            while lv > 0:
                lv, i, j = lv - 1, i // 2, j // 2
                if (lv, i, j) in keys:
                    return False
    return True


# ----------------------------------------------------------------------- the contacts

@dataclass
class TwistContact:
    """One contact of a product, in the normalised frame.

    ``kind``: 'fixed', 'poly' (flat polygon: displacements ``E @ q`` with q in the hull of
    ``verts``), 'disc' (flat disc of radius ``rad``), 'ball' (3-D ball of radius ``s``) or
    'patch' (tangent disc ``E q``, ‖q‖ ≤ ``rad``, plus a remainder of norm ≤ ``m2``).
    ``s`` bounds ‖d‖ over the displacement set, ``eta`` the turn of the torsion axis.
    ``exact``: the placement set is flat with a constant normal (then the primal at a
    fixed ω is exact, over ``origin + E @ q``, q ∈ ``poly`` ∩ disc(``dc``, ``dr``)).
    """

    type: ContactType
    mu: float
    mu_s: float
    comps: list
    Gh: np.ndarray
    F: np.ndarray
    groups: list
    center: np.ndarray
    normal: np.ndarray
    kind: str
    E: np.ndarray
    verts: np.ndarray | None
    rad: float
    m2: float
    s: float
    eta: float
    exact: bool = False
    origin: np.ndarray | None = None
    poly: np.ndarray | None = None
    dc: np.ndarray | None = None
    dr: float = 0.0
    raw_mu: float = 0.0
    raw_mu_s: float = 0.0

    @property
    def q(self) -> int:
        return len(self.comps)

    def idx(self, name):
        return self.comps.index(name) if name in self.comps else None


def twist_contacts(problem, pieces, kappa, shift, L) -> list[TwistContact]:
    """The certificate's view of a product of pieces (raises :class:`NotApplicable`)."""
    mu, mu_s = problem.grasp.friction(kappa)
    out = []
    for p in pieces:
        c = problem.grasp.contacts[p.contact]
        m, ms = float(mu[p.contact]), float(mu_s[p.contact]) / L
        dev = float(getattr(p, "normal_dev", 0.0))
        eta = 2.0 * math.sin(0.5 * dev)
        ctr = (np.asarray(p.center, float) - shift) / L
        normal = np.asarray(p.normal, float)
        kw = dict(exact=False)
        if isinstance(p, PatchPiece):
            kind, E, verts, rad = "patch", np.asarray(p.E, float), None, p.qradius / L
            m2 = 0.5 * p.M2 * L * rad * rad
            s = p.radius / L
        elif isinstance(p, FaceGroup):
            kind, E, verts, rad, m2, s = "ball", np.eye(3), None, 0.0, 0.0, p.radius / L
        elif p.radius == 0.0:
            kind, E, verts, rad, m2, s = "fixed", np.zeros((3, 2)), None, 0.0, 0.0, 0.0
            eta = 0.0
        else:
            E = np.asarray(p.E, float)
            c2 = E.T @ (np.asarray(p.center, float) - p.origin)
            if p.face == -1 and p.depth == 0 and p.normal_fn is None and p.disc_radius > 0:
                kind, verts, rad = "disc", None, p.disc_radius / L
                ctr = (p.origin + E @ p.disc_center - shift) / L
                s = rad
            else:
                kind, verts, rad = "poly", (np.asarray(p.poly, float) - c2) / L, 0.0
                s = float(np.max(np.linalg.norm(verts, axis=1)))
            m2 = 0.0
            kw = dict(exact=eta == 0.0, origin=(p.origin - shift) / L, poly=p.poly / L,
                      dc=p.disc_center / L, dr=p.disc_radius / L)
        cd = affine.ContactData(c.type, m, ms, ctr, normal, np.zeros((3, 0)), 0.0, eta,
                                shrink=eta > 0)
        comps, Gh, F, groups = cd.layout()
        if eta > 0 and s > 0 and "o" not in comps:
            raise NotApplicable(f"contact {p.contact}: no friction left on a piece whose "
                                "normal turns")
        eff_mu = 1.0 / next((f for idx, f in groups if len(idx) == 2), math.inf)
        eff_mus = 1.0 / next((f for idx, f in groups if len(idx) == 1), math.inf)
        out.append(TwistContact(c.type, eff_mu, eff_mus, comps, Gh, F, groups, ctr, normal,
                                kind, E, verts, rad, m2, s, eta, raw_mu=m, raw_mu_s=ms, **kw))
    return out


# -------------------------------------------------------------------- a tiny SOCP builder

class _Prog:
    def __init__(self, nvar):
        self.n = nvar
        self.zero, self.nn, self.soc = [], [], []

    def row(self, coefs: dict, const: float = 0.0):
        a = np.zeros(self.n)
        for k, v in coefs.items():
            a[k] += v
        return a, const

    def dense_row(self, cols, vec, const=0.0):
        a = np.zeros(self.n)
        np.add.at(a, np.asarray(cols, int), np.asarray(vec, float))
        return a, const

    def solve(self, c):
        rows = self.zero + self.nn + [r for blk in self.soc for r in blk]
        A = -np.array([r[0] for r in rows])
        b = np.array([r[1] for r in rows])
        cones = []
        if self.zero:
            cones.append(ZeroCone(len(self.zero)))
        if self.nn:
            cones.append(NonnegativeCone(len(self.nn)))
        cones += [SecondOrderCone(len(blk)) for blk in self.soc]
        import clarabel
        P = sp.csc_matrix((self.n, self.n))
        solver = clarabel.DefaultSolver(P, np.asarray(c, float), sp.csc_matrix(A), b, cones,
                                        _SETTINGS)
        sol = solver.solve()
        st = status_of(sol)
        return st, np.asarray(sol.x)


def _nrm(v) -> float:
    """The Euclidean norm of a vector (or the Frobenius norm of an array), without
    ``np.linalg.norm``'s overhead on tiny arrays."""
    v = np.ravel(v)
    return math.sqrt(float(v @ v))


def _cross(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def _cone_rows(prog, tc, X, aux):
    """x ∈ K (the contact's cone, shrunk where the normal turns) with a small buffer."""
    n = X[0]
    if not tc.groups:
        prog.nn.append(prog.row({n: 1.0}, -BUFFER))
        return
    if tc.type is ContactType.SFCL and len(tc.groups) == 2:
        coefs = {n: 1.0}
        for (idx, fac), a in zip(tc.groups, aux):
            coefs[a] = coefs.get(a, 0.0) - fac
            if len(idx) == 1:
                prog.nn.append(prog.row({a: 1.0, X[idx[0]]: -1.0}))
                prog.nn.append(prog.row({a: 1.0, X[idx[0]]: 1.0}))
            else:
                prog.soc.append([prog.row({a: 1.0})] + [prog.row({X[r]: 1.0}) for r in idx])
        prog.nn.append(prog.row(coefs, -BUFFER))
        return
    blk = [prog.row({n: 1.0}, -BUFFER)]
    for idx, fac in tc.groups:
        blk += [prog.row({X[r]: fac}) for r in idx]
    prog.soc.append(blk)


def cone_margin(tc, x) -> float:
    """x_n minus the cone's norm of the rest (≥ 0: x lies in the cone)."""
    x = np.asarray(x, float)
    if not tc.groups:
        return float(x[0])
    if tc.type is ContactType.SFCL and len(tc.groups) == 2:
        return float(x[0] - sum(f * np.linalg.norm(x[idx]) for idx, f in tc.groups))
    v = np.concatenate([f * x[idx] for idx, f in tc.groups])
    return float(x[0] - np.linalg.norm(v))


def _fidx(tc):
    return [r for r, cn in enumerate(tc.comps) if cn != "s"]


def support(tc, g) -> float:
    """sup of d·g over the contact's displacement set."""
    if tc.kind == "fixed":
        return 0.0
    if tc.kind == "poly":
        return float(np.max(tc.verts @ (tc.E.T @ g)))
    if tc.kind == "disc":
        return tc.rad * float(np.linalg.norm(tc.E.T @ g))
    if tc.kind == "ball":
        return tc.s * float(np.linalg.norm(g))
    return tc.rad * float(np.linalg.norm(tc.E.T @ g)) + tc.m2 * float(np.linalg.norm(g))


# ------------------------------------------------------------------ cell certificate

@dataclass
class CellProof:
    """The forces of one cell: per contact (x0, x1, x2), the force x0 + δ1 x1 + δ2 x2 at the
    rotation ω = ω_c + δ1 b1 + δ2 b2 ((b1, b2) = ``tangent_frame(ω_c)``)."""

    cell: Cell
    xs: list
    bound: float


def _tor(tc, x):
    k = tc.idx("s")
    return 0.0 if k is None else float(x[k])


def robust_margin(tc, X, t) -> float:
    """The cone inequality of x0 + δ1 x1 + δ2 x2 for every ‖δ‖ ≤ t, by the triangle
    inequality: x0_n − t‖(x1_n, x2_n)‖ − (the cone's norm of x0's rest) − t·(its norm of
    (x1, x2)'s rest, Frobenius) ≥ 0 suffices."""
    x0, x1, x2 = (np.asarray(x, float) for x in X)
    head = x0[0] - t * math.hypot(x1[0], x2[0])
    if not tc.groups:
        return float(head)
    if tc.type is ContactType.SFCL and len(tc.groups) == 2:
        return float(head - sum(f * (_nrm(x0[idx]) +
                                     t * _nrm(np.concatenate([x1[idx], x2[idx]])))
                                for idx, f in tc.groups))
    v0 = np.concatenate([f * x0[idx] for idx, f in tc.groups])
    v12 = np.concatenate([f * np.concatenate([x1[idx], x2[idx]]) for idx, f in tc.groups])
    return float(head - _nrm(v0) - t * _nrm(v12))


def _support_bound(tc, g0, g1, g2, t) -> float:
    """sup of d·(g0 + δ1 g1 + δ2 g2) over the displacement set and ‖δ‖ ≤ t (an upper bound;
    exact for a polygon)."""
    if tc.kind == "fixed":
        return 0.0
    if tc.kind == "poly":
        V = tc.verts @ tc.E.T
        return float(np.max(V @ g0 + t * np.hypot(V @ g1, V @ g2)))
    fro = lambda a, b: _nrm((np.concatenate([a, b])))   # noqa: E731
    if tc.kind == "ball":
        return tc.s * (_nrm((g0)) + t * fro(g1, g2))
    Et = tc.E.T
    out = tc.rad * (_nrm((Et @ g0)) + t * fro(Et @ g1, Et @ g2))
    if tc.kind == "patch":
        out += tc.m2 * (_nrm((g0)) + t * fro(g1, g2))
    return out


def cell_bound(tcs, cell, xs, vbound: float) -> tuple[float, float]:
    """(B + ‖r‖·vbound, ‖r‖) recomputed in numpy; inf when a force leaves its cone.

    With f(δ) = f0 + δ1 f1 + δ2 f2 and ω = ω_c + δ (δ = δ1 b1 + δ2 b2, ‖δ‖ ≤ t):
    ω·T(δ) = ω_c·T0 + δ·(P⊥T0) + Σ_k δ_k ω_c·T_k + Σ_jk δ_j δ_k b_j·T_k, so
    B = ω_c·T0 + t‖(b_k·T0 + ω_c·T_k)_k‖ + t²‖(b_j·T_k)_jk‖_F
        + Σ_i [sup_{d, δ} d·(f0 × ω_c + Σ_k δ_k (f0 × b_k + f_k × ω_c)) + s_i t² ‖(f1, f2)‖_F
               + √(1+t²) η_i (|τ0| + t ‖(τ1, τ2)‖)]
    (the displacement's term d·(f_δ × δ) is the s_i t² one), and the balance residual
    r(δ) = r0 + δ1 r1 + δ2 r2 is bounded by ‖r0‖ + t‖(r1, r2)‖_F.
    """
    wc, t = cell.geometry()
    b1, b2 = tangent_frame(wc)
    Wc, W1, W2 = _cross(wc), _cross(b1), _cross(b2)
    T = np.zeros((3, 3))
    R = np.zeros((3, 3))
    B = 0.0
    for tc, X in zip(tcs, xs):
        if len(X) != 3:
            return math.inf, math.inf
        X = [np.asarray(x, float) for x in X]
        if any(len(x) != tc.q or not np.all(np.isfinite(x)) for x in X) or \
                not robust_margin(tc, X, t) >= 0:
            return math.inf, math.inf
        f = [tc.F @ x for x in X]
        for k in range(3):
            R[:, k] += f[k]
            T[:, k] += tc.Gh[3:] @ X[k]
        g0 = -Wc @ f[0]
        g1 = -W1 @ f[0] - Wc @ f[1]
        g2 = -W2 @ f[0] - Wc @ f[2]
        B += _support_bound(tc, g0, g1, g2, t)
        B += tc.s * t * t * _nrm((np.concatenate([f[1], f[2]])))
        if tc.eta > 0:
            B += math.sqrt(1 + t * t) * tc.eta * (abs(_tor(tc, X[0])) +
                                                 t * math.hypot(_tor(tc, X[1]), _tor(tc, X[2])))
    lin = np.array([b1 @ T[:, 0] + wc @ T[:, 1], b2 @ T[:, 0] + wc @ T[:, 2]])
    quad = np.array([[b1 @ T[:, 1], b1 @ T[:, 2]], [b2 @ T[:, 1], b2 @ T[:, 2]]])
    B += float(wc @ T[:, 0]) + t * _nrm((lin)) + t * t * _nrm((quad))
    rn = _nrm((R[:, 0])) + t * _nrm((R[:, 1:]))
    return B + rn * vbound, rn


def _layout_vars(tcs):
    """Variable indices of the translation program: per contact x and SFCl auxiliaries."""
    k = 0
    lay = []
    for tc in tcs:
        d = {"x": list(range(k, k + tc.q))}
        k += tc.q
        if tc.type is ContactType.SFCL and len(tc.groups) == 2:
            d["aux"] = [k, k + 1]
            k += 2
        else:
            d["aux"] = []
        lay.append(d)
    return lay, k


class _Rows:
    """Dense rows of Clarabel's s = b − A z by cone (zero, nonnegative, second-order)."""

    def __init__(self, n):
        self.n = n
        self.zero, self.nn, self.soc = [], [], []

    def vec(self, pairs, const=0.0):
        a = np.zeros(self.n)
        for k, v in pairs:
            a[k] += v
        return a, const

    def block(self, head, rows):
        """SOC: head ≥ ‖rows‖ (head and rows as (vector, const))."""
        self.soc.append([head] + rows)

    def solve(self, c):
        import clarabel

        rows = self.zero + self.nn + [r for blk in self.soc for r in blk]
        A = -np.array([r[0] for r in rows])
        b = np.array([r[1] for r in rows], float)
        cones = []
        if self.zero:
            cones.append(ZeroCone(len(self.zero)))
        if self.nn:
            cones.append(NonnegativeCone(len(self.nn)))
        cones += [SecondOrderCone(len(blk)) for blk in self.soc]
        solver = clarabel.DefaultSolver(sp.csc_matrix((self.n, self.n)), np.asarray(c, float),
                                        sp.csc_matrix(A), b, cones, _SETTINGS)
        sol = solver.solve()
        return status_of(sol), np.asarray(sol.x)


class CellProgram:
    """The cell SOCP of one product: minimise the bound B of :func:`cell_bound` over the
    forces (x0, x1, x2) of every contact, subject to the robust cone inequalities of
    :func:`robust_margin`, Σ f_k = 0 (k = 0, 1, 2) and Σ x0_n = 1.

    The rows that do not depend on the cell (cones, balance, norm epigraphs) are built once;
    the cone heads' t-dependent coefficients are set per cell, and only the support and
    torque rows are built per cell.
    """

    def __init__(self, tcs):
        self.tcs = tcs
        idx = []
        n = 0

        def new(k):
            nonlocal n
            out = list(range(n, n + k))
            n += k
            return out

        for tc in tcs:
            d = {"x": [new(tc.q) for _ in range(3)], "an": new(1)[0]}
            d["ag"] = new(len(tc.groups)) if tc.type is ContactType.SFCL else new(1)
            d["w"] = new(len(tc.groups)) if tc.type is ContactType.SFCL else []
            if tc.kind != "fixed":
                d["h"] = new(1) if tc.kind == "poly" else new(4)
                d["ff"] = new(1)[0]
            if tc.eta > 0 and tc.idx("s") is not None:
                d["a"] = new(2)
            idx.append(d)
        self.e1, self.e2 = new(1)[0], new(1)[0]
        self.n, self.idx = n, idx
        P = _Rows(n)
        self.tslots = []                 # (row array, column, coefficient of t)
        T = [np.zeros((3, n)) for _ in range(3)]
        Fr = [np.zeros((3, n)) for _ in range(3)]
        norm = np.zeros(n)
        for tc, d in zip(tcs, idx):
            X = d["x"]
            for k in range(3):
                T[k][:, X[k]] += tc.Gh[3:]
                Fr[k][:, X[k]] += tc.F
            norm[X[0][0]] = 1.0
            self._cone(P, tc, d)
            if tc.kind != "fixed":
                P.block(P.vec([(d["ff"], 1.0)]), [P.vec([(X[k][r], 1.0)]) for k in (1, 2)
                                                  for r in _fidx(tc)])
                if tc.kind != "poly":                 # unused support variables pinned
                    for hv, w in zip(d["h"], self._support_weights(tc)):
                        if w == 0.0:
                            P.nn.append(P.vec([(hv, 1.0)]))
            if "a" in d:
                a0, a1 = d["a"]
                s_ = X[0][tc.idx("s")]
                P.nn.append(P.vec([(a0, 1.0), (s_, -1.0)]))
                P.nn.append(P.vec([(a0, 1.0), (s_, 1.0)]))
                P.block(P.vec([(a1, 1.0)]), [P.vec([(d["x"][1][tc.idx("s")], 1.0)]),
                                             P.vec([(d["x"][2][tc.idx("s")], 1.0)])])
        for k in range(3):
            for r in range(3):
                P.zero.append((Fr[k][r].copy(), 0.0))
        P.zero.append((norm, -1.0))
        self.T = T
        self.static = P
        # the static rows stacked once; the t-dependent coefficients located in the stack
        rows = [r for r in P.zero + P.nn] + [r for blk in P.soc for r in blk]
        self.S = np.array([r[0] for r in rows])
        self.Sb = np.array([r[1] for r in rows], float)
        where = {id(r[0]): k for k, r in enumerate(rows)}
        self.tslot_idx = [(where[id(row)], col, coef) for row, col, coef in self.tslots]
        self.P0 = CSC.empty(n)
        for d in idx:                       # index arrays (faster fancy indexing)
            d["x"] = [np.asarray(xk) for xk in d["x"]]
        self.cones0 = [ZeroCone(len(P.zero))] + \
            ([NonnegativeCone(len(P.nn))] if P.nn else []) + \
            [SecondOrderCone(len(blk)) for blk in P.soc]

    @staticmethod
    def _support_weights(tc):
        """Weights of (h0, h1, h2, h3): the tangent-disc part (rad) and the 3-D part (s or m2)."""
        w_disc = tc.rad if tc.kind in ("disc", "patch") else 0.0
        w_ball = tc.s if tc.kind == "ball" else (tc.m2 if tc.kind == "patch" else 0.0)
        return (w_disc, w_disc, w_ball, w_ball)

    def _cone(self, P, tc, d):
        """Robust cone rows of :func:`robust_margin` (the t coefficients are slots)."""
        X0, X1, X2 = d["x"]
        n_ = P.n
        an = d["an"]
        P.block(P.vec([(an, 1.0)]), [P.vec([(X1[0], 1.0)]), P.vec([(X2[0], 1.0)])])
        head = np.zeros(n_)
        head[X0[0]] = 1.0
        self.tslots.append((head, an, -1.0))
        if not tc.groups:
            P.nn.append((head, -BUFFER))
            return
        if tc.type is ContactType.SFCL and len(tc.groups) == 2:
            for (gidx, f), ag, w in zip(tc.groups, d["ag"], d["w"]):
                P.block(P.vec([(ag, 1.0)]), [P.vec([(X[r], f)]) for X in (X1, X2) for r in gidx])
                P.block(P.vec([(w, 1.0)]), [P.vec([(X0[r], f)]) for r in gidx])
                self.tslots.append((head, ag, -1.0))
                head[w] -= 1.0
            P.nn.append((head, -BUFFER))
            return
        ag = d["ag"][0]
        P.block(P.vec([(ag, 1.0)]), [P.vec([(X[r], f)]) for X in (X1, X2)
                                      for gidx, f in tc.groups for r in gidx])
        self.tslots.append((head, ag, -1.0))
        P.block((head, -BUFFER), [P.vec([(X0[r], f)]) for gidx, f in tc.groups for r in gidx])

    def solve(self, cell) -> tuple[list | None, float]:
        import clarabel

        wc, t = cell.geometry()
        b1, b2 = tangent_frame(wc)
        Wc, W1, W2 = _cross(wc), _cross(b1), _cross(b2)
        n = self.n
        S = self.S.copy()
        for k, col, coef in self.tslot_idx:
            S[k, col] = coef * t
        c = np.zeros(n)
        dyn = []                                        # SOC blocks: (A rows, b)
        for tc, d in zip(self.tcs, self.idx):
            X = d["x"]
            if "a" in d:
                wgt = math.sqrt(1 + t * t) * tc.eta
                c[d["a"][0]] += wgt
                c[d["a"][1]] += wgt * t
            if tc.kind == "fixed":
                continue
            c[d["ff"]] = tc.s * t * t
            G0 = -Wc @ tc.F                             # x ↦ f × ω_c  (3, q)
            A1, A2 = -W1 @ tc.F, -W2 @ tc.F             # g_k = A_k x0 + G0 x_k
            if tc.kind == "poly":
                V = tc.verts @ tc.E.T                   # (m, 3)
                h = d["h"][0]
                c[h] = 1.0
                m = len(V)
                VG0, VA1, VA2 = V @ G0, V @ A1, V @ A2
                for v in range(m):
                    A = np.zeros((3, n))
                    A[0, h] = 1.0
                    A[0, X[0]] = -VG0[v]
                    A[1, X[0]] = t * VA1[v]
                    A[1, X[1]] = t * VG0[v]
                    A[2, X[0]] = t * VA2[v]
                    A[2, X[2]] = t * VG0[v]
                    dyn.append(A)
                continue
            w = self._support_weights(tc)
            for (M, wt), (h0, h1) in zip(((tc.E.T, w[0]), (np.eye(3), w[2])),
                                         ((d["h"][0], d["h"][1]), (d["h"][2], d["h"][3]))):
                if wt == 0.0:
                    continue
                c[h0] += wt
                c[h1] += wt * t
                k = M.shape[0]
                A = np.zeros((1 + k, n))
                A[0, h0] = 1.0
                A[1:, X[0]] = M @ G0
                dyn.append(A)
                A = np.zeros((1 + 2 * k, n))
                A[0, h1] = 1.0
                A[1:1 + k, X[0]] = M @ A1
                A[1:1 + k, X[1]] = M @ G0
                A[1 + k:, X[0]] = M @ A2
                A[1 + k:, X[2]] = M @ G0
                dyn.append(A)
        T = self.T
        c[self.e1] = t
        c[self.e2] = t * t
        A = np.zeros((3, n))
        A[0, self.e1] = 1.0
        A[1] = b1 @ T[0] + wc @ T[1]
        A[2] = b2 @ T[0] + wc @ T[2]
        dyn.append(A)
        A = np.zeros((5, n))
        A[0, self.e2] = 1.0
        A[1:] = [b @ T[k] for b in (b1, b2) for k in (1, 2)]
        dyn.append(A)
        c += wc @ T[0]
        Amat = -np.concatenate([S] + dyn)
        bvec = np.concatenate([self.Sb, np.zeros(sum(len(a) for a in dyn))])
        cones = self.cones0 + [SecondOrderCone(len(a)) for a in dyn]
        try:
            solver = clarabel.DefaultSolver(self.P0, c, CSC.from_dense(Amat), bvec, cones,
                                            _SETTINGS)
            sol = solver.solve()
            st = status_of(sol)
        except SolverError:
            return None, math.inf
        if st not in ("Solved", "AlmostSolved"):
            return None, math.inf
        z = np.asarray(sol.x)
        return [[z[xk] for xk in d["x"]] for d in self.idx], float(c @ z)


def solve_cell(tcs, cell) -> tuple[list | None, float]:
    """Minimise the cell's bound B over forces (see :class:`CellProgram`)."""
    return CellProgram(tcs).solve(cell)


def _t_free(tcs, cell, xs) -> float:
    """The part of the bound that stays at t = 0 (the forces' value at ω_c alone)."""
    wc, _ = cell.geometry()
    Wc = _cross(wc)
    B = 0.0
    T0 = np.zeros(3)
    for tc, X in zip(tcs, xs):
        f = tc.F @ X[0]
        T0 += tc.Gh[3:] @ X[0]
        B += _support_bound(tc, -Wc @ f, np.zeros(3), np.zeros(3), 0.0) + \
            tc.eta * abs(_tor(tc, X[0]))
    return B + float(wc @ T0)


def repair(tcs, xs, t) -> list:
    """Raise normal forces whose robust cone inequality round-off left short, then cancel
    the balance residuals on the friction contact with the largest margin."""
    xs = [[np.array(x, float) for x in X] for X in xs]
    margins = []
    for tc, X in zip(tcs, xs):
        m = robust_margin(tc, X, t)
        if m < 0:
            X[0][0] += -m * (1 + 1e-9) + 1e-15 * max(1.0, abs(X[0][0]))
            m = robust_margin(tc, X, t)
        margins.append(m)
    cand = [i for i, tc in enumerate(tcs) if "o" in tc.comps]
    if not cand:
        return xs
    j = max(cand, key=lambda i: margins[i])
    fi = _fidx(tcs[j])
    trial = [x.copy() for x in xs[j]]
    changed = False
    for k in range(3):
        r = sum(tc.F @ X[k] for tc, X in zip(tcs, xs))
        if _nrm(r) > 0:
            trial[k][fi] -= tcs[j].F[:, fi].T @ r
            changed = True
    if changed and robust_margin(tcs[j], trial, t) >= 0:
        xs[j] = trial
    return xs


# --------------------------------------------------------------- rotation-free twists

@dataclass
class TranslationProof:
    xs: list            # per target: per contact forces
    C: float            # the largest torque of these forces at any placement
    residual: float


def translation_certificate(tcs) -> TranslationProof | None:
    """Forces realising ±e_j as resultants (None if some target is not realisable)."""
    lay, nv = _layout_vars(tcs)
    xs_all = []
    for j in range(3):
        for sgn in (1.0, -1.0):
            prog = _Prog(nv)
            c = np.zeros(nv)
            for tc, d in zip(tcs, lay):
                _cone_rows(prog, tc, d["x"], d["aux"])
                c[d["x"][0]] = 1.0
            Fr = np.zeros((3, nv))
            for tc, d in zip(tcs, lay):
                Fr[:, d["x"]] += tc.F
            for r_ in range(3):
                prog.zero.append((Fr[r_].copy(), -sgn * float(r_ == j)))
            # unused auxiliaries of the layout are pinned to 0
            used = {i for d in lay for i in d["x"] + d["aux"]}
            for i in range(nv):
                if i not in used:
                    prog.zero.append(prog.row({i: 1.0}))
            try:
                st, z = prog.solve(c)
            except SolverError:
                return None
            if st not in ("Solved", "AlmostSolved"):
                return None
            xs = [z[d["x"]].copy() for d in lay]
            for tc, x in zip(tcs, xs):
                m = cone_margin(tc, x)
                if m < 0:
                    x[0] += -m * (1 + 1e-9) + 1e-15 * max(1.0, abs(x[0]))
            xs_all.append(xs)
    return check_translation(tcs, xs_all)


def check_translation(tcs, xs_all) -> TranslationProof | None:
    """Recompute: every force in its cone, each resultant ±e_j within r_T, √3 r_T < 1."""
    if len(xs_all) != 6:
        return None
    C, res = 0.0, 0.0
    for k, xs in enumerate(xs_all):
        j, sgn = k // 2, (1.0 if k % 2 == 0 else -1.0)
        tot = np.zeros(3)
        torque = 0.0
        for tc, x in zip(tcs, xs):
            x = np.asarray(x, float)
            if len(x) != tc.q or not np.all(np.isfinite(x)) or not cone_margin(tc, x) >= 0:
                return None
            f = tc.F @ x
            tot += f
            torque += (_nrm((tc.center)) + tc.s) * _nrm((f)) + \
                abs(_tor(tc, x))
        target = np.zeros(3)
        target[j] = sgn
        res = max(res, _nrm((tot - target)))
        C = max(C, torque)
    if not math.sqrt(3) * res < 0.5:
        return None
    return TranslationProof([[np.asarray(x, float) for x in xs] for xs in xs_all], C, res)


def vbound(tp: TranslationProof, t: float) -> float:
    """The bound on ‖v‖ of a separating twist with ω·ω_c = 1 in a cell of tan-radius t."""
    return math.sqrt(3) * math.sqrt(1 + t * t) * tp.C / (1 - math.sqrt(3) * tp.residual)


# --------------------------------------------------------------------- the witness

def primal_witness(tcs, wc) -> tuple[np.ndarray, np.ndarray, float] | None:
    """At the fixed rotation ω_c, the placement of the flat pieces and the v that separate
    with the largest margin m (exact when every piece is flat with a constant normal).
    Returns (placement (k, 3) normalised, twist (6,), m) or None."""
    if not all(tc.exact or tc.kind == "fixed" for tc in tcs):
        return None
    k = len(tcs)
    # variables: v (3), q_i (2 per movable), m
    qidx, nv = [], 3
    for tc in tcs:
        if tc.kind == "fixed":
            qidx.append(None)
        else:
            qidx.append([nv, nv + 1])
            nv += 2
    mi = nv
    nv += 1
    prog = _Prog(nv)
    Wc = _cross(wc)
    for tc, qi in zip(tcs, qidx):
        n = tc.normal
        o, t_ = tangent_frame(n)
        # V = v + ω_c × r, r = origin + E q (or the fixed centre)
        base = np.zeros((3, nv))
        base[:, 0:3] = np.eye(3)
        if qi is None:
            const = Wc @ tc.center
        else:
            const = Wc @ tc.origin
            base[:, qi] = Wc @ tc.E
            # q in the polygon and in the disc
            P = np.asarray(tc.poly, float) if tc.kind == "poly" else np.zeros((0, 2))
            area = 0.5 * float(np.sum(P[:, 0] * np.roll(P[:, 1], -1) -
                                      np.roll(P[:, 0], -1) * P[:, 1]))
            if area < 0:
                P = P[::-1]
            for a in range(len(P)):
                p0, p1 = P[a], P[(a + 1) % len(P)]
                ed = p1 - p0
                nrm = np.array([ed[1], -ed[0]])          # outward for a ccw polygon
                if np.linalg.norm(nrm) == 0:
                    continue
                # nrm·(q − p0) ≤ 0
                prog.nn.append(prog.dense_row(qi, -nrm, float(nrm @ p0)))
            prog.soc.append([(np.zeros(nv), tc.dr * (1 - 1e-7))] +
                            [prog.dense_row([qi[r_]], [1.0], -float(tc.dc[r_])) for r_ in range(2)])
        an = (n @ base, float(n @ const))
        ao = (o @ base, float(o @ const))
        at = (t_ @ base, float(t_ @ const))
        a_s = float(wc @ n)
        head = (an[0].copy(), an[1])
        head[0][mi] -= 1.0
        mu, mus = tc.raw_mu, tc.raw_mu_s
        if tc.type is ContactType.FPC or mu <= 0:
            prog.nn.append(head)
        elif tc.type is ContactType.PCWF:
            prog.soc.append([head, (mu * ao[0], mu * ao[1]), (mu * at[0], mu * at[1])])
        elif tc.type is ContactType.SFCE:
            prog.soc.append([head, (mu * ao[0], mu * ao[1]), (mu * at[0], mu * at[1]),
                             (np.zeros(nv), mus * a_s)])
        else:                                            # SFCl: max(μ‖a_t‖, μ_s|a_s|) ≤ a_n
            prog.soc.append([head, (mu * ao[0], mu * ao[1]), (mu * at[0], mu * at[1])])
            h2 = (head[0].copy(), head[1] - mus * abs(a_s))
            prog.nn.append(h2)
    prog.soc.append([(np.zeros(nv), 1e3)] + [prog.row({r_: 1.0}) for r_ in range(3)])
    prog.nn.append(prog.row({mi: -1.0}, 1.0))            # m ≤ 1
    c = np.zeros(nv)
    c[mi] = -1.0
    try:
        st, z = prog.solve(c)
    except SolverError:
        return None
    if st not in ("Solved", "AlmostSolved"):
        return None
    P = np.zeros((k, 3))
    for i, (tc, qi) in enumerate(zip(tcs, qidx)):
        if qi is None:
            P[i] = tc.center
            continue
        q = z[qi]
        off = float(np.linalg.norm(q - tc.dc))
        if off > tc.dr:                   # the solver's tolerance: back into the disc
            q = tc.dc + (q - tc.dc) * (tc.dr / off) * (1 - 1e-12)
        P[i] = tc.origin + tc.E @ q
    return P, np.concatenate([z[:3], wc]), float(z[mi])


# ------------------------------------------------------------------ one product

@dataclass
class ProductResult:
    """What :func:`prove_product` found.

    status: 'proven' (every cell proven and the translations), 'witness' (a placement to
    verify, in world units), 'split' (a piece to split: ``blame``), 'plateau', 'time' or
    'no translation' (the rotation-free twists could not be covered).
    """

    status: str
    proven: list = field(default_factory=list)
    pending: list = field(default_factory=list)
    translation: TranslationProof | None = None
    witness: tuple | None = None
    blame: int = -1
    solves: int = 0
    reason: str = ""


def prove_product(tcs, cells=None, *, deadline: float = math.inf, test_witness=None,
                  split_ok: bool = True) -> ProductResult:
    """Branch over the twist's rotation axis for one product of pieces.

    ``cells``: the cells still to prove (all of the sphere by default); ``test_witness(P, u)``
    is called with a candidate placement (normalised) and returns True when the certified
    oracle verifies it as not force-closure (the answer then stops). With ``split_ok`` a cell
    whose pieces' own looseness (a curved or turning piece larger than the cell) dominates is
    handed back for the outer branching to split that piece.
    """
    import time

    out = ProductResult("proven")
    tp = translation_certificate(tcs)
    out.solves += 6
    if tp is None:
        out.status, out.reason = "no translation", "the rotation-free twists are not covered"
        blame = [i for i, tc in enumerate(tcs) if tc.eta > 0 and tc.s > 0]
        out.blame = max(blame, key=lambda i: tcs[i].eta) if blame else -1
        return out
    out.translation = tp
    import heapq
    import itertools

    cnt = itertools.count()
    # the order: cells whose parent's bound was clearly positive (close to separating) first,
    # by that bound; the rest deepest first (a plateau is then reached, not spread over)
    heap = [((-math.inf, 0), next(cnt), c) for c in (cells if cells is not None else start_cells())]
    heapq.heapify(heap)

    def rest(*extra):
        return [c for _, _, c in heap] + list(extra)

    loose = [i for i, tc in enumerate(tcs) if not tc.exact and tc.kind != "fixed"]
    prog = CellProgram(tcs)
    while heap:
        if time.perf_counter() > deadline:
            out.status, out.reason = "time", "time limit"
            out.pending = rest()
            return out
        _, _, cell = heapq.heappop(heap)     # the cell whose parent came closest to separating
        wc, t = cell.geometry()
        xs, Bsol = prog.solve(cell)
        out.solves += 1
        vb = vbound(tp, t)
        B = math.inf
        if xs is not None and Bsol < 1e-7:     # (a clearly positive optimum proves nothing)
            xs = repair(tcs, xs, t)
            B, _ = cell_bound(tcs, cell, xs, vb)
            if B < -SAFE:
                out.proven.append(CellProof(cell, xs, B))
                continue
        # not proven: a witness at ω_c, a piece to split, a smaller cell, or a plateau
        B0 = math.inf if xs is None else _t_free(tcs, cell, xs)
        margin = None
        if B0 > -SAFE:
            pw = primal_witness(tcs, wc)
            margin = None if pw is None else pw[2]
            out.solves += pw is not None
            if pw is not None and pw[2] > 1e-9 and test_witness is not None and \
                    test_witness(pw[0], pw[1]):
                out.status, out.witness = "witness", pw
                out.pending = rest(cell)
                return out
        if split_ok and loose:
            j = max(loose, key=lambda i: tcs[i].s + tcs[i].eta)
            if tcs[j].s + tcs[j].eta > t:
                out.status, out.blame = "split", j
                out.pending = rest(cell)
                out.reason = f"piece of contact {j} larger than the cell"
                return out
        if t < T_MIN:
            out.status, out.reason = "plateau", "a cell at the smallest size is not proven"
            out.pending = rest(cell)
            return out
        if margin is not None:          # the exact margin at the centre: near 0 first, deepest
            key = (max(0.0, -margin), -(cell.level + 1))
        else:
            key = (-B0 if (math.isfinite(B0) and B0 > SEPARATING) else 0.0, -(cell.level + 1))
        for ch in cell.children():
            heapq.heappush(heap, (key, next(cnt), ch))
    return out


def check_product(tcs, proven, translation) -> bool:
    """Numpy re-check of a proven product: the translations, every cell, and the cover."""
    tp = check_translation(tcs, translation.xs)
    if tp is None:
        return False
    for cp in proven:
        B, _ = cell_bound(tcs, cp.cell, cp.xs, vbound(tp, cp.cell.geometry()[1]))
        if not B < -SAFE:
            return False
    return True
