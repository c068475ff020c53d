"""3D views of a grasp and its worst placement (``conegrasp show``).

A view is built in two steps, kept apart so that each can be inspected and
tested:

1. :func:`build_view` turns an :class:`~conegrasp.uncertain.UncertainGrasp` and
   a :class:`~conegrasp.problem1.local.Problem1Result` into a :class:`GraspView`: plain
   world-coordinate geometry (triangles, points, segments) for

   * the object: the mesh, or each plane face / parametric patch (planes with
     no outline and unbounded patches are drawn around their contacts);
   * each contact's region R_i = {r ∈ S : ‖r − r0_i‖ ≤ ρ} (eq. (11));
   * the nominal contacts r0_i, the worst placement r* and the displacement
     r*_i − r0_i of each contact;
   * the friction cone of each contact at r* with the reduced friction
     μ0/κ (eq. (10)), drawn *outside* the object with its apex at the contact:
     the directions from which the finger may push (the force cone of
     (16)-(19) reflected through the contact point, so that it is not hidden
     by the object);
   * the twist u* = (v, ω) as a screw: its axis {q + t ω̂} with
     q = ω × v / ‖ω‖², pitch h = ω·v / ‖ω‖² (length units per radian) and
     direction ω̂; a pure translation (ω = 0) is drawn as an arrow along v.
     The velocity v + ω × r*_i of each contact point under u* (the direction
     the object would escape; d_n = n·(v + ω × r) ≥ 0 separates) is drawn as
     an arrow at r*_i.

2. A renderer draws or writes it: :func:`figure` (a matplotlib Figure on its own Agg
   canvas: no pyplot, the caller's backend untouched), :func:`render_matplotlib` (``.png``,
   ``.pdf``, ``.svg``; no display needed; each contact's artists are drawn
   in front of the semi-transparent object when the contact is seen from the
   camera and behind it when it is not, see :func:`contact_visibility`) or
   :func:`render_trimesh`
   (``.glb`` — a glTF scene whose nodes are named ``object``, ``region_C1``,
   ``nominal_C1``, ``placed_C1``, ``displacement_C1``, ``cone_C1``,
   ``velocity_C1``, ``screw_axis`` … — and ``.ply``, one coloured mesh).

:func:`show` runs Algorithm 1 and returns the figure (or scene), written when given a path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError

#: output formats and the renderer that writes each
FORMATS = {".png": "matplotlib", ".pdf": "matplotlib", ".svg": "matplotlib",
           ".glb": "trimesh", ".ply": "trimesh"}

#: default camera (degrees): elevation and azimuth of matplotlib's 3D axes
DEFAULT_VIEW = (22.0, -58.0)

#: colours (RGBA, 0-1) shared by both renderers
COLORS = {
    "object": (0.72, 0.74, 0.78, 0.35),
    "region": (0.20, 0.55, 0.95, 0.75),
    "nominal": (0.10, 0.10, 0.10, 1.0),
    "placed": (0.85, 0.10, 0.10, 1.0),
    "displacement": (0.85, 0.10, 0.10, 1.0),
    "cone": (0.98, 0.60, 0.10, 0.45),
    "screw_axis": (0.45, 0.10, 0.65, 1.0),
    "velocity": (0.10, 0.60, 0.25, 1.0),
}

#: sizes relative to the scene's length L (diagonal of its bounding box)
CONE_HEIGHT = 0.12
ARROW_LENGTH = 0.15
POINT_RADIUS = 0.008
REGION_LIFT = 0.002   # regions drawn this far outside the surface (avoids z-fighting)
#: a contact point is moved this far (× L) out of the surface before the ray to the camera is
#: cast, so that the face it lies on (or, on a curved patch, the chords of its triangulation)
#: does not count as hiding it
VISIBILITY_OFFSET = 0.005

#: matplotlib zorders: the object, and each kind of contact artist; a contact seen from the
#: camera draws its artists at ``Z_FRONT + layer`` (in front of the object), a hidden one at
#: ``layer`` (behind it: the semi-transparent object lets it show faintly)
Z_OBJECT = 10
Z_FRONT = 10
Z_LAYER = {"region": 1, "ring": 2, "cone": 3, "nominal": 5, "placed": 6, "displacement": 6,
           "velocity": 7, "label": 9}
Z_SCREW = 19   # the screw axis belongs to no contact: always in front


@dataclass
class Screw:
    """The twist u* = (v, ω) as a screw motion.

    Attributes
    ----------
    kind : str
        ``"rotation"`` (ω ≠ 0: a screw about an axis) or ``"translation"``.
    point : (3,) float
        A point on the axis (the one closest to the scene's centre); for a
        translation, the scene's centre.
    direction : (3,) float
        ω̂ (unit), or v̂ for a translation.
    pitch : float
        h = ω·v / ‖ω‖² (length units per radian; inf for a translation).
    omega, v : float
        ‖ω‖ and ‖v‖ of the unit twist.
    """

    kind: str
    point: np.ndarray
    direction: np.ndarray
    pitch: float
    omega: float
    v: float


def screw_of(twist, center=None, length_scale: float = 1.0) -> Screw:
    """Axis, pitch and direction of a twist u = (v, ω) (v: velocity of the origin).

    Parameters
    ----------
    twist : (6,) float
    center : (3,) float, optional
        The axis point returned is the one closest to ``center``.
    length_scale : float
        The scene's length; ω counts as zero when ‖ω‖·L < 1e-9 ‖v‖.
    """
    u = np.asarray(twist, float).reshape(6)
    v, w = u[:3], u[3:]
    c = np.zeros(3) if center is None else np.asarray(center, float)
    nw, nv = float(np.linalg.norm(w)), float(np.linalg.norm(v))
    if nw * length_scale <= 1e-9 * max(nv, 1e-300) or nw == 0.0:
        d = v / nv if nv > 0 else np.array([1.0, 0.0, 0.0])
        return Screw("translation", c, d, math.inf, nw, nv)
    d = w / nw
    q = np.cross(w, v) / nw ** 2
    q = q + ((c - q) @ d) * d
    return Screw("rotation", q, d, float(w @ v) / nw ** 2, nw, nv)


@dataclass
class GraspView:
    """World-coordinate geometry of one view (see the module docstring).

    Attributes
    ----------
    object_parts : list of (str, (k, 3, 3) float)
        Named triangle sets of the object (mesh, faces, patches).
    regions : list of (str, (k, 3, 3) float, (p, 3) float or None)
        Per moving contact: its name, the region's triangles and its boundary polyline.
    names : list of str
        Contact names.
    nominal, placed, normals : (m, 3) float
        r0, r* and the inward normals at r*.
    cones : list of (str, (3,) apex, (3,) axis, float half_angle, float height)
        Axis points away from the object (−n); half-angle atan(μ0/κ).
    velocities : (m, 3) float
        v + ω × r*_i under u*.
    screw : Screw
    length : float
        L, the diagonal of the scene's bounding box.
    title, subtitle : str
    nominal_normals : (m, 3) float or None
        The inward normals at r0 (the grasp's); None when unknown.
    """

    object_parts: list
    regions: list
    names: list
    nominal: np.ndarray
    placed: np.ndarray
    normals: np.ndarray
    cones: list
    velocities: np.ndarray
    screw: Screw
    length: float
    title: str = ""
    subtitle: str = ""
    info: dict = field(default_factory=dict)
    nominal_normals: np.ndarray | None = None

    def bounds(self) -> np.ndarray:
        """(2, 3) float: lower and upper corner of everything drawn."""
        pts = [self.nominal, self.placed]
        pts += [t.reshape(-1, 3) for _, t in self.object_parts if len(t)]
        pts += [t.reshape(-1, 3) for _, t, _ in self.regions if len(t)]
        P = np.vstack(pts)
        return np.stack([P.min(axis=0), P.max(axis=0)])


# ---------------------------------------------------------------------------
# geometry
# ---------------------------------------------------------------------------

def _object_parts(problem, around: float) -> list:
    """Named triangle sets for the object surfaces (each drawing once: a surface's
    :meth:`~conegrasp.surfaces.base.Surface.drawing_key`)."""
    parts, seen = [], set()
    for c, s in zip(problem.grasp.contacts, problem.surfaces):
        if s is None:
            continue
        key = s.drawing_key(c.position)
        if key in seen:
            continue
        seen.add(key)
        tris = s.triangulation(c.position, around)
        if tris is not None:
            parts.append((s.drawing_name(len(parts) + 1), tris))
    return parts


def build_view(problem, result, *, title: str | None = None) -> GraspView:
    """The geometry of a view of ``result`` (Problem 1 at its κ and ρ) on ``problem``.

    Parameters
    ----------
    problem : UncertainGrasp
    result : Problem1Result
        Supplies r* (``placement``), the normals at r*, u* (``twist``), ζ*,
        the verdict, κ and ρ.
    """
    g = problem.grasp
    nominal = np.asarray(g.positions, float)
    placed = np.asarray(result.placement, float)
    normals = np.asarray(result.normals, float)
    spread = float(np.ptp(np.vstack([nominal, placed]), axis=0).max()) or 1.0
    around = max(3.0 * result.rho, 0.3 * spread)
    parts = _object_parts(problem, around)
    P = np.vstack([nominal, placed] + [t.reshape(-1, 3) for _, t in parts])
    L = float(np.linalg.norm(np.ptp(P, axis=0))) or 1.0
    regions = []
    if result.rho > 0:
        for c, rg in zip(g.contacts, problem.regions(result.rho)):
            if rg.dim == 0:
                continue
            lift = REGION_LIFT * L
            regions.append((c.name, rg.triangulation(lift), rg.outline(lift)))
    mu, _ = g.friction(result.kappa)
    cones = []
    for c, r, n, m in zip(g.contacts, placed, normals, mu):
        cones.append((c.name, r, -n, math.atan(float(m)), CONE_HEIGHT * L))
    center = 0.5 * (P.min(axis=0) + P.max(axis=0))
    u = np.asarray(result.twist, float)
    scr = screw_of(u, center, L)
    vel = u[:3][None, :] + np.cross(u[3:][None, :], placed)
    verdict = result.verdict.upper()
    # what the verdict rests on, in the words of `conegrasp check`'s text output
    if getattr(result, "certified", False):
        cert = " (certified)"
    elif result.force_closure and float(result.rho) == 0.0 \
            and getattr(getattr(result, "oracle", None), "forces", None) is not None:
        cert = " (certified: fixed contacts at rho = 0)"
    elif result.force_closure:
        cert = " (no worse placement found; not a proof over the regions)"
    else:
        cert = ""
    t = title if title is not None else (f"{problem.name or 'grasp'}: {verdict}{cert}")
    def _len(x):  # a length, with round-off (below 1e-6 L) shown as 0
        return f"{0.0 if abs(x) < 1e-6 * L else x:.3g}"

    if scr.kind == "rotation":
        sline = (f"u*: screw axis through ({', '.join(_len(x) for x in scr.point)}), "
                 f"direction ({', '.join(f'{(0.0 if abs(x) < 5e-4 else x):+.3f}' for x in scr.direction)}), "
                 f"pitch {_len(scr.pitch)} per rad")
    else:
        sline = f"u*: translation along ({', '.join(f'{x:+.3f}' for x in scr.direction)})"
    kap = "inf" if math.isinf(result.kappa) else f"{result.kappa:g}"
    sub = (f"$\\rho$ = {result.rho:g}, $\\kappa$ = {kap}, method {result.method}, "
           f"$\\zeta^*$ = {result.zeta_star:.4e}\n{sline}")
    return GraspView(parts, regions, [c.name for c in g.contacts], nominal, placed, normals,
                     cones, vel, scr, L, t, sub,
                     info={"rho": result.rho, "kappa": result.kappa,
                           "zeta_star": result.zeta_star, "verdict": result.verdict},
                     nominal_normals=np.asarray(g.normals, float))


def _cone_mesh(apex, axis, half_angle, height, k=24):
    """Vertices (k+2, 3) and faces of a cone with apex, unit axis, half-angle and height."""
    from ..cones.models import tangent_frame

    a = np.asarray(axis, float)
    e1, e2 = tangent_frame(a)
    rad = height * math.tan(half_angle)
    t = np.linspace(0.0, 2 * np.pi, k, endpoint=False)
    ring = apex + height * a + rad * (np.outer(np.cos(t), e1) + np.outer(np.sin(t), e2))
    V = np.vstack([apex[None], ring, (apex + height * a)[None]])
    F = [(0, 1 + j, 1 + (j + 1) % k) for j in range(k)]
    F += [(k + 1, 1 + (j + 1) % k, 1 + j) for j in range(k)]
    return V, np.array(F)


def _axis_segment(view: GraspView):
    """The part of the screw axis inside the scene's box (grown by 5 % of L)."""
    s = view.screw
    lo, hi = view.bounds()
    lo, hi = lo - 0.05 * view.length, hi + 0.05 * view.length
    t0, t1 = -math.inf, math.inf
    for k in range(3):
        d = s.direction[k]
        if abs(d) < 1e-12:
            if not lo[k] <= s.point[k] <= hi[k]:
                t0, t1 = 1.0, -1.0
            continue
        a, b = (lo[k] - s.point[k]) / d, (hi[k] - s.point[k]) / d
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    if not t1 > t0:  # the axis misses the box: draw a stretch around its nearest point
        t0, t1 = -0.3 * view.length, 0.3 * view.length
    return s.point + t0 * s.direction, s.point + t1 * s.direction


def _velocity_scale(view: GraspView) -> float:
    vmax = float(np.max(np.linalg.norm(view.velocities, axis=1))) if len(view.velocities) else 0.0
    return ARROW_LENGTH * view.length / vmax if vmax > 0 else 0.0


# ---------------------------------------------------------------------------
# what the camera sees
# ---------------------------------------------------------------------------

def view_direction(elev: float | None = None, azim: float | None = None) -> np.ndarray:
    """(3,) float: unit vector from the scene towards matplotlib's camera at (elev, azim), degrees."""
    elev = DEFAULT_VIEW[0] if elev is None else elev
    azim = DEFAULT_VIEW[1] if azim is None else azim
    e, a = math.radians(elev), math.radians(azim)
    return np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])


def camera_of(ax):
    """The camera of a matplotlib 3D axes, in data coordinates: ``(eye, direction)``.

    ``eye`` is the eye point of a perspective projection (None for an
    orthographic one) and ``direction`` the unit vector from the centre of
    the axes towards the camera. Read from :meth:`Axes3D.get_proj`: the eye is
    the one point the projection sends to infinity, the preimage of the
    homogeneous point (0, 0, 1, 0).
    """
    M = np.asarray(ax.get_proj(), float)
    h = np.linalg.solve(M, np.array([0.0, 0.0, 1.0, 0.0]))
    lims = np.array([ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d()])
    centre, size = lims.mean(axis=1), float(np.ptp(lims, axis=1).max()) or 1.0
    d = view_direction(ax.elev, ax.azim)
    if abs(h[3]) > 1e-12 * np.abs(h[:3]).max():
        eye = h[:3] / h[3]
        if (eye - centre) @ d > 0 and np.linalg.norm(eye - centre) < 1e6 * size:
            return eye, (eye - centre) / np.linalg.norm(eye - centre)
    return None, d


def _ray_hits(origins: np.ndarray, dirs: np.ndarray, t_max: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """(m,) bool: whether the ray ``origins[i] + t dirs[i]``, 0 < t < t_max[i], meets a triangle.

    Möller–Trumbore, vectorised over the triangles ``tris`` (k, 3, 3).
    """
    hit = np.zeros(len(origins), bool)
    if len(tris) == 0:
        return hit
    v0 = tris[:, 0]
    e1, e2 = tris[:, 1] - v0, tris[:, 2] - v0
    scale = np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
    for i, (o, d) in enumerate(zip(origins, dirs)):
        pv = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, pv)
        ok = np.abs(det) > 1e-12 * scale
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        sv = o - v0
        u = np.einsum("ij,ij->i", sv, pv) * inv
        qv = np.cross(sv, e1)
        v = (qv @ d) * inv
        t = np.einsum("ij,ij->i", e2, qv) * inv
        hit[i] = bool(np.any(ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0) & (t < t_max[i])))
    return hit


def visible_points(points, normals, triangles, *, direction=None, eye=None,
                   offset: float = 0.0) -> np.ndarray:
    """(m,) bool: which surface points the camera sees.

    A point is hidden when its outward side faces away from the camera (the
    surface it lies on is between it and the camera) or when the ray from it
    to the camera meets one of ``triangles`` (another part of the object).

    Parameters
    ----------
    points : (m, 3) float
    normals : (m, 3) float or None
        Inward unit normals at the points (the outward side is −n); None or
        a zero row: only the ray test, from the point itself.
    triangles : (k, 3, 3) float
        The object as drawn.
    direction : (3,) float, optional
        Unit vector towards the camera (an orthographic camera, or the
        fallback when ``eye`` is None).
    eye : (3,) float, optional
        The camera's eye point (perspective): rays go to it and stop there.
    offset : float
        Length by which each ray starts outside the surface (along −n), so
        that the point's own face is not counted.
    """
    P = np.asarray(points, float).reshape(-1, 3)
    m = len(P)
    if eye is not None:
        D = np.asarray(eye, float)[None, :] - P
        dist = np.linalg.norm(D, axis=1)
        D = D / np.where(dist > 0, dist, 1.0)[:, None]
    else:
        d = np.asarray(direction if direction is not None else view_direction(), float)
        D = np.tile(d / np.linalg.norm(d), (m, 1))
        dist = np.full(m, np.inf)
    out_n = np.zeros((m, 3)) if normals is None else -np.asarray(normals, float).reshape(m, 3)
    has_n = np.linalg.norm(out_n, axis=1) > 0
    facing = np.einsum("ij,ij->i", out_n, D) > 1e-9  # edge-on counts as hidden
    origins = P + offset * out_n
    T = np.asarray(triangles, float).reshape(-1, 3, 3)
    # a point without a normal starts on its face: hits closer than the offset are its own
    t_min = np.where(has_n, 0.0, offset)
    blocked = _ray_hits(origins + t_min[:, None] * D, D, dist - t_min, T)
    return (facing | ~has_n) & ~blocked


def contact_visibility(view: GraspView, elev: float | None = None, azim: float | None = None, *,
                       which: str = "placed", eye=None, direction=None) -> np.ndarray:
    """(m,) bool: whether each contact is seen from the camera of a view.

    Parameters
    ----------
    view : GraspView
    elev, azim : float, optional
        Camera angles in degrees (default :data:`DEFAULT_VIEW`); used when
        neither ``eye`` nor ``direction`` is given (an orthographic camera).
    which : ``"placed"`` or ``"nominal"``
        Test the worst placement r* (with the normals at r*) or the nominal
        contacts r0.
    eye, direction : (3,) float, optional
        A perspective eye point, or a unit direction towards the camera
        (:func:`camera_of` gives both for a matplotlib axes).

    The object is the view's triangles (the mesh, plane faces and patches as
    drawn), so the same test serves every kind of surface; see
    :func:`visible_points`.
    """
    if which == "placed":
        pts, nrm = view.placed, view.normals
    elif which == "nominal":
        pts, nrm = view.nominal, view.nominal_normals
    else:
        raise InputError("which", f"must be 'placed' or 'nominal', got {which!r}")
    if eye is None and direction is None:
        direction = view_direction(elev, azim)
    tris = [t.reshape(-1, 3, 3) for _, t in view.object_parts if len(t)]
    T = np.concatenate(tris) if tris else np.zeros((0, 3, 3))
    return visible_points(pts, nrm, T, direction=direction, eye=eye,
                          offset=VISIBILITY_OFFSET * view.length)


# ---------------------------------------------------------------------------
# matplotlib
# ---------------------------------------------------------------------------

def draw_matplotlib(view: GraspView, *, elev: float | None = None, azim: float | None = None,
                    size=(7.0, 6.0)):
    """Draw the view on a new matplotlib figure (its own Agg canvas, no pyplot); returns
    ``(fig, ax, visibility)``.

    ``visibility`` is ``{"nominal": (m,) bool, "placed": (m,) bool}`` from
    :func:`contact_visibility` for the axes' own camera. Every contact artist
    carries a gid named like the glb nodes (``region_C1``, ``nominal_C1``,
    ``placed_C1``, ``displacement_C1``, ``cone_C1``, ``velocity_C1``,
    ``label_C1``; the object's parts ``object``/``face_…``), which SVG output
    keeps as element ids; its zorder is ``Z_FRONT + Z_LAYER[kind]`` when its
    point is seen and ``Z_LAYER[kind]`` (behind the object, :data:`Z_OBJECT`)
    when it is not. Regions and r0 markers follow r0's visibility, cones, r*
    markers, velocities and labels r*'s, and a displacement arrow is in front
    when either end is.
    """
    from .plots import new_figure, require_matplotlib  # own Agg canvas: no pyplot, no backend change

    require_matplotlib()
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    elev = DEFAULT_VIEW[0] if elev is None else elev
    azim = DEFAULT_VIEW[1] if azim is None else azim
    L = view.length
    fig, first = new_figure(size)
    first.remove()  # the 3D axes below replaces it
    # matplotlib sorts 3D artists by their mean depth, which puts a small marker wherever the
    # average of a large surface falls; the order is set here instead, from what the camera sees
    ax = fig.add_subplot(projection="3d", computed_zorder=False)
    lo, hi = view.bounds()
    mid, half = (lo + hi) / 2, (hi - lo).max() / 2 * 1.05
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=elev, azim=azim)
    eye, direction = camera_of(ax)
    seen = {w: contact_visibility(view, which=w, eye=eye, direction=direction)
            for w in ("nominal", "placed")}
    index = {n: i for i, n in enumerate(view.names)}

    def z(kind, visible):
        return Z_LAYER[kind] + (Z_FRONT if visible else 0)

    for pname, tris in view.object_parts:
        ax.add_collection3d(Poly3DCollection(tris, facecolors=COLORS["object"], shade=True,
                                             edgecolor="none" if len(tris) > 200 else (0.35, 0.35, 0.4, 0.8),
                                             linewidth=0.6, zorder=Z_OBJECT, gid=pname))
    for name, tris, ring in view.regions:
        vis = bool(seen["nominal"][index[name]])
        if len(tris):
            ax.add_collection3d(Poly3DCollection(tris, facecolor=COLORS["region"], edgecolor="none",
                                                 zorder=z("region", vis), gid=f"region_{name}"))
        if ring is not None:
            ax.plot(*ring.T, color=(0.05, 0.3, 0.7), lw=0.9, zorder=z("ring", vis),
                    gid=f"region_{name}_boundary")
    for i, (name, apex, axis, ang, h) in enumerate(view.cones):
        zc = z("cone", bool(seen["placed"][i]))
        if ang > 1e-6:
            V, F = _cone_mesh(apex, axis, ang, h)
            ax.add_collection3d(Poly3DCollection(V[F[: len(F) // 2]], facecolor=COLORS["cone"],
                                                 edgecolor=(0.8, 0.45, 0.0, 0.4), linewidth=0.2,
                                                 zorder=zc, gid=f"cone_{name}"))
        else:
            seg = np.stack([apex, apex + h * axis])
            ax.plot(*seg.T, color=COLORS["cone"][:3], lw=2.0, zorder=zc, gid=f"cone_{name}")
    d = view.placed - view.nominal
    moved = np.linalg.norm(d, axis=1) > 1e-9 * L
    ks = _velocity_scale(view)
    for i, name in enumerate(view.names):
        v0, v1 = bool(seen["nominal"][i]), bool(seen["placed"][i])
        ax.scatter(*view.nominal[i], color=COLORS["nominal"], s=14, depthshade=False,
                   zorder=z("nominal", v0), gid=f"nominal_{name}")
        ax.scatter(*view.placed[i], color=COLORS["placed"], s=18, depthshade=False,
                   zorder=z("placed", v1), gid=f"placed_{name}")
        if moved[i]:
            ax.quiver(*view.nominal[i], *d[i], color=COLORS["displacement"], arrow_length_ratio=0.3,
                      lw=1.2, zorder=z("displacement", v0 or v1), gid=f"displacement_{name}")
        if ks > 0 and np.linalg.norm(view.velocities[i]) > 0:
            ax.quiver(*view.placed[i], *(ks * view.velocities[i]), color=COLORS["velocity"],
                      arrow_length_ratio=0.25, lw=1.0, zorder=z("velocity", v1),
                      gid=f"velocity_{name}")
        ax.text(*(view.placed[i] + 0.02 * L), name, fontsize=7, zorder=z("label", v1),
                gid=f"label_{name}")
    a, b = _axis_segment(view)
    if view.screw.kind == "rotation":
        ax.add_collection3d(Line3DCollection([np.stack([a, b])], colors=[COLORS["screw_axis"]],
                                             linewidths=1.6, linestyles="dashdot", zorder=Z_SCREW,
                                             gid="screw_axis"))
        ax.quiver(*b, *(0.12 * L * view.screw.direction), color=COLORS["screw_axis"],
                  arrow_length_ratio=0.4, lw=2.0, zorder=Z_SCREW, gid="screw_axis_direction")
    else:
        c = view.screw.point
        ax.quiver(*c, *(0.25 * L * view.screw.direction), color=COLORS["screw_axis"],
                  arrow_length_ratio=0.3, lw=2.0, zorder=Z_SCREW, gid="screw_axis")
    ax.set_xlabel("x"); ax.set_ylabel("y"); ax.set_zlabel("z")
    ax.tick_params(labelsize=7)
    handles = []
    if view.object_parts:
        handles.append(Patch(facecolor=COLORS["object"], edgecolor="0.4", label="object"))
    if view.regions:
        handles.append(Patch(facecolor=COLORS["region"], label="region $R_i$ ($\\|r-r_0\\|\\leq\\rho$)"))
    handles += [Line2D([], [], marker="o", ls="none", color=COLORS["nominal"], label="nominal contact $r_0$"),
                Line2D([], [], marker="o", ls="none", color=COLORS["placed"], label="worst placement $r^*$")]
    if moved.any():
        handles.append(Line2D([], [], color=COLORS["displacement"], label="displacement $r^*-r_0$"))
    handles += [Patch(facecolor=COLORS["cone"], label="friction cone at $r^*$ ($\\mu_0/\\kappa$)"),
                Line2D([], [], color=COLORS["velocity"], label="velocity under $u^*$"),
                Line2D([], [], color=COLORS["screw_axis"], ls="-.",
                       label="screw axis of $u^*$" if view.screw.kind == "rotation"
                       else "$u^*$ (translation)")]
    ax.legend(handles=handles, loc="upper left", fontsize=7, framealpha=0.85)
    ax.set_title(f"{view.title}\n{view.subtitle}", fontsize=8.5)
    return fig, ax, seen


def figure(view: GraspView, *, elev: float | None = None, azim: float | None = None,
           size=(7.0, 6.0)):
    """The view as a :class:`matplotlib.figure.Figure` (a notebook displays it; nothing is
    written). Contacts the camera does not see are drawn behind the semi-transparent object
    (:func:`draw_matplotlib`)."""
    import matplotlib

    with matplotlib.rc_context(_RC):
        fig, _, _ = draw_matplotlib(view, elev=elev, azim=azim, size=size)
    return fig


_RC = {"font.size": 9, "savefig.bbox": "tight", "svg.fonttype": "none", "pdf.fonttype": 42}


def render_matplotlib(view: GraspView, path, *, elev: float | None = None,
                      azim: float | None = None, dpi: int = 200, size=(7.0, 6.0)) -> Path:
    """Write the view as PNG, PDF or SVG (by suffix) on an Agg canvas (:func:`figure`)."""
    import matplotlib

    path = Path(path)
    with matplotlib.rc_context(_RC):
        fig, _, _ = draw_matplotlib(view, elev=elev, azim=azim, size=size)
        fig.savefig(path, dpi=dpi)
    return path


# ---------------------------------------------------------------------------
# trimesh (glTF binary, PLY)
# ---------------------------------------------------------------------------

def _rgba(name):
    return (np.array(COLORS[name]) * 255).round().astype(np.uint8)


def _arrow_mesh(start, vec, radius):
    import trimesh

    length = float(np.linalg.norm(vec))
    head = min(0.3 * length, 6 * radius)
    shaft = trimesh.creation.cylinder(radius=radius, height=max(length - head, 1e-9), sections=12)
    shaft.apply_translation([0, 0, (length - head) / 2])
    tip = trimesh.creation.cone(radius=2.5 * radius, height=head, sections=12)
    tip.apply_translation([0, 0, length - head])
    m = trimesh.util.concatenate([shaft, tip])
    z = np.array([0.0, 0.0, 1.0])
    T = trimesh.geometry.align_vectors(z, np.asarray(vec, float) / length)
    T[:3, 3] = start
    m.apply_transform(T)
    return m


def _tri_mesh(tris, color):
    import trimesh

    tris = np.asarray(tris, float)
    V = tris.reshape(-1, 3)
    F = np.arange(len(V)).reshape(-1, 3)
    m = trimesh.Trimesh(V, F, process=False)
    m.visual.face_colors = np.tile(_rgba(color), (len(F), 1))
    return m


def scene_nodes(view: GraspView) -> list:
    """(node name, trimesh.Trimesh) pairs of the view, coloured."""
    import trimesh

    L = view.length
    nodes = []
    for i, (name, tris) in enumerate(view.object_parts):
        nodes.append((name if name == "object" else f"object_{name}", _tri_mesh(tris, "object")))
    for name, tris, _ in view.regions:
        if len(tris):
            both = np.concatenate([tris, tris[:, ::-1]])  # visible from either side
            nodes.append((f"region_{name}", _tri_mesh(both, "region")))
    rpt = POINT_RADIUS * L
    for tag, pts in (("nominal", view.nominal), ("placed", view.placed)):
        for name, p in zip(view.names, pts):
            s = trimesh.creation.icosphere(subdivisions=2, radius=rpt)
            s.apply_translation(p)
            s.visual.face_colors = np.tile(_rgba(tag), (len(s.faces), 1))
            nodes.append((f"{tag}_{name}", s))
    for name, a, b in zip(view.names, view.nominal, view.placed):
        if np.linalg.norm(b - a) > 1e-9 * L:
            m = _arrow_mesh(a, b - a, 0.25 * rpt)
            m.visual.face_colors = np.tile(_rgba("displacement"), (len(m.faces), 1))
            nodes.append((f"displacement_{name}", m))
    for name, apex, axis, ang, h in view.cones:
        V, F = _cone_mesh(apex, axis, max(ang, math.radians(1.0)), h)
        m = trimesh.Trimesh(V, F, process=False)
        m.visual.face_colors = np.tile(_rgba("cone"), (len(F), 1))
        nodes.append((f"cone_{name}", m))
    ks = _velocity_scale(view)
    if ks > 0:
        for name, p, v in zip(view.names, view.placed, view.velocities):
            if np.linalg.norm(v) * ks > 1e-6 * L:
                m = _arrow_mesh(p, ks * v, 0.25 * rpt)
                m.visual.face_colors = np.tile(_rgba("velocity"), (len(m.faces), 1))
                nodes.append((f"velocity_{name}", m))
    a, b = _axis_segment(view)
    if view.screw.kind == "rotation":
        m = _arrow_mesh(a, b - a, 0.3 * rpt)
    else:
        m = _arrow_mesh(view.screw.point, 0.25 * L * view.screw.direction, 0.3 * rpt)
    m.visual.face_colors = np.tile(_rgba("screw_axis"), (len(m.faces), 1))
    nodes.append(("screw_axis", m))
    return nodes


def render_trimesh(view: GraspView, path) -> Path:
    """Write the view as a glTF binary (``.glb``, named nodes) or one coloured ``.ply`` mesh."""
    import trimesh

    path = Path(path)
    nodes = scene_nodes(view)
    if path.suffix.lower() == ".ply":
        trimesh.util.concatenate([m for _, m in nodes]).export(path)
        return path
    scene = trimesh.Scene()
    for name, m in nodes:
        scene.add_geometry(m, node_name=name, geom_name=name)
    scene.metadata["title"] = view.title
    scene.metadata.update({k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                           for k, v in view.info.items()})
    data = scene.export(file_type="glb")
    path.write_bytes(data)
    return path


def render(view: GraspView, path, *, elev=None, azim=None, dpi: int = 200) -> Path:
    """Write ``view`` to ``path`` in the format its suffix names (:data:`FORMATS`)."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise InputError("out", f"unknown format {suffix or '(none)'!r} "
                         f"(use one of {', '.join(FORMATS)})")
    if FORMATS[suffix] == "matplotlib":
        return render_matplotlib(view, path, elev=elev, azim=azim, dpi=dpi)
    return render_trimesh(view, path)


def show(problem, path=None, *, rho: float = 0.0, kappa: float = 1.0, method: str = "decoupled",
         rng=0, n_starts=None, view=None, dpi: int = 200):
    """Run Algorithm 1 at (κ, ρ) and draw its answer, as ``conegrasp show`` does.

    Parameters
    ----------
    problem : UncertainGrasp
    path : str or Path, optional
        ``.png``, ``.pdf`` or ``.svg`` (the figure, written), ``.glb`` or ``.ply`` (a 3D
        scene, written); None writes nothing.
    view : (float, float), optional
        Camera elevation and azimuth in degrees (figures only).

    Returns
    -------
    matplotlib.figure.Figure or trimesh.Scene
        The figure (a notebook displays it), or for ``.glb``/``.ply`` the scene written. The
        Algorithm-1 answer drawn is its ``result`` attribute (a :class:`Problem1Result`).
    """
    from ..problem1 import solve_problem1

    suffix = None if path is None else Path(path).suffix.lower()
    if suffix is not None and suffix not in FORMATS:
        raise InputError("out", f"unknown format {suffix or '(none)'!r} "
                         f"(use one of {', '.join(FORMATS)})")
    res = solve_problem1(problem, kappa, rho, method=method, rng=rng, n_starts=n_starts)
    gv = build_view(problem, res)
    if suffix is not None and FORMATS[suffix] != "matplotlib":
        import trimesh

        render_trimesh(gv, path)
        out = trimesh.Scene()
        for name, m in scene_nodes(gv):
            out.add_geometry(m, node_name=name, geom_name=name)
    else:
        elev, azim = (None, None) if view is None else view
        out = figure(gv, elev=elev, azim=azim)
        if path is not None:
            import matplotlib

            with matplotlib.rc_context(_RC):
                out.savefig(Path(path), dpi=dpi)
    out.result = res
    return out
