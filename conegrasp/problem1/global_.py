"""Certified bounds on ζ* over whole contact regions (global Problem 1 and 2).

Algorithm 1 of the paper is a local search: when it reports force-closure, a
worse placement may exist elsewhere in the regions. This module *proves*
bounds instead. Problem (40) in epigraph form,

    maximise t  subject to  ζ_i(u, r_i) ≥ t  (i = 1..m),  ‖u‖² = 1,  r_i ∈ R_i,

is a small non-convex quadratically constrained program (QCQP) when the
regions are planar discs: the movement δ_i = ε + φ × r_i (12) is bilinear in
(u, r_i), and each ζ_i ≥ t is written with second-order cones on auxiliary variables,

    FPC   d_n − t ≥ 0                                           (36)
    PCwF  s = d_n − t ≥ 0,  √(μ²(d_o² + d_t²)) ≤ s                (37)
    SFCl  s ≥ 0,  √(μ²(d_o² + d_t²)) ≤ s,  μ_s|d_s| ≤ s           (38)
    SFCe  s ≥ 0,  √(μ²(d_o² + d_t²) + μ_s² d_s²) ≤ s              (39)

with d_v = v·ε + (r0×v)·φ + Σ_j p_j (E_j×v)·φ for the region point
r = r0 + E p, ‖p‖ ≤ ρ. SCIP (through ``pyscipopt``), a spatial
branch-and-bound solver, solves it globally. What each bound rests on:

* **Upper bound** ``zeta_upper`` — SCIP's dual bound, which covers every unit
  twist and every placement in the regions. It is exact up to SCIP's own
  floating-point tolerances (feasibility tolerance :data:`SCIP_FEASTOL`,
  absolute/relative gap :data:`SCIP_GAP`; SCIP's LP tolerances); SCIP
  prunes a node only when it is infeasible by more than the feasibility
  tolerance, so genuine placements are never cut off, but its LP bounds are
  computed in floating point without a safe (directed-rounding) correction:
  this is *not* an interval-arithmetic proof (SCIP's exact mode covers linear
  problems only). As a cushion against that round-off the reported bound adds
  :data:`SAFETY` × (1 + B) (B: the Cauchy–Schwarz bound on |t|; 1.2e-7 on the
  wedge) — a heuristic margin, not derived. Force-closure over the whole
  regions is declared (``certified=True``) only when this padded upper bound
  is below zero; the bound is at least the verified witness value.
* **Lower bound** ``zeta_lower`` — a witness re-verified in numpy: SCIP's (or a
  local search's) twist is normalised, its placement is projected into the
  regions, and min_i ζ_i is recomputed with :func:`conegrasp.cones.models.margins`.
  A non-negative witness is confirmed by the fixed-contact oracle
  (:class:`conegrasp.oracle.Oracle`) at that placement, whose certificate is
  itself checked in numpy.

Problem 2 (ρ^S) is handled by :func:`solve_problem2_global` through *sign
decisions* (:func:`decide_sign`): at each radius SCIP only needs to prove
ζ* < 0 (objective limit −2·pad, "infeasible" is the proof) or to exhibit a
placement with ζ ≥ 0 (stop at the first such solution), which is much faster
than closing the gap. The sign does not depend on how twists are normalised
or where the origin is, so sign decisions use a *balanced frame* (origin at
the contacts' centroid, lengths in units of :meth:`Grasp.scale`), in which
SCIP's proofs near ρ^S were 30–70× faster on the wedge (1–2 s instead of
50–120 s at ρ^S − 10⁻³). Nested regions make both answers monotone in ρ: a
proof at ρ covers every smaller radius (``rho_s_lower``), a witness at ρ
bounds ρ^S from above (``rho_s_upper``).

Measured (2 cores, ``experiments/bench_global.py``): wedge Problem 1 at
ρ = 0..4 in 0.4–2.4 s (relative gap 10⁻³), its ρ^S bracket [2.49902, 2.5]
(width 10⁻³) in ≈ 10 s and of width 10⁻⁴ in ≈ 32 s; pipe Problem 1 at ρ = 0
and 3 in 1.7 and 9 s, its ρ^S bracket [1.88728, 1.88818] in ≈ 45 s. Posing ρ^S directly as one problem (``rho_variable=True``:
minimise ρ such that some placement admits a unit twist with every ζ_i ≥ 0)
also works but needed 51 s to close an absolute gap of 10⁻³ (world frame), so
the bisection on sign decisions is the default.

Where the method applies: contacts that stay fixed (:class:`FixedRegion`),
planar discs (:class:`~conegrasp.surfaces.plane.DiscRegion`) and patches of
:class:`~conegrasp.surfaces.parametric.Cylinder` and
:class:`~conegrasp.surfaces.parametric.Torus` (the pipe of Example 2). A curved
point is written algebraically with auxiliary unit-circle variables
(c, s) = (cos θ, sin θ), c² + s² = 1, an exact arc cut, and for the torus the
products w = c_tube·(c, s)_sweep; then δ_i, d_n = n·δ_i, the tangential part
δ_i − d_n n and d_s = n·φ are bilinear definitions, the cones are written in
norm form ‖μ δ_t‖ ≤ d_n − t (with the squared form SCIP's points could
overstate ζ by √feastol), and the region is ‖r(z) − r0‖² ≤ ρ² inside the
patch's parameter box. Spheres, general parametric patches and mesh regions
raise :class:`~conegrasp.errors.InputError` on the field ``method`` (a mesh
region would need a disjunction over triangles, one binary per triangle); so
does the direct ρ^S model (``rho_variable``) for curved regions.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from ..cones.models import ContactType, as_scalar, tangent_frame
from ..errors import InputError, SolverError
from ..grasp import check_kappa, check_rho
from ..oracle import Oracle
from ..uncertain import UncertainGrasp
from .local import Problem1Result, _Evaluator, _progress, _pull_inside, decoupled_local
from ..surfaces import DiscRegion, FixedRegion
from ..numerics import DEFAULT, Tolerances

SCIP_FEASTOL = 1e-9
"""SCIP ``numerics/feastol``: allowed violation of each constraint."""

SCIP_FEASTOL_CURVED = 1e-6
"""``numerics/feastol`` for bounds on ζ* with cylinder/torus regions: at 1e-9 SCIP's
LPs hit "numerical troubles" there and the dual bound stalled (pipe, ρ = 1: no
progress in 60 s); at 1e-6 the same model closes in 1-4 s. A looser feasibility
tolerance only enlarges the relaxed feasible set, so the dual bound stays an
upper bound; witnesses are re-verified in numpy either way."""

SCIP_FEASTOL_CURVED_SIGN = 1e-7
"""``numerics/feastol`` for sign decisions with cylinder/torus regions: at 1e-6
SCIP's points overstated ζ by ~1e-4 near ρ^S, so it kept returning
non-witnesses; 1e-7 proves ρ = 1.5 on the pipe in 7 s."""

SCIP_GAP = 1e-9
"""SCIP ``limits/gap`` and ``limits/absgap`` (relative / absolute)."""

SAFETY = 1e-9
"""Relative safety margin added to SCIP's dual bound, times (1 + B)."""

DEFAULT_TIME_LIMIT = 120.0
"""Seconds SCIP may spend on one model."""


def _require_scip():
    try:
        import pyscipopt  # noqa: F401
    except ImportError as exc:  # pragma: no cover - installed in the project
        raise InputError("method", "the global method needs SCIP: pip install pyscipopt") from exc
    return pyscipopt


# ---------------------------------------------------------------------------
# model
# ---------------------------------------------------------------------------

@dataclass
class GlobalModel:
    """The SCIP model of (40) in epigraph form, with handles to its variables.

    Attributes
    ----------
    model : pyscipopt.Model
    u : list of 6 pyscipopt.Variable
        Twist [ε; φ].
    t : pyscipopt.Variable
        Epigraph variable (the objective, maximised) — or ``None`` when the
        model minimises the radius (``rho_variable=True``).
    p : list of (list of pyscipopt.Variable)
        Region parameters of each contact (empty for fixed contacts).
    rho_var : pyscipopt.Variable or None
        The radius as a variable (direct ρ^S model).
    regions : list of Region
    bound : float
        B, the a-priori bound |t| ≤ B (Cauchy–Schwarz).
    kappa, rho : float
    origin : (3,) float
        Origin of the model's frame (0 unless ``balanced``).
    length : float
        Length unit of the model's frame (1 unless ``balanced``).
    """

    model: object
    u: list
    t: object
    p: list
    rho_var: object
    regions: list
    bound: float
    kappa: float
    rho: float
    problem: UncertainGrasp = field(repr=False, default=None)
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    length: float = 1.0
    param_maps: list = field(default_factory=list, repr=False)

    def to_world(self, u, ps):
        """Map a model solution (ũ, p̃) to the world twist and region parameters.

        Returns
        -------
        u : (6,) float
            [ε; φ] with ε = ε̃ − φ × c, φ = φ̃ / L (not normalised).
        ps : list of (dim_i,) float
        """
        u = np.asarray(u, float)
        phi = u[3:] / self.length
        eps = u[:3] - np.cross(phi, self.origin)
        maps = self.param_maps or [None] * len(ps)
        out = [np.asarray(p, float) * self.length if f is None else f(np.asarray(p, float))
               for p, f in zip(ps, maps)]
        return np.concatenate([eps, phi]), out

    def twist_map(self) -> np.ndarray:
        """(6, 6) float: M with ũ = M u (identity unless ``balanced``)."""
        c = self.origin
        cx = np.array([[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]])
        M = np.eye(6)
        M[:3, 3:] = -cx
        M[3:, 3:] *= self.length
        return M

    def world_bound(self, t_upper: float) -> float:
        """A bound on ζ* (unit world twists) from a bound t_upper on the model's optimum.

        ζ_i is positively homogeneous, so ζ(u) = ‖Mu‖ ζ(Mu/‖Mu‖); for t_upper < 0
        this gives ζ* ≤ σ_min(M) t_upper, for t_upper ≥ 0 ζ* ≤ σ_max(M) t_upper.
        """
        sv = np.linalg.svd(self.twist_map(), compute_uv=False)
        return float((sv[-1] if t_upper < 0 else sv[0]) * t_upper)


def _curved_kind(rg) -> str | None:
    """``"cylinder"`` / ``"torus"`` for a patch region of those surfaces, else None."""
    if type(rg).__name__ != "PatchRegion":
        return None
    from ..surfaces.parametric import Cylinder, Torus
    if isinstance(rg.surface, Cylinder):
        return "cylinder"
    if isinstance(rg.surface, Torus):
        return "torus"
    return None


def _check_regions(regions, rho_variable: bool = False):
    for i, rg in enumerate(regions):
        if isinstance(rg, (FixedRegion, DiscRegion)) or getattr(rg, "dim", None) == 0:
            continue
        if _curved_kind(rg) is not None and not rho_variable:
            continue
        where = type(rg).__name__
        if type(rg).__name__ == "PatchRegion":
            where += f" of a {type(rg.surface).__name__}"
        raise InputError("method", "the global method supports fixed contacts, planar discs and "
                         "cylinder/torus patches (the direct rho^S model: planar discs only); "
                         f"contact {i} lies on a {where}")


def _angle_box(lo: float, hi: float) -> tuple[float, float, float, float]:
    """Bounds (cmin, cmax, smin, smax) of cos and sin over the angle interval [lo, hi]."""
    if hi - lo >= 2 * math.pi:
        return -1.0, 1.0, -1.0, 1.0
    ang = [lo, hi] + [k * math.pi / 2 for k in range(math.floor(lo / (math.pi / 2)),
                                                      math.ceil(hi / (math.pi / 2)) + 1)
                      if lo <= k * math.pi / 2 <= hi]
    cs, sn = [math.cos(x) for x in ang], [math.sin(x) for x in ang]
    return min(cs), max(cs), min(sn), max(sn)


def _unit_circle(m, pyscipopt, name, lo, hi):
    """Variables (c, s) = (cos θ, sin θ) for θ ∈ [lo, hi]: c² + s² = 1 and the arc cut.

    On the unit circle, m·(c, s) ≥ cos(w/2) (m the arc's mid direction, w its
    width ≤ 2π) holds exactly on the arc.
    """
    cmin, cmax, smin, smax = _angle_box(lo, hi)
    c = m.addVar(f"{name}_c", lb=cmin, ub=cmax)
    s = m.addVar(f"{name}_s", lb=smin, ub=smax)
    m.addCons(c * c + s * s <= 1.0, name=f"{name}_le")
    m.addCons(c * c + s * s >= 1.0, name=f"{name}_ge")
    if hi - lo < 2 * math.pi:
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        m.addCons(math.cos(mid) * c + math.sin(mid) * s >= math.cos(half), name=f"{name}_arc")
    return c, s


def _wrap_near(angle: float, ref: float) -> float:
    return ref + (angle - ref + math.pi) % (2 * math.pi) - math.pi


def _curved_point(m, pyscipopt, rg, i):
    """Aux variables z, point r(z) and normal n(z) (expressions) of a cylinder/torus patch.

    Cylinder: r = c + R (C x + S y) + s a, n = −σ (C x + S y), C² + S² = 1.
    Torus: r = c + R (cv x + sv y) + a (w1 x + w2 y) + a sp·axis,
    n = −σ (w1 x + w2 y + sp·axis), with w1 = cp·cv, w2 = cp·sv and two unit
    circles (cp, sp), (cv, sv) for the tube and sweep angles. Angles are
    limited to the region's parameter box (an enclosure of the ball).

    Returns
    -------
    z : list of Variable
    r, n : list of 3 Expr
    to_params : callable (values of z) -> (2,) region parameters
    """
    surf = rg.surface
    (a0, a1), (b0, b1) = rg.bounds()
    p0 = rg.p0
    sg = surf._sgn
    x, y, ax, ctr = surf.x_dir, surf.y_dir, surf.axis, surf.center
    if _curved_kind(rg) == "cylinder":
        C, S = _unit_circle(m, pyscipopt, f"cyl{i}", a0, a1)
        sv_ = m.addVar(f"cyl{i}_len", lb=b0, ub=b1)
        R = surf.radius
        r = [float(ctr[k]) + R * float(x[k]) * C + R * float(y[k]) * S + float(ax[k]) * sv_
             for k in range(3)]
        n = [-sg * float(x[k]) * C - sg * float(y[k]) * S for k in range(3)]

        def to_params(v):
            return np.array([_wrap_near(math.atan2(v[1], v[0]), p0[0]), v[2]])
        return [C, S, sv_], r, n, to_params
    R, a = surf.major_radius, surf.minor_radius
    cp, sp = _unit_circle(m, pyscipopt, f"tor{i}_tube", a0, a1)
    cv, sv = _unit_circle(m, pyscipopt, f"tor{i}_sweep", b0, b1)
    w1 = m.addVar(f"tor{i}_w1", lb=-1.0, ub=1.0)
    w2 = m.addVar(f"tor{i}_w2", lb=-1.0, ub=1.0)
    m.addCons(w1 == cp * cv, name=f"tor{i}_w1def")
    m.addCons(w2 == cp * sv, name=f"tor{i}_w2def")
    r = [float(ctr[k]) + R * float(x[k]) * cv + R * float(y[k]) * sv + a * float(x[k]) * w1
         + a * float(y[k]) * w2 + a * float(ax[k]) * sp for k in range(3)]
    n = [-sg * (float(x[k]) * w1 + float(y[k]) * w2 + float(ax[k]) * sp) for k in range(3)]

    def to_params(v):
        return np.array([_wrap_near(math.atan2(v[1], v[0]), p0[0]),
                         _wrap_near(math.atan2(v[3], v[2]), p0[1])])
    return [cp, sp, cv, sv, w1, w2], r, n, to_params


def _t_bound(centers, mu, mu_s, rho_max: float) -> float:
    """B ≥ |ζ_i(u, r)| for ‖u‖ ≤ 1 and r in the regions (Cauchy–Schwarz)."""
    B = 0.0
    for c, m, ms in zip(centers, mu, mu_s):
        R = float(np.linalg.norm(c)) + rho_max
        B = max(B, (1.0 + m) * math.sqrt(1.0 + R * R) + ms)
    return B


def build_global_model(problem: UncertainGrasp, kappa: float = 1.0, rho: float = 0.0, *,
                       rho_variable: bool = False, rho_max: float | None = None,
                       zeta_floor: float = 0.0, balanced: bool = False,
                       world_norm: bool = False, feastol: float | None = None,
                       verbose: bool = False) -> GlobalModel:
    """Build the SCIP model of Problem 1 (epigraph form of (40)) without solving it.

    Parameters
    ----------
    problem : UncertainGrasp
    kappa : float
        Friction reduction rate κ ≥ 1 (eq. (10)).
    rho : float
        Region radius ρ ≥ 0 (length units). With ``rho_variable`` it is only
        used to build the regions' geometry (any radius > 0 will do).
    rho_variable : bool
        Build the direct ρ^S model instead: minimise ρ subject to
        ζ_i(u, r_i) ≥ ``zeta_floor`` for all i, ‖u‖² = 1, ‖p_i‖ ≤ ρ ≤ ``rho_max``.
    rho_max : float, optional
        Upper bound on the radius variable (default: ``rho``).
    zeta_floor : float
        Right-hand side of ζ_i ≥ zeta_floor in the direct model.
    balanced : bool
        Pose the model in the *balanced frame*: origin at the contacts'
        centroid c, lengths divided by L = :meth:`Grasp.scale`, twist
        ũ = [ε + φ × c; L φ] (so that δ_i, hence every ζ_i, is unchanged).
        The map u ↦ ũ is a linear bijection, so the *sign* of the optimum
        (force-closure or not) is the same as for (40), but ‖ũ‖ = 1 is a
        different normalisation and t is not ζ*. Better conditioned; used for
        sign decisions. :meth:`GlobalModel.to_world` maps solutions back.
    world_norm : bool
        With ``balanced``, keep the world normalisation ‖u‖ = 1 of (40),
        written as ‖M⁻¹ũ‖² = 1 in the balanced variables: t is then ζ*
        itself, with the better-conditioned variables.
    feastol : float, optional
        SCIP ``numerics/feastol`` (default :data:`SCIP_FEASTOL`, or
        :data:`SCIP_FEASTOL_CURVED` with cylinder/torus regions).
    verbose : bool
        Let SCIP print its log.

    Returns
    -------
    GlobalModel

    Raises
    ------
    InputError
        If a region is neither fixed nor a planar disc (field ``method``).
    """
    pyscipopt = _require_scip()
    kappa = check_kappa(kappa)
    rho = check_rho(rho)
    rmax = rho if rho_max is None else check_rho(rho_max, "rho_max")
    regions = problem.regions(rmax if rho_variable else rho)
    _check_regions(regions, rho_variable)
    grasp = problem.grasp
    mu, mu_s = grasp.friction(kappa)
    if balanced:
        origin, L = grasp.positions.mean(axis=0), grasp.scale()
    else:
        origin, L = np.zeros(3), 1.0
    mu_s = mu_s / L
    B = _t_bound([(rg.center - origin) / L for rg in regions], mu, mu_s, rmax / L)
    if balanced and world_norm:  # t is ζ* of unit world twists
        B = _t_bound([rg.center for rg in regions], mu, mu_s * L, rmax)

    m = pyscipopt.Model("conegrasp-global")
    if not verbose:
        m.hideOutput()
    curved = any(_curved_kind(rg) is not None and rg.rho > 0 for rg in regions)
    if feastol is None:
        feastol = SCIP_FEASTOL_CURVED if curved else SCIP_FEASTOL
    m.setParam("numerics/feastol", float(feastol))
    m.setParam("limits/gap", SCIP_GAP)
    m.setParam("limits/absgap", SCIP_GAP)

    tmp = GlobalModel(None, [], None, [], None, regions, 0.0, kappa, rho, problem, origin, L)
    M = tmp.twist_map()
    umax = float(np.linalg.norm(M, 2)) if (world_norm and balanced) else 1.0  # bound on ‖ũ‖
    if world_norm and balanced:
        # ‖M⁻¹ũ‖² = 1: the world normalisation of (40) written in the balanced variables
        Minv = np.linalg.inv(M)
        Q = Minv.T @ Minv
        box = np.linalg.norm(M, axis=1)
        u = [m.addVar(f"u{j}", lb=-box[j], ub=box[j]) for j in range(6)]
        norm2 = pyscipopt.quicksum(float(Q[a, b]) * u[a] * u[b] for a in range(6) for b in range(6)
                                   if abs(Q[a, b]) > 0.0)
    else:
        u = [m.addVar(f"u{j}", lb=-1.0, ub=1.0) for j in range(6)]
        norm2 = pyscipopt.quicksum(x * x for x in u)
    eps, phi = u[:3], u[3:]
    m.addCons(norm2 <= 1.0, name="unit_le")
    m.addCons(norm2 >= 1.0, name="unit_ge")
    if rho_variable:
        t = None
        rho_var = m.addVar("rho", lb=0.0, ub=rmax / L)
        m.setObjective(rho_var, sense="minimize")
    else:
        rho_var = None
        t = m.addVar("t", lb=-B, ub=B)
        m.setObjective(t, sense="maximize")

    ps, maps = [], []
    for i, (c, rg) in enumerate(zip(grasp.contacts, regions)):
        if _curved_kind(rg) is not None and rg.rho > 0:
            z, to_params = _add_curved_contact(m, pyscipopt, i, c, rg, eps, phi, t, origin, L,
                                               umax, B, mu[i], mu_s[i])
            ps.append(z)
            maps.append(to_params)
            continue
        maps.append(None if isinstance(rg, DiscRegion) else (lambda v: np.asarray(v, float)))
        n = np.asarray(rg.center_normal, float)
        r0 = (np.asarray(rg.center, float) - origin) / L
        movable = isinstance(rg, DiscRegion) and (rho_variable or rg.rho > 0)
        if movable:
            lim = (rmax if rho_variable else rg.rho) / L
            p = [m.addVar(f"p{i}_{j}", lb=-lim, ub=lim) for j in range(2)]
            if rho_variable:
                m.addCons(p[0] * p[0] + p[1] * p[1] <= rho_var * rho_var, name=f"ball{i}")
            else:
                m.addCons(p[0] * p[0] + p[1] * p[1] <= lim ** 2, name=f"ball{i}")
            E = rg.E
        else:
            p, E = [], np.zeros((3, 0))
        ps.append(p)
        R = float(np.linalg.norm(r0)) + (rmax if movable else 0.0)
        dbound = umax * math.sqrt(1.0 + R * R)

        def movement(v, name):
            expr = pyscipopt.quicksum(float(v[a]) * eps[a] for a in range(3))
            w = np.cross(r0, v)
            expr += pyscipopt.quicksum(float(w[a]) * phi[a] for a in range(3))
            for j, pj in enumerate(p):
                cj = np.cross(E[:, j], v)
                expr += pyscipopt.quicksum(float(cj[a]) * pj * phi[a] for a in range(3)
                                           if cj[a] != 0.0)
            d = m.addVar(name, lb=-dbound, ub=dbound)
            m.addCons(d == expr, name=f"def_{name}")
            return d

        dn = movement(n, f"dn{i}")
        lhs = dn if t is None else dn - t
        floor = zeta_floor if t is None else 0.0
        if c.type is ContactType.FPC:
            m.addCons(lhs >= floor, name=f"zeta{i}")
            continue
        o, tt = tangent_frame(n)
        do = movement(o, f"do{i}")
        dt = movement(tt, f"dt{i}")
        s = m.addVar(f"s{i}", lb=0.0, ub=2 * B + dbound)
        m.addCons(s == lhs - floor, name=f"slack{i}")
        quad = mu[i] ** 2 * (do * do + dt * dt)
        ds = pyscipopt.quicksum(float(n[a]) * phi[a] for a in range(3))
        if c.type is ContactType.SFCE:
            dsv = m.addVar(f"ds{i}", lb=-umax, ub=umax)
            m.addCons(dsv == ds, name=f"def_ds{i}")
            quad = quad + mu_s[i] ** 2 * dsv * dsv
        m.addCons(pyscipopt.sqrt(quad) <= s, name=f"cone{i}")  # norm form, see module doc
        if c.type is ContactType.SFCL:
            m.addCons(mu_s[i] * ds <= s, name=f"tors{i}+")
            m.addCons(-mu_s[i] * ds <= s, name=f"tors{i}-")
    for i, rg in enumerate(regions):  # a curved region at rho = 0 has parameters too
        if not ps[i] and rg.dim:
            maps[i] = (lambda p0: (lambda v: p0.copy()))(np.asarray(rg.initial(), float))
    return GlobalModel(m, u, t, ps, rho_var, regions, B, kappa, rho, problem, origin, L, maps)


def _add_curved_contact(m, pyscipopt, i, c, rg, eps, phi, t, origin, L, umax, B, mu, mu_s):
    """Constraints ζ_i(u, r(z)) ≥ t for a contact on a cylinder/torus patch.

    With r(z), n(z) from :func:`_curved_point` (world frame) and r̃ = (r − c)/L
    in the model's frame: δ = ε + φ × r̃ (bilinear), d_n = n·δ, the tangential
    part δ_t = δ − d_n n (‖δ_t‖ = ‖(d_o, d_t)‖ since ‖n‖ = 1), d_s = n·φ, and
    the cones of :func:`build_global_model` on (d_n − t, δ_t, d_s); the region is
    ‖r(z) − r0‖² ≤ ρ².
    """
    z, r, n, to_params = _curved_point(m, pyscipopt, rg, i)
    r0 = rg.center
    m.addCons(pyscipopt.quicksum((r[k] - float(r0[k])) * (r[k] - float(r0[k])) for k in range(3))
              <= rg.rho ** 2, name=f"ball{i}")
    rt = [(r[k] - float(origin[k])) * (1.0 / L) for k in range(3)]
    Rb = (float(np.linalg.norm(r0 - origin)) + rg.rho) / L
    dbound = umax * math.sqrt(1.0 + Rb * Rb)
    cross = [phi[1] * rt[2] - phi[2] * rt[1], phi[2] * rt[0] - phi[0] * rt[2],
             phi[0] * rt[1] - phi[1] * rt[0]]
    delta = []
    for k in range(3):
        dk = m.addVar(f"delta{i}_{k}", lb=-dbound, ub=dbound)
        m.addCons(dk == eps[k] + cross[k], name=f"def_delta{i}_{k}")
        delta.append(dk)
    dn = m.addVar(f"dn{i}", lb=-dbound, ub=dbound)
    m.addCons(dn == pyscipopt.quicksum(n[k] * delta[k] for k in range(3)), name=f"def_dn{i}")
    lhs = dn - t
    if c.type is ContactType.FPC:
        m.addCons(lhs >= 0.0, name=f"zeta{i}")
        return z, to_params
    dtan = []
    for k in range(3):
        v = m.addVar(f"dtan{i}_{k}", lb=-dbound, ub=dbound)
        m.addCons(v == delta[k] - dn * n[k], name=f"def_dtan{i}_{k}")
        dtan.append(v)
    s = m.addVar(f"s{i}", lb=0.0, ub=2 * B + dbound)
    m.addCons(s == lhs, name=f"slack{i}")
    quad = mu ** 2 * pyscipopt.quicksum(v * v for v in dtan)
    if c.type.is_soft:
        dsv = m.addVar(f"ds{i}", lb=-umax, ub=umax)
        m.addCons(dsv == pyscipopt.quicksum(n[k] * phi[k] for k in range(3)), name=f"def_ds{i}")
        if c.type is ContactType.SFCE:
            quad = quad + (mu_s ** 2) * dsv * dsv
        else:
            m.addCons(mu_s * dsv <= s, name=f"tors{i}+")
            m.addCons(-mu_s * dsv <= s, name=f"tors{i}-")
    # norm form: a violation within feastol is a violation of ζ_i, not of its square
    m.addCons(pyscipopt.sqrt(quad) <= s, name=f"cone{i}")
    return z, to_params


def safety_margin(gm: GlobalModel) -> float:
    """Absolute padding added to SCIP's dual bound: :data:`SAFETY` × (1 + B)."""
    return SAFETY * (1.0 + gm.bound)


# ---------------------------------------------------------------------------
# solving and witnesses
# ---------------------------------------------------------------------------

@dataclass
class ScipOutcome:
    """What one SCIP run returned.

    Attributes
    ----------
    status : str
        SCIP status (``optimal``, ``gaplimit``, ``timelimit``, ``infeasible``, ``sollimit``...).
    dual_bound : float
        SCIP's dual bound (an upper bound on t, or a lower bound on ρ in the
        direct model), not padded; ±inf when none.
    primal : tuple (u, ps, value) or None
        SCIP's best solution: twist (6,), region parameters, objective value.
    nodes : int
    time : float
    gap : float
    """

    status: str
    dual_bound: float
    primal: tuple | None
    nodes: int
    time: float
    gap: float


@contextlib.contextmanager
def _quiet_native_stderr():
    """Silence what SCIP's LP solver writes straight to file descriptor 2.

    SoPlex prints "Cannot set feasibility tolerance to small value ... without
    GMP" when SCIP retries an LP with tightened tolerances; the message is
    harmless (the tolerance used is reported in ``extra``) and would otherwise
    break the command line's one-line-error promise on stderr.
    """
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        yield
        return
    sys.stderr.flush()
    saved = os.dup(fd)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


def run_scip(gm: GlobalModel, *, time_limit: float = DEFAULT_TIME_LIMIT, gap: float | None = None,
             abs_gap: float | None = None, objlimit: float | None = None,
             solution_limit: int | None = None) -> ScipOutcome:
    """Solve (or continue solving) a :class:`GlobalModel` with SCIP.

    Parameters
    ----------
    time_limit : float
        Seconds.
    gap, abs_gap : float, optional
        Relative and absolute gap at which to stop (default :data:`SCIP_GAP`).
    objlimit : float, optional
        Only solutions better than this are of interest (a sign decision).
    solution_limit : int, optional
        Stop after this many improving solutions.
    """
    m = gm.model
    m.setParam("limits/time", float(time_limit))
    if gap is not None:
        m.setParam("limits/gap", float(gap))
    if abs_gap is not None:
        m.setParam("limits/absgap", float(abs_gap))
    if objlimit is not None:
        m.setObjlimit(float(objlimit))
    if solution_limit is not None:
        m.setParam("limits/solutions", int(solution_limit))
    t0 = time.perf_counter()
    try:
        with _quiet_native_stderr():
            m.optimize()
    except Exception as exc:  # SCIP raises plain Exceptions on internal errors
        raise SolverError("scip", "error", str(exc)) from exc
    elapsed = time.perf_counter() - t0
    status = str(m.getStatus())
    maximise = gm.t is not None
    if status == "infeasible":
        dual = -math.inf if maximise else math.inf
    else:
        dual = float(m.getDualbound())
        if abs(dual) >= 1e19:
            dual = math.inf if maximise else -math.inf
    primal = None
    if m.getNSols() > 0:
        sol = m.getBestSol()
        u = np.array([m.getSolVal(sol, x) for x in gm.u])
        ps = [np.array([m.getSolVal(sol, x) for x in p]) for p in gm.p]
        u, ps = gm.to_world(u, ps)
        primal = (u, ps, float(m.getSolObjVal(sol)))
    try:
        g = float(m.getGap())
    except Exception:
        g = math.inf
    return ScipOutcome(status, dual, primal, int(m.getNNodes()), elapsed, g)


@dataclass
class Witness:
    """A placement and twist re-verified in numpy.

    Attributes
    ----------
    twist : (6,) float
        Unit twist u.
    params : list of (dim_i,) float
        Region parameters (inside the regions).
    placement, normals : (m, 3) float
    zeta : float
        min_i ζ_i(u, r) recomputed in numpy — a proven lower bound on ζ*.
    radius : float
        max_i ‖r_i − r0_i‖: the witness also lies in every region of this radius.
    oracle : OracleResult
        Fixed-contact oracle at the placement.
    non_force_closure : bool
        The oracle certified (and re-verified) that the placement is not force-closure.
    """

    twist: np.ndarray
    params: list
    placement: np.ndarray
    normals: np.ndarray
    zeta: float
    radius: float
    oracle: object
    non_force_closure: bool


def _region_params(regions, ps):
    out = []
    for rg, p in zip(regions, ps):
        if rg.dim == 0:
            out.append(np.zeros(0))
        elif len(p) == 0:
            out.append(rg.initial())
        else:
            out.append(np.asarray(p, float))
    return out


def verify_witness(problem: UncertainGrasp, kappa: float, rho: float, u, ps, *,
                   tol: Tolerances = DEFAULT, polish: bool = True, rng=0) -> Witness:
    """Turn a candidate (u, p) into a verified lower bound on ζ*(κ, ρ).

    The twist is normalised and every p_i projected into its region; ζ is
    recomputed in numpy. With ``polish``, block ascent (per-contact exact
    placement for the twist, then the best twist for the placement) starts
    from u and is kept when it improves ζ. The fixed-contact oracle then
    tests the final placement.

    Parameters
    ----------
    u : (6,) float
    ps : list of (dim_i,) float
        Region parameters (empty lists for fixed contacts).

    Returns
    -------
    Witness
    """
    regions = problem.regions(rho)
    ev = _Evaluator(problem, kappa, regions)
    u = np.asarray(u, float)
    u = u / np.linalg.norm(u)
    ps = [_pull_inside(rg, p) for rg, p in zip(regions, _region_params(regions, ps))]
    z = float(np.min(ev.zetas(u, ps)))
    if polish:
        oracle = Oracle(tol=tol, value=False, rng=rng)
        u2, ps2, z2, _ = decoupled_local(ev, kappa, u, oracle, max_iter=20)
        ps2 = [_pull_inside(rg, p) for rg, p in zip(regions, ps2)]
        u2 = u2 / np.linalg.norm(u2)
        z2 = float(np.min(ev.zetas(u2, ps2)))
        if z2 > z:
            u, ps, z = u2, ps2, z2
    R, N = ev.placement(ps)
    conf = Oracle(tol=tol, value=True, rng=rng).test(problem.grasp.placed(R, N), kappa)
    if conf.zeta_lower > z:
        zu = float(np.min(ev.zetas(conf.twist / np.linalg.norm(conf.twist), ps)))
        if zu > z:
            u, z = conf.twist / np.linalg.norm(conf.twist), zu
    nfc = conf.force_closure is False and bool(conf.verify().ok)
    radius = float(max([np.linalg.norm(r - rg.center) for r, rg in zip(R, regions)] + [0.0]))
    return Witness(u, ps, R, N, z, min(radius, rho), conf, nfc)


# ---------------------------------------------------------------------------
# Problem 1
# ---------------------------------------------------------------------------

def solve_problem1_global(problem: UncertainGrasp, kappa: float = 1.0, rho: float = 0.0, *,
                          tol: Tolerances = DEFAULT, progress: bool = False,
                          time_limit: float = DEFAULT_TIME_LIMIT, gap: float = 1e-3,
                          abs_gap: float = 1e-6, balanced: bool = True, rng=0) -> Problem1Result:
    """Proven bounds on ζ*(κ, ρ) over whole regions (Problem 1, eq. (40)).

    Parameters
    ----------
    problem : UncertainGrasp
    kappa : float
        Friction reduction rate κ ≥ 1.
    rho : float
        Region radius ρ ≥ 0 (length units).
    time_limit : float
        Seconds for SCIP; on timeout the bounds reached so far are returned.
    gap, abs_gap : float
        Relative / absolute gap between the bounds at which SCIP stops.
    balanced : bool
        Pose the model in the balanced frame with the world normalisation
        (see :func:`build_global_model`); the bounds are on ζ* either way.
    progress : bool
        One line on stderr when done.

    Returns
    -------
    Problem1Result
        ``method="global"``; ``zeta_lower`` is attained by the verified
        witness (u*, r*); ``zeta_upper`` is SCIP's dual bound plus
        :func:`safety_margin`. ``force_closure`` is True (and ``certified``)
        only when ``zeta_upper < 0``; False when the oracle certifies that r*
        is not force-closure; None otherwise. ``extra`` holds the SCIP status,
        nodes, raw dual bound, the padding and SCIP's tolerances.
    """
    t_start = time.perf_counter()
    kappa = check_kappa(kappa)
    rho = check_rho(rho)
    gm = build_global_model(problem, kappa, rho, balanced=balanced, world_norm=True)
    pad = safety_margin(gm)
    out = run_scip(gm, time_limit=time_limit, gap=gap, abs_gap=abs_gap)
    if out.status == "infeasible":  # (40) always has feasible points: a numerical failure
        raise SolverError("scip", out.status, "the epigraph model of (40) cannot be infeasible")
    if out.primal is None:  # no SCIP solution: start from the nominal twist
        u0 = Oracle(tol=tol, value=True, rng=rng).test(problem.grasp, kappa).twist
        cand = (u0, [rg.initial() for rg in gm.regions])
    else:
        cand = out.primal[:2]
    w = verify_witness(problem, kappa, rho, cand[0], cand[1], tol=tol, rng=rng)
    upper = out.dual_bound + pad
    upper = max(upper, w.zeta)  # a verified point can never exceed a valid bound
    if upper < 0:
        verdict, certified = True, True
    elif w.non_force_closure:
        verdict, certified = False, True
    else:
        verdict, certified = None, False
    elapsed = time.perf_counter() - t_start
    hit = " - time limit reached, bounds not closed" if out.status == "timelimit" else ""
    _progress(f"  [global] rho={rho:g}: zeta* in [{w.zeta:.6e}, {upper:.6e}] "
              f"({out.status}, {out.nodes} nodes, {elapsed:.2f} s{hit})", progress)
    extra = {"scip_status": out.status, "scip_nodes": out.nodes, "scip_time": out.time,
             "scip_dual_bound": out.dual_bound, "scip_gap": out.gap,
             "scip_primal": None if out.primal is None else out.primal[2],
             "safety_margin": pad, "feastol": gm.model.getParam("numerics/feastol"),
             "gap_limit": gap,
             "abs_gap_limit": abs_gap, "t_bound": gm.bound,
             "time_limit": time_limit, "time_limit_hit": out.status == "timelimit"}
    return Problem1Result(verdict, certified, float(w.zeta), w.twist, w.placement, w.normals,
                          w.params, kappa, rho, "global", w.oracle, zeta_lower=float(w.zeta),
                          zeta_upper=float(upper), time=elapsed, starts=1, extra=extra)


# ---------------------------------------------------------------------------
# Problem 2: sign decisions
# ---------------------------------------------------------------------------

@dataclass
class SignDecision:
    """Outcome of deciding the sign of ζ*(κ, ρ) globally.

    Attributes
    ----------
    rho : float
    decision : str
        ``"force-closure"`` (proved: padded ζ* upper bound < 0 over the whole
        regions), ``"witness"`` (a verified non-force-closure placement) or
        ``"undecided"`` (time limit, or |ζ*| within the safety margin).
    zeta_lower, zeta_upper : float
        What is proven about ζ*(ρ): the witness value (or -inf) and the padded
        bound (or +inf).
    witness : Witness or None
    time : float
    scip_status : str
    nodes : int
    """

    rho: float
    decision: str
    zeta_lower: float
    zeta_upper: float
    witness: Witness | None
    time: float
    scip_status: str
    nodes: int


def decide_sign(problem: UncertainGrasp, kappa: float, rho: float, *,
                time_limit: float = DEFAULT_TIME_LIMIT, tol: Tolerances = DEFAULT,
                balanced: bool = True, rng=0) -> SignDecision:
    """Prove ζ*(κ, ρ) < 0 or exhibit a verified placement with ζ ≥ 0.

    SCIP runs with the objective limit −2·pad (pad = :func:`safety_margin`):
    "infeasible" then proves ζ* ≤ −2·pad, i.e. the padded bound −pad < 0; any
    solution found stops the search and is re-verified (:func:`verify_witness`);
    if it is not a non-force-closure witness, SCIP continues from where it
    stopped until the next better solution.
    """
    t0 = time.perf_counter()
    regions = problem.regions(rho)
    curved = any(_curved_kind(rg) is not None and rg.rho > 0 for rg in regions)
    gm = build_global_model(problem, kappa, rho, balanced=balanced,
                            feastol=SCIP_FEASTOL_CURVED_SIGN if curved else SCIP_FEASTOL)
    pad = safety_margin(gm)
    limit = -2.0 * pad
    nsol = 1
    lower, upper, wit = -math.inf, math.inf, None
    remaining = time_limit
    while True:
        out = run_scip(gm, time_limit=max(remaining, 0.01),
                       objlimit=limit if nsol == 1 else None, solution_limit=nsol)
        remaining = time_limit - (time.perf_counter() - t0)
        if out.status == "infeasible":
            upper = min(upper, gm.world_bound(limit + pad))
            decision = "force-closure"
            break
        if out.primal is not None:
            w = verify_witness(problem, kappa, rho, out.primal[0], out.primal[1], tol=tol, rng=rng)
            if w.zeta > lower:
                lower, wit = w.zeta, w
            if w.non_force_closure:
                decision = "witness"
                break
        if out.status != "sollimit" or remaining <= 0:
            if math.isfinite(out.dual_bound):
                upper = min(upper, gm.world_bound(out.dual_bound + pad))
            decision = "force-closure" if upper < 0 else "undecided"
            break
        nsol += 1
    return SignDecision(rho, decision, lower, max(upper, lower), wit,
                        time.perf_counter() - t0, out.status, out.nodes)


@dataclass
class Problem2GlobalResult:
    """Certified bracket of ρ^S (Problem 2).

    Attributes
    ----------
    rho_s_lower : float
        Every radius ≤ rho_s_lower is proven force-closure (−inf if not even ρ = 0 is).
    rho_s_upper : float
        A verified non-force-closure placement exists within this radius
        (+inf if none was found up to ρ^U).
    iterations : list of dict
        One per decision: ``loop, rho1, rho2, rho, decision, zeta_lower, zeta_upper, time,
        phase`` (rho1, rho2: the bracket before the decision, None while unknown;
        zeta_lower/zeta_upper: what the decision proved about ζ*(ρ), ±inf when nothing).
    rho_upper : float
        ρ^U used.
    kappa, eps_rho : float
    status : str
    time : float
    witness : Witness or Problem1Result or None
        The witness at rho_s_upper.
    time_limit_hit : bool
        The total time limit stopped the search before the bracket reached ε_ρ.
    """

    rho_s_lower: float
    rho_s_upper: float
    iterations: list
    rho_upper: float
    kappa: float
    eps_rho: float
    status: str
    time: float
    witness: object = None
    time_limit_hit: bool = False

    @property
    def rho_s(self) -> float:
        """The headline ρ^S: the proven lower end (0.0 when not even ρ = 0 is proven)."""
        return max(self.rho_s_lower, 0.0) if math.isfinite(self.rho_s_lower) else 0.0

    @property
    def rho_s_upper_certified(self) -> float:
        return self.rho_s_upper

    @property
    def rho_s_lower_certified(self) -> float:
        return self.rho_s_lower

    @property
    def width(self) -> float:
        return self.rho_s_upper - self.rho_s_lower

    @property
    def proven(self) -> str:
        """Which side is proven, in words."""
        lo, hi = self.rho_s_lower, self.rho_s_upper
        lo_txt = (f"force-closure proven for every placement up to rho = {lo:.6g}"
                  if math.isfinite(lo) else "force-closure not proven even at rho = 0")
        hi_txt = (f"a verified not-force-closure placement within rho = {hi:.6g}"
                  if math.isfinite(hi) else f"no not-force-closure placement up to rho^U = "
                  f"{self.rho_upper:.6g}")
        return f"{lo_txt}; {hi_txt}"


#: the local Algorithm 2 that finds the upper end runs to a bracket of this fraction of ρ^U
#: (its witness radius, not its bracket, is what the global search uses)
LOCAL_EPS = 2e-3

#: seconds of one proving decision when no other limit applies
PROOF_TIME_LIMIT = 60.0


def solve_problem2_global(problem: UncertainGrasp, kappa: float = 1.0, rho_upper: float | None = None,
                          eps_rho: float = 1e-4, *, progress: bool = False,
                          time_limit: float = PROOF_TIME_LIMIT, screen_time: float = 2.0,
                          total_time_limit: float = 600.0, tol: Tolerances = DEFAULT,
                          rng=0) -> Problem2GlobalResult:
    """Certified bracket [rho_s_lower, rho_s_upper] of ρ^S(κ).

    Regions are nested in ρ, so a proof of force-closure at ρ covers every
    smaller radius and a witness lying within radius ρ_w proves ρ^S ≤ ρ_w.
    Witnesses are cheap and proofs are expensive (roughly in proportion to
    1/|ζ*(ρ)|, so hardest near the root), hence:

    1. *Upper end* — the local Algorithm 2 (block ascent, every witness
       re-verified in numpy) gives the smallest radius with a verified
       not-force-closure placement; a SCIP sign decision at ρ^U covers the
       case where it finds none.
    2. *Proofs from below* — force-closure at ρ = 0 is the certified oracle's;
       then SCIP proves force-closure at trial radii that climb from well
       below the upper end towards it (each trial halves the distance to the
       upper end). A trial that runs out of time (``time_limit`` seconds) is
       retried halfway down; a witness that SCIP finds moves the upper end.

    The search stops when the bracket is narrower than ε_ρ, or when
    ``total_time_limit`` is reached (``time_limit_hit``), returning the
    bracket proven so far.

    Parameters
    ----------
    problem : UncertainGrasp
    kappa : float
        κ ≥ 1.
    rho_upper : float, optional
        ρ^U (default :meth:`UncertainGrasp.default_rho_upper`).
    eps_rho : float
        Target bracket width (length units).
    time_limit : float
        Seconds for each proving decision.
    screen_time : float
        Seconds for the decision at ρ^U when the local search found no witness.
    total_time_limit : float
        Seconds for the whole bracket.
    progress : bool
        One line per decision on stderr.

    Returns
    -------
    Problem2GlobalResult
        ``rho_s`` is the proven lower end. ``status`` is ``"bracketed"`` when the
        width is ≤ ε_ρ, otherwise it says why not.
    """
    from ..problem2 import solve_problem2

    t0 = time.perf_counter()
    kappa = check_kappa(kappa)
    ru = problem.default_rho_upper() if rho_upper is None else check_rho(rho_upper, "rho_upper")
    eps_rho = as_positive(eps_rho, "eps_rho")
    total_time_limit = as_positive(total_time_limit, "time_limit")
    if math.isinf(ru):
        raise InputError("rho_upper", "the global method needs a finite rho^U")
    _check_regions(problem.regions(ru))
    st = {"lo": -math.inf, "hi": math.inf, "wit": None}
    iterations = []

    def left() -> float:
        return total_time_limit - (time.perf_counter() - t0)

    def record(rho, decision, zl, zu, t, phase):
        row = {"loop": len(iterations) + 1, "rho1": _finite(st["lo"]), "rho2": _finite(st["hi"]),
               "rho": rho, "decision": decision, "zeta_lower": zl, "zeta_upper": zu,
               "time": t, "phase": phase}
        iterations.append(row)
        if decision == "force-closure":
            st["lo"] = max(st["lo"], rho)
        _progress(f"  [global rho^S] loop {row['loop']} ({phase}): rho = {rho:.6g} -> "
                  f"{decision} (zeta in [{zl:.3e}, {zu:.3e}], {t:.2f} s); bracket "
                  f"[{st['lo']:.6g}, {st['hi']:.6g}], {max(left(), 0):.0f} s left", progress)

    def decide(rho, limit, phase):
        d = decide_sign(problem, kappa, rho, time_limit=max(0.1, min(limit, left())), tol=tol,
                        rng=rng)
        if d.decision == "witness":
            r_w = min(rho, d.witness.radius)
            if r_w < st["hi"]:
                st["hi"], st["wit"] = r_w, d.witness
        record(rho, d.decision, d.zeta_lower, d.zeta_upper, d.time, phase)
        return d.decision

    # ρ = 0: the certified fixed-contact oracle
    t1 = time.perf_counter()
    o0 = Oracle(tol=tol, value=False, rng=rng).test(problem.grasp, kappa)
    v0 = o0.verify().ok
    dec0 = ("force-closure" if o0.force_closure is True and v0 else
            "witness" if o0.force_closure is False and v0 else "undecided")
    if dec0 == "witness":
        st["hi"] = 0.0
    record(0.0, dec0, o0.zeta_lower, o0.zeta_upper, time.perf_counter() - t1, "oracle")
    status = "bracketed"
    limit_hit = False
    if dec0 == "witness":
        status = "not force-closure at rho = 0"
    elif dec0 == "undecided":
        status = "undecided at rho = 0"
    else:
        # 1. the upper end from the local Algorithm 2 (verified witnesses only)
        t1 = time.perf_counter()
        loc = solve_problem2(problem, kappa, ru, max(eps_rho, LOCAL_EPS * ru), rng=rng,
                             tol=tol, recheck_boost=0)
        if loc.witness is not None and loc.rho_s_upper_certified < st["hi"]:
            lw = loc.witness
            st["hi"] = loc.rho_s_upper_certified
            st["wit"] = Witness(lw.twist, lw.params, lw.placement, lw.normals, lw.zeta_star,
                                loc.rho_s_upper_certified, lw.oracle,
                                lw.force_closure is False and bool(lw.oracle.verify().ok))
        record(loc.rho_s_upper_certified, "witness" if loc.witness is not None else "undecided",
               -math.inf if loc.witness is None else loc.witness.zeta_star, math.inf,
               time.perf_counter() - t1, "local")
        if not math.isfinite(st["hi"]) and decide(ru, max(screen_time, time_limit), "end") \
                == "force-closure":
            status = "force-closure up to rho^U"
        # 2. proofs from below, climbing towards the upper end
        cap = st["hi"] if math.isfinite(st["hi"]) else ru
        while status == "bracketed" and st["hi"] - st["lo"] > eps_rho:
            if left() <= 0.1:
                status, limit_hit = "time limit", True
                break
            if len(iterations) > 200:
                status = "iteration limit"
                break
            hi = min(cap, st["hi"]) if math.isfinite(st["hi"]) else cap
            lo = max(st["lo"], 0.0)
            if hi - lo <= eps_rho:  # the proofs stalled just below a failed trial
                status = "proof not reached (time limit per decision, or zeta* within the " \
                         "safety margin)"
                break
            trial = lo + 0.5 * (hi - lo) if hi - lo > 2 * eps_rho else hi - 0.9 * eps_rho
            if math.isfinite(st["hi"]) and st["hi"] - lo <= 2 * eps_rho:
                trial = st["hi"] - 0.9 * eps_rho
            d = decide(trial, time_limit, "proof")
            if d == "undecided":
                cap = trial
            elif d == "witness":
                cap = min(cap, st["hi"])
    return Problem2GlobalResult(st["lo"], st["hi"], iterations, ru, kappa, eps_rho, status,
                                time.perf_counter() - t0, st["wit"], limit_hit)


def _finite(x: float):
    """x, or None when it is ±inf (an end of the bracket not yet known; JSON-safe)."""
    return float(x) if math.isfinite(x) else None


def as_positive(x, name: str) -> float:
    """A finite number > 0 or :class:`InputError` naming ``name``."""
    v = as_scalar(x, name)
    if not v > 0:
        raise InputError(name, f"must be > 0, got {v:g}")
    return v
