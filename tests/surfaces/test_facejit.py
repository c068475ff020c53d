"""The flat-face placement kernels (surfaces.facemax.piece_max, surfaces.facejit): one source
run compiled and on the interpreter gives the same answers, to round-off, face by face and
region by region; and the face loop agrees with the region's numpy/SOCP reference
(MeshRegion._best_by_bounds)."""

import math

import numpy as np
import pytest
import trimesh

from conegrasp.cones import kernels
from conegrasp.cones.models import ContactType, TYPE_CODES
from conegrasp.surfaces import facejit, facemax
from conegrasp.surfaces.mesh import MeshSurface

# the compiled form: absent without the [jit] extra (numba) or with CONEGRASP_JIT=0
needs_compiled = pytest.mark.skipif(not kernels.available(),
                                    reason="the compiled kernels are off or numba is missing")


def _random_piece(rng):
    """A random piece problem: coefficients of f, a disc radius and 0–3 half-planes."""
    rho = float(10 ** rng.uniform(-4, 1))
    a = float(rng.standard_normal())
    g0, g1 = rng.standard_normal(2) * rng.choice([0.0, 1.0, 10.0])
    lam = float(rng.standard_normal()) * rng.choice([0.0, 0.1, 1.0])
    c0, c1 = rng.standard_normal(2) * rho * rng.choice([0.0, 1.0])
    sig = float(abs(rng.standard_normal()) * rho * rng.choice([0.0, 1.0]))
    L = int(rng.integers(0, 4))
    lin = []
    for _ in range(L):
        th = rng.uniform(0, 2 * math.pi)
        lin.append((math.cos(th), math.sin(th), float(rng.uniform(-0.8, 1.2)) * rho))
    return a, float(g0), float(g1), lam, float(c0), float(c1), sig, rho, lin


@needs_compiled
@pytest.mark.parametrize("code", [0, 1, 2, 3])
def test_face_max_compiled_equals_python(code):
    rng = np.random.default_rng(100 + code)
    agree = answered = 0
    for _ in range(600):
        a, g0, g1, lam, c0, c1, sig, rho, lin = _random_piece(rng)
        W = (0.0, -lam, lam, 0.0)
        ok0, *ref = kernels.pure(facemax.piece_max)(code, (a, g0, g1, *W, c0, c1, sig), rho, lin)
        arr = np.array(lin, float).reshape(-1, 3)
        ok, x, y, v = facemax.piece_max(code, (a, g0, g1, *W, c0, c1, sig), rho, arr)
        if not ok0:
            assert not ok
            continue
        answered += 1
        assert ok
        tol = 1e-12 * (abs(ref[2]) + rho * (abs(g0) + abs(g1) + abs(lam)) + 1e-300)
        assert math.hypot(x - ref[0], y - ref[1]) <= 1e-9 * rho
        assert abs(v - ref[2]) <= tol
        agree += 1
    if code == 2:
        assert answered == 0           # SFCl always goes to the SOCP
    else:
        assert answered > 300          # the test exercises the closed form's branches


def _regions():
    rng = np.random.default_rng(3)
    out = []
    for m, radii in ((trimesh.creation.capsule(height=0.1, radius=0.03, count=[24, 24]),
                      (0.002, 0.01, 0.03)),
                     (trimesh.creation.cylinder(radius=0.03, height=0.08, sections=40),
                      (0.0014, 0.01)),
                     (trimesh.creation.box((0.1, 0.06, 0.04)), (0.004,))):
        s = MeshSurface(m)
        for q in rng.standard_normal((4, 3)):
            pt = s.closest_face(0.05 * q / np.linalg.norm(q))[0]
            for rho in radii:
                try:
                    out.append(s.region(pt, rho))
                except Exception:       # a radius past an edge of the box: not this test's
                    continue
    return out


def _region_cases(regions, ctype, seed, per_region):
    """(region, unit twist, the centre's (p, ζ), nudge) cases: random twists, some with a
    large rotation part."""
    rng = np.random.default_rng(seed)
    for rg in regions:
        for _ in range(per_region):
            u = rng.standard_normal(6)
            u[3:] *= rng.choice([1.0, 30.0])
            u /= np.linalg.norm(u)
            yield rg, u, (np.zeros(3), rg.margin(u, ctype, 0.5, 0.004, np.zeros(3))), 1e-9 * rg.rho


@needs_compiled
@pytest.mark.parametrize("ctype", [ContactType.FPC, ContactType.PCWF, ContactType.SFCE])
def test_best_flat_compiled_equals_python(ctype, monkeypatch):
    # the same region, twist and contact through both paths: the same face, point and value
    regions = _regions()
    assert len(regions) >= 20
    n = 0
    for rg, u, best0, nudge in _region_cases(regions, ctype, 7, 6):
        monkeypatch.setenv("CONEGRASP_JIT", "1")
        p1, z1 = rg._best_flat(u, ctype, 0.5, 0.004, best0, nudge)
        monkeypatch.setenv("CONEGRASP_JIT", "0")
        p0, z0 = rg._best_flat(u, ctype, 0.5, 0.004, best0, nudge)
        scale = 0.1
        assert abs(z1 - z0) <= 1e-13 * scale
        assert np.linalg.norm(p1 - p0) <= 1e-10 * rg.rho
        # the point the compiled path returns is pinned to its face, on the mesh
        r, nrm, _, _ = rg.evaluate(p1)
        assert np.linalg.norm(r - rg.center) <= rg.rho * (1 + 1e-9)
        n += 1
    assert n == 6 * len(regions)


@pytest.mark.parametrize("ctype", [ContactType.FPC, ContactType.PCWF, ContactType.SFCE])
def test_best_flat_equals_the_numpy_reference(ctype):
    # the face loop (in the form that runs) against MeshRegion._best_by_bounds (numpy bounds,
    # the per-face maximum by max_margin_affine): the same value, to the SOCP's accuracy
    n = 0
    for rg, u, best0, nudge in _region_cases(_regions(), ctype, 8, 4):
        _, z1 = rg._best_flat(u, ctype, 0.5, 0.004, best0, nudge)
        _, z0 = rg._best_by_bounds(u, ctype, 0.5, 0.004, best0, nudge)
        assert abs(z1 - z0) <= 1e-9 * 0.1
        n += 1
    assert n >= 80


def test_compiled_path_can_be_switched_off(monkeypatch):
    monkeypatch.setenv("CONEGRASP_JIT", "0")
    assert not kernels.compiled()
    assert kernels.pick(facemax.piece_max) is kernels.pure(facemax.piece_max)
    monkeypatch.delenv("CONEGRASP_JIT")
    assert kernels.compiled() == kernels.available()
    assert TYPE_CODES[ContactType.SFCE] == 3


def test_closest_point_compiled_equals_python():
    # the region's closest point (its fast path and its in-plane path) and the barycentric
    # coordinates there, against MeshRegion._closest and trimesh
    rng = np.random.default_rng(12)
    n = inside = 0
    for rg in _regions():
        arrays = rg._closest_arrays()
        for _ in range(25):
            q = rg.center + rng.standard_normal(3) * rg.rho * rng.choice([0.3, 1.0, 3.0])
            j0, r0 = rg._closest(q)
            j1, r1 = facejit.closest(q, *arrays)
            assert j1 == j0
            assert np.linalg.norm(r1 - r0) <= 1e-14 * (1.0 + np.linalg.norm(q))
            b0 = trimesh.triangles.points_to_barycentric(rg.tris[j0][None], r0[None])[0]
            assert np.allclose(facejit.barycentric(rg.tris[j1], r1), b0, rtol=0, atol=1e-12)
            inside += bool(np.all(b0 > 1e-12))
            n += 1
    assert n >= 500 and 0 < inside < n    # points inside a face and on its edges
