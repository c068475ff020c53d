"""Grasp-file parsers of the parametric surfaces (registered in
:data:`conegrasp.surfaces.SURFACE_TYPES`); the keys are listed in
:mod:`conegrasp.surfaces.parametric`."""

from __future__ import annotations

from ...cones.models import as_vector, unit_normal
from ...errors import InputError
from .shapes import Cylinder, Sphere, Torus

NORMAL_MATCH_TOL = 1e-6
"""A contact's given normal must agree with the surface's inward normal at its
position: cos(angle) ≥ 1 − NORMAL_MATCH_TOL."""

_KEYS = {
    "cylinder": {"type", "center", "axis", "radius", "x_dir", "y_dir", "angle_range",
                 "length_range", "side"},
    "torus": {"type", "center", "axis", "major_radius", "minor_radius", "x_dir", "y_dir",
              "tube_range", "sweep_range", "side"},
    "sphere": {"type", "center", "radius", "axis", "x_dir", "polar_range", "azimuth_range",
               "side"},
}
_REQUIRED = {"cylinder": ("center", "axis", "radius"),
             "torus": ("center", "axis", "major_radius", "minor_radius"),
             "sphere": ("center", "radius")}


def _parse(kind, cls, spec, where, position, normal):
    extra = set(spec) - _KEYS[kind]
    if extra:
        raise InputError(f"{where}.{sorted(extra)[0]}", f"unknown key for a {kind} surface "
                         f"(known: {', '.join(sorted(_KEYS[kind] - {'type'}))})")
    for key in _REQUIRED[kind]:
        if key not in spec:
            raise InputError(f"{where}.{key}", f"a {kind} surface needs '{key}'")
    args = {k: v for k, v in spec.items() if k != "type"}
    side_given = "side" in args
    surf = cls(where=where, **args)
    if normal is not None and position is not None:
        pos = as_vector(position, 3, f"{where}.position")
        nrm = unit_normal(normal, f"{where}.normal")
        _, n_s, _ = surf.closest(pos)
        cos = float(n_s @ nrm)
        if not side_given and cos < 0:
            args["side"] = "inside"
            surf = cls(where=where, **args)
            _, n_s, _ = surf.closest(pos)
            cos = float(n_s @ nrm)
        if cos < 1 - NORMAL_MATCH_TOL:
            raise InputError(f"{where}.normal", f"the contact's normal is not the {kind}'s inward "
                             f"normal at its position (cos = {cos:.6f}; side = {surf.side})")
    return surf


def parse_cylinder(spec, where, position, normal):
    """Grasp-file parser for ``surface: {type: cylinder, ...}`` (see module docstring)."""
    return _parse("cylinder", Cylinder, spec, where, position, normal)


def parse_torus(spec, where, position, normal):
    """Grasp-file parser for ``surface: {type: torus, ...}``."""
    return _parse("torus", Torus, spec, where, position, normal)


def parse_sphere(spec, where, position, normal):
    """Grasp-file parser for ``surface: {type: sphere, ...}``."""
    return _parse("sphere", Sphere, spec, where, position, normal)

