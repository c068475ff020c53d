"""3D views (conegrasp.report.view): every output format rendered headlessly and checked."""

import math

import numpy as np
import pytest

from conegrasp.data.examples import example
from conegrasp.problem1 import solve_problem1
from conegrasp.report.view import GraspView, build_view, render, screw_of, show


@pytest.fixture(scope="module")
def wedge4():
    p = example("wedge")
    return p, solve_problem1(p, 1.0, 4.0)


@pytest.fixture(scope="module")
def wedge_view(wedge4):
    return build_view(*wedge4)


def _pixels(path):
    import matplotlib.image as mpimg

    return np.asarray(mpimg.imread(path), float)


def test_screw_of_rotation_translation():
    # rotation about the z axis through (1, 2, 0) with pitch 0.5: v = -ω × q + h ω
    w = np.array([0.0, 0.0, 2.0])
    q = np.array([1.0, 2.0, 0.0])
    v = -np.cross(w, q) + 0.5 * w
    s = screw_of(np.concatenate([v, w]), center=np.array([0.0, 0.0, 7.0]))
    assert s.kind == "rotation"
    assert np.allclose(s.direction, [0, 0, 1]) and math.isclose(s.pitch, 0.5)
    assert np.allclose(s.point, [1.0, 2.0, 7.0])  # the axis point nearest the centre
    # every point on the axis moves along the axis (a screw), at speed h·|ω|
    for t in (-3.0, 4.0):
        r = s.point + t * s.direction
        vel = v + np.cross(w, r)
        assert np.allclose(vel, 0.5 * w)
    t = screw_of([0.0, 3.0, 4.0, 0.0, 0.0, 0.0])
    assert t.kind == "translation" and np.allclose(t.direction, [0, 0.6, 0.8]) and math.isinf(t.pitch)


def test_build_view_geometry(wedge4, wedge_view):
    p, res = wedge4
    v = wedge_view
    assert isinstance(v, GraspView)
    assert np.allclose(v.placed, res.placement) and np.allclose(v.nominal, p.grasp.positions)
    # the wedge's five faces (two contacts share x+ and the slope), one region per contact
    assert len(v.object_parts) == 5
    assert [r[0] for r in v.regions] == [c.name for c in p.grasp.contacts]
    for (name, tris, ring), c in zip(v.regions, p.grasp.contacts):
        # region triangles lie within rho of the planned point (plus the drawing lift)
        d = np.linalg.norm(tris.reshape(-1, 3) - c.position, axis=1)
        assert d.max() <= 4.0 + 0.01 * v.length
        assert np.allclose(np.linalg.norm(ring - c.position, axis=1), 4.0, atol=0.01 * v.length)
    # cones: half-angle atan(mu0/kappa), axis pointing out of the object
    for (name, apex, axis, ang, h), c, n in zip(v.cones, p.grasp.contacts, res.normals):
        assert math.isclose(ang, math.atan(c.mu))
        assert np.allclose(axis, -n)
    # velocities are those of the twist at r*: their normal parts are d_n >= 0 (escape)
    dn = np.einsum("ij,ij->i", v.velocities, res.normals)
    assert dn.min() >= -1e-9


@pytest.mark.parametrize("suffix", [".png", ".pdf", ".svg"])
def test_render_matplotlib_formats(wedge_view, tmp_path, suffix):
    out = render(wedge_view, tmp_path / f"w{suffix}", dpi=80)
    data = out.read_bytes()
    assert len(data) > 5000
    if suffix == ".png":
        img = _pixels(out)
        assert img.shape[0] > 300 and img.shape[1] > 300
        assert img[..., :3].std() > 0.05          # not blank
        assert (img[..., :3].std(axis=2) > 0.1).mean() > 0.005  # coloured marks present
    elif suffix == ".pdf":
        assert data.startswith(b"%PDF")
    else:
        assert b"<svg" in data[:2000] and data.count(b"<path") > 50


def test_view_changes_the_picture(wedge_view, tmp_path):
    a = _pixels(render(wedge_view, tmp_path / "a.png", dpi=60))
    b = _pixels(render(wedge_view, tmp_path / "b.png", dpi=60, elev=80, azim=10))
    assert a.shape != b.shape or np.abs(a - b).mean() > 0.01


def test_glb_named_nodes_load_back(wedge_view, tmp_path):
    import trimesh

    out = render(wedge_view, tmp_path / "w.glb")
    scene = trimesh.load(out)
    assert isinstance(scene, trimesh.Scene)
    nodes = set(scene.graph.nodes_geometry)
    names = [f"C{i}" for i in range(1, 8)]
    expected = {"screw_axis"} | {f"{k}_{c}" for k in ("region", "nominal", "placed", "cone")
                                 for c in names}
    assert expected <= nodes
    assert any(n.startswith("object") for n in nodes)
    # every contact of the wedge moves at rho = 4 (the worst placement is on the boundary)
    assert {f"displacement_{c}" for c in names} <= nodes
    # geometry comes back where it was drawn: placed_C1 is a small sphere around r*_1
    g = scene.geometry[scene.graph["placed_C1"][1]]
    T = scene.graph["placed_C1"][0]
    centre = (T[:3, :3] @ g.vertices.mean(axis=0)) + T[:3, 3]
    assert np.allclose(centre, wedge_view.placed[0], atol=1e-3 * wedge_view.length)


def test_ply_loads_back(wedge_view, tmp_path):
    import trimesh

    out = render(wedge_view, tmp_path / "w.ply")
    m = trimesh.load(out)
    assert isinstance(m, trimesh.Trimesh) and len(m.faces) > 1000
    lo, hi = wedge_view.bounds()
    assert np.all(m.bounds[0] >= lo - 0.7 * wedge_view.length)
    assert m.visual.face_colors.shape[0] == len(m.faces)
    assert len(np.unique(m.visual.face_colors[:, :3], axis=0)) >= 5  # object, regions, cones, ...


def test_show_parametric_and_unknown_format(tmp_path):
    from conegrasp.errors import InputError

    p = example("pipe")
    path, res = show(p, tmp_path / "pipe.png", rho=1.0, n_starts=2, dpi=60)
    img = _pixels(path)
    assert img[..., :3].std() > 0.05 and res.rho == 1.0
    with pytest.raises(InputError, match="out"):
        show(p, tmp_path / "pipe.bmp", rho=1.0)


def test_show_mesh_grasp(tmp_path):
    import trimesh

    from conegrasp.data.test_objects import wedge_mesh_problem

    p = wedge_mesh_problem()
    res = solve_problem1(p, 1.0, 2.0, n_starts=2)
    v = build_view(p, res)
    assert v.object_parts[0][0] == "object" and len(v.object_parts[0][1]) == 8
    assert len(v.regions) == 7 and all(len(t) for _, t, _ in v.regions)
    for (name, tris, _), c in zip(v.regions, p.grasp.contacts):
        # the clipped discs stay within rho (plus the drawing lift) and cover about pi rho^2
        d = np.linalg.norm(tris.reshape(-1, 3) - c.position, axis=1)
        assert d.max() <= 2.0 + 0.01 * v.length
        a, b = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
        area = 0.5 * np.linalg.norm(np.cross(a, b), axis=1).sum()
        assert 0.25 * math.pi * 4.0 < area <= 1.001 * math.pi * 4.0
    scene = trimesh.load(render(v, tmp_path / "m.glb"))
    assert "object" in scene.graph.nodes_geometry
