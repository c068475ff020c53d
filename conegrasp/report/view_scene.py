"""The trimesh renderer of a view: a glTF binary (``.glb``, named nodes) or one coloured
``.ply`` mesh (:mod:`conegrasp.report.view`)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .view_model import (COLORS, POINT_RADIUS, GraspView, axis_segment, cone_mesh,
                         velocity_scale)


def _rgba(name):
    return (np.array(COLORS[name]) * 255).round().astype(np.uint8)


def _arrow_mesh(start, vec, radius):
    import trimesh

    length = float(np.linalg.norm(vec))
    head = min(0.3 * length, 6 * radius)
    shaft = trimesh.creation.cylinder(radius=radius, height=max(length - head, 1e-9), sections=12)
    shaft.apply_translation([0, 0, (length - head) / 2])
    tip = trimesh.creation.cone(radius=2.5 * radius, height=head, sections=12)
    tip.apply_translation([0, 0, length - head])
    m = trimesh.util.concatenate([shaft, tip])
    z = np.array([0.0, 0.0, 1.0])
    T = trimesh.geometry.align_vectors(z, np.asarray(vec, float) / length)
    T[:3, 3] = start
    m.apply_transform(T)
    return m


def _tri_mesh(tris, color):
    import trimesh

    tris = np.asarray(tris, float)
    V = tris.reshape(-1, 3)
    F = np.arange(len(V)).reshape(-1, 3)
    m = trimesh.Trimesh(V, F, process=False)
    m.visual.face_colors = np.tile(_rgba(color), (len(F), 1))
    return m


def scene_nodes(view: GraspView) -> list:
    """(node name, trimesh.Trimesh) pairs of the view, coloured."""
    import trimesh

    L = view.length
    nodes = []
    for i, (name, tris) in enumerate(view.object_parts):
        nodes.append((name if name == "object" else f"object_{name}", _tri_mesh(tris, "object")))
    for name, tris, _ in view.regions:
        if len(tris):
            both = np.concatenate([tris, tris[:, ::-1]])  # visible from either side
            nodes.append((f"region_{name}", _tri_mesh(both, "region")))
    rpt = POINT_RADIUS * L
    for tag, pts in (("nominal", view.nominal), ("placed", view.placed)):
        for name, p in zip(view.names, pts):
            s = trimesh.creation.icosphere(subdivisions=2, radius=rpt)
            s.apply_translation(p)
            s.visual.face_colors = np.tile(_rgba(tag), (len(s.faces), 1))
            nodes.append((f"{tag}_{name}", s))
    for name, a, b in zip(view.names, view.nominal, view.placed):
        if np.linalg.norm(b - a) > 1e-9 * L:
            m = _arrow_mesh(a, b - a, 0.25 * rpt)
            m.visual.face_colors = np.tile(_rgba("displacement"), (len(m.faces), 1))
            nodes.append((f"displacement_{name}", m))
    for name, apex, axis, ang, h in view.cones:
        V, F = cone_mesh(apex, axis, max(ang, math.radians(1.0)), h)
        m = trimesh.Trimesh(V, F, process=False)
        m.visual.face_colors = np.tile(_rgba("cone"), (len(F), 1))
        nodes.append((f"cone_{name}", m))
    ks = velocity_scale(view)
    if ks > 0:
        for name, p, v in zip(view.names, view.placed, view.velocities):
            if np.linalg.norm(v) * ks > 1e-6 * L:
                m = _arrow_mesh(p, ks * v, 0.25 * rpt)
                m.visual.face_colors = np.tile(_rgba("velocity"), (len(m.faces), 1))
                nodes.append((f"velocity_{name}", m))
    a, b = axis_segment(view)
    if view.screw.kind == "rotation":
        m = _arrow_mesh(a, b - a, 0.3 * rpt)
    else:
        m = _arrow_mesh(view.screw.point, 0.25 * L * view.screw.direction, 0.3 * rpt)
    m.visual.face_colors = np.tile(_rgba("screw_axis"), (len(m.faces), 1))
    nodes.append(("screw_axis", m))
    return nodes


def render_trimesh(view: GraspView, path) -> Path:
    """Write the view as a glTF binary (``.glb``, named nodes) or one coloured ``.ply`` mesh."""
    import trimesh

    path = Path(path)
    nodes = scene_nodes(view)
    if path.suffix.lower() == ".ply":
        trimesh.util.concatenate([m for _, m in nodes]).export(path)
        return path
    scene = trimesh.Scene()
    for name, m in nodes:
        scene.add_geometry(m, node_name=name, geom_name=name)
    scene.metadata["title"] = view.title
    scene.metadata.update({k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                           for k, v in view.info.items()})
    data = scene.export(file_type="glb")
    path.write_bytes(data)
    return path
