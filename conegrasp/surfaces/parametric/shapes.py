"""Analytic patches: :class:`Cylinder`, :class:`Torus` and :class:`Sphere`.

Each has closed-form points, normals, both Jacobians, closest points, ρ^U and
an enclosing parameter box, and keeps its shape parameters as plain
attributes (``center``, ``axis``, ``x_dir``, ``y_dir``,
``radius``/``major_radius``/``minor_radius``, parameter ranges, ``side``,
``side_sign``, ``orientation``) so that other modules can model them
algebraically. ``side_sign`` is +1 for ``side = "outside"`` (the object fills
the shape: the inward normal is minus the radial direction) and −1 for
``inside``.
"""

from __future__ import annotations

import math

import numpy as np

from ...cones.models import as_scalar, as_vector, unit_normal
from ...errors import InputError
from .surface import (TWO_PI, ParametricSurface, check_range, min_distance_to_curve,
                      shape_keywords)

PARALLEL_TOL = 1e-9
"""An ``x_dir`` whose part normal to the axis (a ``y_dir`` whose part normal to
the axis and x_dir) is shorter than this (times its length scale 1) is
rejected as parallel."""


def _frame_axes(axis, x_dir, y_dir, where):
    """Unit axis a and orthonormal x, y directions perpendicular to it."""
    a = unit_normal(axis, f"{where}.axis")
    if x_dir is None:
        tmp = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x = tmp - (tmp @ a) * a
    else:
        x = as_vector(x_dir, 3, f"{where}.x_dir")
        x = x - (x @ a) * a
    nx = float(np.linalg.norm(x))
    if nx < PARALLEL_TOL:
        raise InputError(f"{where}.x_dir", "must not be parallel to the axis")
    x = x / nx
    if y_dir is None:
        y = np.cross(a, x)
    else:
        y = as_vector(y_dir, 3, f"{where}.y_dir")
        y = y - (y @ a) * a - (y @ x) * x
        ny = float(np.linalg.norm(y))
        if ny < PARALLEL_TOL:
            raise InputError(f"{where}.y_dir", "must not lie in the span of axis and x_dir")
        y = y / ny
    return a, x, y



def _side(value, where):
    if value is None:
        return "outside"
    s = str(value).lower()
    if s not in ("outside", "inside"):
        raise InputError(where, f"must be 'outside' or 'inside', got {value!r}")
    return s



def wrap_near(angle: float, ref: float) -> float:
    """``angle`` shifted by a multiple of 2π into [ref − π, ref + π)."""
    return ref + (angle - ref + math.pi) % (2 * math.pi) - math.pi


class Cylinder(ParametricSurface):
    """Circular cylinder r(φ, s) = c + R (cos φ x + sin φ y) + s a (paper's S1, S3).

    Parameters
    ----------
    center : (3,) float
        A point on the axis (s = 0).
    axis : (3,) float
        Axis direction a (normalised).
    radius : float
        R > 0.
    side : {"outside", "inside"}
        ``outside``: the object fills the cylinder (normal towards the axis).
    where : str
        Prefix of the fields named in error messages.
    **shape
        Optional keywords of the shape (each None by default):

        x_dir, y_dir : (3,) float
            Directions of φ = 0 and φ = π/2 (orthonormalised against a).
        angle_range : (lo, hi)
            Range of φ (radians); default: the full circle (periodic).
        length_range : (lo, hi)
            Range of s; default unbounded.
    """

    kind = "cylinder"

    def __init__(self, center, axis, radius, *, side="outside", where: str = "surface",
                 **shape):
        shape = shape_keywords("Cylinder", shape, ("x_dir", "y_dir", "angle_range",
                                                   "length_range"))
        angle_range, length_range = shape["angle_range"], shape["length_range"]
        self.center = as_vector(center, 3, f"{where}.center")
        self.axis, self.x_dir, self.y_dir = _frame_axes(axis, shape["x_dir"], shape["y_dir"],
                                                        where)
        self.radius = as_scalar(radius, f"{where}.radius", minimum=0.0)
        if self.radius <= 0:
            raise InputError(f"{where}.radius", "must be positive")
        self.angle_range = check_range(angle_range, f"{where}.angle_range", None)
        self.length_range = check_range(length_range, f"{where}.length_range",
                                        (-math.inf, math.inf))
        self.side = _side(side, f"{where}.side")
        # n = −side_sign · radial
        self.side_sign = 1.0 if self.side == "outside" else -1.0
        hand = float(np.cross(self.x_dir, self.y_dir) @ self.axis)
        self.orientation = int(-hand * self.side_sign)  # σ with n = σ (r_φ × r_s)/‖·‖
        self.periodic = (self.angle_range is None, False)
        self.domain = ((0.0, TWO_PI) if self.angle_range is None else self.angle_range,
                       self.length_range)
        self.name = "cylinder"
        self._singular_extra = np.zeros((0, 3))

    def points(self, P):
        P = np.atleast_2d(np.asarray(P, float))
        phi, s = P[:, 0:1], P[:, 1:2]
        return self.center + self.radius * (np.cos(phi) * self.x_dir + np.sin(phi) * self.y_dir) \
            + s * self.axis

    def normals(self, P):
        P = np.atleast_2d(np.asarray(P, float))
        phi = P[:, 0:1]
        return -self.side_sign * (np.cos(phi) * self.x_dir + np.sin(phi) * self.y_dir)

    def frame(self, p):
        phi, s = float(p[0]), float(p[1])
        c, si = math.cos(phi), math.sin(phi)
        radial = c * self.x_dir + si * self.y_dir
        tang = -si * self.x_dir + c * self.y_dir
        r = self.center + self.radius * radial + s * self.axis
        n = -self.side_sign * radial
        dr = np.empty((3, 2)); dr[:, 0] = self.radius * tang; dr[:, 1] = self.axis
        dn = np.zeros((3, 2)); dn[:, 0] = -self.side_sign * tang
        return r, n, dr, dn

    def params_of(self, point):
        w = np.asarray(point, float) - self.center
        s = float(np.clip(w @ self.axis, *self.length_range))
        phi = math.atan2(float(w @ self.y_dir), float(w @ self.x_dir))
        if self.angle_range is None:
            phi %= TWO_PI
        else:
            lo, hi = self.angle_range
            phi = lo + (phi - lo) % TWO_PI
            if phi > hi:  # outside the arc: nearest end
                phi = hi if (phi - hi) < (lo + TWO_PI - phi) else lo
        return np.array([phi, s])

    def rho_upper(self, center):
        phi, s = self.params_of(center)
        best = min(abs(s - self.length_range[0]), abs(self.length_range[1] - s))
        if self.angle_range is not None:
            for b in self.angle_range:  # the edge line nearest point is at the same s
                best = min(best, 2 * self.radius * abs(math.sin((phi - b) / 2)))
        return float(best)

    def param_box(self, p0, rho):
        # ‖Δr‖² = (2R sin(Δφ/2))² + Δs²: both terms are bounded by ρ² inside the ball
        ds = rho
        if rho < 2 * self.radius:
            dphi = 2 * math.asin(rho / (2 * self.radius))
        else:
            dphi = math.pi
        box = [(p0[0] - dphi, p0[0] + dphi), (p0[1] - ds, p0[1] + ds)]
        if self.angle_range is not None:
            box[0] = (max(box[0][0], self.angle_range[0]), min(box[0][1], self.angle_range[1]))
        box[1] = (max(box[1][0], self.length_range[0]), min(box[1][1], self.length_range[1]))
        return box

    def polynomial_point(self, region, algebra, index: int):
        """Point and normal of a region as polynomials (:meth:`Region.polynomial_point
        <conegrasp.surfaces.base.Region.polynomial_point>`): r = c + R (C x + S y) + s a,
        n = −σ (C x + S y) with C² + S² = 1, the angle within the region's parameter box."""
        (a0, a1), (b0, b1) = region.bounds()
        p0 = region.p0
        sg = self.side_sign
        x, y, ax, ctr = self.x_dir, self.y_dir, self.axis, self.center
        C, S = algebra.circle(f"cyl{index}", a0, a1)
        sv_ = algebra.variable(f"cyl{index}_len", b0, b1)
        R = self.radius
        r = [float(ctr[k]) + R * float(x[k]) * C + R * float(y[k]) * S + float(ax[k]) * sv_
             for k in range(3)]
        n = [-sg * float(x[k]) * C - sg * float(y[k]) * S for k in range(3)]

        def to_params(v):
            return np.array([wrap_near(math.atan2(v[1], v[0]), p0[0]), v[2]])
        return [C, S, sv_], r, n, to_params

    def to_spec(self) -> dict:
        d = {"type": "cylinder", "center": self.center.tolist(), "axis": self.axis.tolist(),
             "radius": self.radius, "x_dir": self.x_dir.tolist(), "y_dir": self.y_dir.tolist(),
             "side": self.side}
        if self.angle_range is not None:
            d["angle_range"] = list(self.angle_range)
        if all(map(math.isfinite, self.length_range)):
            d["length_range"] = list(self.length_range)
        return d


class Torus(ParametricSurface):
    """Torus r(φ, ϕ) = c + (R + a cos φ) d(ϕ) + a sin φ axis, d(ϕ) = cos ϕ x + sin ϕ y.

    φ is the tube angle, ϕ the sweep angle about ``axis`` (the paper's S2
    with R = 40, a = 10, axis = x, x_dir = y, y_dir = z).

    Parameters
    ----------
    center : (3,) float
    axis : (3,) float
        Symmetry axis.
    major_radius : float
        R, distance from the axis to the tube's centre line.
    minor_radius : float
        a, tube radius.
    side : {"outside", "inside"}
        ``outside``: the object fills the tube (normal towards its centre line).
    where : str
        Prefix of the fields named in error messages.
    **shape
        Optional keywords of the shape (each None by default):

        x_dir, y_dir : (3,) float
            Directions of ϕ = 0 and ϕ = π/2.
        tube_range, sweep_range : (lo, hi)
            Ranges of φ and ϕ (radians); default full (periodic).
    """

    kind = "torus"

    def __init__(self, center, axis, major_radius, minor_radius, *, side="outside",
                 where: str = "surface", **shape):
        shape = shape_keywords("Torus", shape, ("x_dir", "y_dir", "tube_range", "sweep_range"))
        tube_range, sweep_range = shape["tube_range"], shape["sweep_range"]
        self.center = as_vector(center, 3, f"{where}.center")
        self.axis, self.x_dir, self.y_dir = _frame_axes(axis, shape["x_dir"], shape["y_dir"],
                                                        where)
        self.major_radius = as_scalar(major_radius, f"{where}.major_radius", minimum=0.0)
        self.minor_radius = as_scalar(minor_radius, f"{where}.minor_radius", minimum=0.0)
        if self.minor_radius <= 0:
            raise InputError(f"{where}.minor_radius", "must be positive")
        self.tube_range = check_range(tube_range, f"{where}.tube_range", None)
        self.sweep_range = check_range(sweep_range, f"{where}.sweep_range", None)
        self.side = _side(side, f"{where}.side")
        self.side_sign = 1.0 if self.side == "outside" else -1.0
        hand = float(np.cross(self.x_dir, self.y_dir) @ self.axis)
        self.orientation = int(hand * self.side_sign)  # valid where R + a cos φ > 0
        self.periodic = (self.tube_range is None, self.sweep_range is None)
        self.domain = (self.tube_range or (0.0, TWO_PI), self.sweep_range or (0.0, TWO_PI))
        self.name = "torus"
        self._singular_extra = np.zeros((0, 3))

    def points(self, P):
        P = np.atleast_2d(np.asarray(P, float))
        phi, vphi = P[:, 0:1], P[:, 1:2]
        d = np.cos(vphi) * self.x_dir + np.sin(vphi) * self.y_dir
        return self.center + (self.major_radius + self.minor_radius * np.cos(phi)) * d \
            + self.minor_radius * np.sin(phi) * self.axis

    def frame(self, p):
        phi, vphi = float(p[0]), float(p[1])
        R, a = self.major_radius, self.minor_radius
        cp, sp = math.cos(phi), math.sin(phi)
        d = math.cos(vphi) * self.x_dir + math.sin(vphi) * self.y_dir
        dd = -math.sin(vphi) * self.x_dir + math.cos(vphi) * self.y_dir
        rad = cp * d + sp * self.axis          # outward normal of the tube
        r = self.center + R * d + a * rad
        n = -self.side_sign * rad
        tube_t = -sp * d + cp * self.axis
        dr = np.empty((3, 2)); dr[:, 0] = a * tube_t; dr[:, 1] = (R + a * cp) * dd
        dn = np.empty((3, 2))
        dn[:, 0] = -self.side_sign * tube_t
        dn[:, 1] = -self.side_sign * cp * dd
        return r, n, dr, dn

    def normals(self, P):
        P = np.atleast_2d(np.asarray(P, float))
        phi, vphi = P[:, 0:1], P[:, 1:2]
        d = np.cos(vphi) * self.x_dir + np.sin(vphi) * self.y_dir
        return -self.side_sign * (np.cos(phi) * d + np.sin(phi) * self.axis)

    def params_of(self, point):
        w = np.asarray(point, float) - self.center
        z = float(w @ self.axis)
        qx, qy = float(w @ self.x_dir), float(w @ self.y_dir)
        vphi = math.atan2(qy, qx)
        rho_pl = math.hypot(qx, qy)
        phi = math.atan2(z, rho_pl - self.major_radius)
        p = np.array([phi, vphi])
        for k, rng_ in enumerate((self.tube_range, self.sweep_range)):
            if rng_ is None:
                p[k] %= TWO_PI
            else:
                lo, hi = rng_
                v = lo + (p[k] - lo) % TWO_PI
                if v > hi:
                    v = hi if (v - hi) < (lo + TWO_PI - v) else lo
                p[k] = v
        return p

    def _tube_circle(self, vphi):
        return lambda t: self.points(np.stack([t, np.full(np.size(t), vphi)], axis=1))

    def _sweep_circle(self, phi):
        return lambda t: self.points(np.stack([np.full(np.size(t), phi), t], axis=1))

    def rho_upper(self, center):
        center = np.asarray(center, float)
        lo_t, hi_t = self.domain[0]
        lo_s, hi_s = self.domain[1]
        best = math.inf
        if self.sweep_range is not None:
            for b in self.sweep_range:
                best = min(best, min_distance_to_curve(self._tube_circle(b), lo_t, hi_t, center))
        if self.tube_range is not None:
            for b in self.tube_range:
                best = min(best, min_distance_to_curve(self._sweep_circle(b), lo_s, hi_s, center))
        R, a = self.major_radius, self.minor_radius
        if R <= a:  # self-intersecting (horn/spindle) torus: points on the axis are singular
            phi_s = math.acos(-R / a)
            for ph in (phi_s, -phi_s):
                pt = self.center + a * math.sin(ph) * self.axis
                best = min(best, float(np.linalg.norm(pt - center)))
        return float(best)

    def param_box(self, p0, rho):
        R, a = self.major_radius, self.minor_radius
        # ‖Δr‖ ≥ 2a sin(|Δφ|/2) and ‖Δr‖ ≥ 2 (R − a) sin(|Δϕ|/2)
        dphi = 2 * math.asin(rho / (2 * a)) if rho < 2 * a else math.pi
        inner = R - a
        dv = 2 * math.asin(rho / (2 * inner)) if inner > 0 and rho < 2 * inner else math.pi
        box = [(p0[0] - dphi, p0[0] + dphi), (p0[1] - dv, p0[1] + dv)]
        for k, rng_ in enumerate((self.tube_range, self.sweep_range)):
            if rng_ is not None:
                box[k] = (max(box[k][0], rng_[0]), min(box[k][1], rng_[1]))
        return box

    def polynomial_point(self, region, algebra, index: int):
        """Point and normal of a region as polynomials (:meth:`Region.polynomial_point
        <conegrasp.surfaces.base.Region.polynomial_point>`): r = c + R (cv x + sv y) +
        a (w1 x + w2 y) + a sp·axis, n = −σ (w1 x + w2 y + sp·axis), with w1 = cp·cv,
        w2 = cp·sv and the unit circles (cp, sp), (cv, sv) of the tube and sweep angles,
        within the region's parameter box."""
        (a0, a1), (b0, b1) = region.bounds()
        p0 = region.p0
        sg = self.side_sign
        x, y, ax, ctr = self.x_dir, self.y_dir, self.axis, self.center
        R, a = self.major_radius, self.minor_radius
        cp, sp = algebra.circle(f"tor{index}_tube", a0, a1)
        cv, sv = algebra.circle(f"tor{index}_sweep", b0, b1)
        w1 = algebra.variable(f"tor{index}_w1", -1.0, 1.0)
        w2 = algebra.variable(f"tor{index}_w2", -1.0, 1.0)
        algebra.define(f"tor{index}_w1def", w1, cp * cv)
        algebra.define(f"tor{index}_w2def", w2, cp * sv)
        r = [float(ctr[k]) + R * float(x[k]) * cv + R * float(y[k]) * sv + a * float(x[k]) * w1
             + a * float(y[k]) * w2 + a * float(ax[k]) * sp for k in range(3)]
        n = [-sg * (float(x[k]) * w1 + float(y[k]) * w2 + float(ax[k]) * sp) for k in range(3)]

        def to_params(v):
            return np.array([wrap_near(math.atan2(v[1], v[0]), p0[0]),
                             wrap_near(math.atan2(v[3], v[2]), p0[1])])
        return [cp, sp, cv, sv, w1, w2], r, n, to_params

    def to_spec(self) -> dict:
        d = {"type": "torus", "center": self.center.tolist(), "axis": self.axis.tolist(),
             "major_radius": self.major_radius, "minor_radius": self.minor_radius,
             "x_dir": self.x_dir.tolist(), "y_dir": self.y_dir.tolist(), "side": self.side}
        if self.tube_range is not None:
            d["tube_range"] = list(self.tube_range)
        if self.sweep_range is not None:
            d["sweep_range"] = list(self.sweep_range)
        return d


class Sphere(ParametricSurface):
    """Sphere r(θ, φ) = c + R (sin θ cos φ x + sin θ sin φ y + cos θ a); poles singular.

    Parameters
    ----------
    center : (3,) float
    radius : float
    axis : (3,) float, optional
        Polar axis a (default z).
    x_dir : (3,) float, optional
    polar_range : (lo, hi), optional
        Range of θ within [0, π] (default [0, π]).
    azimuth_range : (lo, hi), optional
        Range of φ (default full, periodic).
    side : {"outside", "inside"}
    """

    kind = "sphere"

    def __init__(self, center, radius, axis=(0.0, 0.0, 1.0), x_dir=None, polar_range=None,
                 azimuth_range=None, side="outside", where: str = "surface"):
        self.center = as_vector(center, 3, f"{where}.center")
        self.axis, self.x_dir, self.y_dir = _frame_axes(axis, x_dir, None, where)
        self.radius = as_scalar(radius, f"{where}.radius", minimum=0.0)
        if self.radius <= 0:
            raise InputError(f"{where}.radius", "must be positive")
        self.polar_range = check_range(polar_range, f"{where}.polar_range", (0.0, math.pi))
        if self.polar_range[0] < 0 or self.polar_range[1] > math.pi:
            raise InputError(f"{where}.polar_range", "must lie within [0, pi]")
        self.azimuth_range = check_range(azimuth_range, f"{where}.azimuth_range", None)
        self.side = _side(side, f"{where}.side")
        self.side_sign = 1.0 if self.side == "outside" else -1.0
        # r_θ × r_φ = R² sin θ · radial (right-handed frame)
        self.orientation = int(-self.side_sign)
        self.periodic = (False, self.azimuth_range is None)
        self.domain = (self.polar_range, self.azimuth_range or (0.0, TWO_PI))
        self.name = "sphere"
        self._singular_extra = np.zeros((0, 3))

    def points(self, P):
        P = np.atleast_2d(np.asarray(P, float))
        th, ph = P[:, 0:1], P[:, 1:2]
        return self.center + self.radius * (np.sin(th) * np.cos(ph) * self.x_dir
                                            + np.sin(th) * np.sin(ph) * self.y_dir
                                            + np.cos(th) * self.axis)

    def frame(self, p):
        th, ph = float(p[0]), float(p[1])
        st, ct, sp, cp = math.sin(th), math.cos(th), math.sin(ph), math.cos(ph)
        rad = st * cp * self.x_dir + st * sp * self.y_dir + ct * self.axis
        r_th = ct * cp * self.x_dir + ct * sp * self.y_dir - st * self.axis
        r_ph = st * (-sp * self.x_dir + cp * self.y_dir)
        r = self.center + self.radius * rad
        dr = np.empty((3, 2)); dr[:, 0] = r_th; dr[:, 1] = r_ph
        n = -self.side_sign * rad
        dn = -self.side_sign * dr
        return r, n, self.radius * dr, dn

    def normals(self, P):
        return -self.side_sign * (self.points(P) - self.center) / self.radius

    def params_of(self, point):
        w = np.asarray(point, float) - self.center
        z = float(w @ self.axis)
        x, y = float(w @ self.x_dir), float(w @ self.y_dir)
        th = float(np.clip(math.atan2(math.hypot(x, y), z), *self.polar_range))
        ph = math.atan2(y, x)
        if self.azimuth_range is None:
            ph %= TWO_PI
        else:
            lo, hi = self.azimuth_range
            ph = lo + (ph - lo) % TWO_PI
            if ph > hi:
                ph = hi if (ph - hi) < (lo + TWO_PI - ph) else lo
        return np.array([th, ph])

    def rho_upper(self, center):
        th, ph = self.params_of(center)
        R = self.radius
        best = min(2 * R * math.sin(th / 2), 2 * R * math.sin((math.pi - th) / 2))  # poles
        for b in self.polar_range:
            if 0 < b < math.pi:
                best = min(best, 2 * R * abs(math.sin((th - b) / 2)))
        if self.azimuth_range is not None:
            lo_t, hi_t = self.polar_range
            for b in self.azimuth_range:
                curve = lambda t, b=b: self.points(np.stack([t, np.full(np.size(t), b)], axis=1))
                best = min(best, min_distance_to_curve(curve, lo_t, hi_t,
                                                 self.points(np.array([[th, ph]]))[0]))
        return float(best)

    def param_box(self, p0, rho):
        R = self.radius
        gam = 2 * math.asin(rho / (2 * R)) if rho < 2 * R else math.pi  # angular radius of the cap
        th0 = p0[0]
        box_t = (max(th0 - gam, self.polar_range[0]), min(th0 + gam, self.polar_range[1]))
        if gam < th0 and gam < math.pi - th0:
            dph = math.asin(min(1.0, math.sin(gam) / math.sin(th0)))
        else:
            dph = math.pi
        box_p = (p0[1] - dph, p0[1] + dph)
        if self.azimuth_range is not None:
            box_p = (max(box_p[0], self.azimuth_range[0]), min(box_p[1], self.azimuth_range[1]))
        return [box_t, box_p]

    def to_spec(self) -> dict:
        d = {"type": "sphere", "center": self.center.tolist(), "radius": self.radius,
             "axis": self.axis.tolist(), "x_dir": self.x_dir.tolist(), "side": self.side,
             "polar_range": list(self.polar_range)}
        if self.azimuth_range is not None:
            d["azimuth_range"] = list(self.azimuth_range)
        return d

