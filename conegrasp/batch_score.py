"""The scores of one grasp, as a worker computes them: :func:`score_chunk` scores a chunk of
a dataset (closing the gripper at each pose, or reading each grasp spec) into one row per
grasp with :func:`score_problem`; :func:`load_object` keeps the object mesh once per process.
The columns are those of :mod:`conegrasp.batch`."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .batch_store import error_text
from .errors import ConegraspError, InputError
from .numerics import blas_threads, stdout_to_stderr

SCORES = ("zeta0", "mu_min", "rho_s")
"""Scores :func:`~conegrasp.batch.batch` computes by default."""

ALL_SCORES = SCORES + ("gravity",)
"""Scores :func:`~conegrasp.batch.batch` can compute (``gravity``: :mod:`conegrasp.gravity`,
on request)."""

DEFAULT_RHO_START_REL = 0.01
"""First ρ^U of the growing Algorithm 2 (:func:`~conegrasp.problem2.growing_problem2`): this
fraction of the object's bounding-box diagonal."""

DEFAULT_EPS_RHO_REL_BRACKET = 0.01
"""Default ε_ρ of each run of the growing Algorithm 2: this fraction of its ρ^U."""

BRACKET_START_FACTOR = 1.25
"""``rho_method="bracket"`` where the search just above Nguyen's radius ρ_N found no witness:
Algorithm 2's ρ^U starts at this many times that search's radius (ρ^S lies above it), with
that answer in its bracket (it grows ×4 from there when the grasp holds)."""

DEFAULT_RHO_CAP_REL = 0.1
"""Default ρ^U cap: this fraction of the object's bounding-box diagonal (the regular bound of
each contact applies below it)."""


CERTIFY_FLOOR = 0.5
"""Seconds a grasp's proof gets at least with ``certify_budget="search"`` (a fast search
still leaves the proof time to branch)."""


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
        last run of :func:`~conegrasp.problem2.growing_problem2`.
    rho_upper : float or None
        ρ^U cap (length units); None: :data:`DEFAULT_RHO_CAP_REL` × diagonal.
    normals : str
        Mesh normal mode (``faces`` or ``smooth``).
    kappa : float
        Friction reduction rate for ``rho_s``.
    certify_time : float
        Seconds per grasp for the proof of ``rho_s_certified`` (:func:`conegrasp.proof.prove_radius`;
        0 skips it): the most it may take.
    rho_method : {"local", "bracket"}
        How ``rho_s`` is found. ``"local"`` (default): the growing Algorithm 2, then its proof
        (``certify_time``). ``"bracket"``: on two soft contacts with friction, first
        :func:`~conegrasp.problem2.bracket_two` (Nguyen's radius proven over the regions, one
        Algorithm-1 search just above it for a verified witness): ``rho_s`` is then the proven
        end of a bracket at most ``DEFAULT_EPS_RHO_REL_BRACKET`` wide, at a fraction of the
        cost; where it does not close (torsion holds past Nguyen's radius, other contacts,
        ``certify_time`` = 0) the ``"local"`` route runs.
    certify_budget : {"search", "fixed"}
        ``"search"`` (default): the proof of a grasp gets the time its ρ^S search took (at
        least :data:`CERTIFY_FLOOR` s, at most ``certify_time``), so a proof never costs more
        than the search it brackets; ``"fixed"``: ``certify_time`` for every grasp.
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
    certify_budget: str = "search"
    rho_method: str = "local"
    # the gravity score (conegrasp.gravity): newtons, kg, an object-frame direction or None
    grip_force: float = 70.0
    mass: float | None = None
    gravity_direction: tuple | None = None


@dataclass
class ObjectMesh:
    """The object of a pose dataset, as a worker holds it (:func:`load_object`).

    Attributes
    ----------
    mesh : trimesh.Trimesh
        The (repaired) mesh the rays are cast on.
    surface : MeshSurface or None
        The contacts' surface; None when the mesh cannot be made an object.
    surface_error : str or None
        Why not (``rho_s`` is then an error per grasp; the fixed-contact scores are kept).
    diag : float
        The bounding-box diagonal.
    notes : list of str
        The mesh's repairs and self-crossing note.
    """

    mesh: object
    surface: object = None
    surface_error: str | None = None
    diag: float = 1.0
    notes: list = field(default_factory=list)
    _center: object = field(default=None, repr=False)

    @property
    def center(self) -> np.ndarray:
        """(3,) float: the centre of mass (the ``gravity`` score), computed once."""
        if self._center is None:
            from .gravity import center_of_mass

            self._center = center_of_mass(self.mesh)
        return self._center


#: the objects loaded in this process, by (path, scale, normals)
OBJECTS: dict = {}


def load_object(mesh_path, scale: float = 1.0, normals: str = "faces") -> ObjectMesh:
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
    obj = OBJECTS.get(key)
    if obj is not None:
        return obj
    from .surfaces.mesh.load import load_object_mesh
    from .validate import MAX_LENGTH

    got = load_object_mesh(Path(mesh_path), scale=float(scale), normals=normals, where="mesh",
                           mesh_field="mesh", keep_invalid=True, max_length=MAX_LENGTH)
    # rays are cast on the surface's own (repaired) mesh: the faces they hit are its faces
    obj = ObjectMesh(got.mesh, surface=got.surface, surface_error=got.error,
                  diag=float(np.linalg.norm(got.mesh.extents)), notes=list(got.notes))
    OBJECTS[key] = obj
    return obj


def empty_row(gid: int) -> dict:
    """A row of grasp ``gid`` with every score column empty."""
    return {"grasp": int(gid), "status": "scored", "error": None, "time": 0.0,
            "contact_positions": None, "contact_normals": None, "contact_faces": None,
            "force_closure": None, "zeta0": None, "mu_min": None, "rho_s": None,
            "rho_s_upper_certified": None, "rho_s_status": None, "rho_s_evaluations": None,
            "rho_s_certified": None, "rho_s_bracket_ratio": None, "rho_s_certificate": None,
            "time_certificate": None,
            "time_zeta0": None, "time_mu_min": None, "time_rho_s": None,
            # unit-free columns (conegrasp.quality.batch_scores)
            "quality_normalized": None, "quality_length": None, "rho_s_rel": None,
            "rank_score": None, "push_ratio": None,
            "pad_contact_fraction": None, "pad_edge_contact": None,
            "gravity": None, "gravity_direction": None, "time_gravity": None}



def _proof_columns(row: dict, res, seconds: float) -> None:
    """The proof's columns of a row from a result with a ``certificate`` (a RadiusProof)."""
    c = res.certificate
    row["rho_s_certified"] = c.rho_proven
    row["rho_s_certificate"] = c.status
    if c.rho_proven:
        row["rho_s_bracket_ratio"] = float(res.rho_s_upper_certified / c.rho_proven)
    row["time_certificate"] = seconds


def score_problem(problem, opts: ScoreOptions, row: dict, *, rho_cap: float | None,
                  eps_rho: float | None, mu_hint: float | None = None,
                  rho_start: float | None = None, obj: ObjectMesh | None = None,
                  pad_fraction=None, push_directions=None) -> dict:
    """Fill the score columns of ``row`` for one :class:`UncertainGrasp`.

    ``rho_cap``, ``eps_rho`` and ``rho_start`` bound the growing Algorithm 2
    (:func:`~conegrasp.problem2.growing_problem2`), ``mu_hint`` is the guess of
    :func:`~conegrasp.problem2.minimum_friction`. ``obj`` is the pose dataset's object: a
    mesh that failed validation (``obj.surface_error``) makes ``rho_s`` an error while the
    fixed-contact scores are still computed; the ``gravity`` score needs its centre of mass.
    ``pad_fraction`` is the gripper's pads' touched shares and ``push_directions`` the
    directions its jaws push them, for ``rank_score`` and ``push_ratio``
    (:func:`conegrasp.quality.rank_score`).
    """
    from .oracle import Oracle
    from .oracle.build import reset_programs
    from .problem2 import (bracket_two, certify_result, growing_problem2, minimum_friction,
                           rho_upper_cap)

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
    surface_error = None if obj is None else obj.surface_error
    if "rho_s" in opts.scores:
        t = time.perf_counter()
        if surface_error is not None:
            row["status"], row["error"] = "error", f"rho_s: {surface_error}"
        elif nominal is not None and nominal.force_closure is False and opts.kappa == 1.0:
            # the oracle's verified consistent twist at the nominal contacts: rho^S = 0
            row.update(rho_s=0.0, rho_s_upper_certified=0.0, rho_s_evaluations=0,
                       rho_s_status="not force-closure at rho = 0")
        else:
            res, searched = None, []
            if opts.rho_method == "bracket" and opts.certify_time > 0:
                res = bracket_two(problem, opts.kappa, top=rho_upper_cap(problem, rho_cap),
                                  eps_rel=DEFAULT_EPS_RHO_REL_BRACKET,
                                  time_limit=opts.certify_time, searched=searched)
            if res is not None:     # proven and refuted: no Algorithm 2
                evals = res.evaluations
                _proof_columns(row, res, res.time)
            else:
                if searched:     # force-closure as far as one search saw just above rho_N:
                    # rho^U starts a little above it, that answer in the bracket
                    rho_start = max(rho_start or 0.0,
                                    BRACKET_START_FACTOR * float(searched[0].rho))
                res, evals = growing_problem2(problem, opts.kappa, rho_cap=rho_cap,
                                              rho_start=rho_start, eps_rho=eps_rho,
                                              eps_rel=DEFAULT_EPS_RHO_REL_BRACKET,
                                              prior=searched)
                evals += len(searched)
            if opts.certify_time > 0 and res.method != "nguyen-bracket":
                tc = time.perf_counter()
                limit = opts.certify_time if opts.certify_budget == "fixed" else \
                    min(opts.certify_time, max(CERTIFY_FLOOR, tc - t))
                certify_result(res, problem, time_limit=limit)
                _proof_columns(row, res, time.perf_counter() - tc)
            up = float(res.rho_s_upper_certified)
            row.update(rho_s=float(min(res.rho_s, up)), rho_s_upper_certified=up,
                       rho_s_status=res.status, rho_s_evaluations=evals)
        row["time_rho_s"] = time.perf_counter() - t
    if "gravity" in opts.scores:   # a pose dataset's object: its centre of mass
        from .gravity import STANDARD_GRAVITY, gravity_score

        t = time.perf_counter()
        dirs = None if opts.gravity_direction is None else np.array([opts.gravity_direction])
        gr = gravity_score(g, obj.center, opts.mass * STANDARD_GRAVITY, opts.grip_force, dirs)
        row["gravity"], row["gravity_direction"] = float(gr.value), gr.direction.tolist()
        row["time_gravity"] = time.perf_counter() - t
    from .quality import batch_scores   # quality_normalized, rho_s_rel, rank_score

    row.update(batch_scores(g, zeta="zeta0" in opts.scores, rho_s=row["rho_s"],
                            gravity=row.get("gravity"), pad_fraction=pad_fraction,
                            push_directions=push_directions))
    return row


def _pose_task_rows(task: dict) -> list[dict]:
    from .cones.models import Contact, ContactType
    from .datasets import pose_problem
    from .gripper import close_fingers, torsional_friction
    from .grasp import Grasp
    from .problem2 import two_contact_mu_hint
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
                failed[k] = f"closing the fingers failed: {error_text(exc)}"
    def fill(k: int, row: dict) -> None:
        if bad[k] is not None:
            raise InputError("pose", bad[k])
        if k in failed:
            raise ConegraspError(failed[k])
        jc, pose = jaws[k], poses[k]
        if gripper.settle and jc.miss is None:   # where the squeeze leaves the free object
            from .settle import settle

            pose, jc = settle(gripper, obj.mesh, poses[k], mu, None if half is None else half[k])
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
        score_problem(problem, opts, row, rho_cap=cap, eps_rho=eps, mu_hint=hint,
                      rho_start=DEFAULT_RHO_START_REL * obj.diag, obj=obj,
                      pad_fraction=jc.fraction,
                      push_directions=gripper.pads(np.asarray(pose)[None])[1][0])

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
        row = empty_row(gid)
        try:
            if gid in row_errors:
                raise ConegraspError(row_errors[gid])
            fill(k, row)
        except Exception as exc:  # one bad grasp never stops the run
            row["status"], row["error"] = "error", error_text(exc)
        row["time"] = time.perf_counter() - t0
        rows.append(row)
    return rows


def warm_worker(task: dict) -> None:
    """Prepare a worker for ``task``'s kind of chunk: import the scoring modules and load
    the object mesh into this process's cache (:func:`load_object`), so that the first
    chunk a worker scores costs what the others do (part of the cluster's start-up)."""
    with stdout_to_stderr():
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
    with blas_threads(1), stdout_to_stderr():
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
