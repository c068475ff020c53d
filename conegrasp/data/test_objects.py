"""Test objects as closed, outward-oriented :class:`trimesh.Trimesh` meshes.

* :func:`wedge_mesh` — the wedge of Example 1 from its six vertices V1..V6
  (its convex hull, triangulated: 8 triangles).
* :func:`pipe_mesh` — the L-shaped pipe of Example 2 (tube radius 10, a
  straight part S1 along y at z = 40, a quarter-torus bend S2 of major radius
  40 about the x axis, a straight part S3 along z at y = −40), with flat end
  caps, at a chosen resolution.
* :func:`box_mesh`, :func:`cylinder_mesh`, :func:`icosphere_mesh`,
  :func:`ring_mesh` — other objects for the comparison experiments (thin
  wrappers of :mod:`trimesh.creation`).

All lengths are in millimetres, like the paper's examples. Every generator
returns a mesh that passes :class:`conegrasp.surfaces.mesh.MeshSurface`'s
validation (closed, consistently oriented, positive volume, no degenerate
faces).
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from .examples import WEDGE_VERTICES
from ..errors import InputError

PIPE_TUBE_RADIUS = 10.0
"""Tube radius of the paper's L-pipe (Example 2), mm."""
PIPE_BEND_RADIUS = 40.0
"""Major radius of the pipe's bend S2 (Example 2), mm."""


def _oriented(vertices, faces) -> trimesh.Trimesh:
    """Build a mesh, merge duplicate vertices and orient it outward."""
    mesh = trimesh.Trimesh(np.asarray(vertices, float), np.asarray(faces, int), process=True)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def wedge_mesh() -> trimesh.Trimesh:
    """The wedge of Example 1: convex hull of V1..V6, 8 triangles, mm."""
    V = np.array(list(WEDGE_VERTICES.values()))
    return trimesh.convex.convex_hull(V)


def _ring(center, e1, e2, radius, angles):
    return center[None, :] + radius * (np.cos(angles)[:, None] * e1[None, :]
                                       + np.sin(angles)[:, None] * e2[None, :])


def pipe_mesh(n_around: int = 32, n_bend: int | None = None, n_straight: int = 1) -> trimesh.Trimesh:
    """The L-shaped pipe of Example 2 as a closed triangle mesh.

    The tube's cross-section is a regular ``n_around``-gon inscribed in the
    circle of radius 10, rotated half a step so that the planned contacts of
    Example 2 (at the top/bottom of the tube, θ = ±π/2) lie at facet centres
    when ``n_around`` is a multiple of 4. The bend (a quarter torus,
    φ ∈ [π/2, π] in the paper's S2) is divided into ``n_bend`` segments (odd
    by default, so that C2 at φ = 3π/4 lies mid-segment). Straight parts are
    ``n_straight`` segments each (default 1: a prism is exact along its axis;
    with smooth normals, more segments confine the tilt of the vertex normals
    at the straight/bend junction to the segments next to it); the two ends
    are closed by flat caps (fans), whose rims are sharp 90° edges.

    Parameters
    ----------
    n_around : int
        Facets around the tube (≥ 6).
    n_bend : int, optional
        Segments along the bend (default ``2 * (n_around // 4) + 1``).
    n_straight : int
        Segments along each straight part (≥ 1).

    Returns
    -------
    trimesh.Trimesh
        Vertices on the paper's surfaces S1-S3 (mm).
    """
    if int(n_around) != n_around or n_around < 6:
        raise InputError("n_around", "must be an integer >= 6")
    n_around = int(n_around)
    n_bend = 2 * (n_around // 4) + 1 if n_bend is None else int(n_bend)
    if n_bend < 1:
        raise InputError("n_bend", "must be an integer >= 1")
    if int(n_straight) != n_straight or n_straight < 1:
        raise InputError("n_straight", "must be an integer >= 1")
    n_straight = int(n_straight)
    a = PIPE_TUBE_RADIUS
    R = PIPE_BEND_RADIUS
    theta = 2 * math.pi * (np.arange(n_around) + 0.5) / n_around
    ex = np.array([1.0, 0.0, 0.0])
    rings = []
    # S1: axis (0, y, 40), y from 40 to 0; radial direction +z
    for y in np.linspace(40.0, 0.0, n_straight + 1):
        rings.append(_ring(np.array([0.0, y, R]), ex, np.array([0.0, 0.0, 1.0]), a, theta))
    # S2: axis 40 (0, cos φ, sin φ), φ from π/2 to π; radial direction (0, cos φ, sin φ)
    for phi in np.linspace(math.pi / 2, math.pi, n_bend + 1)[1:]:
        erad = np.array([0.0, math.cos(phi), math.sin(phi)])
        rings.append(_ring(R * erad, ex, erad, a, theta))
    # S3: axis (0, -40, z), z from 0 to -50; radial direction -y
    for z in np.linspace(0.0, -50.0, n_straight + 1)[1:]:
        rings.append(_ring(np.array([0.0, -R, z]), ex, np.array([0.0, -1.0, 0.0]), a, theta))
    V = np.vstack(rings)
    nr = len(rings)
    faces = []
    for k in range(nr - 1):
        for j in range(n_around):
            a0, a1 = k * n_around + j, k * n_around + (j + 1) % n_around
            b0, b1 = a0 + n_around, a1 + n_around
            faces += [[a0, b0, a1], [a1, b0, b1]]
    c_start = len(V)
    c_end = c_start + 1
    V = np.vstack([V, [[0.0, 40.0, R]], [[0.0, -R, -50.0]]])
    last = (nr - 1) * n_around
    for j in range(n_around):
        faces.append([c_start, (j + 1) % n_around, j])
        faces.append([c_end, last + j, last + (j + 1) % n_around])
    mesh = trimesh.Trimesh(V, np.array(faces), process=True)
    trimesh.repair.fix_winding(mesh)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def box_mesh(extents=(60.0, 40.0, 30.0)) -> trimesh.Trimesh:
    """A box centred at the origin (12 triangles, all edges 90°, sharp)."""
    return trimesh.creation.box(extents=np.asarray(extents, float))


def cylinder_mesh(radius: float = 15.0, height: float = 60.0, sections: int = 48) -> trimesh.Trimesh:
    """A closed cylinder along z centred at the origin (sharp rims, smooth side)."""
    return trimesh.creation.cylinder(radius=radius, height=height, sections=sections)


def icosphere_mesh(radius: float = 25.0, subdivisions: int = 3) -> trimesh.Trimesh:
    """An icosphere (no sharp edges for subdivisions ≥ 2 at the default threshold)."""
    return trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)


def ring_mesh(major: float = 30.0, minor: float = 8.0, major_sections: int = 48,
              minor_sections: int = 24) -> trimesh.Trimesh:
    """A torus-like ring about the z axis (smooth, saddle-shaped inner side)."""
    return trimesh.creation.torus(major_radius=major, minor_radius=minor,
                                  major_sections=major_sections, minor_sections=minor_sections)


MESHES = {"wedge": wedge_mesh, "pipe": pipe_mesh, "box": box_mesh, "cylinder": cylinder_mesh,
          "icosphere": icosphere_mesh, "ring": ring_mesh}
"""Name → generator of the test objects."""


# ---------------------------------------------------------------------------
# grasps on meshes
# ---------------------------------------------------------------------------

def mesh_problem(mesh, contacts, name: str = "", rho_upper_hint: float | None = None,
                 allow_singular: bool = False, snap_tol: float | None = None,
                 normals: str = "faces"):
    """An :class:`~conegrasp.uncertain.UncertainGrasp` with every contact on one mesh.

    Parameters
    ----------
    mesh : trimesh.Trimesh or MeshSurface
    contacts : list of dict
        Each with ``type``, ``position`` (snapped onto the mesh), optional
        ``mu``, ``mu_s``, ``normal`` (default: the mesh's inward normal there).
    normals : {"faces", "smooth"}
        Normal mode of the :class:`MeshSurface` built from a trimesh (ignored
        when ``mesh`` already is a MeshSurface).
    """
    from ..cones.models import Contact
    from ..grasp import Grasp
    from ..uncertain import UncertainGrasp
    from ..surfaces.mesh import MeshSurface

    surf = mesh if isinstance(mesh, MeshSurface) else MeshSurface(mesh, snap_tol=snap_tol, name=name,
                                                                        normals=normals)
    cs = []
    for i, c in enumerate(contacts):
        where = f"contacts[{i}]"
        pt, n = surf.snap(c["position"], where=where)
        cs.append(Contact(c["type"], pt, c.get("normal", n), c.get("mu", 0.0), c.get("mu_s", 0.0),
                          name=c.get("name", f"C{i + 1}"), where=where))
    return UncertainGrasp(Grasp(tuple(cs), name), (surf,) * len(cs), rho_upper_hint=rho_upper_hint,
                          name=name, allow_singular=allow_singular)


def wedge_mesh_problem():
    """Example 1 on :func:`wedge_mesh`, contacts given by position only (ρ^U hint 4)."""
    from .examples import wedge_problem

    ref = wedge_problem()
    specs = [{"type": c.type, "position": c.position, "mu": c.mu, "mu_s": c.mu_s, "name": c.name}
             for c in ref.grasp.contacts]
    return mesh_problem(wedge_mesh(), specs, name="wedge-mesh", rho_upper_hint=4.0)


PIPE_CONTACTS = [(0.0, 30.0, 50.0), (0.0, -30.0 * math.sqrt(0.5), 30.0 * math.sqrt(0.5)),
                 (0.0, -50.0, -40.0)]
"""Planned contacts r01, r02, r03 of Example 2 (mm), all PCwF with μ0 = 0.4."""


def pipe_mesh_problem(n_around: int = 32, n_bend: int | None = None, normals: str = "faces",
                      n_straight: int = 1):
    """Example 2 on :func:`pipe_mesh` (ρ^U hint 3, as the paper's Algorithm 2 run).

    ``normals="smooth"`` uses Phong normals (see :mod:`conegrasp.surfaces.mesh`),
    with which ρ^S approaches the smooth pipe's value as ``n_around`` grows.
    """
    specs = [{"type": "PCwF", "position": p, "mu": 0.4} for p in PIPE_CONTACTS]
    suffix = "" if normals == "faces" else f"-{normals}"
    return mesh_problem(pipe_mesh(n_around, n_bend, n_straight), specs, name=f"pipe-mesh-{n_around}{suffix}",
                        rho_upper_hint=3.0, normals=normals)
