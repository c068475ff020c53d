"""What regions and surfaces answer for views and the SCIP model (issue 26, item 5): their
triangles and outlines, how a global model writes them, and that nothing outside
``surfaces/`` asks what type a region or surface is."""

import ast
import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

from conegrasp.data.examples import pipe_surfaces
from conegrasp.surfaces import FixedRegion, Plane, Sphere
from conegrasp.surfaces.mesh import MeshSurface

PKG = Path(__file__).resolve().parents[2] / "conegrasp"


def _regions():
    s1, s2, _ = pipe_surfaces()
    box = trimesh.creation.box(extents=(20.0, 20.0, 20.0))
    mesh = MeshSurface(box)
    return {"disc": Plane((1.0, 2.0, 3.0), (0.0, 0.6, 0.8)).region((1.0, 2.0, 3.0), 2.5),
            "cylinder": s1.region(s1.points(np.array([[1.3, 12.0]]))[0], 3.0),
            "torus": s2.region(s2.points(np.array([[2.5, 2.0]]))[0], 3.0),
            "sphere": Sphere((0, 0, 0), 20.0).region((20.0, 0, 0), 5.0),
            "mesh": mesh.region((10.0, 1.0, 2.0), 3.0),
            "fixed": FixedRegion((0.0, 0.0, 1.0), (0.0, 0.0, -1.0))}


REGIONS = _regions()


@pytest.mark.parametrize("kind", sorted(REGIONS))
def test_region_triangles_and_outline_lie_in_the_ball(kind):
    rg = REGIONS[kind]
    lift = 0.01
    tris = rg.triangulation(lift)
    assert tris.ndim == 3 and tris.shape[1:] == (3, 3) and np.all(np.isfinite(tris))
    ring = rg.outline(lift)
    if kind in ("fixed", "mesh"):
        assert ring is None
    else:
        assert ring.ndim == 2 and ring.shape[1] == 3
        assert np.allclose(ring[0], ring[-1])                # closed
        d = np.linalg.norm(ring - rg.center, axis=1)
        assert np.all(d <= rg.rho * (1 + 1e-6) + 2 * lift)
    if kind == "fixed":
        assert len(tris) == 0
        return
    assert len(tris) > 0
    d = np.linalg.norm(tris.mean(axis=1) - rg.center, axis=1)
    assert np.all(d <= rg.rho + 2 * lift)
    # lifted outside the surface: against the inward normal at the centre
    flat = rg.triangulation(0.0)
    if len(flat) == len(tris):      # (a patch may keep other grid cells when lifted)
        moved = (tris - flat).reshape(-1, 3)
        assert np.allclose(np.linalg.norm(moved, axis=1), lift)
        assert float(np.mean(moved @ rg.center_normal)) < 0.0


def test_region_kinds_for_the_global_model():
    got = {k: rg.algebraic for k, rg in REGIONS.items()}
    assert got == {"disc": "disc", "cylinder": "curved", "torus": "curved", "sphere": None,
                   "mesh": None, "fixed": "fixed"}
    assert REGIONS["sphere"].describe() == "PatchRegion of a Sphere"
    assert REGIONS["mesh"].describe() == "MeshRegion"
    with pytest.raises(NotImplementedError):
        REGIONS["sphere"].polynomial_point(None, 0)


def test_holds_answers_for_fixed_contacts_and_discs():
    disc, fixed = REGIONS["disc"], REGIONS["fixed"]
    e1 = disc.E[:, 0]
    assert disc.holds(disc.center + 2.0 * e1, 2.5, 1e-9)
    assert not disc.holds(disc.center + 3.0 * e1, 2.5, 1e-9)          # outside the disc
    assert disc.holds(disc.center + 3.0 * e1, 3.5, 1e-9)               # a larger radius
    assert not disc.holds(disc.center + 1e-6 * disc.center_normal, 2.5, 1e-9)   # off the plane
    assert fixed.holds(fixed.center, 0.0, 1e-9) and not fixed.holds(fixed.center + 1.0, 5.0, 1e-9)
    assert REGIONS["mesh"].holds(REGIONS["mesh"].center, 3.0, 1e-9) is None


class NumericAlgebra:
    """The model's variables as numbers at one parameter point: angles and values by name."""

    def __init__(self, angles, values):
        self.angles, self.values, self.defined = angles, values, []

    def circle(self, name, lo, hi):
        t = self.angles[name]
        assert lo - 1e-12 <= t <= hi + 1e-12
        return math.cos(t), math.sin(t)

    def variable(self, name, lo, hi):
        v = self.values[name]
        assert lo - 1e-12 <= v <= hi + 1e-12
        return v

    def define(self, name, var, expr):
        self.defined.append(name)
        assert var == pytest.approx(expr, abs=1e-15)


@pytest.mark.parametrize("kind", ["cylinder", "torus"])
def test_polynomial_point_is_the_surface_point(kind):
    rg = REGIONS[kind]
    rng = np.random.default_rng(3)
    (a0, a1), (b0, b1) = rg.bounds()
    for _ in range(5):
        p = np.array([rng.uniform(a0, a1), rng.uniform(b0, b1)])
        if kind == "cylinder":
            alg = NumericAlgebra({"cyl2": p[0]}, {"cyl2_len": p[1]})
        else:
            cp, cv, sv = math.cos(p[0]), math.cos(p[1]), math.sin(p[1])
            alg = NumericAlgebra({"tor2_tube": p[0], "tor2_sweep": p[1]},
                                 {"tor2_w1": cp * cv, "tor2_w2": cp * sv})
        z, r, n, to_params = rg.polynomial_point(alg, 2)
        assert np.allclose(r, rg.surface.points(p[None])[0], atol=1e-12)
        assert np.allclose(n, rg.surface.normals(p[None])[0], atol=1e-12)
        assert np.allclose(to_params(np.array(z, float)), p, atol=1e-12)
        if kind == "torus":
            assert alg.defined == ["tor2_w1def", "tor2_w2def"]


def test_surface_drawings():
    s1, s2, _ = pipe_surfaces()
    near = s1.points(np.array([[1.3, 12.0]]))[0]
    assert s1.drawing_key(near) == s1.drawing_key(near + 1.0)    # one drawing per patch
    assert s1.drawing_name(3) == "cylinder_3"
    assert s1.triangulation(near, 5.0).shape == (2 * 48 * 48, 3, 3)
    pl = Plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    assert pl.drawing_name(1) == "face_1"
    assert pl.drawing_key((0, 0, 0)) != pl.drawing_key((1, 0, 0))   # unbounded: per contact
    sq = pl.triangulation(np.zeros(3), 2.0)
    assert sq.shape == (2, 3, 3) and np.allclose(np.abs(sq[..., :2]).max(), 2.0)
    mesh = MeshSurface(trimesh.creation.box(extents=(2.0, 2.0, 2.0)))
    assert mesh.drawing_name(7) == "object" and len(mesh.triangulation(None, 1.0)) == 12


REGION_TYPES = {"Region", "FixedRegion", "DiscRegion", "PatchRegion", "MeshRegion", "Surface",
                "Plane", "ParametricSurface", "Cylinder", "Torus", "Sphere", "MeshSurface"}


@pytest.mark.parametrize("module", ["report/view.py", "report/view_model.py",
                                    "report/view_mpl.py", "report/view_scene.py",
                                    "report/visibility.py", "problem1/scip_model.py"])
def test_views_and_the_scip_model_test_no_region_type(module):
    tree = ast.parse((PKG / module).read_text(encoding="utf-8"))
    bad = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "isinstance":
            names = {n.id for n in ast.walk(node.args[1]) if isinstance(n, ast.Name)}
            names |= {n.attr for n in ast.walk(node.args[1]) if isinstance(n, ast.Attribute)}
            if names & REGION_TYPES:
                bad.append(node.lineno)
        if isinstance(node, ast.ImportFrom) and node.module and "surfaces" in node.module:
            bad += [node.lineno for a in node.names if a.name in REGION_TYPES]
    assert not bad, f"{module} tests region or surface types at lines {bad}"
