"""Meshes as simulators and scanners ship them: repaired on load (and said so), or refused.

Every mesh here is built with trimesh in the test: seam-split, duplicated and
zero-area faces, inverted winding, several bodies (overlapping, nested,
disjoint), a self-intersecting surface, a coarse sphere.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
import yaml

from conegrasp.errors import InputError, RegionError
from conegrasp.io import load_spec
from conegrasp.surfaces.mesh import one_body, repair_mesh, self_intersections


def seam_split(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The mesh with every face's vertices duplicated on one side of x = 0 (a 'UV seam')."""
    V, F = np.asarray(mesh.vertices), np.asarray(mesh.faces).copy()
    left = V[F].mean(axis=1)[:, 0] < 0
    extra = V.copy()
    F[left] += len(V)
    return trimesh.Trimesh(np.vstack([V, extra]), F, process=False)


def write_case(tmp_path, mesh, contacts, obj=None, top=None, name="g.yaml"):
    mesh.export(tmp_path / "m.ply")
    d = {"object": {"mesh": "m.ply", **(obj or {})}, "contacts": contacts, **(top or {})}
    path = tmp_path / name
    path.write_text(yaml.safe_dump(d))
    return str(path)


BOX_CONTACTS = [{"type": "PCwF", "position": p, "mu": 0.5}
                for p in ([0.5, 0.1, 0.0], [-0.5, -0.1, 0.1], [0.0, 0.5, -0.1], [0.1, -0.5, 0.0])]


def test_seam_split_sphere_is_merged_and_reported():
    m = seam_split(trimesh.creation.icosphere(subdivisions=2))
    assert not m.is_watertight
    fixed, notes = repair_mesh(m)
    assert fixed.is_watertight and fixed.volume > 0
    assert any("seams" in n for n in notes)


def test_duplicate_and_zero_area_faces_removed_surface_stays_closed():
    box = trimesh.creation.box()
    V, F = np.asarray(box.vertices), np.asarray(box.faces).tolist()
    a, b, c = F[0]
    nb = next(i for i, f in enumerate(F) if i and {a, b} <= set(f))
    d = next(x for x in F[nb] if x not in (a, b))             # F[nb] runs b -> a
    m = len(V)
    V2 = np.vstack([V, 0.5 * (V[a] + V[b])])
    # split the neighbour at the midpoint m of edge ab, keep face 0 and close the gap with
    # the zero-area cap (a, m, b): closed, consistently wound, one degenerate face
    F2 = [f for i, f in enumerate(F) if i != nb] + [[b, m, d], [m, a, d], [a, m, b]]
    F2.append(F2[1])                                          # and one exact duplicate face
    bad = trimesh.Trimesh(V2, np.array(F2), process=False)
    fixed, notes = repair_mesh(bad)
    assert fixed.is_watertight and fixed.is_winding_consistent
    assert fixed.volume == pytest.approx(1.0)
    assert np.min(fixed.area_faces) > 1e-6
    assert any("duplicate" in n for n in notes)
    assert any("flipped" in n for n in notes)


def test_needle_sliver_collapsed():
    s = trimesh.creation.icosphere(subdivisions=2)
    V, F = np.asarray(s.vertices).copy(), np.asarray(s.faces)
    e = s.edges_unique[0]
    V[e[1]] = V[e[0]] + 1e-14 * (V[e[1]] - V[e[0]])         # a near-zero edge: two needles
    m = trimesh.Trimesh(V, F, process=False)
    fixed, notes = repair_mesh(m)
    assert fixed.is_watertight and fixed.volume > 0
    assert any("zero-area" in n for n in notes)
    assert len(fixed.faces) == len(F) - 2


def test_inverted_winding_is_flipped_and_reported(tmp_path):
    box = trimesh.creation.box()
    box.invert()
    assert box.volume < 0
    path = write_case(tmp_path, box, BOX_CONTACTS)
    P = load_spec(path)
    assert any("inverted" in n for n in P.mesh_repairs)
    # contacts snapped onto the outside, inward normals point in
    for c in P.grasp.contacts:
        assert c.normal @ c.position < 0


def test_repair_false_refuses_with_what_would_be_done(tmp_path):
    box = trimesh.creation.box()
    box.invert()
    path = write_case(tmp_path, box, BOX_CONTACTS, obj={"repair": False})
    with pytest.raises(InputError) as exc:
        load_spec(path)
    assert exc.value.field == "object.mesh" and "inverted" in str(exc.value)
    assert "\n" not in str(exc.value)


def test_repairs_reach_the_json(tmp_path, capsys):
    from conegrasp.cli import main

    box = trimesh.creation.box()
    box.invert()
    path = write_case(tmp_path, box, BOX_CONTACTS)
    assert main(["check", path, "--json"]) == 0
    out, err = capsys.readouterr()
    import json
    d = json.loads(out)
    assert d["mesh_repairs"] and "inverted" in d["mesh_repairs"][0]
    assert "conegrasp: note: object.mesh: inverted" in err


def test_overlapping_bodies_are_united_nothing_buried():
    a = trimesh.creation.box(extents=(2, 1, 1))
    b = trimesh.creation.box(extents=(1, 1, 2))
    both = trimesh.util.concatenate([a, b])
    union, notes = one_body(both)
    assert any("united 2 overlapping bodies" in n for n in notes)
    assert union.is_watertight
    assert union.volume == pytest.approx(2 + 2 - 1, rel=1e-9)
    # no face of the union lies inside the object: every face centre is on the hull of a box
    # and not strictly inside the other
    for c in union.triangles_center:
        inside_a = np.all(np.abs(c) < np.array([1, 0.5, 0.5]) - 1e-9)
        inside_b = np.all(np.abs(c) < np.array([0.5, 0.5, 1]) - 1e-9)
        assert not (inside_a or inside_b)


def test_contact_never_snaps_onto_buried_surface(tmp_path):
    a = trimesh.creation.box(extents=(2, 1, 1))
    b = trimesh.creation.box(extents=(1, 1, 2))
    both = trimesh.util.concatenate([a, b])
    # (0, 0, 0.45) is next to box a's top face, which lies inside box b
    path = write_case(tmp_path, both, [{"type": "PCwF", "position": [0.2, 0.0, 0.45], "mu": 0.5}]
                      + BOX_CONTACTS[1:], obj={"snap_tolerance": 1.0})
    P = load_spec(path)
    p = P.grasp.contacts[0].position
    assert not (np.all(np.abs(p) < [1, 0.5, 0.5 + 1e-9]) and np.all(np.abs(p) < [0.5, 0.5, 1 - 1e-6]))


def test_disjoint_bodies_refused_unless_one_is_named(tmp_path):
    a = trimesh.creation.box(extents=(1, 1, 1))
    b = trimesh.creation.box(extents=(0.5, 0.5, 0.5))
    b.apply_translation([5, 0, 0])
    two = trimesh.util.concatenate([a, b])
    path = write_case(tmp_path, two, BOX_CONTACTS)
    with pytest.raises(InputError) as exc:
        load_spec(path)
    assert exc.value.field == "object.body" and "2 disjoint bodies" in str(exc.value)
    P = load_spec(write_case(tmp_path, two, BOX_CONTACTS, obj={"body": 0}, name="h.yaml"))
    assert P.surfaces[0].mesh.volume == pytest.approx(1.0)
    assert any("kept body 0 of 2" in n for n in P.mesh_repairs)
    with pytest.raises(InputError, match="object.body"):
        load_spec(write_case(tmp_path, two, BOX_CONTACTS, obj={"body": 7}, name="i.yaml"))


def test_self_intersecting_surface_refused():
    s = trimesh.creation.icosphere(subdivisions=2)
    V = np.asarray(s.vertices).copy()
    V[np.argmax(V[:, 0])] = [-1.5, 0.01, 0.02]               # a spike through the far side
    bad = trimesh.Trimesh(V, s.faces, process=False)
    assert len(self_intersections(bad)) > 0
    assert len(self_intersections(s)) == 0
    with pytest.raises(InputError, match="crosses itself"):
        one_body(bad)


def test_coarse_mesh_error_names_the_ways_out(tmp_path):
    coarse = trimesh.creation.icosphere(subdivisions=0, radius=20.0)   # 20 faces, 41.8 deg
    path = write_case(tmp_path, coarse, [{"type": "PCwF", "position": p, "mu": 0.5} for p in
                                         ([20, 1, 0], [-20, -1, 1], [0, 20, -1], [1, -20, 0])],
                      obj={"snap_tolerance": 5.0})
    P = load_spec(path)
    with pytest.raises(RegionError) as exc:
        P.regions(5.0)
    msg = str(exc.value)
    for way in ("sharp_angle", "allow_singular", "normals: smooth", " mm"):
        assert way in msg
    P2 = load_spec(write_case(tmp_path, coarse, yaml.safe_load(open(path))["contacts"],
                              obj={"sharp_angle": 45, "normals": "smooth", "snap_tolerance": 5.0},
                              name="s.yaml"))
    assert len(P2.regions(5.0)) == 4


def _star_corpus(seed=0):
    """Closed meshes, star-shaped or not, crossing themselves or not: random radial
    bumps and vertex jitter on icospheres, a torus, two crossing shells."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(40):
        s = trimesh.creation.icosphere(subdivisions=int(rng.integers(1, 4)))
        V = np.asarray(s.vertices).copy()
        V *= np.exp(rng.normal(0, [0.05, 0.3, 0.8][k % 3], (len(V), 1)))    # radial bumps
        if k % 4 == 3:
            V += rng.normal(0, 0.15, V.shape)                                # jitter: folds
        V = V * rng.uniform(0.2, 3, 3) + rng.normal(0, 5, 3)
        out.append(trimesh.Trimesh(V, s.faces, process=False))
    out.append(trimesh.creation.torus(2.0, 0.5))
    inner = trimesh.creation.icosphere(subdivisions=2)
    outer = trimesh.creation.icosphere(subdivisions=3)
    outer.apply_scale([1.2, 1.2, 0.8])
    out.append(trimesh.util.concatenate([inner, outer]))
    return out


def test_star_certificate_never_hides_a_crossing():
    """The shortcut is a proof: wherever it holds, the pair search finds nothing; it
    holds on convex meshes either way round and fails on meshes that cross."""
    from conegrasp.surfaces.mesh import star_certificate
    held = crossed = 0
    for m in _star_corpus():
        cert = star_certificate(m.triangles)
        found = len(self_intersections(m, star=False))
        assert not (cert and found)
        held += cert
        crossed += found > 0
        assert len(self_intersections(m)) == (0 if cert else found if found < 10 else 10)
    assert held >= 10 and crossed >= 5          # the corpus has both kinds
    for convex in (trimesh.creation.box(), trimesh.creation.cylinder(1, 3, sections=64),
                   trimesh.creation.capsule()):
        assert star_certificate(convex.triangles)
        convex.invert()
        assert star_certificate(convex.triangles)


def test_star_certificate_needs_the_degree_check():
    """Two concentric shells that cross: every face faces the centre the right way, so
    only the solid-angle sum (8π, winding number 2) refuses the certificate."""
    from conegrasp.surfaces.mesh import star_certificate
    inner = trimesh.creation.icosphere(subdivisions=2)
    outer = trimesh.creation.icosphere(subdivisions=3)
    outer.apply_scale([1.2, 1.2, 0.8])
    two = trimesh.util.concatenate([inner, outer])
    T = np.asarray(two.triangles)
    n = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    assert np.all(np.einsum("ij,ij->i", n, T[:, 0]) > 0)       # all faces outward from 0
    assert not star_certificate(T)
    assert len(self_intersections(two)) > 0


def test_winding_check_is_trimeshs_on_closed_meshes():
    """The one-sort winding check answers as trimesh's is_winding_consistent on closed
    meshes with some faces flipped (and on the flipped-back ones)."""
    from conegrasp.surfaces.mesh.repair import mesh_topology
    rng = np.random.default_rng(8)
    meshes = [trimesh.creation.icosphere(subdivisions=2), trimesh.creation.box(),
              trimesh.creation.torus(2.0, 0.5), trimesh.creation.capsule()]
    seen = set()
    for m in meshes:
        for k in range(6):
            F = np.asarray(m.faces).copy()
            flip = rng.random(len(F)) < [0.0, 0.01, 0.5, 1.0, 0.0, 0.1][k]
            F[flip] = F[flip][:, ::-1]
            t = trimesh.Trimesh(m.vertices, F, process=False)
            ours = mesh_topology(t.faces).winding_consistent
            assert ours == t.is_winding_consistent
            seen.add(ours)
    assert seen == {True, False}


def test_mesh_topology_is_trimeshs():
    """One sort gives trimesh's edge counts, winding answer and face adjacency (the same
    rows with the same edges) on closed meshes with faces shuffled and flipped, and on
    an open and a non-manifold mesh (counts; the winding is then not asked)."""
    from conegrasp.surfaces.mesh.repair import mesh_topology

    def counts(m):   # face sides per distinct edge, edges in lexicographic order (numpy's)
        return np.unique(np.sort(np.asarray(m.edges), axis=1), axis=0, return_counts=True)[1]
    rng = np.random.default_rng(12)
    meshes = [trimesh.creation.icosphere(subdivisions=3), trimesh.creation.box(),
              trimesh.creation.torus(2.0, 0.5), trimesh.creation.capsule(),
              trimesh.creation.cylinder(1.0, 3.0, sections=40)]
    seen = set()
    for m in meshes:
        for flip_rate in (0.0, 0.05, 1.0):
            F = np.asarray(m.faces)[rng.permutation(len(m.faces))].copy()
            flip = rng.random(len(F)) < flip_rate
            F[flip] = F[flip][:, ::-1]
            t = trimesh.Trimesh(m.vertices, F, process=False)
            topo = mesh_topology(t.faces)
            assert np.array_equal(topo.counts, counts(t))
            assert topo.winding_consistent == t.is_winding_consistent
            seen.add(topo.winding_consistent)
            rows = {tuple(r) + tuple(e) for r, e in zip(topo.adjacency, topo.adjacency_edges)}
            ref = {tuple(r) + tuple(e) for r, e in zip(t.face_adjacency, t.face_adjacency_edges)}
            assert len(rows) == len(topo.adjacency) and rows == ref
    assert seen == {True, False}
    ico = trimesh.creation.icosphere(subdivisions=1)
    open_ = trimesh.Trimesh(ico.vertices, ico.faces[3:], process=False)
    topo = mesh_topology(open_.faces)
    assert topo.winding_consistent is None and np.sum(topo.counts == 1) > 0
    assert {tuple(r) for r in topo.adjacency} == {tuple(r) for r in open_.face_adjacency}
    fan = trimesh.Trimesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1.0]]),
                          np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]]), process=False)
    topo = mesh_topology(fan.faces)
    assert np.array_equal(topo.counts, counts(fan)) and topo.counts.max() == 3
    assert len(topo.adjacency) == 0 and topo.winding_consistent is None
