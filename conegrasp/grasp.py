"""Grasps: contacts → grasp matrix G (eqs. (3)-(5)), d = Gᵀu (14), κ scaling (10).

A :class:`Grasp` is a fixed set of contacts with *nominal* friction. Every
computation takes the reduction rate κ explicitly and works with the
effective friction μ = μ0/κ, μ_s = μ_s0/κ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cones.margin import contact_margins
from .cones.models import (TYPE_CODES, Contact, ContactType, effective_friction,
                           grasp_block, tangent_frame)
from .errors import InputError
from .validate import MAX_LENGTH, check_kappa, check_rho  # noqa: F401  (re-exported)


def positions_scale(positions: np.ndarray) -> float:
    """:meth:`Grasp.scale` of contacts at ``positions`` (m, 3): 1 + the largest distance of
    a contact from their centroid."""
    p = np.asarray(positions, float)
    return 1.0 + float(np.max(np.linalg.norm(p - p.mean(axis=0), axis=1)))


@dataclass(frozen=True)
class Grasp:
    """Contacts with nominal friction, at fixed positions.

    Parameters
    ----------
    contacts : sequence of Contact
    name : str
    """

    contacts: tuple[Contact, ...]
    name: str = ""

    def __post_init__(self):
        cs = tuple(self.contacts)
        if len(cs) == 0:
            raise InputError("contacts", "a grasp needs at least one contact")
        for i, c in enumerate(cs):
            if not isinstance(c, Contact):
                raise InputError(f"contacts[{i}]", f"must be a Contact, got {type(c).__name__}")
        object.__setattr__(self, "contacts", cs)

    # -- structure ---------------------------------------------------------
    @property
    def m(self) -> int:
        """Number of contacts."""
        return len(self.contacts)

    @property
    def q(self) -> int:
        """Total number of contact-force components."""
        return sum(c.q for c in self.contacts)

    @property
    def types(self) -> tuple[ContactType, ...]:
        return tuple(c.type for c in self.contacts)

    @property
    def positions(self) -> np.ndarray:
        """(m, 3) float: contact positions."""
        return np.array([c.position for c in self.contacts])

    @property
    def normals(self) -> np.ndarray:
        """(m, 3) float: unit inward normals."""
        return np.array([c.normal for c in self.contacts])

    @property
    def codes(self) -> np.ndarray:
        return np.array([TYPE_CODES[c.type] for c in self.contacts], dtype=int)

    def friction(self, kappa: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Effective (μ, μ_s) arrays after κ, eq. (10). Shapes (m,), (m,)."""
        kappa = check_kappa(kappa)
        pairs = [effective_friction(c.mu, c.mu_s, kappa) for c in self.contacts]
        return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])

    def scale(self) -> float:
        """Characteristic length: 1 + the largest distance of a contact from the centroid.

        Used to make tolerances on ζ independent of the length unit.
        """
        return positions_scale(self.positions)

    def placed(self, positions, normals=None, *, trusted: bool = False) -> "Grasp":
        """The same contacts at other positions (and normals).

        ``trusted`` skips the per-contact validation, for (m, 3) float arrays
        of points and unit normals produced by the package's own regions.
        """
        positions = np.asarray(positions, dtype=float)
        normals = self.normals if normals is None else np.asarray(normals, dtype=float)
        if trusted and positions.shape == normals.shape == (self.m, 3):
            return Grasp(tuple(c._placed(p, n) for c, p, n in
                               zip(self.contacts, positions, normals)), self.name)
        return Grasp(tuple(c.moved(p, n) for c, p, n in zip(self.contacts, positions, normals)),
                     self.name)

    def transformed(self, rotation: np.ndarray, translation: np.ndarray) -> "Grasp":
        """The grasp after a rigid motion x → R x + p of the whole scene."""
        R = np.asarray(rotation, dtype=float)
        p = np.asarray(translation, dtype=float)
        return self.placed(self.positions @ R.T + p, self.normals @ R.T)

    # -- matrices ------------------------------------------------------------
    def frames(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Tangent pairs (o_i, t_i) for each contact."""
        return [tangent_frame(c.normal) for c in self.contacts]

    def grasp_matrix(self) -> np.ndarray:
        """(6, q) float: G = [G_1 ... G_m], eqs. (3)-(5)."""
        return np.concatenate([grasp_block(c.type, c.position, c.normal, o, t)
                               for c, (o, t) in zip(self.contacts, self.frames())], axis=1)

    def block_slices(self) -> list[slice]:
        """Column slice of each contact's block in G."""
        out, k = [], 0
        for c in self.contacts:
            out.append(slice(k, k + c.q))
            k += c.q
        return out

    def movement(self, u: np.ndarray) -> np.ndarray:
        """(q,) float: total functional movement d = Gᵀu, eq. (14)."""
        return self.grasp_matrix().T @ np.asarray(u, dtype=float)

    def margins(self, u: np.ndarray, kappa: float = 1.0) -> np.ndarray:
        """(m,) float: ζ_i(u) of every contact (Algorithm 1, step 2)."""
        mu, mu_s = self.friction(kappa)
        return contact_margins(np.asarray(u, dtype=float), self.positions, self.normals, self.codes, mu, mu_s)

    def margin(self, u: np.ndarray, kappa: float = 1.0) -> float:
        """ζ(u) = min_i ζ_i(u) for a twist u (not normalised here)."""
        return float(np.min(self.margins(u, kappa)))
