"""Scoring planned candidates: the batch's scores (in this process or on Dask workers) and the
fast two-contact screening, into rows with the batch's columns."""

from __future__ import annotations

import json
import math
import time

import numpy as np

from ..errors import ConegraspError, InputError
from .output import PUBLIC, round_mu_s

_SURFACES: dict = {}

NGUYEN_REL_TOL = 0.01
"""Relative bracket of the planner's Nguyen radius (:func:`nguyen_radius`)."""


def _surface(task) -> object:
    """The task's object surface, loaded once per process."""
    from ..surfaces.mesh import load_mesh_object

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
    from ..cones.models import Contact, ContactType
    from ..grasp import Grasp
    from ..uncertain import UncertainGrasp

    ctype = ContactType.parse(contact, "contact")
    cs = []
    for i, (p, ts) in enumerate(zip(cand["positions"], cand["torsion_scale"])):
        pt, n = surface.snap(p, where=f"contacts[{i}]")
        cs.append(Contact(ctype, pt, n, mu, round_mu_s(mu_s * float(ts)) if ctype.is_soft else 0.0,
                          name=f"C{i + 1}", where=f"contacts[{i}]"))
    return UncertainGrasp(Grasp(tuple(cs), name), (surface,) * len(cs), name=name, units=units)


def score_candidates(task: dict) -> list[dict]:
    """Score a chunk of candidates (``task["cands"]``) into rows with the batch's columns."""
    from ..batch import ScoreOptions
    from ..numerics import blas_threads

    surf = _surface(task)
    opts = ScoreOptions(tuple(task["scores"]), task["contact"], task["mu"], None, None,
                        task["rho_cap"], certify_time=task["certify_time"],
                        rho_method=task.get("rho_method", "local"))
    rows = []
    with blas_threads(1):
        for cand in task["cands"]:
            t0 = time.perf_counter()
            row = dict.fromkeys(PUBLIC)
            row.update(grasp=cand["id"], status="scored")
            try:
                _score_one(surf, task, opts, cand, row)
            except Exception as exc:  # one bad candidate never stops the run
                text = (str(exc).splitlines() or [""])[0]
                row["status"], row["error"] = "error", f"{exc.__class__.__name__}: {text}"
            row["pose"], row["width"] = cand.get("pose"), cand.get("width")
            row["rho_nguyen"] = cand.get("rho_nguyen")
            row["candidate"] = cand
            row["time"] = time.perf_counter() - t0
            rows.append(row)
    return rows


def _score_one(surf, task: dict, opts, cand: dict, row: dict) -> None:
    """The batch's scores of one candidate into ``row`` (and the plan's screening columns)."""
    from ..batch import score_problem
    try:  # the μ_min hint's home after problem2 became a package
        from ..problem2 import two_contact_mu_hint
    except ImportError:
        from ..batch import two_contact_mu_hint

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


def nguyen_radius(surface, cand: dict, contact: str, mu: float, mu_s: float, units: str,
                  cap: float = math.inf, rel_tol: float = NGUYEN_REL_TOL) -> float | None:
    """The largest radius (to ``rel_tol``, at most the contacts' regular radius and ``cap``) at
    which Nguyen's condition holds on the regions' pieces of a two-pad candidate
    (:func:`conegrasp.proof.nguyen.largest_radius`: no conic program, 10–50 ms on the
    comparison's meshes); None where it does not apply (not two soft contacts). Below ρ^S, and
    equal to it where the bracket route closes; Spearman 0.99–1.00 with the proven ρ^S over 30
    random force-closure candidates on each of the comparison's five objects (the screening's
    ``screen_score`` 0.83–0.93)."""
    from ..proof import nguyen

    problem = candidate_problem(surface, cand, contact, mu, mu_s, units, "nguyen")
    g = problem.grasp
    mus, muss = g.friction(1.0)
    if not nguyen.applicable(g.types, mus, muss):
        return None
    top = min(problem.rho_upper_regular(), cap)
    if not math.isfinite(top):
        top = problem.default_rho_upper()
    got = nguyen.largest_radius(problem, top, 1.0, rel_tol=rel_tol)
    return None if got is None else float(got[0])


def screen_fast(surface, cands: list, contact: str, mu: float, mu_s: float) -> list[dict]:
    """Screening rows of two-contact candidates from :func:`conegrasp.screen.screen_two`
    (``zeta0``, ``quality_normalized``, ``mu_min``, the verdict; batched, compiled), with the
    columns :func:`score_candidates` gives a screening row. The contacts are the candidates'
    points (on the mesh) with the surface's normal on the touched face
    (:meth:`~conegrasp.surfaces.mesh.MeshSurface.normal_at`), μ_s the touched patch's as
    :func:`candidate_problem` rounds it. ``rho_upper_regular`` is the surface's regular
    radius at the contacts. ``stage_scores`` is "fast": these rows are rescored by the oracle
    before they are returned (:func:`conegrasp.plan.plan`)."""
    from ..cones.models import ContactType
    from ..quality import rank_score
    from ..screen import screen_two

    t0 = time.perf_counter()
    soft = ContactType.parse(contact, "contact").is_soft
    P = np.array([c["positions"] for c in cands], float).reshape(-1, 2, 3)
    # the surface's inward normal on the touched face, as a grasp file's contact gets it
    # (the pads' own normals may differ a little)
    N = np.array([[surface.normal_at(p, f) for p, f in zip(c["positions"], c["faces"])]
                  for c in cands], float).reshape(-1, 2, 3)
    MS = np.array([[round_mu_s(mu_s * float(t)) if soft else 0.0 for t in c["torsion_scale"]]
                   for c in cands], float).reshape(-1, 2)
    got = screen_two(P, N, mu, MS)
    dt = (time.perf_counter() - t0) / max(1, len(cands))
    rows = []
    for k, cand in enumerate(cands):
        row = dict.fromkeys(PUBLIC)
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


def fast_screening(opts) -> bool:
    """Does the fast two-contact screening (:mod:`conegrasp.screen`) apply?"""
    from ..screen import MODELS

    return opts.screen == "fast" and (opts.fingers in (None, 2)) and opts.contact in MODELS


class Runner:
    """Scores chunks in this process (``workers = 0``) or on a Dask LocalCluster."""

    def __init__(self, workers: int):
        self.workers, self.client, self.cluster = workers, None, None

    def start(self, warm_task: dict) -> None:
        if self.workers <= 0:
            return
        from ..extras import require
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
    from .. import oracle, problem2  # noqa: F401
    _surface(task)
