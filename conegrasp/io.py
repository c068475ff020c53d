"""Grasp files (YAML or JSON) and built-in example names.

A grasp file::

    name: my-grasp                # optional
    units: mm                     # optional: length unit of positions, radii and mu_s
    rho_upper: 4.0                # optional: default ρ^U for Algorithm 2
    allow_singular: false         # optional: let mesh regions cross sharp edges
    object:                       # optional: a meshed object (any format trimesh reads)
      mesh: part.stl              # path, relative to the grasp file
      scale: 1.0                  # optional
      units: mm                   # optional
      normals: faces              # optional: faces (each facet's normal) | smooth (Phong)
      repair: true                # optional: merge seams, drop slivers, fix winding (reported)
      body: 0                     # optional: which body of a multi-body mesh (or largest)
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

Reading rules (the same for YAML and JSON):

* YAML is read with YAML 1.2 core-schema scalars: ``1e-3`` and ``.5`` are
  numbers, ``yes``/``on`` are strings (only ``true``/``false`` are booleans),
  ``017`` is seventeen.
* Strings are never numbers: ``position: [0, '1e5', 0]`` is refused.
* Every number must be finite and at most :data:`MAX_MAGNITUDE` in size
  (a 400-digit integer or ``1e200`` is refused, naming the field).
* A key given twice in one mapping is refused.
* Work is bounded whatever the file: at most :data:`MAX_FILE_BYTES` bytes,
  :data:`MAX_VALUES` values with YAML aliases counted as the copies they stand
  for (checked on the node graph before anything is built; a recursive alias is
  refused) and :data:`MAX_CONTACTS` contacts; each cap is named in its message
  and overridden by ``CONEGRASP_MAX_FILE_BYTES`` / ``_VALUES`` / ``_CONTACTS``.
* A non-zero ``mu`` or ``mu_s`` on an FPC contact (frictionless by
  definition) is refused rather than silently ignored (``0`` is accepted;
  ``mu_s`` on a PCwF contact is ignored, the model has no torsion).
* ``units`` (one of :data:`~conegrasp.surfaces.mesh.LENGTH_UNITS`, default
  ``mm``) is the length unit of every length in the file: positions, surface
  radii and points, ``rho_upper``, ``mu_s`` and ``object.snap_tolerance``. The
  numbers are used as written (nothing is converted except the object mesh,
  which ``object.units`` converts into the file's unit), so ζ* and ρ^S come
  out in this unit.
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
from pathlib import Path

import numpy as np

from .cones.models import Contact, ContactType, as_scalar, as_vector, unit_normal
from .errors import InputError
from .data.examples import EXAMPLES, example
from .grasp import Grasp
from .uncertain import UncertainGrasp
from .surfaces import parse_surface

log = logging.getLogger(__name__)

CONTACT_KEYS = {"type", "position", "normal", "mu", "mu_s", "surface", "name"}
TOP_KEYS = {"name", "contacts", "rho_upper", "object", "allow_singular", "description", "units"}

MAX_MAGNITUDE = 1e6
"""Largest absolute value of a number in a grasp file (lengths in the file's
unit): beyond it the conic programs lose all accuracy, so such a file is
refused at the door rather than answered wrongly."""


def _cap(name: str, default: int) -> int:
    """A size cap, overridable by the environment variable ``CONEGRASP_<name>``."""
    text = os.environ.get(f"CONEGRASP_{name}")
    if text is None:
        return default
    try:
        value = int(text)
    except ValueError:
        raise InputError(f"CONEGRASP_{name}", f"must be an integer, got {text!r}") from None
    if value < 1:
        raise InputError(f"CONEGRASP_{name}", f"must be >= 1, got {value}")
    return value


MAX_FILE_BYTES = 16 * 2 ** 20
"""Largest grasp file (or grasp spec on standard input) read, in bytes
(``CONEGRASP_MAX_FILE_BYTES`` overrides it)."""

MAX_VALUES = 200_000
"""Largest number of values (mappings, lists and scalars, every alias counted
as the copy it stands for) in one parsed grasp file
(``CONEGRASP_MAX_VALUES`` overrides it). A YAML "alias bomb" of 550 bytes
stands for 10⁹ values; it is refused from the composed node graph, before any
value is built or walked."""

MAX_CONTACTS = 1024
"""Largest number of contacts in one grasp (``CONEGRASP_MAX_CONTACTS`` overrides it)."""

DEFAULT_UNITS = "mm"
"""Length unit of a grasp file without ``units`` (the paper's examples)."""

#: keys whose string values are text, never numbers in disguise
_TEXT_KEYS = {"name", "description", "mesh", "type", "units", "grasp_units", "normals", "body"}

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
    if not path.is_file():
        raise InputError("spec", f"{spec!r} is not a regular file")
    cap = _cap("MAX_FILE_BYTES", MAX_FILE_BYTES)
    try:
        with open(path, "rb") as fh:
            raw = fh.read(cap + 1)
        if len(raw) > cap:
            raise InputError("spec", f"{spec}: larger than the cap of {cap} bytes "
                             "(set CONEGRASP_MAX_FILE_BYTES to raise it)")
        text = raw.decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError("spec", f"cannot read {spec!r}: {exc.__class__.__name__}") from None
    data = parse_text(text, path.suffix.lower(), spec)
    try:
        return problem_from_dict(data, base_dir=path.parent, default_name=path.stem)
    except RecursionError:
        raise InputError("spec", f"{spec}: nested too deeply") from None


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
    cap = _cap("MAX_FILE_BYTES", MAX_FILE_BYTES)
    if len(text) > cap:
        raise InputError("spec", f"{name}: larger than the cap of {cap} bytes "
                         "(set CONEGRASP_MAX_FILE_BYTES to raise it)")
    if fmt is None:
        fmt = "json" if text.lstrip().startswith("{") else "yaml"
    if fmt not in ("yaml", "json"):
        raise InputError("fmt", f"unknown format {fmt!r} (expected yaml or json)")
    data = parse_text(text, "." + fmt, name)
    return problem_from_dict(data, base_dir=base_dir, default_name=name)


def parse_text(text: str, suffix: str, label: str = "file"):
    """Parse YAML or JSON text (JSON by suffix ``.json``, YAML otherwise).

    YAML is read with :class:`GraspLoader` (YAML 1.2 numbers, no duplicate
    keys); JSON refuses duplicate keys too. Very deep nesting is refused.
    """
    try:
        if suffix == ".json":
            try:
                return json.loads(text, object_pairs_hook=_json_pairs, parse_int=_parse_int,
                                  parse_constant=float)
            except json.JSONDecodeError as exc:
                raise InputError("spec", f"{label}: malformed JSON at line {exc.lineno}: "
                                 f"{exc.msg}") from None
        import yaml

        try:
            return yaml.load(text, Loader=grasp_loader())
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f" at line {mark.line + 1}" if mark is not None else ""
            raise InputError("spec", f"{label}: malformed YAML{where}") from None
    except RecursionError:
        raise InputError("spec", f"{label}: nested too deeply") from None


def _parse_int(text: str):
    """JSON/YAML integers: exact when short, else a float (inf beyond range: refused later)."""
    digits = text.lstrip("+-")
    if len(digits) > 4000:      # beyond Python's int-from-text limit: surely too large
        return -math.inf if text.startswith("-") else math.inf
    return int(text)


def _json_pairs(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise InputError(str(k), "duplicate key (give each key once)")
        out[k] = v
    return out


_YAML12_FLOAT = re.compile(r"""^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?
                              |[-+]?\.(?:inf|Inf|INF)
                              |\.(?:nan|NaN|NAN))$""", re.X)
_YAML12_INT = re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$")
_YAML12_BOOL = re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$")
_LOADER = None


def grasp_loader():
    """A :class:`yaml.SafeLoader` subclass with YAML 1.2 core-schema scalars.

    PyYAML implements YAML 1.1, where ``1e-3`` is a string and ``yes`` a
    boolean. This loader resolves plain scalars as YAML 1.2 does (ints,
    floats with or without a dot, ``.inf``/``.nan``, ``true``/``false``) and
    refuses a key given twice in one mapping.
    """
    global _LOADER
    if _LOADER is not None:
        return _LOADER
    import yaml

    class GraspLoader(yaml.SafeLoader):
        pass

    drop = {"tag:yaml.org,2002:float", "tag:yaml.org,2002:int", "tag:yaml.org,2002:bool"}
    GraspLoader.yaml_implicit_resolvers = {
        k: [(tag, rx) for tag, rx in v if tag not in drop]
        for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
    GraspLoader.add_implicit_resolver("tag:yaml.org,2002:bool", _YAML12_BOOL, list("tTfF"))
    GraspLoader.add_implicit_resolver("tag:yaml.org,2002:int", _YAML12_INT, list("-+0123456789"))
    GraspLoader.add_implicit_resolver("tag:yaml.org,2002:float", _YAML12_FLOAT,
                                      list("-+0123456789."))

    def construct_int(loader, node):
        text = loader.construct_scalar(node)
        if text.startswith(("0o", "0x")):
            return int(text, 0)
        return _parse_int(text)

    def construct_float(loader, node):
        text = loader.construct_scalar(node).lower()
        if text.lstrip("+-") == ".inf":
            return -math.inf if text.startswith("-") else math.inf
        if text == ".nan":
            return math.nan
        return float(text)

    def construct_mapping(loader, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = loader.construct_object(key_node, deep=deep)
            try:
                hash(key)
            except TypeError:
                raise InputError("spec", f"unhashable mapping key at line "
                                 f"{key_node.start_mark.line + 1}") from None
            if key in seen:
                raise InputError(str(key), f"duplicate key at line {key_node.start_mark.line + 1}"
                                 f" (first at line {seen[key]}; give each key once)")
            seen[key] = key_node.start_mark.line + 1
        return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)

    def get_single_data(loader):
        # the node graph is checked before anything is built: an alias stands for a copy of
        # its anchor's whole subtree, and every later walk of the data expands it
        node = loader.get_single_node()
        if node is None:
            return None
        check_node_graph(node)
        return loader.construct_document(node)

    GraspLoader.get_single_data = get_single_data
    GraspLoader.add_constructor("tag:yaml.org,2002:int", construct_int)
    GraspLoader.add_constructor("tag:yaml.org,2002:float", construct_float)
    GraspLoader.construct_mapping = construct_mapping
    _LOADER = GraspLoader
    return GraspLoader


def check_node_graph(root, cap: int | None = None) -> None:
    """Refuse a composed YAML node graph that stands for more than ``cap`` values.

    Counts every mapping, sequence and scalar with each alias expanded (sizes are
    memoised per node, so the count costs the graph's distinct nodes, not its
    expansion) and refuses recursive aliases (a node inside itself). The error
    names the field (``contacts[0].mu``) down to the first node an alias points to.

    Parameters
    ----------
    root : yaml.Node
    cap : int, optional
        Default :data:`MAX_VALUES` (``CONEGRASP_MAX_VALUES``).
    """
    import yaml

    cap = _cap("MAX_VALUES", MAX_VALUES) if cap is None else cap

    def children(node):
        if isinstance(node, yaml.MappingNode):
            return [c for pair in node.value for c in pair]
        if isinstance(node, yaml.SequenceNode):
            return list(node.value)
        return []

    size, refs, state = {}, {}, {}
    stack = [(root, False)]
    while stack:
        node, leaving = stack.pop()
        key = id(node)
        if leaving:
            size[key] = 1 + sum(size[id(c)] for c in children(node))
            state[key] = 2
            continue
        refs[key] = refs.get(key, 0) + 1
        st = state.get(key)
        if st == 2:
            continue
        if st == 1:
            raise InputError(_node_field(root, node), "a YAML alias refers to a value that "
                             "contains it (recursive data); write the values out")
        state[key] = 1
        stack.append((node, True))
        stack.extend((c, False) for c in children(node))
    total = size[id(root)]
    if total <= cap:
        return
    # name the field: follow the heaviest branch while it is over the cap, through mapping
    # keys and list items, and stop at the first node that aliases share
    path, node = "", root
    while True:
        if isinstance(node, yaml.MappingNode):
            items = [(f"{path}.{k.value}" if path else str(k.value), v) for k, v in node.value]
        elif isinstance(node, yaml.SequenceNode):
            items = [(f"{path}[{i}]", v) for i, v in enumerate(node.value)]
        else:
            break
        if not items:
            break
        label, child = max(items, key=lambda it: size[id(it[1])])
        if size[id(child)] <= cap or refs.get(id(child), 0) > 1:
            if refs.get(id(child), 0) > 1 and size[id(child)] * 2 > size[id(node)]:
                path = label
            break
        path, node = label, child
    aliases = any(n > 1 for n in refs.values())
    raise InputError(path or "spec", f"stands for {total:.3g} values"
                     + (" with its YAML aliases expanded" if aliases else "")
                     + f", more than the cap of {cap} (set CONEGRASP_MAX_VALUES to raise it)")


def _node_field(root, target) -> str:
    """Dotted field path of the first place ``target`` appears under ``root`` (YAML nodes)."""
    import yaml

    seen, stack = set(), [(root, "")]
    while stack:
        node, path = stack.pop()
        if node is target and path:
            return path
        if id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, yaml.MappingNode):
            stack.extend((v, f"{path}.{k.value}" if path else str(k.value)) for k, v in node.value)
        elif isinstance(node, yaml.SequenceNode):
            stack.extend((v, f"{path}[{i}]") for i, v in enumerate(node.value))
    return "spec"


def check_numbers(data, where: str = "") -> None:
    """Refuse numbers in disguise and numbers out of range anywhere in a parsed file.

    Walks the parsed tree (iteratively: no recursion limit). A string that
    reads as a number (``'1e5'``) outside the text keys, a boolean inside a
    list of numbers, a non-finite number or one above :data:`MAX_MAGNITUDE`
    raises :class:`InputError` naming its field (``contacts[1].position``) and
    the element (``[2]``).
    """
    stack = [(data, where, None, "")]          # value, field path, its key, index suffix
    while stack:
        x, path, key, idx = stack.pop()
        at = f" (element {idx})" if idx else ""
        if isinstance(x, dict):
            for k, v in x.items():
                stack.append((v, f"{path}{idx}.{k}" if path or idx else str(k), str(k), ""))
        elif isinstance(x, list):
            for i, v in enumerate(x):
                if isinstance(v, bool) and any(isinstance(w, (int, float)) and not
                                               isinstance(w, bool) for w in x):
                    raise InputError(path, f"must hold numbers, got {v!r} at element {idx}[{i}]")
                stack.append((v, path, key, f"{idx}[{i}]"))
        elif isinstance(x, bool) or x is None:
            continue
        elif isinstance(x, int):
            if abs(x) > MAX_MAGNITUDE:
                raise InputError(path, f"is too large{at}: |x| > {MAX_MAGNITUDE:g}")
        elif isinstance(x, float):
            if math.isnan(x):
                raise InputError(path, f"must be finite{at}, got NaN")
            if math.isinf(x):
                raise InputError(path, f"must be finite{at} (no inf; |x| <= {MAX_MAGNITUDE:g})")
            if abs(x) > MAX_MAGNITUDE:
                raise InputError(path, f"is too large{at}: |x| = {abs(x):.3g} > {MAX_MAGNITUDE:g}")
        elif isinstance(x, str) and key not in _TEXT_KEYS and _looks_numeric(x):
            raise InputError(path, f"must be a number{at}, got the string {x!r} (remove the quotes)")


def _looks_numeric(text: str) -> bool:
    try:
        float(text.strip())
    except ValueError:
        return False
    return True


def file_units(data) -> str:
    """The length unit a parsed grasp file declares (``units``), default :data:`DEFAULT_UNITS`."""
    from .surfaces.mesh import LENGTH_UNITS

    units = data.get("units", DEFAULT_UNITS) if isinstance(data, dict) else DEFAULT_UNITS
    if not isinstance(units, str) or units.strip().lower() not in LENGTH_UNITS:
        raise InputError("units", f"unknown length unit {units!r} (known: {', '.join(LENGTH_UNITS)})")
    return units.strip().lower()


def problem_from_dict(data, base_dir: Path | str = ".", default_name: str = "") -> UncertainGrasp:
    """Build an :class:`UncertainGrasp` from a parsed grasp file.

    The problem carries the file's length unit (``units``) and the repairs
    made to its object mesh (``mesh_repairs``, also noted on stderr).
    """
    base_dir = Path(base_dir)
    if not isinstance(data, dict):
        raise InputError("spec", "a grasp file must be a mapping with a 'contacts' list")
    unknown = set(data) - TOP_KEYS
    if unknown:
        raise InputError(sorted(map(str, unknown))[0],
                         f"unknown key (expected some of {', '.join(sorted(TOP_KEYS))})")
    check_numbers(data)
    units = file_units(data)
    items = data.get("contacts")
    if not isinstance(items, list) or not items:
        raise InputError("contacts", "must be a non-empty list of contacts")
    max_contacts = _cap("MAX_CONTACTS", MAX_CONTACTS)
    if len(items) > max_contacts:
        raise InputError("contacts", f"{len(items)} contacts, more than the cap of {max_contacts} "
                         "(set CONEGRASP_MAX_CONTACTS to raise it)")
    mesh = None
    if data.get("object") is not None:
        obj = data["object"]
        if not isinstance(obj, dict) or "mesh" not in obj:
            raise InputError("object", "must be a mapping with a 'mesh' path")
        from .surfaces.mesh import load_mesh_object

        if "grasp_units" in obj and str(obj["grasp_units"]).lower() != units:
            raise InputError("object.grasp_units", f"contradicts the file's units ({units}); "
                             "give the unit once, as the top-level 'units'")
        mesh = load_mesh_object({**obj, "grasp_units": units}, base_dir, where="object")
        for note in mesh.repairs:
            log.warning("conegrasp: note: object.mesh: %s", note)
    allow_singular = data.get("allow_singular", False)
    if not isinstance(allow_singular, bool):
        raise InputError("allow_singular", "must be true or false")
    contacts, surfaces = [], []
    for i, item in enumerate(items):
        where = f"contacts[{i}]"
        c, s = _contact_from_dict(item, where, mesh, units, index=i)
        contacts.append(c)
        surfaces.append(s)
    hint = data.get("rho_upper")
    if hint is not None:
        hint = as_scalar(hint, "rho_upper", minimum=0.0)
    name = data.get("name", default_name)
    if not isinstance(name, str):
        raise InputError("name", "must be a string")
    return UncertainGrasp(Grasp(tuple(contacts), name), tuple(surfaces), rho_upper_hint=hint,
                          name=name, allow_singular=allow_singular, units=units,
                          mesh_repairs=tuple(mesh.repairs) if mesh is not None else ())


def _contact_from_dict(item, where: str, mesh, units: str = DEFAULT_UNITS, index: int = 0):
    if not isinstance(item, dict):
        raise InputError(where, "must be a mapping with type, position, normal, ...")
    unknown = set(item) - CONTACT_KEYS
    if unknown:
        raise InputError(f"{where}.{sorted(map(str, unknown))[0]}",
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
    for key in ("mu", "mu_s"):
        if not ctype.has_friction and item.get(key, 0) != 0:
            raise InputError(f"{where}.{key}", f"an FPC contact is frictionless: {key} = "
                             f"{item[key]!r} would be ignored; remove it (or make the contact PCwF)")
    mu = as_scalar(item["mu"], f"{where}.mu", minimum=0.0) if "mu" in item else 0.0
    mu_s = as_scalar(item["mu_s"], f"{where}.mu_s", minimum=0.0) if "mu_s" in item else 0.0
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
    if surface is not None:
        surface.units = units
    name = item.get("name", f"C{index + 1}")
    if not isinstance(name, (str, int)) or isinstance(name, bool):
        raise InputError(f"{where}.name", "must be a string")
    c = Contact(ctype, position, normal, mu, mu_s, name=str(name), where=where)
    return c, surface
