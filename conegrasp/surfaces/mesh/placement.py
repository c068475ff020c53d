"""The exact inner maximisation on a mesh region: max of ζ_i(u, r) over its clipped triangles.

With face normals, ζ_i is concave on each triangle ∩ ball and its maximum is found
exactly, in closed form (the compiled face loop :func:`conegrasp.surfaces.facejit.best_flat`)
or by the SOCP of :func:`~conegrasp.surfaces.plane.max_margin_affine`; with smooth normals
the flat optimum is polished locally (:meth:`FacePlacement._polish_smooth`). Faces are
visited best bound first (:class:`~conegrasp.surfaces.mesh.bounds.FaceBounds`).
:class:`FacePlacement` is a part of :class:`~conegrasp.surfaces.mesh.region.MeshRegion`.
"""

from __future__ import annotations

import math

import numpy as np

from ...cones.kernels import compiled, pure
from ...cones.margin import cone_law_partials
from ...cones.models import TYPE_CODES, ContactType
from ...numerics import cross
from .. import facejit
from ..facemax import STATS as FACE_STATS
from ..plane import max_margin_affine
from .boundary import boundary_max, piece_corners

FACE_NUDGE = 1e-9
"""Relative distance (times the region radius) by which exact maximisers on a
face edge are moved into their face, so that the chart picks that face's
normal."""

SMOOTH_POLISH_ITER = 50
"""SLSQP iterations of the per-face polish of ζ_i with interpolated normals."""

SMOOTH_POLISH_FTOL = 1e-10
"""SLSQP ``ftol`` of that polish (an absolute tolerance on ζ_i, far below the decision
bands)."""

POLISH_FEAS_REL = 1e-9
"""A polished smooth-mode maximiser is kept only if it satisfies its face's edge
half-planes and the disc within this relative slack; otherwise the flat optimum is."""


class FacePlacement:
    """The best placement of a :class:`~conegrasp.surfaces.mesh.region.MeshRegion`."""

    def _inner_point(self, j: int):
        """A point strictly inside triangle j ∩ its disc (in-face coordinates, Python floats),
        built on first use: the triangle's nearest point to the disc centre, moved towards the
        centroid as far as the disc keeps it halfway between that point's radius and the rim.
        (Neither the centroid nor the disc centre will do: the first may lie outside the disc,
        the second outside the triangle.)"""
        hit = self._inner.get(j)
        if hit is not None:
            return hit
        (v0x, v0y), (v1x, v1y), (v2x, v2y) = self.tri2d[j].tolist()
        gx, gy = (v0x + v1x + v2x) / 3.0, (v0y + v1y + v2y) / 3.0
        a = float(self.disc_radius[j])
        # nearest point of the triangle to the origin (the disc centre)
        rows = list(zip(self.lin_A[j].tolist(), self.lin_b[j].tolist()))
        if all(bb >= 0.0 for _, bb in rows):          # the disc centre is in the triangle
            cx, cy = 0.0, 0.0
        else:
            best = (math.inf, 0.0, 0.0)
            for (px, py), (qx, qy) in (((v0x, v0y), (v1x, v1y)), ((v1x, v1y), (v2x, v2y)),
                                       ((v2x, v2y), (v0x, v0y))):
                ex, ey = qx - px, qy - py
                L2 = ex * ex + ey * ey
                t = min(max(-(px * ex + py * ey) / L2, 0.0), 1.0) if L2 > 0 else 0.0
                x, y = px + t * ex, py + t * ey
                d = x * x + y * y
                if d < best[0]:
                    best = (d, x, y)
            _, cx, cy = best
        dc = math.hypot(cx, cy)
        target = 0.5 * (dc + a)             # keep the point this far from the disc centre
        # the largest s ≤ 1 with ‖(1 − s) c + s g‖ ≤ target (convex in s: bisection)
        lo, hi = 0.0, 1.0
        if math.hypot(gx, gy) > target:
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                if math.hypot(cx + mid * (gx - cx), cy + mid * (gy - cy)) <= target:
                    lo = mid
                else:
                    hi = mid
            s = lo
        else:
            s = 1.0
        hit = self._inner[j] = (cx + s * (gx - cx), cy + s * (gy - cy))
        return hit

    def _into_face(self, j: int, p2, slack: float):
        """The point nearest p2 on the segment from p2 to :meth:`_inner_point` where every
        edge of triangle j holds with ``slack`` and the disc holds (the maximiser may sit on
        or a hair outside an edge; the chart must then give this face's normal). The set is
        convex and holds the inner point (when the piece is wider than the slack), so the
        first such point on the segment is the largest of each constraint's entry point."""
        ix, iy = self._inner_point(j)
        x, y = pure(facejit.into_face)(float(p2[0]), float(p2[1]), ix, iy,
                                       float(self.disc_radius[j]), self._flat_lists()[3][j],
                                       slack)
        return np.array([x, y])

    def _zeta_face(self, u, ctype, mu, mu_s, j: int, p2):
        """ζ_i and its gradient in the in-face coordinates p2 of local face j (smooth normal).

        The smooth polish's inner loop, so it is written on Python floats: the
        same formulas as :meth:`face_normal` and :func:`margin_grad` (δ = ε + φ × r,
        n = m/‖m‖ with m = M p2 + m0, the gradient F^T ∇_r ζ + (∂n/∂p2)^T ∇_n ζ),
        which a test compares it with.
        """
        data = self._face_floats.get(j)
        if data is None:
            data = self._face_floats[j] = (tuple(self.disc_center[j].tolist()),
                                           tuple(self.frames[j].ravel().tolist()),
                                           tuple(self._mA[j].ravel().tolist()),
                                           tuple(self._mb[j].tolist()))
        (c0, c1, c2), (F00, F01, F10, F11, F20, F21), (M00, M01, M10, M11, M20, M21), \
            (b0, b1, b2) = data
        e0, e1, e2, f0, f1, f2 = u.tolist() if isinstance(u, np.ndarray) else u
        x, y = float(p2[0]), float(p2[1])
        rx, ry, rz = c0 + F00 * x + F01 * y, c1 + F10 * x + F11 * y, c2 + F20 * x + F21 * y
        mx, my, mz = M00 * x + M01 * y + b0, M10 * x + M11 * y + b1, M20 * x + M21 * y + b2
        nm = math.sqrt(mx * mx + my * my + mz * mz)
        nx, ny, nz = mx / nm, my / nm, mz / nm
        dx, dy, dz = e0 + f1 * rz - f2 * ry, e1 + f2 * rx - f0 * rz, e2 + f0 * ry - f1 * rx
        d_n = nx * dx + ny * dy + nz * dz
        tx, ty, tz = dx - d_n * nx, dy - d_n * ny, dz - d_n * nz
        d_t = math.sqrt(tx * tx + ty * ty + tz * tz)
        d_s = nx * f0 + ny * f1 + nz * f2
        z, a, bb = cone_law_partials(TYPE_CODES[ctype], d_n, d_t, d_s, mu, mu_s)
        if d_t > 0:
            tx, ty, tz = tx / d_t, ty / d_t, tz / d_t
        else:
            tx = ty = tz = 0.0
        gx, gy, gz = nx + a * tx, ny + a * ty, nz + a * tz              # ∇_δ ζ
        hx = dx - a * d_n * tx + bb * f0                                 # ∇_n ζ
        hy = dy - a * d_n * ty + bb * f1
        hz = dz - a * d_n * tz + bb * f2
        rgx, rgy, rgz = gy * f2 - gz * f1, gz * f0 - gx * f2, gx * f1 - gy * f0   # ∇_r ζ
        k = nx * hx + ny * hy + nz * hz                                  # (I − n nᵀ) ∇_n ζ / ‖m‖
        wx, wy, wz = (hx - k * nx) / nm, (hy - k * ny) / nm, (hz - k * nz) / nm
        return float(z), np.array([F00 * rgx + F10 * rgy + F20 * rgz + M00 * wx + M10 * wy + M20 * wz,
                                   F01 * rgx + F11 * rgy + F21 * rgz + M01 * wx + M11 * wy + M21 * wz])

    def _polish_smooth(self, u, ctype, mu, mu_s, j: int, p2):
        """Local max of ζ_i with the interpolated normal over triangle j ∩ disc, from p2.

        ``p2`` is the exact maximiser with the face's flat normal (a concave
        problem); with the Phong normal ζ_i is a small perturbation of it on
        one face, so a local solve from there is taken as the face's maximum:
        :func:`~conegrasp.surfaces.mesh.boundary.boundary_max` along the
        boundary if it ends at a KKT point, else SLSQP. Returns the better of
        start and polished point.
        """
        from scipy.optimize import minimize

        u = np.asarray(u, float)
        A, b, a2 = self.lin_A[j], self.lin_b[j], float(self.disc_radius[j]) ** 2
        z0 = self._zeta_face(u, ctype, mu, mu_s, j, p2)[0]
        # the flat maximiser is nearly always on the piece's boundary, and so is the smooth
        # one: follow the boundary, and keep the answer if it is a KKT point
        def f(x):
            return self._zeta_face(u, ctype, mu, mu_s, j, x)
        fast = boundary_max(f, A, b, math.sqrt(a2), p2)
        best_p, best_z = p2, z0              # the best point seen; SLSQP starts from start
        start = p2
        if fast is not None and fast.z > best_z:
            best_p, best_z = fast.p, fast.z
            start = fast.p
        if fast is not None and fast.ok:
            # the smooth ζ_i need not be concave on a coarse face: a corner of the piece
            # (where a start from the flat maximiser rarely looks) may hold a higher maximum
            corners = piece_corners(A, b, math.sqrt(a2))
            zc = [f(c)[0] for c in corners]
            if not zc or max(zc) <= best_z:
                return best_p
            c = corners[int(np.argmax(zc))]
            other = boundary_max(f, A, b, math.sqrt(a2), c)
            if other is not None and other.ok:
                return other.p if other.z > best_z else best_p
            start = c

        def fun(x):
            z, g = self._zeta_face(u, ctype, mu, mu_s, j, x)
            return -z, -g

        cons = [{"type": "ineq", "fun": lambda x: b - A @ x, "jac": lambda x: -A},
                {"type": "ineq", "fun": lambda x: np.array([a2 - x @ x]),
                 "jac": lambda x: -2.0 * x[None, :]}]
        try:
            res = minimize(fun, np.asarray(start, float), jac=True, method="SLSQP",
                           constraints=cons,
                           options={"maxiter": SMOOTH_POLISH_ITER, "ftol": SMOOTH_POLISH_FTOL})
        except (ValueError, np.linalg.LinAlgError):
            return best_p
        x = res.x
        scale = math.sqrt(a2) + 1.0
        if (not np.all(np.isfinite(x)) or np.any(A @ x - b > POLISH_FEAS_REL * scale)
                or x @ x > a2 * (1 + POLISH_FEAS_REL) + 1e-18):
            return best_p
        return x if -res.fun > best_z else best_p

    def _flat_arrays(self):
        """Per local face, the data of the face loop (:func:`conegrasp.surfaces.facejit.best_flat`),
        as arrays (built on first use): the vectors whose products with the twist
        u = [ε; φ] give the margin's coefficients at the disc centre c, the face's (n, o, t),
        the disc radius, the edge half-planes (a0, a1, b), the centroid (in-face), the
        corners relative to it, the inner point, the disc centre and the in-face frame; and
        the region's centre with its normal.

        With (o, t, n) right-handed (n = o × t, as tangent_frame makes them): d_n =
        u·[n; c×n], o·δ = u·[o; c×o], t·δ = u·[t; c×t], d_s = φ·n, and in the in-face
        coordinates ∂d_n/∂p = (−φ·t, φ·o), ∂(o·δ, t·δ)/∂p = φ·n [[0, −1], [1, 0]]."""
        if self._flat_np is None:
            _, rel, _ = self._bound_geometry()
            c, n = self.disc_center, self.normals
            o, t = self.frames[:, :, 0], self.frames[:, :, 1]
            rows = np.stack([np.concatenate([v, cross(c, v)], axis=1) for v in (n, o, t)], axis=1)
            F = len(self.faces)
            inner = np.array([self._inner_point(j) if self.disc_radius[j] > 0 else (0.0, 0.0)
                              for j in range(F)], float).reshape(F, 2)
            arrays = (rows, np.stack([n, o, t], axis=1), self.disc_radius,
                      np.concatenate([self._A, self._b[:, :, None]], axis=2),
                      self._tri2d.mean(axis=1), rel, inner, self.disc_center, self.frames,
                      np.concatenate([self.center, self.center_normal]))
            self._flat_np = tuple(np.ascontiguousarray(a, dtype=float) for a in arrays)
        return self._flat_np

    def _flat_lists(self):
        """:meth:`_flat_arrays` as nested lists of floats, for the face loop's Python form."""
        if self._flat is None:
            self._flat = tuple(a.tolist() for a in self._flat_arrays())
        return self._flat

    def _best_flat(self, u, ctype: ContactType, mu: float, mu_s: float, best, nudge):
        """:meth:`best_placement` with face normals and a point or elliptic soft contact:
        the face loop :func:`conegrasp.surfaces.facejit.best_flat` (compiled, or on Python
        floats: regions are a handful of faces, where numpy's per-call cost on (k, 3) arrays
        would dominate).

        Per face: the coefficients of ζ_i(p) = a + g·p − √(‖Wp + c‖² + σ²) in its in-face
        coordinates (:meth:`_flat_arrays`; W = μ φ·n times a quarter turn), the same two
        supergradient bounds as :meth:`_face_bound_parts` (at the disc centre over the disc,
        at the centroid over the triangle; the smaller) to order and prune the faces, and
        the face maximum in closed form (:func:`~conegrasp.surfaces.facemax.face_max`,
        certified by its KKT check). Where a face's closed form declines, the whole
        placement is retried by the numpy/SOCP reference :meth:`_best_by_bounds`. ``best``
        is the (p, ζ) to beat; None for the region's centre."""
        code = TYPE_CODES[ctype]
        if compiled():
            status, j, z, rx, ry, rz, closed, zc = facejit.best_flat(
                code, u, float(mu), float(mu_s), math.nan if best is None else float(best[1]),
                float(nudge), self._flat_arrays())
        else:
            status, j, z, rx, ry, rz, closed, zc = pure(facejit.best_flat)(
                code, u.tolist(), float(mu), float(mu_s),
                math.nan if best is None else float(best[1]), float(nudge), self._flat_lists())
        FACE_STATS["closed_form"] += closed
        if best is None:
            best = (np.zeros(3), zc)
        if status != 0:
            return self._best_by_bounds(u, ctype, mu, mu_s, best, nudge)
        if j < 0:
            return best
        r = np.array([rx, ry, rz])
        p = r - self.center
        # pinned: evaluate(p) answers r with this face's normal, the point and normal the
        # margin is taken at here
        self._pin(p, r, j)
        return p, z

    def best_placement(self, u, ctype: ContactType, mu: float, mu_s: float, p_start=None):
        """max over r ∈ R of ζ_i(u, r): exact maximum per clipped triangle, best face.

        With face normals and an FPC, PCwF or SFCe contact, :meth:`_best_flat` (the face
        loop kernel, closed form per face); otherwise :meth:`_best_by_bounds`. Both visit the
        faces best bound first and stop once no bound beats the best value found.

        Returns
        -------
        p : (3,) float
            Chart parameters (r − r0) of the maximiser.
        zeta : float
        """
        if self.rho == 0:
            return np.zeros(3), self.margin(u, ctype, mu, mu_s, np.zeros(3))
        nudge = FACE_NUDGE * self.rho
        if not self.smooth and ctype is not ContactType.SFCL:
            # (the centre's margin, the first best, is computed there with the faces')
            return self._best_flat(np.asarray(u, float), ctype, mu, mu_s, None, nudge)
        best = (np.zeros(3), self.margin(u, ctype, mu, mu_s, np.zeros(3)))
        return self._best_by_bounds(u, ctype, mu, mu_s, best, nudge)

    def _best_by_bounds(self, u, ctype: ContactType, mu: float, mu_s: float, best, nudge):
        """:meth:`best_placement` in numpy (every mode and contact type): the bounds of
        :meth:`_face_bound_parts` (and :meth:`_split_bounds` with smooth normals), the
        SOCP (or closed form) per face, the smooth polish."""
        # ζ_i is concave on each face's plane, so its tangent plane at the disc centre
        # bounds it above: max over the disc ≤ ζ(c_f) + ‖∇ζ(c_f)‖ a_f. Faces are visited
        # best bound first and skipped once the bound cannot beat the best value found.
        u = np.asarray(u, float)
        bound, slack = self._face_bound_parts(u, ctype, mu, mu_s, self.smooth)
        if self.smooth:
            # the smooth ζ_i differs from the flat one by at most the normal-change term
            # (slack); the finer split bounds order and prune the faces
            bound = np.minimum(bound + slack, self._split_bounds(u, ctype, mu, mu_s))
        for j in np.argsort(-bound):
            if self.disc_radius[j] <= 0:
                continue
            if bound[j] <= best[1]:
                break
            # (the face's frame columns are tangent_frame of its normal: passed, not rebuilt)
            p2, z_flat = max_margin_affine(u, ctype, mu, mu_s, self.face_piece(j))
            if self.smooth:
                # polish only if the flat maximum plus the normal-change term can still win
                if z_flat + slack[j] <= best[1]:
                    continue
                p2 = self._polish_smooth(u, ctype, mu, mu_s, j, p2)
            p2 = self._into_face(j, p2, nudge)
            r = self.disc_center[j] + self.frames[j] @ p2
            self._pin(r - self.center, r, j)
            z = self.margin(u, ctype, mu, mu_s, r - self.center)
            if z > best[1]:
                best = (r - self.center, z)
        return best
