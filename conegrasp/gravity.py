"""The object's weight: how many times its weight a grasp holds with the gripper's force.

The ``gravity`` score of a grasp is the largest λ such that, for every load
direction ĝ of a set D, the contacts resist the wrench of λ times the
object's weight W applied at its centre of mass c,

    w(ĝ) = λ W [ĝ; c × ĝ],

with contact forces in the same exact friction cones as the oracle's (the
scaled cones of :mod:`conegrasp.cones.conic`: FPC, PCwF, SFCe, SFCl) and
every contact's normal force at most the gripper's force F (``grip_force``).
λ ≥ 1 means the grasp holds the object against gravity in every direction
of D with that force; λ is unit-free (W / F is a ratio of forces, and the
torques r × f and c × ĝ share the grasp's length unit).

One SOCP per grasp (:func:`gravity_program` builds it, :func:`solve_gravity`
solves it with Clarabel): variables x_k (one force vector in scaled
variables per direction) and λ; maximise λ subject to Ĝ x_k + λ (W/F)
[ĝ_k; c × ĝ_k] = 0, x_k in the cones, f_n,i(x_k) ≤ 1 (forces in units of F).

The worst direction (``directions=None``, :func:`gravity_score`): D is the
162 vertices of a geodesic sphere (icosphere of subdivision 2; no point of
the sphere is more than 8° from one), then the binding direction is refined
by a pattern search on the sphere with one-direction programs down to
0.25°. The reported λ is the smallest found: never below the true worst
case, and above it by at most the refinement's resolution (a local search:
a second, distant worst direction of nearly equal λ is found only through
the sampling). With a given direction set (e.g. the dataset's gravity
direction in the object frame) λ is exact for that set.

Units: ``grip_force`` in newtons (the Franka Hand's continuous grasping force,
70 N, is :data:`DEFAULT_GRIP_FORCE`), mass in kg, W = m · :data:`STANDARD_GRAVITY`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .cones.conic import layout_of, scaled_matrix
from .errors import InputError

DEFAULT_GRIP_FORCE = 70.0
"""Newtons: the Franka Emika Panda hand's continuous grasping force (its data sheet's 70 N)."""

STANDARD_GRAVITY = 9.80665
"""m/s², the weight of 1 kg in newtons."""

SOLVER_EPS = 1e-8
"""Clarabel's gap and feasibility tolerance for the gravity programs."""

REFINE_START_DEG = 8.0
"""First step (degrees) of the worst-direction pattern search (the sampling's covering radius)."""

REFINE_STOP_DEG = 0.25
"""The pattern search stops when its step falls below this many degrees."""

REFINE_REL_GAIN = 1e-7
"""A pattern-search move must lower λ by this fraction (else the step is halved)."""


@dataclass
class GravityResult:
    """The ``gravity`` score of one grasp.

    Attributes
    ----------
    value : float
        λ: the largest multiple of the weight held in every direction checked (0 if the
        grasp holds no load, inf if the weight is 0).
    direction : (3,) float
        The binding (worst) load direction found.
    status : str
        Clarabel's status of the last program.
    programs : int
        Programs solved.
    """

    value: float
    direction: np.ndarray
    status: str
    programs: int = 1
    extra: dict = field(default_factory=dict)


def unit_directions(directions) -> np.ndarray:
    """(k, 3) unit vectors from (k, 3) or (3,) directions; :class:`InputError` naming
    ``gravity_direction`` for a zero or non-finite one."""
    D = np.asarray(directions, float).reshape(-1, 3)
    if len(D) == 0 or not np.all(np.isfinite(D)):
        raise InputError("gravity_direction", "must be finite (k, 3) directions")
    nrm = np.linalg.norm(D, axis=1)
    if np.any(nrm == 0):
        raise InputError("gravity_direction", "a direction is the zero vector")
    return D / nrm[:, None]


def sphere_directions(subdivisions: int = 2) -> np.ndarray:
    """(k, 3) unit vectors: the vertices of a geodesic icosphere (162 for 2)."""
    import trimesh

    return np.asarray(trimesh.creation.icosphere(subdivisions=subdivisions).vertices, float)


def gravity_program(grasp, center, load_ratio: float, directions) -> dict:
    """The SOCP of the module docstring in Clarabel's standard form.

    Parameters
    ----------
    grasp : Grasp
        Contacts with their friction (κ = 1).
    center : (3,) float
        Centre of mass c (the grasp's frame and unit).
    load_ratio : float
        W / F, the weight over the gripper's force (> 0).
    directions : (k, 3) float
        Load directions ĝ (normalised here).

    Returns
    -------
    dict
        ``P, q, A, b, cones`` (Clarabel), ``n`` (variables per direction), ``k``.
    """
    from .solvers.clarabel_ import CSC, NonnegativeCone, SecondOrderCone, ZeroCone, zero_quadratic

    D = unit_directions(directions)
    c = np.asarray(center, float).reshape(3)
    layout = layout_of(grasp)
    Gh = scaled_matrix(grasp, 1.0)
    n, k, m = layout.n, len(D), len(layout.types)
    nz = k * n + 1
    loads = np.hstack([D, np.cross(c, D)]) * float(load_ratio)      # (k, 6)
    blk = np.arange(k)[:, None] * n                                  # first column per direction
    R, C, V = [], [], []
    # zero cone, rows 6j..6j+5: G x_j + lambda * load_j = 0
    rr, cc = np.meshgrid(np.arange(6), np.arange(n), indexing="ij")
    R.append((6 * np.arange(k)[:, None, None] + rr).ravel())
    C.append((blk[:, :, None] + cc).ravel())
    V.append(np.tile(Gh.ravel(), k))
    R.append(np.arange(6 * k)); C.append(np.full(6 * k, nz - 1)); V.append(loads.ravel())
    row = 6 * k
    # f_n <= 1 for every contact and direction; lambda >= 0
    R.append(row + np.arange(k * m)); C.append((blk + layout.normal_index).ravel())
    V.append(np.ones(k * m))
    R.append([row + k * m]); C.append([nz - 1]); V.append([-1.0])
    row += k * m + 1
    nonneg, socs = layout.cone_rows()
    for r in nonneg:                              # r . x_j >= 0: s = -(-r) . x_j
        idx = np.flatnonzero(r)
        R.append(np.repeat(row + np.arange(k), len(idx)))
        C.append((blk + idx).ravel()); V.append(np.tile(-r[idx], k))
        row += k
    soc_cones = []
    for j in range(k):                            # the cones of direction j, in order
        for idx in socs:
            R.append(row + np.arange(len(idx))); C.append(blk[j, 0] + np.array(idx))
            V.append(-np.ones(len(idx)))
            row += len(idx)
            soc_cones.append(SecondOrderCone(len(idx)))
    R, C, V = (np.concatenate([np.asarray(x) for x in X]) for X in (R, C, V))
    order = np.lexsort((R, C))
    A = CSC(V[order], R[order], np.searchsorted(C[order], np.arange(nz + 1)), (row, nz))
    n_nonneg = k * m + 1 + k * len(nonneg)
    b = np.zeros(row)
    b[6 * k:6 * k + k * m] = 1.0
    cones = [ZeroCone(6 * k), NonnegativeCone(n_nonneg)] + soc_cones
    q = np.zeros(nz)
    q[-1] = -1.0
    return {"P": zero_quadratic(nz), "q": q, "A": A, "b": b, "cones": cones,
            "n": n, "k": k, "directions": D}


def solve_gravity(program: dict) -> tuple[float, int, str]:
    """(λ, index of the binding direction, status) of a :func:`gravity_program`."""
    from .solvers import clarabel_

    sol, status = clarabel_.solve(program["P"], program["q"], program["A"], program["b"],
                                  program["cones"], SOLVER_EPS)
    if status in clarabel_.INFEASIBLE:
        # x = 0, lambda = 0 is always feasible; an unbounded lambda: the load is held at
        # any size (a weightless object or a form-closure grasp with no force limit)
        return math.inf, 0, status
    lam = max(0.0, float(sol.x[-1]))
    z = np.asarray(sol.z, float)[:6 * program["k"]].reshape(program["k"], 6)
    return lam, int(np.argmax(np.linalg.norm(z, axis=1))), status


def gravity_score(grasp, center, weight: float, grip_force: float = DEFAULT_GRIP_FORCE,
                  directions=None) -> GravityResult:
    """The ``gravity`` score (module docstring).

    Parameters
    ----------
    grasp : Grasp
    center : (3,) float
        The object's centre of mass, in the grasp's frame and unit.
    weight : float
        W = m g in newtons (≥ 0).
    grip_force : float
        F in newtons (> 0): each contact's normal force is at most F.
    directions : (k, 3) float, optional
        Load directions; default the worst direction over the sphere.
    """
    F = check_grip_force(grip_force)
    if not (math.isfinite(weight) and weight >= 0):
        raise InputError("mass", "must be a finite number >= 0")
    if weight == 0:
        return GravityResult(math.inf, np.array([0.0, 0.0, -1.0]), "weightless", 0)
    ratio = weight / F
    if directions is not None:
        prog = gravity_program(grasp, center, ratio, directions)
        lam, j, status = solve_gravity(prog)
        return GravityResult(lam, prog["directions"][j], status, 1)
    prog = gravity_program(grasp, center, ratio, sphere_directions(2))
    lam, j, status = solve_gravity(prog)
    best, g, count = lam, prog["directions"][j], 1
    if not math.isfinite(best):
        return GravityResult(best, g, status, count)
    step = math.radians(REFINE_START_DEG)
    while step >= math.radians(REFINE_STOP_DEG):
        e1 = np.cross(g, [1.0, 0, 0] if abs(g[0]) < 0.9 else [0, 1.0, 0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(g, e1)
        cands = [math.cos(step) * g + math.sin(step) * s * e for e in (e1, e2) for s in (1, -1)]
        vals = []
        for h in cands:
            v, _, status = solve_gravity(gravity_program(grasp, center, ratio, h[None]))
            vals.append(v)
            count += 1
        i = int(np.argmin(vals))
        if vals[i] < best * (1 - REFINE_REL_GAIN):   # a real gain, not a flat valley's
            best, g = vals[i], cands[i] / np.linalg.norm(cands[i])
        else:
            step *= 0.5
    return GravityResult(best, g, status, count)


def parse_direction(direction) -> tuple | None:
    """One load direction (``"X,Y,Z"`` or three numbers) as a unit 3-tuple, or None."""
    if direction is None:
        return None
    if isinstance(direction, str):
        try:
            direction = [float(x) for x in direction.split(",")]
        except ValueError:
            raise InputError("gravity_direction", f"{direction!r}: give X,Y,Z") from None
    if np.size(direction) != 3:
        raise InputError("gravity_direction", "give three numbers X,Y,Z")
    return tuple(unit_directions(direction)[0].tolist())


def check_grip_force(grip_force) -> float:
    """The gripper's force as a positive finite float, or :class:`InputError` naming it."""
    try:
        F = float(grip_force)
    except (TypeError, ValueError):
        raise InputError("grip_force", "must be a number (newtons)") from None
    if not (math.isfinite(F) and F > 0):
        raise InputError("grip_force", f"must be a finite number > 0 (newtons), got {grip_force}")
    return F


def object_mass(dataset_mass, mass=None, density=None, mesh=None, dataset_name="dataset") -> float:
    """The object's mass (kg): ``mass`` if given, else the dataset's, else density × volume.

    Raises
    ------
    InputError
        Naming ``mass`` or ``density`` when none is usable.
    """
    for value, name in ((mass, "mass"), (density, "density")):
        if value is not None:
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise InputError(name, "must be a number") from None
            if not (math.isfinite(v) and v > 0):
                raise InputError(name, f"must be a finite number > 0, got {value}")
    if mass is not None:
        return float(mass)
    if dataset_mass is not None:
        m = float(dataset_mass)
        if not (math.isfinite(m) and m > 0):
            raise InputError("object/mass", f"must be a finite number > 0, got {dataset_mass}")
        return m
    if density is not None:
        if mesh is None or not bool(getattr(mesh, "is_volume", False)):
            raise InputError("density", "the mesh is not a closed volume: give --mass")
        return float(density) * float(mesh.volume)
    raise InputError("mass", f"{dataset_name} has no object/mass; give --mass or --density "
                     "for the gravity score")


def read_dataset_mass(path):
    """``object/mass`` of an ACRONYM ``.h5`` (``mass`` of an ``.npz``), or None."""
    from pathlib import Path

    p = Path(path)
    try:
        if p.suffix.lower() in (".h5", ".hdf5"):
            import h5py

            with h5py.File(p, "r") as f:
                if "object/mass" in f:
                    return float(np.asarray(f["object/mass"][()]).reshape(-1)[0])
        elif p.suffix.lower() == ".npz":
            with np.load(p, allow_pickle=False) as z:
                if "mass" in z.files:
                    return float(np.asarray(z["mass"]).reshape(-1)[0])
    except (OSError, ValueError, TypeError, KeyError, IndexError):
        raise InputError("object/mass", f"unreadable in {p.name}") from None
    return None


def center_of_mass(mesh) -> np.ndarray:
    """(3,) the mesh's centre of mass (uniform density) when it is a closed volume, else
    its area-weighted centroid."""
    if bool(getattr(mesh, "is_volume", False)):
        return np.asarray(mesh.center_mass, float)
    return np.asarray(mesh.centroid, float)
