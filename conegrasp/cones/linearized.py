"""Independent Ferrari–Canny check with linearized cones (qhull).

This module is deliberately independent of the conic oracle: it uses no
cvxpy and no Clarabel, only numpy and scipy (``scipy.spatial.ConvexHull``,
i.e. qhull, and ``scipy.optimize.nnls``).

Wrench sets
-----------
For contact i with position r, unit inward normal n and tangents (o, t)
(:func:`conegrasp.cones.models.tangent_frame`), the wrenches of unit normal force
form the set

    W_i = { G_i [1; c] : c ∈ C_i },    G_i the block (3)-(5),

where C_i is the *section* of the friction cone (16)-(19) at f_n = 1:

* FPC  : C_i = {} (no tangential components): W_i is the point [n; r×n];
* PCwF : C_i = {(f_o, f_t) : ‖(f_o, f_t)‖ ≤ μ}, a disc;
* SFCe : C_i = {(f_o, f_t, f_s) : ‖(f_o, f_t)‖²/μ² + f_s²/μ_s² ≤ 1}, the image of the
  unit ball B³ under diag(μ, μ, μ_s);
* SFCl : C_i = {‖(f_o, f_t)‖/μ + |f_s|/μ_s ≤ 1}, the image under diag(μ, μ, μ_s) of
  the bicone D = {‖(a, b)‖ + |c| ≤ 1}.

With K = conv(∪_i W_i), the exact quantity computed by the oracle is the
*signed distance* σ(K) of the origin (see :func:`signed_distance`):

    ζ* = max_{‖u‖=1} min_{w∈K} uᵀw = σ(K)
       = dist(0, K)                        if 0 ∉ int K,
       = −(distance from 0 to ∂K)          if 0 ∈ int K  (minus the L1 Ferrari–Canny quality),

because ζ_i(u) = min_{w∈W_i} uᵀw. σ is antitone in set inclusion:
K ⊂ K' ⇒ σ(K') ≤ σ(K).

Inscribed and circumscribed polytopes (containment proofs)
----------------------------------------------------------
Let N ≥ 3 be the number of edges and θ_k = 2πk/N.

* Disc (PCwF). P_in = conv{(cos θ_k, sin θ_k)} ⊂ unit disc because its vertices
  lie in the (convex) disc. P_out = conv{R(cos θ_k, sin θ_k)} with R = 1/cos(π/N):
  the edge between the vertices at θ_k and θ_{k+1} lies on the line at distance
  R·cos(π/N) = 1 from the centre, so every edge is tangent to the unit circle and
  the disc lies inside P_out.
* Ball (SFCe). P_in = conv of points on the unit sphere (two poles and rings of
  N points at latitudes −π/2 + jπ/L, j = 1..L−1, L = max(2, N/2)) lies in the
  ball since the ball is convex. Writing P_in = ∩_f {x : a_fᵀx ≤ β_f} with unit
  a_f, its inradius about the centre is ρ = min_f β_f > 0, so ρB³ ⊂ P_in, hence
  B³ ⊂ P_in/ρ =: P_out (ρ is computed by qhull in 3-D).
* Bicone (SFCl). D = conv((disc × {0}) ∪ {±e_3}): a point with ‖(a, b)‖ = s and
  |c| ≤ 1 − s is (1 − |c|)·(p, 0) + |c|·(0, 0, sgn c) with ‖p‖ ≤ 1 (the ⊇ part is
  the convexity of D). So P_in = conv((disc-P_in × {0}) ∪ {±e_3}) ⊂ D and
  P_out = conv((disc-P_out × {0}) ∪ {±e_3}) ⊇ conv((disc × {0}) ∪ {±e_3}) = D.

A linear map (diag(μ, μ, μ_s), possibly singular when μ or μ_s = 0) and the
affine map c ↦ G_i [1; c] preserve these inclusions, and so does taking the
convex hull of the union over the contacts. Hence K_in ⊂ K ⊂ K_out and

    σ(K_out) ≤ ζ* ≤ σ(K_in).

If σ(K_in) < 0 the grasp is certainly force-closure; if σ(K_out) > 0 it is
certainly not.

Degenerate point sets
---------------------
qhull needs a full-dimensional point set. The affine rank k of the points is
found first with an SVD; when k < 6, K has no interior (not force-closure,
σ(K) = dist(0, K) ≥ 0) and the distance is computed exactly inside the affine
hull: the origin's offset from the affine hull, combined with its distance to
the k-dimensional hull (qhull in k dimensions, k ≥ 2; an interval for k = 1).
No joggling (``QJ``) is used.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.optimize import nnls
from scipy.spatial import ConvexHull, QhullError

from .models import ContactType, grasp_block, tangent_frame
from ..errors import InputError, SolverError
from ..validate import check_kappa

#: relative singular-value threshold (times the largest) for the affine rank of a point set
RANK_TOL = 1e-10
#: |σ| below this (times the point set's scale) counts as zero when deciding verdicts
ZERO_TOL = 1e-9


# ---------------------------------------------------------------------------
# Cone sections: inscribed and circumscribed polytopes
# ---------------------------------------------------------------------------

def disc_polygon(edges: int, circumscribed: bool) -> np.ndarray:
    """(N, 2) float: vertices of a regular N-gon inscribed in / circumscribing the unit disc."""
    th = 2.0 * np.pi * np.arange(edges) / edges
    R = 1.0 / math.cos(math.pi / edges) if circumscribed else 1.0
    return R * np.column_stack([np.cos(th), np.sin(th)])


@lru_cache(maxsize=None)
def _sphere_points(edges: int) -> tuple[np.ndarray, float]:
    """Points on the unit sphere (poles + latitude rings) and the inradius of their hull."""
    L = max(2, edges // 2)
    pts = [(0.0, 0.0, 1.0), (0.0, 0.0, -1.0)]
    for j in range(1, L):
        beta = -0.5 * np.pi + j * np.pi / L
        for k in range(edges):
            a = 2.0 * np.pi * k / edges
            pts.append((math.cos(beta) * math.cos(a), math.cos(beta) * math.sin(a), math.sin(beta)))
    P = np.array(pts)
    hull = ConvexHull(P)
    rho = float(np.min(-hull.equations[:, -1]))
    return P, rho


def ball_polytope(edges: int, circumscribed: bool) -> np.ndarray:
    """(k, 3) float: vertices of a polytope inside (or containing) the unit ball B³."""
    P, rho = _sphere_points(edges)
    return P / rho if circumscribed else P.copy()


def bicone_polytope(edges: int, circumscribed: bool) -> np.ndarray:
    """(N+2, 3) float: polytope inside (or containing) D = {‖(a, b)‖ + |c| ≤ 1}."""
    ring = np.column_stack([disc_polygon(edges, circumscribed), np.zeros(edges)])
    return np.vstack([ring, [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]])


def section_polytope(ctype: ContactType, mu: float, mu_s: float, edges: int,
                     circumscribed: bool) -> np.ndarray:
    """Vertices of a polytope inside / containing the cone section C_i at f_n = 1.

    Returns
    -------
    (k, q_i - 1) float
        Tangential (and torsional) components [f_o, f_t(, f_s)] of the vertices.
    """
    if ctype is ContactType.FPC:
        return np.zeros((1, 0))
    if ctype is ContactType.PCWF:
        return mu * disc_polygon(edges, circumscribed)
    base = (ball_polytope if ctype is ContactType.SFCE else bicone_polytope)(edges, circumscribed)
    return base * np.array([mu, mu, mu_s])


def wrench_points(grasp, kappa: float = 1.0, edges: int = 16,
                  circumscribed: bool = False) -> np.ndarray:
    """Primitive wrenches of all contacts with linearized cones.

    Parameters
    ----------
    grasp : Grasp
    kappa : float
        Friction reduction rate κ ≥ 1, eq. (10).
    edges : int
        N, edges of the tangential polygon (≥ 3).
    circumscribed : bool
        Circumscribed (outer) instead of inscribed (inner) polytopes.

    Returns
    -------
    (p, 6) float
        Wrenches [f; r×f + f_s n] with unit normal force, duplicates removed.
    """
    mu, mu_s = grasp.friction(kappa)
    out = []
    for i, c in enumerate(grasp.contacts):
        o, t = tangent_frame(c.normal)
        B = grasp_block(c.type, c.position, c.normal, o, t)            # (6, q_i)
        S = section_polytope(c.type, mu[i], mu_s[i], edges, circumscribed)
        F = np.hstack([np.ones((S.shape[0], 1)), S])                  # (k, q_i)
        out.append(F @ B.T)
    W = np.vstack(out)
    return np.unique(W, axis=0)


# ---------------------------------------------------------------------------
# Signed distance of the origin to a convex hull
# ---------------------------------------------------------------------------

def _least_distance(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Point of minimum norm in {x : A x ≤ b} (Lawson–Hanson LDP through NNLS).

    Lawson & Hanson, *Solving Least Squares Problems*, ch. 23: with E = [Gᵀ; hᵀ]
    for G x ≥ h (here G = −A, h = −b) and f = e_{n+1}, solve min ‖E u − f‖,
    u ≥ 0; the residual r gives x = −r[:n]/r[n].
    """
    n = A.shape[1]
    E = np.vstack([-A.T, -b[None, :]])
    f = np.zeros(n + 1); f[-1] = 1.0
    u, _ = nnls(E, f, maxiter=50 * E.shape[1])
    r = E @ u - f
    if abs(r[-1]) < 1e-300:
        raise SolverError("nnls", "least-distance problem reported infeasible")
    return -r[:n] / r[-1]


def _hull_halfspaces(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Facets {x : A x ≤ b} (unit rows) of the hull of a full-dimensional point set."""
    try:
        hull = ConvexHull(points)
    except QhullError as exc:
        raise SolverError("qhull", "QhullError", str(exc).splitlines()[0]) from exc
    return hull.equations[:, :-1], -hull.equations[:, -1]


def signed_distance(points: np.ndarray) -> tuple[float, int]:
    """σ(conv P): distance from 0 to conv P, or minus the distance to its boundary.

    Parameters
    ----------
    points : (p, d) float

    Returns
    -------
    sigma : float
        dist(0, conv P) ≥ 0 if the origin is not interior, −min_f β_f < 0 if it
        is (β_f the facet distances of the hull).
    rank : int
        Affine dimension of the point set.
    """
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[0] == 0:
        raise InputError("points", f"must be a non-empty (p, d) array, got shape {P.shape}")
    d = P.shape[1]
    c = P.mean(axis=0)
    X = P - c
    scale = max(float(np.max(np.abs(P))), 1e-300)
    if P.shape[0] > 1:
        _, S, Vt = np.linalg.svd(X, full_matrices=False)
        k = int(np.sum(S > RANK_TOL * max(S[0], scale)))
    else:
        k, Vt = 0, np.zeros((0, d))
    if k == d:
        A, b = _hull_halfspaces(P)
        if float(np.min(b)) > ZERO_TOL * scale:
            return -float(np.min(b)), k
        return float(np.linalg.norm(_least_distance(A, b))), k
    # flat point set: distance inside the affine hull c + span(V)
    V = Vt[:k].T                                   # (d, k)
    y0 = -c @ V                                    # origin in affine coordinates
    perp = -c - V @ y0
    h2 = float(perp @ perp)
    if k == 0:
        return math.sqrt(h2), k
    Y = X @ V
    if k == 1:
        lo, hi = float(Y.min()), float(Y.max())
        din = max(lo - y0[0], y0[0] - hi, 0.0)
    else:
        A, b = _hull_halfspaces(Y)
        din = float(np.linalg.norm(_least_distance(A, b - A @ y0)))
    return math.sqrt(h2 + din * din), k


# ---------------------------------------------------------------------------
# Public result
# ---------------------------------------------------------------------------

@dataclass
class LinearizedBracket:
    """Bracket of ζ* from linearized cones (qhull Ferrari–Canny).

    Attributes
    ----------
    lower : float
        σ(K_out) ≤ ζ*: from the circumscribed cones (minus their L1 quality
        when force-closure).
    upper : float
        σ(K_in) ≥ ζ*: from the inscribed cones.
    force_closure_inscribed : bool
        The inscribed cones already give force-closure (σ(K_in) < 0): proves it.
    force_closure_circumscribed : bool
        The circumscribed cones give force-closure (σ(K_out) < 0): necessary.
    force_closure : bool or None
        True if proved by the inscribed cones, False if disproved by the
        circumscribed ones, None if the linearization cannot tell.
    rank_inscribed, rank_circumscribed : int
        Affine dimension of the two wrench point sets (6 unless degenerate).
    points_inscribed, points_circumscribed : int
        Number of primitive wrenches.
    edges : int
    kappa : float
    time : float
        Seconds for both hulls.
    """

    lower: float
    upper: float
    force_closure_inscribed: bool
    force_closure_circumscribed: bool
    force_closure: bool | None
    rank_inscribed: int
    rank_circumscribed: int
    points_inscribed: int
    points_circumscribed: int
    edges: int
    kappa: float
    time: float

    @property
    def quality_inscribed(self) -> float:
        """Ferrari–Canny L1 quality −σ(K_in) of the inscribed cones (≤ 0 if not closure)."""
        return -self.upper

    @property
    def quality_circumscribed(self) -> float:
        """Ferrari–Canny L1 quality −σ(K_out) of the circumscribed cones."""
        return -self.lower

    def contains(self, zeta: float, slack: float = 0.0) -> bool:
        """``lower - slack ≤ zeta ≤ upper + slack``."""
        return self.lower - slack <= zeta <= self.upper + slack


def ferrari_canny_bracket(grasp, kappa: float = 1.0, edges: int = 16) -> LinearizedBracket:
    """Bracket ζ* with inscribed and circumscribed linearized cones.

    Parameters
    ----------
    grasp : Grasp
        Fixed contacts.
    kappa : float
        Friction reduction rate κ ≥ 1 (``inf``: frictionless), eq. (10).
    edges : int
        Edges N ≥ 3 of the polygon replacing each tangential disc.

    Returns
    -------
    LinearizedBracket
        With ``lower ≤ ζ* ≤ upper`` (module docstring).
    """
    kappa = check_kappa(kappa)
    if isinstance(edges, bool) or not isinstance(edges, (int, np.integer)) or edges < 3:
        raise InputError("edges", f"must be an integer >= 3, got {edges!r}")
    edges = int(edges)
    t0 = time.perf_counter()
    W_in = wrench_points(grasp, kappa, edges, circumscribed=False)
    W_out = wrench_points(grasp, kappa, edges, circumscribed=True)
    s_in, k_in = signed_distance(W_in)
    s_out, k_out = signed_distance(W_out)
    scale = float(np.max(np.abs(W_out)))
    zero = ZERO_TOL * scale
    fc_in = s_in < -zero
    fc_out = s_out < -zero
    verdict = True if fc_in else (False if not fc_out else None)
    return LinearizedBracket(lower=s_out, upper=s_in, force_closure_inscribed=bool(fc_in),
                             force_closure_circumscribed=bool(fc_out), force_closure=verdict,
                             rank_inscribed=k_in, rank_circumscribed=k_out,
                             points_inscribed=W_in.shape[0], points_circumscribed=W_out.shape[0],
                             edges=edges, kappa=kappa, time=time.perf_counter() - t0)
