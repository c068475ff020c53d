"""What a view of a grasp holds (:class:`GraspView`), its twist as a screw, and the sizes,
colours and layers both renderers share (:mod:`conegrasp.report.view`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..cones.models import tangent_frame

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


def cone_mesh(apex, axis, half_angle, height, k=24):
    """Vertices (k+2, 3) and faces of a cone with apex, unit axis, half-angle and height."""
    a = np.asarray(axis, float)
    e1, e2 = tangent_frame(a)
    rad = height * math.tan(half_angle)
    t = np.linspace(0.0, 2 * np.pi, k, endpoint=False)
    ring = apex + height * a + rad * (np.outer(np.cos(t), e1) + np.outer(np.sin(t), e2))
    V = np.vstack([apex[None], ring, (apex + height * a)[None]])
    F = [(0, 1 + j, 1 + (j + 1) % k) for j in range(k)]
    F += [(k + 1, 1 + (j + 1) % k, 1 + j) for j in range(k)]
    return V, np.array(F)


def axis_segment(view: GraspView):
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


def velocity_scale(view: GraspView) -> float:
    vmax = float(np.max(np.linalg.norm(view.velocities, axis=1))) if len(view.velocities) else 0.0
    return ARROW_LENGTH * view.length / vmax if vmax > 0 else 0.0
