"""Parallel-jaw grippers: from a gripper pose to the two contacts on a mesh.

A parallel-jaw gripper is described in its *hand frame* (the frame whose pose
a grasp dataset stores): the two finger pads are centred at

    p± = ± h · e_close + depth · e_approach

with ``h`` the half-opening, ``e_close`` the closing axis (x) and
``e_approach`` the approach axis (z). Closing moves the + pad along −e_close
and the − pad along +e_close until each first meets the object, within the
span 2h (the pad can travel up to the other pad's start; an object off the
centre line is pushed, as a real gripper with coupled fingers does).

A pad is a disc, not a point (:func:`close_fingers`)
    Each pad closes as a bundle of parallel rays over its disc of radius a
    (a square grid of spacing a / ``pad_rays``, clipped to the disc; equal
    areas). The pad stops where any part of it first meets the object
    (travel τ_min); the *touched patch* is the part of the pad within the
    pad's compliance δ = ``compliance`` · a of that stop (rays entering the
    mesh at travel ≤ τ_min + δ) and, when the pad meets a face (below), all
    of that face's plane under the pad (a pad pressed on a face it reaches
    conforms to it, as the previous single-ray model assumed). The contact
    is the surface point under the patch's centroid (the ray from the
    centroid of the touched part of the pad), its normal the patch's mean
    inward normal, and μ_s shrinks with the patch
    (:attr:`JawContacts.torsion_scale`). ``pad_contact_fraction``
    (:attr:`JawContacts.fraction`) is the touched share of the pad.

    Face or edge. The pad first meets the plane of the face it touches at
    the pad's rim in the direction the face tilts towards (or everywhere,
    when the face is parallel to the pad). If the first touch is there, the
    pad's rim rests on the face: a *face* contact, with the face's normal.
    If it is not, the face ends under the pad at a convex edge or vertex of
    the object (a rim, a corner, a facet edge of a curved mesh): an
    *edge–face* contact (:attr:`JawContacts.edge`), whose normal is the
    pad's own closing direction (a flat pad pushes along its normal), and
    whose patch is the compliance strip alone.

    A pad with a ray that first meets a face from behind started *inside* the
    object; a pad none of whose rays meets the object within the span closes
    on nothing. Both are recorded misses (:attr:`JawContacts.miss`), never
    exceptions; a pad whose centre ray misses but whose rim touches is a
    contact. ``pad_radius = 0`` (or ``pad_rays = 0``) is the single ray from
    the pad centre.

Stiff pads (``Gripper.conform_faces = False``)
    By default a pad that meets a face conforms to that face's whole plane under it, however
    far the face tilts (the single-ray model's contact, at the pad centre's projection). With
    ``conform_faces=False`` the patch is only the part within the compliance δ: a face tilted
    from the pad is touched by the strip at the pad's rim, the contact is there, and the line
    between two such rim contacts is *further* off the normals than the tilt (the couple that
    turns a tilted box flush in a vise). Against the MuJoCo labels of
    ``experiments/score_vs_success.py`` (seed 0, first touch) it ranked worse than the
    default (box 0.83 against 0.93, heavy box 0.86 against 0.91, mug 0.14 against 0.44): the
    rim contact is real for a rigid pad, but the object does not stay there, it turns
    (:func:`conegrasp.settle.settle`). Kept as an option, not the default.

Where the squeeze leaves the object (:func:`conegrasp.settle.settle`, ``Gripper.settle``)
    When the first-touch contacts do not stick (:func:`conegrasp.settle.sticks`: the line between them leaves
    a friction cone), a free object squeezed by the jaws turns and shifts until they do, the
    pads closing further as it moves. :func:`conegrasp.settle.settle` follows that quasi-statically (a pattern
    search on the jaws' separation over small turns and shifts) and returns the settled
    contacts, or the first touch when the search ends without a hold. The batch scores the
    settled contacts when ``Gripper.settle`` is set (off by default: it costs up to
    ~400 closings per slipping grasp).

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
    :func:`torsional_friction` = (2/3)·μ·a. Over a touched patch P of the
    pad (uniform pressure) it is μ times the mean distance of P's points from
    P's centroid; :attr:`JawContacts.torsion_scale` is that mean over the
    full pad's (1 for a full pad, smaller for the half disc of a pad half
    over an edge or the strip of an edge contact), computed on the ray grid.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from .errors import InputError

PAD_PRESSURE_FACTOR = 2.0 / 3.0
"""Torsional friction of a disc pad under uniform pressure: μ_s = factor · μ · a."""

PAD_RAYS = 3
"""Default rays per pad radius of the pad's ray grid (3: 29 rays over the disc)."""

PAD_COMPLIANCE = 0.1
"""Default pad compliance δ as a fraction of the pad radius (0.8 mm for the Franka pad)."""

PARALLEL_SIN = 1e-6
"""A face whose normal is within this sine of the closing direction is parallel to the pad."""

COPLANAR_TOL = 1e-6
"""Rays hit the first-touched face's plane when their normals agree to this (1 − cos) and
their hits lie within this fraction of the pad radius of the plane."""

BARYCENTRIC_TOL = 1e-9
"""Ray–triangle test: a ray this close (barycentric) to a triangle's edge hits it."""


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
        Finger-pad radius a ≥ 0, length units (the pad's ray bundle and μ_s).
    units : str
        Length unit of the numbers above (``m`` or ``mm``; informative).
    pad_rays : int
        Rays per pad radius of the pad's ray grid (0: the centre ray only).
    compliance : float
        Pad compliance δ as a fraction of a (the depth within which the pad
        touches beyond its first touch).
    conform_faces : bool
        True: a pad that meets a face conforms to that face's whole plane
        under the pad, however far the face tilts from the pad (the patch and
        contact of the single-ray model). False: the pad is as stiff as its
        compliance says: the touched patch is the part within δ of the first
        touch, so a pad meeting a face tilted from it touches with the strip
        at its rim and the contact is there (see the module docstring).
    settle : bool
        Score a grasp where the squeeze leaves a free object (:func:`conegrasp.settle.settle`)
        instead of where the pads first touch it (the batch; :func:`close_fingers`
        itself always gives the first touch).
    """

    name: str
    half_opening: float
    depth: float
    pad_radius: float
    units: str = "m"
    pad_rays: int = PAD_RAYS
    compliance: float = PAD_COMPLIANCE
    conform_faces: bool = True
    settle: bool = False

    def __post_init__(self):
        for key in ("half_opening", "depth", "pad_radius"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float, np.floating)) and np.isfinite(v)):
                raise InputError(f"gripper.{key}", "must be a finite number")
        if self.half_opening <= 0:
            raise InputError("gripper.half_opening", "must be > 0")
        if self.pad_radius < 0:
            raise InputError("gripper.pad_radius", "must be >= 0")
        if not (isinstance(self.pad_rays, (int, np.integer)) and 0 <= self.pad_rays <= 32):
            raise InputError("gripper.pad_rays", "must be an integer in 0..32")
        if not (isinstance(self.compliance, (int, float, np.floating))
                and np.isfinite(self.compliance) and self.compliance >= 0):
            raise InputError("gripper.compliance", "must be a finite number >= 0")

    def pad_grid(self) -> np.ndarray:
        """(m, 2) offsets of the pad's rays in the pad plane (units of length, along the
        hand's y and z axes): a square grid of spacing a / pad_rays clipped to the disc."""
        n = int(self.pad_rays)
        if self.pad_radius == 0 or n == 0:
            return np.zeros((1, 2))
        i, j = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1), indexing="ij")
        keep = i * i + j * j <= n * n
        return np.column_stack([i[keep], j[keep]]).astype(float) * (self.pad_radius / n)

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
        Distance each pad travelled before its first touch (NaN on a miss).
    miss : str or None
        Why the grasp has no two contacts (None when it has).
    fraction : (2,) float
        ``pad_contact_fraction``: the touched share of each pad (NaN on a miss).
    edge : (2,) bool
        The pad meets a convex edge or vertex (normal: the pad's closing direction).
    torsion_scale : (2,) float
        μ_s of the touched patch over μ_s of the full pad (see the module docstring).
    """

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    travel: np.ndarray
    miss: str | None = None
    fraction: np.ndarray = None
    edge: np.ndarray = None
    torsion_scale: np.ndarray = None

    def __post_init__(self):
        if self.fraction is None:
            self.fraction = np.full(2, np.nan if self.miss else 1.0)
        if self.edge is None:
            self.edge = np.zeros(2, bool)
        if self.torsion_scale is None:
            self.torsion_scale = np.full(2, np.nan if self.miss else 1.0)


def close_fingers(gripper: Gripper, mesh, poses, half_openings=None) -> list[JawContacts]:
    """Close the gripper at every pose and find where each pad touches (module docstring).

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
    grid = gripper.pad_grid()
    full_torsion = _mean_spread(grid)
    tris = np.asarray(mesh.triangles, float)
    out_normals = np.asarray(mesh.face_normals, float)
    faces = np.asarray(mesh.faces, int)
    mesh_arrays = (np.asarray(mesh.vertices, float), faces[:, 0], faces[:, 1], faces[:, 2])
    a = float(gripper.pad_radius)
    model = _PadModel(grid, a, gripper.compliance * a, gripper.conform_faces)
    rays = _MeshRays(tris, out_normals, mesh_arrays)
    out = []
    for k in range(n):
        e1, e2 = T[k, :3, 1], T[k, :3, 2]
        pads, miss = [], None
        for j, side in enumerate(("+", "-")):
            pad = _close_pad(_PadAt(centres[k, j], dirs[k, j], e1, e2, 2.0 * h[k]), model, rays)
            if isinstance(pad, str):
                miss = f"finger {side} {pad}"
                # a pad starting inside is the reason whichever finger it is
                if pad.startswith("starts"):
                    break
                continue
            pads.append(pad)
        if miss is not None:
            out.append(JawContacts(np.full((2, 3), np.nan), np.full((2, 3), np.nan),
                                   np.full(2, -1, int), np.full(2, np.nan), miss))
            continue
        pos, nrm, face, travel, frac, edge, spread = (np.array(v) for v in zip(*pads))
        scale = spread / full_torsion if full_torsion > 0 else np.ones(2)
        out.append(JawContacts(pos, nrm, face.astype(int), travel, None, frac, edge.astype(bool),
                               scale))
    return out


def _mean_spread(offsets: np.ndarray) -> float:
    """Mean distance of the (m, 2) points from their centroid (torsion of a uniform patch)."""
    if len(offsets) == 0:
        return 0.0
    return float(np.mean(np.linalg.norm(offsets - offsets.mean(axis=0), axis=1)))


def _cross(x, y):
    """Cross product along the last axis (numpy.cross without its axis handling)."""
    out = np.empty(np.broadcast_shapes(x.shape, y.shape))
    out[..., 0] = x[..., 1] * y[..., 2] - x[..., 2] * y[..., 1]
    out[..., 1] = x[..., 2] * y[..., 0] - x[..., 0] * y[..., 2]
    out[..., 2] = x[..., 0] * y[..., 1] - x[..., 1] * y[..., 0]
    return out


def _ray_hits(origins, d, tris):
    """Möller–Trumbore: ray parameters t (m, K) of rays origins + t·d against triangles
    (K, 3, 3); inf where a ray misses a triangle or the triangle is edge-on."""
    v0 = tris[:, 0]
    e1, e2 = tris[:, 1] - v0, tris[:, 2] - v0
    p = _cross(d[None], e2)
    det = np.einsum("kj,kj->k", e1, p)
    size = np.sqrt(np.einsum("kj,kj->k", e1, e1) * np.einsum("kj,kj->k", e2, e2))
    ok = np.abs(det) > 1e-12 * size
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tv = origins[:, None, :] - v0[None]
    u = np.einsum("mkj,kj->mk", tv, p) * inv
    q = _cross(tv, e1[None])
    v = np.einsum("mkj,j->mk", q, d) * inv
    t = np.einsum("mkj,kj->mk", q, e2) * inv
    tol = BARYCENTRIC_TOL
    hit = ok[None] & (u >= -tol) & (v >= -tol) & (u + v <= 1 + tol) & (t >= 0)
    return np.where(hit, t, np.inf)


class _PadAt(NamedTuple):
    """One pad at one pose: its centre ``c``, closing direction ``d``, in-plane axes
    ``e1``, ``e2`` and the travel ``span`` (the jaws' opening)."""

    c: np.ndarray
    d: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    span: float


class _PadModel(NamedTuple):
    """What every pad of a gripper shares: the ray ``grid`` over the pad, its radius ``a``,
    the compliance ``delta`` and ``conform`` (``Gripper.conform_faces``)."""

    grid: np.ndarray
    a: float
    delta: float
    conform: bool


class _MeshRays(NamedTuple):
    """The object as the rays see it: triangles, outward normals, and (vertices, f0, f1, f2)."""

    tris: np.ndarray
    out_normals: np.ndarray
    arrays: tuple


def _look_further(pad: _PadAt, model: _PadModel, mesh: _MeshRays, reach):
    if reach is not None:
        return "closes on nothing"
    far = pad.span + float(np.linalg.norm(np.ptp(mesh.tris.reshape(-1, 3), axis=0)))
    return _close_pad(pad, model, mesh, far)


def _close_pad(pad: _PadAt, model: _PadModel, mesh: _MeshRays, reach=None):
    """One pad's contact (position, inward normal, face, travel, fraction, edge, spread)
    or the reason it has none (``starts inside the object`` / ``closes on nothing``).

    The rays are tested against the triangles in the box swept by the pad over ``reach``
    (default the span); a pad that meets nothing there is looked at again over the span
    plus the object's diagonal, to tell a pad inside a large object from one that misses.
    """
    c, d, e1, e2, span = pad
    grid, a, delta, conform = model
    tris, out_normals, mesh_arrays = mesh
    origins = c + grid[:, :1] * e1 + grid[:, 1:] * e2
    length = span if reach is None else reach
    # the triangles whose shadow on the pad plane meets the pad's square, within the travel
    verts, f0, f1, f2 = mesh_arrays
    proj = (verts - c) @ np.column_stack([e1, e2, d])
    p0, p1, p2 = proj[f0], proj[f1], proj[f2]           # (F, 3) per corner of each face
    lo = np.minimum(np.minimum(p0, p1), p2)
    hi = np.maximum(np.maximum(p0, p1), p2)
    r = a * (1 + 1e-9) + 1e-12 * max(span, 1.0)
    cand = np.flatnonzero((lo[:, 0] <= r) & (hi[:, 0] >= -r) & (lo[:, 1] <= r)
                          & (hi[:, 1] >= -r) & (hi[:, 2] >= 0) & (lo[:, 2] <= length))
    if len(cand) == 0:
        return _look_further(pad, model, mesh, reach)
    t = _ray_hits(origins, d, tris[cand])
    front = (out_normals[cand] @ d) < 0             # the ray enters the object there
    t_front = np.where(front[None], t, np.inf)
    t_back = np.where(front[None], np.inf, t)
    first_front, first_back = t_front.min(axis=1), t_back.min(axis=1)
    tie = 1e-12 * max(span, 1.0)
    if np.any(first_back < first_front - tie):
        return "starts inside the object"
    hit = first_front <= span
    if not hit.any():
        return _look_further(pad, model, mesh, reach)
    face_of = cand[np.argmin(t_front, axis=1)]
    travel = np.where(hit, first_front, np.inf)
    j0 = int(np.argmin(travel))
    tau = float(travel[j0])
    nu = -out_normals[face_of]                        # inward normals of each ray's face
    x = origins + np.where(hit, first_front, 0.0)[:, None] * d
    nu0 = nu[j0]
    g = nu0 - (nu0 @ d) * d
    tilt = float(np.linalg.norm(g))
    edge = False
    if tilt > PARALLEL_SIN and len(grid) > 1:
        along = grid @ np.array([g @ e1, g @ e2]) / tilt   # how far each ray sits along the tilt
        spacing = a / max(1.0, np.sqrt(len(grid) / np.pi))
        # the face's plane is nearest at the pad's rim towards the tilt; a first touch short
        # of that rim is where the face ends under the pad: a convex edge or vertex
        edge = bool(along[j0] < along.max() - 0.5 * spacing)
    touched = hit & (travel <= tau + delta)
    if conform and not edge:   # the face's plane under the pad: the pad conforms to it
        ltol = COPLANAR_TOL * max(a, 1e-300)
        touched |= (hit & (nu @ nu0 >= 1.0 - COPLANAR_TOL)
                    & (np.abs((x - x[j0]) @ nu0) <= ltol))
    idx = np.flatnonzero(touched)
    w = grid[idx]
    wc = w.mean(axis=0)
    # the contact: the surface point under the touched patch's centroid
    oc = c + wc[0] * e1 + wc[1] * e2
    tc = _ray_hits(oc[None], d, tris[cand])[0]
    tc = np.where(front, tc, np.inf)
    kc = int(np.argmin(tc))
    if np.isfinite(tc[kc]) and tc[kc] <= tau + delta + COPLANAR_TOL * a + tie:
        pos, face = oc + tc[kc] * d, int(cand[kc])
    else:   # the centroid lies over a gap of the patch: the touched ray nearest to it
        jn = idx[int(np.argmin(np.linalg.norm(w - wc, axis=1)))]
        pos, face = x[jn], int(face_of[jn])
    if edge:
        normal = d.copy()
    else:
        mean = nu[idx].sum(axis=0)
        normal = mean / np.linalg.norm(mean)
        if len(idx) == np.sum(nu[idx] @ nu0 >= 1.0 - COPLANAR_TOL):
            normal = nu0.copy()   # one plane: its normal exactly
    return (pos, normal, face, tau, len(idx) / len(grid), edge, _mean_spread(w))


SAMPLER_OFFSET = 1e-4
"""Antipodal sampler: the exit is the ray's first hit past this fraction of the object
diagonal (:func:`first_exits`)."""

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
        axis = cone_sample(inward, cos_max, rng)
        # the first hit past SAMPLER_OFFSET along the ray: where it leaves the object
        tri, ray, loc = first_exits(mesh, pts, axis, SAMPLER_OFFSET * diag)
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


def first_exits(mesh, origins, directions, min_dist: float):
    """The first hit of each ray farther than ``min_dist`` along it: (face indices, ray
    indices, locations), in the rays' order, rays with no such hit left out.

    For rays cast into the object from points of its surface (where they leave it). trimesh
    keeps hits up to 1e-6 *behind* a ray's origin (an absolute tolerance), so an origin moved
    a fraction of the object's size inside does not hide the origin's own face on a small
    mesh: on a box in metres (diagonal 0.078) 93 % of the planner's rays, started 1e-6 × the
    diagonal inside, came back with that face (width 0) before this. The hits are filtered by
    their distance along the ray instead, which does not depend on the unit."""
    origins = np.asarray(origins, float).reshape(-1, 3)
    directions = np.asarray(directions, float).reshape(-1, 3)
    tri, ray, loc = mesh.ray.intersects_id(origins, directions, multiple_hits=True,
                                           return_locations=True)
    tri, ray = np.asarray(tri, int), np.asarray(ray, int)
    loc = np.asarray(loc, float).reshape(-1, 3)
    if len(ray) == 0:
        return tri, ray, loc
    d = np.einsum("ij,ij->i", loc - origins[ray], directions[ray])
    keep = d > min_dist
    tri, ray, loc, d = tri[keep], ray[keep], loc[keep], d[keep]
    order = np.lexsort((d, ray))
    tri, ray, loc = tri[order], ray[order], loc[order]
    first = np.r_[True, ray[1:] != ray[:-1]] if len(ray) else np.zeros(0, bool)
    return tri[first], ray[first], loc[first]


def cone_sample(axes, cos_max, rng):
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
