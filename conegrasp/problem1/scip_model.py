"""SCIP, the spatial branch-and-bound solver: the model of (40) for whole regions.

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
  :data:`SAFETY` × (1 + B) (B: the Cauchy–Schwarz bound on |t|) — a heuristic margin, not derived. Force-closure over the whole
  regions is declared (``certified=True``) only when this padded upper bound
  is below zero; the bound is at least the verified witness value.
* **Lower bound** ``zeta_lower`` — a witness re-verified in numpy: SCIP's (or a
  local search's) twist is normalised, its placement is projected into the
  regions, and min_i ζ_i is recomputed with :func:`conegrasp.cones.models.margins`.
  A non-negative witness is confirmed by the fixed-contact oracle
  (:class:`conegrasp.oracle.Oracle`) at that placement, whose certificate is
  itself checked in numpy.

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

The model is solved by :func:`conegrasp.problem1.scip_run.run_scip`; the Problem-1 method
that uses both is :mod:`conegrasp.problem1.global_`;
the certified ρ^S bracket (sign decisions) is ``root="certified"`` of
:func:`conegrasp.problem2.solve_problem2`. Measured times: ``experiments/bench_global.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..cones.models import ContactType, tangent_frame
from ..errors import InputError
from ..grasp import check_kappa, check_rho
from ..uncertain import UncertainGrasp

SCIP_FEASTOL = 1e-9
"""SCIP ``numerics/feastol``: allowed violation of each constraint."""

SCIP_FEASTOL_CURVED = 1e-6
"""``numerics/feastol`` for bounds on ζ* with cylinder/torus regions, looser than
:data:`SCIP_FEASTOL`: at that tolerance SCIP's LPs on these models run into numerical
trouble and the dual bound stalls. A looser feasibility tolerance only enlarges the relaxed
feasible set, so the dual bound stays an upper bound; witnesses are re-verified in numpy
either way (times: ``experiments/bench_global.py``)."""

SCIP_FEASTOL_CURVED_SIGN = 1e-7
"""``numerics/feastol`` for sign decisions with cylinder/torus regions, tighter than
:data:`SCIP_FEASTOL_CURVED`: near ρ^S, SCIP's points at that tolerance overstate ζ (by
about 1e-4 on the pipe) and are no witnesses."""

SCIP_GAP = 1e-9
"""SCIP ``limits/gap`` and ``limits/absgap`` (relative / absolute)."""

SAFETY = 1e-9
"""Relative safety margin added to SCIP's dual bound, times (1 + B)."""

DEFAULT_TIME_LIMIT = 120.0
"""Seconds SCIP may spend on one model."""


def require_scip():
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


def curved_kind(rg) -> str | None:
    """The surface kind (``"cylinder"``, ``"torus"``) of a region the model writes with
    polynomials (:meth:`~conegrasp.surfaces.base.Region.polynomial_point`), else None."""
    return rg.surface_kind if getattr(rg, "algebraic", None) == "curved" else None


def check_regions(regions, rho_variable: bool = False):
    for i, rg in enumerate(regions):
        if getattr(rg, "algebraic", None) in ("fixed", "disc") or getattr(rg, "dim", None) == 0:
            continue
        if curved_kind(rg) is not None and not rho_variable:
            continue
        raise InputError("method", "the global method supports fixed contacts, planar discs and "
                         "cylinder/torus patches (the direct rho^S model: planar discs only); "
                         f"contact {i} lies on a {rg.describe()}")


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


@dataclass
class _Algebra:
    """The model's variables as a region asks for them (:meth:`Region.polynomial_point`)."""

    m: object
    pyscipopt: object

    def circle(self, name, lo, hi):
        return _unit_circle(self.m, self.pyscipopt, name, lo, hi)

    def variable(self, name, lo, hi):
        return self.m.addVar(name, lb=lo, ub=hi)

    def define(self, name, var, expr):
        self.m.addCons(var == expr, name=name)


def _t_bound(centers, mu, mu_s, rho_max: float) -> float:
    """B ≥ |ζ_i(u, r)| for ‖u‖ ≤ 1 and r in the regions (Cauchy–Schwarz)."""
    B = 0.0
    for c, m, ms in zip(centers, mu, mu_s):
        R = float(np.linalg.norm(c)) + rho_max
        B = max(B, (1.0 + m) * math.sqrt(1.0 + R * R) + ms)
    return B


@dataclass
class _Context:
    """What every contact's constraints are written with: the model, the twist variables
    (ε, φ), the epigraph variable t (None in the direct ρ^S model, whose radius variable is
    ``rho_var``), the frame (origin, length L), the bound ``umax`` on ‖ũ‖ and B on |t|."""

    m: object
    pyscipopt: object
    eps: list
    phi: list
    t: object
    rho_var: object
    origin: np.ndarray
    L: float
    umax: float
    B: float
    rmax: float


def build_global_model(problem: UncertainGrasp, kappa: float = 1.0, rho: float = 0.0, *,
                       rho_variable: bool = False, rho_max: float | None = None,
                       balanced: bool = False, world_norm: bool = False,
                       feastol: float | None = None) -> GlobalModel:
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
        ζ_i(u, r_i) ≥ 0 for all i, ‖u‖² = 1, ‖p_i‖ ≤ ρ ≤ ``rho_max``.
    rho_max : float, optional
        Upper bound on the radius variable (default: ``rho``).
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

    Returns
    -------
    GlobalModel
        Its SCIP model is built quiet; ``gm.model.hideOutput(False)`` lets SCIP print its log.

    Raises
    ------
    InputError
        If a region is neither fixed nor a planar disc (field ``method``).
    """
    pyscipopt = require_scip()
    kappa = check_kappa(kappa)
    rho = check_rho(rho)
    rmax = rho if rho_max is None else check_rho(rho_max, "rho_max")
    regions = problem.regions(rmax if rho_variable else rho)
    check_regions(regions, rho_variable)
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
    m.hideOutput()
    curved = any(curved_kind(rg) is not None and rg.rho > 0 for rg in regions)
    if feastol is None:
        feastol = SCIP_FEASTOL_CURVED if curved else SCIP_FEASTOL
    m.setParam("numerics/feastol", float(feastol))
    m.setParam("limits/gap", SCIP_GAP)
    m.setParam("limits/absgap", SCIP_GAP)

    tmp = GlobalModel(None, [], None, [], None, regions, 0.0, kappa, rho, problem, origin, L)
    u, umax = _twist_variables(m, pyscipopt, tmp.twist_map(), world_norm and balanced)
    if rho_variable:
        t = None
        rho_var = m.addVar("rho", lb=0.0, ub=rmax / L)
        m.setObjective(rho_var, sense="minimize")
    else:
        rho_var = None
        t = m.addVar("t", lb=-B, ub=B)
        m.setObjective(t, sense="maximize")
    ctx = _Context(m, pyscipopt, u[:3], u[3:], t, rho_var, origin, L, umax, B, rmax)

    ps, maps = [], []
    for i, (c, rg) in enumerate(zip(grasp.contacts, regions)):
        if curved_kind(rg) is not None and rg.rho > 0:
            add = _add_curved_contact
        else:
            add = _add_flat_contact
        z, to_params = add(ctx, i, c, rg, mu[i], mu_s[i])
        ps.append(z)
        maps.append(to_params)
    for i, rg in enumerate(regions):  # a curved region at rho = 0 has parameters too
        if not ps[i] and rg.dim:
            maps[i] = (lambda p0: (lambda v: p0.copy()))(np.asarray(rg.initial(), float))
    return GlobalModel(m, u, t, ps, rho_var, regions, B, kappa, rho, problem, origin, L, maps)


def _twist_variables(m, pyscipopt, M: np.ndarray, world: bool):
    """The twist variables ũ with ‖ũ‖² = 1, or, ``world``, ‖M⁻¹ũ‖² = 1 (the world
    normalisation of (40) written in the balanced variables); and the bound on ‖ũ‖."""
    umax = float(np.linalg.norm(M, 2)) if world else 1.0  # bound on ‖ũ‖
    if world:
        Minv = np.linalg.inv(M)
        Q = Minv.T @ Minv
        box = np.linalg.norm(M, axis=1)
        u = [m.addVar(f"u{j}", lb=-box[j], ub=box[j]) for j in range(6)]
        norm2 = pyscipopt.quicksum(float(Q[a, b]) * u[a] * u[b] for a in range(6) for b in range(6)
                                   if abs(Q[a, b]) > 0.0)
    else:
        u = [m.addVar(f"u{j}", lb=-1.0, ub=1.0) for j in range(6)]
        norm2 = pyscipopt.quicksum(x * x for x in u)
    m.addCons(norm2 <= 1.0, name="unit_le")
    m.addCons(norm2 >= 1.0, name="unit_ge")
    return u, umax


def _add_flat_contact(ctx: _Context, i: int, c, rg, mu: float, mu_s: float):
    """Constraints ζ_i(u, r_i) ≥ t (the direct model: ≥ 0) for a fixed contact or a planar
    disc, with the movement (12) written through the disc's parameters p (‖p‖ ≤ ρ).

    Returns the parameter variables and the map from their values to the region's
    parameters (None: the values are the parameters)."""
    m, pyscipopt, eps, phi, L = ctx.m, ctx.pyscipopt, ctx.eps, ctx.phi, ctx.L
    rho_variable = ctx.t is None
    disc = rg.algebraic == "disc"
    to_params = None if disc else (lambda v: np.asarray(v, float))
    n = np.asarray(rg.center_normal, float)
    r0 = (np.asarray(rg.center, float) - ctx.origin) / L
    movable = disc and (rho_variable or rg.rho > 0)
    if movable:
        lim = (ctx.rmax if rho_variable else rg.rho) / L
        p = [m.addVar(f"p{i}_{j}", lb=-lim, ub=lim) for j in range(2)]
        if rho_variable:
            m.addCons(p[0] * p[0] + p[1] * p[1] <= ctx.rho_var * ctx.rho_var, name=f"ball{i}")
        else:
            m.addCons(p[0] * p[0] + p[1] * p[1] <= lim ** 2, name=f"ball{i}")
        E = rg.E
    else:
        p, E = [], np.zeros((3, 0))
    R = float(np.linalg.norm(r0)) + (ctx.rmax if movable else 0.0)
    dbound = ctx.umax * math.sqrt(1.0 + R * R)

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
    lhs = dn if rho_variable else dn - ctx.t
    floor = 0.0
    if c.type is ContactType.FPC:
        m.addCons(lhs >= floor, name=f"zeta{i}")
        return p, to_params
    o, tt = tangent_frame(n)
    do = movement(o, f"do{i}")
    dt = movement(tt, f"dt{i}")
    s = m.addVar(f"s{i}", lb=0.0, ub=2 * ctx.B + dbound)
    m.addCons(s == lhs - floor, name=f"slack{i}")
    quad = mu ** 2 * (do * do + dt * dt)
    ds = pyscipopt.quicksum(float(n[a]) * phi[a] for a in range(3))
    if c.type is ContactType.SFCE:
        dsv = m.addVar(f"ds{i}", lb=-ctx.umax, ub=ctx.umax)
        m.addCons(dsv == ds, name=f"def_ds{i}")
        quad = quad + mu_s ** 2 * dsv * dsv
    m.addCons(pyscipopt.sqrt(quad) <= s, name=f"cone{i}")  # norm form, see module doc
    if c.type is ContactType.SFCL:
        m.addCons(mu_s * ds <= s, name=f"tors{i}+")
        m.addCons(-mu_s * ds <= s, name=f"tors{i}-")
    return p, to_params


def _add_curved_contact(ctx: _Context, i: int, c, rg, mu: float, mu_s: float):
    """Constraints ζ_i(u, r(z)) ≥ t for a contact on a cylinder/torus patch.

    With r(z), n(z) from the region's :meth:`~conegrasp.surfaces.base.Region.polynomial_point` (world frame) and r̃ = (r − c)/L
    in the model's frame: δ = ε + φ × r̃ (bilinear), d_n = n·δ, the tangential
    part δ_t = δ − d_n n (‖δ_t‖ = ‖(d_o, d_t)‖ since ‖n‖ = 1), d_s = n·φ, and
    the cones of :func:`build_global_model` on (d_n − t, δ_t, d_s); the region is
    ‖r(z) − r0‖² ≤ ρ².
    """
    m, pyscipopt, eps, phi, t = ctx.m, ctx.pyscipopt, ctx.eps, ctx.phi, ctx.t
    origin, L, umax, B = ctx.origin, ctx.L, ctx.umax, ctx.B
    z, r, n, to_params = rg.polynomial_point(_Algebra(m, pyscipopt), i)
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
