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
"""

from __future__ import annotations

import csv
import json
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


def read_dataset(path, mesh_root=None, mesh=None) -> Dataset:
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

    Raises
    ------
    InputError
        Naming ``dataset`` (or the offending key) for a missing, unreadable or
        malformed file.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError("dataset", f"file not found: {path}")
    suffix = p.suffix.lower()
    if suffix in (".h5", ".hdf5"):
        ds = read_acronym(p, mesh_root)
    elif suffix == ".npz":
        ds = read_npz(p, mesh_root)
    elif suffix == ".csv":
        ds = read_csv(p)
    elif suffix == ".jsonl":
        return read_jsonl(p)
    else:
        raise InputError("dataset", f"unknown dataset format {suffix!r} "
                         "(expected .h5/.hdf5 ACRONYM, .npz, .csv or .jsonl)")
    if mesh is not None:
        ds.mesh_path = Path(mesh)
    if ds.mesh_path is None:
        raise InputError("mesh", f"{p.name} names no object mesh; give one with --mesh")
    if not ds.mesh_path.is_file():
        raise InputError("mesh", f"mesh file not found: {ds.mesh_path}"
                         + ("" if mesh is not None else " (set --mesh-root)"))
    return ds


def _root(path: Path, mesh_root) -> Path:
    return path.parent if mesh_root is None else Path(mesh_root)


def check_poses(T, field_name: str = "grasps/transforms") -> np.ndarray:
    """(N, 4, 4) float poses, checked for shape and finiteness (per-pose rigidity is
    checked at scoring time so that one bad pose never stops a run)."""
    T = np.asarray(T, dtype=float)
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


def read_acronym(path, mesh_root=None) -> Dataset:
    """Read an ACRONYM grasp file (HDF5, see the module docstring)."""
    import h5py

    path = Path(path)
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise InputError("dataset", f"cannot read {path.name} as HDF5: {exc}") from None
    with f:
        if "grasps/transforms" not in f:
            raise InputError("grasps/transforms", f"missing in {path.name}")
        T = check_poses(f["grasps/transforms"][()])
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
            raw = f["object/file"][()]
            if isinstance(raw, np.ndarray):
                raw = raw.reshape(-1)[0]
            rel = raw.decode("utf-8") if isinstance(raw, bytes) else str(raw)
            mesh_path = _root(path, mesh_root) / rel
        scale = float(np.asarray(f["object/scale"][()]).reshape(-1)[0]) if "object/scale" in f else 1.0
        friction = (float(np.asarray(f["object/friction"][()]).reshape(-1)[0])
                    if "object/friction" in f else None)
    _check_scale_friction(scale, friction)
    return Dataset(path, "poses", n, mesh_path, scale, friction, T, None, None, labels, path.parent)


def _check_scale_friction(scale, friction):
    if not (math.isfinite(scale) and scale > 0):
        raise InputError("object/scale", f"must be a positive number, got {scale!r}")
    if friction is not None and not (math.isfinite(friction) and friction >= 0):
        raise InputError("object/friction", f"must be a number >= 0, got {friction!r}")


def read_npz(path, mesh_root=None) -> Dataset:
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
        mesh_path = _root(path, mesh_root) / str(arrays["mesh"].reshape(-1)[0])
    scale = float(arrays["scale"].reshape(-1)[0]) if "scale" in arrays else 1.0
    friction = float(arrays["friction"].reshape(-1)[0]) if "friction" in arrays else None
    _check_scale_friction(scale, friction)
    labels = _labels_of(arrays, n, skip={key, "width", "mesh", "scale", "friction"})
    return Dataset(path, "poses", n, mesh_path, scale, friction, T, widths, None, labels, path.parent)


def _widths(w, n):
    if w is None:
        return None
    w = np.asarray(w, float).reshape(-1)
    if len(w) != n:
        raise InputError("width", f"must have one value per grasp ({n}), got {len(w)}")
    if not np.all(np.isfinite(w) & (w > 0)):
        raise InputError("width", "must be positive numbers")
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

    def column(name):
        vals = []
        for i, r in enumerate(rows):
            try:
                vals.append(float(r[name]))
            except (TypeError, ValueError):
                raise InputError(f"{name}", f"row {i + 1}: not a number: {r.get(name)!r}") from None
        return np.array(vals)

    n = len(rows)
    if all(c in header for c in MATRIX_COLUMNS):
        T = np.stack([column(c) for c in MATRIX_COLUMNS], axis=1).reshape(n, 4, 4)
        used = set(MATRIX_COLUMNS)
    elif all(c in header for c in QUAT_COLUMNS):
        from scipy.spatial.transform import Rotation

        q = np.stack([column(c) for c in ("qx", "qy", "qz", "qw")], axis=1)
        norms = np.linalg.norm(q, axis=1)
        if not np.all(norms > 0):
            raise InputError("qw", "a quaternion is zero")
        T = np.tile(np.eye(4), (n, 1, 1))
        T[:, :3, :3] = Rotation.from_quat(q / norms[:, None]).as_matrix()
        T[:, :3, 3] = np.stack([column(c) for c in "xyz"], axis=1)
        used = set(QUAT_COLUMNS)
    else:
        raise InputError("dataset", f"{path.name}: need columns m00..m33 or x,y,z,qw,qx,qy,qz")
    widths = _widths(column("width"), n) if "width" in header else None
    labels = {}
    for c in header:
        if c in used or c == "width":
            continue
        try:
            labels[c] = column(c)
        except InputError:
            continue  # a non-numeric column is not a label
    return Dataset(path, "poses", n, None, 1.0, None, T, widths, None, labels, path.parent)


def read_jsonl(path) -> Dataset:
    """Read a JSONL list of grasp specs (see the module docstring)."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError("dataset", f"cannot read {path.name}: {exc.__class__.__name__}") from None
    specs, labels = [], []
    for k, line in enumerate(lines):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        try:
            d = json.loads(s)
        except json.JSONDecodeError as exc:
            raise InputError("dataset", f"{path.name} line {k + 1}: malformed JSON: {exc.msg}") from None
        if not isinstance(d, dict):
            raise InputError("dataset", f"{path.name} line {k + 1}: must be a JSON object (a grasp spec)")
        lab = d.pop("label", None)
        if lab is not None and not isinstance(lab, (int, float, bool)):
            raise InputError("label", f"{path.name} line {k + 1}: must be a number")
        labels.append(math.nan if lab is None else float(lab))
        specs.append(d)
    if not specs:
        raise InputError("dataset", f"{path.name} holds no grasp specs")
    lab = {"label": np.array(labels)} if any(not math.isnan(x) for x in labels) else {}
    return Dataset(path, "specs", len(specs), specs=specs, labels=lab, base_dir=path.parent)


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
        rng = np.random.default_rng(seed)
        return np.sort(rng.choice(n, size=min(int(sample), n), replace=False))
    return np.arange(n)
