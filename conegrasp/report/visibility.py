"""What the camera sees: which contacts of a view lie in front of the object.

A contact is hidden when its outward side faces away from the camera or another part of
the object lies between it and the camera (:func:`visible_points`); matplotlib's 3D
camera is read back from its projection (:func:`camera_of`).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from .view_model import DEFAULT_VIEW, VISIBILITY_OFFSET, GraspView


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
