"""Meshed objects: validation, snapping, singular points, regions, exact inner problem."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from conegrasp.cones.margin import contact_margins
from conegrasp.cones.models import TYPE_CODES, ContactType
from conegrasp.errors import InputError, RegionError
from conegrasp.data.test_objects import (MESHES, PIPE_CONTACTS, box_mesh, cylinder_mesh, mesh_problem,
                              pipe_mesh, pipe_mesh_problem, wedge_mesh)
from conegrasp.problem1 import solve_problem1
from conegrasp.surfaces import SURFACE_TYPES, DiscRegion, parse_surface
from conegrasp.surfaces.mesh import (SHARP_ANGLE_DEG, MeshRegion, MeshSurface, load_mesh_object,
                                     validate_mesh)

# paper, Example 1 (expectations only)
ZETA_WEDGE_0 = -6.1698e-2
ZETA_WEDGE_4 = 5.6618e-2


@pytest.fixture(scope="module")
def wedge_surface():
    return MeshSurface(wedge_mesh())


# -- generators and validation ---------------------------------------------

@pytest.mark.parametrize("name", sorted(MESHES))
def test_generators_give_valid_meshes(name):
    mesh = MESHES[name]()
    validate_mesh(mesh)
    assert mesh.volume > 0


def test_wedge_mesh_is_the_six_vertices():
    m = wedge_mesh()
    assert len(m.vertices) == 6 and len(m.faces) == 8
    assert m.volume == pytest.approx(50 * 50 * 50 * math.sqrt(3) / 2, rel=1e-12)


@pytest.mark.parametrize("n_straight", [1, 3])
def test_pipe_mesh_vertices_on_the_paper_surfaces(n_straight):
    m = pipe_mesh(16, n_straight=n_straight)
    assert len(m.faces) == 2 * 16 * (2 * n_straight + 9) + 2 * 16
    V = m.vertices
    # distance to the pipe's axis (piecewise: S1, S2, S3) is the tube radius, or less on the caps
    def axis_dist(p):
        x, y, z = p
        if y >= 0:
            return math.hypot(x, z - 40.0)
        if z <= 0 and y <= -40 + 1e-9 or z < 0:
            return math.hypot(x, y + 40.0)
        return math.hypot(x, math.hypot(y, z) - 40.0)
    d = np.array([axis_dist(p) for p in V])
    assert np.all(d <= 10 + 1e-9)
    assert np.sum(np.isclose(d, 10.0)) == len(V) - 2   # all but the two cap centres


def _broken(kind):
    m = box_mesh()
    if kind == "open":
        return trimesh.Trimesh(m.vertices, m.faces[1:], process=False), "not closed"
    if kind == "inward":
        return trimesh.Trimesh(m.vertices, m.faces[:, ::-1], process=False), "oriented inward"
    if kind == "winding":
        f = m.faces.copy()
        f[0] = f[0][::-1]
        return trimesh.Trimesh(m.vertices, f, process=False), "not consistently oriented"
    if kind == "degenerate":
        V = np.vstack([m.vertices, m.vertices[:1]])
        f = np.vstack([m.faces, [[0, 1, 0]]])
        return trimesh.Trimesh(V, f, process=False), "degenerate"
    if kind == "empty":
        return trimesh.Trimesh(np.zeros((0, 3)), np.zeros((0, 3), int), process=False), "no faces"
    raise ValueError(kind)


@pytest.mark.parametrize("kind", ["open", "inward", "winding", "degenerate", "empty"])
def test_bad_meshes_give_one_line_errors(kind):
    mesh, words = _broken(kind)
    with pytest.raises(InputError) as e:
        MeshSurface(mesh)
    msg = str(e.value)
    assert "\n" not in msg and words in msg and msg.startswith("object.mesh:")


# -- files ------------------------------------------------------------------

@pytest.mark.parametrize("ext", ["stl", "obj", "ply", "off", "glb"])
def test_load_mesh_object_formats(tmp_path, ext):
    wedge_mesh().export(tmp_path / f"w.{ext}")
    s = load_mesh_object({"mesh": f"w.{ext}"}, tmp_path)
    assert isinstance(s, MeshSurface)
    assert s.mesh.volume == pytest.approx(wedge_mesh().volume, rel=1e-6)


def test_load_mesh_object_scale_and_units(tmp_path):
    wedge_mesh().export(tmp_path / "w.stl")
    s = load_mesh_object({"mesh": "w.stl", "scale": 0.001, "units": "m"}, tmp_path)
    assert s.mesh.extents == pytest.approx(wedge_mesh().extents, rel=1e-6)  # STL is float32
    s = load_mesh_object({"mesh": str(tmp_path / "w.stl"), "scale": 2}, "/nonexistent")
    assert s.mesh.extents == pytest.approx(2 * wedge_mesh().extents, rel=1e-6)


@pytest.mark.parametrize("spec, field", [
    ({"mesh": "missing.stl"}, "object.mesh"),
    ({}, "object.mesh"),
    ({"mesh": "w.stl", "scale": -1}, "object.scale"),
    ({"mesh": "w.stl", "scale": "big"}, "object.scale"),
    ({"mesh": "w.stl", "units": "furlong"}, "object.units"),
    ({"mesh": "w.stl", "sharp_angle": 200}, "object.mesh.sharp_angle"),
    ({"mesh": "w.stl", "colour": "red"}, "object.colour"),
    ({"mesh": "junk.stl"}, "object.mesh"),
    ({"mesh": "open.stl"}, "object.mesh"),
])
def test_load_mesh_object_errors(tmp_path, spec, field):
    wedge_mesh().export(tmp_path / "w.stl")
    (tmp_path / "junk.stl").write_bytes(b"this is not a mesh\x00\x01")
    _broken("open")[0].export(tmp_path / "open.stl")
    with pytest.raises(InputError) as e:
        load_mesh_object(spec, tmp_path)
    assert e.value.field == field and "\n" not in str(e.value)


def test_mesh_surface_registered(tmp_path):
    assert "mesh" in SURFACE_TYPES
    wedge_mesh().export(tmp_path / "w.off")
    s = parse_surface({"type": "mesh", "mesh": str(tmp_path / "w.off")}, "contacts[0].surface",
                      None, None)
    assert isinstance(s, MeshSurface)


# -- snapping ---------------------------------------------------------------

def test_snap_returns_point_and_inward_normal(wedge_surface):
    p, n = wedge_surface.snap([-25.3, 25.0, 15.0], where="contacts[0]")
    assert p == pytest.approx([-25.0, 25.0, 15.0])
    assert n == pytest.approx([1.0, 0.0, 0.0])


def test_snap_too_far_names_the_contact(wedge_surface):
    with pytest.raises(InputError) as e:
        wedge_surface.snap([-40.0, 25.0, 15.0], where="contacts[3]")
    assert e.value.field == "contacts[3].position" and "snap tolerance" in str(e.value)
    # an explicit tolerance
    p, _ = wedge_surface.snap([-40.0, 25.0, 15.0], tol=20.0)
    assert p[0] == pytest.approx(-25.0)


def test_wedge_mesh_contacts_match_example_1(wedge_on_mesh, wedge):
    ref = wedge
    assert wedge_on_mesh.grasp.positions == pytest.approx(ref.grasp.positions, abs=1e-9)
    assert wedge_on_mesh.grasp.normals == pytest.approx(ref.grasp.normals, abs=1e-12)


# -- singular points and rho^U ------------------------------------------------

def test_sharp_edges_box_and_wedge():
    assert len(MeshSurface(box_mesh()).sharp_edges) == 12        # diagonals are not sharp
    assert len(MeshSurface(wedge_mesh()).sharp_edges) == 9
    assert len(MeshSurface(MESHES["icosphere"]()).sharp_edges) == 0
    cyl = MeshSurface(cylinder_mesh(sections=48))
    assert len(cyl.sharp_edges) == 2 * 48                       # the two rims only
    # the threshold is documented and adjustable
    assert SHARP_ANGLE_DEG == 30.0
    assert len(MeshSurface(cylinder_mesh(sections=48), sharp_angle=5.0).sharp_edges) > 2 * 48


def test_rho_upper_wedge_matches_face_outlines(wedge_on_mesh, wedge):
    ref = wedge
    assert wedge_on_mesh.rho_upper_per_contact() == pytest.approx(ref.rho_upper_per_contact(),
                                                                     rel=1e-12)


def test_rho_upper_cylinder_side_is_distance_to_rim():
    s = MeshSurface(cylinder_mesh(radius=15.0, height=60.0, sections=48))
    p, _ = s.snap([15.0, 0.0, 20.0], tol=1.0)
    ru, feat = s.rho_upper_info(p)
    assert ru == pytest.approx(10.0, rel=1e-9) and feat["kind"] in ("edge", "vertex")
    if feat["kind"] == "edge":
        assert feat["dihedral_deg"] == pytest.approx(90.0, abs=1e-6)


def test_region_past_sharp_edge_raises_unless_allowed():
    s = MeshSurface(box_mesh((60.0, 40.0, 30.0)))
    c = np.array([25.0, 0.0, 15.0])        # top face, 5 from the x = 30 edge
    assert s.rho_upper(c) == pytest.approx(5.0)
    with pytest.raises(RegionError) as e:
        s.region(c, 6.0, where="contacts[1]")
    assert e.value.field == "contacts[1].rho" and e.value.rho_upper == pytest.approx(5.0)
    assert "sharp edge" in str(e.value)
    rg = s.region(c, 6.0, allow_singular=True)
    normals = {tuple(np.round(n, 9)) for n in rg.normals}
    assert (0.0, 0.0, -1.0) in normals and (-1.0, 0.0, 0.0) in normals
    # exact maximiser may use the side face with its own normal
    u = np.array([-1.0, 0, 0, 0, 0, 0])
    p, z = rg.best_placement(u, ContactType.FPC, 0.0, 0.0)
    r, n, _, _ = rg.evaluate(p)
    assert n == pytest.approx([-1.0, 0.0, 0.0]) and z == pytest.approx(1.0)


def test_region_keeps_only_the_connected_part():
    # a thin plate: the opposite wall is inside the ball but not connected to it
    s = MeshSurface(box_mesh((60.0, 40.0, 2.0)))
    rg = s.region([0.0, 0.0, 1.0], 5.0, allow_singular=True)
    assert np.all(rg.normals[:, 2] < -0.5)
    pts = rg.sample_points(200, 0)
    assert np.allclose(pts[:, 2], 1.0)


# -- regions: sampling, chart, exact inner problem -----------------------------

def test_sample_points_in_region_and_on_rim(wedge_surface):
    rg = wedge_surface.region([-25.0, 25.0, 15.0], 4.0)
    pts, nrm = rg.sample_points(400, np.random.default_rng(1), return_normals=True)
    d = np.linalg.norm(pts - rg.center, axis=1)
    assert np.all(d <= 4.0 + 1e-9) and np.allclose(pts[:, 0], -25.0)
    assert np.sum(np.isclose(d, 4.0)) >= 200
    assert np.allclose(nrm, [1.0, 0.0, 0.0])
    # the area part is uniform: mean radius² of a uniform disc is ρ²/2
    inner = d[~np.isclose(d, 4.0)]
    assert np.mean(inner ** 2) == pytest.approx(8.0, rel=0.15)


def test_sample_is_reproducible(wedge_surface):
    rg = wedge_surface.region([25.0, 50.0, 15.0], 4.0)
    assert np.array_equal(rg.sample(50, 3), rg.sample(50, 3))


def test_chart_reproduces_surface_points_and_jacobian():
    s = MeshSurface(pipe_mesh(16))
    pt, _ = s.snap(PIPE_CONTACTS[0])
    rg = s.region(pt, 3.0)
    for p in rg.sample(20, 2):
        r, n, dr, dn = rg.evaluate(p)
        assert r == pytest.approx(rg.center + p, abs=1e-9)
        assert np.allclose(dn, 0.0)
        # finite differences of r along the face (interior points)
        h = 1e-6
        for j in range(3):
            e = np.zeros(3); e[j] = h
            fd = (rg.evaluate(p + e)[0] - rg.evaluate(p - e)[0]) / (2 * h)
            assert fd == pytest.approx(dr[:, j], abs=1e-5)


@pytest.mark.parametrize("ctype", list(ContactType))
def test_best_placement_matches_disc_on_flat_face(ctype, wedge_surface):
    # C1 of the wedge: the whole disc of radius 4 lies in the face x = -25
    rg = wedge_surface.region([-25.0, 25.0, 15.0], 4.0)
    disc = DiscRegion(rg.center, rg.center_normal, np.array([0.0, 1, 0]), np.array([0.0, 0, 1]), 4.0)
    rng = np.random.default_rng(7)
    for _ in range(5):
        u = rng.standard_normal(6); u /= np.linalg.norm(u)
        _, z_mesh = rg.best_placement(u, ctype, 0.2, 0.2)
        _, z_disc = disc.best_placement(u, ctype, 0.2, 0.2)
        assert z_mesh == pytest.approx(z_disc, abs=1e-8)


@pytest.mark.parametrize("ctype", list(ContactType))
def test_best_placement_beats_every_sample_on_curved_mesh(ctype):
    s = MeshSurface(pipe_mesh(32))
    pt, _ = s.snap(PIPE_CONTACTS[1])
    rg = s.region(pt, 3.0)
    assert len(rg.faces) > 8
    rng = np.random.default_rng(3)
    for _ in range(8):
        u = rng.standard_normal(6); u /= np.linalg.norm(u)
        p, z = rg.best_placement(u, ctype, 0.4, 0.3)
        assert rg.ball_gap(p)[0] >= -1e-9
        # the chart reproduces the maximiser and its face's normal
        assert rg.margin(u, ctype, 0.4, 0.3, p) == z
        zs = [rg.margin(u, ctype, 0.4, 0.3, q) for q in rg.sample(300, rng)]
        assert z >= max(zs) - 1e-9


@pytest.mark.parametrize("ctype", list(ContactType))
def test_face_margin_and_supergradient(ctype):
    """MeshRegion's per-face ζ_i (flat normals) is the reference law of cones.margin, and
    its gradient in the in-face coordinates matches central finite differences."""
    s = MeshSurface(pipe_mesh(16))
    pt, _ = s.snap(PIPE_CONTACTS[1])
    rg = s.region(pt, 3.0)
    k = len(rg.faces)
    rng = np.random.default_rng(4)
    for _ in range(4):
        u = rng.standard_normal(6); u /= np.linalg.norm(u)
        p2 = rng.normal(size=(k, 2))
        z, g, delta = rg._zeta_grad_at(u, ctype, 0.4, 0.3, p2)
        x = rg.disc_center + np.einsum("kij,kj->ki", rg.frames, p2)
        ref = contact_margins(u, x, rg.normals, np.full(k, TYPE_CODES[ctype]), np.full(k, 0.4),
                              np.full(k, 0.3))
        np.testing.assert_allclose(z, ref, atol=1e-14)
        np.testing.assert_allclose(delta, u[:3] + np.cross(u[3:], x), atol=1e-14)
        h = 1e-6
        for j in range(2):
            e = np.zeros((k, 2)); e[:, j] = h
            fd = (rg._zeta_grad_at(u, ctype, 0.4, 0.3, p2 + e)[0]
                  - rg._zeta_grad_at(u, ctype, 0.4, 0.3, p2 - e)[0]) / (2 * h)
            smooth = np.abs(fd - g[:, j]) < 1e-6
            # away from the kinks (d_t = 0, SFCl's switch) the law is smooth: they agree
            assert np.mean(smooth) > 0.9, (ctype, j)


def test_sample_placements_are_sample_points(wedge_surface):
    rg = wedge_surface.region([-25.0, 25.0, 15.0], 4.0)
    P, R, N = rg.sample_placements(30, np.random.default_rng(2))
    pts, nrm = rg.sample_points(30, np.random.default_rng(2), return_normals=True)
    np.testing.assert_array_equal(R, pts)
    np.testing.assert_array_equal(N, nrm)
    np.testing.assert_array_equal(P, pts - rg.center)
    assert rg.surface_kind == "mesh"


def test_region_zero_radius_is_the_point(wedge_surface):
    rg = wedge_surface.region([25.0, 25.0, 25.0], 0.0)
    p, z = rg.best_placement(np.array([1.0, 0, 0, 0, 0, 0]), ContactType.PCWF, 0.2, 0.0)
    assert np.allclose(p, 0.0)


def test_region_off_surface_center_raises(wedge_surface):
    with pytest.raises(InputError) as e:
        wedge_surface.region([-24.0, 25.0, 15.0], 1.0, where="contacts[0]")
    assert e.value.field == "contacts[0].position"


# -- Problem 1 on the wedge mesh (Example 1) ------------------------------------

def test_wedge_mesh_problem1_matches_planes(wedge_on_mesh):
    r0 = solve_problem1(wedge_on_mesh, 1.0, 0.0)
    assert r0.force_closure is True and r0.zeta_star == pytest.approx(ZETA_WEDGE_0, abs=1e-5)
    r4 = solve_problem1(wedge_on_mesh, 1.0, 4.0)
    assert r4.force_closure is False and r4.certified
    assert r4.zeta_star == pytest.approx(ZETA_WEDGE_4, abs=1e-5)
    ver = r4.verify(wedge_on_mesh)
    assert ver["placements_in_regions"] and ver["certificate"].ok
    surf = wedge_on_mesh.surfaces[0]
    for r, c in zip(r4.placement, wedge_on_mesh.grasp.positions):
        assert np.linalg.norm(r - c) <= 4.0 + 1e-9
        assert surf.closest(r)[2] <= 1e-9


def test_nlp_runs_on_meshes(wedge_on_mesh):
    r = solve_problem1(wedge_on_mesh, 1.0, 4.0, method="nlp", n_starts=2, rng=1)
    assert r.force_closure is False and r.verify(wedge_on_mesh)["certificate"].ok
    assert r.zeta_star > 0


def test_rigid_motion_keeps_verdict_and_rotation_keeps_zeta(wedge):
    # ζ* depends on where the origin is (u = [ε; φ] is normalised as a whole),
    # so a rotation about the origin keeps it and a translation keeps the verdict.
    ref = wedge
    for angle, shift in ((0.7, (0.0, 0.0, 0.0)), (0.0, (10.0, -5.0, 3.0))):
        T = trimesh.transformations.rotation_matrix(angle, [1.0, 2.0, -0.5])
        T[:3, 3] = shift
        moved = wedge_mesh().apply_transform(T)
        specs = [{"type": c.type, "position": T[:3, :3] @ c.position + T[:3, 3], "mu": c.mu,
                  "mu_s": c.mu_s} for c in ref.grasp.contacts]
        r = solve_problem1(mesh_problem(moved, specs), 1.0, 4.0)
        assert r.force_closure is False
        if not any(shift):
            assert r.zeta_star == pytest.approx(ZETA_WEDGE_4, abs=1e-5)


@pytest.mark.slow
def test_pipe_mesh_rho_s_within_facet_envelope():
    """ρ^S of the faceted L-pipe approaches the smooth pipe's 1.8880 (paper, Table 2).

    Face normals are piecewise constant: at a facet edge a contact can take the
    neighbouring facet's normal, a normal the smooth tube only offers about
    π·a/n farther away (a = 10 mm, n facets around). So the error is bounded by
    that envelope, not monotone in n; the experiment script tabulates it.
    """
    from conegrasp.problem2 import solve_problem2
    for n in (32, 64):
        res = solve_problem2(pipe_mesh_problem(n), 1.0, rho_upper=3.0, eps_rho=1e-3,
                             method="sample", root="secant")
        assert abs(res.rho_s - 1.8880) <= math.pi * 10.0 / n
        assert res.witness is not None and res.witness.force_closure is False


# -- smooth (Phong) normals -----------------------------------------------------

@pytest.fixture(scope="module")
def smooth_pipe():
    return MeshSurface(pipe_mesh(16), normals="smooth")


def test_smooth_normals_continuous_across_smooth_edges(smooth_pipe):
    s = smooth_pipe
    V = s.mesh.vertices
    n_checked = 0
    for row in np.flatnonzero(~s.sharp)[:200]:
        f, g = s.adj[row]
        a, b = s.adj_edges[row]
        for t in (0.0, 0.3, 0.5, 1.0):
            x = (1 - t) * V[a] + t * V[b]
            assert s.normal_at(x, f) == pytest.approx(s.normal_at(x, g), abs=1e-12)
        n_checked += 1
    assert n_checked > 50
    # face normals jump there (16 facets around: 22.5 degrees between neighbours)
    f, g = s.adj[np.flatnonzero(~s.sharp)[0]]
    assert float(s.inward[f] @ s.inward[g]) < 1 - 1e-6


def test_smooth_normals_split_at_sharp_edges(smooth_pipe):
    s = smooth_pipe
    row = np.flatnonzero(s.sharp)[0]          # a cap rim edge: 90 degrees
    f, g = s.adj[row]
    x = s.mesh.vertices[s.adj_edges[row, 0]]
    nf, ng = s.normal_at(x, f), s.normal_at(x, g)
    assert float(nf @ ng) == pytest.approx(0.0, abs=0.2)   # still about 90 degrees apart
    cap = f if np.abs(s.inward[f] @ np.array([0.0, 1, 0])) > 0.99 else g
    assert s.normal_at(x, cap) == pytest.approx(s.inward[cap], abs=1e-12)


def test_smooth_normals_are_face_normals_on_flat_meshes():
    for mesh in (wedge_mesh(), box_mesh()):
        s = MeshSurface(mesh, normals="smooth")
        assert np.allclose(s.corner_normals, s.inward[:, None, :], atol=1e-12)


def test_smooth_normal_approximates_the_cylinder():
    s_f = MeshSurface(cylinder_mesh(sections=48), normals="faces")
    s_s = MeshSurface(cylinder_mesh(sections=48), normals="smooth")
    rng = np.random.default_rng(0)
    ang = rng.uniform(0, 2 * math.pi, 50)
    err_f, err_s = [], []
    for a in ang:
        q = np.array([15 * math.cos(a), 15 * math.sin(a), rng.uniform(-20, 20)])
        true = -np.array([math.cos(a), math.sin(a), 0.0])
        err_f.append(np.linalg.norm(s_f.closest(q)[1] - true))
        err_s.append(np.linalg.norm(s_s.closest(q)[1] - true))
    assert max(err_s) < 0.1 * max(err_f)


def test_smooth_chart_dn_matches_finite_differences(smooth_pipe):
    s = smooth_pipe
    pt, _ = s.snap(PIPE_CONTACTS[1])
    rg = s.region(pt, 3.0)
    assert isinstance(rg, MeshRegion) and rg.smooth
    h = 1e-6
    for p in rg.sample(20, 5):
        r, n, dr, dn = rg.evaluate(p)
        assert np.linalg.norm(n) == pytest.approx(1.0)
        nf = rg.normals[rg._closest(rg.center + p)[0]]
        if not np.allclose(dr, np.eye(3) - np.outer(nf, nf)):
            continue  # on an edge (rim samples may be): one-sided derivatives
        for j in range(3):
            e = np.zeros(3); e[j] = h
            fd = (rg.evaluate(p + e)[1] - rg.evaluate(p - e)[1]) / (2 * h)
            assert fd == pytest.approx(dn[:, j], abs=1e-5)
    assert np.any(np.abs(dn) > 1e-3)


@pytest.mark.parametrize("ctype", list(ContactType))
def test_smooth_zeta_face_float_kernel_matches_margin_grad(ctype, smooth_pipe):
    """The smooth polish's float kernel: the same ζ_i and in-face gradient as
    face_normal + margin_grad (the vectorised reference), at random twists and points,
    kinks of SFCl and d_t = 0 included; and its gradient matches finite differences."""
    from conegrasp.cones.margin import margin_grad
    pt, _ = smooth_pipe.snap(PIPE_CONTACTS[1])
    rg = smooth_pipe.region(pt, 3.0)
    rng = np.random.default_rng(11)
    for _ in range(200):
        j = int(rng.integers(len(rg.faces)))
        p2 = rg.tri2d[j].T @ rng.dirichlet(np.ones(3))
        u = rng.standard_normal(6)
        if rng.random() < 0.2:           # a pure normal push: d_t = 0 at the face normal
            u[:3] = rg.normals[j] * rng.standard_normal()
            u[3:] = 0.0
        z, g = rg._zeta_face(u, ctype, 0.4, 0.3, j, p2)
        r = rg.disc_center[j] + rg.frames[j] @ p2
        n, dn2 = rg.face_normal(j, p2)
        z_ref, _, g_r, g_n = margin_grad(ctype, 0.4, 0.3, u, r, n)
        assert z == pytest.approx(z_ref, abs=1e-12)
        assert g == pytest.approx(rg.frames[j].T @ g_r + dn2.T @ g_n, abs=1e-10)
        if ctype in (ContactType.FPC, ContactType.PCWF, ContactType.SFCE):
            h = 1e-6
            fd = [(rg._zeta_face(u, ctype, 0.4, 0.3, j, p2 + h * e)[0]
                   - rg._zeta_face(u, ctype, 0.4, 0.3, j, p2 - h * e)[0]) / (2 * h)
                  for e in np.eye(2)]
            if np.linalg.norm(u[:3]) > 1e-3 and u[3:].any():
                assert fd == pytest.approx(g, abs=1e-5 * (1 + np.linalg.norm(g)))


@pytest.mark.parametrize("ctype", list(ContactType))
def test_smooth_best_placement_beats_every_sample(ctype, smooth_pipe):
    pt, _ = smooth_pipe.snap(PIPE_CONTACTS[1])
    rg = smooth_pipe.region(pt, 3.0)
    rng = np.random.default_rng(4)
    for _ in range(6):
        u = rng.standard_normal(6); u /= np.linalg.norm(u)
        p, z = rg.best_placement(u, ctype, 0.4, 0.3)
        assert rg.ball_gap(p)[0] >= -1e-9
        assert rg.margin(u, ctype, 0.4, 0.3, p) == pytest.approx(z, abs=1e-12)
        pts, nrm = rg.sample_points(400, rng, return_normals=True)
        for q, nq in zip(pts[:5], nrm[:5]):
            assert rg.evaluate(q - rg.center)[1] == pytest.approx(nq, abs=1e-9)
        zs = [rg.margin(u, ctype, 0.4, 0.3, q - rg.center) for q in pts]
        assert z >= max(zs) - 1e-9


def test_smooth_wedge_mesh_unchanged(wedge_on_mesh):
    surf = MeshSurface(wedge_mesh(), normals="smooth")
    specs = [{"type": c.type, "position": c.position, "mu": c.mu, "mu_s": c.mu_s}
             for c in wedge_on_mesh.grasp.contacts]
    P = mesh_problem(surf, specs)
    r = solve_problem1(P, 1.0, 4.0, method="decoupled", rng=0)
    assert r.zeta_star == pytest.approx(ZETA_WEDGE_4, abs=1e-5)


def test_pipe_mesh_n_straight_validated():
    with pytest.raises(InputError) as e:
        pipe_mesh(16, n_straight=0)
    assert e.value.field == "n_straight"


@pytest.mark.parametrize("value", ["phong", 3, None])
def test_normals_key_bad_value(tmp_path, value):
    wedge_mesh().export(tmp_path / "w.stl")
    with pytest.raises(InputError) as e:
        load_mesh_object({"mesh": "w.stl", "normals": value}, tmp_path)
    assert e.value.field == "object.normals" and "\n" not in str(e.value)


def test_normals_key_smooth_loads(tmp_path):
    pipe_mesh(16).export(tmp_path / "p.stl")
    s = load_mesh_object({"mesh": "p.stl", "normals": "smooth"}, tmp_path)
    assert s.normal_mode == "smooth"
    assert load_mesh_object({"mesh": "p.stl"}, tmp_path).normal_mode == "faces"
    with pytest.raises(InputError) as e:
        MeshSurface(pipe_mesh(16), normals="vertex")
    assert e.value.field == "object.normals"


@pytest.mark.slow
def test_pipe_mesh_smooth_rho_s_converges():
    """With Phong normals ρ^S of the meshed L-pipe approaches 1.8880 (paper, Table 2).

    Measured (secant, ε_ρ = 1e-3): 16 facets 1.8602, 32 facets 1.8820. Stated
    bound: the error shrinks from 16 to 32 facets and is at most 0.015 at 32
    (half the 16-facet error, i.e. at least first-order convergence, with
    slack for ε_ρ).
    """
    from conegrasp.problem2 import solve_problem2
    err = {}
    for n in (16, 32):
        res = solve_problem2(pipe_mesh_problem(n, normals="smooth"), 1.0, rho_upper=3.0,
                             eps_rho=1e-3, method="decoupled", root="secant")
        err[n] = abs(res.rho_s - 1.8880)
    assert err[32] < err[16]
    assert err[32] <= 0.015


@pytest.mark.parametrize("ctype", list(ContactType))
def test_smooth_face_bounds_hold_on_every_face(ctype, smooth_pipe):
    # the pruning of best_placement is exact only if each face's bound (flat supergradient
    # bound + the Lipschitz term of the smooth normal) is above the smooth ζ_i everywhere
    # on the face's piece of the region: sampled densely, including corners and edges
    pt, _ = smooth_pipe.snap(PIPE_CONTACTS[1])
    rg = smooth_pipe.region(pt, 3.0)
    rng = np.random.default_rng(11)
    tight, above_flat = [], 0
    for _ in range(8):
        u = rng.standard_normal(6); u /= np.linalg.norm(u)
        bound = rg._face_bounds(u, ctype, 0.4, 0.3)
        flat = rg._face_bounds(u, ctype, 0.4, 0.3, smooth=False)
        assert np.all(bound >= flat)
        for j in range(len(rg.faces)):
            T = np.asarray(rg.tri2d[j])
            w = rng.dirichlet(np.ones(3), 60)
            w = np.vstack([w, np.eye(3), [[0.5, 0.5, 0], [0, 0.5, 0.5], [0.5, 0, 0.5]]])
            P = w @ T
            P = P[np.linalg.norm(P, axis=1) <= rg.disc_radius[j]]     # the face ∩ disc
            if not len(P):
                continue
            z = np.array([rg._zeta_face(u, ctype, 0.4, 0.3, j, p)[0] for p in P])
            assert np.all(z <= bound[j] + 1e-12), (ctype, j, float(z.max() - bound[j]))
            tight.append(float(bound[j] - z.max()))
            above_flat += int(np.any(z > flat[j] + 1e-9))
    assert len(tight) >= 40
    # the smooth normal's term is needed: without it the flat bound is beaten somewhere
    assert above_flat > 0


@pytest.mark.parametrize("ctype", list(ContactType))
def test_smooth_split_bounds_hold_on_every_face(ctype, smooth_pipe):
    # the finer bounds (sub-triangles, each with its own reference normal) prune polishes in
    # best_placement: they must stay above the smooth ζ_i on every face's piece of the region
    # (sampled densely, sub-triangle corners included), and be tighter than the face bounds
    from conegrasp.surfaces.mesh.bounds import SMOOTH_BOUND_SPLIT, SPLIT_WEIGHTS
    pt, _ = smooth_pipe.snap(PIPE_CONTACTS[1])
    rg = smooth_pipe.region(pt, 3.0)
    rng = np.random.default_rng(12)
    grid = SPLIT_WEIGHTS.reshape(-1, 3)
    tighter, total = 0, 0
    for _ in range(8):
        u = rng.standard_normal(6); u /= np.linalg.norm(u)
        split = rg._split_bounds(u, ctype, 0.4, 0.3)
        face = rg._face_bounds(u, ctype, 0.4, 0.3)
        for j in range(len(rg.faces)):
            T = np.asarray(rg.tri2d[j])
            P = np.vstack([rng.dirichlet(np.ones(3), 80), grid]) @ T
            P = P[np.linalg.norm(P, axis=1) <= rg.disc_radius[j]]     # the face ∩ disc
            if not len(P):
                continue
            z = np.array([rg._zeta_face(u, ctype, 0.4, 0.3, j, p)[0] for p in P])
            assert np.all(z <= split[j] + 1e-12), (ctype, j, float(z.max() - split[j]))
            total += 1
            tighter += int(split[j] < face[j])
    assert SMOOTH_BOUND_SPLIT >= 2 and total >= 40
    assert tighter >= 0.5 * total, (tighter, total)


@pytest.mark.parametrize("ctype", [ContactType.PCWF, ContactType.SFCE])
def test_smooth_split_bounds_exact_part_on_a_flat_face(ctype):
    # on a flat face the smooth normal is the face normal (e_S = 0): the split bound is the
    # supergradient part alone, which a wrong gradient would push below the sampled ζ_i
    box = trimesh.creation.box(extents=(40.0, 40.0, 40.0)).subdivide().subdivide()
    s = MeshSurface(box, normals="smooth")
    pt, _ = s.snap([20.0, 3.0, 2.0])
    rg = s.region(pt, 6.0)
    rng = np.random.default_rng(13)
    for _ in range(6):
        u = rng.standard_normal(6); u /= np.linalg.norm(u)
        split = rg._split_bounds(u, ctype, 0.4, 0.3)
        for j in range(len(rg.faces)):
            P = np.vstack([rng.dirichlet(np.ones(3), 60), np.eye(3)]) @ np.asarray(rg.tri2d[j])
            P = P[np.linalg.norm(P, axis=1) <= rg.disc_radius[j]]
            if len(P):
                z = np.array([rg._zeta_face(u, ctype, 0.4, 0.3, j, p)[0] for p in P])
                assert np.all(z <= split[j] + 1e-12), (j, float(z.max() - split[j]))


@pytest.mark.parametrize("ctype", [ContactType.PCWF, ContactType.SFCE])
def test_smooth_pruning_never_loses_a_face(ctype, monkeypatch):
    # the bounds only skip faces that cannot win: with every bound made useless (every face
    # solved and polished) best_placement finds nothing better than with the pruning. A
    # coarse ellipsoid, where the smooth normal turns far across a face (a pruning that
    # ignored the normal-change term loses faces here)
    m = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    m.apply_scale((40.0, 30.0, 20.0))
    s = MeshSurface(m, normals="smooth", sharp_angle=60.0)
    pt = s.closest_face(np.array([40.0, 4.0, 3.0]))[0]
    rg = s.region(pt, 12.0)
    rng = np.random.default_rng(14)
    us = [v / np.linalg.norm(v) for v in rng.standard_normal((30, 6))]
    pruned = [rg.best_placement(u, ctype, 0.4, 0.3)[1] for u in us]
    k = len(rg.faces)
    monkeypatch.setattr(MeshRegion, "_face_bound_parts",
                        lambda self, u, c, m, ms, smooth: (np.full(k, 1e9), np.full(k, 1e9)))
    monkeypatch.setattr(MeshRegion, "_split_bounds", lambda self, u, c, m, ms: np.full(k, np.inf))
    full = [rg.best_placement(u, ctype, 0.4, 0.3)[1] for u in us]
    assert np.all(np.array(pruned) >= np.array(full) - 1e-12), np.array(full) - np.array(pruned)


@pytest.mark.parametrize("ctype", list(ContactType))
def test_smooth_polish_fast_path_never_below_slsqp(ctype, monkeypatch):
    # the per-face polish follows the piece's boundary (and looks at its corners) instead of
    # SLSQP; on a coarse ellipsoid, where the smooth ζ_i is far from concave on a face, its
    # face maxima must be at least SLSQP's (to 1e-7) on every face
    import conegrasp.surfaces.mesh.placement as region_mod
    from conegrasp.surfaces.plane import max_margin_affine
    m = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    m.apply_scale((40.0, 30.0, 20.0))
    s = MeshSurface(m, normals="smooth", sharp_angle=60.0)
    rg = s.region(s.closest_face(np.array([40.0, 4.0, 3.0]))[0], 12.0)
    rng = np.random.default_rng(15)
    fast_path = region_mod.boundary_max
    gains = []
    for _ in range(5):
        u = rng.standard_normal(6); u /= np.linalg.norm(u)
        for j in np.flatnonzero(rg.disc_radius > 0):
            p2, _ = max_margin_affine(u, ctype, 0.4, 0.3, rg.face_piece(j))
            monkeypatch.setattr(region_mod, "boundary_max", fast_path)
            z_fast = rg._zeta_face(u, ctype, 0.4, 0.3, j, rg._polish_smooth(u, ctype, 0.4, 0.3, j, p2))[0]
            monkeypatch.setattr(region_mod, "boundary_max", lambda *a, **k: None)
            z_slsqp = rg._zeta_face(u, ctype, 0.4, 0.3, j, rg._polish_smooth(u, ctype, 0.4, 0.3, j, p2))[0]
            gains.append(z_fast - z_slsqp)
    gains = np.array(gains)
    assert len(gains) >= 100 and gains.min() >= -1e-7, gains.min()


@pytest.mark.parametrize("ctype", list(ContactType))
@pytest.mark.parametrize("normals", ["faces", "smooth"])
def test_best_placement_invariant_under_similarity(ctype, normals):
    # the exact inner maximisation (face bounds, split bounds, boundary polish) works in each
    # face's own frame: a rotated, translated and scaled copy of the mesh, with the twist and
    # μ_s carried along, gives the same maximum times the scale
    m = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    m.apply_scale((40.0, 30.0, 20.0))
    rng = np.random.default_rng(16)
    R = trimesh.transformations.random_rotation_matrix(rng.random(3))[:3, :3]
    t, s = np.array([12.0, -7.0, 3.0]), 2.5
    T = np.eye(4); T[:3, :3] = s * R; T[:3, 3] = t
    moved = m.copy(); moved.apply_transform(T)
    a = MeshSurface(m, normals=normals, sharp_angle=60.0)
    b = MeshSurface(moved, normals=normals, sharp_angle=60.0)
    c0 = a.closest_face(np.array([40.0, 4.0, 3.0]))[0]
    ra, rb = a.region(c0, 9.0), b.region(s * R @ c0 + t, s * 9.0)
    for _ in range(4):
        u = rng.standard_normal(6); u /= np.linalg.norm(u)
        eps, phi = u[:3], u[3:]
        # δ'(s R r + t) = s R δ(r) for ε' = s R ε − R φ × t, φ' = R φ
        u2 = np.concatenate([s * R @ eps - np.cross(R @ phi, t), R @ phi])
        za = ra.best_placement(u, ctype, 0.4, 0.3)[1]
        zb = rb.best_placement(u2, ctype, 0.4, 0.3 * s)[1]
        assert zb == pytest.approx(s * za, rel=1e-7, abs=1e-9), (za, zb / s)


def _jittered_fine_sphere():
    # 81,920 faces, above the size at which closest-point queries use the centroid tree
    fine = trimesh.creation.icosphere(subdivisions=6, radius=30.0)
    rng = np.random.default_rng(5)
    fine.vertices += rng.normal(scale=0.01, size=fine.vertices.shape)
    return fine


def test_closest_by_tree_equals_full_scan():
    # the centroid-tree path must return what the full scan returns (face, point, distance,
    # ties to the lowest face) on points near, on and far from a large mesh, and on a mesh
    # whose faces have very different sizes
    from conegrasp.surfaces.mesh.surface import CENTROID_TREE_MIN_FACES
    from conegrasp.surfaces.mesh.triangles import closest_on_triangles
    big = _jittered_fine_sphere()
    # a box split unevenly: faces of very different radii in one tree
    box = trimesh.creation.box(extents=(80.0, 60.0, 40.0)).subdivide_to_size(4.0)
    assert len(big.faces) >= CENTROID_TREE_MIN_FACES
    rng = np.random.default_rng(9)
    for m in (big, box):
        s = MeshSurface(m)
        s_full_faces = len(s.triangles)
        qs = [s.face_centroids[i] for i in rng.integers(0, s_full_faces, 40)]       # on faces
        qs += [np.asarray(m.vertices[i], float) for i in rng.integers(0, len(m.vertices), 20)]
        qs += list(rng.normal(scale=50.0, size=(40, 3)))                             # off it
        qs += [np.zeros(3), np.array([1e4, 0.0, 0.0])]
        for q in qs:
            f1, p1, d1 = s._closest_by_tree(q)
            f0, p0, d0 = closest_on_triangles(q, s.triangles, s.face_centroids, s.face_radii)
            assert f1 == f0 and d1 == d0 and np.array_equal(p1, p0), (q, f0, f1, d0, d1)


def test_read_mesh_stl_same_as_trimesh(tmp_path):
    # the STL fast path must give trimesh's processed mesh vertex for vertex: binary and ASCII
    # STL, vertices that differ below trimesh's merge precision; a face with a NaN vertex is refused
    from conegrasp.surfaces.mesh.load import read_mesh, unique_rows_first
    rng = np.random.default_rng(3)
    ico = trimesh.creation.icosphere(subdivisions=3, radius=20.0)
    soup = ico.triangles.copy()
    soup[::7, 0] += 1e-10                    # merged by trimesh (8 digits)
    soup[::11, 1] += 1e-6                    # kept apart
    meshes = {"ico": ico, "box": trimesh.creation.box(),
              "soup": trimesh.Trimesh(soup.reshape(-1, 3), np.arange(soup.size // 3).reshape(-1, 3),
                                      process=False)}
    nan = ico.triangles.copy()
    nan[5, 2] = np.nan
    meshes["nan"] = trimesh.Trimesh(nan.reshape(-1, 3), np.arange(nan.size // 3).reshape(-1, 3),
                                    process=False)
    for name, m in meshes.items():
        for ascii_ in (False, True):
            path = tmp_path / f"{name}{int(ascii_)}.stl"
            path.write_bytes(trimesh.exchange.stl.export_stl_ascii(m).encode() if ascii_
                             else trimesh.exchange.stl.export_stl(m))
            if name == "nan":
                # trimesh drops the faces of a NaN vertex (holes that then read as an open
                # surface); the package refuses the file and says why
                from conegrasp.surfaces.mesh.load import NonFiniteMesh
                with pytest.raises(NonFiniteMesh, match="non-finite"):
                    read_mesh(path)
                continue
            ref = trimesh.load(str(path), force="mesh", process=True)
            got = read_mesh(path)
            assert np.array_equal(got.vertices, ref.vertices), name
            assert np.array_equal(got.faces, ref.faces), name
            assert np.array_equal(got.face_normals, ref.face_normals), name
    # an ASCII STL of two solids sharing a face: trimesh merges each solid on its own
    a, b = trimesh.creation.box(), trimesh.creation.box()
    b.apply_translation([1.0, 0.0, 0.0])
    path = tmp_path / "two_solids.stl"
    path.write_text(trimesh.exchange.stl.export_stl_ascii(a).replace("solid", "solid A", 1)
                    + trimesh.exchange.stl.export_stl_ascii(b).replace("solid", "solid B", 1))
    ref, got = trimesh.load(str(path), force="mesh", process=True), read_mesh(path)
    assert len(ref.vertices) == 16
    assert np.array_equal(got.vertices, ref.vertices) and np.array_equal(got.faces, ref.faces)
    # the grouping itself, against trimesh's on integer rows with many repeats
    rows = rng.integers(-3, 3, size=(5000, 3)) * (10 ** 9)
    first, inv = unique_rows_first(rows)
    ref_first, ref_inv = trimesh.grouping.unique_rows(rows, keep_order=True)
    assert np.array_equal(first, ref_first) and np.array_equal(inv, ref_inv)


def test_corner_angles_match_trimesh():
    from conegrasp.surfaces.mesh.surface import corner_angles
    for m in (trimesh.creation.icosphere(3), trimesh.creation.capsule(), wedge_mesh(),
              trimesh.creation.cylinder(1.0, 3.0, sections=64)):
        T = m.triangles
        a = corner_angles(T[:, 0], T[:, 1], T[:, 2])
        assert np.allclose(a, m.face_angles, atol=1e-12, rtol=0)
        assert np.allclose(a.sum(axis=1), np.pi, atol=1e-12)


@pytest.mark.parametrize("ctype", [ContactType.FPC, ContactType.PCWF, ContactType.SFCE])
@pytest.mark.parametrize("radius", [0.6, 3.0])
def test_flat_fast_path_matches_numpy_path_and_every_face(ctype, radius):
    # the Python-float placement (face normals) against the numpy path with the SOCP on every
    # face and against the exhaustive maximum (every face solved, no pruning): the same
    # maximum, on a curved mesh with regions of a few and of many faces
    from conegrasp.surfaces.plane import max_margin_affine
    m = trimesh.creation.icosphere(subdivisions=3, radius=10.0)
    m.apply_scale((1.0, 0.8, 0.6))
    s = MeshSurface(m)
    rng = np.random.default_rng(21)
    checked = 0
    for q in rng.standard_normal((4, 3)):
        pt = s.closest_face(10.0 * q / np.linalg.norm(q))[0]
        rg = s.region(pt, radius)
        for _ in range(10):
            u = rng.standard_normal(6); u /= np.linalg.norm(u)
            p, z = rg.best_placement(u, ctype, 0.4, 0.3)
            best0 = (np.zeros(3), rg.margin(u, ctype, 0.4, 0.3, np.zeros(3)))
            _, z_np = rg._best_by_bounds(u, ctype, 0.4, 0.3, best0, 1e-9 * rg.rho)
            every = max(max_margin_affine(u, ctype, 0.4, 0.3, rg.face_piece(j), exact=False)[1]
                        for j in np.flatnonzero(rg.disc_radius > 0))
            # the value is ζ at the placement it returns, on the region
            r, n, _, _ = rg.evaluate(p)
            assert np.linalg.norm(r - rg.center) <= rg.rho * (1 + 1e-9)
            assert z == pytest.approx(float(contact_margins(u, r[None], n[None],
                                                            np.array([TYPE_CODES[ctype]]),
                                                            np.array([0.4]), np.array([0.3]))[0]),
                                      abs=1e-13)
            scale = 10.0
            assert z >= z_np - 1e-10 * scale
            assert z >= every - 1e-8 * scale         # the SOCP's answers may sit a hair outside
            assert z <= every + 1e-8 * scale
            checked += 1
    assert checked == 40


def test_rho_upper_of_a_mesh_without_singular_points_is_inf_without_a_search():
    # an icosphere has no sharp edge and no singular vertex: rho^U is inf at once, as the
    # whole-surface search finds; a box's corner region still gets the search's answer
    s = MeshSurface(trimesh.creation.icosphere(subdivisions=3, radius=5.0))
    pt, _, _, f = s.closest_face(np.array([5.0, 1.0, 0.5]))
    assert s._no_singular
    assert s.rho_upper(pt) == math.inf
    assert s._reach(pt, f, math.inf, cross_sharp=False)[1][0] == math.inf
    b = MeshSurface(box_mesh((2.0, 2.0, 2.0)))
    assert not b._no_singular
    pt, _, _, _ = b.closest_face(np.array([0.5, 0.3, 1.0]))      # on the top face z = 1
    assert b.rho_upper(pt) == pytest.approx(0.5, rel=1e-9)        # the edge x = 1


def _faceted_regions():
    """Regions whose faces meet at an angle, so that a face's disc centre (the region centre
    projected on the face's plane) often lies outside the face: the side of a coarse
    cylinder, a coarse icosphere, and a box's face near an edge (allow_singular)."""
    out = []
    cyl = MeshSurface(trimesh.creation.cylinder(radius=0.03, height=0.08, sections=40))
    for q in ([-0.0278, -0.0109, -0.0218], [0.0288, -0.0081, -0.0164], [0.03, 0.0, 0.01]):
        pt = cyl.closest_face(np.array(q))[0]
        for rho in (0.6e-3, 1.4e-3, 3e-3):
            out.append(cyl.region(pt, rho))
    ico = MeshSurface(trimesh.creation.icosphere(subdivisions=1, radius=10.0))
    for q in ([10.0, 1.0, 0.5], [3.0, -9.0, 2.0]):
        pt = ico.closest_face(np.array(q))[0]
        out.append(ico.region(pt, 2.5))
    return out


def test_into_face_lands_in_the_triangle_and_the_disc():
    # the nudge after each face maximum must end inside triangle ∩ disc, from points on and
    # a hair outside the piece's boundary (it used to scale towards the disc centre, which
    # can lie outside the triangle, and leave points off the mesh)
    rng = np.random.default_rng(31)
    for rg in _faceted_regions():
        slack = 1e-9 * rg.rho
        for j in np.flatnonzero(rg.disc_radius > 0):
            a = float(rg.disc_radius[j])
            T = np.asarray(rg.tri2d[j])
            for _ in range(30):
                w = rng.dirichlet(np.ones(3))
                p = w @ T
                if rng.random() < 0.5:          # onto the rim, or a hair past an edge
                    p = p * (a / np.linalg.norm(p)) * (1 + 1e-9)
                else:
                    k = rng.integers(3)
                    p = T[k] + (T[(k + 1) % 3] - T[k]) * rng.random()
                    p = p + 1e-10 * rg.rho * rng.standard_normal(2)
                q = rg._into_face(j, p, slack)
                assert np.linalg.norm(q) <= a * (1 + 1e-12)
                assert np.all(rg.lin_A[j] @ q - rg.lin_b[j] <= 1e-12 * rg.rho)


@pytest.mark.parametrize("ctype", [ContactType.PCWF, ContactType.SFCE, ContactType.SFCL])
def test_best_placement_lies_on_the_mesh_and_in_the_ball(ctype):
    # every placement the exact inner maximisation returns is a point of the region: on a
    # triangle of the mesh (not on a face's plane beside it) and within rho of the centre
    rng = np.random.default_rng(32)
    for rg in _faceted_regions():
        for _ in range(25):
            u = rng.standard_normal(6); u /= np.linalg.norm(u)
            p, z = rg.best_placement(u, ctype, 0.5, 0.01)
            r, n, _, _ = rg.evaluate(p)
            assert np.linalg.norm(r - rg.center) <= rg.rho * (1 + 1e-9)
            _, _, dist = rg.surface.closest(r)
            assert dist <= 1e-12 * (1 + np.linalg.norm(r)), dist
