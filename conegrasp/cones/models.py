"""Contact models: grasp-matrix blocks, friction cones and their dual cones.

The four contact models of the paper (Section 2 and 4.4):

========  ====  ==============================================  ======================================
type      q_i   friction cone {f_i}                             dual cone {d_i}
========  ====  ==============================================  ======================================
FPC       1     f_n ≥ 0                                (16)     d_n ≥ 0                          (36)
PCwF      3     ‖(f_o,f_t)‖ ≤ μ f_n                    (17)     μ‖(d_o,d_t)‖ ≤ d_n               (37)
SFCl      4     ‖(f_o,f_t)‖/μ + |f_s|/μ_s ≤ f_n        (18)     μ‖(d_o,d_t)‖ ≤ d_n, μ_s|d_s| ≤ d_n (38)
SFCe      4     √(‖(f_o,f_t)‖²/μ² + f_s²/μ_s²) ≤ f_n  (19)     √(μ²‖(d_o,d_t)‖² + μ_s² d_s²) ≤ d_n (39)
========  ====  ==============================================  ======================================

The per-contact margin ζ_i of Algorithm 1 (membership of d_i in the dual
cone) has its one home in :mod:`conegrasp.cones.margin`.

μ_s has units of length (the paper: μ_s0 = 0.2 mm), so that μ_s d_s has the
units of d_n.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from .kernels import kernel, pure
from ..validate import as_scalar, as_vector, unit_normal  # noqa: F401  (re-exported)


class ContactType(str, enum.Enum):
    """The four contact models of the paper."""

    FPC = "FPC"    #: frictionless point contact
    PCWF = "PCwF"  #: point contact with friction
    SFCL = "SFCl"  #: soft finger contact, linear torsion/tangential coupling
    SFCE = "SFCe"  #: soft finger contact, elliptic coupling

    @property
    def q(self) -> int:
        """Number of contact-force components q_i (1, 3 or 4)."""
        return {"FPC": 1, "PCwF": 3, "SFCl": 4, "SFCe": 4}[self.value]

    @property
    def has_friction(self) -> bool:
        return self is not ContactType.FPC

    @property
    def is_soft(self) -> bool:
        return self in (ContactType.SFCL, ContactType.SFCE)

    @classmethod
    def parse(cls, value, field_name: str = "type") -> "ContactType":
        """Read a contact type, case-insensitively (``"pcwf"`` → PCwF)."""
        if isinstance(value, ContactType):
            return value
        if not isinstance(value, str):
            raise InputError(field_name, f"must be one of FPC, PCwF, SFCl, SFCe, got {value!r}")
        for member in cls:
            if member.value.lower() == value.strip().lower():
                return member
        raise InputError(field_name, f"unknown contact type {value!r} (expected FPC, PCwF, SFCl or SFCe)")


@kernel
def frame(nx, ny, nz):
    """The tangent-frame rule, on floats: (o, t) as six numbers, o = h × n / ‖h × n‖ with
    the helper h = e_x (e_y where |n_x| ≥ 0.9) and t = n × o, so that n = o × t (paper, after
    eq. (5)). The one source of every frame in the package (:func:`tangent_frame`,
    :func:`conegrasp.cones.conic.tangent_frames`, Ĝ of a few contacts)."""
    if abs(nx) < 0.9:
        ox, oy, oz = 0.0, -nz, ny
    else:
        ox, oy, oz = nz, 0.0, -nx
    s = 1.0 / math.sqrt(ox * ox + oy * oy + oz * oz)
    ox, oy, oz = ox * s, oy * s, oz * s
    return ox, oy, oz, ny * oz - nz * oy, nz * ox - nx * oz, nx * oy - ny * ox


def tangent_frame(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents (o, t) with n = o × t (paper, after eq. (5)): :func:`frame`.

    Parameters
    ----------
    n : (3,) float
        Unit normal.

    Returns
    -------
    o, t : (3,) float
    """
    nx, ny, nz = np.asarray(n, dtype=float).tolist()
    ox, oy, oz, tx, ty, tz = pure(frame)(nx, ny, nz)
    return np.array([ox, oy, oz]), np.array([tx, ty, tz])


@dataclass(frozen=True)
class Contact:
    """One contact of a grasp, with nominal friction.

    Parameters
    ----------
    type : ContactType or str
        FPC, PCwF, SFCl or SFCe.
    position : (3,) float
        Contact point r_0i (length units).
    normal : (3,) float
        Inward unit normal n_i (into the object); normalised on construction.
    mu : float
        Nominal tangential friction μ_0i ≥ 0 (ignored for FPC).
    mu_s : float
        Nominal torsional friction μ_s0i ≥ 0, in length units (SFC only).
    name : str
        Label used in reports (``"C1"``).
    """

    type: ContactType
    position: np.ndarray
    normal: np.ndarray
    mu: float = 0.0
    mu_s: float = 0.0
    name: str = ""
    where: str = field(default="contact", compare=False, repr=False)

    def __post_init__(self):
        f = self.where
        ctype = ContactType.parse(self.type, f"{f}.type")
        object.__setattr__(self, "type", ctype)
        object.__setattr__(self, "position", as_vector(self.position, 3, f"{f}.position"))
        object.__setattr__(self, "normal", unit_normal(self.normal, f"{f}.normal"))
        mu = as_scalar(self.mu, f"{f}.mu", minimum=0.0) if ctype.has_friction else 0.0
        mu_s = as_scalar(self.mu_s, f"{f}.mu_s", minimum=0.0) if ctype.is_soft else 0.0
        object.__setattr__(self, "mu", mu)
        object.__setattr__(self, "mu_s", mu_s)

    @property
    def q(self) -> int:
        return self.type.q

    def _placed(self, position: np.ndarray, normal: np.ndarray) -> "Contact":
        """:meth:`moved` for a position and unit normal that come from the package's own
        geometry (already checked arrays): skips re-validation in the search loops."""
        c = object.__new__(Contact)
        for k, v in (("type", self.type), ("position", position), ("normal", normal),
                     ("mu", self.mu), ("mu_s", self.mu_s), ("name", self.name),
                     ("where", self.where)):
            object.__setattr__(c, k, v)
        return c

    def moved(self, position, normal=None) -> "Contact":
        """The same contact model placed at another point (and normal)."""
        return Contact(self.type, position, self.normal if normal is None else normal,
                       self.mu, self.mu_s, self.name, self.where)


def effective_friction(mu0: float, mu_s0: float, kappa: float) -> tuple[float, float]:
    """Friction after the reduction rate κ, eq. (10): μ = μ0/κ, μ_s = μ_s0/κ.

    κ = inf gives the frictionless limit.
    """
    if math.isinf(kappa):
        return 0.0, 0.0
    return mu0 / kappa, mu_s0 / kappa


def grasp_block(ctype: ContactType, r: np.ndarray, n: np.ndarray,
                o: np.ndarray | None = None, t: np.ndarray | None = None) -> np.ndarray:
    """Grasp-matrix block G_i, eqs. (3)-(5).

    Parameters
    ----------
    ctype : ContactType
    r, n : (3,) float
        Contact position and unit inward normal.
    o, t : (3,) float, optional
        Tangents with n = o × t; chosen by :func:`tangent_frame` if omitted.

    Returns
    -------
    (6, q_i) float
        Columns [n; r×n], [o; r×o], [t; r×t] and, for SFC, [0; n].
    """
    if ctype is ContactType.FPC:
        return np.concatenate([n, np.cross(r, n)])[:, None]
    if o is None or t is None:
        o, t = tangent_frame(n)
    cols = [np.concatenate([v, np.cross(r, v)]) for v in (n, o, t)]
    if ctype.is_soft:
        cols.append(np.concatenate([np.zeros(3), n]))
    return np.stack(cols, axis=1)


def friction_cone_violation(ctype: ContactType, f: np.ndarray, mu: float, mu_s: float) -> float:
    """How far f_i is outside its friction cone (16)-(19); 0 inside.

    The violation is measured in units of normal force: the amount by which
    f_n falls short of the cone's requirement.
    """
    f = np.asarray(f, dtype=float)
    fn = f[0]
    if ctype is ContactType.FPC:
        return float(max(0.0, -fn))
    ft = math.hypot(f[1], f[2])
    if ctype is ContactType.PCWF:
        need = ft / mu if mu > 0 else (math.inf if ft > 0 else 0.0)
    else:
        a = ft / mu if mu > 0 else (math.inf if ft > 0 else 0.0)
        b = abs(f[3]) / mu_s if mu_s > 0 else (math.inf if f[3] != 0 else 0.0)
        need = a + b if ctype is ContactType.SFCL else math.hypot(a, b)
    return float(max(0.0, -fn, need - fn))


#: integer code of each contact model (the vectorised margins select on it)
TYPE_CODES = {ContactType.FPC: 0, ContactType.PCWF: 1, ContactType.SFCL: 2, ContactType.SFCE: 3}
