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


def normalized_quality(problem, placement, normals, kappa: float) -> dict:
    """JSON keys ``quality_normalized`` (ζ* of the rescaled grasp at r*) and
    ``quality_length`` (L, in the problem's unit); see the module docstring."""
    from .oracle import Oracle

    c, L = normalization(problem.grasp)
    res = Oracle().test(normalized_grasp(problem.grasp, placement, normals), kappa)
    q = float(res.zeta_star)
    return {"quality_normalized": q if math.isfinite(q) else None, "quality_length": L}
