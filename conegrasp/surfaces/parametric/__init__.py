"""Parametric contact surfaces r(φ, ϕ) and their regions (paper Example 2, eq. (11)).

The geometry (inward normal from the partial derivatives, the Euclidean-ball
region of eq. (11), regularity and ρ^U) is described in
:mod:`conegrasp.surfaces.parametric.surface`.

Classes
    :class:`ParametricSurface` takes Python callables (general patches);
    :class:`Cylinder`, :class:`Torus` and :class:`Sphere` have analytic
    formulas (points, normals, both Jacobians, closest points, ρ^U) and keep
    their shape parameters as plain attributes (``center``, ``axis``,
    ``x_dir``, ``y_dir``, ``radius``/``major_radius``/``minor_radius``,
    parameter ranges, ``side``, ``side_sign``, ``orientation``) so that other modules can
    model them algebraically.

Grasp-file keys (``surface: {type: ..., ...}``; angles in radians, lengths in
the grasp's unit; every key except the shape's size is optional):

``cylinder``
    ``center`` (a point on the axis), ``axis``, ``radius``; ``x_dir`` (the
    direction of angle 0, default: any normal to the axis), ``y_dir``
    (direction of angle π/2, default ``axis × x_dir``), ``angle_range``
    ([lo, hi], default the full circle, periodic), ``length_range``
    ([lo, hi] of the axial coordinate s, default unbounded), ``side``
    (``outside``: the object is inside the cylinder, the normal points
    to the axis; ``inside``: a bore; default: inferred from the contact's
    normal). r(φ, s) = center + radius (cos φ x_dir + sin φ y_dir) + s axis.
``torus``
    ``center``, ``axis`` (symmetry axis), ``major_radius``, ``minor_radius``;
    ``x_dir``, ``y_dir`` (in the equatorial plane), ``tube_range`` (range
    of the tube angle φ), ``sweep_range`` (range of the sweep angle ϕ),
    ``side``. r(φ, ϕ) = center + (R + a cos φ) d(ϕ) + a sin φ axis with
    d(ϕ) = cos ϕ x_dir + sin ϕ y_dir (the paper's S2).
``sphere``
    ``center``, ``radius``; ``axis`` (polar axis, default z), ``x_dir``,
    ``polar_range`` (θ, default [0, π]), ``azimuth_range`` (φ, default full),
    ``side``. r(θ, φ) = center + radius (sin θ cos φ x_dir + sin θ sin φ y_dir
    + cos θ axis); the poles are singular.

Python users build a general patch with :class:`ParametricSurface`.

Modules
    ``surface`` (:class:`ParametricSurface`: geometry, closest points, ρ^U),
    ``region`` (:class:`PatchRegion`: the region and its best placement),
    ``shapes`` (:class:`Cylinder`, :class:`Torus`, :class:`Sphere`),
    ``parse`` (the grasp-file parsers). Every public name is importable from
    here.
"""


from __future__ import annotations

from .region import (BOUNDARY_BISECTIONS, DISTINCT_REL, N_CACHED_SAMPLES, N_REFINE, REFINE_FTOL,
                     REFINE_MAXITER, WARM_START_TIE, PatchRegion)
from .surface import (CLOSEST_TOL, CURVE_SCAN, CURVE_XATOL, FD_STEP, GRID, SINGULAR_REL, TWO_PI,
                      ParametricSurface, check_range, min_distance_to_curve)
from .shapes import PARALLEL_TOL, Cylinder, Sphere, Torus
from .parse import NORMAL_MATCH_TOL, parse_cylinder, parse_sphere, parse_torus

__all__ = ["ParametricSurface", "PatchRegion", "Cylinder", "Torus", "Sphere",
           "parse_cylinder", "parse_torus", "parse_sphere", "check_range",
           "min_distance_to_curve", "TWO_PI", "FD_STEP", "GRID", "SINGULAR_REL", "CURVE_SCAN",
           "CURVE_XATOL", "CLOSEST_TOL", "N_CACHED_SAMPLES", "N_REFINE", "BOUNDARY_BISECTIONS",
           "DISTINCT_REL", "WARM_START_TIE", "REFINE_FTOL", "REFINE_MAXITER", "PARALLEL_TOL",
           "NORMAL_MATCH_TOL"]
