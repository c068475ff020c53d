"""Contact surfaces and regions R_i (eq. (11)): planes, parametric patches, meshes.

Grasp files name a contact's surface either as a string (``surface: plane``) or
as a mapping with a ``type`` key (``surface: {type: cylinder, ...}``).
:data:`SURFACE_TYPES` maps each type name to a parser
``parser(spec: dict, where: str, position, normal) -> Surface``; modules that
add surface kinds register themselves here.
"""

from __future__ import annotations

from ..errors import InputError
from .base import FixedRegion, Region, Surface
from .plane import AffinePiece, DiscRegion, Plane, max_margin_affine
from .parametric import (Cylinder, ParametricSurface, PatchRegion, Sphere, Torus,
                         parse_cylinder, parse_sphere, parse_torus)


def _parse_plane(spec: dict, where: str, position, normal) -> Plane:
    if normal is None:
        raise InputError(f"{where}.normal", "a plane surface needs the contact's normal")
    return Plane(spec.get("point", position), spec.get("normal", normal), spec.get("polygon"), where)


def _parse_mesh(spec: dict, where: str, position, normal):
    from .mesh import parse_mesh_surface  # trimesh loads only when a mesh is named

    return parse_mesh_surface(spec, where, position, normal)


#: names of :mod:`.mesh` (which imports trimesh), loaded on first use
_MESH_NAMES = ("MeshRegion", "MeshSurface", "load_mesh_object", "parse_mesh_surface")


def __getattr__(name: str):
    if name in _MESH_NAMES:
        from . import mesh

        return getattr(mesh, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


SURFACE_TYPES = {"plane": _parse_plane, "cylinder": parse_cylinder, "sphere": parse_sphere,
                 "torus": parse_torus, "mesh": _parse_mesh}
"""Surface kinds of grasp files; the keys of the curved ones are documented in
:mod:`conegrasp.surfaces.parametric`."""


def parse_surface(spec, where: str, position, normal) -> Surface:
    """Build a contact's surface from its grasp-file entry (see module docstring)."""
    if isinstance(spec, str):
        spec = {"type": spec}
    if not isinstance(spec, dict) or "type" not in spec:
        raise InputError(where, "must be a surface name or a mapping with a 'type'")
    kind = str(spec["type"]).lower()
    if kind not in SURFACE_TYPES:
        raise InputError(f"{where}.type", f"unknown surface {spec['type']!r} "
                         f"(known: {', '.join(sorted(SURFACE_TYPES))})")
    return SURFACE_TYPES[kind](spec, where, position, normal)


__all__ = ["Surface", "Region", "FixedRegion", "Plane", "DiscRegion", "AffinePiece",
           "max_margin_affine",
           "SURFACE_TYPES", "parse_surface", "MeshSurface", "MeshRegion", "load_mesh_object",
           "ParametricSurface", "PatchRegion", "Cylinder", "Torus", "Sphere"]
