"""The paper's examples as built-in grasps.

* ``wedge`` — Example 1: a wedge with vertices V1..V6 grasped by one SFCe
  contact (C1), two PCwF (C2, C3) and four FPC (C4-C7); μ0 = 0.2,
  μ_s0 = 0.2 mm; every contact slides in the plane of its face, the faces'
  edges bounding the regular part (the paper takes ρ^U = 4).
* ``pipe`` — Example 2 (see :func:`pipe`).

The paper's reported numbers are *not* here: they live in the tests and in
``paper_repro/expected.py`` as expectations.
"""

from __future__ import annotations

import math

import numpy as np

from .contacts import Contact
from .errors import InputError
from .grasp import Grasp
from .problem import UncertainGrasp
from .surfaces import Plane

S3 = math.sqrt(3.0)

WEDGE_VERTICES = {
    "V1": (25.0, 50 * S3, 0.0), "V2": (-25.0, 50 * S3, 0.0), "V3": (-25.0, 0.0, 50.0),
    "V4": (25.0, 0.0, 50.0), "V5": (25.0, 0.0, 0.0), "V6": (-25.0, 0.0, 0.0),
}

#: faces of the wedge as vertex names, ordered so that the right-hand normal points outward
WEDGE_FACES = {
    "x-": ("V2", "V6", "V3"),          # x = -25
    "x+": ("V1", "V4", "V5"),          # x = +25
    "y0": ("V3", "V6", "V5", "V4"),    # y = 0
    "z0": ("V1", "V5", "V6", "V2"),    # z = 0
    "slope": ("V1", "V2", "V3", "V4"), # y + sqrt(3) z = 50 sqrt(3)
}


def _face_plane(face: str) -> Plane:
    P = np.array([WEDGE_VERTICES[v] for v in WEDGE_FACES[face]])
    outward = np.cross(P[1] - P[0], P[2] - P[0])
    return Plane(P[0], -outward, polygon=P)


def wedge_problem() -> UncertainGrasp:
    """Example 1 of the paper as an :class:`UncertainGrasp`."""
    mu0, mus0 = 0.2, 0.2
    spec = [  # (type, position, face)
        ("SFCe", (-25.0, 25.0, 15.0), "x-"),
        ("PCwF", (25.0, 25.0, 25.0), "x+"),
        ("PCwF", (25.0, 50.0, 15.0), "x+"),
        ("FPC", (-5.0, 0.0, 15.0), "y0"),
        ("FPC", (-5.0, 25.0, 0.0), "z0"),
        ("FPC", (0.0, 15 * S3, 35.0), "slope"),
        ("FPC", (0.0, 35 * S3, 15.0), "slope"),
    ]
    contacts, surfaces = [], []
    for i, (t, r, face) in enumerate(spec):
        plane = _face_plane(face)
        contacts.append(Contact(t, r, plane.normal, mu0, mus0, name=f"C{i + 1}",
                                where=f"contacts[{i}]"))
        surfaces.append(plane)
    return UncertainGrasp(Grasp(tuple(contacts), "wedge"), tuple(surfaces), rho_upper_hint=4.0,
                          name="wedge")


EXAMPLES = {"wedge": wedge_problem}


def example(name: str) -> UncertainGrasp:
    """A built-in example by name."""
    try:
        return EXAMPLES[name]()
    except KeyError:
        raise InputError("spec", f"unknown example {name!r} (built-in: {', '.join(EXAMPLES)})") from None
