"""An object mesh: reading the file, units and scale, repair, self-crossings, the surface.

:func:`load_object_mesh` is the one way a mesh file becomes an object, for grasp
files and ``batch`` alike: the file through trimesh, the scale and length unit
(:data:`LENGTH_UNITS`), then :func:`~conegrasp.surfaces.mesh.repair.repair_with_topology`,
:func:`~conegrasp.surfaces.mesh.repair.one_body` and the search for faces that cross
each other, and it builds the :class:`~conegrasp.surfaces.mesh.surface.MeshSurface`
with its notes. :func:`load_mesh_object` reads a grasp file's ``object: {mesh: PATH,
...}`` through it (and :func:`parse_mesh_surface` a contact's own ``surface: {type:
mesh, ...}``).
"""

from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np
import trimesh

from ...errors import InputError
from .repair import one_body, repair_with_topology, self_intersections
from .surface import NORMAL_MODES, MeshSurface

LENGTH_UNITS = {"m": 1000.0, "cm": 10.0, "mm": 1.0, "um": 1e-3, "in": 25.4, "ft": 304.8}
"""Length units accepted in grasp files, in millimetres."""

_OBJECT_KEYS = {"mesh", "scale", "units", "grasp_units", "sharp_angle", "snap_tolerance",
                "normals", "name", "type", "repair", "body"}


def unique_rows_first(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the distinct rows of an (n, k) int64 array, by first occurrence.

    The same answer as ``trimesh.grouping.unique_rows(rows, keep_order=True)``
    (``rows[first][inverse] == rows``, ``first`` ascending), computed by one
    sort of a 64-bit mix of each row instead of a sort of the rows as
    byte strings (trimesh's way when the integers do not pack into 64 bits,
    as vertex coordinates at 1e-8 resolution do not). Every row is checked
    against its group's first row, so a mixing collision cannot merge two
    different rows: then the rows are grouped by trimesh's function instead.

    Returns
    -------
    first : (u,) int
        Index of the first occurrence of each distinct row, ascending.
    inverse : (n,) int
        Group of each row (an index into ``first``).
    """
    rows = np.ascontiguousarray(rows, np.int64)
    n = len(rows)
    if n == 0 or rows.ndim != 2:
        return trimesh.grouping.unique_rows(rows, keep_order=True)
    u = rows.view(np.uint64)
    with np.errstate(over="ignore"):      # the mix wraps around modulo 2**64 by design
        h = u[:, 0] * np.uint64(0x9E3779B97F4A7C15)
        for j in range(1, rows.shape[1]):
            h = (h ^ (h >> np.uint64(29)) ^ u[:, j]) * np.uint64(0xBF58476D1CE4E5B9)
        h ^= h >> np.uint64(31)
    order = np.argsort(h)
    hs = h[order]
    new = np.empty(n, bool)
    new[0] = True
    np.not_equal(hs[1:], hs[:-1], out=new[1:])
    first = np.minimum.reduceat(order, np.flatnonzero(new))      # lowest index of each group
    inverse = np.empty(n, np.int64)
    inverse[order] = np.cumsum(new) - 1
    if not np.array_equal(rows[first[inverse]], rows):           # a collision: no shortcut
        return trimesh.grouping.unique_rows(rows, keep_order=True)
    rank = np.argsort(first)                                     # groups by first occurrence
    renumber = np.empty(len(first), np.int64)
    renumber[rank] = np.arange(len(first))
    return first[rank], renumber[inverse]


class NonFiniteMesh(ValueError):
    """A mesh file with NaN or infinite vertex coordinates (trimesh would drop the faces that
    use them and leave holes, which then read as an open surface)."""


def _check_finite(mesh) -> None:
    V = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), float)
    bad = int(np.count_nonzero(~np.all(np.isfinite(V), axis=1))) if V.size else 0
    if bad:
        raise NonFiniteMesh(f"{bad} vertex{'es' if bad > 1 else ''} with non-finite coordinates "
                            "(NaN or inf); fix them in the mesh file")


def read_mesh(path: pathlib.Path) -> trimesh.Trimesh:
    """Read a mesh file as ``trimesh.load(path, force="mesh", process=True)`` does.

    An STL file is a triangle soup (three fresh vertices per face), where
    trimesh's vertex merge dominates the reading of a large mesh. For STL the
    file is read unprocessed and trimesh's processing is repeated step by
    step — non-finite values removed, vertices merged at trimesh's merge
    precision (``tol.merge``), ``update_vertices`` — with the grouping by
    :func:`unique_rows_first`: the same mesh, vertex for vertex (tested), in
    about a third of the time. A vertex with NaN or infinite coordinates is refused
    (:class:`NonFiniteMesh`) instead of dropped: its faces would leave holes. Other formats go through trimesh unchanged
    (they may carry texture coordinates or vertex normals, which its merge
    keeps apart), and so does an ASCII STL of several solids (trimesh merges
    the vertices of each solid apart from the others').
    """
    if path.suffix.lower() != ".stl":
        raw = trimesh.load(str(path), force="mesh", process=False)
        _check_finite(raw)
        return trimesh.load(str(path), force="mesh", process=True)
    mesh = trimesh.load(str(path), process=False)
    if not isinstance(mesh, trimesh.Trimesh):
        # several solids (ASCII STL): trimesh merges each on its own, then concatenates
        _check_finite(trimesh.load(str(path), force="mesh", process=False))
        return trimesh.load(str(path), force="mesh", process=True)
    if len(mesh.faces) == 0 or len(mesh.vertices) == 0:
        return mesh
    _check_finite(mesh)
    digits = trimesh.util.decimal_to_digits(trimesh.tol.merge)
    referenced = np.zeros(len(mesh.vertices), bool)
    referenced[mesh.faces] = True
    ints = (np.asarray(mesh.vertices) * (10 ** digits)).round().astype(np.int64)
    first, inv = unique_rows_first(ints[referenced])
    inverse = np.zeros(len(mesh.vertices), np.int64)
    inverse[referenced] = inv
    mesh.update_vertices(mask=np.flatnonzero(referenced)[first], inverse=inverse)
    return mesh


CROSSING_NOTE_FACES = 5
"""Crossing face pairs named in the note of a self-crossing mesh (the count gives the rest)."""


class LoadedMesh(NamedTuple):
    """What :func:`load_object_mesh` returns."""

    surface: MeshSurface | None
    """The object (None only with ``keep_invalid`` when the mesh is not one: see ``error``)."""
    notes: list
    """One sentence per repair, then the self-crossing note if any (``surface.repairs``)."""
    crossing_faces: np.ndarray
    """(k, 2) int: face pairs of the surface that cross each other (``surface.crossing_faces``)."""
    mesh: object
    """The surface's trimesh, or the mesh as read when it could not become a surface."""
    error: str | None = None
    """``keep_invalid``: why the mesh is not an object (repair or validation refused it)."""


def crossing_note(pairs) -> str:
    """The note of a mesh whose surface crosses itself, naming the first face pairs."""
    pairs = np.asarray(pairs, int).reshape(-1, 2)
    k = len(pairs)
    named = ", ".join(f"{a}/{b}" for a, b in pairs[:CROSSING_NOTE_FACES])
    return (f"the surface crosses itself: {k} pair{'s' if k != 1 else ''} of faces cross "
            f"(faces {named}{', ...' if k > CROSSING_NOTE_FACES else ''}); accepted, and a "
            "contact whose region reaches a crossing is refused")


@dataclass(frozen=True)
class MeshLoadOptions:
    """How :func:`load_object_mesh` reads, repairs and wraps an object mesh.

    Attributes
    ----------
    scale : float
        Factor applied to the file's coordinates (times the unit factor below).
    units, grasp_units : str
        The file's length unit and the grasp's (:data:`LENGTH_UNITS`); ``units`` None: no
        conversion.
    normals : str
        ``"faces"`` or ``"smooth"`` (:data:`~conegrasp.surfaces.mesh.surface.NORMAL_MODES`).
    repair : bool
        Whether repairs may be made (False: a mesh that needs one is refused).
    body : int, optional
        Which of several disjoint bodies is the object.
    sharp_angle, snap_tol : float, optional
        :class:`MeshSurface`'s (its defaults when None).
    name : str, optional
        The surface's name (default: the file's stem).
    where : str
        Prefix of the fields of error messages (``<where>.body``, ...).
    mesh_field : str, optional
        The field naming the file (default ``<where>.mesh``).
    keep_invalid : bool
        A mesh that reads but cannot be repaired into an object is returned as read, with
        ``surface`` None and the reason in ``error`` (otherwise an :class:`InputError`).
    max_length : float, optional
        Coordinates beyond it (after scaling) are refused.
    """

    scale: float = 1.0
    units: str | None = None
    grasp_units: str = "mm"
    normals: str = "faces"
    repair: bool = True
    body: object = None
    sharp_angle: float | None = None
    snap_tol: float | None = None
    name: str | None = None
    where: str = "object"
    mesh_field: str | None = None
    keep_invalid: bool = False
    max_length: float | None = None


def load_object_mesh(path, options: MeshLoadOptions | None = None, **keywords) -> LoadedMesh:
    """Read, repair and validate an object mesh: the one path of grasp files, ``check``,
    ``tolerance``, ``show``, ``plan`` and ``batch``.

    The file is read (:func:`read_mesh`), scaled (``scale`` × the unit factor
    ``units`` → ``grasp_units``), repaired (:func:`repair_with_topology`), made one
    body (:func:`one_body`: overlapping bodies united, ``body`` picks one of several
    disjoint ones), searched for faces that cross each other
    (:func:`~conegrasp.surfaces.mesh.repair.self_intersections`) and wrapped as a
    :class:`MeshSurface`. A surface that crosses itself, as some dataset meshes do (a
    handle or legs pushed into a body as one surface), is accepted with a note naming
    the crossing faces; they stay on the surface (``crossing_faces``) and a contact
    whose region reaches one of them is refused (:meth:`MeshSurface.region`).

    Parameters
    ----------
    path : str or Path
    options : MeshLoadOptions, optional
        The settings as one value; ``keywords`` (its field names) replace some of them (or
        give them all: ``load_object_mesh(path, scale=2.0, normals="smooth")``).
    """
    o = MeshLoadOptions() if options is None else options
    if keywords:
        o = replace(o, **keywords)
    where = o.where
    field = f"{where}.mesh" if o.mesh_field is None else o.mesh_field
    path = _mesh_path(path, field)
    scale = o.scale
    if o.units is not None:
        for key, u in (("units", o.units), ("grasp_units", o.grasp_units)):
            if u not in LENGTH_UNITS:
                raise InputError(f"{where}.{key}", f"unknown unit {u!r} (known: {', '.join(LENGTH_UNITS)})")
        scale *= LENGTH_UNITS[o.units] / LENGTH_UNITS[o.grasp_units]
    loaded = _read_scaled(path, field, scale, o.max_length)
    try:
        repaired, repairs, topology = repair_with_topology(loaded, field)
        fixed, more = one_body(repaired, o.body, where, topology=topology, refuse_crossings=False)
        repairs += more
        if repairs and not o.repair:
            raise InputError(field, f"needs repairs ({'; '.join(repairs)}) and "
                             f"{where}.repair is false; remove 'repair: false' to let them be made")
        crossings = self_intersections(fixed, limit=None)
        notes = list(repairs) + ([crossing_note(crossings)] if len(crossings) else [])
        kw = {} if o.sharp_angle is None else {"sharp_angle": o.sharp_angle}
        if o.snap_tol is not None:
            kw["snap_tol"] = o.snap_tol
        # the repair ends with validate_mesh's checks; a union or a chosen body is checked again
        surf = MeshSurface(fixed, name=path.stem if o.name is None else str(o.name), where=field,
                           normals=o.normals, validated=fixed is repaired,
                           topology=topology if fixed is repaired else None, **kw)
    except InputError as exc:
        if not o.keep_invalid:
            raise
        return LoadedMesh(None, [], np.zeros((0, 2), int), loaded, str(exc))
    surf.repairs = notes
    surf.set_crossings(crossings)
    surf.units = o.grasp_units if o.grasp_units in LENGTH_UNITS else ""
    return LoadedMesh(surf, notes, surf.crossing_faces, fixed)


def _mesh_path(path, field: str) -> pathlib.Path:
    """``path`` as a Path to a regular file (else an InputError on ``field``)."""
    path = pathlib.Path(path)
    if path.is_dir():
        raise InputError(field, f"{path} is a directory, not a mesh file")
    if path.exists() and not path.is_file():
        raise InputError(field, f"{path} is not a regular file")
    if not path.is_file():
        raise InputError(field, f"file not found: {path}")
    return path


def _read_scaled(path: pathlib.Path, field: str, scale: float, max_length) -> trimesh.Trimesh:
    """The triangle mesh of the file, scaled; coordinates beyond ``max_length`` refused."""
    try:
        loaded = read_mesh(path)
    except Exception as exc:  # trimesh raises many kinds
        raise InputError(field, f"cannot read {path.name}: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(getattr(loaded, "faces", [])) == 0:
        raise InputError(field, f"{path.name} holds no triangle mesh")
    if scale != 1.0:
        loaded.apply_scale(scale)
    if max_length is not None and float(np.max(np.abs(loaded.vertices))) > max_length:
        raise InputError(field, f"{path.name}: coordinates beyond {max_length:g} (length units, "
                         f"scale {scale:g} applied)")
    return loaded


def load_mesh_object(obj_spec: dict, base_dir: pathlib.Path | str = ".",
                     where: str = "object") -> MeshSurface:
    """Load a grasp file's ``object: {mesh: PATH, ...}`` entry (:func:`load_object_mesh`).

    Keys
    ----
    mesh : str
        Path of a mesh file trimesh reads (STL, OBJ, PLY, OFF, GLB, ...),
        relative to ``base_dir``.
    scale : float, optional
        Factor applied to the mesh coordinates (default 1).
    units : str, optional
        Length unit of the mesh file (one of :data:`LENGTH_UNITS`); the mesh
        is converted to ``grasp_units`` (default ``mm``, the grasp file's
        positions). Without ``units`` only ``scale`` applies.
    sharp_angle : float, optional
        Dihedral threshold for sharp edges, degrees (default 30).
    snap_tolerance : float, optional
        Largest contact distance from the mesh, grasp units.
    normals : str, optional
        ``faces`` (default: each face's own normal, piecewise constant) or
        ``smooth`` (interpolated vertex normals, for meshes that approximate
        smooth surfaces; sharp edges still split them). See
        :class:`MeshSurface`.
    repair : bool, optional
        Default true: :func:`repair_mesh` merges seam-duplicated vertices,
        drops duplicate and zero-area faces and fixes the winding, and
        :func:`one_body` unites overlapping bodies; every repair is listed in
        the surface's ``repairs``. ``false`` refuses a mesh that needs any of
        them, naming what would have been done.
    body : int or "largest", optional
        For a mesh of several disjoint bodies (after uniting overlapping
        ones): which one is the object, by decreasing volume (0 = largest).
        Without it such a mesh is refused.

    The surface's ``repairs`` lists every repair and, for a surface that crosses itself,
    the note naming the crossing faces (kept in ``crossing_faces``).

    Raises
    ------
    InputError
        Naming ``<where>.<key>`` for a bad key or value, an unreadable file or
        an invalid mesh.
    """
    if not isinstance(obj_spec, dict):
        raise InputError(where, "must be a mapping with a 'mesh' path")
    unknown = sorted(set(obj_spec) - _OBJECT_KEYS)
    if unknown:
        raise InputError(f"{where}.{unknown[0]}", f"unknown key (known: {', '.join(sorted(_OBJECT_KEYS - {'type'}))})")
    normals = obj_spec.get("normals", "faces")
    if not isinstance(normals, str) or normals.lower() not in NORMAL_MODES:
        raise InputError(f"{where}.normals", f"must be one of {', '.join(NORMAL_MODES)} "
                         f"(got {normals!r})")
    normals = normals.lower()
    if "mesh" not in obj_spec or not isinstance(obj_spec["mesh"], (str, pathlib.Path)):
        raise InputError(f"{where}.mesh", "missing mesh file path")
    path = pathlib.Path(obj_spec["mesh"])
    if not path.is_absolute():
        path = pathlib.Path(base_dir) / path
    scale = obj_spec.get("scale", 1.0)
    try:
        scale = float(scale)
    except (TypeError, ValueError):
        raise InputError(f"{where}.scale", "must be a number") from None
    if not (math.isfinite(scale) and scale > 0):
        raise InputError(f"{where}.scale", "must be a positive number")
    units = None
    gunits = str(obj_spec.get("grasp_units", "mm")).lower()
    if "units" in obj_spec:
        units = str(obj_spec["units"]).lower()
        for key, u in (("units", units), ("grasp_units", gunits)):
            if u not in LENGTH_UNITS:
                raise InputError(f"{where}.{key}", f"unknown unit {u!r} (known: {', '.join(LENGTH_UNITS)})")
    repair = obj_spec.get("repair", True)
    if not isinstance(repair, bool):
        raise InputError(f"{where}.repair", "must be true or false")
    sharp_angle = snap_tol = None
    if "sharp_angle" in obj_spec:
        try:
            sharp_angle = float(obj_spec["sharp_angle"])
        except (TypeError, ValueError):
            raise InputError(f"{where}.sharp_angle", "must be a number of degrees") from None
    if "snap_tolerance" in obj_spec:
        try:
            st = float(obj_spec["snap_tolerance"])
        except (TypeError, ValueError):
            st = -1.0
        if not (st >= 0):
            raise InputError(f"{where}.snap_tolerance", "must be a non-negative length")
        snap_tol = st
    return load_object_mesh(path, scale=scale, units=units, grasp_units=gunits, normals=normals,
                            repair=repair, body=obj_spec.get("body"), sharp_angle=sharp_angle,
                            snap_tol=snap_tol, name=obj_spec.get("name"), where=where).surface


def parse_mesh_surface(spec: dict, where: str, position, normal) -> MeshSurface:
    """``SURFACE_TYPES["mesh"]``: a contact's own ``surface: {type: mesh, mesh: PATH}``.

    Relative paths are taken from the current directory (grasp files should
    prefer the top-level ``object`` entry, resolved next to the file).
    """
    return load_mesh_object({k: v for k, v in spec.items() if k != "type"}, ".", where)
