"""The surfaces layer: Region's shared methods (surfaces/base.py), the disc's exact best
placement (surfaces/plane.py), and the layer's rules (no solver imported, ζ_i from cones.margin)."""

import ast
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from conegrasp.cones.margin import contact_margins, margin_from_movement
from conegrasp.cones.models import TYPE_CODES, ContactType, tangent_frame
from conegrasp.data.examples import pipe_surfaces
from conegrasp.numerics import DEFAULT
from conegrasp.surfaces import FixedRegion, Plane
from conegrasp.surfaces.parametric import Cylinder, Sphere
from conegrasp.surfaces.plane import AffinePiece, max_margin_affine

SURFACES = Path(__file__).resolve().parents[2] / "conegrasp" / "surfaces"
TYPES = list(ContactType)


def _movement(u, r, n):
    """[d_n, d_o, d_t, d_s] of a contact at r with normal n under twist u (eq. (12)-(13))."""
    delta = u[:3] + np.cross(u[3:], r)
    o, t = tangent_frame(n)
    return np.array([n @ delta, o @ delta, t @ delta, n @ u[3:]])


def _regions():
    s1, s2, _ = pipe_surfaces()
    out = {"disc": Plane((1.0, 2.0, 3.0), (0.0, 0.6, 0.8)).region((1.0, 2.0, 3.0), 2.5),
           "cylinder": s1.region(s1.points(np.array([[1.3, 12.0]]))[0], 3.0),
           "torus": s2.region(s2.points(np.array([[2.5, 2.0]]))[0], 3.0),
           "sphere": Sphere((0, 0, 0), 20.0).region((20.0, 0, 0), 5.0)}
    return out


REGIONS = _regions()


# ---------------------------------------------------------------- layer rules

def _imports(path: Path) -> set:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def test_no_surfaces_module_imports_a_solver():
    files = sorted(SURFACES.rglob("*.py"))
    assert len(files) >= 12        # base, plane, the mesh and parametric packages
    for f in files:
        mods = _imports(f)
        assert not any(m.split(".")[0] in ("clarabel", "cvxpy", "pyscipopt") for m in mods), f


def test_placement_solver_tolerance_comes_from_numerics():
    from conegrasp.surfaces import plane

    assert DEFAULT.placement_solver_eps == 1e-11
    assert plane._SETTINGS.tol_gap_abs == DEFAULT.placement_solver_eps
    assert plane._SETTINGS.tol_feas == DEFAULT.placement_solver_eps


def test_region_defaults_read_the_tolerances():
    import inspect

    from conegrasp.surfaces.base import Surface

    sig = inspect.signature(Surface.region)
    assert sig.parameters["on_surface_tol"].default == DEFAULT.on_surface


# ---------------------------------------------------------------- disc best placement

@pytest.mark.parametrize("ctype", TYPES)
def test_max_margin_affine_beats_a_dense_grid(ctype):
    """The SOCP maximiser is at least as good as every point of a polar grid of the disc,
    and the ζ it reports is the reference ζ_i (cones.margin) at its point."""
    rng = np.random.default_rng(11)
    g_r, g_a = np.meshgrid(np.sqrt(np.linspace(0, 1, 25)), np.linspace(0, 2 * np.pi, 72))
    for _ in range(6):
        u = rng.normal(size=6)
        u /= np.linalg.norm(u)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        pl = Plane(rng.normal(size=3) * 5, n)
        E = np.stack([pl.e1, pl.e2], axis=1)
        rho, mu, mu_s = rng.uniform(0.5, 4.0), rng.uniform(0.1, 0.8), rng.uniform(0.1, 0.8)
        p, z = max_margin_affine(u, ctype, mu, mu_s, AffinePiece(pl.point, E, n, rho))
        assert np.linalg.norm(p) <= rho * (1 + 1e-12)
        ref = margin_from_movement(ctype, _movement(u, pl.point + E @ p, n), mu, mu_s)
        assert z == pytest.approx(ref, abs=1e-12)
        P = rho * np.stack([(g_r * np.cos(g_a)).ravel(), (g_r * np.sin(g_a)).ravel()], axis=1)
        m = len(P)
        grid = contact_margins(u, pl.point + P @ E.T, np.tile(n, (m, 1)),
                               np.full(m, TYPE_CODES[ctype]), np.full(m, mu), np.full(m, mu_s))
        grid = float(grid.max())
        assert z >= grid - 1e-8


def test_max_margin_affine_respects_half_planes():
    rng = np.random.default_rng(5)
    for ctype in TYPES:
        u = rng.normal(size=6)
        u /= np.linalg.norm(u)
        n = np.array([0.0, 0.0, 1.0])
        E = np.stack(tangent_frame(n), axis=1)
        A = np.array([[1.0, 0.0], [0.0, 1.0]])
        b = np.array([0.3, -0.2])          # a quarter of the disc, away from its centre
        p, _ = max_margin_affine(u, ctype, 0.5, 0.4, AffinePiece(np.zeros(3), E, n, 2.0, A, b))
        assert np.all(A @ p <= b + 1e-7)


# ---------------------------------------------------------------- pull_inside

def _clip(rg, p):
    b = rg.bounds()
    lo = np.array([x[0] if x[0] is not None else -np.inf for x in b])
    hi = np.array([x[1] if x[1] is not None else np.inf for x in b])
    return np.clip(p, lo, hi)


def _bisect_60(rg, p):
    """The 60-step bisection Region.pull_inside replaces (reference)."""
    p = _clip(rg, p)
    if rg.ball_gap(p)[0] >= 0:
        return p
    c, a, bb = rg.initial(), 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (a + bb)
        if rg.ball_gap(c + mid * (p - c))[0] >= 0:
            a = mid
        else:
            bb = mid
    return c + a * (p - c)


@settings(max_examples=60, deadline=None)
@given(name=st.sampled_from(sorted(REGIONS)), scale=st.floats(0.05, 20.0),
       angle=st.floats(0.0, 2 * math.pi))
def test_pull_inside_lands_on_the_ball(name, scale, angle):
    """A point outside comes back onto the rim along the segment to the planned point,
    exactly where a bisection to machine precision ends; a point inside stays."""
    rg = REGIONS[name]
    d = np.array([math.cos(angle), math.sin(angle)])
    step = rg.rho if name == "disc" else 0.1
    p = rg.initial() + scale * step * d
    q = rg.pull_inside(p)
    assert rg.ball_gap(q)[0] >= 0
    np.testing.assert_array_equal(q, _bisect_60(rg, p))
    if rg.ball_gap(_clip(rg, p))[0] >= 0:
        np.testing.assert_array_equal(q, _clip(rg, p))
    else:
        r, _, _, _ = rg.evaluate(q)
        assert np.linalg.norm(r - rg.center) == pytest.approx(rg.rho, rel=1e-9)


def test_pull_inside_of_a_fixed_contact_is_the_identity():
    rg = FixedRegion((1.0, 2.0, 3.0), (0.0, 0.0, 1.0))
    assert rg.pull_inside(np.zeros(0)).shape == (0,)


# ---------------------------------------------------------------- sampling and kinds

@pytest.mark.parametrize("name", sorted(REGIONS))
def test_sample_placements_are_region_points(name):
    rg = REGIONS[name]
    P, R, N = rg.sample_placements(20, np.random.default_rng(3))
    assert P.shape == (20, rg.dim) and R.shape == (20, 3) and N.shape == (20, 3)
    for p, r, n in zip(P, R, N):
        r2, n2, _, _ = rg.evaluate(p)
        np.testing.assert_allclose(r, r2)
        np.testing.assert_allclose(n, n2)
    assert np.all(np.linalg.norm(R - rg.center, axis=1) <= rg.rho * (1 + 1e-9))
    np.testing.assert_allclose(np.linalg.norm(N, axis=1), 1.0)
    # the same points as sample() with the same seed
    np.testing.assert_array_equal(P, rg.sample(20, np.random.default_rng(3)))


def test_sample_placements_of_a_fixed_contact():
    rg = FixedRegion((1.0, 2.0, 3.0), (0.0, 0.0, 1.0))
    P, R, N = rg.sample_placements(4, np.random.default_rng(0))
    assert P.shape == (4, 0)
    np.testing.assert_array_equal(R, np.tile([1.0, 2.0, 3.0], (4, 1)))
    np.testing.assert_array_equal(N, np.tile([0.0, 0.0, 1.0], (4, 1)))


def test_surface_kind():
    assert {k: rg.surface_kind for k, rg in REGIONS.items()} == {
        "disc": "plane", "cylinder": "cylinder", "torus": "torus", "sphere": "sphere"}
    assert FixedRegion((0, 0, 0), (0, 0, 1)).surface_kind == "fixed"
    assert Cylinder((0, 0, 0), (0, 0, 1), 2.0, side="inside").side_sign == -1.0
