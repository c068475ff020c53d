"""A grasp under uncertainty: contacts, the surfaces they may slide on, κ and ρ.

:class:`UncertainGrasp` ties a :class:`~conegrasp.grasp.Grasp` (nominal
contacts and friction) to one optional :class:`~conegrasp.surfaces.Surface`
per contact. A contact without a surface stays where it is for every ρ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .grasp import Grasp, check_rho
from .surfaces import FixedRegion, Region


@dataclass(frozen=True)
class UncertainGrasp:
    """Nominal grasp plus the surfaces of its contacts.

    Parameters
    ----------
    grasp : Grasp
        Planned contacts r0_i with nominal friction μ0_i, μ_s0_i.
    surfaces : tuple of (Surface or None)
        One per contact.
    rho_upper_hint : float, optional
        A radius bound to use for Algorithm 2 when the user gives none (the
        paper's choice for its examples). Never larger than the regular bound.
    name : str
    allow_singular : bool
        Let regions extend past singular points of their surfaces (meshes).
    units : str
        Length unit of positions, radii and μ_s (grasp files: ``units``,
        default mm); ζ* and ρ^S are in this unit.
    mesh_repairs : tuple of str
        What was repaired in the object mesh on loading (empty if nothing).
    """

    grasp: Grasp
    surfaces: tuple = ()
    rho_upper_hint: float | None = None
    name: str = ""
    allow_singular: bool = False
    units: str = "mm"
    mesh_repairs: tuple = ()

    def __post_init__(self):
        s = tuple(self.surfaces) if self.surfaces else (None,) * self.grasp.m
        if len(s) != self.grasp.m:
            raise ValueError("one surface (or None) per contact")
        object.__setattr__(self, "surfaces", s)

    @property
    def m(self) -> int:
        return self.grasp.m

    def regions(self, rho: float) -> list[Region]:
        """The regions R_i for radius ρ (fixed contacts get a :class:`FixedRegion`)."""
        rho = check_rho(rho)
        return [FixedRegion(c.position, c.normal) if s is None else
                s.region(c.position, rho, f"contacts[{i}]", self.allow_singular)
                for i, (c, s) in enumerate(zip(self.grasp.contacts, self.surfaces))]

    def rho_upper_regular(self) -> float:
        """ρ^U: the largest radius keeping every region regular (inf if unbounded)."""
        vals = [s.rho_upper(c.position) for c, s in zip(self.grasp.contacts, self.surfaces)
                if s is not None]
        return min(vals) if vals else math.inf

    def rho_upper_per_contact(self) -> list[float]:
        return [math.inf if s is None else s.rho_upper(c.position)
                for c, s in zip(self.grasp.contacts, self.surfaces)]

    def default_rho_upper(self) -> float:
        """ρ^U used by Algorithm 2 when none is given.

        The file's or example's hint, capped by the regular bound; regions that may
        cross singular points (``allow_singular``) are capped by the hint only.
        """
        ru = math.inf if self.allow_singular else self.rho_upper_regular()
        if self.rho_upper_hint is not None:
            return min(self.rho_upper_hint, ru)
        if math.isinf(ru):
            return self.grasp.scale()
        return ru

    def rho_upper_source(self) -> str:
        """Where :meth:`default_rho_upper` takes ρ^U from.

        ``"file"`` (the file's or example's ``rho_upper``), ``"surfaces"``
        (the regular bound: face edges, sharp mesh edges, patch limits) or
        ``"grasp size"`` (every region is unbounded, e.g. planes without a
        ``polygon``: ρ^U is the grasp's characteristic length
        :meth:`~conegrasp.grasp.Grasp.scale`, not a property of the object).
        """
        ru = math.inf if self.allow_singular else self.rho_upper_regular()
        if self.rho_upper_hint is not None and self.rho_upper_hint <= ru:
            return "file"
        return "grasp size" if math.isinf(ru) else "surfaces"

    def input_notes(self) -> dict:
        """What every answer's JSON says about the input: ``units`` (the length unit) and
        ``mesh_repairs`` (the object mesh's repairs, in words)."""
        return {"units": self.units, "mesh_repairs": list(self.mesh_repairs)}

    def transformed(self, rotation, translation) -> "UncertainGrasp":
        """The whole scene (contacts and surfaces) after the rigid motion x → R x + p."""
        R, p = np.asarray(rotation, float), np.asarray(translation, float)
        surfaces = tuple(None if s is None else s.transformed(R, p) for s in self.surfaces)
        return UncertainGrasp(self.grasp.transformed(R, p), surfaces, self.rho_upper_hint,
                              self.name, self.allow_singular, self.units, self.mesh_repairs)
