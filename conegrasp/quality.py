"""A unit- and origin-free grasp quality: ζ* with lengths in units of the grasp's size.

Why ζ* needs it
    ζ* = max over unit twists u = [ε; φ] of min_i ζ_i(u) mixes a translation
    ε (length) with a rotation φ (per length) under one norm, and the
    torques r × f are taken about the coordinate origin. Its *sign* (the
    force-closure verdict) depends on neither, but its *value* does: the same
    grasp gives ζ* = −0.405 with positions in mm and −0.0043 in m, and moving
    the origin away from the object changes it too (the torque part grows
    with the lever arm). Raw ζ* values therefore compare grasps only on one
    object, in one unit, about one origin.

What is computed
    As in Ferrari and Canny's quality, where torques are divided by a
    characteristic length so that forces and torques compare, every length
    is measured from the centroid c of the planned contacts in units of
    L = the largest distance of a planned contact from c: positions
    r → (r − c)/L and μ_s → μ_s/L (μ_s is a length). ζ* of that rescaled
    grasp (by the fixed-contact oracle) is ``quality_normalized``: it is
    dimensionless, unchanged by the length unit, by a rigid motion of the
    scene and by the choice of origin, and has the verdict's sign. It is
    evaluated at the placement r* the search reports (the worst placement
    found for the raw problem); the worst placement of the rescaled problem
    could differ, as the two maximise different functions, so it is a
    quality of that placement, not a separately searched worst case.

Batch columns built on it (:func:`batch_scores`)
    ``quality_normalized`` as above, at the planned contacts;
    ``rho_s_rel`` = ρ^S / L, the tolerated contact-position error as a
    fraction of the same length L (for two pads L is half the distance
    between the contacts); ``push_ratio`` (:func:`push_angles`, pose datasets:
    the largest angle between a pad's push and its contact's normal over the
    friction angle); ``rank_score`` (:func:`rank_score`), the recommended
    column to sort by, best first.
"""

from __future__ import annotations

import math

import numpy as np

from .cones.models import Contact
from .grasp import Grasp


def normalization(grasp: Grasp) -> tuple[np.ndarray, float]:
    """Centroid c (3,) of the planned contacts and their characteristic length L > 0.

    L is the largest distance of a planned contact from c (1 if all coincide).
    """
    p = grasp.positions
    c = p.mean(axis=0)
    L = float(np.max(np.linalg.norm(p - c, axis=1)))
    return c, (L if L > 0 else 1.0)


def normalized_grasp(grasp: Grasp, placement=None, normals=None) -> Grasp:
    """The grasp (optionally at another placement) with lengths in units of L from c."""
    c, L = normalization(grasp)
    placement = grasp.positions if placement is None else np.asarray(placement, float)
    normals = grasp.normals if normals is None else np.asarray(normals, float)
    return Grasp(tuple(Contact(k.type, (r - c) / L, n, k.mu, k.mu_s / L, k.name)
                       for k, r, n in zip(grasp.contacts, placement, normals)), grasp.name)


def normalized_zeta(grasp: Grasp, kappa: float = 1.0, placement=None, normals=None) -> float:
    """ζ* of :func:`normalized_grasp` by the fixed-contact oracle (``quality_normalized``);
    None when the oracle gives no finite value."""
    from .oracle import Oracle

    q = float(Oracle().test(normalized_grasp(grasp, placement, normals), kappa).zeta_star)
    return q if math.isfinite(q) else None


def push_angles(grasp: Grasp, directions) -> np.ndarray:
    """Each pad's angle (radians) between the direction the jaw pushes it (``directions``,
    (m, 3) unit vectors, :meth:`conegrasp.gripper.Gripper.pads`) and its contact's inward
    normal, over the contact's friction angle atan μ: a pad pushed within its friction cone
    has a ratio below 1 (see :func:`rank_score`)."""
    d = np.asarray(directions, float).reshape(-1, 3)
    n = grasp.normals
    cos = np.einsum("ij,ij->i", d, n) / (np.linalg.norm(d, axis=1) * np.linalg.norm(n, axis=1))
    angle = np.arccos(np.clip(cos, -1.0, 1.0))
    with np.errstate(divide="ignore", invalid="ignore"):   # μ = 0: inf (nan at angle 0)
        return angle / np.arctan(np.array([float(c.mu) for c in grasp.contacts]))


def rank_score(quality: float | None, gravity: float | None = None,
               pad_fraction=None, push_ratio=None) -> float | None:
    """The recommended ranking column (larger is better).

    Without the ``gravity`` score: ``−quality_normalized``, the radius of the
    largest ball of wrenches (forces, and torques in units of the grasp's
    size L) that the contacts resist with unit total normal force; positive
    for force-closure, negative (minus the distance to closure) for a grasp
    that is not.

    With it (the object's mass and the gripper's force known): a
    force-closure grasp ranks by ``gravity``, the largest multiple of the
    object's weight it holds in the worst direction with the gripper's
    force. That is the margin against the load a lift puts on the grasp,
    which −``quality_normalized`` (unit normal force, no weight, torques
    weighted by 1/L) does not measure: two grasps of equal wrench ball hold
    very different loads when one pinches far from the centre of mass or
    with a small patch. A grasp that is not force-closure keeps its
    negative −``quality_normalized``, below every force-closure grasp. Both
    parts are unit-free. None when ``quality`` is None.

    With the pads' touched shares (``pad_fraction``, the batch's
    ``pad_contact_fraction`` of a gripper's pads): a force-closure grasp's
    value (``gravity``, else −``quality_normalized``) is multiplied by the
    smaller share, so that of two grasps with equal margins the one whose
    pads both sit on the object ranks first. The contact model takes a pad
    touching with a sliver (a pad on a rim, a corner or a facet edge: an
    edge–face contact with the pad's own normal, or a pad hanging over the
    end of a face) at its word, and that is where it and the physics
    disagree most: against the MuJoCo lift-and-shake labels of
    ``experiments/score_vs_success.py`` the smaller touched share ranks the
    force-closure grasps better than ``gravity`` on six of seven objects
    (docs/batch.md). The factor is an empirical discount chosen on those
    labels (seeds 0–3) and checked on held-out ones, not a mechanical
    model; the verdict (the sign) is unchanged, and a grasp that is not
    force-closure is not discounted.

    With the directions the jaws push the pads (``push_ratio``, the largest
    of :func:`push_angles`): a grasp that is not force-closure ranks by
    −``push_ratio``, the largest angle between a pad's push and its
    contact's normal in units of the friction angle (below −1: some pad is
    pushed outside its friction cone), instead of −``quality_normalized``.
    The point-contact cones need the forces of two pads to meet along the
    line between the contacts; a flat pad pressed on a patch also carries
    couples about its own plane, and then a squeeze holds when each pad's
    push lies in its cone, wherever under the pad the contact is. Among the
    grasps of the MuJoCo test that are not force-closure, the ones just past
    the friction limit that hold are told apart from the ones that squirt
    out of the jaws by that angle better than by the distance to closure
    (docs/batch.md). A ratio of exactly 0 falls back to
    −``quality_normalized``, so that a grasp that is not force-closure stays
    strictly below 0.
    """
    if quality is None or not math.isfinite(quality):
        return None
    r = -float(quality)
    if r <= 0:
        if push_ratio is not None and math.isfinite(push_ratio) and push_ratio > 0:
            return -float(push_ratio)
        return r
    if gravity is not None and math.isfinite(gravity):
        r = max(0.0, float(gravity))
    if pad_fraction is not None:
        f = np.asarray(pad_fraction, float)
        if f.size and np.all(np.isfinite(f)):
            r *= float(np.clip(f.min(), 0.0, 1.0))
    return r


def batch_scores(grasp: Grasp, *, zeta: bool, rho_s: float | None = None,
                 gravity: float | None = None, pad_fraction=None,
                 push_directions=None) -> dict:
    """The unit- and origin-free batch columns of one grasp (see the module docstring).

    Parameters
    ----------
    grasp : Grasp
        The planned contacts (the batch's nominal grasp).
    zeta : bool
        Compute ``quality_normalized`` (one oracle test) and ``rank_score``.
    rho_s : float, optional
        ρ^S in the grasp's length unit, for ``rho_s_rel``.
    gravity : float, optional
        The ``gravity`` score, for ``rank_score``.
    pad_fraction : sequence of float, optional
        The pads' touched shares (``pad_contact_fraction``), for ``rank_score``.
    push_directions : (m, 3) float, optional
        The directions the jaws push the pads, for ``push_ratio`` (the largest of
        :func:`push_angles`) and ``rank_score``.
    """
    _, L = normalization(grasp)
    out = {"quality_length": L}
    push = None
    if push_directions is not None:
        push = float(np.max(push_angles(grasp, push_directions)))
        out["push_ratio"] = push
    if zeta:
        q = normalized_zeta(grasp)
        out["quality_normalized"] = q
        out["rank_score"] = rank_score(q, gravity, pad_fraction, push)
    if rho_s is not None and math.isfinite(rho_s):
        out["rho_s_rel"] = float(rho_s) / L
    return out


def normalized_quality(problem, placement, normals, kappa: float) -> dict:
    """JSON keys ``quality_normalized`` (ζ* of the rescaled grasp at r*) and
    ``quality_length`` (L, in the problem's unit); see the module docstring."""
    _, L = normalization(problem.grasp)
    return {"quality_normalized": normalized_zeta(problem.grasp, kappa, placement, normals),
            "quality_length": L}
