"""A certified bracket of ζ* for a force-closure grasp with fixed contacts.

For fixed contacts, ζ(u) = min_i ζ_i(u) = min_{w ∈ K} w·u, where K is the convex
hull of the contacts' unit-normal-force wrench sets W_i = {G_i f : f ∈ FC_i, f_n = 1}
(ζ_i is the minimum of f·d_i over that cone section, :mod:`conegrasp.cones.margin`).
So when the origin is inside K (force-closure),

    ζ* = max_{‖u‖=1} ζ(u) = −r_K,   r_K = the distance from the origin to ∂K,

minus the exact-cone Ferrari–Canny quality. The oracle's sphere ascent gives a
twist u with ζ(u) ≤ ζ* (a lower bound, attained). An upper bound needs a body
*inside* K: every realised wrench w = G f/Σf_n with f in the friction cones lies
in K, so the convex hull Q of finitely many such points has inradius r_Q ≤ r_K,
i.e. ζ* ≤ −r_Q.

:func:`zeta_bracket` builds Q by the expanding-polytope idea (EPA, as in
collision detection's penetration depth): start from the support points of K in
76 fixed directions and in the direction of the ascent's twist; then, repeatedly,
take the facet of Q nearest the origin (outward normal n) and add K's support
point in direction n, which lies beyond that facet unless the facet is already
on ∂K. Support points are closed-form per contact model (the force attaining
max f·d_i on the cone section).

The same support values raise the lower bound: ζ(−n) = −h_K(n) exactly, so every
facet normal explored is a twist with a known value. The ascent can stop at a local
maximum of ζ on the sphere (several exist on some grasps); the best facet twist, polished
by the ascent (``polish``), then replaces it, and the point of ∂K nearest the origin in
its direction joins Q. The loop stops when the bracket is closed to ``rel_tol``, or at its
iteration/time budget; the bracket's ``lower`` and ``twist`` are the value it closes on.

Evidence that plain numpy re-checks (:func:`verify_inner`): the forces of every
point (in their cones, Σ f_n = 1, G f = the point), and Q's facets as vertex
index tuples with their normals: every facet's six vertices lie on its
hyperplane and every point on its inner side (to round-off), and every ridge is
shared by an even number of facets (a closed boundary). Then the ball of radius min facet
distance lies in Q ⊂ K. Qhull (``scipy.spatial.ConvexHull``) only proposes the
facets.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import numpy as np

from ..cones.conic import layout_of
from ..cones.models import ContactType
from .certify import cone_violations

#: the fixed start directions: ±e_k and the 64 (±1, …, ±1)/√6
_START = np.vstack([np.eye(6), -np.eye(6),
                    np.array(list(itertools.product([-1.0, 1.0], repeat=6))) / math.sqrt(6.0)])

#: support points added per rebuild of the hull (beyond the nearest facets)
PER_ROUND = 6

#: a point may lie this far (relative to the points' size) outside a facet's hyperplane
#: in the numpy re-check (qhull's own precision is ~1e-13 here)
FACET_SLACK = 1e-10

#: the same for a hull qhull could build only from joggled input ('QJ': wrench sets with
#: flat pieces, SFCl and FPC contacts, make qhull's merges fail); the bound subtracts it
JOGGLE_SLACK = 1e-8


@dataclass
class ZetaBracket:
    """ζ* ∈ [lower, upper] for a force-closure grasp with fixed contacts.

    Attributes
    ----------
    lower : float
        ζ(u) of ``twist`` (attained): the oracle's, or a better one found here.
    upper : float
        −(inradius of the inner polytope Q), certified by :func:`verify_inner`;
        the oracle's simplex bound when the construction could not be verified.
    points : (k, 6) float
        Vertices of Q (realised unit-normal-force wrenches).
    forces : (k, q) float
        The contact forces realising each point (Σ f_n = 1, in their cones).
    facets : (f, 6) int
        Q's facets as indices into ``points``.
    normals : (f, 6) float
        Their unit outward normals.
    iterations : int
        Support points added after the start.
    verified : bool
        The numpy re-check of Q passed (``upper`` is then Q's bound).
    time : float
        Seconds.
    twist : (6,) float
        The unit twist attaining ``lower``.
    """

    lower: float
    upper: float
    points: np.ndarray
    forces: np.ndarray
    facets: np.ndarray
    normals: np.ndarray
    iterations: int
    verified: bool
    time: float
    twist: np.ndarray = None

    @property
    def relative_gap(self) -> float:
        """(upper − lower)/|lower|: how far ζ* may be from either end, relative."""
        return (self.upper - self.lower) / abs(self.lower) if self.lower else math.inf


def support_points(grasp, kappa: float, V: np.ndarray, blocks=None):
    """K's support points in directions V (k, 6): argmax_{w ∈ K} w·v, with their forces.

    Returns
    -------
    W : (k, 6) float
        The support points.
    F : (k, q) float
        Forces realising them (one contact loaded with unit normal force, the others 0).
    h : (k,) float
        The support values max_{w ∈ K} w·v.
    """
    V = np.atleast_2d(np.asarray(V, float))
    mu, mu_s = grasp.friction(kappa)
    if blocks is None:
        G = grasp.grasp_matrix()
        blocks = [G[:, sl] for sl in grasp.block_slices()]
    k = len(V)
    q = sum(B.shape[1] for B in blocks)
    best = np.full(k, -np.inf)
    W = np.zeros((k, 6))
    F = np.zeros((k, q))
    off = 0
    for i, (c, Gi) in enumerate(zip(grasp.contacts, blocks)):
        qi = Gi.shape[1]
        D = V @ Gi                                    # movements d_i = G_iᵀ v
        Fi = np.zeros((k, qi))
        Fi[:, 0] = 1.0
        if c.type is not ContactType.FPC:
            dt = D[:, 1:3]
            ndt = np.linalg.norm(dt, axis=1)
            unit_t = np.where(ndt[:, None] > 0, dt / np.where(ndt > 0, ndt, 1.0)[:, None], 0.0)
            if c.type is ContactType.PCWF:
                Fi[:, 1:3] = mu[i] * unit_t
            elif c.type is ContactType.SFCE:
                a = np.column_stack([mu[i] * dt, mu_s[i] * D[:, 3]])
                na = np.linalg.norm(a, axis=1)
                g = np.where(na[:, None] > 0, a / np.where(na > 0, na, 1.0)[:, None], 0.0)
                Fi[:, 1:3] = mu[i] * g[:, :2]
                Fi[:, 3] = mu_s[i] * g[:, 2]
            else:  # SFCl: the cone section's extreme points are the friction circle and ±μ_s
                fric = mu[i] * ndt >= mu_s[i] * np.abs(D[:, 3])
                Fi[:, 1:3] = np.where(fric[:, None], mu[i] * unit_t, 0.0)
                Fi[:, 3] = np.where(fric, 0.0, mu_s[i] * np.sign(D[:, 3]))
        val = np.einsum("kq,kq->k", Fi, D)
        upd = val > best
        best[upd] = val[upd]
        W[upd] = Fi[upd] @ Gi.T
        F[upd] = 0.0
        F[np.ix_(upd, np.arange(off, off + qi))] = Fi[upd]
        off += qi
    return W, F, best


def _facet_planes(P: np.ndarray, facets: np.ndarray, normals=None):
    """Unit normals and offsets of each facet's hyperplane, oriented with the origin on the
    inner side: from the given normals, else the null vector of the facet's edges."""
    V = P[facets]                                     # (f, 6, 6)
    if normals is None:
        E = V[:, 1:, :] - V[:, :1, :]                 # (f, 5, 6)
        n = np.linalg.svd(E)[2][:, -1, :]
    else:
        n = np.asarray(normals, float)
        n = n / np.linalg.norm(n, axis=1, keepdims=True)
    off = np.einsum("fd,fd->f", n, V[:, 0, :])
    flip = off < 0
    n[flip] *= -1.0
    off[flip] *= -1.0
    return n, off, V


def verify_inner(grasp, kappa: float, points, forces, facets,
                 normals=None, slack: float = FACET_SLACK) -> tuple[bool, float, str]:
    """Re-check an inner polytope Q ⊂ K in plain numpy; return (ok, inradius bound, message).

    Checks: each point is realised by its forces (G f = point, Σ f_n = 1, f in the
    friction cones to round-off); each facet's six vertices lie on its hyperplane (the
    given unit normal, or the null vector of its edges) and every point lies on the
    origin's side of it, within ``slack`` (:data:`FACET_SLACK`) of the points' size; no facet is listed twice and every
    ridge (5 of a facet's vertices) belongs to an even number of facets (two, or four
    where qhull triangulated coplanar pieces): the facets then form a closed cycle on the
    boundary of Q, which (a 5-sphere) they must cover whole. The bound is the smallest
    facet distance minus the slack.
    """
    P = np.asarray(points, float)
    F = np.asarray(forces, float)
    T = np.asarray(facets, int)
    if P.ndim != 2 or P.shape[1] != 6 or T.ndim != 2 or T.shape[1] != 6 or len(T) == 0:
        return False, 0.0, "malformed points or facets"
    G = grasp.grasp_matrix()
    mu, mu_s = grasp.friction(kappa)
    lay = layout_of(grasp)
    size = float(np.max(np.linalg.norm(P, axis=1)))
    eps = slack * max(size, 1e-300)
    if np.max(np.abs(F @ G.T - P)) > eps:
        return False, 0.0, "a point is not realised by its forces"
    if np.max(np.abs(F[:, lay.index.qn].sum(axis=1) - 1.0)) > 1e-12:
        return False, 0.0, "a point's normal forces do not sum to 1"
    if float(np.max(cone_violations(lay, F, mu, mu_s))) > 1e-12:
        return False, 0.0, "a force lies outside its friction cone"
    if normals is not None and np.shape(normals) != (len(T), 6):
        return False, 0.0, "one normal per facet expected"
    n, off, V = _facet_planes(P, T, normals)
    if not np.all(np.isfinite(off)):
        return False, 0.0, "a facet has no hyperplane"
    if float(np.max(np.abs(np.einsum("fkd,fd->fk", V, n) - off[:, None]))) > eps:
        return False, 0.0, "a facet's vertices are not on its hyperplane"
    if float(np.max(P @ n.T - off[None, :])) > eps:
        return False, 0.0, "a point lies outside a facet"
    Ts = np.sort(T, axis=1)
    if len(np.unique(Ts, axis=0)) != len(T):
        return False, 0.0, "a facet is listed twice"
    ridges = np.concatenate([np.delete(Ts, d, axis=1) for d in range(6)])   # (6f, 5), sorted
    _, counts = np.unique(ridges, axis=0, return_counts=True)
    if np.any(counts % 2):
        return False, 0.0, "the facets do not close"
    r = float(np.min(off)) - eps
    if not r > 0:
        return False, 0.0, "the origin is not inside the polytope"
    return True, r, f"ball of radius {r:.6g} inside the realised polytope"


def _odd_facets(simplices: np.ndarray, equations: np.ndarray):
    """qhull's facets without the simplices it lists twice: 'Qt' triangulates a merged facet
    and may leave degenerate (zero-volume) simplices in pairs. A pair adds each of its ridges
    twice, so the boundary stays closed without it; the numpy re-check decides."""
    Ts = np.sort(simplices, axis=1)
    _, first, inv, counts = np.unique(Ts, axis=0, return_index=True, return_inverse=True,
                                      return_counts=True)
    if np.all(counts == 1):
        return simplices, equations
    keep = np.sort(first[counts % 2 == 1])
    return simplices[keep], equations[keep]


def zeta_bracket(grasp, kappa: float, twist, zeta_lower: float, *, rel_tol: float = 1e-7,
                 max_iter: int = 60, time_limit: float = 30.0, polish=None) -> ZetaBracket:
    """Certified ζ* ∈ [lower, upper] for a force-closure grasp (see the module docstring).

    Parameters
    ----------
    twist : (6,) float
        The oracle's ascent twist u (ζ(u) = ``zeta_lower`` < 0).
    rel_tol : float
        Stop when (upper − lower)/|lower| ≤ rel_tol.
    max_iter : int
        Budget of support points added (the result depends only on it and rel_tol).
    time_limit : float
        Seconds: a safety stop only (the answer would then depend on the machine).
    polish : callable, optional
        ``polish(u) -> (u', ζ(u'))``: a local ascent from a twist (the oracle's), run from
        the best facet twist whenever that beats the lower bound.
    """
    from scipy.spatial import ConvexHull, QhullError

    t0 = time.perf_counter()
    G = grasp.grasp_matrix()
    blocks = [G[:, sl] for sl in grasp.block_slices()]
    u_low = np.asarray(twist, float)
    lower = float(zeta_lower)
    V = np.vstack([_START, -u_low[None, :] / np.linalg.norm(u_low)])
    P, F, _ = support_points(grasp, kappa, V, blocks)
    scale = max(float(np.max(np.abs(P))), 1e-300)
    _, keep = np.unique(np.round(P / scale, 12), axis=0, return_index=True)
    P, F = P[np.sort(keep)], F[np.sort(keep)]
    snaps = []  # every hull: (P, F, facets, normals, it, joggled); verified from the last back
    it = 0
    while True:
        hull = None
        for opts in ("Qt", "QJ1e-13", "Qt Q12"):
            try:
                hull = ConvexHull(P, qhull_options=opts)
                break
            except (QhullError, ValueError):
                continue
        if hull is None:
            break
        facets, eq = _odd_facets(hull.simplices, hull.equations)
        normals, off = eq[:, :6], -eq[:, -1]
        snaps.append((P, F, facets, normals, it, opts.startswith("QJ")))
        r_best = float(np.min(off))
        if it >= max_iter or time.perf_counter() - t0 > time_limit:
            break
        if -lower - r_best <= rel_tol * -lower:
            # closed, if this hull re-checks (a joggled one may not: then go on adding points)
            if verify_inner(grasp, kappa, P, F, facets, normals,
                            JOGGLE_SLACK if snaps[-1][-1] else FACET_SLACK)[0]:
                break
            snaps.pop()
        # support points beyond the nearest facets (a few per rebuild of the hull)
        near = np.argsort(off)[:PER_ROUND]
        S, FS, H = support_points(grasp, kappa, normals[near], blocks)
        # their twists: ζ(−n) = −h_K(n), a lower bound attained; the best one polished
        k = int(np.argmin(H))
        if -H[k] > lower:
            cand = -normals[near[k]] / np.linalg.norm(normals[near[k]])
            zc = float(-H[k])
            if polish is not None:
                u2, z2 = polish(cand)
                if z2 > zc:
                    cand, zc = np.asarray(u2, float) / np.linalg.norm(u2), float(z2)
            if zc > lower:
                lower, u_low = zc, cand
                # the point of ∂K nearest the origin in the new twist's direction
                S1, F1, H1 = support_points(grasp, kappa, -u_low[None, :], blocks)
                S, FS = np.vstack([S, S1]), np.vstack([FS, F1])
                H = np.concatenate([H, [math.inf]])
        beyond = H > np.concatenate([off[near], np.full(len(H) - len(near), -math.inf)]) \
            * (1 + 1e-12)
        if not np.any(beyond):
            break  # the nearest facets are on ∂K already
        n_old = len(P)
        P, F = np.vstack([P, S[beyond]]), np.vstack([F, FS[beyond]])
        _, keep = np.unique(np.round(P / scale, 12), axis=0, return_index=True)
        keep = np.sort(keep)
        if len(keep) == n_old:
            break  # nothing new
        it += len(keep) - n_old
        P, F = P[keep], F[keep]
    if lower > zeta_lower:   # the value attained, recomputed from d = Gᵀu (plain numpy)
        lower = max(float(zeta_lower), grasp.margin(u_low, kappa))
    for P, F, facets, normals, it, joggled in reversed(snaps):
        ok, r, _ = verify_inner(grasp, kappa, P, F, facets, normals,
                                JOGGLE_SLACK if joggled else FACET_SLACK)
        if ok:
            break
    else:
        return ZetaBracket(lower, math.nan, P, F, np.zeros((0, 6), int),
                           np.zeros((0, 6)), it, False, time.perf_counter() - t0, u_low)
    upper = float(max(-r, lower))
    return ZetaBracket(lower, upper, P, F, facets, normals, it, ok,
                       time.perf_counter() - t0, u_low)
