"""Seeded random grasps shared by the tests (not a test module)."""

from __future__ import annotations

import numpy as np

from conegrasp.cones.models import Contact
from conegrasp.grasp import Grasp

TYPES = ("FPC", "PCwF", "SFCl", "SFCe")


def random_contact(rng, ctype=None, where="contact"):
    """A contact on a sphere-ish object around the origin, normal pointing inwards."""
    ctype = ctype if ctype is not None else TYPES[rng.integers(4)]
    n = rng.standard_normal(3)
    n /= np.linalg.norm(n)
    p = -n * rng.uniform(0.5, 2.0) + 0.4 * rng.standard_normal(3)
    return Contact(ctype, p, n, rng.uniform(0.05, 0.8), rng.uniform(0.02, 0.5), where=where)


def random_grasp(rng, m=None, types=None):
    """A grasp of m random contacts (types random unless given)."""
    rng = np.random.default_rng(rng)
    if types is None:
        m = int(rng.integers(2, 8)) if m is None else m
        types = [TYPES[rng.integers(4)] for _ in range(m)]
    return Grasp(tuple(random_contact(rng, t, f"contacts[{i}]") for i, t in enumerate(types)))


def random_rotation(rng):
    """A uniformly random rotation matrix (3, 3)."""
    Q, R = np.linalg.qr(np.random.default_rng(rng).standard_normal((3, 3)))
    Q = Q * np.sign(np.diag(R))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]
    return Q


def random_plane_problem(rng, m=None):
    """An UncertainGrasp of 3-6 random contacts, each sliding in its tangent plane.

    Contacts sit around the origin at distances 5-20 with inward normals; μ in
    [0.1, 0.8], μ_s in [0.2, 5] (length units).
    """
    from conegrasp.uncertain import UncertainGrasp
    from conegrasp.surfaces.plane import Plane

    rng = np.random.default_rng(rng)
    m = int(rng.integers(3, 7)) if m is None else m
    cs = []
    for i in range(m):
        n = rng.standard_normal(3)
        n /= np.linalg.norm(n)
        p = -n * rng.uniform(5.0, 20.0) + 4.0 * rng.standard_normal(3)
        cs.append(Contact(TYPES[rng.integers(4)], p, n, rng.uniform(0.1, 0.8),
                          rng.uniform(0.2, 5.0), where=f"contacts[{i}]"))
    g = Grasp(tuple(cs))
    return UncertainGrasp(g, tuple(Plane(c.position, c.normal) for c in g.contacts))


def force_closure_plane_problems(n, seed=0):
    """The first n :func:`random_plane_problem` grasps that are force-closure at ρ = 0."""
    from conegrasp.oracle import Oracle

    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        p = random_plane_problem(rng)
        if Oracle(value=False).test(p.grasp).force_closure is True:
            out.append(p)
    return out


def merging_pairs_problem(gap_a=16.0, gap_b=12.0, width=40.0, mu=0.5, offset=3.0):
    """Two pairs of PCwF contacts on opposite faces x = ∓width/2 of a slab, sliding in them.

    Pair A lies on x = -width/2 at z = ±gap_a/2 (normal +x), pair B on x = +width/2
    at y = ±gap_b/2, z = offset (normal -x). A pair can merge into one point once
    ρ ≥ its half gap; with both pairs merged the grasp is two point contacts,
    which can always rotate about the line through them (ζ* = 0 exactly: a
    degenerate loss of closure). So ρ^S ≤ max(gap_a, gap_b)/2.
    """
    from conegrasp.uncertain import UncertainGrasp
    from conegrasp.surfaces.plane import Plane

    h = width / 2
    pos = [(-h, 0.0, gap_a / 2), (-h, 0.0, -gap_a / 2), (h, gap_b / 2, offset), (h, -gap_b / 2, offset)]
    nrm = [(1.0, 0, 0), (1.0, 0, 0), (-1.0, 0, 0), (-1.0, 0, 0)]
    cs = tuple(Contact("PCwF", p, n, mu, where=f"contacts[{i}]")
               for i, (p, n) in enumerate(zip(pos, nrm)))
    g = Grasp(cs, "merging-pairs")
    return UncertainGrasp(g, tuple(Plane(c.position, c.normal) for c in cs), name="merging-pairs")


def mesh_pinch(mesh, p1, p2, mu=0.5, pad=8.0, contact="SFCe"):
    """Two pads snapped onto a mesh (face normals), both sliding on it."""
    import conegrasp as cg
    from conegrasp.surfaces import MeshSurface

    S = MeshSurface(mesh)
    cs = []
    for i, p in enumerate((p1, p2)):
        pt, n, _ = S.closest(np.asarray(p, float))
        cs.append(cg.Contact(contact, pt, n, mu=mu, mu_s=2 / 3 * mu * pad, name=f"C{i + 1}"))
    return cg.UncertainGrasp(cg.Grasp(tuple(cs)), (S, S))


def faceted_mesh(shape, sections):
    """A faceted test object: 'cylinder', 'cone', 'capsule' (radius 15–20, 40–70 long) or
    'box' (30 × (40 + sections) × 60)."""
    import trimesh

    return {"cylinder": lambda: trimesh.creation.cylinder(radius=20, height=70, sections=sections),
            "cone": lambda: trimesh.creation.cone(radius=20, height=70, sections=sections),
            "capsule": lambda: trimesh.creation.capsule(height=40, radius=15,
                                                        count=[sections, sections]),
            "box": lambda: trimesh.creation.box(extents=(30, 40 + sections, 60))}[shape]()


CAPSULE_PADS = ([9.59380613807186, 7.134539959875936, -9.966445404693543],
                [-10.887552857709345, -4.964507153795397, -0.9910150283190546])
"""A pad pair of the planner's 32 × 32 capsule (``experiments/bench_plan.py``, candidate 0)
whose ρ^S lies above the largest radius where Nguyen's condition holds on its pieces."""


def capsule_pad_problem(folder):
    """(UncertainGrasp of :data:`CAPSULE_PADS`, SFCe μ = 0.5, snapped onto the capsule saved in
    ``folder`` and loaded as the batch loads a mesh; the loaded object)."""
    import trimesh

    from conegrasp.batch import load_object
    from conegrasp.uncertain import UncertainGrasp

    path = folder / "capsule.stl"
    trimesh.creation.capsule(height=40, radius=12, count=[32, 32]).export(path)
    obj = load_object(path)
    S = obj.surface
    cs = []
    for p in CAPSULE_PADS:
        q, n = S.snap(np.array(p))
        cs.append(Contact("SFCe", q, n, 0.5, 2.25235203693))
    return UncertainGrasp(Grasp(tuple(cs)), (S, S)), obj


def antipodal_pads(mesh, rng, mu=0.5, tries=400):
    """Two antipodal pad points on a mesh (:func:`conegrasp.plan_candidates.antipodal_pair`)."""
    from conegrasp.plan_candidates import antipodal_pair

    return antipodal_pair(mesh, rng, mu, tries)


def refuted_by_sampling(problem, rho, n=400, rng=0) -> bool:
    """Does one of n random placements of the regions at rho verify as not force-closure? (A
    plain sampler through the certified oracle, independent of the proof it checks.)"""
    from conegrasp.oracle import Oracle

    rng = np.random.default_rng(rng)
    samples = [r.sample_placements(n, rng) for r in problem.regions(rho)]
    oracle = Oracle(value=False)
    for k in range(n):
        P = np.array([s[1][k] for s in samples])
        N = np.array([s[2][k] for s in samples])
        res = oracle.test(problem.grasp.placed(P, N, trusted=True))
        if res.force_closure is False and res.verify().ok:
            return True
    return False
