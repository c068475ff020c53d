"""The twist certificate's model of a contact and its numpy checks (:mod:`.twist`).

A :class:`TwistContact` is one contact of a product of pieces in the grasp's normalised frame:
its cone (shrunk where the piece's normal turns), its displacement set and the support function
of that set. :func:`cell_bound` recomputes a cell's bound B from its forces and
:func:`check_translation` the rotation-free twists' certificate; the derivations are in the
docstring of :mod:`.twist`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..cones.models import ContactType, tangent_frame
from . import affine
from .cells import Cell
from .pieces import FaceGroup, PatchPiece


class NotApplicable(Exception):
    """A product the twist certificate cannot treat (a frictionless contact whose normal turns)."""


@dataclass
class TwistContact:
    """One contact of a product, in the normalised frame.

    ``kind``: 'fixed', 'poly' (flat polygon: displacements ``E @ q`` with q in the hull of
    ``verts``; a face group's with E = I and 3-D corners), 'disc' (flat disc of radius ``rad``) or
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
            # the group's points lie in the hull of its triangles' corners: a 3-D polygon
            # (E = I) whose support is exact for that hull, tighter than the enclosing ball
            V = np.unique(np.asarray(p.hull, float), axis=0)
            kind, E, rad, m2 = "poly", np.eye(3), 0.0, 0.0
            verts = _few_corners(V - np.asarray(p.center, float)) / L
            s = float(np.max(np.linalg.norm(verts, axis=1)))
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


MAX_CORNERS = 32
"""A face group of more corners enters the cell programs as the 8 corners of its oriented
bounding box (which holds them all: exact support for the box, thin along the normal)."""


def _few_corners(V):
    """V (k, 3), or the corners of an oriented box holding every point of V when k is large."""
    if len(V) <= MAX_CORNERS:
        return V
    c = V.mean(axis=0)
    axes = np.linalg.svd(V - c, full_matrices=False)[2]          # rows: the box's axes
    Y = (V - c) @ axes.T
    lo, hi = Y.min(axis=0), Y.max(axis=0)
    pad = 1e-12 * (1.0 + float(np.max(np.abs(Y))))
    corners = np.array([[(hi if b else lo)[k] + (pad if b else -pad) for k, b in enumerate(bits)]
                        for bits in np.ndindex(2, 2, 2)])
    return c + corners @ axes


def nrm(v) -> float:
    """The Euclidean norm of a vector (or the Frobenius norm of an array), without
    ``np.linalg.norm``'s overhead on tiny arrays."""
    v = v.ravel() if isinstance(v, np.ndarray) else np.ravel(v)
    return math.sqrt(float(v @ v))


def cross_matrix(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def cone_margin(tc, x) -> float:
    """x_n minus the cone's norm of the rest (≥ 0: x lies in the cone)."""
    x = np.asarray(x, float)
    if not tc.groups:
        return float(x[0])
    if tc.type is ContactType.SFCL and len(tc.groups) == 2:
        return float(x[0] - sum(f * np.linalg.norm(x[idx]) for idx, f in tc.groups))
    v = np.concatenate([f * x[idx] for idx, f in tc.groups])
    return float(x[0] - np.linalg.norm(v))


def force_rows(tc):
    return [r for r, cn in enumerate(tc.comps) if cn != "s"]


def support(tc, g) -> float:
    """sup of d·g over the contact's displacement set."""
    zero = np.zeros(3)
    return support_bound(tc, np.asarray(g, float), zero, zero, 0.0)[0]


@dataclass
class CellProof:
    """The forces of one cell: per contact (x0, x1, x2), the force x0 + δ1 x1 + δ2 x2 at the
    rotation ω = ω_c + δ1 b1 + δ2 b2 ((b1, b2) = ``tangent_frame(ω_c)``)."""

    cell: Cell
    xs: list
    bound: float
    tilt: list | None = None      # per contact a ContactTilt (None: untilted)


def torsion(tc, x):
    k = tc.idx("s")
    return 0.0 if k is None else float(x[k])


def robust_margin(tc, X, t) -> float:
    """The cone inequality of x0 + δ1 x1 + δ2 x2 for every ‖δ‖ ≤ t, by the triangle
    inequality: x0_n − t‖(x1_n, x2_n)‖ − (the cone's norm of x0's rest) − t·(its norm of
    (x1, x2)'s rest, Frobenius) ≥ 0 suffices."""
    x0, x1, x2 = (np.asarray(x, float) for x in X)
    head = float(x0[0]) - t * math.hypot(x1[0], x2[0])
    if not tc.groups:
        return head
    if tc.type is ContactType.SFCL and len(tc.groups) == 2:
        return float(head - sum(f * (nrm(x0[idx]) +
                                     t * nrm(np.concatenate([x1[idx], x2[idx]])))
                                for idx, f in tc.groups))
    s0 = s12 = 0.0
    for idx, f in tc.groups:
        a, b, c = x0[idx], x1[idx], x2[idx]
        f2 = f * f
        s0 += f2 * float(a @ a)
        s12 += f2 * (float(b @ b) + float(c @ c))
    return head - math.sqrt(s0) - t * math.sqrt(s12)


def round_parts(tc) -> list:
    """The round parts of a contact's displacement set, as (slot, M, weight): the support of
    the part in a direction g is weight·‖M g‖ — slot 0 the tangent disc (M = Eᵀ, radius
    ``rad``), slot 1 the 3-D ball of a patch cell's curvature remainder (M = I, radius
    ``m2``)."""
    if tc.kind == "disc":
        return [(0, tc.E.T, tc.rad)] if tc.rad > 0 else []
    if tc.kind == "patch":
        return [(sl, M, w) for sl, M, w in ((0, tc.E.T, tc.rad), (1, _EYE3, tc.m2)) if w > 0]
    return []


_EYE3 = np.eye(3)


@dataclass
class ContactTilt:
    """How one contact's support term leans with the rotation (see :func:`support_bound`):
    ``y`` the tilt of a polygon's support (2,), or per round part (slot 0, 1) the direction
    ``ells[slot]`` (‖ℓ‖ ≤ 1, or None: untilted) and its multiplier ``lams[slot]`` > 0."""

    y: np.ndarray | None = None
    ells: tuple = (None, None)
    lams: tuple = (0.0, 0.0)


def support_bound(tc, g0, g1, g2, t, tilt: ContactTilt | None = None) -> tuple[float, np.ndarray]:
    """(U, y): U bounds sup of d·(g0 + δ1 g1 + δ2 g2) − δ·y over the displacement set and
    ‖δ‖ ≤ t, for the tilt y (2,) that the bound hands to the cell's pooled linear term
    (t‖lin + Σ_i y_i‖ in :func:`cell_bound`). Without a tilt, y = 0.

    A polygon (exact for any y): U = max_v [V_v·g0 + t‖(V_v·g1, V_v·g2) − y‖].

    A round part (support w‖M g‖, d = w Mᵀq with ‖q‖ ≤ 1): with a = M g0, B = [M g1, M g2]
    and no tilt, U = w(‖a‖ + t‖B‖_F). With a direction ℓ (‖ℓ‖ ≤ 1) and y = w Bᵀℓ, the part's
    term is w[q·a + δ·Bᵀ(q − ℓ)] ≤ w[q·a + t‖B‖_F ‖q − ℓ‖]; since ‖q − ℓ‖² ≤ 2 − 2 q·ℓ and
    β‖q − ℓ‖ ≤ β²/(2λ) + λ‖q − ℓ‖²/2 for every λ > 0,

        U = w (‖a − tλℓ‖ + tλ + t‖B‖_F²/(2λ)).

    With ℓ = â (the direction of a) and λ = ‖a‖/t this is w(‖a‖ + t²‖B‖²_F/(2‖a‖)): the part's
    first-order change with the rotation moves into the pooled term, where the contacts'
    changes can cancel, and only a second-order term stays."""
    y = np.zeros(2)
    if tc.kind == "fixed":
        return 0.0, y
    if tc.kind == "poly":
        V = tc.verts @ tc.E.T
        if tilt is not None and tilt.y is not None:
            y = np.asarray(tilt.y, float)
        return float(np.max(V @ g0 + t * np.hypot(V @ g1 - y[0], V @ g2 - y[1]))), y
    out = 0.0
    for slot, M, w in round_parts(tc):
        a, b1, b2 = M @ g0, M @ g1, M @ g2
        beta = math.sqrt(float(b1 @ b1 + b2 @ b2))
        ell = None if tilt is None else tilt.ells[slot]
        lam = 0.0 if tilt is None else float(tilt.lams[slot])
        if ell is None or not lam > 0:
            out += w * (nrm(a) + t * beta)
            continue
        ell = np.asarray(ell, float)
        if not (ell.shape == a.shape and float(ell @ ell) <= 1.0):
            return math.inf, y
        out += w * (nrm(a - t * lam * ell) + t * lam + t * beta * beta / (2.0 * lam))
        y = y + w * np.array([ell @ b1, ell @ b2])
    return out, y


def cell_bound(tcs, cell, xs, vbound: float, tilt=None) -> tuple[float, float]:
    """(B + ‖r‖·vbound, ‖r‖) recomputed in numpy; inf when a force leaves its cone.

    With f(δ) = f0 + δ1 f1 + δ2 f2 and ω = ω_c + δ (δ = δ1 b1 + δ2 b2, ‖δ‖ ≤ t):
    ω·T(δ) = ω_c·T0 + δ·(P⊥T0) + Σ_k δ_k ω_c·T_k + Σ_jk δ_j δ_k b_j·T_k, so
    B = ω_c·T0 + t‖(b_k·T0 + ω_c·T_k)_k‖ + t²‖(b_j·T_k)_jk‖_F
        + Σ_i [sup_{d, δ} d·(f0 × ω_c + Σ_k δ_k (f0 × b_k + f_k × ω_c)) + s_i t² ‖(f1, f2)‖_F
               + √(1+t²) η_i (|τ0| + t ‖(τ1, τ2)‖)]
    (the displacement's term d·(f_δ × δ) is the s_i t² one), with each contact's support
    tilted by ``tilt[i]`` (:class:`ContactTilt`, :func:`support_bound`: its tilt y_i joins the
    linear term, t‖(b_k·T0 + ω_c·T_k)_k + Σ_i y_i‖), and the balance residual
    r(δ) = r0 + δ1 r1 + δ2 r2 is bounded by ‖r0‖ + t‖(r1, r2)‖_F.
    """
    wc, t = cell.geometry()
    b1, b2 = tangent_frame(wc)
    Wc, W1, W2 = cross_matrix(wc), cross_matrix(b1), cross_matrix(b2)
    T = np.zeros((3, 3))
    R = np.zeros((3, 3))
    B = 0.0
    pooled = np.zeros(2)
    if tilt is not None and len(tilt) != len(tcs):
        return math.inf, math.inf
    for i, (tc, X) in enumerate(zip(tcs, xs)):
        if len(X) != 3:
            return math.inf, math.inf
        X = [np.asarray(x, float) for x in X]
        if any(x.shape != (tc.q,) for x in X) or \
                not np.isfinite(X[0].sum() + X[1].sum() + X[2].sum()) or \
                not robust_margin(tc, X, t) >= 0:
            return math.inf, math.inf
        f = [tc.F @ x for x in X]
        for k in range(3):
            R[:, k] += f[k]
            T[:, k] += tc.Gh[3:] @ X[k]
        g0 = -Wc @ f[0]
        g1 = -W1 @ f[0] - Wc @ f[1]
        g2 = -W2 @ f[0] - Wc @ f[2]
        sb, yi = support_bound(tc, g0, g1, g2, t, None if tilt is None else tilt[i])
        B += sb
        pooled += yi
        B += tc.s * t * t * nrm((np.concatenate([f[1], f[2]])))
        if tc.eta > 0:
            B += math.sqrt(1 + t * t) * tc.eta * (abs(torsion(tc, X[0])) +
                                                 t * math.hypot(torsion(tc, X[1]), torsion(tc, X[2])))
    lin = np.array([b1 @ T[:, 0] + wc @ T[:, 1], b2 @ T[:, 0] + wc @ T[:, 2]]) + pooled
    quad = np.array([[b1 @ T[:, 1], b1 @ T[:, 2]], [b2 @ T[:, 1], b2 @ T[:, 2]]])
    B += float(wc @ T[:, 0]) + t * nrm((lin)) + t * t * nrm((quad))
    rn = nrm((R[:, 0])) + t * nrm((R[:, 1:]))
    return B + rn * vbound, rn


@dataclass
class TranslationProof:
    xs: list            # per target: per contact forces
    C: float            # the largest torque of these forces at any placement
    residual: float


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
            torque += (nrm((tc.center)) + tc.s) * nrm((f)) + \
                abs(torsion(tc, x))
        target = np.zeros(3)
        target[j] = sgn
        res = max(res, nrm((tot - target)))
        C = max(C, torque)
    if not math.sqrt(3) * res < 0.5:
        return None
    return TranslationProof([[np.asarray(x, float) for x in xs] for xs in xs_all], C, res)


def vbound(tp: TranslationProof, t: float) -> float:
    """The bound on ‖v‖ of a separating twist with ω·ω_c = 1 in a cell of tan-radius t."""
    return math.sqrt(3) * math.sqrt(1 + t * t) * tp.C / (1 - math.sqrt(3) * tp.residual)
