"""The paper's examples as built-in grasps.

* ``wedge`` — Example 1: a wedge with vertices V1..V6 grasped by one SFCe
  contact (C1), two PCwF (C2, C3) and four FPC (C4-C7); μ0 = 0.2,
  μ_s0 = 0.2 mm; every contact slides in the plane of its face, the faces'
  edges bounding the regular part (the paper takes ρ^U = 4).
* ``pipe`` — Example 2: an L-shaped pipe of tube radius 10 (two straight
  pieces S1, S3 joined by a quarter torus S2 of major radius 40) grasped by
  three PCwF contacts, μ0 = 0.4 (see :func:`pipe_problem`).

The paper's reported numbers are *not* here: they live in the tests and in
``conegrasp/data/paper.py`` as expectations.
"""

from __future__ import annotations

import math

import numpy as np

from ..cones.models import Contact
from ..errors import InputError
from ..grasp import Grasp
from ..uncertain import UncertainGrasp
from ..surfaces import Cylinder, Plane, Torus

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


def pipe_surfaces() -> tuple:
    """The paper's patches S1, S2, S3 of Example 2 with its parametrisations.

    S1: r = (10 cos φ1, ϕ1, 10 sin φ1 + 40), 0 ≤ ϕ1 ≤ 40 (cylinder, axis y);
    S2: r = (10 sin φ2, (10 cos φ2 + 40) cos ϕ2, (10 cos φ2 + 40) sin ϕ2),
    π/2 ≤ ϕ2 ≤ π (torus, axis x; the paper prints the second range with the
    symbol φ2, a typo); S3: r = (10 cos φ3, 10 sin φ3 − 40, ϕ3), −50 ≤ ϕ3 ≤ 0.
    Contacts touch the outside of the pipe; inward normals point to the
    tube's centre line.
    """
    s1 = Cylinder(center=(0.0, 0.0, 40.0), axis=(0.0, 1.0, 0.0), radius=10.0,
                  x_dir=(1.0, 0.0, 0.0), y_dir=(0.0, 0.0, 1.0), length_range=(0.0, 40.0))
    s2 = Torus(center=(0.0, 0.0, 0.0), axis=(1.0, 0.0, 0.0), major_radius=40.0, minor_radius=10.0,
               x_dir=(0.0, 1.0, 0.0), y_dir=(0.0, 0.0, 1.0), sweep_range=(math.pi / 2, math.pi))
    s3 = Cylinder(center=(0.0, -40.0, 0.0), axis=(0.0, 0.0, 1.0), radius=10.0,
                  x_dir=(1.0, 0.0, 0.0), y_dir=(0.0, 1.0, 0.0), length_range=(-50.0, 0.0))
    return s1, s2, s3


#: planned parameters (φ0i, ϕ0i) of the pipe's contacts (paper, Example 2)
PIPE_PARAMS = ((math.pi / 2, 30.0), (math.pi, 3 * math.pi / 4), (-math.pi / 2, -40.0))


def pipe_problem() -> UncertainGrasp:
    """Example 2 of the paper (L-shaped pipe, three PCwF, μ0 = 0.4) as an :class:`UncertainGrasp`.

    The planned points are r(φ0i, ϕ0i) on S1..S3: r01 = (0, 30, 50),
    r02 = (0, −21.2132, 21.2132), r03 = (0, −50, −40). The paper takes
    ρ^U = 3 (``rho_upper_hint``); the patches' own regular bound is 10 (the
    balls reach the ends of S1 and S3).
    """
    mu0 = 0.4
    contacts, surfaces = [], []
    for i, (surf, p) in enumerate(zip(pipe_surfaces(), PIPE_PARAMS)):
        r, n, _, _ = surf.frame(p)
        contacts.append(Contact("PCwF", r, n, mu0, 0.0, name=f"C{i + 1}", where=f"contacts[{i}]"))
        surfaces.append(surf)
    return UncertainGrasp(Grasp(tuple(contacts), "pipe"), tuple(surfaces), rho_upper_hint=3.0,
                          name="pipe")


FOUR_FINGER_POINTS = ((-30, 10, 0), (-30, -10, 0), (30, 10, 5), (30, -10, -5))


def four_finger_problem(points=FOUR_FINGER_POINTS, mu: float = 0.5,
                        name: str = "four-finger box") -> UncertainGrasp:
    """Four PCwF fingers in the planes x = ∓30 (normals ±x), each sliding in its plane: the
    grasp nobody tuned of docs/benchmarks.md. With the default points force-closure is lost
    when both pairs can merge into two antipodal points, at ρ = √125."""
    nrm = [(1, 0, 0), (1, 0, 0), (-1, 0, 0), (-1, 0, 0)]
    if len(points) != 4:
        raise InputError("points", f"four points expected, got {len(points)}")
    cs = tuple(Contact("PCwF", p, n, mu, 0.0, name=f"C{i + 1}", where=f"contacts[{i}]")
               for i, (p, n) in enumerate(zip(points, nrm)))
    return UncertainGrasp(Grasp(cs, name), tuple(Plane(c.position, c.normal) for c in cs),
                          name=name)


EXAMPLES = {"wedge": wedge_problem, "pipe": pipe_problem}


def example(name: str) -> UncertainGrasp:
    """A built-in example by name."""
    try:
        return EXAMPLES[name]()
    except KeyError:
        raise InputError("spec", f"unknown example {name!r} (built-in: {', '.join(EXAMPLES)})") from None
