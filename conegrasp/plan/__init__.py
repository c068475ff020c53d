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
   is scored again by the oracle, :meth:`PlanRun.rescore_fast`), else (``screen="oracle"``, k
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

The package's modules: :mod:`~conegrasp.plan.options` (:class:`PlanOptions`, the constants),
:mod:`~conegrasp.plan.objects` (the object), :mod:`~conegrasp.plan.scoring` (the batch's scores
and the fast screening of candidates, in this process or on Dask), :mod:`~conegrasp.plan.phases`
(the run, step by step) and :mod:`~conegrasp.plan.output` (the result, the Parquet file, the
grasp files); the candidates are :mod:`conegrasp.plan_candidates`'s, the pictures
:mod:`conegrasp.plan_show`'s.
"""


from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..batch import DEFAULT_RHO_CAP_REL  # noqa: F401
from ..errors import InputError
from ..plan_candidates import (antipodal_candidates, contact_distance,  # noqa: F401
                               fingertip_candidates, hand_body, hand_collides, jaw_candidate)
from .objects import PlanObject, load_plan_object
from .options import (CERTIFY_TIME, DIVERSITY_REL, FINAL_PROOF_FACTOR,  # noqa: F401
                      FINGERTIP_RADIUS_REL, PHASES, REFINE_ANGLE_DEG, REFINE_SHIFT_REL,
                      REFINE_STEPS, REFINE_TOP, RHO_CANDIDATES, SPREAD_REL, PlanOptions)
from .output import (PUBLIC, PlanResult, grasp_spec, public_row, round_mu_s,  # noqa: F401
                     write_plan, write_specs)
from .phases import PlanRun, diverse, objective_value, sort_key  # noqa: F401
from .scoring import candidate_problem, score_candidates, screen_fast  # noqa: F401


def plan(object_path, out=None, options: PlanOptions | None = None, *, emit_specs=None,
         progress: bool = True, show: int = 0, **settings) -> PlanResult:
    """Plan the ``n`` grasps of an object that tolerate the most (module docstring).

    The documented public entry point: the settings are a :class:`PlanOptions` value
    (``options``), or its fields as keywords (``plan(path, out, gripper="franka-mm", n=5)``;
    keywords given with ``options`` replace its fields), checked once here.

    Parameters
    ----------
    object_path : str or Path
        A mesh file (any format trimesh reads; repaired and checked as a grasp file's
        ``object:`` mesh is; it must be closed) or a grasp file with an ``object:``.
    out : str or Path, optional
        Parquet file of the ranked rows (None: nothing written).
    options : PlanOptions, optional
        The settings (default ``PlanOptions()``: the command line's defaults).
    emit_specs : str or Path, optional
        Directory for one grasp file per returned grasp (``grasp_01.yaml``, ...).
    progress : bool
        Progress with rate and ETA on stderr.
    show : int
        Pictures of the top ``show`` grasps (PNG, :mod:`conegrasp.plan_show`; the ``[view]``
        extra): ``<out stem>_grasp_01.png``, ... beside ``out`` (else in ``emit_specs``, else
        ``plan_grasp_01.png``, ... in the working directory).
    **settings
        :class:`PlanOptions` fields (``gripper``, ``fingers``, ``contact``, ``mu``, ``mu_s``,
        ``n``, ``n_candidates``, ``time_limit``, ``seed``, ``workers``, ``certify_time``,
        ``refine_steps``, ``rho_candidates``, ``spread``, ``diversity``, ``units``,
        ``screen``, ``objective``, ``normals``).

    Returns
    -------
    PlanResult

    Raises
    ------
    InputError
        A bad option or object (one line naming the field), or ``no grasp found`` (naming
        what was tried).
    TypeError
        A keyword that is not a :class:`PlanOptions` field.
    """
    from ..extras import require

    t0 = time.perf_counter()
    opts = PlanOptions.from_keywords(options, settings)
    if object_path is None or not str(object_path):
        raise InputError("object", "give a mesh file or a grasp file with an 'object:' mesh")
    opts = opts.checked()
    if isinstance(show, bool) or not isinstance(show, (int, np.integer)) or show < 0:
        raise InputError("show", "must be an integer >= 0")
    if show:
        require("plan --show", "view", ("matplotlib",))
    if out is not None:
        require("plan --out", "batch", ("pyarrow",))
    obj = load_plan_object(object_path, units=opts.units, normals=opts.normals)
    opts = opts.resolved(obj.diag)
    run = PlanRun(obj, opts, t0, progress)
    final = run.execute()
    for k, r in enumerate(final):
        r["rank"] = k + 1
        r["hand"] = opts.hand
    specs = write_specs(final, obj, opts, emit_specs) if emit_specs is not None else []
    res = PlanResult(None, [public_row(r) for r in final], len(run.cands), len(run.screened),
                     len(run.fc), len(run.rho_rows), run.steps, specs, 0.0, run.cut,
                     run.runner.workers, run.tried, phase_times=run.phase_times)
    res.time = time.perf_counter() - t0
    if out is not None:
        res.out = write_plan(res.rows, out, {"object": obj.spec, "units": obj.units,
                                             "options": opts.to_meta()})
    if show:
        from ..plan_show import show_grasps

        stem = (Path(out).with_suffix("") if out is not None else
                Path(emit_specs) / "plan" if emit_specs is not None else Path("plan"))
        res.pictures = show_grasps(res.rows, obj.mesh, stem, int(show),
                                   gripper=opts.gripper if opts.fingers is None else None,
                                   mu=opts.mu)
    return res
