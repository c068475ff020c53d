"""Grasp files (YAML or JSON) and built-in example names.

A grasp file::

    name: my-grasp                # optional
    rho_upper: 4.0                # optional: default ρ^U for Algorithm 2
    allow_singular: false         # optional: let mesh regions cross sharp edges
    object:                       # optional: a meshed object (any format trimesh reads)
      mesh: part.stl              # path, relative to the grasp file
      scale: 1.0                  # optional
      units: mm                   # optional
      normals: faces              # optional: faces (each facet's normal) | smooth (Phong)
    contacts:
      - type: SFCe                # FPC | PCwF | SFCl | SFCe (case-insensitive)
        position: [-25, 25, 15]
        normal: [1, 0, 0]         # unit inward normal; optional on a mesh
        mu: 0.2                   # nominal μ0 (not for FPC)
        mu_s: 0.2                 # nominal μ_s0, length units (SFC only)
        surface: plane            # optional; or a mapping {type: cylinder, ...}
        name: C1                  # optional

A contact with no ``surface`` stays fixed when ρ > 0 — unless the file names an
object mesh, in which case it is snapped to the closest mesh point and slides
on the mesh. Surface kinds are listed in :data:`conegrasp.surfaces.SURFACE_TYPES`.
Every problem raises :class:`~conegrasp.errors.InputError` naming the field.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .contacts import Contact, ContactType, as_scalar, as_vector, unit_normal
from .errors import InputError
from .examples import EXAMPLES, example
from .grasp import Grasp
from .problem import UncertainGrasp
from .surfaces import parse_surface

CONTACT_KEYS = {"type", "position", "normal", "mu", "mu_s", "surface", "name"}
TOP_KEYS = {"name", "contacts", "rho_upper", "object", "allow_singular", "description"}

#: largest angle (degrees) between a file's normal and the mesh normal at the snapped point
MESH_NORMAL_AGREEMENT_DEG = 5.0


def load_spec(spec: str) -> UncertainGrasp:
    """A built-in example name (``wedge``, ``pipe``) or a path to a grasp file."""
    if not isinstance(spec, str) or not spec:
        raise InputError("spec", "give an example name or a grasp file path")
    if spec in EXAMPLES:
        return example(spec)
    path = Path(spec)
    if not path.exists():
        raise InputError("spec", f"{spec!r} is neither a built-in example "
                         f"({', '.join(EXAMPLES)}) nor an existing file")
    if path.is_dir():
        raise InputError("spec", f"{spec!r} is a directory, not a grasp file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError("spec", f"cannot read {spec!r}: {exc.__class__.__name__}") from None
    data = parse_text(text, path.suffix.lower(), spec)
    return problem_from_dict(data, base_dir=path.parent, default_name=path.stem)


def load_spec_text(text: str, *, name: str = "stdin", base_dir: Path | str = ".",
                   fmt: str | None = None) -> UncertainGrasp:
    """A grasp spec given as text (``conegrasp check -``: a grasp file on standard input).

    Parameters
    ----------
    text : str
        YAML or JSON.
    name : str
        The grasp's name when the text gives none (and the label of error messages).
    base_dir : str or Path
        Directory that relative mesh paths are taken from.
    fmt : {"yaml", "json"}, optional
        Default: JSON when the text starts with ``{``, else YAML.
    """
    if not isinstance(text, str) or not text.strip():
        raise InputError("spec", f"{name}: empty input (expected a YAML or JSON grasp spec)")
    if fmt is None:
        fmt = "json" if text.lstrip().startswith("{") else "yaml"
    if fmt not in ("yaml", "json"):
        raise InputError("fmt", f"unknown format {fmt!r} (expected yaml or json)")
    data = parse_text(text, "." + fmt, name)
    return problem_from_dict(data, base_dir=base_dir, default_name=name)


def parse_text(text: str, suffix: str, label: str = "file"):
    """Parse YAML or JSON text (JSON by suffix ``.json``, YAML otherwise)."""
    if suffix == ".json":
        try:
            return json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError("spec", f"{label}: malformed JSON at line {exc.lineno}: {exc.msg}") from None
    import yaml

    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise InputError("spec", f"{label}: malformed YAML{where}") from None


def problem_from_dict(data, base_dir: Path | str = ".", default_name: str = "") -> UncertainGrasp:
    """Build an :class:`UncertainGrasp` from a parsed grasp file."""
    base_dir = Path(base_dir)
    if not isinstance(data, dict):
        raise InputError("spec", "a grasp file must be a mapping with a 'contacts' list")
    unknown = set(data) - TOP_KEYS
    if unknown:
        raise InputError(sorted(unknown)[0], f"unknown key (expected some of {', '.join(sorted(TOP_KEYS))})")
    items = data.get("contacts")
    if not isinstance(items, list) or not items:
        raise InputError("contacts", "must be a non-empty list of contacts")
    mesh = None
    if data.get("object") is not None:
        obj = data["object"]
        if not isinstance(obj, dict) or "mesh" not in obj:
            raise InputError("object", "must be a mapping with a 'mesh' path")
        from .surfaces.mesh import load_mesh_object

        mesh = load_mesh_object(obj, base_dir, where="object")
    allow_singular = data.get("allow_singular", False)
    if not isinstance(allow_singular, bool):
        raise InputError("allow_singular", "must be true or false")
    contacts, surfaces = [], []
    for i, item in enumerate(items):
        where = f"contacts[{i}]"
        c, s = _contact_from_dict(item, where, mesh)
        contacts.append(c)
        surfaces.append(s)
    hint = data.get("rho_upper")
    if hint is not None:
        hint = as_scalar(hint, "rho_upper", minimum=0.0)
    name = data.get("name", default_name)
    if not isinstance(name, str):
        raise InputError("name", "must be a string")
    return UncertainGrasp(Grasp(tuple(contacts), name), tuple(surfaces), rho_upper_hint=hint,
                          name=name, allow_singular=allow_singular)


def _contact_from_dict(item, where: str, mesh):
    if not isinstance(item, dict):
        raise InputError(where, "must be a mapping with type, position, normal, ...")
    unknown = set(item) - CONTACT_KEYS
    if unknown:
        raise InputError(f"{where}.{sorted(unknown)[0]}",
                         f"unknown key (expected some of {', '.join(sorted(CONTACT_KEYS))})")
    for key in ("type", "position"):
        if key not in item:
            raise InputError(f"{where}.{key}", "is required")
    ctype = ContactType.parse(item["type"], f"{where}.type")
    position = as_vector(item["position"], 3, f"{where}.position")
    normal = None if item.get("normal") is None else unit_normal(item["normal"], f"{where}.normal")
    if ctype.has_friction and "mu" not in item:
        raise InputError(f"{where}.mu", f"is required for a {ctype.value} contact")
    if ctype.is_soft and "mu_s" not in item:
        raise InputError(f"{where}.mu_s", f"is required for a {ctype.value} contact")
    surface = None
    if item.get("surface") is not None:
        surface = parse_surface(item["surface"], f"{where}.surface", position, normal)
        if normal is None:
            _, normal, _ = surface.closest(position)
    elif mesh is not None:
        position, mesh_normal = mesh.snap(position, where=where)
        if normal is not None:
            angle = math.degrees(math.acos(float(np.clip(normal @ mesh_normal, -1.0, 1.0))))
            if angle > MESH_NORMAL_AGREEMENT_DEG:
                raise InputError(f"{where}.normal", f"differs from the mesh's inward normal at the "
                                 f"contact by {angle:.1f} degrees")
        normal = mesh_normal
        surface = mesh
    if normal is None:
        raise InputError(f"{where}.normal", "is required when the contact has no surface or mesh")
    c = Contact(ctype, position, normal, item.get("mu", 0.0), item.get("mu_s", 0.0),
                name=str(item.get("name", f"C{int(where[9:-1]) + 1}")), where=where)
    return c, surface
