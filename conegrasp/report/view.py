"""3D views of a grasp and its worst placement (``conegrasp show``).

A view is built in two steps, kept apart so that each can be inspected and
tested:

1. :func:`build_view` turns an :class:`~conegrasp.uncertain.UncertainGrasp` and
   a :class:`~conegrasp.problem1.local.Problem1Result` into a :class:`GraspView`: plain
   world-coordinate geometry (triangles, points, segments) for

   * the object: the mesh, or each plane face / parametric patch (planes with
     no outline and unbounded patches are drawn around their contacts);
   * each contact's region R_i = {r ∈ S : ‖r − r0_i‖ ≤ ρ} (eq. (11));
   * the nominal contacts r0_i, the worst placement r* and the displacement
     r*_i − r0_i of each contact;
   * the friction cone of each contact at r* with the reduced friction
     μ0/κ (eq. (10)), drawn *outside* the object with its apex at the contact:
     the directions from which the finger may push (the force cone of
     (16)-(19) reflected through the contact point, so that it is not hidden
     by the object);
   * the twist u* = (v, ω) as a screw: its axis {q + t ω̂} with
     q = ω × v / ‖ω‖², pitch h = ω·v / ‖ω‖² (length units per radian) and
     direction ω̂; a pure translation (ω = 0) is drawn as an arrow along v.
     The velocity v + ω × r*_i of each contact point under u* (the direction
     the object would escape; d_n = n·(v + ω × r) ≥ 0 separates) is drawn as
     an arrow at r*_i.

2. A renderer draws or writes it: :func:`figure` (a matplotlib Figure on its own Agg
   canvas: no pyplot, the caller's backend untouched), :func:`render_matplotlib` (``.png``,
   ``.pdf``, ``.svg``; no display needed; each contact's artists are drawn
   in front of the semi-transparent object when the contact is seen from the
   camera and behind it when it is not, see :func:`contact_visibility`) or
   :func:`render_trimesh`
   (``.glb`` — a glTF scene whose nodes are named ``object``, ``region_C1``,
   ``nominal_C1``, ``placed_C1``, ``displacement_C1``, ``cone_C1``,
   ``velocity_C1``, ``screw_axis`` … — and ``.ply``, one coloured mesh).

:func:`show` runs Algorithm 1 and returns the figure (or scene), written when given a path.

Each surface and region draws itself (``triangulation``, ``outline``: :mod:`conegrasp.surfaces`),
so nothing here asks what kind it is. The parts: :mod:`~conegrasp.report.view_model` (what a
view holds: :class:`GraspView`, :class:`Screw`, sizes, colours, layers),
:mod:`~conegrasp.report.visibility` (what the camera sees), :mod:`~conegrasp.report.view_mpl`
and :mod:`~conegrasp.report.view_scene` (the two renderers); this module builds the view and
picks the renderer, and every public name of the parts is importable from here.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import InputError
from .view_model import (ARROW_LENGTH, COLORS, CONE_HEIGHT, DEFAULT_VIEW, FORMATS, POINT_RADIUS,
                         REGION_LIFT, VISIBILITY_OFFSET, Z_FRONT, Z_LAYER, Z_OBJECT, Z_SCREW,
                         GraspView, Screw, screw_of)
from .view_mpl import RC, draw_matplotlib, figure, render_matplotlib
from .view_scene import render_trimesh, scene_nodes
from .visibility import camera_of, contact_visibility, view_direction, visible_points

__all__ = ["FORMATS", "DEFAULT_VIEW", "COLORS", "CONE_HEIGHT", "ARROW_LENGTH", "POINT_RADIUS",
           "REGION_LIFT", "VISIBILITY_OFFSET", "Z_OBJECT", "Z_FRONT", "Z_LAYER", "Z_SCREW",
           "Screw", "screw_of", "GraspView", "build_view", "draw_matplotlib", "figure",
           "render_matplotlib", "render_trimesh", "scene_nodes", "render", "show", "camera_of",
           "contact_visibility", "view_direction", "visible_points"]


def _object_parts(problem, around: float) -> list:
    """Named triangle sets for the object surfaces (each drawing once: a surface's
    :meth:`~conegrasp.surfaces.base.Surface.drawing_key`)."""
    parts, seen = [], set()
    for c, s in zip(problem.grasp.contacts, problem.surfaces):
        if s is None:
            continue
        key = s.drawing_key(c.position)
        if key in seen:
            continue
        seen.add(key)
        tris = s.triangulation(c.position, around)
        if tris is not None:
            parts.append((s.drawing_name(len(parts) + 1), tris))
    return parts


def build_view(problem, result, *, title: str | None = None) -> GraspView:
    """The geometry of a view of ``result`` (Problem 1 at its κ and ρ) on ``problem``.

    Parameters
    ----------
    problem : UncertainGrasp
    result : Problem1Result
        Supplies r* (``placement``), the normals at r*, u* (``twist``), ζ*,
        the verdict, κ and ρ.
    """
    g = problem.grasp
    nominal = np.asarray(g.positions, float)
    placed = np.asarray(result.placement, float)
    normals = np.asarray(result.normals, float)
    spread = float(np.ptp(np.vstack([nominal, placed]), axis=0).max()) or 1.0
    around = max(3.0 * result.rho, 0.3 * spread)
    parts = _object_parts(problem, around)
    P = np.vstack([nominal, placed] + [t.reshape(-1, 3) for _, t in parts])
    L = float(np.linalg.norm(np.ptp(P, axis=0))) or 1.0
    regions = []
    if result.rho > 0:
        for c, rg in zip(g.contacts, problem.regions(result.rho)):
            if rg.dim == 0:
                continue
            lift = REGION_LIFT * L
            regions.append((c.name, rg.triangulation(lift), rg.outline(lift)))
    mu, _ = g.friction(result.kappa)
    cones = []
    for c, r, n, m in zip(g.contacts, placed, normals, mu):
        cones.append((c.name, r, -n, math.atan(float(m)), CONE_HEIGHT * L))
    center = 0.5 * (P.min(axis=0) + P.max(axis=0))
    u = np.asarray(result.twist, float)
    scr = screw_of(u, center, L)
    vel = u[:3][None, :] + np.cross(u[3:][None, :], placed)
    verdict = result.verdict.upper()
    # what the verdict rests on, in the words of `conegrasp check`'s text output
    if getattr(result, "certified", False):
        cert = " (certified)"
    elif result.force_closure and float(result.rho) == 0.0 \
            and getattr(getattr(result, "oracle", None), "forces", None) is not None:
        cert = " (certified: fixed contacts at rho = 0)"
    elif result.force_closure:
        cert = " (no worse placement found; not a proof over the regions)"
    else:
        cert = ""
    t = title if title is not None else (f"{problem.name or 'grasp'}: {verdict}{cert}")
    def _len(x):  # a length, with round-off (below 1e-6 L) shown as 0
        return f"{0.0 if abs(x) < 1e-6 * L else x:.3g}"

    if scr.kind == "rotation":
        sline = (f"u*: screw axis through ({', '.join(_len(x) for x in scr.point)}), "
                 f"direction ({', '.join(f'{(0.0 if abs(x) < 5e-4 else x):+.3f}' for x in scr.direction)}), "
                 f"pitch {_len(scr.pitch)} per rad")
    else:
        sline = f"u*: translation along ({', '.join(f'{x:+.3f}' for x in scr.direction)})"
    kap = "inf" if math.isinf(result.kappa) else f"{result.kappa:g}"
    sub = (f"$\\rho$ = {result.rho:g}, $\\kappa$ = {kap}, method {result.method}, "
           f"$\\zeta^*$ = {result.zeta_star:.4e}\n{sline}")
    return GraspView(parts, regions, [c.name for c in g.contacts], nominal, placed, normals,
                     cones, vel, scr, L, t, sub,
                     info={"rho": result.rho, "kappa": result.kappa,
                           "zeta_star": result.zeta_star, "verdict": result.verdict},
                     nominal_normals=np.asarray(g.normals, float))


def _check_format(path) -> str | None:
    """The suffix of ``path`` (None for no path), one of :data:`FORMATS`."""
    if path is None:
        return None
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise InputError("out", f"unknown format {suffix or '(none)'!r} "
                         f"(use one of {', '.join(FORMATS)})")
    return suffix


def render(view: GraspView, path, *, elev=None, azim=None, dpi: int = 200) -> Path:
    """Write ``view`` to ``path`` in the format its suffix names (:data:`FORMATS`)."""
    if FORMATS[_check_format(path)] == "matplotlib":
        return render_matplotlib(view, path, elev=elev, azim=azim, dpi=dpi)
    return render_trimesh(view, path)


def show(problem, path=None, *, rho: float = 0.0, kappa: float = 1.0, method: str = "decoupled",
         rng=0, n_starts=None, view=None, dpi: int = 200, options=None):
    """Run Algorithm 1 at (κ, ρ) and draw its answer, as ``conegrasp show`` does.

    Parameters
    ----------
    problem : UncertainGrasp
    path : str or Path, optional
        ``.png``, ``.pdf`` or ``.svg`` (the figure, written), ``.glb`` or ``.ply`` (a 3D
        scene, written); None writes nothing.
    rho, kappa, method, rng, n_starts :
        Algorithm 1's (:func:`conegrasp.problem1.solve_problem1`).
    view : (float, float), optional
        Camera elevation and azimuth in degrees (figures only).
    dpi : int
        Resolution of a written PNG.
    options : SearchOptions, optional
        The search's settings as one value (then leave ``rng`` and ``n_starts`` alone).

    Returns
    -------
    matplotlib.figure.Figure or trimesh.Scene
        The figure (a notebook displays it), or for ``.glb``/``.ply`` the scene written. The
        Algorithm-1 answer drawn is its ``result`` attribute (a :class:`Problem1Result`).
    """
    from ..problem1 import solve_problem1

    suffix = _check_format(path)
    res = solve_problem1(problem, kappa, rho, method=method, rng=rng, n_starts=n_starts,
                         options=options)
    gv = build_view(problem, res)
    if suffix is not None and FORMATS[suffix] != "matplotlib":
        import trimesh

        render_trimesh(gv, path)
        out = trimesh.Scene()
        for name, m in scene_nodes(gv):
            out.add_geometry(m, node_name=name, geom_name=name)
    else:
        elev, azim = (None, None) if view is None else view
        out = figure(gv, elev=elev, azim=azim)
        if path is not None:
            import matplotlib

            with matplotlib.rc_context(RC):
                out.savefig(Path(path), dpi=dpi)
    out.result = res
    return out
