"""Where the batch's rows are kept: a directory of Parquet part files (:class:`ResultStore`),
one writer at a time (:class:`OutputLock`), every part read back whole (:func:`read_part`),
all rows read by :func:`read_results`; ``_batch.json`` records the options and the identity
of the dataset and mesh (see :mod:`conegrasp.batch`)."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import logging
import re
import uuid
from pathlib import Path

import numpy as np

from .errors import ConegraspError, InputError
from .numerics import say

META_FILE = "_batch.json"
LOCK_FILE = "_batch.lock"

#: part file names: run id, chunk counter, the first 16 hex digits of the SHA-256 of the bytes
_PART_NAME = re.compile(r"^part-[0-9a-f]{8}-\d{6}(?:-([0-9a-f]{16}))?\.parquet$")

#: schema metadata key of a part rewritten from another (``retry_errors``, ``repair``): the
#: other part's name, removed once this one is in place (also on a rerun after a kill)
_SUPERSEDES = b"conegrasp.supersedes"

log = logging.getLogger(__name__)


def error_text(exc: BaseException) -> str:
    """One line for an exception: the first line of a conegrasp error, else the exception's
    class and the first line of its message (a row's ``error``, a refused run's message)."""
    if isinstance(exc, ConegraspError):
        return str(exc).splitlines()[0]
    text = str(exc).splitlines()[0] if str(exc) else ""
    return f"{exc.__class__.__name__}: {text}" if text else exc.__class__.__name__


def schema(labels: dict, kind: str, has_width: bool):
    """The Arrow schema of a run's rows: the score columns, ``pose`` (and ``width``) for a
    pose dataset, and the dataset's label columns."""
    import pyarrow as pa

    f64, vec = pa.float64(), pa.list_(pa.list_(pa.float64()))
    fields = [("grasp", pa.int64()), ("status", pa.string()), ("error", pa.string()),
              ("time", f64), ("contact_positions", vec), ("contact_normals", vec),
              ("contact_faces", pa.list_(pa.int64())), ("force_closure", pa.bool_()),
              ("zeta0", f64), ("mu_min", f64), ("rho_s", f64), ("rho_s_upper_certified", f64),
              ("rho_s_status", pa.string()), ("rho_s_evaluations", pa.int64()),
              ("rho_s_certified", f64), ("rho_s_bracket_ratio", f64),
              ("rho_s_certificate", pa.string()), ("time_certificate", f64),
              ("time_zeta0", f64), ("time_mu_min", f64), ("time_rho_s", f64),
              ("quality_normalized", f64), ("quality_length", f64), ("rho_s_rel", f64),
              ("rank_score", f64), ("push_ratio", f64), ("pad_contact_fraction", pa.list_(f64)),
              ("pad_edge_contact", pa.list_(pa.bool_())), ("gravity", f64),
              ("gravity_direction", pa.list_(f64)), ("time_gravity", f64)]
    if kind == "poses":
        fields.append(("pose", pa.list_(f64)))
        if has_width:
            fields.append(("width", f64))
    for name, arr in labels.items():
        a = np.asarray(arr)
        t = pa.bool_() if a.dtype == bool else pa.int64() if np.issubdtype(a.dtype, np.integer) else f64
        fields.append((name, t))
    return pa.schema(fields)


def file_identity(path) -> dict:
    """Size and SHA-256 of a file's bytes (``_batch.json``: a rerun after the dataset or its
    mesh changed is refused)."""
    h = hashlib.sha256()
    size = 0
    try:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
                size += len(block)
    except OSError as exc:
        raise InputError("dataset", f"cannot read {Path(path).name}: {os_reason(exc)}") from None
    return {"size": size, "sha256": h.hexdigest()}


def os_reason(exc: BaseException) -> str:
    """One line for an OSError (``No space left on device``) or any other exception."""
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror
    return error_text(exc)


#: keys of ``_batch.json`` that identify the input files; an output written before they were
#: recorded is not refused for lacking them
_IDENTITY_KEYS = ("dataset_identity", "mesh_identity")


class OutputLock:
    """``_batch.lock`` in a result directory: one writer at a time.

    An advisory ``flock`` on the file (the system releases it when the holding process
    ends, however it ends), with the holder's PID and host written in it for the message
    of a refused second run. A lock file of a dead process is simply taken over.
    """

    def __init__(self, directory):
        self.path = Path(directory) / LOCK_FILE
        self.fd = None

    def acquire(self, wait: bool = False) -> "OutputLock":
        """Take the lock; held by another process: :class:`InputError` naming it, or with
        ``wait`` block until it is released."""
        import fcntl
        import socket

        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise InputError("out", f"cannot create the lock {self.path}: "
                                 f"{os_reason(exc)}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
            except BlockingIOError:
                holder = os.read(fd, 200).decode("utf-8", "replace").split()
                os.close(fd)
                who = f"process {holder[0]}" if holder else "another process"
                if len(holder) > 1 and holder[1] != socket.gethostname():
                    who += f" on {holder[1]}"
                raise InputError("out", f"{self.path} is held by {who} (another batch is writing "
                                 "to this output); wait for it to finish or use another --out") from None
            except OSError as exc:   # a file system without flock
                os.close(fd)
                raise InputError("out", f"cannot lock {self.path}: {os_reason(exc)}") from None
            # a holder that released the lock unlinks the file: make sure ours is the live one
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()} {socket.gethostname()}\n".encode())
        self.fd = fd
        return self

    def release(self) -> None:
        if self.fd is None:
            return
        with contextlib.suppress(OSError):
            os.unlink(self.path)
        os.close(self.fd)
        self.fd = None


class DamagedPart(Exception):
    """A part file that does not read back whole (``reason`` says how)."""

    def __init__(self, path, reason: str):
        self.path, self.reason = Path(path), reason
        super().__init__(f"{self.path.name}: {reason}")


def read_part(path, columns=None):
    """One part file as a :class:`pyarrow.Table`, checked whole.

    The bytes must match the SHA-256 prefix in the name (older parts carry none), the
    table must decode and hold the ``grasp`` and ``status`` columns. ``columns`` (say
    ``["grasp", "status"]``) decodes only those of a part whose name carries a checksum:
    its bytes are the ones read back whole when it was written; an older part is decoded
    whole all the same.

    Raises
    ------
    DamagedPart
    """
    import pyarrow.parquet as pq

    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise DamagedPart(path, f"unreadable: {os_reason(exc)}") from None
    if not data:
        raise DamagedPart(path, "empty file")
    m = _PART_NAME.match(path.name)
    hashed = bool(m and m.group(1))
    if hashed and hashlib.sha256(data).hexdigest()[:16] != m.group(1):
        raise DamagedPart(path, "its bytes do not match the checksum in its name "
                          "(truncated or changed after it was written)")
    try:
        import pyarrow as pa

        table = pq.read_table(pa.BufferReader(data), columns=columns if hashed else None)
    except Exception as exc:  # pyarrow raises ArrowInvalid, OSError, ... on damaged files
        raise DamagedPart(path, f"does not decode ({error_text(exc)})") from None
    if "grasp" not in table.column_names or "status" not in table.column_names:
        raise DamagedPart(path, "has no grasp/status columns")
    return table


def _load_parts(directory, columns=None):
    """(tables by path, damaged parts, superseded paths) of a result directory; a part that
    a readable rewrite supersedes is left out of the tables."""
    tables, damaged = {}, []
    for f in sorted(Path(directory).glob("part-*.parquet")):
        try:
            tables[f] = read_part(f, columns)
        except DamagedPart as exc:
            damaged.append(exc)
    superseded = set()
    for t in tables.values():
        old = (t.schema.metadata or {}).get(_SUPERSEDES)
        if old is not None:
            superseded.add(Path(directory) / old.decode())
    for f in superseded:
        tables.pop(f, None)
    damaged = [d for d in damaged if d.path not in superseded]
    return tables, damaged, superseded


class ResultStore:
    """A directory of Parquet part files, one per finished chunk (see the module docstring).

    Creating it takes the output's lock (:class:`OutputLock`); :meth:`close` releases it.
    """

    def __init__(self, out, meta: dict, schema, wait: bool = False):
        self.dir = Path(out)
        self.schema = schema
        self.lock = None
        if self.dir.exists() and not self.dir.is_dir():
            raise InputError("out", f"{out} exists and is not a batch result directory")
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError("out", f"cannot create {out}: {os_reason(exc)}") from None
        if wait and (self.dir / LOCK_FILE).exists():
            say(log, f"batch: waiting for the lock {self.dir / LOCK_FILE}")
        self.lock = OutputLock(self.dir).acquire(wait=wait)
        try:
            self._open(out, meta)
        except BaseException:
            self.close()
            raise
        self.run = uuid.uuid4().hex[:8]
        self.count = 0
        self.tables: dict = {}

    def _open(self, out, meta: dict) -> None:
        mpath = self.dir / META_FILE
        try:
            if mpath.exists():
                try:
                    old = json.loads(mpath.read_text())
                    if not isinstance(old, dict):
                        raise ValueError
                except (UnicodeDecodeError, ValueError):
                    raise InputError("out", f"{mpath} is unreadable; use another --out") from None
                keys = {k for k in set(old) | set(meta)
                        if not (k in _IDENTITY_KEYS and k not in old)}
                diff = sorted(k for k in keys if old.get(k) != meta.get(k))
                changed = [k for k in diff if k in _IDENTITY_KEYS]
                if changed and len(changed) == len(diff):
                    what = " and ".join(k.split("_")[0] for k in changed)
                    raise InputError("out", f"the {what} changed since {out} was started (size or "
                                     "SHA-256 differ from _batch.json); use another --out or "
                                     "remove it")
                if diff:
                    raise InputError("out", f"{out} holds results of another run (differs in "
                                     f"{', '.join(diff)}); use another --out or remove it")
            else:
                if list(self.dir.glob("part-*.parquet")):
                    raise InputError("out", f"{out} holds part files but no {META_FILE}")
                tmp = self.dir / f".{META_FILE}.tmp"
                tmp.write_text(json.dumps(meta, indent=2, sort_keys=True))
                os.replace(tmp, mpath)
            for stale in self.dir.glob(".part-*.tmp"):   # a killed run's (we hold the lock)
                stale.unlink()
        except OSError as exc:
            raise InputError("out", f"cannot use {out}: {os_reason(exc)}") from None

    def close(self) -> None:
        """Release the output's lock."""
        if self.lock is not None:
            self.lock.release()
            self.lock = None

    def scan(self, *, repair: bool = False) -> int:
        """Read every part back whole; returns the number of damaged parts set aside.

        A damaged part is refused (naming it) unless ``repair``: then it is renamed
        ``.damaged-<name>`` (kept for inspection, read by nothing) and its grasps count as
        not done. A part left behind by an interrupted rewrite is removed. Grasps with rows
        in two parts are refused, or with ``repair`` kept in the first part only.
        """
        tables, damaged, superseded = _load_parts(self.dir, ["grasp", "status"])
        try:
            for f in superseded:   # the rewrite is in place: finish it
                if f.exists():
                    f.unlink()
            if damaged and not repair:
                more = f" (and {len(damaged) - 1} more)" if len(damaged) > 1 else ""
                raise InputError("out", f"damaged part file {damaged[0]}{more}; its grasps are "
                                 "not counted as done: rerun with --repair to rescore them")
            for d in damaged:
                os.replace(d.path, d.path.with_name(f".damaged-{d.path.name}"))
                log.warning("batch: note: set aside the damaged part file %s as .damaged-%s (%s); "
                            "its grasps are scored again", d.path.name, d.path.name, d.reason)
            seen: dict = {}
            for f, t in list(tables.items()):
                dup = [g for g in t.column("grasp").to_pylist() if g in seen]
                if dup and not repair:
                    raise InputError("out", f"grasp {dup[0]} has rows in {seen[dup[0]].name} and "
                                     f"{f.name}; rerun with --repair to keep one of them")
                if dup:
                    tables[f] = self._rewrite_without(f, set(dup))
                for g in t.column("grasp").to_pylist():
                    seen.setdefault(g, f)
        except OSError as exc:
            raise InputError("out", f"cannot repair {self.dir}: {os_reason(exc)}") from None
        self.tables = {f: t for f, t in tables.items() if t is not None}
        return len(damaged)

    def done(self) -> set:
        """Grasp ids that already have a row (after :meth:`scan`)."""
        out = set()
        for t in self.tables.values():
            out.update(t.column("grasp").to_pylist())
        return out

    def drop_errors(self, ids) -> int:
        """Remove the error rows of grasps ``ids`` (``retry_errors``) so that they are scored
        again; returns how many. Each part is rewritten without them before the old one is
        removed, so that a kill at any point loses no other row and duplicates none."""
        ids = set(int(i) for i in ids)
        dropped = 0
        for f, t in list(self.tables.items()):
            err = [g for g, st in zip(t.column("grasp").to_pylist(), t.column("status").to_pylist())
                   if st == "error" and g in ids]
            if not err:
                continue
            dropped += len(err)
            self.tables[f] = self._rewrite_without(f, set(err))
            if self.tables[f] is None:
                del self.tables[f]
        return dropped

    def _rewrite_without(self, path: Path, ids: set):
        """The part at ``path`` rewritten without the rows of ``ids`` (its grasp and status
        columns returned; None when no row is left)."""
        import pyarrow as pa

        table = read_part(path)
        keep = pa.array([g not in ids for g in table.column("grasp").to_pylist()])
        rest = table.filter(keep)
        new = None
        if rest.num_rows:
            meta = dict(rest.schema.metadata or {})
            meta[_SUPERSEDES] = path.name.encode()
            new = self._write_table(rest.replace_schema_metadata(meta))
        try:
            path.unlink()
        except OSError as exc:
            raise InputError("out", f"cannot remove {path.name}: {os_reason(exc)}") from None
        return None if new is None else read_part(new, ["grasp", "status"])

    def write(self, rows: list[dict]) -> Path:
        """Write one chunk's rows atomically (temporary file, read back whole, then rename)."""
        import pyarrow as pa

        return self._write_table(pa.Table.from_pylist(rows, schema=self.schema))

    def _write_table(self, table) -> Path:
        import pyarrow.parquet as pq

        stem = f"part-{self.run}-{self.count:06d}"
        self.count += 1
        tmp = self.dir / f".{stem}.parquet.tmp"
        try:
            pq.write_table(table, tmp)
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
                data = fh.read()
            try:
                back = read_part(tmp)
            except DamagedPart as exc:
                raise InputError("out", f"{stem}: the part file just written does not read back "
                                 f"({exc.reason}); the rows written before are kept") from None
            if (back.column_names != table.column_names or any(
                    back.column(c).to_pylist() != table.column(c).to_pylist()
                    for c in ("grasp", "status", "error"))):
                raise InputError("out", f"{stem}: the part file just written reads back other "
                                 "rows; the rows written before are kept")
            final = self.dir / f"{stem}-{hashlib.sha256(data).hexdigest()[:16]}.parquet"
            os.replace(tmp, final)
        except OSError as exc:
            with contextlib.suppress(OSError):
                tmp.unlink()
            raise InputError("out", f"cannot write a part file in {self.dir}: {os_reason(exc)} "
                             "(the rows written before are kept; rerun to resume)") from None
        except BaseException:
            with contextlib.suppress(OSError):
                tmp.unlink()
            raise
        return final


def read_results(out, *, as_pandas: bool = False):
    """All rows of a batch result directory as a :class:`pyarrow.Table`, sorted by ``grasp``
    (``as_pandas=True``: a :class:`pandas.DataFrame`, with the ``[batch]`` extra).

    Every part is checked whole (:func:`read_part`); a damaged one raises
    :class:`InputError` naming it.
    """
    if as_pandas:
        try:
            import pandas  # noqa: F401
        except ImportError:
            raise InputError("as_pandas", 'needs pandas: pip install "conegrasp[batch]"') from None
        return read_results(out).to_pandas()
    import pyarrow as pa

    p = Path(out)
    if not p.is_dir():
        raise InputError("out", f"no batch results at {out}")
    tables, damaged, _ = _load_parts(p)
    if damaged:
        raise InputError("out", f"damaged part file {damaged[0]}; rerun the batch with --repair "
                         "to rescore its grasps")
    if not tables:
        return pa.table({"grasp": pa.array([], pa.int64())})
    return pa.concat_tables(list(tables.values())).sort_by("grasp")
