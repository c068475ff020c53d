"""Proofs over whole regions (conegrasp.proof): proven radii, witnesses, evidence, laws."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import trimesh

import conegrasp as cg
from conegrasp.oracle import Oracle
from conegrasp.proof import certify_regions, prove_radius
from conegrasp.proof import nguyen
from conegrasp.problem2 import certify_result

from _randgrasps import mesh_pinch as pinch, refuted_by_sampling




def box_pinch(offset=5.0):
    return pinch(trimesh.creation.box(extents=(40, 60, 100)), [-20, 0, 0], [20, offset, 0])


def no_witness_by_sampling(problem, rho, n=400, seed=0):
    """A dense sampler of placement pairs finds no verified not-force-closure placement."""
    return not refuted_by_sampling(problem, rho, n, seed)


def test_box_pinch_proven_close_to_closed_form():
    # two soft pads 40 mm apart offset by 5 mm: the segment leaves the cones (μ = 0.5) at
    # 2ρ = 0.5·40 − 5, so Nguyen's condition holds up to ρ = 7.5 exactly
    pb = box_pinch()
    rp = prove_radius(pb, 1.0, 7.6, time_limit=20)
    assert rp.rho_proven is not None and 7.5 * 0.99 <= rp.rho_proven <= 7.5 + 1e-9
    assert rp.verify()
    assert rp.proof.proven and rp.proof.leaves[0][0] == "nguyen"


def test_witness_above_rho_s_is_verified_and_inside():
    pb = box_pinch()
    pr = certify_regions(pb, 9.5, time_limit=20)
    assert pr.status == "not force-closure"
    assert pr.witness.displacement <= 9.5 + 1e-9
    assert pr.verify()
    for reg, p in zip(pb.regions(9.5), pr.witness.placement):
        assert np.linalg.norm(p - reg.center) <= 9.5 + 1e-9


def test_wedge_region_proof_and_tampered_evidence():
    p = cg.example("wedge")
    pr = certify_regions(p, 1.0, time_limit=30, method="affine")
    assert pr.proven and pr.verify()
    bad = copy.deepcopy(pr)
    leaf = next(l for l in bad.leaves if l[0] == "affine")
    sol = leaf[1].solutions[0]
    sol.x0[0] = sol.x0[0] * 0.5            # forces that no longer realise their target
    assert not bad.verify()
    bad2 = copy.deepcopy(pr)
    leaf = next(l for l in bad2.leaves if l[0] == "affine")
    pc = leaf[2][0]                        # a piece larger than the proof covered: its polygon
    pc.poly = pc.poly * 50.0               # grown (the radius is recomputed from it)
    assert not bad2.verify()
    bad3 = copy.deepcopy(pr)
    leaf = next(l for l in bad3.leaves if l[0] == "affine")
    leaf[1].contacts[0].radius *= 1e-3     # the certificate's own data is not trusted:
    assert bad3.verify()                   # verify() re-derives it from the pieces


def test_twist_leaf_evidence_and_tampering():
    # the wedge (seven contacts of three models) at a radius near its rho^S = 2.5: one twist
    # leaf whose cells tile the sphere of rotation axes, re-checked in numpy
    from conegrasp.proof import twist

    p = cg.example("wedge")
    pr = certify_regions(p, 2.3, time_limit=60)
    assert pr.proven and pr.verify()
    kind, prod, parts = pr.leaves[0]
    assert kind == "twist" and twist.covers_sphere([c.cell for part in parts for c in part.cells])
    bad = copy.deepcopy(pr)
    cp = bad.leaves[0][2][0].cells[0]
    cp.xs[0][0] = cp.xs[0][0] * 0.5            # forces that no longer balance
    assert not bad.verify()
    bad2 = copy.deepcopy(pr)
    del bad2.leaves[0][2][0].cells[3]          # a cell of rotation axes left uncovered
    assert not bad2.verify()
    bad3 = copy.deepcopy(pr)
    pc = bad3.leaves[0][2][0].pieces[1]        # a larger disc than the proof covered
    pc.disc_radius *= 1.5
    assert not bad3.verify()
    bad4 = copy.deepcopy(pr)
    bad4.leaves[0][2][0].translation.xs[0][0][0] *= 3.0   # a translation target not realised
    assert not bad4.verify()


def test_twist_cells_tile_the_sphere():
    from conegrasp.proof import twist

    cells = twist.start_cells(1)
    assert twist.covers_sphere(cells)
    more = cells[1:] + cells[0].children()
    assert twist.covers_sphere(more)
    assert not twist.covers_sphere(cells[1:])                 # a gap
    assert not twist.covers_sphere(cells + cells[0].children())  # an overlap
    for c in more:
        wc, t = c.geometry()
        (a0, a1), (b0, b1) = c.bounds()
        rng = np.random.default_rng(c.face)
        for a, b in rng.uniform((a0, b0), (a1, b1), size=(20, 2)):
            d = c._dir(a, b)
            assert d @ wc > 0 and np.linalg.norm(d / (d @ wc) - wc) <= t


def test_tampered_nguyen_leaf_fails():
    pb = box_pinch()
    pr = certify_regions(pb, 7.0, time_limit=20)
    assert pr.proven
    bad = copy.deepcopy(pr)
    kind, pcs, mus = bad.leaves[0]
    bad.leaves[0] = (kind, pcs, (0.01, 0.01))   # claims the pinch holds with far less friction
    assert not bad.verify()


def test_nguyen_applicability():
    from conegrasp.cones.models import ContactType as T
    assert nguyen.applicable((T.SFCE, T.SFCE), (0.5, 0.5), (1.0, 1.0))
    assert nguyen.applicable((T.SFCE, T.PCWF), (0.5, 0.5), (1.0, 0.0))
    assert not nguyen.applicable((T.PCWF, T.PCWF), (0.5, 0.5), (0.0, 0.0))
    assert not nguyen.applicable((T.SFCE, T.SFCE), (0.5, 0.0), (1.0, 1.0))
    assert not nguyen.applicable((T.SFCE,) * 3, (0.5,) * 3, (1.0,) * 3)


def test_pipe_patches_proven_below_the_witness():
    # cylinders and a torus: cells of the parameters with rigorous chord and normal bounds
    p = cg.example("pipe")
    rp = prove_radius(p, 1.0, 1.88796, time_limit=10)
    assert rp.verify()
    assert 0.5 <= rp.rho_proven <= 1.888        # (about 1.5 on a quiet machine)
    assert no_witness_by_sampling(p, rp.rho_proven, n=200)


@pytest.mark.slow
def test_pipe_proven_within_one_percent():
    # the L-pipe's three PCwF contacts on cylinder and torus patches: 99 % of its rho^S
    # (1.888) proven over the whole regions, a witness at 1.9 above it. This is the slowest
    # test: 58,546 products examined, 1.1 million cell programs, 27 min on the 2-core machine
    # with the numpy re-check
    # (each patch cell's cone shrunk by its normal's spread is what the branching pays for)
    p = cg.example("pipe")
    pr = certify_regions(p, 0.99 * 1.888, time_limit=3600, max_products=10 ** 6)
    assert pr.proven and pr.verify()
    w = cg.solve_problem1(p, 1.0, 1.9)
    assert w.force_closure is False and w.verify().ok


def test_general_parametric_patch_unsupported_with_reason():
    from conegrasp.surfaces.parametric.surface import ParametricSurface

    def r(u, v):
        return np.array([u, v, 0.01 * (u * u + v * v)])

    S = ParametricSurface(r, lambda u, v: np.array([1.0, 0.0, 0.02 * u]),
                          lambda u, v: np.array([0.0, 1.0, 0.02 * v]), ((-20, 20), (-20, 20)))
    p0 = r(1.0, 2.0)
    g = cg.Grasp((cg.Contact("SFCe", p0, S.closest(p0)[1], mu=0.5, mu_s=1.0),
                  cg.Contact("SFCe", [0, 0, 40], [0, 0, -1], mu=0.5, mu_s=1.0)))
    prob = cg.UncertainGrasp(g, (S, None))
    rp = prove_radius(prob, 1.0, 1.5, time_limit=30)     # (the nominal attempt gets 5 s)
    assert rp.rho_proven == 0.0
    assert rp.status.startswith("unsupported") and "curvature bound" in rp.status


def test_rigid_motion_and_scale_keep_the_proven_radius():
    pb = box_pinch(offset=3.0)
    base = prove_radius(pb, 1.0, 8.6, time_limit=20).rho_proven
    R = trimesh.transformations.rotation_matrix(0.7, [1, 2, 3])[:3, :3]
    t = np.array([100.0, -50.0, 30.0])
    mesh = trimesh.creation.box(extents=(40, 60, 100))
    T = np.eye(4); T[:3, :3] = R; T[:3, 3] = t
    mesh.apply_transform(T)
    moved = pinch(mesh, R @ [-20, 0, 0] + t, R @ [20, 3.0, 0] + t)
    assert prove_radius(moved, 1.0, 8.6, time_limit=20).rho_proven == pytest.approx(base, rel=3e-3)
    small = trimesh.creation.box(extents=(0.04, 0.06, 0.1))
    metres = pinch(small, [-0.02, 0, 0], [0.02, 0.003, 0], pad=0.008)
    assert prove_radius(metres, 1.0, 8.6e-3, time_limit=20).rho_proven == \
        pytest.approx(base * 1e-3, rel=3e-3)


def test_nested_radii_monotone():
    pb = box_pinch()
    statuses = [certify_regions(pb, r, time_limit=10).status for r in (2.0, 5.0, 7.0, 7.4)]
    assert statuses == ["proven"] * 4
    assert certify_regions(pb, 8.5, time_limit=10).status != "proven"


@pytest.mark.parametrize("sections,offset", [(16, 2.0), (24, 0.0), (40, 4.0)])
def test_proven_radius_never_above_a_witness_on_faceted_cylinders(sections, offset):
    cyl = trimesh.creation.cylinder(radius=20, height=80, sections=sections)
    p = pinch(cyl, [-20, 0, offset], [20, 0, 0])
    tol = cg.solve_problem2(p, rho_upper=12.0, eps_rho=0.05, root="secant")
    certify_result(tol, p, time_limit=10)
    lo, up = tol.rho_s_lower_certified, tol.rho_s_upper_certified
    assert lo is not None and lo > 0
    assert lo <= up and tol.rho_s <= up
    assert no_witness_by_sampling(p, lo, n=300)
    # the local search at the proven radius finds nothing either
    res = cg.solve_problem1(p, 1.0, lo)
    assert res.force_closure is not False


def test_faceted_cone_rho_s_not_above_branching_witness():
    cone = trimesh.creation.cone(radius=30, height=60, sections=24)
    # two pads on opposite facets of the cone's side, a third of the way up
    p = pinch(cone, [-20.0, 0.5, 20.0], [20.0, -0.5, 20.0], mu=0.7)
    tol = cg.solve_problem2(p, rho_upper=min(8.0, p.rho_upper_regular()), eps_rho=0.02,
                            root="secant")
    certify_result(tol, p, time_limit=15)
    assert tol.rho_s <= tol.rho_s_upper_certified
    if tol.certificate.witness is not None:
        assert tol.rho_s <= tol.certificate.witness.displacement
    lo = tol.rho_s_lower_certified
    assert lo is not None and lo <= tol.rho_s_upper_certified
    if lo > 0:
        assert no_witness_by_sampling(p, lo, n=300, seed=3)


def four_finger():
    pts = [(-30, 10, 0), (-30, -10, 0), (30, 10, 5), (30, -10, -5)]
    nrm = [(1, 0, 0), (1, 0, 0), (-1, 0, 0), (-1, 0, 0)]
    from conegrasp.surfaces import Plane
    cs = tuple(cg.Contact("PCwF", p, n, mu=0.5, name=f"C{i + 1}")
               for i, (p, n) in enumerate(zip(pts, nrm)))
    return cg.UncertainGrasp(cg.Grasp(cs), tuple(Plane(c.position, c.normal) for c in cs))


def test_merging_pairs_never_proven_past_the_plateau():
    # the pairs can merge into two antipodal points at rho = sqrt(125): no proof there
    p = four_finger()
    assert certify_regions(p, math.sqrt(125) * 1.01, time_limit=8).status != "proven"
    pr = certify_regions(p, 4.0, time_limit=20)
    assert pr.proven and pr.verify()


def test_check_certify_cli_json():
    import json
    import subprocess
    import sys
    out = subprocess.run([sys.executable, "-m", "conegrasp", "check", "wedge", "--rho", "1",
                          "--certify", "--json"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["certificate"]["status"] == "proven" and d["certificate"]["verified"]
    assert d["force_closure"] is True and d["certified"] is True


def test_check_certify_finds_the_witness_a_short_search_misses(tmp_path):
    # a 1-start check at a radius just above rho^S may miss the failing placement; the
    # proof's branching then answers not force-closure with its own verified witness
    import json
    import subprocess
    import sys
    trimesh.creation.box(extents=(40, 60, 100)).export(tmp_path / "box.stl")
    (tmp_path / "g.yaml").write_text(
        "object: {mesh: box.stl}\ncontacts:\n"
        "  - {type: SFCe, position: [-20, 0, 0], mu: 0.5, mu_s: 2.667}\n"
        "  - {type: SFCe, position: [20, 5, 0], mu: 0.5, mu_s: 2.667}\n")
    out = subprocess.run([sys.executable, "-m", "conegrasp", "check", str(tmp_path / "g.yaml"),
                          "--rho", "7.6", "--certify", "--json"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["force_closure"] is False and d["verdict"] == "not force-closure"
    assert d["certificate"]["status"] == "not force-closure"
    assert d["certificate"]["witness"]["verified"]
    assert all(c["displacement"] <= 7.6 + 1e-9 for c in d["per_contact"])


from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402


@settings(max_examples=6, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(shape=st.sampled_from(["cylinder", "cone", "capsule"]),
       sections=st.integers(12, 40), mu=st.floats(0.3, 0.8), seed=st.integers(0, 10 ** 6))
def test_law_proven_radius_below_every_witness_on_random_faceted_grasps(shape, sections, mu,
                                                                       seed):
    from _randgrasps import antipodal_pads, faceted_mesh
    mesh = faceted_mesh(shape, sections)
    pads = antipodal_pads(mesh, seed, mu)
    if pads is None:
        return
    try:
        p = pinch(mesh, pads[0], pads[1], mu=mu)
        ru = min(p.rho_upper_regular(), 12.0)
        tol = cg.solve_problem2(p, rho_upper=ru, eps_rho=0.02 * ru, root="secant")
    except cg.InputError:                       # a pad on a sharp edge: no region to prove
        return
    if tol.rho_s <= 0:
        return
    certify_result(tol, p, time_limit=5)
    lo, up = tol.rho_s_lower_certified, tol.rho_s_upper_certified
    assert lo is not None and 0 <= lo <= up and lo <= tol.rho_s <= up
    assert tol.certificate.verify()
    if lo > 0:
        assert no_witness_by_sampling(p, lo, n=150, seed=seed)
        assert cg.solve_problem1(p, 1.0, lo).force_closure is not False


@settings(max_examples=5, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10 ** 6))
def test_law_random_plane_grasps_proven_below_their_witness(seed):
    from _randgrasps import random_plane_problem
    p = random_plane_problem(seed)
    if Oracle().test(p.grasp).force_closure is not True:
        return
    L = p.grasp.scale()
    tol = cg.solve_problem2(p, rho_upper=0.5 * L, eps_rho=0.01 * L, root="secant")
    if tol.rho_s <= 0:
        return
    certify_result(tol, p, time_limit=4)
    lo, up = tol.rho_s_lower_certified, tol.rho_s_upper_certified
    assert lo is not None and lo <= up and tol.rho_s <= up
    assert tol.certificate.verify()
    if lo > 0:
        assert no_witness_by_sampling(p, lo, n=150, seed=seed)


def test_regression_faceted_cone_local_rho_s_above_a_branching_witness():
    # a 24-section cone where the local search's rho^S (0.5156) lies above a placement the
    # branching certifies as not force-closure (0.5017): after the proof rho_s is below it
    cone = trimesh.creation.cone(radius=20, height=80, sections=24)
    p = pinch(cone, [-4.153071125472643, -5.844152392224819, 51.093874752722925],
              [2.429020355738311, 7.146133132554249, 49.613188677583885])
    ru = min(p.rho_upper_regular(), 0.15 * float(np.linalg.norm(cone.extents)))
    tol = cg.solve_problem2(p, rho_upper=ru, eps_rho=0.01 * ru, root="secant")
    local = tol.rho_s
    certify_result(tol, p, time_limit=10)
    w = tol.certificate.witness
    assert w is not None and w.verify()
    assert w.displacement < local                       # the local search was above it
    assert tol.rho_s <= tol.rho_s_upper_certified <= w.displacement + 1e-12
    assert tol.rho_s_lower_certified <= tol.rho_s_upper_certified
    assert tol.rho_s_upper_certified / tol.rho_s_lower_certified < 1.01


def test_fine_mesh_regions_start_as_face_groups():
    # a region of hundreds of faces is one piece at first (a product of single faces would be
    # 10^5 products); the proof still closes near the local radius
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=30.0)
    p = pinch(sphere, [-30, 0, 0], [30, 0, 0])
    regs = p.regions(4.0)
    assert len(regs[0].faces) > 100
    from conegrasp.proof.pieces import FaceGroup, region_pieces
    assert isinstance(region_pieces(0, regs[0])[0], FaceGroup)
    rp = prove_radius(p, 1.0, 4.0, time_limit=20)
    assert rp.rho_proven >= 0.99 * 4.0 * (1 - 2e-3) and rp.verify()
    assert rp.time < 20


def _four_finger(pts, mu):
    from conegrasp.data.examples import four_finger_problem

    return four_finger_problem(pts, mu)


def test_many_contact_plane_grasps_proven_within_one_percent():
    # the wedge (7 contacts, rho^S = 2.5) and the README's four-finger box grasp (rho^S =
    # sqrt(125)): the twist branching proves 99 % of rho^S, and finds a witness above it
    w = cg.example("wedge")
    pr = certify_regions(w, 0.99 * 2.5, time_limit=120)
    assert pr.proven and pr.verify() and pr.leaves[0][0] == "twist"
    above = certify_regions(w, 2.55, time_limit=60)
    assert above.status == "not force-closure" and above.verify()
    assert above.witness.displacement <= 2.55 + 1e-9
    ff = _four_finger([(-30, 10, 0), (-30, -10, 0), (30, 10, 5), (30, -10, -5)], 0.5)
    pr = certify_regions(ff, 0.99 * 125 ** 0.5, time_limit=120)
    assert pr.proven and pr.verify()


def test_plateau_where_pairs_merge_caps_the_proven_radius():
    # pairs 19.86 apart merge at rho = 9.93 into two antipodal points (zeta* = 0 from there
    # on): the proof must not go past it, and the plateau it meets above bounds rho^S
    ff = _four_finger([(-30, 9.93, 0), (-30, -9.93, 0), (30, 9.93, 0), (30, -9.93, 0)], 0.4)
    rp = prove_radius(ff, 1.0, 12.0, time_limit=8)
    assert rp.rho_proven is not None and 0 < rp.rho_proven <= 9.93 + 1e-9
    assert rp.plateau <= 12.0 and rp.verify()
    pr = certify_regions(ff, 10.5, time_limit=8)
    assert not pr.proven and (pr.plateau or pr.status == "not force-closure")


@pytest.mark.parametrize("seed,scale", [(1, 10.0), (2, 0.01)])
def test_law_twist_proof_invariant_under_rigid_motion_and_scaling(seed, scale):
    # rho^S = sqrt(125) of the four-finger grasp becomes scale * sqrt(125) after a rigid motion
    # and a scaling: proven just below it, not force-closure just above (the proof works in
    # the grasp's normalised frame; the cells are fixed in space, so the rotation changes them)
    from _randgrasps import random_rotation

    pts = np.array([(-30, 10, 0), (-30, -10, 0), (30, 10, 5), (30, -10, -5)], float) * scale
    ff = _four_finger(pts, 0.5)
    R = random_rotation(seed)
    moved = ff.transformed(R, np.array([3.0, -7.0, 11.0]) * scale)
    r = 125 ** 0.5 * scale
    pr = certify_regions(moved, 0.97 * r, time_limit=60)
    assert pr.proven and pr.verify()
    above = certify_regions(moved, 1.03 * r, time_limit=60)
    assert not above.proven
    if above.witness is not None:
        assert above.verify() and above.witness.displacement <= 1.03 * r * (1 + 1e-9)


def test_twist_cells_proven_at_a_larger_radius_seed_a_smaller_one():
    # nested regions: cells proven at rho = 2.49999 (stopped by its time limit: it needs over
    # 10^4 SOCPs) stay proven at 2.45; the seeded proof re-checks them against their own
    # (larger) pieces and needs no more SOCPs than a fresh one
    w = cg.example("wedge")
    part = certify_regions(w, 2.49999, time_limit=1.0)
    assert not part.proven and part.twist_parts
    fresh = certify_regions(w, 2.45, time_limit=60)
    seeded = certify_regions(w, 2.45, time_limit=60, seed=part.twist_parts)
    assert fresh.proven and seeded.proven and seeded.verify()
    assert seeded.solves <= fresh.solves
    bad = copy.deepcopy(seeded)
    bad.leaves[0][2][0].pieces[0].disc_radius *= 1.2   # a seed claimed for larger pieces
    assert not bad.verify()


def test_twist_leaf_rejects_cells_proven_on_smaller_pieces():
    # a certificate proven at a smaller radius does not cover the larger regions: verify()
    # checks that every part's pieces hold the leaf's pieces
    w = cg.example("wedge")
    small = certify_regions(w, 1.0, time_limit=60)
    big = certify_regions(w, 2.0, time_limit=60)
    assert small.proven and big.proven and big.verify()
    forged = copy.deepcopy(big)
    forged.leaves[0] = (big.leaves[0][0], big.leaves[0][1], small.leaves[0][2])
    assert not forged.verify()


def test_proof_options_one_value_checked_once():
    from conegrasp.proof import ProofOptions
    p = cg.example("wedge")
    opts = ProofOptions(time_limit=20, method="twist")
    a = certify_regions(p, 1.0, options=opts)
    b = certify_regions(p, 1.0, time_limit=20, method="twist")
    assert a.status == b.status == "proven" and a.products == b.products
    for bad, field in ((dict(time_limit=-1), "time_limit"), (dict(method="best"), "method"),
                       (dict(max_products=0), "max_products"), (dict(rel_tol=1.5), "rel_tol")):
        with pytest.raises(cg.InputError, match=field):
            ProofOptions(**bad)
    with pytest.raises(TypeError, match="time_limt"):
        prove_radius(p, 1.0, 2.5, time_limt=5)
