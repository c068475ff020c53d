"""Seeded random grasps shared by the tests (not a test module)."""

from __future__ import annotations

import numpy as np

from conegrasp.contacts import Contact
from conegrasp.grasp import Grasp

TYPES = ("FPC", "PCwF", "SFCl", "SFCe")


def random_contact(rng, ctype=None, where="contact"):
    """A contact on a sphere-ish object around the origin, normal pointing inwards."""
    ctype = ctype if ctype is not None else TYPES[rng.integers(4)]
    n = rng.standard_normal(3)
    n /= np.linalg.norm(n)
    p = -n * rng.uniform(0.5, 2.0) + 0.4 * rng.standard_normal(3)
    return Contact(ctype, p, n, rng.uniform(0.05, 0.8), rng.uniform(0.02, 0.5), where=where)


def random_grasp(rng, m=None, types=None):
    """A grasp of m random contacts (types random unless given)."""
    rng = np.random.default_rng(rng)
    if types is None:
        m = int(rng.integers(2, 8)) if m is None else m
        types = [TYPES[rng.integers(4)] for _ in range(m)]
    return Grasp(tuple(random_contact(rng, t, f"contacts[{i}]") for i, t in enumerate(types)))


def random_rotation(rng):
    """A uniformly random rotation matrix (3, 3)."""
    Q, R = np.linalg.qr(np.random.default_rng(rng).standard_normal((3, 3)))
    Q = Q * np.sign(np.diag(R))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]
    return Q
