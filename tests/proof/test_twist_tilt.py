"""The twist certificate's leaning supports (twist_model.support_bound): a valid bound for any
tilt, tighter than the untilted one to first order, and checked when a proof is re-verified."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import trimesh

import conegrasp as cg
from conegrasp.proof import certify_regions
from conegrasp.proof.pieces import region_pieces, split
from conegrasp.proof.twist_model import ContactTilt, round_parts, support_bound, twist_contacts
from conegrasp.surfaces import MeshSurface

from _randgrasps import refuted_by_sampling


def _contacts():
    """Twist contacts of every kind: discs (the wedge's planes), a face group's hull, flat
    polygons (single mesh faces after splitting), and cylinder patch cells (the pipe)."""
    out = []
    w = cg.example("wedge")
    out += twist_contacts(w, [region_pieces(i, r)[0] for i, r in enumerate(w.regions(2.0))],
                          1.0, np.zeros(3), 10.0)
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=30.0)
    S = MeshSurface(sphere)
    pt, n, _ = S.closest(np.array([30.0, 0, 0]))
    g = cg.UncertainGrasp(cg.Grasp((cg.Contact("SFCe", pt, n, mu=0.5, mu_s=2.0),
                                     cg.Contact("SFCe", -pt, -n, mu=0.5, mu_s=2.0))), (S, S))
    group = region_pieces(0, g.regions(4.0)[0])[0]
    pieces = [group]
    while len(pieces) < 200 and any(hasattr(p, "faces") for p in pieces):
        pieces = [c for p in pieces for c in split(p)]
    for p in [group] + pieces[:6]:
        out += twist_contacts(g, [p, p], 1.0, np.zeros(3), 30.0)[:1]
    pipe = cg.example("pipe")
    for i, r in enumerate(pipe.regions(1.0)):
        try:
            out += twist_contacts(pipe, [region_pieces(i, r)[0]], 1.0, np.zeros(3), 10.0)
        except Exception:          # a frictionless contact on a turning patch: not applicable
            pass
    kinds = {tc.kind for tc in out}
    assert {"disc", "poly", "patch"} <= kinds, kinds
    assert any(tc.kind == "poly" and tc.verts.shape[1] == 3 for tc in out)   # a face group
    return out


def _sample(tc, rng, m):
    """m displacements of the contact's displacement set (half of them on its boundary)."""
    def ball(k, dim):
        v = rng.normal(size=(k, dim))
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        r = np.where(np.arange(k) % 2 == 0, 1.0, rng.uniform(size=k) ** (1 / dim))
        return v * r[:, None]

    if tc.kind == "poly":
        lam = rng.dirichlet(np.ones(len(tc.verts)) * 0.3, size=m)
        return (lam @ tc.verts) @ tc.E.T
    d = np.zeros((m, 3))
    for slot, M, w in round_parts(tc):
        d += w * ball(m, M.shape[0]) @ M
    return d


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_leaning_support_bounds_every_displacement_and_rotation(seed):
    rng = np.random.default_rng(seed)
    for tc in _contacts():
        for _ in range(4):
            g0, g1, g2 = rng.normal(size=(3, 3))
            t = float(rng.choice([1e-3, 0.05, 0.5]))
            tilt = ContactTilt(y=rng.normal(size=2),
                               ells=tuple(None if rng.uniform() < 0.2 else
                                          (lambda v: v / np.linalg.norm(v) * rng.uniform(0.5, 1))(
                                              rng.normal(size=M.shape[0]))
                                          for M in (tc.E.T, np.eye(3))),
                               lams=tuple(rng.uniform(0.01, 20, size=2)))
            U, y = support_bound(tc, g0, g1, g2, t, tilt)
            d = _sample(tc, rng, 400)
            ang = rng.uniform(0, 2 * np.pi, size=400)
            dl = t * np.sqrt(rng.uniform(size=400))[:, None] * np.c_[np.cos(ang), np.sin(ang)]
            dl[::2] *= t / np.linalg.norm(dl[::2], axis=1, keepdims=True)
            vals = d @ g0 + dl[:, 0] * (d @ g1) + dl[:, 1] * (d @ g2) - dl @ y
            assert vals.max() <= U + 1e-12 * (1 + abs(U)), (tc.kind, vals.max(), U)


def test_leaning_support_is_second_order_with_the_right_direction():
    # with l = a / |a| and lambda = |a| / t the round part's bound exceeds w|a| by O(t^2),
    # while the untilted bound exceeds it by t w |B|_F
    rng = np.random.default_rng(3)
    for tc in _contacts():
        parts = round_parts(tc)
        if len(parts) != 1:
            continue
        slot, M, w = parts[0]
        g0, g1, g2 = rng.normal(size=(3, 3))
        a = M @ g0
        for t in (1e-2, 1e-3):
            ells, lams = [None, None], [0.0, 0.0]
            ells[slot], lams[slot] = a / np.linalg.norm(a) * (1 - 1e-12), np.linalg.norm(a) / t
            U1, _ = support_bound(tc, g0, g1, g2, t, ContactTilt(ells=tuple(ells), lams=tuple(lams)))
            U0, _ = support_bound(tc, g0, g1, g2, t)
            beta = np.linalg.norm(np.c_[M @ g1, M @ g2])
            assert U0 - w * np.linalg.norm(a) == pytest.approx(t * w * beta, rel=1e-9)
            assert U1 - w * np.linalg.norm(a) <= t * t * w * beta ** 2 / (2 * np.linalg.norm(a)) \
                * (1 + 1e-9) + 1e-11 * w * np.linalg.norm(a)


def test_tampered_tilt_fails_the_numpy_check():
    w = cg.example("wedge")
    pr = certify_regions(w, 2.45, time_limit=60)
    assert pr.proven and pr.verify()
    cells = pr.leaves[0][2][0].cells
    tilted = [k for k, cp in enumerate(cells) if cp.tilt and
              any(e is not None for tl in cp.tilt for e in tl.ells)]
    assert tilted                       # the wedge's discs lean in most cells
    bad = copy.deepcopy(pr)
    cp = bad.leaves[0][2][0].cells[tilted[0]]
    tl = next(tl for tl in cp.tilt if any(e is not None for e in tl.ells))
    tl.ells = tuple(None if e is None else 2.0 * e for e in tl.ells)   # |l| > 1: no bound
    assert not bad.verify()


def _three_fingers(mesh, pts, mu=0.5):
    S = MeshSurface(mesh)
    cs = []
    for i, p in enumerate(pts):
        pt, n, _ = S.closest(np.asarray(p, float))
        cs.append(cg.Contact("PCwF", pt, n, mu=mu, name=f"C{i + 1}"))
    return cg.UncertainGrasp(cg.Grasp(tuple(cs)), (S, S, S))


@pytest.mark.parametrize("seed", [0, 1])
def test_three_finger_mesh_proof_never_above_a_witness(seed):
    # three fingers on a faceted cylinder's side (face groups, 3-D polygons in the twist
    # branching): at the proven radius a dense sampler finds no verified not-force-closure
    # placement, and the proven radius is below every witness the search verified
    from conegrasp.oracle import Oracle
    from conegrasp.proof import prove_radius

    rng = np.random.default_rng(seed)
    cyl = trimesh.creation.cylinder(radius=20, height=60, sections=16)
    ang = np.deg2rad([0, 120, 240]) + rng.uniform(-0.2, 0.2, size=3)
    z = rng.uniform(-8, 8, size=3)
    p = _three_fingers(cyl, [[20 * np.cos(a), 20 * np.sin(a), zz] for a, zz in zip(ang, z)])
    assert Oracle(value=False).test(p.grasp).force_closure is True
    tol = cg.solve_problem2(p, rho_upper=min(8.0, p.rho_upper_regular()), eps_rho=0.05,
                            root="secant")
    rp = prove_radius(p, 1.0, tol.rho_s_upper_certified, time_limit=10)
    assert rp.verify()
    lo = rp.rho_proven
    assert lo is not None and 0 < lo <= tol.rho_s_upper_certified
    assert not refuted_by_sampling(p, lo, 300, seed + 10)


def test_face_group_corners_hold_every_point_of_the_group():
    # a group of many corners enters the programs as an oriented box: in every direction its
    # support is at least that of the group's points (the box holds them)
    from conegrasp.proof.twist_model import MAX_CORNERS, _few_corners

    rng = np.random.default_rng(5)
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=30.0)
    S = MeshSurface(sphere)
    pt, n, _ = S.closest(np.array([30.0, 0, 0]))
    g = cg.UncertainGrasp(cg.Grasp((cg.Contact("PCwF", pt, n, mu=0.5),
                                     cg.Contact("PCwF", -pt, -n, mu=0.5))), (S, S))
    group = region_pieces(0, g.regions(6.0)[0], group_faces=1)[0]
    V = np.unique(group.hull, axis=0) - group.center
    assert len(V) > MAX_CORNERS
    C = _few_corners(V)
    assert len(C) == 8
    D = rng.normal(size=(500, 3))
    assert np.all((C @ D.T).max(axis=0) >= (V @ D.T).max(axis=0) - 1e-12)
