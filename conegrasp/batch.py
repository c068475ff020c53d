"""Score grasp datasets at scale: one Parquet row per grasp, on a laptop or a Dask cluster.

:func:`batch` reads a dataset (:mod:`conegrasp.datasets`), closes the gripper
at every pose (:func:`conegrasp.gripper.close_fingers`), turns the two
contacts into a conegrasp grasp on the object mesh and computes, per grasp,

``zeta0``
    ζ*(0): the nominal grasp's fixed-contact ζ* (minus the exact-cone
    Ferrari–Canny quality; < 0 means force-closure), by the certified oracle.
``mu_min``
    The smallest friction coefficient at which the nominal grasp is
    force-closure, μ_ref/κ_crit (μ_ref the largest nominal μ0; κ_crit by
    :func:`conegrasp.problem2.critical_kappa`, extended below κ = 1 by
    scaling the friction up). For two soft contacts the candidate
    max_i tan θ_i (θ_i the angle between contact i's normal and the line to
    the other contact) is tried first and accepted only when the oracle
    certifies force-closure just above it and none just below it.
``rho_s``
    ρ^S(κ = 1) by :func:`conegrasp.problem2.solve_problem2` (secant root,
    ρ^U grown from 1% of the object's diagonal by
    :func:`~conegrasp.problem2.growing_problem2`) with the
    contacts sliding on the mesh, with ``rho_s_upper_certified`` (the
    smallest radius with a verified not-force-closure witness; inf when no
    witness was found) and ``rho_s_status``.

A grasp whose fingers miss (a finger starting inside the object, or closing
on nothing) gets ``status = "miss"`` and the reason in ``error``; any other
failure of one grasp gets ``status = "error"``. Nothing a single grasp does
stops the run.

Execution
    Grasps are cut into chunks and scored by :func:`~conegrasp.batch_score.score_chunk` on a
    ``dask.distributed`` cluster: a LocalCluster with one single-threaded
    worker process per core by default, or an existing scheduler. Each
    worker loads the object mesh once (a per-process cache). ``workers=0``
    scores in the calling process (no Dask).

Output (``out``, e.g. ``results.parquet``; :mod:`conegrasp.batch_store`)
    A directory of Parquet part files, read whole by
    ``pyarrow.parquet.read_table(out)`` (or pandas/dask ``read_parquet``).
    Each finished chunk is written to a hidden temporary file and renamed,
    so a killed run loses no finished row and never leaves a partial part;
    a rerun with the same ``out`` scores only the grasps that have no row
    yet. ``_batch.json`` records the options and the identity of the dataset
    and mesh (size and SHA-256 of their bytes); a rerun with other options, or
    after the dataset or mesh changed, is refused rather than mixed into the
    same table.

One writer, whole parts
    A run holds ``_batch.lock`` in ``out`` (an advisory ``flock``, released by
    the system when the process dies, with the holder's PID in the file): a
    second run on the same ``out`` is refused, naming the lock and that PID; a
    lock file left by a dead process is taken over. Each part file's name
    carries the SHA-256 of its bytes, and every part is read back whole right
    after it is written and on every rerun: a truncated, emptied or bit-flipped
    part is reported by name and its grasps are not counted as done
    (``repair=True`` sets it aside as ``.damaged-<name>`` and rescores them).
    ``retry_errors=True`` rescores the grasps whose earlier rows are errors.

Failures
    Unusable input, an output that cannot be created or written, a cluster that
    does not start: :class:`~conegrasp.errors.InputError` naming the field
    (the command line: one line, exit 2); rows already written are kept.
    Solver output meant for a terminal is sent to stderr while grasps are
    scored, so stdout carries only the results.

Lengths (positions, ρ^S, ε_ρ) are in the dataset's unit (metres for
ACRONYM); ζ* is computed in that unit too.

This module reads the dataset, schedules the chunks and stores the rows; the scores of one
grasp are :mod:`conegrasp.batch_score`'s, the dataset variants of Algorithms 2 and 3 they use
:mod:`conegrasp.problem2.dataset`'s.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .batch_score import (ALL_SCORES, DEFAULT_EPS_RHO_REL_BRACKET, DEFAULT_RHO_CAP_REL,
                          DEFAULT_RHO_START_REL, SCORES, ObjectMesh, ScoreOptions, empty_row,
                          load_object, score_chunk, score_problem, warm_worker)
from .batch_store import (LOCK_FILE, META_FILE, DamagedPart, OutputLock, ResultStore,
                          error_text, file_identity, read_part, read_results, schema)
from .errors import ConegraspError, InputError
from .numerics import RateProgress, stdout_to_stderr
from .options import same_value

log = logging.getLogger(__name__)

__all__ = ["batch", "BatchResult", "read_results", "read_part", "ScoreOptions", "score_problem",
           "score_chunk", "load_object", "ObjectMesh", "OutputLock", "DamagedPart",
           "ResultStore", "SCORES", "ALL_SCORES", "DEFAULT_RHO_START_REL",
           "DEFAULT_EPS_RHO_REL_BRACKET", "DEFAULT_RHO_CAP_REL", "META_FILE", "LOCK_FILE"]

#: the dataset variants of Algorithms 2 and 3, in :mod:`conegrasp.problem2.dataset` (loaded on
#: first use: importing this module loads numpy and the errors only)
_PROBLEM2_NAMES = ("growing_problem2", "minimum_friction", "two_contact_mu_hint", "PROBE_STARTS",
                   "MU_MIN_REL_TOL", "MU_MIN_MAX_SCALE")


def __getattr__(name: str):
    if name in _PROBLEM2_NAMES:
        from .problem2 import dataset

        return getattr(dataset, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass
class BatchResult:
    """Summary of a :func:`batch` run.

    Attributes
    ----------
    out : Path
    selected : int
        Grasps selected (``limit``/``sample`` applied).
    skipped : int
        Of those, already in ``out`` from an earlier run.
    scored, misses, errors : int
        Rows written by this run, by status.
    time : float
        Wall-clock seconds of this run (cluster start included).
    rate : float
        Rows per second of this run.
    workers : int
    startup : float
        Seconds spent starting or connecting to the cluster.
    scoring : float
        Seconds from sending the first chunk to writing the last one's rows: the scoring
        alone, without reading the dataset, starting the cluster or shutting it down.
    damaged : int
        Damaged part files set aside (``repair``); their grasps are scored again.
    retried : int
        Error rows of earlier runs removed to be scored again (``retry_errors``).
    mesh_notes : list of str
        The object mesh's repairs and self-crossing note (:func:`load_object`), also
        logged once as warnings of this module's logger (``conegrasp`` prints them on
        stderr).
    """

    out: Path
    selected: int
    skipped: int
    scored: int = 0
    misses: int = 0
    errors: int = 0
    time: float = 0.0
    rate: float = 0.0
    workers: int = 0
    startup: float = 0.0
    scoring: float = 0.0
    damaged: int = 0
    retried: int = 0
    mesh_notes: list = field(default_factory=list)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["out"] = str(self.out)
        return d


# ---------------------------------------------------------------------------
# progress
# ---------------------------------------------------------------------------

# ---------------------------------------------------------------------------
# driver
# ---------------------------------------------------------------------------

def _parse_scores(scores) -> tuple:
    if isinstance(scores, str):
        scores = [s.strip() for s in scores.split(",") if s.strip()]
    scores = tuple(scores)
    if not scores:
        raise InputError("scores", f"give at least one of {', '.join(ALL_SCORES)}")
    for s in scores:
        if s not in ALL_SCORES:
            raise InputError("scores", f"unknown score {s!r} (expected some of "
                             f"{', '.join(ALL_SCORES)})")
    return tuple(s for s in ALL_SCORES if s in scores)


def _positive_or_none(v, name):
    from .validate import MAX_LENGTH

    if v is None:
        return None
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise InputError(name, "must be a number") from None
    if not (math.isfinite(v) and 0 < v <= MAX_LENGTH):
        raise InputError(name, f"must be a positive number <= {MAX_LENGTH:g}, got {v:g}")
    return v


def _check_gripper(grip):
    """The gripper's lengths within the grasp-file bound (:data:`conegrasp.validate.MAX_LENGTH`)."""
    from .validate import MAX_LENGTH

    for key in ("half_opening", "depth", "pad_radius"):
        v = float(getattr(grip, key))
        if abs(v) > MAX_LENGTH:
            raise InputError(f"gripper.{key}", f"must be at most {MAX_LENGTH:g} in size, got {v:g}")
    return grip


#: the keywords of :func:`batch` that :class:`ScoreOptions` holds, with batch's defaults
_SCORE_KEYWORDS = {"scores": SCORES, "contact": "SFCe", "mu": None, "gripper": "franka",
                   "eps_rho": None, "rho_upper": None, "normals": "faces", "certify_time": 2.0,
                   "certify_budget": "search", "rho_method": "local",
                   "grip_force": 70.0, "mass": None, "gravity_direction": None, "kappa": 1.0}


_GRAVITY_KEYS = ("grip_force", "mass", "gravity_direction")
"""Settings of the gravity score, passed to :class:`ScoreOptions` only when it is asked."""


class Execution(NamedTuple):
    """How a run is carried out (:func:`batch`'s keywords of the same names)."""

    workers: int | None
    scheduler: str | None
    chunk_size: int
    progress: bool
    repair: bool
    retry_errors: bool


def _score_keywords(options, given: dict) -> dict:
    """The per-grasp settings: ``options`` when given (the keywords then left at their
    defaults), else the keywords."""
    if options is None:
        return {**given, "kappa": 1.0}
    if not isinstance(options, ScoreOptions):
        raise InputError("options", f"must be a ScoreOptions, got {type(options).__name__}")
    clash = sorted(k for k, v in given.items() if not same_value(v, _SCORE_KEYWORDS[k]))
    if clash:
        raise InputError("options", f"give {', '.join(clash)} in the options or as keywords, "
                         "not both")
    out = {k: getattr(options, k) for k in _SCORE_KEYWORDS}
    if out["gripper"] is None:
        out["gripper"] = _SCORE_KEYWORDS["gripper"]
    return out


def batch(dataset, out, *, mesh_root=None, mesh=None, scores=SCORES, eps_rho=None,
          rho_upper=None, limit=None, sample=None, seed=0, workers=None, scheduler=None,
          gripper="franka", contact="SFCe", mu=None, normals="faces", chunk_size=None,
          progress=True, repair=False, retry_errors=False, allow_outside=False, wait=False,
          certify_time=2.0, certify_budget="search", rho_method="local", grip_force=70.0,
          mass=None, density=None, gravity_direction=None,
          options: ScoreOptions | None = None) -> BatchResult:
    """Score every grasp of a dataset and append one Parquet row per grasp to ``out``.

    Parameters
    ----------
    dataset : str or Path
        ACRONYM ``.h5``, ``.npz``/``.csv`` poses or ``.jsonl`` specs (:mod:`conegrasp.datasets`).
    out : str or Path
        Result directory (e.g. ``results.parquet``); a rerun resumes it.
    mesh_root, mesh : path, optional
        Where the dataset's relative mesh path is taken from; a mesh overriding it.
    allow_outside : bool
        Follow a dataset mesh path that leads outside ``mesh_root``.
    scores : str or sequence of str
        Subset of :data:`SCORES` (``"zeta0,mu_min"`` also accepted).
    eps_rho, rho_upper : float, optional
        ε_ρ and the ρ^U cap of Algorithm 2, length units (defaults: 1% of the final ρ^U of
        :func:`~conegrasp.problem2.growing_problem2`, which starts at 0.01 and stops at 0.1
        of the object's bounding-box diagonal for pose datasets; for specs the cap defaults
        to the library's ρ^U).
    limit, sample, seed : int, optional
        Only the first ``limit`` grasps; or ``sample`` of them at random (``seed``).
    workers, scheduler : int, str, optional
        LocalCluster worker processes (default: one per core; 0 scores in this process), or
        the address of an existing Dask scheduler (``workers`` is then ignored).
    gripper : str or Gripper
        Preset name (:data:`conegrasp.gripper.PRESETS`) or ``"H,DEPTH,PAD"``.
    contact, normals : {"SFCe", "PCwF"}, {"faces", "smooth"}
    mu : float, optional
        μ0 (default: the dataset's friction).
    chunk_size : int, optional
        Grasps per task (default 4 with ``rho_s``, 64 without).
    progress : bool
        Progress with rate and ETA on stderr.
    repair : bool
        Set damaged part files aside (``.damaged-<name>``) and score their grasps again
        (without it a damaged part refuses the run, naming it).
    retry_errors : bool
        Score again the grasps whose rows from earlier runs are errors (``status = "error"``,
        e.g. a chunk whose worker died), replacing those rows.
    wait : bool
        When another run holds ``out``'s lock, wait for it instead of refusing (the rows
        it wrote then count as done).
    certify_time, certify_budget : float, {"search", "fixed"}
        The proof of ``rho_s_certified``: at most ``certify_time`` s a grasp (0: none); with
        ``"search"`` the time its ρ^S search took, at least 0.5 s (``ScoreOptions``).
    rho_method : {"local", "bracket"}
        ``"bracket"``: two soft pads' ``rho_s`` by a proof at Nguyen's radius and a witness
        just above it, no Algorithm 2 where that closes (``ScoreOptions.rho_method``).
    grip_force, mass, density, gravity_direction
        The ``gravity`` score (:mod:`conegrasp.gravity`): the gripper's force per pad
        (newtons, default the Franka hand's 70 N); the object's mass in kg (default the
        dataset's ``object/mass``, else ``density`` (kg per cubic length unit) × the mesh's
        volume); one load direction in the object frame (default: the worst).
    options : ScoreOptions, optional
        The per-grasp settings as one value (``scores``, ``contact``, ``mu``, ``gripper``,
        ``eps_rho``, ``rho_upper``, ``normals``, ``kappa``, ``certify_time``, ``certify_budget``,
        ``rho_method``, ``grip_force``, ``mass``, ``gravity_direction``); then leave those
        keywords at their defaults. Checked here like the keywords.

    Returns
    -------
    BatchResult

    Raises
    ------
    InputError
        Bad options or dataset, an output that cannot be created, locked or written, a damaged
        part (without ``repair``), a cluster that does not start; rows written are kept.
    """
    from .datasets import read_dataset, select
    from .validate import as_scalar

    t_start = time.perf_counter()
    kw = _checked(_score_keywords(options, dict(
        scores=scores, contact=contact, mu=mu, gripper=gripper, eps_rho=eps_rho, mass=mass,
        rho_upper=rho_upper, normals=normals, certify_time=certify_time,
        certify_budget=certify_budget, rho_method=rho_method, grip_force=grip_force,
        gravity_direction=gravity_direction)))
    run = _execution(workers, scheduler, chunk_size, kw["scores"], progress, repair, retry_errors)
    _check_out(out)
    ds = read_dataset(dataset, mesh_root=mesh_root, mesh=mesh, allow_outside=allow_outside)
    mu_used, mesh_notes = _dataset_friction(ds, dataset, kw)
    kw["certify_time"] = as_scalar(kw["certify_time"], "certify_time", minimum=0.0)
    gravity = {} if "gravity" not in kw["scores"] else _gravity_options(
        ds, dataset, kw["grip_force"], kw["mass"], density, kw["gravity_direction"], kw["normals"])
    opts = ScoreOptions(**{k: kw[k] for k in _SCORE_KEYWORDS if k not in _GRAVITY_KEYS},
                        **gravity)
    idx = select(ds.n, limit, sample, seed)
    store = ResultStore(out, _meta(ds, dataset, opts, mu_used, gravity),
                        schema(ds.labels, ds.kind, ds.widths is not None), wait=wait)
    try:
        res = _batch_into(store, ds, idx, opts, mu_used, run, t_start)
        res.mesh_notes = list(mesh_notes)
        return res
    finally:
        store.close()


def _check_out(out) -> None:
    if out is None or not str(out):
        raise InputError("out", "give a result directory")


def _checked(kw: dict) -> dict:
    """The per-grasp settings checked, in the order the command line names them."""
    from .cones.models import ContactType
    from .datasets import check_friction
    from .gripper import get_gripper

    kw = dict(kw)
    kw["scores"] = _parse_scores(kw["scores"])
    ctype = ContactType.parse(kw["contact"], "contact")
    if ctype not in (ContactType.SFCE, ContactType.PCWF):
        raise InputError("contact", "must be SFCe or PCwF")
    kw["contact"] = ctype.value
    kw["gripper"] = _check_gripper(get_gripper(kw["gripper"]))
    kw["eps_rho"] = _positive_or_none(kw["eps_rho"], "eps_rho")
    kw["rho_upper"] = _positive_or_none(kw["rho_upper"], "rho_upper")
    kw["mu"] = check_friction(kw["mu"], "mu")
    if kw["normals"] not in ("faces", "smooth"):
        raise InputError("normals", "must be faces or smooth")
    if kw["certify_budget"] not in ("search", "fixed"):
        raise InputError("certify_budget", "must be search or fixed")
    if kw["rho_method"] not in ("local", "bracket"):
        raise InputError("rho_method", "must be local or bracket")
    return kw


def _execution(workers, scheduler, chunk_size, scores, progress, repair,
               retry_errors) -> Execution:
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers
                                or workers < 0):
        raise InputError("workers", "must be a non-negative integer")
    if chunk_size is None:
        chunk_size = 4 if "rho_s" in scores else 64
    if isinstance(chunk_size, bool) or int(chunk_size) != chunk_size or chunk_size < 1:
        raise InputError("chunk_size", "must be a positive integer")
    return Execution(workers, scheduler, int(chunk_size), progress, repair, retry_errors)


def _dataset_friction(ds, dataset, kw: dict) -> tuple:
    """(μ0 of a pose dataset's pads, the mesh's notes); the mesh is loaded here once, so an
    unreadable one fails fast. A spec dataset: (None, [])."""
    if ds.kind != "poses":
        return None, []
    mu_used = kw["mu"] if kw["mu"] is not None else ds.friction
    if mu_used is None:
        raise InputError("mu", f"{Path(dataset).name} carries no friction; give --mu")
    with stdout_to_stderr():   # fail fast on an unreadable mesh
        mesh_notes = load_object(ds.mesh_path, ds.mesh_scale, kw["normals"]).notes
    for note in mesh_notes:     # once here; the workers' loads say nothing
        log.warning("batch: note: mesh: %s", note)
    return mu_used, mesh_notes


def _meta(ds, dataset, opts: ScoreOptions, mu_used, gravity: dict) -> dict:
    """``_batch.json``: the run's options and the identity of its dataset and mesh."""
    meta = {"dataset": str(Path(dataset).resolve()),
            "mesh": None if ds.mesh_path is None else str(Path(ds.mesh_path).resolve()),
            "mesh_scale": ds.mesh_scale, "scores": list(opts.scores), "contact": opts.contact,
            "mu": mu_used, "gripper": asdict(opts.gripper), "eps_rho": opts.eps_rho,
            "rho_upper": opts.rho_upper, "normals": opts.normals,
            "dataset_identity": file_identity(ds.source),
            "mesh_identity": None if ds.mesh_path is None else file_identity(ds.mesh_path)}
    meta.update({k: list(v) if isinstance(v, tuple) else v   # only when gravity is asked
                 for k, v in gravity.items()})
    if opts.kappa != 1.0:   # only when another κ is asked
        meta["kappa"] = opts.kappa
    return meta



def _gravity_options(ds, dataset, grip_force, mass, density, direction, normals) -> dict:
    """The gravity score's settings, checked once (one line naming the field)."""
    from .gravity import check_grip_force, object_mass, parse_direction, read_dataset_mass

    force = check_grip_force(grip_force)
    if ds.kind != "poses":
        raise InputError("scores", "gravity needs a pose dataset (an object mesh and its mass)")
    obj = load_object(ds.mesh_path, ds.mesh_scale, normals)
    m = object_mass(read_dataset_mass(dataset), mass, density, obj.mesh, Path(dataset).name)
    return {"grip_force": force, "mass": m, "gravity_direction": parse_direction(direction)}


def _batch_into(store, ds, idx, opts, mu_used, run: Execution, t_start) -> BatchResult:
    """The run of :func:`batch` once its output is open and locked."""
    workers, scheduler, chunk_size = run.workers, run.scheduler, run.chunk_size
    damaged = store.scan(repair=run.repair)
    retried = store.drop_errors(idx) if run.retry_errors else 0
    done = store.done()
    todo = [int(i) for i in idx if int(i) not in done]
    summary = BatchResult(store.dir, len(idx), len(idx) - len(todo), damaged=damaged,
                          retried=retried)
    tasks = [_task(ds, todo[k:k + chunk_size], opts, mu_used)
             for k in range(0, len(todo), chunk_size)]
    bar = RateProgress("batch:", len(todo), run.progress, unit=" grasps", overwrite=True)

    def finish(rows):
        store.write(rows)
        for r in rows:
            if r["status"] == "scored":
                summary.scored += 1
            elif r["status"] == "miss":
                summary.misses += 1
            else:
                summary.errors += 1
        bar.update(len(rows))

    if tasks and workers == 0 and scheduler is None:
        summary.workers = 0
        t_sc = time.perf_counter()
        for task in tasks:
            finish(score_chunk(task))
        summary.scoring = time.perf_counter() - t_sc
    elif tasks:
        _run_dask(tasks, finish, workers, scheduler, summary)
    bar.update(0, force=True)
    summary.time = time.perf_counter() - t_start
    n = summary.scored + summary.misses + summary.errors
    summary.rate = n / summary.time if summary.time > 0 else 0.0
    return summary


def _task(ds, ids: list, opts: ScoreOptions, mu) -> dict:
    labels = {k: [v.item() if hasattr(v, "item") else v for v in np.asarray(a)[ids]]
              for k, a in ds.labels.items()}
    # paths leave the client absolute: workers may run in any directory
    row_errors = {i: ds.row_errors[i] for i in ids if i in ds.row_errors}
    if ds.kind == "poses":
        poses = ds.poses[ids]
        return {"kind": "poses", "ids": ids, "poses": poses, "options": opts, "mu": mu,
                "mesh_path": str(Path(ds.mesh_path).absolute()), "mesh_scale": ds.mesh_scale,
                "widths": None if ds.widths is None else ds.widths[ids],
                "pose_of": {i: ds.poses[i].reshape(-1).tolist() for i in ids},
                "width_of": None if ds.widths is None else {i: float(ds.widths[i]) for i in ids},
                "labels": labels, "row_errors": row_errors}
    return {"kind": "specs", "ids": ids, "specs": [ds.specs[i] for i in ids], "options": opts,
            "base_dir": str(Path(ds.base_dir).absolute()), "labels": labels,
            "row_errors": row_errors}


def _failed_rows(k: int, tasks: list, exc: BaseException) -> list[dict]:
    rows = []
    for gid in tasks[k]["ids"]:
        row = empty_row(gid)
        row["status"], row["error"] = "error", f"chunk failed: {error_text(exc)}"
        rows.append(row)
    for name, vals in tasks[k]["labels"].items():
        for row, v in zip(rows, vals):
            row[name] = v
    return rows


WORKER_WAIT = 15.0
"""Seconds an existing scheduler is given to report its first worker."""


def _run_dask(tasks, finish, workers, scheduler, summary):
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = client = None
    t0 = time.perf_counter()
    field = "scheduler" if scheduler is not None else "workers"
    try:
        if scheduler is not None:
            try:
                client = Client(scheduler, timeout="20s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise InputError("scheduler", f"cannot connect to {scheduler}: "
                                 f"{exc.__class__.__name__}") from None
        else:
            n = workers if workers else (os.cpu_count() or 1)
            cluster = LocalCluster(n_workers=int(n), threads_per_worker=1, processes=True,
                                   dashboard_address=None, host="127.0.0.1", silence_logs=50)
            client = Client(cluster)
        if scheduler is not None:
            # workers of an existing cluster may still be registering (started a moment ago)
            try:
                client.wait_for_workers(1, timeout=WORKER_WAIT)
            except (TimeoutError, OSError):
                pass
        summary.workers = len(client.scheduler_info().get("workers", {}))
        if summary.workers == 0:
            raise InputError(field, f"the Dask cluster has no workers ({scheduler or 'LocalCluster'})")
        if tasks:  # every worker imports the scorer and loads the mesh once, before the chunks
            client.run(warm_worker, tasks[0])
    except ConegraspError:
        _close_cluster(client, cluster)
        raise
    except Exception as exc:  # Nanny failed to start, CommClosedError, ...: the environment
        _close_cluster(client, cluster)
        raise InputError(field, f"the Dask cluster did not start: {error_text(exc)}") from None
    try:
        summary.startup = time.perf_counter() - t0
        t_sc = time.perf_counter()
        futures = [client.submit(score_chunk, t, pure=False) for t in tasks]
        for fut in as_completed(futures):
            try:
                rows = fut.result()
            except OSError as exc:   # the cluster went away (CommClosedError is an OSError)
                raise InputError(field, f"lost the Dask cluster ({error_text(exc)}); the "
                                 "finished rows are kept: rerun to resume") from None
            except Exception as exc:  # a worker died on this chunk: its rows say so
                rows = _failed_rows(futures.index(fut), tasks, exc)
            finish(rows)
            fut.release()
        summary.scoring = time.perf_counter() - t_sc
    finally:
        _close_cluster(client, cluster)


def _close_cluster(client, cluster) -> None:
    """Close the client and the cluster it started; a cluster already gone is not an error."""
    for thing in (client, cluster):
        if thing is not None:
            with contextlib.suppress(Exception):
                thing.close()
