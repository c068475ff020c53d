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

    from matplotlib.figure import Figure

    p = example("pipe")
    fig = show(p, tmp_path / "pipe.png", rho=1.0, n_starts=2, dpi=60)
    assert isinstance(fig, Figure) and fig.result.rho == 1.0
    img = _pixels(tmp_path / "pipe.png")
    assert img[..., :3].std() > 0.05
    with pytest.raises(InputError, match="out"):
        show(p, tmp_path / "pipe.bmp", rho=1.0)


def test_show_returns_the_figure_and_writes_only_when_given_a_path(tmp_path, monkeypatch):
    import trimesh
    from matplotlib.figure import Figure

    monkeypatch.chdir(tmp_path)
    p = example("wedge")
    fig = show(p, rho=4.0, n_starts=1)
    assert isinstance(fig, Figure) and not any(tmp_path.iterdir())
    assert fig.result.rho == 4.0 and fig.axes[0].name == "3d"
    scene = show(p, tmp_path / "w.glb", rho=4.0, n_starts=1)
    assert isinstance(scene, trimesh.Scene) and "screw_axis" in scene.graph.nodes_geometry
    assert "screw_axis" in trimesh.load(tmp_path / "w.glb").graph.nodes_geometry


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


# ---------------------------------------------------------------------------
# depth order: contacts the camera does not see are drawn behind the object
# ---------------------------------------------------------------------------

EXAMPLES = __import__("pathlib").Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture(scope="module")
def box_view():
    from conegrasp.io import load_spec

    p = load_spec(str(EXAMPLES / "box_planes.yaml"))   # C1 on x = -20, C2 on x = +20, C3 below
    return build_view(p, solve_problem1(p, 1.0, 2.0, n_starts=2))


def _zorders(ax):
    return {a.get_gid(): a.get_zorder() for a in ax.get_children() if a.get_gid()}


@pytest.mark.parametrize("elev, azim, seen", [(20, 0, [False, True, False]),     # from +x, above
                                              (-20, 180, [True, False, True]),   # from -x, below
                                              (22, -58, [False, True, False])])  # the default
def test_box_contact_visibility_and_zorders(box_view, elev, azim, seen):
    import matplotlib.pyplot as plt

    from conegrasp.report.view import Z_OBJECT, contact_visibility, draw_matplotlib

    for which in ("placed", "nominal"):
        assert contact_visibility(box_view, elev, azim, which=which).tolist() == seen
    fig, ax, vis = draw_matplotlib(box_view, elev=elev, azim=azim)
    try:
        z = _zorders(ax)
    finally:
        plt.close(fig)
    assert vis["placed"].tolist() == seen   # the axes' own (perspective) camera agrees
    assert {z[g] for g in z if g.startswith("face_")} == {Z_OBJECT}
    for name, s in zip(box_view.names, seen):
        kinds = ("region", "region_{}_boundary", "cone", "nominal", "placed", "displacement",
                 "velocity", "label")
        gids = [k.format(name) if "{}" in k else f"{k}_{name}" for k in kinds]
        present = [g for g in gids if g in z]
        assert {"cone", "nominal", "placed", "label"} <= {g.split("_")[0] for g in present}
        for g in present:
            assert (z[g] > Z_OBJECT) == s, (g, z[g])
    assert z["screw_axis"] > Z_OBJECT


def test_opposite_views_see_opposite_faces(box_view):
    from conegrasp.report.view import contact_visibility

    # the pinching contacts face +x and -x: from the two ends of the x axis each is seen once
    a = contact_visibility(box_view, 0.0, 0.0)
    b = contact_visibility(box_view, 0.0, 180.0)
    assert a[:2].tolist() == [False, True] and b[:2].tolist() == [True, False]


def test_visible_points_occluded_by_another_part():
    from conegrasp.report.view import visible_points

    # a point on the floor z = 0 facing up (inward normal -z), a plate above it at z = 5
    pt, n = np.array([[0.0, 0.0, 0.0]]), np.array([[0.0, 0.0, -1.0]])
    plate = np.array([[[-1, -1, 5], [1, -1, 5], [1, 1, 5]], [[-1, -1, 5], [1, 1, 5], [-1, 1, 5]]], float)
    up = np.array([0.0, 0.0, 1.0])
    assert not visible_points(pt, n, plate, direction=up, offset=0.01)[0]
    assert visible_points(pt, n, plate[:0], direction=up, offset=0.01)[0]
    # seen from the side the plate is not in the way; from below the point faces away
    side = np.array([1.0, 0.0, 0.3]) / np.linalg.norm([1.0, 0.0, 0.3])
    assert visible_points(pt, n, plate, direction=side, offset=0.01)[0]
    assert not visible_points(pt, n, plate[:0], direction=-up, offset=0.01)[0]
    # a perspective eye between the point and the plate: the plate is behind the camera
    assert visible_points(pt, n, plate, eye=[0.0, 0.0, 3.0], offset=0.01)[0]
    assert not visible_points(pt, n, plate, eye=[0.0, 0.0, 9.0], offset=0.01)[0]
    # without a normal only the ray counts (the point's own face, within the offset, does not)
    floor = np.array([[[-1, -1, 0], [1, -1, 0], [0, 1, 0]]], float)
    assert visible_points(pt, None, floor, direction=up, offset=0.01)[0]
    assert not visible_points(pt, None, np.concatenate([floor, plate]), direction=up, offset=0.01)[0]


def test_convex_mesh_visibility_is_facing():
    from conegrasp.data.test_objects import wedge_mesh_problem
    from conegrasp.report.view import contact_visibility, view_direction

    # on a convex closed mesh nothing but a point's own side can hide it
    p = wedge_mesh_problem()
    v = build_view(p, solve_problem1(p, 1.0, 0.0))
    counts = np.zeros(len(v.names), int)
    for elev, azim in ((22, -58), (60, 120), (-30, 45), (10, 200)):
        seen = contact_visibility(v, elev, azim)
        facing = -np.einsum("ij,j->i", v.normals, view_direction(elev, azim)) > 1e-9
        assert seen.tolist() == facing.tolist()
        counts += seen
    assert 0 < counts.sum() < 4 * len(v.names)   # both kinds occur


def test_camera_of_matches_view(box_view):
    import matplotlib.pyplot as plt

    from conegrasp.report.view import camera_of, draw_matplotlib, view_direction

    fig, ax, _ = draw_matplotlib(box_view, elev=35, azim=-60)
    try:
        eye, d = camera_of(ax)
        lims = np.array([ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d()])
        assert eye is not None and np.linalg.norm(eye - lims.mean(axis=1)) > 2 * np.ptp(lims[0])
        assert d @ view_direction(35, -60) > 0.999
        ax.set_proj_type("ortho")
        eye, d = camera_of(ax)
        assert eye is None and np.allclose(d, view_direction(35, -60))
    finally:
        plt.close(fig)


def test_svg_keeps_contact_ids(box_view, tmp_path):
    data = render(box_view, tmp_path / "b.svg").read_bytes()
    assert all(f'id="{g}_C2"'.encode() in data for g in ("cone", "placed", "nominal"))
