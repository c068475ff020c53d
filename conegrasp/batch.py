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
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
import sys
import time
import uuid
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .errors import ConegraspError, InputError
from .numerics import blas_threads
from .numerics import stdout_to_stderr as _stdout_to_stderr

SCORES = ("zeta0", "mu_min", "rho_s")
"""Scores :func:`batch` computes by default."""

ALL_SCORES = SCORES + ("gravity",)
"""Scores :func:`batch` can compute (``gravity``: :mod:`conegrasp.gravity`, on request)."""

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
LOCK_FILE = "_batch.lock"

#: part file names: run id, chunk counter, the first 16 hex digits of the SHA-256 of the bytes
_PART_NAME = re.compile(r"^part-[0-9a-f]{8}-\d{6}(?:-([0-9a-f]{16}))?\.parquet$")

#: schema metadata key of a part rewritten from another (``retry_errors``, ``repair``): the
#: other part's name, removed once this one is in place (also on a rerun after a kill)
_SUPERSEDES = b"conegrasp.supersedes"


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
    certify_time : float
        Seconds per grasp for the proof of ``rho_s_certified`` (:func:`conegrasp.proof.prove_radius`;
        0 skips it).
    """

    scores: tuple = SCORES
    contact: str = "SFCe"
    mu: float | None = None
    gripper: object = None
    eps_rho: float | None = None
    rho_upper: float | None = None
    normals: str = "faces"
    kappa: float = 1.0
    certify_time: float = 2.0
    # the gravity score (conegrasp.gravity): newtons, kg, an object-frame direction or None
    grip_force: float = 70.0
    mass: float | None = None
    gravity_direction: tuple | None = None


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
        printed once on stderr.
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
# per-worker object cache
# ---------------------------------------------------------------------------

@dataclass
class _Object:
    mesh: object
    surface: object = None
    surface_error: str | None = None
    diag: float = 1.0
    notes: list = field(default_factory=list)


_OBJECTS: dict = {}


def load_object(mesh_path, scale: float = 1.0, normals: str = "faces") -> _Object:
    """The object mesh (and its :class:`MeshSurface`), loaded once per process.

    Through :func:`conegrasp.surfaces.mesh.load_object_mesh`, the grasp files' path:
    the same repairs, the same body and self-crossing checks and the same notes
    (``notes``; :func:`batch` prints them once and returns them in its summary). A
    self-crossing mesh is accepted; a grasp whose region reaches a crossing is an
    error row. A mesh that trimesh reads but that cannot be made an object (not
    closed, say) is kept for ray casting and the fixed-contact scores; ``rho_s`` then
    reports the reason per grasp.
    """
    key = (str(mesh_path), float(scale), normals)
    obj = _OBJECTS.get(key)
    if obj is not None:
        return obj
    from .surfaces.mesh.load import load_object_mesh
    from .validate import MAX_LENGTH

    got = load_object_mesh(Path(mesh_path), scale=float(scale), normals=normals, where="mesh",
                           mesh_field="mesh", keep_invalid=True, max_length=MAX_LENGTH)
    # rays are cast on the surface's own (repaired) mesh: the faces they hit are its faces
    obj = _Object(got.mesh, surface=got.surface, surface_error=got.error,
                  diag=float(np.linalg.norm(got.mesh.extents)), notes=list(got.notes))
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
            "rho_s_certified": None, "rho_s_bracket_ratio": None, "rho_s_certificate": None,
            "time_certificate": None,
            "time_zeta0": None, "time_mu_min": None, "time_rho_s": None,
            # unit-free columns (conegrasp.quality.batch_scores)
            "quality_normalized": None, "quality_length": None, "rho_s_rel": None,
            "rank_score": None, "pad_contact_fraction": None, "pad_edge_contact": None,
            "gravity": None, "gravity_direction": None, "time_gravity": None}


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
                  mu_hint: float | None = None, rho_start: float | None = None,
                  center=None) -> dict:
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
            if opts.certify_time > 0:
                from .problem2 import certify_result

                tc = time.perf_counter()
                certify_result(res, problem, time_limit=opts.certify_time)
                c = res.certificate
                row["rho_s_certified"] = c.rho_proven
                row["rho_s_certificate"] = c.status
                if c.rho_proven:
                    row["rho_s_bracket_ratio"] = float(res.rho_s_upper_certified / c.rho_proven)
                row["time_certificate"] = time.perf_counter() - tc
            up = float(res.rho_s_upper_certified)
            row.update(rho_s=float(min(res.rho_s, up)), rho_s_upper_certified=up,
                       rho_s_status=res.status, rho_s_evaluations=evals)
        row["time_rho_s"] = time.perf_counter() - t
    if "gravity" in opts.scores:   # center: the object's centre of mass
        from .gravity import STANDARD_GRAVITY, gravity_score

        t = time.perf_counter()
        dirs = None if opts.gravity_direction is None else np.array([opts.gravity_direction])
        gr = gravity_score(g, center, opts.mass * STANDARD_GRAVITY, opts.grip_force, dirs)
        row["gravity"], row["gravity_direction"] = float(gr.value), gr.direction.tolist()
        row["time_gravity"] = time.perf_counter() - t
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
    center = None
    if "gravity" in opts.scores:
        from .gravity import center_of_mass
        center = center_of_mass(obj.mesh)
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
        row["pad_contact_fraction"] = jc.fraction.tolist()
        row["pad_edge_contact"] = jc.edge.tolist()
        pts, nrm = jc.positions, jc.normals
        if obj.surface is not None:   # the surface's normal field (Phong when smooth) on a
            # face; a pad on a convex edge pushes along its own normal (conegrasp.gripper)
            nrm = np.array([n if e else obj.surface.normal_at(p, int(f))
                            for p, n, f, e in zip(pts, nrm, jc.faces, jc.edge)])
        # the touched patch's torsional friction (a pad half over an edge has less)
        cs = tuple(Contact(ctype, pts[i], nrm[i], mu, mu_s * float(jc.torsion_scale[i]),
                           name=f"C{i + 1}", where=f"contacts[{i}]") for i in range(2))
        surf = (obj.surface, obj.surface) if obj.surface is not None else ()
        problem = UncertainGrasp(Grasp(cs, f"grasp-{ids[k]}"), surf)
        hint = two_contact_mu_hint(pts, nrm) if ctype.is_soft and mu_s > 0 else None
        score_problem(problem, opts, row, rho_cap=cap, eps_rho=eps,
                      surface_error=obj.surface_error, mu_hint=hint,
                      rho_start=DEFAULT_RHO_START_REL * obj.diag, center=center)

    return _rows(ids, fill, task.get("row_errors"))


def _spec_task_rows(task: dict) -> list[dict]:
    from .io import problem_from_dict

    opts: ScoreOptions = task["options"]

    def fill(k: int, row: dict) -> None:
        gid = task["ids"][k]
        problem = problem_from_dict(task["specs"][k], base_dir=task["base_dir"],
                                    default_name=f"grasp-{gid}")
        score_problem(problem, opts, row, rho_cap=opts.rho_upper, eps_rho=opts.eps_rho)

    return _rows(task["ids"], fill, task.get("row_errors"))


def _rows(ids, fill, row_errors: dict | None = None) -> list[dict]:
    """One row per grasp id: ``fill(k, row)`` scores the k-th grasp into its row, and an
    exception becomes that row's ``error`` (one bad grasp never stops the run); a grasp
    whose row in the dataset is unusable (``row_errors``, id → reason) is an error row."""
    rows = []
    row_errors = row_errors or {}
    for k, gid in enumerate(ids):
        t0 = time.perf_counter()
        row = _empty_row(gid)
        try:
            if gid in row_errors:
                raise ConegraspError(row_errors[gid])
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
    with _stdout_to_stderr():
        _warm_worker(task)


def _warm_worker(task: dict) -> None:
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
    with blas_threads(1), _stdout_to_stderr():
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
              ("rho_s_certified", f64), ("rho_s_bracket_ratio", f64),
              ("rho_s_certificate", pa.string()), ("time_certificate", f64),
              ("time_zeta0", f64), ("time_mu_min", f64), ("time_rho_s", f64),
              ("quality_normalized", f64), ("quality_length", f64), ("rho_s_rel", f64),
              ("rank_score", f64), ("pad_contact_fraction", pa.list_(f64)),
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


def _file_identity(path) -> dict:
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
        raise InputError("dataset", f"cannot read {Path(path).name}: {_os_reason(exc)}") from None
    return {"size": size, "sha256": h.hexdigest()}


def _os_reason(exc: BaseException) -> str:
    """One line for an OSError (``No space left on device``) or any other exception."""
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror
    return _error_text(exc)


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
                                 f"{_os_reason(exc)}") from None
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
                raise InputError("out", f"cannot lock {self.path}: {_os_reason(exc)}") from None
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
        raise DamagedPart(path, f"unreadable: {_os_reason(exc)}") from None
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
        raise DamagedPart(path, f"does not decode ({_error_text(exc)})") from None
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
            raise InputError("out", f"cannot create {out}: {_os_reason(exc)}") from None
        if wait and (self.dir / LOCK_FILE).exists():
            print(f"batch: waiting for the lock {self.dir / LOCK_FILE}", file=sys.stderr)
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
            raise InputError("out", f"cannot use {out}: {_os_reason(exc)}") from None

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
                print(f"batch: note: set aside the damaged part file {d.path.name} as "
                      f".damaged-{d.path.name} ({d.reason}); its grasps are scored again",
                      file=sys.stderr)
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
            raise InputError("out", f"cannot repair {self.dir}: {_os_reason(exc)}") from None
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
            raise InputError("out", f"cannot remove {path.name}: {_os_reason(exc)}") from None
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
            raise InputError("out", f"cannot write a part file in {self.dir}: {_os_reason(exc)} "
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


def batch(dataset, out, *, mesh_root=None, mesh=None, scores=SCORES, eps_rho=None,
          rho_upper=None, limit=None, sample=None, seed=0, workers=None, scheduler=None,
          gripper="franka", contact="SFCe", mu=None, normals="faces", chunk_size=None,
          progress=True, repair=False, retry_errors=False, allow_outside=False, wait=False,
          certify_time=2.0, grip_force=70.0, mass=None, density=None,
          gravity_direction=None) -> BatchResult:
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
    repair : bool
        Set damaged part files aside (``.damaged-<name>``) and score their grasps again
        (without it a damaged part refuses the run, naming it).
    retry_errors : bool
        Score again the grasps whose rows from earlier runs are errors (``status = "error"``,
        e.g. a chunk whose worker died), replacing those rows.
    allow_outside : bool
        Follow a dataset mesh path that leads outside ``mesh_root``.
    wait : bool
        When another run holds ``out``'s lock, wait for it instead of refusing (the rows
        it wrote then count as done).
    grip_force, mass, density, gravity_direction
        The ``gravity`` score (:mod:`conegrasp.gravity`): the gripper's force per pad
        (newtons, default the Franka hand's 70 N); the object's mass in kg (default the
        dataset's ``object/mass``, else ``density`` (kg per cubic length unit) × the mesh's
        volume); one load direction in the object frame (default: the worst).

    Returns
    -------
    BatchResult

    Raises
    ------
    InputError
        Bad options or dataset, an output that cannot be created, locked or written, a
        damaged part (without ``repair``), a cluster that does not start. Rows already
        written are kept.
    """
    from .cones.models import ContactType
    from .datasets import check_friction, read_dataset, select
    from .gripper import get_gripper

    t_start = time.perf_counter()
    scores = _parse_scores(scores)
    ctype = ContactType.parse(contact, "contact")
    if ctype not in (ContactType.SFCE, ContactType.PCWF):
        raise InputError("contact", "must be SFCe or PCwF")
    grip = _check_gripper(get_gripper(gripper))
    eps_rho = _positive_or_none(eps_rho, "eps_rho")
    rho_upper = _positive_or_none(rho_upper, "rho_upper")
    mu = check_friction(mu, "mu")
    if normals not in ("faces", "smooth"):
        raise InputError("normals", "must be faces or smooth")
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers
                                or workers < 0):
        raise InputError("workers", "must be a non-negative integer")
    if chunk_size is None:
        chunk_size = 4 if "rho_s" in scores else 64
    if isinstance(chunk_size, bool) or int(chunk_size) != chunk_size or chunk_size < 1:
        raise InputError("chunk_size", "must be a positive integer")
    chunk_size = int(chunk_size)
    if out is None or not str(out):
        raise InputError("out", "give a result directory")
    ds = read_dataset(dataset, mesh_root=mesh_root, mesh=mesh, allow_outside=allow_outside)
    if ds.kind == "poses":
        mu_used = mu if mu is not None else ds.friction
        if mu_used is None:
            raise InputError("mu", f"{Path(dataset).name} carries no friction; give --mu")
        with _stdout_to_stderr():   # fail fast on an unreadable mesh
            mesh_notes = load_object(ds.mesh_path, ds.mesh_scale, normals).notes
        for note in mesh_notes:     # once here; the workers' loads say nothing
            print(f"batch: note: mesh: {note}", file=sys.stderr)
    else:
        mu_used, mesh_notes = None, []
    from .validate import as_scalar
    certify_time = as_scalar(certify_time, "certify_time", minimum=0.0)
    gravity = {}
    if "gravity" in scores:
        gravity = _gravity_options(ds, dataset, grip_force, mass, density, gravity_direction,
                                   normals)
    opts = ScoreOptions(scores, ctype.value, mu, grip, eps_rho, rho_upper, normals,
                        certify_time=certify_time, **gravity)
    idx = select(ds.n, limit, sample, seed)
    meta = {"dataset": str(Path(dataset).resolve()),
            "mesh": None if ds.mesh_path is None else str(Path(ds.mesh_path).resolve()),
            "mesh_scale": ds.mesh_scale, "scores": list(scores), "contact": ctype.value,
            "mu": mu_used, "gripper": asdict(grip), "eps_rho": eps_rho, "rho_upper": rho_upper,
            "normals": normals, "dataset_identity": _file_identity(ds.source),
            "mesh_identity": None if ds.mesh_path is None else _file_identity(ds.mesh_path)}
    meta.update({k: list(v) if isinstance(v, tuple) else v   # only when gravity is asked
                 for k, v in gravity.items()})
    store = ResultStore(out, meta, _schema(ds.labels, ds.kind, ds.widths is not None), wait=wait)
    try:
        res = _batch_into(store, ds, idx, opts, mu_used, chunk_size, workers, scheduler,
                          progress, repair, retry_errors, t_start)
        res.mesh_notes = list(mesh_notes)
        return res
    finally:
        store.close()


def _gravity_options(ds, dataset, grip_force, mass, density, direction, normals) -> dict:
    """The gravity score's settings, checked once (one line naming the field)."""
    from .gravity import check_grip_force, object_mass, parse_direction, read_dataset_mass

    force = check_grip_force(grip_force)
    if ds.kind != "poses":
        raise InputError("scores", "gravity needs a pose dataset (an object mesh and its mass)")
    obj = load_object(ds.mesh_path, ds.mesh_scale, normals)
    m = object_mass(read_dataset_mass(dataset), mass, density, obj.mesh, Path(dataset).name)
    return {"grip_force": force, "mass": m, "gravity_direction": parse_direction(direction)}


def _batch_into(store, ds, idx, opts, mu_used, chunk_size, workers, scheduler, progress,
                repair, retry_errors, t_start) -> BatchResult:
    """The run of :func:`batch` once its output is open and locked."""
    damaged = store.scan(repair=repair)
    retried = store.drop_errors(idx) if retry_errors else 0
    done = store.done()
    todo = [int(i) for i in idx if int(i) not in done]
    summary = BatchResult(store.dir, len(idx), len(idx) - len(todo), damaged=damaged,
                          retried=retried)
    tasks = [_task(ds, todo[k:k + chunk_size], opts, mu_used)
             for k in range(0, len(todo), chunk_size)]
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
        row = _empty_row(gid)
        row["status"], row["error"] = "error", f"chunk failed: {_error_text(exc)}"
        rows.append(row)
    for name, vals in tasks[k]["labels"].items():
        for row, v in zip(rows, vals):
            row[name] = v
    return rows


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
        raise InputError(field, f"the Dask cluster did not start: {_error_text(exc)}") from None
    try:
        summary.startup = time.perf_counter() - t0
        t_sc = time.perf_counter()
        futures = [client.submit(score_chunk, t, pure=False) for t in tasks]
        for fut in as_completed(futures):
            try:
                rows = fut.result()
            except OSError as exc:   # the cluster went away (CommClosedError is an OSError)
                raise InputError(field, f"lost the Dask cluster ({_error_text(exc)}); the "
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
