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
    ρ^U grown from 1% of the object's diagonal by :func:`growing_problem2`) with the
    contacts sliding on the mesh, with ``rho_s_upper_certified`` (the
    smallest radius with a verified not-force-closure witness; inf when no
    witness was found) and ``rho_s_status``.

A grasp whose fingers miss (a finger starting inside the object, or closing
on nothing) gets ``status = "miss"`` and the reason in ``error``; any other
failure of one grasp gets ``status = "error"``. Nothing a single grasp does
stops the run.

Execution
    Grasps are cut into chunks and scored by :func:`score_chunk` on a
    ``dask.distributed`` cluster: a LocalCluster with one single-threaded
    worker process per core by default, or an existing scheduler. Each
    worker loads the object mesh once (a per-process cache). ``workers=0``
    scores in the calling process (no Dask).

Output (``out``, e.g. ``results.parquet``)
    A directory of Parquet part files, read whole by
    ``pyarrow.parquet.read_table(out)`` (or pandas/dask ``read_parquet``).
    Each finished chunk is written to a hidden temporary file and renamed,
    so a killed run loses no finished row and never leaves a partial part;
    a rerun with the same ``out`` scores only the grasps that have no row
    yet. ``_batch.json`` records the options; a rerun with other options is
    refused rather than mixed into the same table.

Lengths (positions, ρ^S, ε_ρ) are in the dataset's unit (metres for
ACRONYM); ζ* is computed in that unit too.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
import uuid
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .errors import ConegraspError, InputError
from .numerics import blas_threads

SCORES = ("zeta0", "mu_min", "rho_s")
"""Scores :func:`batch` can compute."""

DEFAULT_RHO_START_REL = 0.01
"""First ρ^U of the growing Algorithm 2 (:func:`growing_problem2`): this fraction of
the object's bounding-box diagonal."""

DEFAULT_EPS_RHO_REL_BRACKET = 0.01
"""Default ε_ρ of each run of the growing Algorithm 2: this fraction of its ρ^U."""

PROBE_STARTS = 2
"""Cold starts of a probe of the batch's secant search next to an evaluated radius
(``n_starts_probe`` of :func:`conegrasp.problem2.solve_problem2`; a full evaluation runs 8):
the final ρ1 is re-checked with 24 cold starts of another seed plus the remaining 6."""

DEFAULT_RHO_CAP_REL = 0.1
"""Default ρ^U cap: this fraction of the object's bounding-box diagonal (the regular bound
of each contact applies below it)."""

MU_MIN_REL_TOL = 1e-4
"""Relative accuracy of ``mu_min`` (bracket width of the certified search)."""

MU_MIN_MAX_SCALE = 1e6
"""Friction scale-up beyond which a grasp counts as never force-closure (mu_min = inf)."""

META_FILE = "_batch.json"


@dataclass(frozen=True)
class ScoreOptions:
    """What to compute for each grasp (sent to the workers with every chunk).

    Attributes
    ----------
    scores : tuple of str
        Subset of :data:`SCORES`.
    contact : str
        Contact model of the two pads: ``SFCe`` or ``PCwF`` (pose datasets).
    mu : float or None
        Friction μ0 (pose datasets; None: the dataset's ``friction``).
    gripper : Gripper
    eps_rho : float or None
        ε_ρ (length units); None: :data:`DEFAULT_EPS_RHO_REL_BRACKET` × the ρ^U of the
        last run of :func:`growing_problem2`.
    rho_upper : float or None
        ρ^U cap (length units); None: :data:`DEFAULT_RHO_CAP_REL` × diagonal.
    normals : str
        Mesh normal mode (``faces`` or ``smooth``).
    kappa : float
        Friction reduction rate for ``rho_s``.
    """

    scores: tuple = SCORES
    contact: str = "SFCe"
    mu: float | None = None
    gripper: object = None
    eps_rho: float | None = None
    rho_upper: float | None = None
    normals: str = "faces"
    kappa: float = 1.0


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

    def as_dict(self) -> dict:
        d = asdict(self)
        d["out"] = str(self.out)
        return d


# ---------------------------------------------------------------------------
# per-worker object cache
# ---------------------------------------------------------------------------

@dataclass
class _Object:
    mesh: object
    surface: object = None
    surface_error: str | None = None
    diag: float = 1.0


_OBJECTS: dict = {}


def load_object(mesh_path, scale: float = 1.0, normals: str = "faces") -> _Object:
    """The object mesh (and its :class:`MeshSurface`), loaded once per process.

    A mesh that trimesh reads but that fails the surface validation (not
    closed, say) is kept for ray casting and the fixed-contact scores; ``rho_s``
    then reports the validation error per grasp.
    """
    key = (str(mesh_path), float(scale), normals)
    obj = _OBJECTS.get(key)
    if obj is not None:
        return obj
    import trimesh

    from .surfaces.mesh import MeshSurface

    try:
        mesh = trimesh.load(str(mesh_path), force="mesh", process=True)
    except Exception as exc:  # trimesh raises many kinds
        raise InputError("mesh", f"cannot read {Path(mesh_path).name}: {exc.__class__.__name__}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise InputError("mesh", f"{Path(mesh_path).name} holds no triangle mesh")
    if scale != 1.0:
        mesh.apply_scale(scale)
    obj = _Object(mesh, diag=float(np.linalg.norm(mesh.extents)))
    try:
        obj.surface = MeshSurface(mesh, name=Path(mesh_path).stem, where="mesh", normals=normals)
    except InputError as exc:
        obj.surface_error = str(exc)
    _OBJECTS[key] = obj
    return obj


# ---------------------------------------------------------------------------
# scores of one grasp
# ---------------------------------------------------------------------------

def two_contact_mu_hint(positions, normals) -> float:
    """max_i tan θ_i for two contacts: θ_i between n_i and the line to the other contact.

    Two contacts squeezing along the line that joins them are force-closure
    when that line lies inside both friction cones (μ above this value, inf if
    a normal points away from the other contact) and soft contacts can resist
    the rotation about it. Torsion about normals not aligned with the line can
    let soft contacts hold a little below it, so this is only a guess that the
    oracle then certifies or rejects (:func:`minimum_friction`).
    """
    p, n = np.asarray(positions, float), np.asarray(normals, float)
    d = p[1] - p[0]
    L = float(np.linalg.norm(d))
    if L == 0:
        return math.inf
    d /= L
    out = 0.0
    for c in (float(n[0] @ d), float(-n[1] @ d)):
        if c <= 0:
            return math.inf
        out = max(out, math.sqrt(max(0.0, 1.0 - c * c)) / c)
    return out


def _scaled_grasp(grasp, s: float):
    from .cones.models import Contact
    from .grasp import Grasp

    return Grasp(tuple(Contact(c.type, c.position, c.normal, c.mu * s, c.mu_s * s, name=c.name)
                       for c in grasp.contacts), grasp.name)


def minimum_friction(grasp, *, hint: float | None = None, rel_tol: float = MU_MIN_REL_TOL,
                     tol=None) -> float:
    """Smallest μ (of the contact with the largest μ0, all μ, μ_s scaled together)
    at which the fixed grasp is force-closure.

    Parameters
    ----------
    grasp : Grasp
    hint : float, optional
        A guess (e.g. :func:`two_contact_mu_hint`); accepted only if the oracle
        certifies force-closure at hint·(1 + rel_tol) and finds none at
        hint·(1 − rel_tol). When the grasp is force-closure below it, the
        threshold is bracketed by steps down from it and bisected (force-closure
        is monotone in the friction scale); without a usable guess,
        :func:`~conegrasp.problem2.critical_kappa` does the search.
    rel_tol : float
        Relative accuracy.

    Returns
    -------
    float
        μ_min (0 for form-closure, inf if never force-closure up to
        :data:`MU_MIN_MAX_SCALE` × μ0).
    """
    from .oracle import Oracle
    from .uncertain import UncertainGrasp
    from .problem2 import critical_kappa, log_bisect
    from .numerics import DEFAULT

    tol = DEFAULT if tol is None else tol
    oracle = Oracle(tol=tol, value=False)
    mu_ref = max(c.mu for c in grasp.contacts)
    if mu_ref <= 0:
        return 0.0 if oracle.certifies_closure(grasp, 1.0) else math.inf

    def fc(s):
        return oracle.certifies_closure(_scaled_grasp(grasp, s), 1.0)

    s = 1.0
    if hint is not None and math.isfinite(hint) and hint > 0:
        s_hint = hint / mu_ref
        if fc(s_hint * (1 + rel_tol)):
            hi = s_hint * (1 - rel_tol)
            if not fc(hi):
                return float(hint)
            # force-closure below the guess (soft contacts' torsion helps a little): step down
            # by growing factors to a scale that is not, then bisect that bracket in log s
            step, lo = 4 * rel_tol, None
            while step < 0.5:
                cand = s_hint * (1 - step)
                if not fc(cand):
                    lo = cand
                    break
                hi, step = cand, 4 * step
            if lo is not None:
                return mu_ref * log_bisect(fc, lo, hi, rel_tol, at_lo=False)
            s = hi
    while not fc(s):
        s *= 8.0
        if s > MU_MIN_MAX_SCALE:
            return math.inf
    kc = critical_kappa(UncertainGrasp(_scaled_grasp(grasp, s)), rel_tol=rel_tol, tol=tol)
    return 0.0 if math.isinf(kc) else mu_ref * s / kc


def _error_text(exc: BaseException) -> str:
    if isinstance(exc, ConegraspError):
        return str(exc).splitlines()[0]
    text = str(exc).splitlines()[0] if str(exc) else ""
    return f"{exc.__class__.__name__}: {text}" if text else exc.__class__.__name__


def _empty_row(gid: int) -> dict:
    return {"grasp": int(gid), "status": "scored", "error": None, "time": 0.0,
            "contact_positions": None, "contact_normals": None, "contact_faces": None,
            "force_closure": None, "zeta0": None, "mu_min": None, "rho_s": None,
            "rho_s_upper_certified": None, "rho_s_status": None, "rho_s_evaluations": None,
            "time_zeta0": None, "time_mu_min": None, "time_rho_s": None,
            # unit-free columns (conegrasp.quality.batch_scores)
            "quality_normalized": None, "quality_length": None, "rho_s_rel": None,
            "rank_score": None}


def growing_problem2(problem, kappa: float = 1.0, *, rho_cap: float | None = None,
                     rho_start: float | None = None, eps_rho: float | None = None,
                     eps_rel: float = 0.01, n_starts_probe: int | None = PROBE_STARTS):
    """Algorithm 2 with a growing ρ^U: ρ^S below a small radius costs small regions.

    Runs :func:`conegrasp.problem2.solve_problem2` (secant root) with ρ^U =
    ``rho_start``, 4·``rho_start``, ... (never past ``rho_cap`` nor the
    regular bound of the contacts) until the grasp is not force-closure at
    ρ^U, so that the regions searched stay near the size of ρ^S; ρ^S ≥ the
    final ρ^U is reported as ``force-closure up to rho^U``. Each run takes
    every Algorithm-1 result of the runs before it (``prior``): ρ = 0 and the
    smaller ρ^U are not evaluated again, and their answers, twists and
    placements join the bracket and the warm starts.

    Parameters
    ----------
    eps_rho : float, optional
        ε_ρ; default ``eps_rel`` × the final ρ^U.
    n_starts_probe : int, optional
        Cold starts of a secant probe next to an evaluated radius (default
        :data:`PROBE_STARTS`; None: the full cold set).

    Returns
    -------
    (Problem2Result, int)
        The last run and the Algorithm-1 evaluations of all runs.
    """
    from .problem2 import solve_problem2

    ru_max = math.inf if problem.allow_singular else problem.rho_upper_regular()
    if rho_cap is not None:
        ru_max = min(ru_max, rho_cap)
    if not math.isfinite(ru_max):
        ru_max = problem.default_rho_upper()
    r = ru_max if rho_start is None else min(rho_start, ru_max)
    evals = 0
    prior: list = []
    while True:
        eps = eps_rho if eps_rho is not None else max(eps_rel * r, 1e-12)
        # a force-closure answer at a ρ^U below the cap is not kept (ρ^U grows), so it is not
        # re-checked; the run that ends the search re-checks its answer
        res = solve_problem2(problem, kappa, rho_upper=r, eps_rho=min(eps, r) if r > 0 else eps,
                             root="secant", recheck_upper=r >= ru_max,
                             n_starts_probe=n_starts_probe, prior=prior)
        evals += int(res.evaluations)
        if res.status != "force-closure up to rho^U" or r >= ru_max:
            return res, evals
        prior = res.results
        r = min(4.0 * r, ru_max)


def score_problem(problem, opts: ScoreOptions, row: dict, *, rho_cap: float | None,
                  eps_rho: float | None, surface_error: str | None = None,
                  mu_hint: float | None = None, rho_start: float | None = None) -> dict:
    """Fill the score columns of ``row`` for one :class:`UncertainGrasp`.

    ``surface_error`` (the mesh failed validation) makes ``rho_s`` an error
    while the fixed-contact scores are still computed.
    """
    from .oracle import Oracle
    from .oracle.build import reset_programs

    # fresh solvers for every grasp: a row does not depend on the grasps scored before it
    # in this worker (nor on the chunking), and equals the same scores in a fresh process
    reset_programs()
    g = problem.grasp
    row["contact_positions"] = g.positions.tolist()
    row["contact_normals"] = g.normals.tolist()
    nominal = None
    if "zeta0" in opts.scores or "rho_s" in opts.scores:
        t = time.perf_counter()
        nominal = Oracle(value="zeta0" in opts.scores).test(g, 1.0)
        row["force_closure"] = nominal.force_closure
        if "zeta0" in opts.scores:
            row["zeta0"] = float(nominal.zeta_star)
        row["time_zeta0"] = time.perf_counter() - t
    if "mu_min" in opts.scores:
        t = time.perf_counter()
        row["mu_min"] = minimum_friction(g, hint=mu_hint)
        row["time_mu_min"] = time.perf_counter() - t
    if "rho_s" in opts.scores:
        t = time.perf_counter()
        if surface_error is not None:
            row["status"], row["error"] = "error", f"rho_s: {surface_error}"
        elif nominal is not None and nominal.force_closure is False and opts.kappa == 1.0:
            # the oracle's verified consistent twist at the nominal contacts: rho^S = 0
            row.update(rho_s=0.0, rho_s_upper_certified=0.0, rho_s_evaluations=0,
                       rho_s_status="not force-closure at rho = 0")
        else:
            res, evals = growing_problem2(problem, opts.kappa, rho_cap=rho_cap,
                                          rho_start=rho_start, eps_rho=eps_rho,
                                          eps_rel=DEFAULT_EPS_RHO_REL_BRACKET)
            up = float(res.rho_s_upper_certified)
            row.update(rho_s=float(min(res.rho_s, up)), rho_s_upper_certified=up,
                       rho_s_status=res.status, rho_s_evaluations=evals)
        row["time_rho_s"] = time.perf_counter() - t
    from .quality import batch_scores   # quality_normalized, rho_s_rel, rank_score

    row.update(batch_scores(g, zeta="zeta0" in opts.scores, rho_s=row["rho_s"],
                            gravity=row.get("gravity")))
    return row


def _pose_task_rows(task: dict) -> list[dict]:
    from .cones.models import Contact, ContactType
    from .datasets import pose_problem
    from .gripper import close_fingers, torsional_friction
    from .grasp import Grasp
    from .uncertain import UncertainGrasp

    opts: ScoreOptions = task["options"]
    obj = load_object(task["mesh_path"], task["mesh_scale"], opts.normals)
    gripper = opts.gripper
    ids, poses, widths = task["ids"], np.asarray(task["poses"], float), task["widths"]
    mu = task["mu"]
    ctype = ContactType.parse(opts.contact, "contact")
    mu_s = torsional_friction(mu, gripper.pad_radius) if ctype.is_soft else 0.0
    eps = opts.eps_rho
    cap = opts.rho_upper if opts.rho_upper is not None else DEFAULT_RHO_CAP_REL * obj.diag
    bad = [pose_problem(T) for T in poses]
    good = [k for k, b in enumerate(bad) if b is None]
    half = None if widths is None else 0.5 * np.asarray(widths, float)
    failed = {}
    try:
        jaws = dict(zip(good, close_fingers(gripper, obj.mesh, poses[good],
                                            None if half is None else half[good]))) if good else {}
    except Exception:  # find the pose at fault: one at a time, each failure on its own row
        jaws = {}
        for k in good:
            try:
                jaws[k], = close_fingers(gripper, obj.mesh, poses[k:k + 1],
                                         None if half is None else half[k:k + 1])
            except Exception as exc:
                failed[k] = f"closing the fingers failed: {_error_text(exc)}"
    def fill(k: int, row: dict) -> None:
        if bad[k] is not None:
            raise InputError("pose", bad[k])
        if k in failed:
            raise ConegraspError(failed[k])
        jc = jaws[k]
        if jc.miss is not None:
            row["status"], row["error"] = "miss", jc.miss
            return
        row["contact_faces"] = jc.faces.tolist()
        pts, nrm = jc.positions, jc.normals
        if obj.surface is not None:   # the surface's normal field (Phong when smooth)
            nrm = np.array([obj.surface.normal_at(p, int(f)) for p, f in zip(pts, jc.faces)])
        cs = tuple(Contact(ctype, pts[i], nrm[i], mu, mu_s, name=f"C{i + 1}",
                           where=f"contacts[{i}]") for i in range(2))
        surf = (obj.surface, obj.surface) if obj.surface is not None else ()
        problem = UncertainGrasp(Grasp(cs, f"grasp-{ids[k]}"), surf)
        hint = two_contact_mu_hint(pts, nrm) if ctype.is_soft and mu_s > 0 else None
        score_problem(problem, opts, row, rho_cap=cap, eps_rho=eps,
                      surface_error=obj.surface_error, mu_hint=hint,
                      rho_start=DEFAULT_RHO_START_REL * obj.diag)

    return _rows(ids, fill)


def _spec_task_rows(task: dict) -> list[dict]:
    from .io import problem_from_dict

    opts: ScoreOptions = task["options"]

    def fill(k: int, row: dict) -> None:
        gid = task["ids"][k]
        problem = problem_from_dict(task["specs"][k], base_dir=task["base_dir"],
                                    default_name=f"grasp-{gid}")
        score_problem(problem, opts, row, rho_cap=opts.rho_upper, eps_rho=opts.eps_rho)

    return _rows(task["ids"], fill)


def _rows(ids, fill) -> list[dict]:
    """One row per grasp id: ``fill(k, row)`` scores the k-th grasp into its row, and an
    exception becomes that row's ``error`` (one bad grasp never stops the run)."""
    rows = []
    for k, gid in enumerate(ids):
        t0 = time.perf_counter()
        row = _empty_row(gid)
        try:
            fill(k, row)
        except Exception as exc:  # one bad grasp never stops the run
            row["status"], row["error"] = "error", _error_text(exc)
        row["time"] = time.perf_counter() - t0
        rows.append(row)
    return rows


def warm_worker(task: dict) -> None:
    """Prepare a worker for ``task``'s kind of chunk: import the scoring modules and load
    the object mesh into this process's cache (:func:`load_object`), so that the first
    chunk a worker scores costs what the others do (part of the cluster's start-up)."""
    from . import oracle, problem2  # noqa: F401  (the scorer's imports)
    from .gripper import close_fingers  # noqa: F401

    if task["kind"] == "poses":
        load_object(task["mesh_path"], task["mesh_scale"], task["options"].normals)
    if "rho_s" in task["options"].scores:
        import scipy.optimize  # noqa: F401  (Algorithm 1's polish)
    from .numerics import jit_enabled
    if jit_enabled():
        # the compiled kernels' machine code, loaded from numba's disk cache (compiled there
        # the first time on a machine): part of the start-up, not of the first chunk
        from .oracle import twistjit
        twistjit.warm()
        if "rho_s" in task["options"].scores:
            from .surfaces import facejit
            facejit.warm()


def score_chunk(task: dict) -> list[dict]:
    """Score one chunk of grasps (runs on a worker); returns one row dict per grasp.

    Label columns travel with the task and are copied into the rows.
    """
    with blas_threads(1):
        rows = _pose_task_rows(task) if task["kind"] == "poses" else _spec_task_rows(task)
    for name, vals in task["labels"].items():
        for row, v in zip(rows, vals):
            row[name] = v
    for row in rows:
        if task["kind"] == "poses":
            row["pose"] = task["pose_of"][row["grasp"]]
            if task["widths"] is not None:
                row["width"] = task["width_of"][row["grasp"]]
    return rows


# ---------------------------------------------------------------------------
# the result store
# ---------------------------------------------------------------------------

def _schema(labels: dict, kind: str, has_width: bool):
    import pyarrow as pa

    f64, vec = pa.float64(), pa.list_(pa.list_(pa.float64()))
    fields = [("grasp", pa.int64()), ("status", pa.string()), ("error", pa.string()),
              ("time", f64), ("contact_positions", vec), ("contact_normals", vec),
              ("contact_faces", pa.list_(pa.int64())), ("force_closure", pa.bool_()),
              ("zeta0", f64), ("mu_min", f64), ("rho_s", f64), ("rho_s_upper_certified", f64),
              ("rho_s_status", pa.string()), ("rho_s_evaluations", pa.int64()),
              ("time_zeta0", f64), ("time_mu_min", f64), ("time_rho_s", f64),
              ("quality_normalized", f64), ("quality_length", f64), ("rho_s_rel", f64),
              ("rank_score", f64)]
    if kind == "poses":
        fields.append(("pose", pa.list_(f64)))
        if has_width:
            fields.append(("width", f64))
    for name, arr in labels.items():
        a = np.asarray(arr)
        t = pa.bool_() if a.dtype == bool else pa.int64() if np.issubdtype(a.dtype, np.integer) else f64
        fields.append((name, t))
    return pa.schema(fields)


class ResultStore:
    """A directory of Parquet part files, one per finished chunk (see the module docstring)."""

    def __init__(self, out, meta: dict, schema):
        self.dir = Path(out)
        self.schema = schema
        if self.dir.exists() and not self.dir.is_dir():
            raise InputError("out", f"{out} exists and is not a batch result directory")
        self.dir.mkdir(parents=True, exist_ok=True)
        mpath = self.dir / META_FILE
        if mpath.exists():
            try:
                old = json.loads(mpath.read_text())
            except (OSError, json.JSONDecodeError):
                raise InputError("out", f"{mpath} is unreadable; use another --out") from None
            diff = sorted(k for k in set(old) | set(meta) if old.get(k) != meta.get(k))
            if diff:
                raise InputError("out", f"{out} holds results of another run (differs in "
                                 f"{', '.join(diff)}); use another --out or remove it")
        else:
            parts = list(self.dir.glob("part-*.parquet"))
            if parts:
                raise InputError("out", f"{out} holds part files but no {META_FILE}")
            tmp = self.dir / f".{META_FILE}.tmp"
            tmp.write_text(json.dumps(meta, indent=2, sort_keys=True))
            os.replace(tmp, mpath)
        for stale in self.dir.glob(".part-*.tmp"):
            stale.unlink()
        self.run = uuid.uuid4().hex[:8]
        self.count = 0

    def done(self) -> set:
        """Grasp ids that already have a row."""
        import pyarrow.parquet as pq

        out = set()
        for f in sorted(self.dir.glob("part-*.parquet")):
            out.update(pq.read_table(f, columns=["grasp"]).column("grasp").to_pylist())
        return out

    def write(self, rows: list[dict]) -> Path:
        """Write one chunk's rows atomically (temporary file, then rename)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pylist(rows, schema=self.schema)
        name = f"part-{self.run}-{self.count:06d}.parquet"
        self.count += 1
        tmp = self.dir / f".{name}.tmp"
        pq.write_table(table, tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, self.dir / name)
        return self.dir / name


def read_results(out):
    """All rows of a batch result directory as a :class:`pyarrow.Table`, sorted by ``grasp``."""
    import pyarrow.parquet as pq

    p = Path(out)
    if not p.is_dir():
        raise InputError("out", f"no batch results at {out}")
    files = sorted(p.glob("part-*.parquet"))
    if not files:
        import pyarrow as pa
        return pa.table({"grasp": pa.array([], pa.int64())})
    import pyarrow as pa
    table = pa.concat_tables([pq.read_table(f) for f in files])
    return table.sort_by("grasp")


# ---------------------------------------------------------------------------
# progress
# ---------------------------------------------------------------------------

class _Progress:
    """Progress on stderr: done/total, rate and ETA, at most twice a second."""

    def __init__(self, total: int, enabled: bool, stream=None):
        self.total, self.enabled = total, enabled
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self.last = -math.inf
        self.done = 0
        self.shown = -1
        self.tty = getattr(self.stream, "isatty", lambda: False)()

    def update(self, n: int, force: bool = False):
        self.done += n
        now = time.perf_counter()
        if not self.enabled or (not force and now - self.last < 0.5) or self.done == self.shown:
            return
        self.last, self.shown = now, self.done
        dt = now - self.t0
        rate = self.done / dt if dt > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        pct = 100.0 * self.done / self.total if self.total else 100.0
        eta_s = "?" if not math.isfinite(eta) else f"{eta:.0f} s"
        msg = (f"batch: {self.done}/{self.total} grasps ({pct:.0f}%), {rate:.2f} grasps/s, "
               f"ETA {eta_s}")
        end = "\r" if self.tty and not force else "\n"
        print(msg, file=self.stream, end=end, flush=True)


# ---------------------------------------------------------------------------
# driver
# ---------------------------------------------------------------------------

def _parse_scores(scores) -> tuple:
    if isinstance(scores, str):
        scores = [s.strip() for s in scores.split(",") if s.strip()]
    scores = tuple(scores)
    if not scores:
        raise InputError("scores", f"give at least one of {', '.join(SCORES)}")
    for s in scores:
        if s not in SCORES:
            raise InputError("scores", f"unknown score {s!r} (expected some of {', '.join(SCORES)})")
    return tuple(s for s in SCORES if s in scores)


def _positive_or_none(v, name):
    if v is None:
        return None
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise InputError(name, "must be a number") from None
    if not (math.isfinite(v) and v > 0):
        raise InputError(name, "must be a positive number")
    return v


def batch(dataset, out, *, mesh_root=None, mesh=None, scores=SCORES, eps_rho=None,
          rho_upper=None, limit=None, sample=None, seed=0, workers=None, scheduler=None,
          gripper="franka", contact="SFCe", mu=None, normals="faces", chunk_size=None,
          progress=True) -> BatchResult:
    """Score every grasp of a dataset and append one Parquet row per grasp to ``out``.

    Parameters
    ----------
    dataset : str or Path
        ACRONYM ``.h5``, ``.npz``/``.csv`` poses or ``.jsonl`` specs (:mod:`conegrasp.datasets`).
    out : str or Path
        Result directory (e.g. ``results.parquet``); a rerun resumes it.
    mesh_root, mesh : path, optional
        Where the dataset's relative mesh path is taken from; a mesh overriding it.
    scores : str or sequence of str
        Subset of :data:`SCORES` (``"zeta0,mu_min"`` also accepted).
    eps_rho, rho_upper : float, optional
        ε_ρ and the ρ^U cap of Algorithm 2, length units (defaults: 1% of the final
        ρ^U of :func:`growing_problem2`, which starts at 0.01 and stops at 0.1 of the
        object's bounding-box diagonal for pose datasets; for specs the cap
        defaults to the library's ρ^U).
    limit : int, optional
        Only the first ``limit`` grasps; or ``sample`` of them at random (``seed``).
    workers : int, optional
        LocalCluster worker processes (default: one per core); 0 scores in this process.
    scheduler : str, optional
        Address of an existing Dask scheduler (``workers`` is then ignored).
    gripper : str or Gripper
        Preset name (:data:`conegrasp.gripper.PRESETS`) or ``"H,DEPTH,PAD"``.
    contact : {"SFCe", "PCwF"}
    mu : float, optional
        μ0 (default: the dataset's friction).
    normals : {"faces", "smooth"}
    chunk_size : int, optional
        Grasps per task (default 4 with ``rho_s``, 64 without).
    progress : bool
        Progress with rate and ETA on stderr.

    Returns
    -------
    BatchResult
    """
    from .cones.models import ContactType
    from .datasets import read_dataset, select
    from .gripper import get_gripper

    t_start = time.perf_counter()
    scores = _parse_scores(scores)
    ctype = ContactType.parse(contact, "contact")
    if ctype not in (ContactType.SFCE, ContactType.PCWF):
        raise InputError("contact", "must be SFCe or PCwF")
    grip = get_gripper(gripper)
    eps_rho = _positive_or_none(eps_rho, "eps_rho")
    rho_upper = _positive_or_none(rho_upper, "rho_upper")
    if mu is not None:
        try:
            mu = float(mu)
        except (TypeError, ValueError):
            raise InputError("mu", "must be a number") from None
        if not (math.isfinite(mu) and mu >= 0):
            raise InputError("mu", "must be a number >= 0")
    if normals not in ("faces", "smooth"):
        raise InputError("normals", "must be faces or smooth")
    if workers is not None and (int(workers) != workers or workers < 0):
        raise InputError("workers", "must be a non-negative integer")
    ds = read_dataset(dataset, mesh_root=mesh_root, mesh=mesh)
    if ds.kind == "poses":
        mu_used = mu if mu is not None else ds.friction
        if mu_used is None:
            raise InputError("mu", f"{Path(dataset).name} carries no friction; give --mu")
        load_object(ds.mesh_path, ds.mesh_scale, normals)  # fail fast on an unreadable mesh
    else:
        mu_used = None
    opts = ScoreOptions(scores, ctype.value, mu, grip, eps_rho, rho_upper, normals)
    idx = select(ds.n, limit, sample, seed)
    meta = {"dataset": str(Path(dataset).resolve()),
            "mesh": None if ds.mesh_path is None else str(Path(ds.mesh_path).resolve()),
            "mesh_scale": ds.mesh_scale, "scores": list(scores), "contact": ctype.value,
            "mu": mu_used, "gripper": asdict(grip), "eps_rho": eps_rho, "rho_upper": rho_upper,
            "normals": normals}
    store = ResultStore(out, meta, _schema(ds.labels, ds.kind, ds.widths is not None))
    done = store.done()
    todo = [int(i) for i in idx if int(i) not in done]
    summary = BatchResult(Path(out), len(idx), len(idx) - len(todo))
    if chunk_size is None:
        chunk_size = 4 if "rho_s" in scores else 64
    if int(chunk_size) != chunk_size or chunk_size < 1:
        raise InputError("chunk_size", "must be a positive integer")
    tasks = [_task(ds, todo[k:k + int(chunk_size)], opts, mu_used)
             for k in range(0, len(todo), int(chunk_size))]
    bar = _Progress(len(todo), progress)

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
    if ds.kind == "poses":
        poses = ds.poses[ids]
        return {"kind": "poses", "ids": ids, "poses": poses, "options": opts, "mu": mu,
                "mesh_path": str(ds.mesh_path), "mesh_scale": ds.mesh_scale,
                "widths": None if ds.widths is None else ds.widths[ids],
                "pose_of": {i: ds.poses[i].reshape(-1).tolist() for i in ids},
                "width_of": None if ds.widths is None else {i: float(ds.widths[i]) for i in ids},
                "labels": labels}
    return {"kind": "specs", "ids": ids, "specs": [ds.specs[i] for i in ids], "options": opts,
            "base_dir": str(ds.base_dir), "labels": labels}


def _failed_rows(k: int, tasks: list, exc: BaseException) -> list[dict]:
    rows = []
    for gid in tasks[k]["ids"]:
        row = _empty_row(gid)
        row["status"], row["error"] = "error", f"chunk failed: {_error_text(exc)}"
        rows.append(row)
    for name, vals in tasks[k]["labels"].items():
        for row, v in zip(rows, vals):
            row[name] = v
    return rows


def _run_dask(tasks, finish, workers, scheduler, summary):
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    t0 = time.perf_counter()
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError("scheduler", f"cannot connect to {scheduler}: {exc.__class__.__name__}") from None
    else:
        n = workers if workers else (os.cpu_count() or 1)
        cluster = LocalCluster(n_workers=int(n), threads_per_worker=1, processes=True,
                               dashboard_address=None, host="127.0.0.1", silence_logs=40)
        client = Client(cluster)
    try:
        summary.workers = len(client.scheduler_info().get("workers", {}))
        if tasks:  # every worker imports the scorer and loads the mesh once, before the chunks
            client.run(warm_worker, tasks[0])
        summary.startup = time.perf_counter() - t0
        t_sc = time.perf_counter()
        futures = [client.submit(score_chunk, t, pure=False) for t in tasks]
        for fut in as_completed(futures):
            try:
                rows = fut.result()
            except Exception as exc:  # a worker died on this chunk: its rows say so
                rows = _failed_rows(futures.index(fut), tasks, exc)
            finish(rows)
            fut.release()
        summary.scoring = time.perf_counter() - t_sc
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
