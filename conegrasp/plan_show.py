"""Pictures of planned grasps (``conegrasp plan --show N``): the object, the hand, the contacts.

One PNG per grasp, two views side by side (along the approach axis and from the side): the
object mesh (semi-transparent), each contact with its inward normal and its friction cone's
rim, and for a parallel jaw the hand's collision boxes (:func:`conegrasp.plan_candidates.hand_boxes`,
the fingers closed on the contacts) at the planned pose. The title gives the rank, the
``plan_score`` and where it comes from, ρ^S/L, ``zeta0`` and ``mu_min``.

Figures are drawn on their own Agg canvas (:func:`conegrasp.report.plots.new_figure`): pyplot
is not used and the caller's matplotlib backend is untouched. Needs the ``[view]`` extra.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

MAX_FACES = 4000
"""Faces drawn per view at most (a larger mesh is drawn from an even sample of its faces)."""

VIEWS = ((20.0, -60.0), (10.0, 30.0))
"""(elevation, azimuth) of the two views, degrees, in the hand's frame when there is one."""


def _box_edges(lo, hi) -> list:
    c = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                  for z in (lo[2], hi[2])])
    pairs = [(0, 1), (0, 2), (0, 4), (1, 3), (1, 5), (2, 3), (2, 6), (3, 7), (4, 5), (4, 6),
             (5, 7), (6, 7)]
    return [c[[a, b]] for a, b in pairs]


def _frame(row) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and origin the picture is drawn in: the hand's frame (parallel jaw) or the
    contacts' centroid with the world axes."""
    if row.get("pose") is not None:
        T = np.asarray(row["pose"], float).reshape(4, 4)
        return T[:3, :3], T[:3, 3]
    return np.eye(3), np.asarray(row["contact_positions"], float).mean(axis=0)


def draw_grasp(row: dict, mesh, *, gripper=None, mu: float = 0.5, title: str | None = None):
    """A Figure of one planned grasp (a row of :class:`conegrasp.plan.PlanResult`)."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    from .plan_candidates import hand_body, hand_boxes
    from .report.plots import new_figure

    R, o = _frame(row)
    V = (np.asarray(mesh.vertices, float) - o) @ R          # in the drawing frame
    F = np.asarray(mesh.faces)
    if len(F) > MAX_FACES:
        F = F[np.linspace(0, len(F) - 1, MAX_FACES).astype(int)]
    P = (np.asarray(row["contact_positions"], float) - o) @ R
    N = np.asarray(row["contact_normals"], float) @ R
    size = float(np.linalg.norm(np.ptp(V, axis=0)))
    fig = new_figure((11, 5.2), ncols=1)[0]
    fig.clear()
    boxes = []
    if gripper is not None and row.get("pose") is not None:
        closed_x = P[:, 0] if len(P) == 2 else None
        boxes = hand_boxes(gripper, hand_body(gripper), closed_x)
    for k, (elev, azim) in enumerate(VIEWS):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        ax.add_collection3d(Poly3DCollection(V[F], facecolor=(0.7, 0.75, 0.8, 0.25),
                                             edgecolor=(0.4, 0.45, 0.5, 0.15), linewidth=0.2))
        for lo, hi in boxes:
            ax.add_collection3d(Line3DCollection(_box_edges(lo, hi), colors="tab:blue",
                                                 linewidths=0.8))
        L = 0.15 * size
        for i, (p, n) in enumerate(zip(P, N)):
            ax.scatter(*p, color="tab:red", s=25, depthshade=False)
            ax.quiver(*p, *(L * n), color="tab:red", linewidth=1.2, arrow_length_ratio=0.2)
            # the friction cone's rim at height L along the normal (half-angle atan mu)
            helper = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
            e1 = np.cross(n, helper)
            e1 /= np.linalg.norm(e1)
            e2 = np.cross(n, e1)
            t = np.linspace(0, 2 * math.pi, 48)
            rim = p + L * n + (L * mu) * (np.outer(np.cos(t), e1) + np.outer(np.sin(t), e2))
            ax.plot(rim[:, 0], rim[:, 1], rim[:, 2], color="tab:orange", linewidth=0.8)
            ax.text(*(p + 1.2 * L * n), f"C{i + 1}", color="tab:red", fontsize=8)
        lo, hi = V.min(axis=0), V.max(axis=0)
        if boxes:
            B = np.concatenate([np.array(b) for b in boxes])
            lo, hi = np.minimum(lo, B.min(axis=0)), np.maximum(hi, B.max(axis=0))
        c, r = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
        ax.set_xlim(c[0] - r, c[0] + r)
        ax.set_ylim(c[1] - r, c[1] + r)
        ax.set_zlim(c[2] - r, c[2] + r)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=elev, azim=azim)
        ax.set_xlabel("x (closing)" if boxes else "x")
        ax.set_ylabel("y")
        ax.set_zlabel("z (approach)" if boxes else "z")
        ax.tick_params(labelsize=6)
    fig.suptitle(title or "", fontsize=9)
    return fig


def _num(v) -> str:
    return "-" if v is None else f"{v:.4g}"


def grasp_title(row: dict) -> str:
    """The picture's title: rank, plan_score and its source, ρ^S/L, zeta0, mu_min."""
    return (f"rank {row.get('rank')}: plan_score {_num(row.get('plan_score'))} "
            f"({row.get('plan_score_source') or 'screened only'}), "
            f"rho_s/L {_num(row.get('rho_s_rel'))}, zeta0 {_num(row.get('zeta0'))}, "
            f"mu_min {_num(row.get('mu_min'))}")


def show_grasps(rows: list, mesh, path_stem, n: int, *, gripper=None, mu: float = 0.5,
                dpi: int = 120) -> list[str]:
    """Write pictures of the first ``n`` rows: ``<path_stem>_grasp_01.png``, ...; their paths."""
    from .errors import InputError

    stem = Path(path_stem)
    out = []
    for row in rows[:n]:
        fig = draw_grasp(row, mesh, gripper=gripper, mu=mu, title=grasp_title(row))
        p = stem.with_name(f"{stem.name}_grasp_{int(row['rank']):02d}.png")
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
            fig.savefig(p, dpi=dpi)
        except OSError as exc:
            raise InputError("show", f"cannot write {p}: {exc.strerror or exc}") from None
        out.append(str(p))
    return out
