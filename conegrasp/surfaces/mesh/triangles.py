"""Point–triangle geometry of a mesh: exact closest points and edge distances."""

from __future__ import annotations

import numpy as np
import trimesh

BOUND_SLACK_REL = 1e-12
"""Relative slack on the best distance found when deciding which further
triangles :func:`closest_on_triangles` must measure exactly (their lower
bound may equal the best distance up to round-off)."""


def closest_on_triangles(q, tris, centroids, radii, first: int = 8):
    """Exact closest point of a set of triangles to q, touching few of them.

    A triangle's points lie within ``radii[j]`` of ``centroids[j]``, so
    ``‖q − c_j‖ − r_j`` is a lower bound of its distance: the ``first``
    triangles with the smallest bounds are measured exactly, then every
    triangle whose bound does not exceed the best distance so far (usually
    none). Ties go to the lowest index.

    Parameters
    ----------
    q : (3,) float
    tris : (k, 3, 3) float
    centroids : (k, 3) float
    radii : (k,) float

    Returns
    -------
    j : int
        Index of the closest triangle.
    point : (3,) float
    distance : float
    """
    lb = np.linalg.norm(centroids - q[None, :], axis=1) - radii
    k = len(lb)
    m = min(first, k)
    cand = np.argpartition(lb, m - 1)[:m] if m < k else np.arange(k)
    cp = trimesh.triangles.closest_point(tris[cand], np.repeat(q[None, :], len(cand), axis=0))
    d = np.linalg.norm(cp - q[None, :], axis=1)
    best = float(d.min())
    need = lb <= best * (1 + BOUND_SLACK_REL) + 1e-300
    need[cand] = False
    more = np.flatnonzero(need)
    if more.size:
        cp2 = trimesh.triangles.closest_point(tris[more], np.repeat(q[None, :], len(more), axis=0))
        cand = np.concatenate([cand, more])
        cp = np.vstack([cp, cp2])
        d = np.concatenate([d, np.linalg.norm(cp2 - q[None, :], axis=1)])
    dmin = d.min()
    ties = np.flatnonzero(d <= dmin)
    i = ties[np.argmin(cand[ties])]
    return int(cand[i]), cp[i], float(d[i])


def point_segment_distance(c, A, B):
    """(k,) distances from point c (3,) to segments A[j]–B[j] (k, 3)."""
    AB = B - A
    L2 = np.einsum("ij,ij->i", AB, AB)
    s = np.clip(np.einsum("ij,ij->i", c[None, :] - A, AB) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    return np.linalg.norm(c[None, :] - (A + s[:, None] * AB), axis=1)
