"""Plan grasps that tolerate the most: candidates, fast screening, ρ^S with its proof, refinement.

:func:`plan` finds grasps of one object for a hand and ranks them by the
contact-position error they are proven to tolerate:

1. **Candidates** (:mod:`conegrasp.plan_candidates`).
   *Parallel jaw* (a :class:`~conegrasp.gripper.Gripper`): an antipodal sampler
   (a surface point drawn by area, a closing direction drawn inside its
   friction cone, the ray's exit point kept when the direction lies inside the
   friction cone there too and the pair fits in the opening), spread
   Poisson-disc-like (a pair within :attr:`PlanOptions.spread` of an accepted
   pair, in the contact distance :func:`contact_distance`, is rejected). Each
   pair becomes a hand pose: the closing axis through the pair, the approach
   axis the first of ``APPROACHES`` directions perpendicular to it (random
   phase) whose hand is collision-free (:func:`hand_collides`: the fingers'
   swept boxes and a palm box must not penetrate the object). The hand is then
   closed with the gripper's pad bundles (:func:`conegrasp.gripper.close_fingers`),
   so the contacts scored are the pads' real contacts; a pad on a convex edge
   (whose normal is the pad's, not the mesh's, and so cannot be written in a
   grasp file) or a miss drops the candidate.
   *k fingertips* (``fingers=K``): K surface points drawn by area, at least
   ``FINGER_SEPARATION`` × the object's diagonal apart, with the same spread
   rule; the force-closure sets are kept by the screening.
2. **Screening**: ``zeta0``, ``quality_normalized`` and ``mu_min``; for two contacts
   (the parallel jaw, SFCe or PCwF) by the fast screening :func:`screen_fast`
   (:mod:`conegrasp.screen`: the same values from the two-contact structure, batched and
   compiled; a search, not a certificate, so a returned grasp that only the screening scored
   is scored again by the oracle, :func:`_rescore_fast`), else (``screen="oracle"``, k
   fingertips) by :func:`conegrasp.batch.score_problem`; not
   force-closure candidates are dropped, the others ranked by ``screen_score``
   = ``rank_score`` × ``quality_length`` (the batch's unit-free quality
   −``quality_normalized`` back in lengths: for a two-pad pinch of width 2L at
   an angle θ off the line it grows like L·(μ − tan θ), the shape of ρ^S's
   closed form) capped by ``rho_upper_regular`` (the contacts' regular radius:
   no region passes a sharp edge, so ρ^S is at most it).
3. **ρ^S with its proof** (and ``mu_min``) for up to ``rho_candidates``
   screened candidates in that order, the diverse ones first
   (``rho_s``, ``rho_s_upper_certified``, ``rho_s_certified`` exactly as
   :mod:`conegrasp.batch` computes them, with a per-grasp proof budget).
4. **Refinement**: a seeded hill climb from the best few. A step perturbs the
   hand pose (a rotation about the grasp centre and a shift, then the pads
   re-closed and collision-checked) or the fingertip positions (moved on the
   tangent plane and snapped to the mesh), scores ρ^S with its proof, and is
   kept when its objective ``plan_score`` is larger.
5. **Selection**: ``plan_score`` is the proven lower end ``rho_s_certified``
   when the proof ran, else the local estimate ``rho_s`` (``plan_score_source``
   says which); with ``objective="relative"`` either over the grasp's L
   (``quality_length``), as the screening's ``screen_score`` then is. Rows are sorted by ``plan_score`` (largest first; rows with
   only the screening after, by ``screen_score``) and chosen greedily so that no
   two returned grasps are within :attr:`PlanOptions.diversity` in contact
   distance.
6. **Final proofs**: a returned grasp whose proof stopped at its time limit
   (``rho_s_certificate`` "proven (time limit)") is proven again with
   :data:`FINAL_PROOF_FACTOR` × ``certify_time``; the new row is kept when it
   proves more, and the rows are sorted again.

A proof stopped by its time limit proves what it reached in that time, so a
seeded run is reproducible when ``time_limit_hit`` is false and no proof
stops at its limit (``rho_s_certificate``); otherwise the proven lower ends,
and with them the ranking, may differ with the machine's load.

Candidate scoring runs on a Dask LocalCluster when ``workers > 0`` (as
:func:`conegrasp.batch.batch` does), else in this process. ``time_limit``
bounds the whole run: the phases get shares of it, and a phase stops starting
new grasps past its share (a grasp already started finishes, so the run may
overrun by one grasp's scoring).

Lengths are in the object's unit: the mesh file's unit (taken to be the
gripper's, e.g. metres for ``franka``, millimetres for ``franka-mm``), or the
grasp file's ``units`` when OBJECT is a grasp file.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .batch import DEFAULT_RHO_CAP_REL
from .errors import ConegraspError, InputError
from .numerics import RateProgress
from .plan_candidates import (antipodal_candidates, contact_distance,  # noqa: F401
                              fingertip_candidates, hand_body, hand_collides,
                              jaw_candidate)

SPREAD_REL = 0.02
"""Default candidate spread (Poisson-disc radius in contact distance), × the object's diagonal."""

DIVERSITY_REL = 0.08
"""Default distance between two returned grasps (contact distance), × the object's diagonal."""

FINGERTIP_RADIUS_REL = 0.02
"""k fingertips: the fingertip radius for μ_s = (2/3)·μ·a, × the object's diagonal."""

PHASES = (0.15, 0.35, 0.70, 0.85)
"""Shares of ``time_limit`` at which candidate generation, screening, ρ^S and the refinement
stop starting new work (the rest is the final proofs')."""

FINAL_PROOF_FACTOR = 5
"""Final proofs: a returned grasp whose proof stopped at its time limit is proven again with
this many times ``certify_time`` (kept when it proves more), while the time limit allows."""

RHO_CANDIDATES = 40
"""Default number of screened candidates scored for ρ^S with its proof (fewer when the
ρ^S phase's share of ``time_limit`` runs out)."""

REFINE_TOP = 3
"""Grasps refined by the local search."""

REFINE_STEPS = 6
"""Local-search steps per refined grasp (each a perturbation scored with ρ^S and its proof)."""

REFINE_ANGLE_DEG = 6.0
"""Standard deviation of a refinement step's rotation of the hand, degrees."""

REFINE_SHIFT_REL = 0.02
"""Standard deviation of a refinement step's shift, × the object's diagonal."""

CERTIFY_TIME = 2.0
"""Default seconds per grasp for the proof of ``rho_s_certified``."""


# ---------------------------------------------------------------------------
# options and results
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class PlanOptions:
    """The planner's settings, checked once by :func:`plan`.

    Lengths (``spread``, ``diversity``, ``fingertip_radius``) are in the object's unit.
    """

    hand: str                  # "parallel-jaw" | "fingertips"
    gripper: object            # Gripper (parallel jaw; its pad radius also sets μ_s)
    fingers: int | None
    contact: str
    mu: float
    mu_s: float | None
    n: int
    n_candidates: int
    time_limit: float
    seed: int
    workers: int
    spread: float
    diversity: float
    certify_time: float
    refine_steps: int
    rho_candidates: int = RHO_CANDIDATES
    normals: str = "faces"
    screen: str = "fast"       # "fast" (conegrasp.screen, two contacts) | "oracle"
    objective: str = "absolute"  # plan_score: ρ^S ("absolute") or ρ^S/L ("relative")


@dataclass
class PlanResult:
    """What :func:`plan` returns.

    Attributes
    ----------
    out : Path or None
        The Parquet file written.
    rows : list of dict
        The returned grasps, ranked (``rank`` 1 first), with the batch's columns.
    candidates : int
        Candidate grasps generated (collision-free, both pads touching).
    screened, force_closure, rho_scored, refined_steps : int
    specs : list of str
        Grasp files written (``emit_specs``).
    time : float
        Wall-clock seconds.
    time_limit_hit : bool
    workers : int
    tried : dict
        What the candidate generation tried and rejected, by reason.
    pictures : list of str
        PNG files of the top grasps (``show``).
    """

    out: Path | None
    rows: list
    candidates: int
    screened: int
    force_closure: int
    rho_scored: int
    refined_steps: int
    specs: list = field(default_factory=list)
    time: float = 0.0
    time_limit_hit: bool = False
    workers: int = 0
    tried: dict = field(default_factory=dict)
    pictures: list = field(default_factory=list)

    def to_dict(self) -> dict:
        """The summary as the command line's JSON (rows without their long columns)."""
        keep = ("rank", "grasp", "stage", "plan_score", "plan_score_source", "screen_score", "rho_s",
                "rho_s_certified", "rho_s_upper_certified", "rho_s_rel", "zeta0", "mu_min",
                "quality_normalized", "rank_score", "spec")
        return {"out": None if self.out is None else str(self.out),
                "returned": len(self.rows), "candidates": self.candidates,
                "screened": self.screened, "force_closure": self.force_closure,
                "rho_scored": self.rho_scored, "refined_steps": self.refined_steps,
                "time": self.time, "time_limit_hit": self.time_limit_hit,
                "workers": self.workers, "tried": dict(self.tried), "specs": list(self.specs),
                "pictures": list(self.pictures),
                "grasps": [{k: r.get(k) for k in keep} for r in self.rows]}


# ---------------------------------------------------------------------------
# the object
# ---------------------------------------------------------------------------

@dataclass
class _PlanObject:
    surface: object            # MeshSurface (repaired, validated, closed)
    spec: dict                 # the grasp file's object entry (absolute mesh path)
    units: str
    diag: float

    @property
    def mesh(self):
        return self.surface.mesh


def load_plan_object(object_path, units: str | None = None, normals: str = "faces") -> _PlanObject:
    """The object of ``plan``: a mesh file, or a grasp file's ``object:`` (loaded, repaired and
    checked by :func:`conegrasp.surfaces.mesh.load_mesh_object`, as grasp files' meshes are).

    A mesh file is read in its own unit, reported as ``units`` (default ``mm``).
    """
    from .surfaces.mesh import load_mesh_object

    p = Path(str(object_path))
    if not p.exists():
        raise InputError("object", f"{p}: not found")
    if p.is_dir():
        raise InputError("object", f"{p}: is a directory, not a mesh or grasp file")
    if p.suffix.lower() in (".yaml", ".yml", ".json"):
        from .io import file_units, parse_text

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
        surf = load_mesh_object({**spec, "grasp_units": funits}, ".", where="object")
        units = funits
    else:
        spec = {"mesh": str(p.resolve())}
        if normals != "faces":
            spec["normals"] = normals
        surf = load_mesh_object(spec, ".", where="object")
        units = units or "mm"
    for note in surf.repairs:
        print(f"conegrasp: note: object.mesh: {note}", file=sys.stderr)
    mesh = surf.mesh
    if not mesh.is_watertight:
        raise InputError("object", f"{p.name}: the mesh is not closed (the hand's collision "
                         "test needs an inside)")
    return _PlanObject(surf, spec, units, float(np.linalg.norm(mesh.extents)))


# ---------------------------------------------------------------------------
# scoring (runs in this process or on a Dask worker)
# ---------------------------------------------------------------------------

_SURFACES: dict = {}


def _surface(task) -> object:
    """The task's object surface, loaded once per process."""
    from .surfaces.mesh import load_mesh_object

    key = json.dumps([task["object"], task["units"]], sort_keys=True)
    s = _SURFACES.get(key)
    if s is None:
        s = load_mesh_object({**task["object"], "grasp_units": task["units"]}, ".", where="object")
        _SURFACES[key] = s
    return s


def candidate_problem(surface, cand: dict, contact: str, mu: float, mu_s: float, units: str,
                      name: str):
    """The :class:`UncertainGrasp` of a candidate, built as a grasp file with an ``object:``
    mesh builds it (contacts snapped to the mesh, its inward normal, sliding on it)."""
    from .cones.models import Contact, ContactType
    from .grasp import Grasp
    from .uncertain import UncertainGrasp

    ctype = ContactType.parse(contact, "contact")
    cs = []
    for i, (p, ts) in enumerate(zip(cand["positions"], cand["torsion_scale"])):
        pt, n = surface.snap(p, where=f"contacts[{i}]")
        cs.append(Contact(ctype, pt, n, mu, _round_mu_s(mu_s * float(ts)) if ctype.is_soft else 0.0,
                          name=f"C{i + 1}", where=f"contacts[{i}]"))
    return UncertainGrasp(Grasp(tuple(cs), name), (surface,) * len(cs), name=name, units=units)


def _round_mu_s(v: float) -> float:
    """μ_s as a grasp file writes it (12 significant digits), so an emitted spec scores the same."""
    return float(f"{v:.12g}")


def score_candidates(task: dict) -> list[dict]:
    """Score a chunk of candidates (``task["cands"]``) into rows with the batch's columns."""
    from .batch import ScoreOptions, score_problem
    from .numerics import blas_threads
    try:  # the μ_min hint's home after problem2 became a package
        from .problem2 import two_contact_mu_hint
    except ImportError:
        from .batch import two_contact_mu_hint

    surf = _surface(task)
    scores = tuple(task["scores"])
    opts = ScoreOptions(scores, task["contact"], task["mu"], None, None, task["rho_cap"],
                        certify_time=task["certify_time"])
    rows = []
    with blas_threads(1):
        for cand in task["cands"]:
            t0 = time.perf_counter()
            row = dict.fromkeys(_PUBLIC)
            row.update(grasp=cand["id"], status="scored")
            try:
                problem = candidate_problem(surf, cand, task["contact"], task["mu"], task["mu_s"],
                                            task["units"], f"plan-{cand['id']}")
                g = problem.grasp
                hint = (two_contact_mu_hint(g.positions, g.normals)
                        if g.m == 2 and task["mu_s"] > 0 and task["contact"] == "SFCe" else None)
                score_problem(problem, opts, row, rho_cap=task["rho_cap"], eps_rho=None,
                              mu_hint=hint, rho_start=task["rho_start"])
                row["contact_faces"] = list(cand["faces"])
                row["pad_contact_fraction"] = cand.get("fraction")
                row["contact_mu_s"] = [float(c.mu_s) for c in g.contacts]
                ru = float(problem.rho_upper_regular())
                row["rho_upper_regular"] = ru
                if row.get("rank_score") is not None:
                    q = float(row["rank_score"]) * float(row["quality_length"])
                    row["screen_score"] = min(q, ru) if q > 0 else q
            except Exception as exc:  # one bad candidate never stops the run
                text = (str(exc).splitlines() or [""])[0]
                row["status"], row["error"] = "error", f"{exc.__class__.__name__}: {text}"
            row["pose"], row["width"] = cand.get("pose"), cand.get("width")
            row["candidate"] = cand
            row["time"] = time.perf_counter() - t0
            rows.append(row)
    return rows


def screen_fast(surface, cands: list, contact: str, mu: float, mu_s: float) -> list[dict]:
    """Screening rows of two-contact candidates from :func:`conegrasp.screen.screen_two`
    (``zeta0``, ``quality_normalized``, ``mu_min``, the verdict; batched, compiled), with the
    columns :func:`score_candidates` gives a screening row. The contacts are the candidates'
    points (on the mesh) with the surface's normal on the touched face
    (:meth:`~conegrasp.surfaces.mesh.MeshSurface.normal_at`), μ_s the touched patch's as
    :func:`candidate_problem` rounds it. ``rho_upper_regular`` is the surface's regular radius at the contacts.
    ``stage_scores`` is "fast": these rows are rescored by the oracle before they are
    returned (:func:`plan`)."""
    from .cones.models import ContactType
    from .quality import rank_score
    from .screen import screen_two

    t0 = time.perf_counter()
    soft = ContactType.parse(contact, "contact").is_soft
    P = np.array([c["positions"] for c in cands], float).reshape(-1, 2, 3)
    # the surface's inward normal on the touched face, as a grasp file's contact gets it
    # (the pads' own normals may differ a little)
    N = np.array([[surface.normal_at(p, f) for p, f in zip(c["positions"], c["faces"])]
                  for c in cands], float).reshape(-1, 2, 3)
    MS = np.array([[_round_mu_s(mu_s * float(t)) if soft else 0.0 for t in c["torsion_scale"]]
                   for c in cands], float).reshape(-1, 2)
    got = screen_two(P, N, mu, MS)
    dt = (time.perf_counter() - t0) / max(1, len(cands))
    rows = []
    for k, cand in enumerate(cands):
        row = dict.fromkeys(_PUBLIC)
        p = P[k]
        L = float(np.max(np.linalg.norm(p - p.mean(axis=0), axis=1))) or 1.0
        qn = float(got["quality_normalized"][k])
        row.update(grasp=cand["id"], status="scored", contact_positions=p.tolist(),
                   contact_normals=N[k].tolist(), contact_faces=list(cand["faces"]),
                   contact_mu_s=MS[k].tolist(), pad_contact_fraction=cand.get("fraction"),
                   force_closure=bool(got["force_closure"][k]), zeta0=float(got["zeta0"][k]),
                   mu_min=float(got["mu_min"][k]), quality_normalized=qn, quality_length=L,
                   rank_score=rank_score(qn), pose=cand.get("pose"), width=cand.get("width"),
                   candidate=cand, time=dt, time_zeta0=dt, stage_scores="fast")
        if row["force_closure"]:
            ru = min(float(surface.rho_upper(q)) for q in p)
            row["rho_upper_regular"] = ru
            q = float(row["rank_score"]) * L
            row["screen_score"] = min(q, ru) if q > 0 else q
        rows.append(row)
    return rows


def _fast_screening(opts) -> bool:
    """Does the fast two-contact screening (:mod:`conegrasp.screen`) apply?"""
    from .screen import MODELS

    return opts.screen == "fast" and (opts.fingers in (None, 2)) and opts.contact in MODELS


class _Runner:
    """Scores chunks in this process (``workers = 0``) or on a Dask LocalCluster."""

    def __init__(self, workers: int):
        self.workers, self.client, self.cluster = workers, None, None

    def start(self, warm_task: dict) -> None:
        if self.workers <= 0:
            return
        from .extras import require
        require("plan --workers", "batch", ("dask", "distributed"))
        from dask.distributed import Client, LocalCluster

        try:
            self.cluster = LocalCluster(n_workers=int(self.workers), threads_per_worker=1,
                                        processes=True, dashboard_address=None,
                                        host="127.0.0.1", silence_logs=50)
            self.client = Client(self.cluster)
            self.client.run(_warm, warm_task)
        except ConegraspError:
            self.close()
            raise
        except Exception as exc:
            self.close()
            raise InputError("workers", f"the Dask cluster did not start: "
                             f"{exc.__class__.__name__}") from None

    def map(self, tasks: list, deadline: float, bar) -> tuple[list, bool]:
        """Rows of every task started before ``deadline``; and whether the deadline cut it."""
        rows, cut = [], False
        if self.client is None:
            for t in tasks:
                if time.perf_counter() >= deadline:
                    cut = True
                    break
                r = score_candidates(t)
                rows.extend(r)
                bar.update(len(r))
            return rows, cut
        from dask.distributed import as_completed

        futures = [self.client.submit(score_candidates, t, pure=False) for t in tasks]
        order = {f.key: k for k, f in enumerate(futures)}
        got = {}
        for fut in as_completed(futures):
            got[order[fut.key]] = fut.result()
            bar.update(len(got[order[fut.key]]))
            if time.perf_counter() >= deadline:
                cut = len(got) < len(futures)
                for f in futures:
                    f.cancel()
                break
        for k in sorted(got):   # task order, so a run's rows do not depend on finishing order
            rows.extend(got[k])
        return rows, cut

    def close(self) -> None:
        for thing in (self.client, self.cluster):
            if thing is not None:
                try:
                    thing.close()
                except Exception:  # a cluster already gone is not an error
                    pass
        self.client = self.cluster = None


def _warm(task: dict) -> None:
    from . import oracle, problem2  # noqa: F401
    _surface(task)


def _objective(row, relative: bool = False) -> tuple[float | None, str | None]:
    """``plan_score``: the proven lower end when the proof ran, else ρ^S (None: not scored);
    over the grasp's L (``quality_length``) when ``relative``."""
    if row.get("rho_s") is None:
        return None, None
    L = float(row["quality_length"]) if relative else 1.0
    if row.get("rho_s_certified") is not None:
        return float(row["rho_s_certified"]) / L, "proven"
    return float(row["rho_s"]) / L, "estimate"


def _sort_key(row):
    ps = row.get("plan_score")
    rs = row.get("screen_score")
    return (0 if ps is not None else 1, -(ps if ps is not None else 0.0),
            -(rs if rs is not None else -math.inf), row["grasp"])


def _check_options(object_path, gripper, fingers, contact, mu, mu_s, n, n_candidates,
                   time_limit, seed, workers, certify_time, refine_steps,
                   rho_candidates=RHO_CANDIDATES) -> dict:
    from .cones.models import ContactType
    from .gripper import get_gripper
    from .validate import as_scalar

    def count(v, name, lo):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise InputError(name, f"must be an integer >= {lo}")
        return int(v)

    if object_path is None or not str(object_path):
        raise InputError("object", "give a mesh file or a grasp file with an 'object:' mesh")
    ctype = ContactType.parse(contact, "contact")
    if fingers is None:
        if ctype not in (ContactType.SFCE, ContactType.PCWF):
            raise InputError("contact", "a parallel jaw's pads are SFCe or PCwF")
        grip = get_gripper(gripper)
    else:
        fingers = count(fingers, "fingers", 2)
        if fingers > 6:
            raise InputError("fingers", "must be at most 6")
        if not ctype.has_friction:
            raise InputError("contact", "fingertips need friction: SFCe, SFCl or PCwF")
        grip = get_gripper(gripper) if gripper is not None else None
    mu = as_scalar(mu, "mu", minimum=0.0)
    if not mu > 0:
        raise InputError("mu", "must be > 0 (the antipodal sampler draws inside the friction cone)")
    if mu_s is not None:
        mu_s = as_scalar(mu_s, "mu_s", minimum=0.0)
    time_limit = as_scalar(time_limit, "time_limit", minimum=0.0)
    if not time_limit > 0:
        raise InputError("time_limit", "must be > 0 seconds")
    certify_time = as_scalar(certify_time, "certify_time", minimum=0.0)
    return dict(ctype=ctype.value, grip=grip, fingers=fingers, mu=mu, mu_s=mu_s,
                n=count(n, "n", 1), n_candidates=count(n_candidates, "n_candidates", 1),
                time_limit=time_limit, seed=count(seed, "seed", 0),
                workers=count(workers, "workers", 0), certify_time=certify_time,
                refine_steps=count(refine_steps, "refine_steps", 0),
                rho_candidates=count(rho_candidates, "rho_candidates", 1))


def plan(object_path, out=None, *, gripper="franka", fingers=None, contact="SFCe", mu=0.5,
         mu_s=None, n=10, n_candidates=300, time_limit=60.0, seed=0, workers=0,
         emit_specs=None, progress=True, certify_time=CERTIFY_TIME, refine_steps=REFINE_STEPS,
         spread=None, diversity=None, units=None,
         rho_candidates=RHO_CANDIDATES, screen="fast", show=0,
         objective="absolute") -> PlanResult:
    """Plan the ``n`` grasps of an object that tolerate the most (module docstring).

    Parameters
    ----------
    object_path : str or Path
        A mesh file (any format trimesh reads; repaired and checked as a grasp file's
        ``object:`` mesh is; it must be closed) or a grasp file with an ``object:``.
    out : str or Path, optional
        Parquet file of the ranked rows (None: nothing written).
    gripper : str or Gripper
        Parallel-jaw preset or ``"H,DEPTH,PAD"`` (:func:`conegrasp.gripper.get_gripper`).
    fingers : int, optional
        k fingertip contacts (2..6) instead of the parallel jaw.
    contact : str
        Contact model (SFCe or PCwF for the jaw's pads).
    mu : float
        Friction μ0 (> 0).
    mu_s : float, optional
        Torsional friction of a full pad / fingertip (length units); default (2/3)·μ·a with a
        the gripper's pad radius (fingertips: :data:`FINGERTIP_RADIUS_REL` × the diagonal).
    n : int
        Grasps returned (fewer when fewer diverse force-closure grasps are found).
    n_candidates : int
        Candidates generated and screened.
    time_limit : float
        Seconds for the whole run (> 0).
    seed : int
        Seed of every random draw: a run is reproducible.
    workers : int
        Dask LocalCluster worker processes for the scoring (0: in this process).
    emit_specs : str or Path, optional
        Directory for one grasp file per returned grasp (``grasp_01.yaml``, ...).
    progress : bool
        Progress with rate and ETA on stderr.
    certify_time : float
        Seconds per grasp for the proof of ``rho_s_certified`` (0: no proof).
    refine_steps : int
        Local-search steps per refined grasp.
    rho_candidates : int
        Screened candidates scored for ρ^S with its proof (at most; the phase's time share
        may stop it earlier).
    objective : {"absolute", "relative"}
        What ``plan_score`` (and the ranking, the refinement and the screening order) is:
        the proven ρ^S in lengths, or ρ^S/L (``quality_length``, L half the pads' distance;
        ``screen_score`` then in units of L too).
    show : int
        Pictures of the top ``show`` grasps (PNG, :mod:`conegrasp.plan_show`; the ``[view]``
        extra): ``<out stem>_grasp_01.png``, ... beside ``out`` (else in ``emit_specs``, else
        ``plan_grasp_01.png``, ... in the working directory).
    screen : {"fast", "oracle"}
        The screening's scorer: "fast" (:mod:`conegrasp.screen`, two contacts, SFCe or PCwF;
        other hands fall back to the oracle) or "oracle" (:func:`score_candidates`).
    spread, diversity : float, optional
        Candidate spread and returned-grasp distance (object units; defaults
        :data:`SPREAD_REL` and :data:`DIVERSITY_REL` × the object's diagonal).
    units : str, optional
        Unit of a mesh file's lengths (default the gripper's, else ``mm``).

    Returns
    -------
    PlanResult

    Raises
    ------
    InputError
        A bad option or object (one line naming the field), or ``no grasp found`` (naming
        what was tried).
    """
    from .extras import require

    t0 = time.perf_counter()
    c = _check_options(object_path, gripper, fingers, contact, mu, mu_s, n, n_candidates,
                       time_limit, seed, workers, certify_time, refine_steps, rho_candidates)
    if screen not in ("fast", "oracle"):
        raise InputError("screen", "must be 'fast' or 'oracle'")
    c["screen"] = screen
    if objective not in ("absolute", "relative"):
        raise InputError("objective", "must be 'absolute' or 'relative'")
    if isinstance(show, bool) or not isinstance(show, (int, np.integer)) or show < 0:
        raise InputError("show", "must be an integer >= 0")
    if show:
        require("plan --show", "view", ("matplotlib",))
    if out is not None:
        require("plan --out", "batch", ("pyarrow",))
    grip = c["grip"]
    if units is None and grip is not None and grip.units in ("m", "mm"):
        units = grip.units
    obj = load_plan_object(object_path, units=units)
    deadline = t0 + c["time_limit"]
    phase_end = [t0 + f * c["time_limit"] for f in PHASES]
    from .gripper import torsional_friction
    if c["mu_s"] is not None:
        mu_s_full = c["mu_s"]
    elif c["fingers"] is None:
        mu_s_full = torsional_friction(c["mu"], grip.pad_radius)
    else:
        mu_s_full = torsional_friction(c["mu"], FINGERTIP_RADIUS_REL * obj.diag)
    if c["ctype"] == "PCwF":
        mu_s_full = 0.0
    opts = PlanOptions("fingertips" if c["fingers"] else "parallel-jaw", grip, c["fingers"],
                       c["ctype"], c["mu"], mu_s_full, c["n"], c["n_candidates"],
                       c["time_limit"], c["seed"], c["workers"],
                       spread if spread is not None else SPREAD_REL * obj.diag,
                       diversity if diversity is not None else DIVERSITY_REL * obj.diag,
                       c["certify_time"], c["refine_steps"], c["rho_candidates"],
                       screen=c["screen"], objective=objective)
    rng = np.random.default_rng(opts.seed)
    tried: dict = {}
    gen = fingertip_candidates if opts.fingers else antipodal_candidates
    cands = gen(obj, opts, rng, phase_end[0], tried)
    for k, cand in enumerate(cands):
        cand["id"] = k
    cut = time.perf_counter() >= phase_end[0] and len(cands) < opts.n_candidates
    what = _tried_text(opts, tried)
    if not cands:
        raise InputError("object", f"no grasp found: no candidate ({what})")
    base = {"object": obj.spec, "units": obj.units, "contact": opts.contact, "mu": opts.mu,
            "mu_s": opts.mu_s, "rho_cap": DEFAULT_RHO_CAP_REL * obj.diag, "rho_start": 0.01 * obj.diag}
    runner = _Runner(opts.workers)
    try:
        runner.start({**base, "cands": [], "scores": ["zeta0"], "certify_time": 0.0})
        # screening: the fast fixed-contact scores
        bar = RateProgress("plan: screening", len(cands), progress)
        if _fast_screening(opts):
            screened, cut2 = [], False
            chunk = 256
            for i in range(0, len(cands), chunk):
                if time.perf_counter() >= phase_end[1]:
                    cut2 = True
                    break
                rows = screen_fast(obj.surface, cands[i:i + chunk], opts.contact, opts.mu,
                                   opts.mu_s)
                screened.extend(rows)
                bar.update(len(rows))
        else:
            chunk = 16
            tasks = [{**base, "cands": cands[i:i + chunk], "scores": ["zeta0"],
                      "certify_time": 0.0} for i in range(0, len(cands), chunk)]
            screened, cut2 = runner.map(tasks, phase_end[1], bar)
        bar.update(0, force=True)
        cut = cut or cut2
        fc = [r for r in screened if r["status"] == "scored" and r["force_closure"] is True]
        rel = opts.objective == "relative"
        if rel:   # the screening's score in units of the grasp's L, as the objective
            for r in fc:
                if r.get("screen_score") is not None:
                    r["screen_score"] = float(r["screen_score"]) / float(r["quality_length"])
        if not fc:
            raise InputError("object", f"no grasp found: {len(cands)} candidates, "
                             f"{len(screened)} screened, none force-closure ({what})")
        fc.sort(key=_sort_key)
        first = _diverse(fc, len(fc), opts.diversity)
        ids = {r["grasp"] for r in first}
        chosen = (first + [r for r in fc if r["grasp"] not in ids])[:opts.rho_candidates]
        # ρ^S with its proof
        rtasks = [{**base, "cands": [r["candidate"]], "scores": ["zeta0", "mu_min", "rho_s"],
                   "certify_time": opts.certify_time} for r in chosen]
        bar = RateProgress("plan: rho_s", len(rtasks), progress)
        rho_rows, cut3 = runner.map(rtasks, phase_end[2], bar)
        bar.update(0, force=True)
        cut = cut or cut3
        for r in rho_rows:
            r["stage"] = "rho_s"
        # refinement
        refined, steps, cut4 = _refine(obj, opts, rho_rows, runner, base, rng, phase_end[3],
                                       progress, len(cands))
        cut = cut or cut4
        by_id = {r["grasp"]: r for r in fc}
        for r in rho_rows + refined:
            by_id[r["grasp"]] = r
        pool = [r for r in by_id.values() if r["status"] == "scored" and r["force_closure"] is True]
        for r in pool:
            r.setdefault("stage", "screened")
            r["plan_score"], r["plan_score_source"] = _objective(r, rel)
        pool.sort(key=_sort_key)
        final = _diverse(pool, opts.n, opts.diversity)
        final = _rescore_fast(final, runner, base)
        final, cut5 = _final_proofs(final, opts, runner, base, deadline, progress)
        cut = cut or cut5
    finally:
        runner.close()
    for k, r in enumerate(final):
        r["rank"] = k + 1
        r["hand"] = opts.hand
    specs = []
    if emit_specs is not None:
        specs = write_specs(final, obj, opts, emit_specs)
    res = PlanResult(None, [], len(cands), len(screened), len(fc), len(rho_rows), steps,
                     specs, 0.0, cut, runner.workers, tried)
    res.rows = [_public_row(r) for r in final]
    res.time = time.perf_counter() - t0
    if out is not None:
        res.out = write_plan(res.rows, out, {"object": obj.spec, "units": obj.units,
                                             "options": _options_meta(opts)})
    if show:
        from .plan_show import show_grasps

        stem = (Path(out).with_suffix("") if out is not None else
                Path(emit_specs) / "plan" if emit_specs is not None else Path("plan"))
        res.pictures = show_grasps(res.rows, obj.mesh, stem, int(show),
                                   gripper=opts.gripper if opts.fingers is None else None,
                                   mu=opts.mu)
    return res


def _final_proofs(final: list, opts, runner, base: dict, deadline: float, progress) -> tuple:
    """Prove again, with :data:`FINAL_PROOF_FACTOR` × the proof budget, the returned grasps
    whose proof stopped at its time limit; keep a new row when it proves more. Re-sorted."""
    rel = opts.objective == "relative"
    redo = [r for r in final if "time limit" in str(r.get("rho_s_certificate") or "")]
    if not redo or opts.certify_time <= 0 or time.perf_counter() >= deadline:
        return final, False
    tasks = [{**base, "cands": [r["candidate"]], "scores": ["zeta0", "mu_min", "rho_s"],
              "certify_time": FINAL_PROOF_FACTOR * opts.certify_time} for r in redo]
    bar = RateProgress("plan: final proofs", len(tasks), progress)
    rows, cut = runner.map(tasks, deadline, bar)
    bar.update(0, force=True)
    new = {r["grasp"]: r for r in rows if r["status"] == "scored" and r["force_closure"] is True}
    out = []
    for r in final:
        n = new.get(r["grasp"])
        if n is not None and (_objective(n, rel)[0] or 0.0) > (_objective(r, rel)[0] or 0.0):
            n["stage"] = r["stage"]
            n["plan_score"], n["plan_score_source"] = _objective(n, rel)
            r = n
        out.append(r)
    out.sort(key=_sort_key)
    return out, cut


def _rescore_fast(final: list, runner, base: dict) -> list:
    """Rows of the fast screening among the returned grasps, scored again by the oracle
    (``zeta0``, ``mu_min``, ``quality_normalized`` as the batch computes them), so that every
    returned row carries the batch's values; their plan keys are kept."""
    redo = [r for r in final if r.get("stage_scores") == "fast"]
    if not redo:
        return final
    tasks = [{**base, "cands": [r["candidate"]], "scores": ["zeta0", "mu_min"],
              "certify_time": 0.0} for r in redo]
    rows, _ = runner.map(tasks, math.inf, RateProgress("plan: rescore", len(tasks), False))
    new = {r["grasp"]: r for r in rows}
    out = []
    for r in final:
        n = new.get(r["grasp"])
        if r.get("stage_scores") == "fast" and n is not None and n["status"] == "scored":
            for k in ("stage", "plan_score", "plan_score_source"):
                n[k] = r.get(k)
            r = n
        out.append(r)
    return out


def _tried_text(opts, tried) -> str:
    if not tried:
        return "nothing sampled"
    return ", ".join(f"{k} {v}" for k, v in tried.items())


def _diverse(rows: list, n: int, dmin: float) -> list:
    """Greedily the first ``n`` of ``rows`` (in order) no two within ``dmin`` in contact distance."""
    out = []
    for r in rows:
        if len(out) >= n:
            break
        p = np.asarray(r["contact_positions"], float)
        if all(contact_distance(p, np.asarray(q["contact_positions"], float)) >= dmin for q in out):
            out.append(r)
    return out


def _perturb(obj, opts: PlanOptions, cand: dict, rng, tried: dict) -> dict | None:
    """A local-search step from a candidate (module docstring, step 4); None if infeasible."""
    sigma = REFINE_SHIFT_REL * obj.diag
    if opts.fingers is None:
        T = np.asarray(cand["pose"], float).reshape(4, 4)
        p = np.asarray(cand["positions"], float)
        centre = p.mean(axis=0)
        w = rng.standard_normal(3) * math.radians(REFINE_ANGLE_DEG)
        from scipy.spatial.transform import Rotation

        R = Rotation.from_rotvec(w).as_matrix()
        T2 = np.eye(4)
        T2[:3, :3] = R @ T[:3, :3]
        T2[:3, 3] = centre + R @ (T[:3, 3] - centre) + sigma * rng.standard_normal(3)
        return jaw_candidate(obj, opts.gripper, hand_body(opts.gripper), T2, tried)
    out = []
    for i, (p, nrm) in enumerate(zip(cand["positions"], cand["normals"])):
        nrm = np.asarray(nrm, float)
        d = sigma * rng.standard_normal(3)
        d -= (d @ nrm) * nrm
        try:
            out.append(obj.surface.snap(np.asarray(p) + d, where=f"contacts[{i}]"))
        except InputError:
            return None
    return {"positions": [q[0].tolist() for q in out], "normals": [q[1].tolist() for q in out],
            "faces": list(cand["faces"]), "torsion_scale": list(cand["torsion_scale"]),
            "fraction": None, "pose": None, "width": None}


def _refine(obj, opts, rho_rows, runner, base, rng, deadline, progress, next_id):
    """Hill climb from the best ρ^S rows: rounds of one perturbation per worker per grasp."""
    rel = opts.objective == "relative"
    tops = sorted([r for r in rho_rows if r["status"] == "scored" and r["force_closure"]],
                  key=lambda r: -(_objective(r, rel)[0] or 0.0))[:REFINE_TOP]
    if not tops or opts.refine_steps == 0:
        return [], 0, False
    best = {k: r for k, r in enumerate(tops)}
    per_round = max(1, runner.workers)
    rounds = max(1, math.ceil(opts.refine_steps / per_round))
    bar = RateProgress("plan: refine", rounds * per_round * len(best), progress)
    steps, cut, tried = 0, False, {}
    for _ in range(rounds):
        if time.perf_counter() >= deadline:
            cut = True
            break
        tasks, owner = [], {}
        for k, r in best.items():
            for _ in range(per_round):
                cand = _perturb(obj, opts, r["candidate"], rng, tried)
                if cand is None:
                    bar.update(1)
                    continue
                cand["id"] = next_id
                next_id += 1
                tasks.append({**base, "cands": [cand], "scores": ["zeta0", "mu_min", "rho_s"],
                              "certify_time": opts.certify_time})
                owner[cand["id"]] = k
        rows, c = runner.map(tasks, deadline, bar)
        cut = cut or c
        steps += len(rows)
        for row in rows:
            k = owner[row["grasp"]]
            if row["status"] != "scored" or row["force_closure"] is not True:
                continue
            if (_objective(row, rel)[0] or 0.0) > (_objective(best[k], rel)[0] or 0.0):
                row["stage"] = "refined"
                best[k] = row
    bar.update(0, force=True)
    return [r for r in best.values() if r.get("stage") == "refined"], steps, cut


# ---------------------------------------------------------------------------
# output
# ---------------------------------------------------------------------------

_PUBLIC = ("rank", "grasp", "stage", "hand", "status", "plan_score", "plan_score_source",
           "screen_score", "rho_upper_regular",
           "pose", "width", "contact_positions", "contact_normals", "contact_faces",
           "contact_mu_s", "force_closure", "zeta0", "mu_min", "quality_normalized",
           "quality_length", "rank_score", "rho_s", "rho_s_rel", "rho_s_certified",
           "rho_s_upper_certified", "rho_s_bracket_ratio", "rho_s_certificate", "rho_s_status",
           "rho_s_evaluations", "pad_contact_fraction", "time", "time_zeta0", "time_mu_min",
           "time_rho_s", "time_certificate", "spec")


def _public_row(r: dict) -> dict:
    out = {k: r.get(k) for k in _PUBLIC}
    for k in ("rho_s_upper_certified",):   # inf stays inf (no witness up to the cap)
        if out[k] is not None:
            out[k] = float(out[k])
    return out


def _options_meta(opts: PlanOptions) -> dict:
    from dataclasses import asdict
    d = asdict(opts)
    d["gripper"] = None if opts.gripper is None else asdict(opts.gripper)
    return d


def _schema():
    import pyarrow as pa

    f64, i64, s, b = pa.float64(), pa.int64(), pa.string(), pa.bool_()
    lf = pa.list_(f64)
    llf = pa.list_(lf)
    types = {"rank": i64, "grasp": i64, "stage": s, "hand": s, "status": s, "plan_score": f64,
             "plan_score_source": s, "screen_score": f64, "rho_upper_regular": f64, "pose": lf, "width": f64, "contact_positions": llf,
             "contact_normals": llf, "contact_faces": pa.list_(i64), "contact_mu_s": lf,
             "force_closure": b, "zeta0": f64, "mu_min": f64, "quality_normalized": f64,
             "quality_length": f64, "rank_score": f64, "rho_s": f64, "rho_s_rel": f64,
             "rho_s_certified": f64, "rho_s_upper_certified": f64, "rho_s_bracket_ratio": f64,
             "rho_s_certificate": s, "rho_s_status": s, "rho_s_evaluations": i64,
             "pad_contact_fraction": lf, "time": f64, "time_zeta0": f64, "time_mu_min": f64,
             "time_rho_s": f64, "time_certificate": f64, "spec": s}
    return pa.schema([(k, types[k]) for k in _PUBLIC])


def write_plan(rows: list, out, meta: dict) -> Path:
    """Write the ranked rows to one Parquet file (``meta`` as JSON in its schema metadata)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out)
    if out.exists() and out.is_dir():
        raise InputError("out", f"{out} is a directory; give a file such as plan.parquet")
    table = pa.Table.from_pylist(rows, schema=_schema())
    table = table.replace_schema_metadata({b"conegrasp.plan": json.dumps(meta, default=str)})
    tmp = out.with_name(f".{out.name}.tmp")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(table, tmp)
        tmp.replace(out)
    except OSError as exc:
        raise InputError("out", f"cannot write {out}: {exc.strerror or exc.__class__.__name__}") from None
    return out


def grasp_spec(row: dict, obj: _PlanObject, opts: PlanOptions) -> dict:
    """The grasp file of a returned grasp: the object mesh and its contacts, which ``check``,
    ``tolerance`` and ``show`` load into the problem the planner scored."""
    contacts = []
    mus = row.get("contact_mu_s") or [0.0] * len(row["contact_positions"])
    for i, (p, nrm, ms) in enumerate(zip(row["contact_positions"], row["contact_normals"], mus)):
        c = {"type": opts.contact, "position": [float(x) for x in p],
             "normal": [float(x) for x in nrm], "mu": float(opts.mu)}
        if opts.contact in ("SFCe", "SFCl"):
            c["mu_s"] = _round_mu_s(float(ms))
        contacts.append(c)
    spec = {"name": f"plan-{row['rank']:02d}",
            "description": (f"conegrasp plan: rank {row['rank']}, {opts.hand}, "
                            f"plan_score {row.get('plan_score')}"),
            "units": obj.units, "rho_upper": float(f"{DEFAULT_RHO_CAP_REL * obj.diag:.12g}"),
            "object": dict(obj.spec), "contacts": contacts}
    return spec


def write_specs(rows: list, obj: _PlanObject, opts: PlanOptions, directory) -> list[str]:
    """One YAML grasp file per row in ``directory`` (``grasp_01.yaml``, ...); sets ``row["spec"]``."""
    import yaml

    d = Path(directory)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError("emit_specs", f"cannot create {d}: {exc.strerror or exc}") from None
    paths = []
    for r in rows:
        p = d / f"grasp_{r['rank']:02d}.yaml"
        text = yaml.safe_dump(grasp_spec(r, obj, opts), sort_keys=False, default_flow_style=None,
                              width=200)
        try:
            p.write_text(text)
        except OSError as exc:
            raise InputError("emit_specs", f"cannot write {p}: {exc.strerror or exc}") from None
        r["spec"] = str(p)
        paths.append(str(p))
    return paths
