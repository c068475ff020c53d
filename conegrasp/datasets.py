"""Grasp datasets: ACRONYM HDF5, generic pose tables (.npz / .csv), JSONL grasp specs.

Every reader returns a :class:`Dataset`: either *poses* of a parallel-jaw
gripper (N hand-frame 4×4 transforms in the object frame, with the object's
mesh) or *specs* (ordinary conegrasp grasp-file dicts, one per grasp, for
multi-finger grasps), plus the dataset's label columns.

ACRONYM (``.h5``/``.hdf5``)
    ``grasps/transforms`` (N, 4, 4) metres, object frame;
    ``grasps/qualities/flex/object_in_gripper`` (N,) the simulated success
    label (kept as column ``object_in_gripper``; every other (N,) array under
    ``grasps/qualities`` is kept too, named by its last path component);
    ``object/file`` the mesh path relative to a mesh root; ``object/scale``
    (multiplies the mesh coordinates); ``object/friction`` (μ).

Pose tables
    ``.npz``: ``transforms`` or ``poses`` (N, 4, 4); optional ``width`` (N,)
    (opening, i.e. twice the half-opening), ``label`` (N,) and any other (N,)
    numeric array (kept as label columns); optional scalars ``mesh`` (path),
    ``scale``, ``friction``.
    ``.csv`` with a header: either ``m00 … m33`` (the 16 entries row by row)
    or ``x, y, z, qw, qx, qy, qz`` (position and unit quaternion); optional
    ``width``, ``label`` and other numeric columns (labels).

JSONL (``.jsonl``)
    One grasp spec per line, the grasp-file schema of :mod:`conegrasp.io`
    (mesh paths relative to the JSONL file). A line may add ``label`` (a
    number, kept as column ``label``); blank lines and lines starting with
    ``#`` are skipped.

Bad rows
    A CSV row with a field that is not a number, and a JSONL line that is not
    a JSON object (malformed, a key given twice as the grasp-file reader
    refuses it, a label that is not a number), become grasps whose row is an
    error (:attr:`Dataset.row_errors`), like a pose that is not rigid; a bad
    header, a missing array or a file that cannot be read refuses the dataset.

Mesh paths
    A dataset's own mesh path (``object/file``, the ``.npz``'s ``mesh``, a JSONL
    spec's ``object.mesh``) must stay inside the mesh root (default: the dataset
    file's directory) unless ``allow_outside`` is given; every path is
    made absolute here, so that workers started in other directories read the
    same files.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import InputError

#: largest deviation of a pose's rotation block from orthonormal (‖RᵀR − I‖_max)
ROTATION_TOL = 1e-4


@dataclass
class Dataset:
    """Grasps of one object (poses) or a list of grasp specs.

    Attributes
    ----------
    source : Path
        The dataset file.
    kind : {"poses", "specs"}
    n : int
        Number of grasps.
    mesh_path : Path or None
        Object mesh (poses).
    mesh_scale : float
        Factor applied to the mesh coordinates.
    friction : float or None
        μ carried by the dataset.
    poses : (N, 4, 4) float or None
    widths : (N,) float or None
        Gripper opening per grasp (twice the pad half-opening).
    specs : list of dict or None
        Grasp-file dicts (specs).
    labels : dict of str → (N,) array
        Label columns (e.g. ``object_in_gripper``).
    base_dir : Path
        Directory relative paths in specs are resolved against.
    """

    source: Path
    kind: str
    n: int
    mesh_path: Path | None = None
    mesh_scale: float = 1.0
    friction: float | None = None
    poses: np.ndarray | None = None
    widths: np.ndarray | None = None
    specs: list | None = None
    labels: dict = field(default_factory=dict)
    base_dir: Path = Path(".")
    row_errors: dict = field(default_factory=dict)
    """Grasp index → why its row in the file is unusable (it is scored as an error row)."""


def read_dataset(path, mesh_root=None, mesh=None, allow_outside: bool = False) -> Dataset:
    """Read a dataset file, choosing the reader by suffix.

    Parameters
    ----------
    path : str or Path
        ``.h5``/``.hdf5`` (ACRONYM), ``.npz``, ``.csv`` or ``.jsonl``.
    mesh_root : str or Path, optional
        Directory the dataset's relative mesh path is taken from (default: the
        dataset file's directory).
    mesh : str or Path, optional
        Object mesh overriding the one the dataset names (pose datasets).
    allow_outside : bool
        Follow a dataset's mesh path that leads outside the mesh root (``..``,
        an absolute path, a symbolic link); refused by default.

    Raises
    ------
    InputError
        Naming ``dataset`` (or the offending key) for a missing, unreadable or
        malformed file.
    """
    p = Path(path)
    if not p.exists():
        raise InputError("dataset", f"file not found: {path}")
    if not p.is_file():
        raise InputError("dataset", f"{path} is not a regular file")
    p = p.resolve()
    if mesh_root is not None:
        mesh_root = Path(mesh_root).resolve()
        if not mesh_root.is_dir():
            raise InputError("mesh_root", f"not a directory: {mesh_root}")
    suffix = p.suffix.lower()
    if suffix in (".h5", ".hdf5"):
        ds = read_acronym(p, mesh_root, allow_outside)
    elif suffix == ".npz":
        ds = read_npz(p, mesh_root, allow_outside)
    elif suffix == ".csv":
        ds = read_csv(p)
    elif suffix == ".jsonl":
        return read_jsonl(p, mesh_root, allow_outside)
    else:
        raise InputError("dataset", f"unknown dataset format {suffix!r} "
                         "(expected .h5/.hdf5 ACRONYM, .npz, .csv or .jsonl)")
    if mesh is not None:
        ds.mesh_path = Path(mesh).resolve()
    if ds.mesh_path is None:
        raise InputError("mesh", f"{p.name} names no object mesh; give one with --mesh")
    if not ds.mesh_path.exists():
        raise InputError("mesh", f"mesh file not found: {ds.mesh_path}"
                         + ("" if mesh is not None else " (set --mesh-root)"))
    if ds.mesh_path.is_dir():
        raise InputError("mesh", f"{ds.mesh_path} is a directory, not a mesh file")
    if not ds.mesh_path.is_file():
        raise InputError("mesh", f"{ds.mesh_path} is not a regular file (a FIFO or a device?)")
    return ds


def _root(path: Path, mesh_root) -> Path:
    return path.parent if mesh_root is None else Path(mesh_root)


def _mesh_in_root(root: Path, rel, field_name: str, allow_outside: bool) -> Path:
    """``root / rel`` made absolute; refused when it leads outside ``root`` (unless allowed)."""
    if not isinstance(rel, str) or not rel.strip() or "\x00" in rel:
        raise InputError(field_name, f"must be a mesh path (a non-empty string), got {rel!r}")
    root = root.resolve()
    full = (root / rel).resolve()
    if not allow_outside and not full.is_relative_to(root):
        raise InputError(field_name, f"{rel!r} leads outside the mesh root {root} "
                         "(give --allow-outside to follow it)")
    return full


def check_poses(T, field_name: str = "grasps/transforms") -> np.ndarray:
    """(N, 4, 4) real poses, checked for type and shape (per-pose rigidity and finiteness
    are checked at scoring time so that one bad pose never stops a run)."""
    T = np.asarray(T)
    if T.dtype.kind not in "fiu":
        raise InputError(field_name, f"must be a real (N, 4, 4) array, got dtype {T.dtype} "
                         f"({'complex values' if T.dtype.kind == 'c' else 'not numbers'})")
    T = T.astype(float)
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise InputError(field_name, f"must have shape (N, 4, 4), got {T.shape}")
    return T


def pose_problem(T) -> str | None:
    """Why a 4×4 array is not a rigid transform (None when it is)."""
    T = np.asarray(T, float)
    if not np.all(np.isfinite(T)):
        return "pose has non-finite entries"
    if not np.allclose(T[3], [0, 0, 0, 1]):
        return "pose's last row is not [0, 0, 0, 1]"
    R = T[:3, :3]
    if np.max(np.abs(R.T @ R - np.eye(3))) > ROTATION_TOL or np.linalg.det(R) <= 0:
        return "pose's rotation block is not a rotation"
    return None


def _labels_of(arrays: dict, n: int, skip) -> dict:
    out = {}
    for key, val in arrays.items():
        if key in skip:
            continue
        a = np.asarray(val)
        if a.ndim == 1 and len(a) == n and (np.issubdtype(a.dtype, np.number) or a.dtype == bool):
            out[key] = a
    return out


def read_acronym(path, mesh_root=None, allow_outside: bool = False) -> Dataset:
    """Read an ACRONYM grasp file (HDF5, see the module docstring)."""
    import h5py

    path = Path(path)
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise InputError("dataset", f"cannot read {path.name} as HDF5: {exc}") from None
    try:
        with f:
            return _read_acronym(f, h5py, path, mesh_root, allow_outside)
    except (OSError, KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        if isinstance(exc, InputError):
            raise
        text = str(exc).splitlines()[0] if str(exc) else ""
        raise InputError("dataset", f"cannot read {path.name}: {exc.__class__.__name__}"
                         + (f": {text}" if text else "")) from None


def _h5_array(f, h5py, key: str):
    obj = f[key]
    if not isinstance(obj, h5py.Dataset):
        raise InputError(key, f"must be an array, got an HDF5 {obj.__class__.__name__.lower()}")
    return obj[()]


def _h5_scalar(f, h5py, key: str):
    a = np.asarray(_h5_array(f, h5py, key)).reshape(-1)
    if a.size != 1 or a.dtype.kind not in "fiu":
        raise InputError(key, f"must be one real number, got {a.size} of dtype {a.dtype}")
    return float(a[0])


def _read_acronym(f, h5py, path, mesh_root, allow_outside) -> Dataset:
    if "grasps/transforms" not in f:
        raise InputError("grasps/transforms", f"missing in {path.name}")
    T = check_poses(_h5_array(f, h5py, "grasps/transforms"))
    n = len(T)
    labels = {}
    if "grasps/qualities" in f:
        found = {}

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and obj.ndim == 1 and obj.shape[0] == n:
                found[name] = np.asarray(obj[()])

        f["grasps/qualities"].visititems(visit)
        short = [k.rsplit("/", 1)[-1] for k in found]
        for k, s in zip(found, short):
            name = s if short.count(s) == 1 else k.replace("/", "_")
            labels[name] = found[k]
    mesh_path = None
    if "object/file" in f:
        raw = _h5_array(f, h5py, "object/file")
        if isinstance(raw, np.ndarray):
            raw = raw.reshape(-1)[0] if raw.size == 1 else None
        rel = raw.decode("utf-8") if isinstance(raw, bytes) else raw
        mesh_path = _mesh_in_root(_root(path, mesh_root), rel, "object/file", allow_outside)
    scale = _h5_scalar(f, h5py, "object/scale") if "object/scale" in f else 1.0
    friction = _h5_scalar(f, h5py, "object/friction") if "object/friction" in f else None
    _check_scale_friction(scale, friction)
    return Dataset(path, "poses", n, mesh_path, scale, friction, T, None, None, labels, path.parent)


def _check_scale_friction(scale, friction, prefix: str = "object/"):
    """The dataset's mesh scale in [1/cap, cap] and friction in [0, cap], cap the largest
    number of a grasp file (:data:`conegrasp.validate.MAX_LENGTH`)."""
    from .validate import MAX_LENGTH

    if not (math.isfinite(scale) and 1.0 / MAX_LENGTH <= scale <= MAX_LENGTH):
        raise InputError(f"{prefix}scale", f"must be a number in [{1 / MAX_LENGTH:g}, "
                         f"{MAX_LENGTH:g}], got {scale!r}")
    check_friction(friction, f"{prefix}friction")


def check_friction(mu, field_name: str = "mu"):
    """A friction coefficient as grasp files take it: finite, >= 0 and at most the largest
    number of a grasp file (:data:`conegrasp.validate.MAX_LENGTH`); None passes."""
    from .validate import MAX_LENGTH

    if mu is None:
        return None
    if isinstance(mu, bool) or not isinstance(mu, (int, float, np.integer, np.floating)):
        raise InputError(field_name, f"must be a number, got {mu!r}")
    mu = float(mu)
    if not (math.isfinite(mu) and 0 <= mu <= MAX_LENGTH):
        raise InputError(field_name, f"must be a finite number in [0, {MAX_LENGTH:g}], got {mu!r}")
    return mu


def read_npz(path, mesh_root=None, allow_outside: bool = False) -> Dataset:
    """Read a ``.npz`` pose table (see the module docstring)."""
    path = Path(path)
    try:
        z = np.load(path, allow_pickle=False)
        arrays = {k: z[k] for k in z.files}
    except Exception as exc:  # numpy raises several kinds on bad files
        raise InputError("dataset", f"cannot read {path.name} as .npz: {exc.__class__.__name__}") from None
    key = "transforms" if "transforms" in arrays else "poses" if "poses" in arrays else None
    if key is None:
        raise InputError("transforms", f"{path.name} has no 'transforms' (or 'poses') array")
    T = check_poses(arrays[key], key)
    n = len(T)
    widths = _widths(arrays.get("width"), n)
    mesh_path = None
    if "mesh" in arrays:
        rel = arrays["mesh"].reshape(-1)
        rel = (None if rel.size != 1 or rel.dtype.kind not in "US" else
               rel[0].decode("utf-8", "replace") if rel.dtype.kind == "S" else str(rel[0]))
        mesh_path = _mesh_in_root(_root(path, mesh_root), rel, "mesh", allow_outside)

    def scalar(key):
        a = arrays[key].reshape(-1)
        if a.size != 1 or a.dtype.kind not in "fiu":
            raise InputError(key, f"must be one real number, got {a.size} of dtype {a.dtype}")
        return float(a[0])

    scale = scalar("scale") if "scale" in arrays else 1.0
    friction = scalar("friction") if "friction" in arrays else None
    _check_scale_friction(scale, friction, prefix="")
    labels = _labels_of(arrays, n, skip={key, "width", "mesh", "scale", "friction"})
    return Dataset(path, "poses", n, mesh_path, scale, friction, T, widths, None, labels, path.parent)


def _widths(w, n, row_errors: dict | None = None):
    """(n,) openings; a bad value refuses the file, or with ``row_errors`` marks its row."""
    from .validate import MAX_LENGTH

    if w is None:
        return None
    w = np.asarray(w)
    if w.dtype.kind not in "fiu":
        raise InputError("width", f"must be real numbers, got dtype {w.dtype}")
    w = w.astype(float).reshape(-1)
    if len(w) != n:
        raise InputError("width", f"must have one value per grasp ({n}), got {len(w)}")
    bad = ~(np.isfinite(w) & (w > 0) & (w <= MAX_LENGTH))
    if np.any(bad):
        if row_errors is None:
            raise InputError("width", f"must be positive numbers <= {MAX_LENGTH:g}")
        for i in np.flatnonzero(bad):
            row_errors.setdefault(int(i), f"width: row {i + 1}: must be a positive number "
                                  f"<= {MAX_LENGTH:g}, got {w[i]!r}")
    return w


MATRIX_COLUMNS = [f"m{i}{j}" for i in range(4) for j in range(4)]
QUAT_COLUMNS = ["x", "y", "z", "qw", "qx", "qy", "qz"]


def read_csv(path) -> Dataset:
    """Read a ``.csv`` pose table (see the module docstring)."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            rows = list(reader)
            header = reader.fieldnames or []
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError("dataset", f"cannot read {path.name}: {exc.__class__.__name__}") from None
    header = [h.strip() for h in header]
    rows = [{(k or "").strip(): v for k, v in r.items()} for r in rows]
    if not rows:
        raise InputError("dataset", f"{path.name} has no rows")

    row_errors: dict = {}

    def column(name, strict=False):
        """The column as floats; a bad entry refuses the column when ``strict`` (labels),
        else makes its row an error row (NaN in the array)."""
        vals = []
        for i, r in enumerate(rows):
            try:
                vals.append(float(r[name]))
            except (TypeError, ValueError):
                if strict:
                    raise InputError(f"{name}", f"row {i + 1}: not a number: "
                                     f"{r.get(name)!r}") from None
                row_errors.setdefault(i, f"{name}: row {i + 1}: not a number: {r.get(name)!r}")
                vals.append(math.nan)
        return np.array(vals)

    n = len(rows)
    if all(c in header for c in MATRIX_COLUMNS):
        T = np.stack([column(c) for c in MATRIX_COLUMNS], axis=1).reshape(n, 4, 4)
        used = set(MATRIX_COLUMNS)
    elif all(c in header for c in QUAT_COLUMNS):
        from scipy.spatial.transform import Rotation

        q = np.stack([column(c) for c in ("qx", "qy", "qz", "qw")], axis=1)
        norms = np.linalg.norm(q, axis=1)
        bad = ~(np.isfinite(norms) & (norms > 0))
        for i in np.flatnonzero(bad):
            row_errors.setdefault(int(i), f"qw: row {i + 1}: the quaternion is zero or not finite")
        q[bad] = [0.0, 0.0, 0.0, 1.0]
        T = np.tile(np.eye(4), (n, 1, 1))
        T[:, :3, :3] = Rotation.from_quat(q / np.where(bad, 1.0, norms)[:, None]).as_matrix()
        T[:, :3, 3] = np.stack([column(c) for c in "xyz"], axis=1)
        used = set(QUAT_COLUMNS)
    else:
        raise InputError("dataset", f"{path.name}: need columns m00..m33 or x,y,z,qw,qx,qy,qz")
    widths = _widths(column("width"), n, row_errors) if "width" in header else None
    labels = {}
    for c in header:
        if c in used or c == "width":
            continue
        try:
            labels[c] = column(c, strict=True)
        except InputError:
            continue  # a non-numeric column is not a label
    return Dataset(path, "poses", n, None, 1.0, None, T, widths, None, labels, path.parent,
                   row_errors)


def read_jsonl(path, mesh_root=None, allow_outside: bool = False) -> Dataset:
    """Read a JSONL list of grasp specs (see the module docstring).

    A spec's ``object.mesh`` (relative to the JSONL file) that leads outside ``mesh_root``
    (default: the JSONL file's directory) makes its row an error unless ``allow_outside``.
    """
    from .io import parse_text

    path = Path(path).resolve()
    root = path.parent if mesh_root is None else Path(mesh_root).resolve()
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError("dataset", f"cannot read {path.name}: {exc.__class__.__name__}") from None
    specs, labels, row_errors = [], [], {}
    for k, line in enumerate(lines):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        where = f"{path.name} line {k + 1}"
        d, lab = None, None
        try:   # the grasp-file reader's rules: no key twice, huge integers kept finite-checked
            d = parse_text(s, ".json", where)
            if not isinstance(d, dict):
                raise InputError("dataset", f"{where}: must be a JSON object (a grasp spec)")
            lab = d.pop("label", None)
            if lab is not None and (isinstance(lab, bool) or not isinstance(lab, (int, float))
                                    or not math.isfinite(lab)):
                lab = None
                raise InputError("label", f"{where}: must be a finite number")
            obj = d.get("object")
            if (not allow_outside and isinstance(obj, dict) and isinstance(obj.get("mesh"), str)
                    and not (path.parent / obj["mesh"]).resolve().is_relative_to(root)):
                raise InputError("object.mesh", f"{obj['mesh']!r} leads outside the mesh root "
                                 f"{root} (give --allow-outside to follow it)")
        except InputError as exc:   # malformed (field "spec"), a key twice, a bad label
            row_errors[len(specs)] = (
                f"dataset: {exc.reason}" if exc.field == "spec" else str(exc)
                if exc.field in ("dataset", "label") else f"{exc.field}: {where}: {exc.reason}")
            d = None
        labels.append(math.nan if lab is None else float(lab))
        specs.append(d)
    if not specs:
        raise InputError("dataset", f"{path.name} holds no grasp specs")
    lab = {"label": np.array(labels)} if any(not math.isnan(x) for x in labels) else {}
    return Dataset(path, "specs", len(specs), specs=specs, labels=lab, base_dir=path.parent,
                   row_errors=row_errors)


def select(n: int, limit=None, sample=None, seed=0) -> np.ndarray:
    """Indices of the grasps to score: all, the first ``limit`` or a seeded random ``sample``.

    Returns
    -------
    (k,) int
        Sorted indices into the dataset.
    """
    if limit is not None and sample is not None:
        raise InputError("sample", "give --limit or --sample, not both")
    if limit is not None:
        if int(limit) != limit or limit < 0:
            raise InputError("limit", "must be a non-negative integer")
        return np.arange(min(int(limit), n))
    if sample is not None:
        if int(sample) != sample or sample < 0:
            raise InputError("sample", "must be a non-negative integer")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError("seed", f"must be an integer >= 0, got {seed!r}")
        rng = np.random.default_rng(seed)
        return np.sort(rng.choice(n, size=min(int(sample), n), replace=False))
    return np.arange(n)
