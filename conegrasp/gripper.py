"""Parallel-jaw grippers: from a gripper pose to the two contacts on a mesh.

A parallel-jaw gripper is described in its *hand frame* (the frame whose pose
a grasp dataset stores): the two finger pads are centred at

    p± = ± h · e_close + depth · e_approach

with ``h`` the half-opening, ``e_close`` the closing axis (x) and
``e_approach`` the approach axis (z). Closing moves the + pad along −e_close
and the − pad along +e_close until each first meets the object. The contact
of a pad is the first point where the ray from its centre along its closing
direction enters the mesh, within the span 2h (the pad can travel up to the
other pad's start; an object off the centre line is pushed, as a real
gripper with coupled fingers does). A pad whose ray first meets a face from
behind started *inside* the object; a pad whose ray meets nothing within the
span closes on nothing. Both are recorded misses (:attr:`JawContacts.miss`),
never exceptions.

Presets (:data:`PRESETS`)
    ``franka``: the Franka Emika Panda hand as ACRONYM uses it (metres):
    fingers at ±0.041 along the hand's x axis, pads centred 0.1034 along z
    (the Panda's tool-centre depth), closing along x. The pad radius
    0.008 m is an approximation of the ~16 mm rubber fingertip, used for the
    soft-contact torsional friction.
    ``franka-mm``: the same in millimetres, for objects meshed in mm.

Soft contacts
    A pad pressed with normal force f_n over a disc of radius a with uniform
    pressure can resist a torsion up to (2/3)·μ·a·f_n, so the SFCe torsional
    coefficient (a length, like the paper's μ_s0) is
    :func:`torsional_friction` = (2/3)·μ·a.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .errors import InputError

PAD_PRESSURE_FACTOR = 2.0 / 3.0
"""Torsional friction of a disc pad under uniform pressure: μ_s = factor · μ · a."""


@dataclass(frozen=True)
class Gripper:
    """A parallel-jaw gripper in its hand frame.

    Parameters
    ----------
    name : str
    half_opening : float
        Distance (length units) of each open finger pad's centre from the
        hand's closing plane (x = 0), h > 0.
    depth : float
        Pad-centre position along the approach axis (z), length units.
    pad_radius : float
        Finger-pad contact patch radius a ≥ 0, length units (for μ_s).
    units : str
        Length unit of the numbers above (``m`` or ``mm``; informative).
    """

    name: str
    half_opening: float
    depth: float
    pad_radius: float
    units: str = "m"

    def __post_init__(self):
        for key in ("half_opening", "depth", "pad_radius"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float, np.floating)) and np.isfinite(v)):
                raise InputError(f"gripper.{key}", "must be a finite number")
        if self.half_opening <= 0:
            raise InputError("gripper.half_opening", "must be > 0")
        if self.pad_radius < 0:
            raise InputError("gripper.pad_radius", "must be >= 0")

    def scaled(self, factor: float) -> "Gripper":
        """The same gripper with every length multiplied by ``factor``."""
        return replace(self, half_opening=self.half_opening * factor, depth=self.depth * factor,
                       pad_radius=self.pad_radius * factor)

    def pads(self, poses, half_openings=None) -> tuple[np.ndarray, np.ndarray]:
        """Pad centres and closing directions in the object frame.

        Parameters
        ----------
        poses : (N, 4, 4) float
            Hand-frame poses in the object frame (rigid transforms).
        half_openings : (N,) float, optional
            Per-pose half-openings (a dataset's width / 2); default the gripper's.

        Returns
        -------
        centres : (N, 2, 3) float
            [+ pad, − pad] centres.
        directions : (N, 2, 3) float
            Unit closing directions of the two pads (−x and +x of the hand).
        """
        T = np.asarray(poses, float).reshape(-1, 4, 4)
        h = (np.full(len(T), self.half_opening) if half_openings is None
             else np.asarray(half_openings, float).reshape(len(T)))
        R, p = T[:, :3, :3], T[:, :3, 3]
        ex, ez = R[:, :, 0], R[:, :, 2]
        base = p + self.depth * ez
        centres = np.stack([base + h[:, None] * ex, base - h[:, None] * ex], axis=1)
        directions = np.stack([-ex, ex], axis=1)
        return centres, directions


PRESETS = {
    "franka": Gripper("franka", half_opening=0.041, depth=0.1034, pad_radius=0.008, units="m"),
    "franka-mm": Gripper("franka-mm", half_opening=41.0, depth=103.4, pad_radius=8.0, units="mm"),
}
"""Named grippers (see the module docstring)."""


def get_gripper(spec) -> Gripper:
    """A :class:`Gripper` from a preset name, a ``"H,DEPTH,PAD"`` triple or a Gripper.

    Raises
    ------
    InputError
        Naming ``gripper`` for an unknown preset or a malformed triple.
    """
    if isinstance(spec, Gripper):
        return spec
    if not isinstance(spec, str) or not spec.strip():
        raise InputError("gripper", "give a preset name or HALF_OPENING,DEPTH,PAD_RADIUS")
    key = spec.strip().lower()
    if key in PRESETS:
        return PRESETS[key]
    parts = key.split(",")
    if len(parts) == 3:
        try:
            h, d, a = (float(x) for x in parts)
        except ValueError:
            raise InputError("gripper", f"{spec!r}: HALF_OPENING,DEPTH,PAD_RADIUS must be numbers") from None
        return Gripper("custom", h, d, a, units="")
    raise InputError("gripper", f"unknown preset {spec!r} (known: {', '.join(PRESETS)}; "
                     "or HALF_OPENING,DEPTH,PAD_RADIUS)")


def torsional_friction(mu: float, pad_radius: float) -> float:
    """μ_s (length units) of a disc pad of radius a under uniform pressure: (2/3)·μ·a."""
    return PAD_PRESSURE_FACTOR * float(mu) * float(pad_radius)


@dataclass
class JawContacts:
    """Where the two pads of one grasp meet the object.

    Attributes
    ----------
    positions : (2, 3) float
        Contact points [+ pad, − pad] (NaN on a miss).
    normals : (2, 3) float
        Inward unit surface normals at the contacts (NaN on a miss).
    faces : (2,) int
        Mesh faces hit (−1 on a miss).
    travel : (2,) float
        Distance each pad travelled before contact (NaN on a miss).
    miss : str or None
        Why the grasp has no two contacts (None when it has).
    """

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    travel: np.ndarray
    miss: str | None = None


def close_fingers(gripper: Gripper, mesh, poses, half_openings=None) -> list[JawContacts]:
    """Close the gripper at every pose and find the two first contacts.

    Parameters
    ----------
    gripper : Gripper
    mesh : trimesh.Trimesh
        The object, in the poses' frame and length unit (outward-oriented).
    poses : (N, 4, 4) float
    half_openings : (N,) float, optional

    Returns
    -------
    list of JawContacts
        One per pose; misses are recorded, not raised.
    """
    T = np.asarray(poses, float).reshape(-1, 4, 4)
    n = len(T)
    centres, dirs = gripper.pads(T, half_openings)
    h = (np.full(n, gripper.half_opening) if half_openings is None
         else np.asarray(half_openings, float).reshape(n))
    origins = centres.reshape(-1, 3)
    directions = dirs.reshape(-1, 3)
    out_normals = np.asarray(mesh.face_normals, float)
    first_face = np.full(2 * n, -1, int)
    first_loc = np.full((2 * n, 3), np.nan)
    if n:
        tri, ray, loc = mesh.ray.intersects_id(origins, directions, multiple_hits=False,
                                               return_locations=True)
        if len(ray):
            first_face[ray] = tri
            first_loc[ray] = np.asarray(loc, float).reshape(-1, 3)
    travel = np.einsum("ij,ij->i", first_loc - origins, directions)
    out = []
    for k in range(n):
        faces = first_face[2 * k:2 * k + 2]
        loc = first_loc[2 * k:2 * k + 2]
        t = travel[2 * k:2 * k + 2]
        miss = None
        for j, side in enumerate(("+", "-")):
            f = faces[j]
            if f >= 0 and out_normals[f] @ directions[2 * k + j] > 0:
                miss = f"finger {side} starts inside the object"
                break
        if miss is None:
            for j, side in enumerate(("+", "-")):
                if faces[j] < 0 or not t[j] <= 2.0 * h[k]:
                    miss = f"finger {side} closes on nothing"
                    break
        if miss is not None:
            out.append(JawContacts(np.full((2, 3), np.nan), np.full((2, 3), np.nan),
                                   np.full(2, -1, int), np.full(2, np.nan), miss))
            continue
        out.append(JawContacts(loc.copy(), -out_normals[faces].copy(), faces.copy(), t.copy()))
    return out


SAMPLER_OFFSET = 1e-4
"""Antipodal sampler: the exit ray starts this fraction of the object diagonal inside."""

SAMPLER_MIN_WIDTH = 1e-2
"""Antipodal sampler: pairs closer than this fraction of the diagonal are redrawn."""


def antipodal_poses(mesh, n: int, gripper: Gripper, rng=0, max_angle_deg: float = 20.0,
                    max_tries: int = 20) -> np.ndarray:
    """Hand poses sampled as an antipodal grasp sampler does (ACRONYM-like).

    A surface point p1 is drawn by area; a closing axis is drawn uniformly in
    the cone of half-angle ``max_angle_deg`` about the inward normal there;
    the ray from p1 along it exits the object at p2. The pads close along
    p1 → p2 about its midpoint, approaching along a random axis
    perpendicular to it. Pairs wider than the gripper's opening are redrawn.
    No collision check with the hand body is made (so some pads may start
    inside the object: those grasps are recorded misses in a batch).

    Parameters
    ----------
    mesh : trimesh.Trimesh
    n : int
        Number of poses.
    gripper : Gripper
    rng : numpy.random.Generator or int
    max_angle_deg : float
        Largest angle between the closing axis and the surface normal at p1.
    max_tries : int
        Rounds of redrawing before giving up (fewer poses are returned).

    Returns
    -------
    (k, 4, 4) float
        k ≤ n hand poses in the mesh's frame.
    """
    rng = np.random.default_rng(rng)
    diag = float(np.linalg.norm(mesh.extents))
    out = []
    cos_max = np.cos(np.radians(max_angle_deg))
    for _ in range(max_tries):
        need = n - len(out)
        if need <= 0:
            break
        m = 2 * need + 8
        pts, faces = _sample_surface(mesh, m, rng)
        inward = -np.asarray(mesh.face_normals, float)[faces]
        axis = _cone_sample(inward, cos_max, rng)
        # start a little inside so that the first hit is where the ray leaves the object
        start = pts + SAMPLER_OFFSET * diag * axis
        tri, ray, loc = mesh.ray.intersects_id(start, axis, multiple_hits=False,
                                               return_locations=True)
        loc = np.asarray(loc, float).reshape(-1, 3)
        for r, f2, p2 in zip(ray, tri, loc):
            w = float(np.linalg.norm(p2 - pts[r]))
            if not (SAMPLER_MIN_WIDTH * diag < w < 2 * gripper.half_opening):
                continue
            if np.asarray(mesh.face_normals, float)[f2] @ axis[r] <= 0:
                continue  # entered another part instead of leaving: not an antipodal pair
            x = (p2 - pts[r]) / w
            a = rng.standard_normal(3)
            z = a - (a @ x) * x
            z /= np.linalg.norm(z)
            y = np.cross(z, x)
            T = np.eye(4)
            T[:3, :3] = np.column_stack([x, y, z])
            T[:3, 3] = 0.5 * (pts[r] + p2) - gripper.depth * z
            out.append(T)
            if len(out) == n:
                break
    return np.array(out).reshape(-1, 4, 4)


def _sample_surface(mesh, m, rng):
    area = np.asarray(mesh.area_faces, float)
    faces = rng.choice(len(area), size=m, p=area / area.sum())
    tri = np.asarray(mesh.triangles, float)[faces]
    u, v = rng.random(m), rng.random(m)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    pts = tri[:, 0] + u[:, None] * (tri[:, 1] - tri[:, 0]) + v[:, None] * (tri[:, 2] - tri[:, 0])
    return pts, faces


def _cone_sample(axes, cos_max, rng):
    """Unit vectors uniform in the cones of half-angle acos(cos_max) about each axis (k, 3)."""
    k = len(axes)
    c = 1 - rng.random(k) * (1 - cos_max)
    phi = 2 * np.pi * rng.random(k)
    s = np.sqrt(np.maximum(0.0, 1 - c * c))
    helper = np.where(np.abs(axes[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    e1 = np.cross(axes, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(axes, e1)
    return c[:, None] * axes + s[:, None] * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
