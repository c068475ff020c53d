"""The matplotlib renderer of a view: a Figure on its own Agg canvas (no pyplot, the
caller's backend untouched), written as ``.png``, ``.pdf`` or ``.svg``
(:mod:`conegrasp.report.view`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .view_model import (COLORS, DEFAULT_VIEW, Z_FRONT, Z_LAYER, Z_OBJECT, Z_SCREW, GraspView,
                         axis_segment, cone_mesh, velocity_scale)
from .visibility import camera_of, contact_visibility


def draw_matplotlib(view: GraspView, *, elev: float | None = None, azim: float | None = None,
                    size=(7.0, 6.0)):
    """Draw the view on a new matplotlib figure (its own Agg canvas, no pyplot); returns
    ``(fig, ax, visibility)``.

    ``visibility`` is ``{"nominal": (m,) bool, "placed": (m,) bool}`` from
    :func:`contact_visibility` for the axes' own camera. Every contact artist
    carries a gid named like the glb nodes (``region_C1``, ``nominal_C1``,
    ``placed_C1``, ``displacement_C1``, ``cone_C1``, ``velocity_C1``,
    ``label_C1``; the object's parts ``object``/``face_…``), which SVG output
    keeps as element ids; its zorder is ``Z_FRONT + Z_LAYER[kind]`` when its
    point is seen and ``Z_LAYER[kind]`` (behind the object, :data:`Z_OBJECT`)
    when it is not. Regions and r0 markers follow r0's visibility, cones, r*
    markers, velocities and labels r*'s, and a displacement arrow is in front
    when either end is.
    """
    from .plots import new_figure, require_matplotlib  # own Agg canvas: no pyplot, no backend change

    require_matplotlib()
    fig, first = new_figure(size)
    first.remove()  # the 3D axes below replaces it
    # matplotlib sorts 3D artists by their mean depth, which puts a small marker wherever the
    # average of a large surface falls; the order is set here instead, from what the camera sees
    ax = fig.add_subplot(projection="3d", computed_zorder=False)
    _frame_axes(ax, view, DEFAULT_VIEW[0] if elev is None else elev,
                DEFAULT_VIEW[1] if azim is None else azim)
    eye, direction = camera_of(ax)
    seen = {w: contact_visibility(view, which=w, eye=eye, direction=direction)
            for w in ("nominal", "placed")}
    _draw_surfaces(ax, view, seen)
    _draw_cones(ax, view, seen)
    moved = _draw_contacts(ax, view, seen)
    _draw_screw(ax, view)
    ax.set_xlabel("x"); ax.set_ylabel("y"); ax.set_zlabel("z")
    ax.tick_params(labelsize=7)
    ax.legend(handles=_legend_handles(view, moved), loc="upper left", fontsize=7,
              framealpha=0.85)
    ax.set_title(f"{view.title}\n{view.subtitle}", fontsize=8.5)
    return fig, ax, seen


def _z(kind: str, visible: bool) -> int:
    """The zorder of a contact artist of ``kind``: in front of the object when seen."""
    return Z_LAYER[kind] + (Z_FRONT if visible else 0)


def _frame_axes(ax, view: GraspView, elev: float, azim: float) -> None:
    """Equal-aspect limits around everything drawn, and the camera."""
    lo, hi = view.bounds()
    mid, half = (lo + hi) / 2, (hi - lo).max() / 2 * 1.05
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=elev, azim=azim)


def _draw_surfaces(ax, view: GraspView, seen) -> None:
    """The object's parts and each contact's region (with its boundary)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    index = {n: i for i, n in enumerate(view.names)}
    for pname, tris in view.object_parts:
        ax.add_collection3d(Poly3DCollection(tris, facecolors=COLORS["object"], shade=True,
                                             edgecolor="none" if len(tris) > 200 else (0.35, 0.35, 0.4, 0.8),
                                             linewidth=0.6, zorder=Z_OBJECT, gid=pname))
    for name, tris, ring in view.regions:
        vis = bool(seen["nominal"][index[name]])
        if len(tris):
            ax.add_collection3d(Poly3DCollection(tris, facecolor=COLORS["region"], edgecolor="none",
                                                 zorder=_z("region", vis), gid=f"region_{name}"))
        if ring is not None:
            ax.plot(*ring.T, color=(0.05, 0.3, 0.7), lw=0.9, zorder=_z("ring", vis),
                    gid=f"region_{name}_boundary")


def _draw_cones(ax, view: GraspView, seen) -> None:
    """The friction cone at each r* (a segment for a frictionless contact)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    for i, (name, apex, axis, ang, h) in enumerate(view.cones):
        zc = _z("cone", bool(seen["placed"][i]))
        if ang > 1e-6:
            V, F = cone_mesh(apex, axis, ang, h)
            ax.add_collection3d(Poly3DCollection(V[F[: len(F) // 2]], facecolor=COLORS["cone"],
                                                 edgecolor=(0.8, 0.45, 0.0, 0.4), linewidth=0.2,
                                                 zorder=zc, gid=f"cone_{name}"))
        else:
            seg = np.stack([apex, apex + h * axis])
            ax.plot(*seg.T, color=COLORS["cone"][:3], lw=2.0, zorder=zc, gid=f"cone_{name}")


def _draw_contacts(ax, view: GraspView, seen) -> np.ndarray:
    """r0, r*, the displacement, the velocity under u* and the label of each contact;
    returns which contacts moved ((m,) bool)."""
    L = view.length
    d = view.placed - view.nominal
    moved = np.linalg.norm(d, axis=1) > 1e-9 * L
    ks = velocity_scale(view)
    for i, name in enumerate(view.names):
        v0, v1 = bool(seen["nominal"][i]), bool(seen["placed"][i])
        ax.scatter(*view.nominal[i], color=COLORS["nominal"], s=14, depthshade=False,
                   zorder=_z("nominal", v0), gid=f"nominal_{name}")
        ax.scatter(*view.placed[i], color=COLORS["placed"], s=18, depthshade=False,
                   zorder=_z("placed", v1), gid=f"placed_{name}")
        if moved[i]:
            ax.quiver(*view.nominal[i], *d[i], color=COLORS["displacement"], arrow_length_ratio=0.3,
                      lw=1.2, zorder=_z("displacement", v0 or v1), gid=f"displacement_{name}")
        if ks > 0 and np.linalg.norm(view.velocities[i]) > 0:
            ax.quiver(*view.placed[i], *(ks * view.velocities[i]), color=COLORS["velocity"],
                      arrow_length_ratio=0.25, lw=1.0, zorder=_z("velocity", v1),
                      gid=f"velocity_{name}")
        ax.text(*(view.placed[i] + 0.02 * L), name, fontsize=7, zorder=_z("label", v1),
                gid=f"label_{name}")
    return moved


def _draw_screw(ax, view: GraspView) -> None:
    """The screw axis of u* with its direction, or an arrow for a translation."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    L = view.length
    a, b = axis_segment(view)
    if view.screw.kind == "rotation":
        ax.add_collection3d(Line3DCollection([np.stack([a, b])], colors=[COLORS["screw_axis"]],
                                             linewidths=1.6, linestyles="dashdot", zorder=Z_SCREW,
                                             gid="screw_axis"))
        ax.quiver(*b, *(0.12 * L * view.screw.direction), color=COLORS["screw_axis"],
                  arrow_length_ratio=0.4, lw=2.0, zorder=Z_SCREW, gid="screw_axis_direction")
    else:
        c = view.screw.point
        ax.quiver(*c, *(0.25 * L * view.screw.direction), color=COLORS["screw_axis"],
                  arrow_length_ratio=0.3, lw=2.0, zorder=Z_SCREW, gid="screw_axis")


def _legend_handles(view: GraspView, moved) -> list:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = []
    if view.object_parts:
        handles.append(Patch(facecolor=COLORS["object"], edgecolor="0.4", label="object"))
    if view.regions:
        handles.append(Patch(facecolor=COLORS["region"], label="region $R_i$ ($\\|r-r_0\\|\\leq\\rho$)"))
    handles += [Line2D([], [], marker="o", ls="none", color=COLORS["nominal"], label="nominal contact $r_0$"),
                Line2D([], [], marker="o", ls="none", color=COLORS["placed"], label="worst placement $r^*$")]
    if moved.any():
        handles.append(Line2D([], [], color=COLORS["displacement"], label="displacement $r^*-r_0$"))
    handles += [Patch(facecolor=COLORS["cone"], label="friction cone at $r^*$ ($\\mu_0/\\kappa$)"),
                Line2D([], [], color=COLORS["velocity"], label="velocity under $u^*$"),
                Line2D([], [], color=COLORS["screw_axis"], ls="-.",
                       label="screw axis of $u^*$" if view.screw.kind == "rotation"
                       else "$u^*$ (translation)")]
    return handles


def figure(view: GraspView, *, elev: float | None = None, azim: float | None = None,
           size=(7.0, 6.0)):
    """The view as a :class:`matplotlib.figure.Figure` (a notebook displays it; nothing is
    written). Contacts the camera does not see are drawn behind the semi-transparent object
    (:func:`draw_matplotlib`)."""
    import matplotlib

    with matplotlib.rc_context(RC):
        fig, _, _ = draw_matplotlib(view, elev=elev, azim=azim, size=size)
    return fig


#: matplotlib settings of the figures written (fonts kept as text, tight bounding box)
RC = {"font.size": 9, "savefig.bbox": "tight", "svg.fonttype": "none", "pdf.fonttype": 42}


def render_matplotlib(view: GraspView, path, *, elev: float | None = None,
                      azim: float | None = None, dpi: int = 200, size=(7.0, 6.0)) -> Path:
    """Write the view as PNG, PDF or SVG (by suffix) on an Agg canvas (:func:`figure`)."""
    import matplotlib

    path = Path(path)
    with matplotlib.rc_context(RC):
        fig, _, _ = draw_matplotlib(view, elev=elev, azim=azim, size=size)
        fig.savefig(path, dpi=dpi)
    return path
