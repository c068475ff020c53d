"""The planner's settings: :class:`PlanOptions`, checked once at :func:`conegrasp.plan.plan`.

A :class:`PlanOptions` is what a caller gives (defaults as the command line's); its
:meth:`~PlanOptions.checked` copy has every value validated (one line naming the field on a
bad one) and the gripper resolved, and :meth:`~PlanOptions.resolved` fills in what depends on
the object (μ_s of a full pad, the spread and diversity in the object's unit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from ..errors import InputError

SPREAD_REL = 0.02
"""Default candidate spread (Poisson-disc radius in contact distance), × the object's diagonal."""

DIVERSITY_REL = 0.08
"""Default distance between two returned grasps (contact distance), × the object's diagonal."""

FINGERTIP_RADIUS_REL = 0.02
"""k fingertips: the fingertip radius for μ_s = (2/3)·μ·a, × the object's diagonal."""

PHASES = (0.30, 0.05 / 0.70, 0.35 / 0.65, 0.5)
"""Shares of the time left at its start that candidate generation, screening, ρ^S and the
refinement may take (the rest is the final proofs'): they end at 30 %, 35 %, 70 % and 85 % of
``time_limit`` when every phase takes its share (the fast screening takes milliseconds, and
what it ranks predicts the proven ρ^S well, so generation has most of the first third); a
phase that ends early leaves its time to the later ones in these proportions."""

REFINE_TRIALS = 8
"""Refinement of a two-pad grasp: perturbations drawn per step, screened by the fast
screening; the one with the largest ``screen_score`` is the step."""

SCREENED_STEPS = 8
"""Refinement of a two-pad grasp: screened steps per ``refine_steps`` (a step costs its pad
closings, not a ρ^S)."""

REFINE_GROW, REFINE_SHRINK = 1.5, 0.7
"""A refinement step's scale grows by the first factor after a step that improved, shrinks by
the second after one that did not (within :data:`REFINE_SCALE`)."""

REFINE_SCALE = (0.2, 2.0)
"""Bounds of a refined grasp's step scale (× :data:`REFINE_ANGLE_DEG`, :data:`REFINE_SHIFT_REL`)."""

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

SCREENS = ("fast", "oracle")
OBJECTIVES = ("absolute", "relative")
RHO_METHODS = ("bracket", "local")


@dataclass(frozen=True)
class PlanOptions:
    """The planner's settings (:func:`conegrasp.plan.plan`'s keywords; the defaults are the
    command line's).

    Attributes
    ----------
    gripper : str or Gripper
        Parallel-jaw preset or ``"H,DEPTH,PAD"`` (:func:`conegrasp.gripper.get_gripper`);
        with ``fingers``, optional.
    fingers : int, optional
        k fingertip contacts (2..6) instead of the parallel jaw.
    contact : str
        Contact model (SFCe or PCwF for the jaw's pads; fingertips also SFCl).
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
        Seed of every random draw.
    workers : int
        Dask LocalCluster worker processes for the scoring (0: in this process).
    certify_time : float
        Seconds per grasp for the proof of ``rho_s_certified`` (0: no proof).
    refine_steps : int
        Local-search steps per refined grasp.
    rho_candidates : int
        Screened candidates scored for ρ^S with its proof (at most).
    spread, diversity : float, optional
        Candidate spread and returned-grasp distance (object units; defaults
        :data:`SPREAD_REL` and :data:`DIVERSITY_REL` × the object's diagonal).
    units : str, optional
        Unit of a mesh file's lengths (default the gripper's, else ``mm``).
    screen : {"fast", "oracle"}
        The screening's scorer (:mod:`conegrasp.screen` for two contacts, else the oracle).
    objective : {"absolute", "relative"}
        ``plan_score``: the proven ρ^S, or ρ^S over the grasp's L (``quality_length``).
    normals : str
        The mesh surface's normals (as a grasp file's ``object: normals``).
    rho_method : {"bracket", "local"}
        How ρ^S and its proof are found (``ScoreOptions.rho_method`` of the batch):
        ``"bracket"`` (default) proves two soft pads at Nguyen's radius and looks for a
        witness within 1 % above it (Algorithm 2 only where that does not close);
        ``"local"`` runs the batch's default, Algorithm 2 and then its proof.
    rho_upper : float, optional
        The largest ρ^U of the ρ^S searches (object units). Default none beyond the contacts'
        regular radius (no region passes a sharp edge, so ρ^S is at most it; on a smooth
        closed surface the grasp's scale): the planner looks for the largest ρ^S, and a cap
        would rank every grasp that reaches it equal (the batch caps at 0.1 × the diagonal,
        which hides, for one, a 32-gon cylinder's end-to-end pinch at 0.20 × its diagonal).
    fill_time : bool
        Spend the whole ``time_limit``: the refinement goes on past ``refine_steps`` (then a
        minimum) until the time left is what the final proofs need.
    """

    gripper: object = "franka"
    fingers: int | None = None
    contact: str = "SFCe"
    mu: float = 0.5
    mu_s: float | None = None
    n: int = 10
    n_candidates: int = 300
    time_limit: float = 60.0
    seed: int = 0
    workers: int = 0
    certify_time: float = CERTIFY_TIME
    refine_steps: int = REFINE_STEPS
    rho_candidates: int = RHO_CANDIDATES
    spread: float | None = None
    diversity: float | None = None
    units: str | None = None
    screen: str = "fast"
    objective: str = "absolute"
    normals: str = "faces"
    fill_time: bool = False
    rho_method: str = "bracket"
    rho_upper: float | None = None

    @property
    def hand(self) -> str:
        """``"fingertips"`` or ``"parallel-jaw"``."""
        return "fingertips" if self.fingers else "parallel-jaw"

    @property
    def relative(self) -> bool:
        """Is ``plan_score`` ρ^S/L?"""
        return self.objective == "relative"

    @classmethod
    def from_keywords(cls, options: "PlanOptions | None", settings: dict) -> "PlanOptions":
        """``options`` (default: the defaults) with the keywords ``settings`` replaced;
        an unknown keyword is a TypeError, as for any function."""
        names = {f.name for f in fields(cls)}
        bad = sorted(set(settings) - names)
        if bad:
            raise TypeError(f"plan() got an unexpected keyword argument {bad[0]!r}")
        if options is not None and not isinstance(options, cls):
            raise InputError("options", "must be a PlanOptions")
        return replace(options or cls(), **settings)

    def checked(self) -> "PlanOptions":
        """A copy with every value validated and normalised (the gripper a
        :class:`~conegrasp.gripper.Gripper`, counts ints, the contact's canonical name).

        Raises
        ------
        InputError
            Naming the field of a bad value.
        """
        from ..cones.models import ContactType
        from ..gripper import get_gripper
        from ..validate import as_scalar

        ctype = ContactType.parse(self.contact, "contact")
        fingers = self.fingers
        if fingers is None:
            if ctype not in (ContactType.SFCE, ContactType.PCWF):
                raise InputError("contact", "a parallel jaw's pads are SFCe or PCwF")
            grip = get_gripper(self.gripper)
        else:
            fingers = _count(fingers, "fingers", 2)
            if fingers > 6:
                raise InputError("fingers", "must be at most 6")
            if not ctype.has_friction:
                raise InputError("contact", "fingertips need friction: SFCe, SFCl or PCwF")
            grip = get_gripper(self.gripper) if self.gripper is not None else None
        mu = as_scalar(self.mu, "mu", minimum=0.0)
        if not mu > 0:
            raise InputError("mu", "must be > 0 (the antipodal sampler draws inside the "
                             "friction cone)")
        mu_s = None if self.mu_s is None else as_scalar(self.mu_s, "mu_s", minimum=0.0)
        time_limit = as_scalar(self.time_limit, "time_limit", minimum=0.0)
        if not time_limit > 0:
            raise InputError("time_limit", "must be > 0 seconds")
        certify_time = as_scalar(self.certify_time, "certify_time", minimum=0.0)
        rho_upper = None if self.rho_upper is None else as_scalar(self.rho_upper, "rho_upper",
                                                                  minimum=0.0)
        if rho_upper is not None and not (rho_upper > 0 and math.isfinite(rho_upper)):
            raise InputError("rho_upper", "must be a finite length > 0 (or none: no cap)")
        counts = {k: _count(getattr(self, k), k, lo) for k, lo in
                  (("n", 1), ("n_candidates", 1), ("seed", 0), ("workers", 0),
                   ("refine_steps", 0), ("rho_candidates", 1))}
        if self.screen not in SCREENS:
            raise InputError("screen", "must be 'fast' or 'oracle'")
        if self.objective not in OBJECTIVES:
            raise InputError("objective", "must be 'absolute' or 'relative'")
        if self.rho_method not in RHO_METHODS:
            raise InputError("rho_method", "must be 'bracket' or 'local'")
        if not isinstance(self.fill_time, (bool, np.bool_)):
            raise InputError("fill_time", "must be true or false")
        units = self.units
        if units is None and grip is not None and grip.units in ("m", "mm"):
            units = grip.units
        return replace(self, gripper=grip, fingers=fingers, contact=ctype.value, mu=mu,
                       mu_s=mu_s, time_limit=time_limit, certify_time=certify_time,
                       rho_upper=rho_upper, units=units, **counts)

    def resolved(self, diag: float) -> "PlanOptions":
        """A checked copy's values that depend on the object (its diagonal ``diag``): μ_s of a
        full pad or fingertip (0 for PCwF), the spread and the diversity in its unit."""
        from ..gripper import torsional_friction

        if self.mu_s is not None:
            mu_s = self.mu_s
        elif self.fingers is None:
            mu_s = torsional_friction(self.mu, self.gripper.pad_radius)
        else:
            mu_s = torsional_friction(self.mu, FINGERTIP_RADIUS_REL * diag)
        if self.contact == "PCwF":
            mu_s = 0.0
        return replace(self, mu_s=mu_s,
                       spread=self.spread if self.spread is not None else SPREAD_REL * diag,
                       diversity=(self.diversity if self.diversity is not None
                                  else DIVERSITY_REL * diag))

    def to_meta(self) -> dict:
        """The settings as JSON-ready data (the Parquet file's metadata)."""
        from dataclasses import asdict

        d = {"hand": self.hand, **{f.name: getattr(self, f.name) for f in fields(self)}}
        g = self.gripper
        d["gripper"] = None if g is None else asdict(g) if hasattr(g, "pad_radius") else g
        return d


def _count(v, name, lo) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
        raise InputError(name, f"must be an integer >= {lo}")
    return int(v)
