"""The object a plan is made for: a closed mesh, loaded, repaired and checked."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError

log = logging.getLogger(__name__)


@dataclass
class PlanObject:
    """The planner's object.

    Attributes
    ----------
    surface : MeshSurface
        Repaired, validated, closed.
    spec : dict
        The grasp file's ``object:`` entry (absolute mesh path).
    units : str
    diag : float
        The length of the mesh's bounding-box diagonal.
    """

    surface: object
    spec: dict
    units: str
    diag: float

    @property
    def mesh(self):
        return self.surface.mesh


def load_plan_object(object_path, units: str | None = None, normals: str = "faces") -> PlanObject:
    """The object of ``plan``: a mesh file, or a grasp file's ``object:`` (loaded, repaired and
    checked by :func:`conegrasp.surfaces.mesh.load_mesh_object`, as grasp files' meshes are).

    A mesh file is read in its own unit, reported as ``units`` (default ``mm``).
    """
    from ..surfaces.mesh import load_mesh_object

    if object_path is None or not str(object_path):
        raise InputError("object", "give a mesh file or a grasp file with an 'object:' mesh")
    p = Path(str(object_path))
    if not p.exists():
        raise InputError("object", f"{p}: not found")
    if p.is_dir():
        raise InputError("object", f"{p}: is a directory, not a mesh or grasp file")
    if p.suffix.lower() in (".yaml", ".yml", ".json"):
        spec, units = _grasp_file_object(p)
        surf = load_mesh_object({**spec, "grasp_units": units}, ".", where="object")
    else:
        spec = {"mesh": str(p.resolve())}
        if normals != "faces":
            spec["normals"] = normals
        surf = load_mesh_object(spec, ".", where="object")
        units = units or "mm"
    for note in surf.repairs:
        log.warning("conegrasp: note: object.mesh: %s", note)
    mesh = surf.mesh
    if not mesh.is_watertight:
        raise InputError("object", f"{p.name}: the mesh is not closed (the hand's collision "
                         "test needs an inside)")
    return PlanObject(surf, spec, units, float(np.linalg.norm(mesh.extents)))


def _grasp_file_object(p: Path) -> tuple[dict, str]:
    """A grasp file's ``object:`` entry (its mesh path made absolute) and the file's unit."""
    from ..io import file_units, parse_text

    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError("object", f"cannot read {p.name}: {exc.__class__.__name__}") from None
    data = parse_text(text, p.suffix.lower(), label=p.name)
    if not isinstance(data, dict) or not isinstance(data.get("object"), dict):
        raise InputError("object", f"{p.name} has no 'object:' entry with a mesh to plan on")
    funits = file_units(data)
    spec = dict(data["object"])
    if "mesh" not in spec or not isinstance(spec["mesh"], str):
        raise InputError("object.mesh", "missing mesh file path")
    mp = Path(spec["mesh"])
    spec["mesh"] = str((mp if mp.is_absolute() else p.parent / mp).resolve())
    return spec, funits
