"""Points spread over a mesh region (eq. (11)): uniform by area, plus its rim.

:class:`RegionSampling` is a part of :class:`~conegrasp.surfaces.mesh.region.MeshRegion`
(the searches' starts and the sampled placements of Algorithm 1).
"""

from __future__ import annotations

import math

import numpy as np

IN_FACE_SLACK = 1e-12
"""Absolute slack (length units) of the edge half-planes A p ≤ b of a triangle in
its in-face coordinates: a point within it of an edge line counts as inside."""


class RegionSampling:
    """Sampling of a :class:`~conegrasp.surfaces.mesh.region.MeshRegion` (its clipped
    triangles: ``disc_center``, ``disc_radius``, ``frames``, ``lin_A``, ``lin_b``)."""

    def _in_triangle(self, j, pts2d):
        return np.all(pts2d @ self.lin_A[j].T <= self.lin_b[j][None, :] + IN_FACE_SLACK, axis=1)

    def sample_points(self, k: int, rng, boundary_fraction: float = 0.5,
                      return_normals: bool = False):
        """(k, 3) points of the region: uniform by area, plus its rim.

        With ``return_normals`` also the (k, 3) inward normals of their faces.

        ``round(k * boundary_fraction)`` points lie on the rim ‖r − r0‖ = ρ
        (uniform by arc length), the rest are uniform by area. Each face's
        disc (plane ∩ ball) is sampled at the same density and points outside
        the triangle are rejected, so the union is uniform.
        """
        rng = np.random.default_rng(rng)
        if k <= 0 or self.rho == 0:
            pts = np.repeat(self.center[None, :], max(k, 0), axis=0)
            nrm = np.repeat(self.center_normal[None, :], max(k, 0), axis=0)
            return (pts, nrm) if return_normals else pts
        k_b = int(round(k * boundary_fraction))
        k_a = k - k_b
        out, out_n = [], []
        for kk, rim in ((k_a, False), (k_b, True)):
            if kk == 0:
                continue
            meas = (2 * math.pi * self.disc_radius) if rim else (math.pi * self.disc_radius ** 2)
            total = float(np.sum(meas))
            if total <= 0:
                out.append(np.repeat(self.center[None, :], kk, axis=0))
                out_n.append(np.repeat(self.center_normal[None, :], kk, axis=0))
                continue
            got, got_n = [], []
            lam = 2.0 * kk / total
            for _ in range(20):
                for j in range(len(self.faces)):
                    cnt = rng.poisson(lam * meas[j])
                    if cnt == 0:
                        continue
                    ang = 2 * math.pi * rng.random(cnt)
                    rad = self.disc_radius[j] * (np.ones(cnt) if rim else np.sqrt(rng.random(cnt)))
                    p2 = np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)
                    ok = self._in_triangle(j, p2)
                    if np.any(ok):
                        pts_j = self.disc_center[j] + p2[ok] @ self.frames[j].T
                        got.append(pts_j)
                        got_n.append(self._normals_on_face(j, pts_j))
                if got and sum(len(g) for g in got) >= kk:
                    break
                lam *= 2.0
            if got:
                pts, nrm = np.vstack(got), np.vstack(got_n)
            else:
                pts = np.repeat(self.center[None, :], kk, axis=0)
                nrm = np.repeat(self.center_normal[None, :], kk, axis=0)
            idx = rng.permutation(len(pts))[:kk]
            pts, nrm = pts[idx], nrm[idx]
            if len(pts) < kk:
                pts = np.vstack([pts, np.repeat(self.center[None, :], kk - len(pts), axis=0)])
                nrm = np.vstack([nrm, np.repeat(self.center_normal[None, :], kk - len(nrm), axis=0)])
            out.append(pts); out_n.append(nrm)
        pts, nrm = np.vstack(out), np.vstack(out_n)
        return (pts, nrm) if return_normals else pts

    def sample(self, k, rng):
        """(k, 3) chart parameters of points spread over the region, rim included."""
        return self.sample_points(k, rng) - self.center[None, :]

    def sample_placements(self, k, rng):
        """Chart parameters, points and normals of k points (:meth:`sample_points`,
        whose normals come with the samples)."""
        pts, nrm = self.sample_points(k, rng, return_normals=True)
        return pts - self.center[None, :], pts, nrm
