"""Triangles and polylines of surfaces and regions, for views (:mod:`conegrasp.report.view`).

Each surface and region draws itself (:meth:`Surface.triangulation
<conegrasp.surfaces.base.Surface.triangulation>`, :meth:`Region.triangulation
<conegrasp.surfaces.base.Region.triangulation>`, :meth:`Region.outline
<conegrasp.surfaces.base.Region.outline>`) with these helpers, so that a view never asks
what kind of surface it shows.
"""

from __future__ import annotations

import numpy as np


def grid_triangles(points: np.ndarray) -> np.ndarray:
    """(a, b, 3) grid of points → (2(a−1)(b−1), 3, 3) triangles."""
    A = points[:-1, :-1]; B = points[1:, :-1]; C = points[1:, 1:]; D = points[:-1, 1:]
    t1 = np.stack([A, B, C], axis=2).reshape(-1, 3, 3)
    t2 = np.stack([A, C, D], axis=2).reshape(-1, 3, 3)
    return np.concatenate([t1, t2])


def fan(poly: np.ndarray) -> np.ndarray:
    """Triangles of a convex polygon (k, 3): (k − 2, 3, 3)."""
    return np.stack([np.repeat(poly[:1], len(poly) - 2, axis=0), poly[1:-1], poly[2:]], axis=1)


def ring(center, e1, e2, radius, k=64) -> np.ndarray:
    """(k + 1, 3) float: the circle of ``radius`` about ``center`` in the plane of the unit
    vectors e1, e2, closed (its last point is its first)."""
    t = np.linspace(0.0, 2 * np.pi, k + 1)
    return center + radius * (np.outer(np.cos(t), e1) + np.outer(np.sin(t), e2))


def clip_convex(poly: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Sutherland–Hodgman: the part of a 2D polygon (k, 2) inside a CCW convex polygon (e, 2)."""
    out = poly
    for a, b in zip(edges, np.roll(edges, -1, axis=0)):
        if len(out) == 0:
            break
        ab = b - a
        side = ab[0] * (out[:, 1] - a[1]) - ab[1] * (out[:, 0] - a[0])  # > 0: inside (left)
        new = []
        for i in range(len(out)):
            j = (i + 1) % len(out)
            if side[i] >= 0:
                new.append(out[i])
            if (side[i] >= 0) != (side[j] >= 0):
                t = side[i] / (side[i] - side[j])
                new.append(out[i] + t * (out[j] - out[i]))
        out = np.array(new).reshape(-1, 2)
    return out


def parameter_grid(surface, limits, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Points and parameters of a k × k grid of a parametric patch over the parameter box
    ``limits`` ((lo1, hi1), (lo2, hi2)): ((k, k, 3) points, (k², 2) parameters)."""
    a = np.linspace(*limits[0], k)
    b = np.linspace(*limits[1], k)
    A, B = np.meshgrid(a, b, indexing="ij")
    PP = np.stack([A.ravel(), B.ravel()], axis=1)
    return surface.points(PP).reshape(len(a), len(b), 3), PP
