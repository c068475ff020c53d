"""The boundary search of the smooth-normal polish (conegrasp.surfaces.mesh.boundary)."""

import math

import numpy as np
import pytest
from scipy.optimize import minimize

from conegrasp.surfaces.mesh.boundary import boundary_max


def piece(rng):
    """A random triangle (unit outward edge normals A, offsets b) and disc radius a around
    the origin, the triangle holding points of the disc."""
    while True:
        P = rng.uniform(-1.5, 1.5, (3, 2))
        e1, e2 = P[1] - P[0], P[2] - P[0]
        if abs(e1[0] * e2[1] - e1[1] * e2[0]) < 0.3:
            continue
        A, b = [], []
        for i in range(3):
            p0, p1, p2 = P[i], P[(i + 1) % 3], P[(i + 2) % 3]
            e = p1 - p0
            n = np.array([e[1], -e[0]])
            if n @ (p2 - p0) > 0:
                n = -n
            n /= np.linalg.norm(n)
            A.append(n); b.append(n @ p0)
        A, b = np.array(A), np.array(b)
        a = rng.uniform(0.3, 1.5)
        if np.max(-b) < a * 0.9:          # the disc reaches into the triangle
            return A, b, a


def slsqp_max(f, A, b, a, x0):
    cons = [{"type": "ineq", "fun": lambda x: b - A @ x, "jac": lambda x: -A},
            {"type": "ineq", "fun": lambda x: np.array([a * a - x @ x]), "jac": lambda x: -2 * x[None]}]
    res = minimize(lambda x: tuple(-v for v in f(x)), x0, jac=True, method="SLSQP",
                   constraints=cons, options={"maxiter": 200, "ftol": 1e-14})
    return res.x, -res.fun


def flat_max(c, A, b, a):
    """Exact max of the linear c·p over the piece, by scipy (many starts)."""
    cons = [{"type": "ineq", "fun": lambda x: b - A @ x, "jac": lambda x: -A},
            {"type": "ineq", "fun": lambda x: np.array([a * a - x @ x]), "jac": lambda x: -2 * x[None]}]
    best = None
    for x0 in [np.zeros(2), *(0.5 * a * np.array([math.cos(t), math.sin(t)]) for t in np.linspace(0, 6, 7))]:
        r = minimize(lambda x: -(c @ x), x0, jac=lambda x: -c, method="SLSQP", constraints=cons,
                     options={"maxiter": 200, "ftol": 1e-15})
        if np.all(A @ r.x - b <= 1e-9) and r.x @ r.x <= a * a * (1 + 1e-9) and (best is None or c @ r.x > c @ best):
            best = r.x
    return best


@pytest.mark.parametrize("seed", range(40))
def test_boundary_max_is_a_kkt_point_at_least_as_good_as_slsqp(seed):
    # a perturbed linear function (like the smooth-normal margin): start at the flat maximiser
    rng = np.random.default_rng(seed)
    A, b, a = piece(rng)
    c = rng.standard_normal(2)
    H = rng.standard_normal((2, 2)); H = -(H @ H.T) * rng.uniform(0, 0.3)
    w = rng.standard_normal(2) * 0.2

    def f(p):
        return float(c @ p + 0.5 * p @ H @ p + 0.05 * math.sin(w @ p * 3)), \
            c + H @ p + 0.15 * math.cos(w @ p * 3) * w

    p0 = flat_max(c, A, b, a)
    assert p0 is not None
    r = boundary_max(f, A, b, a, p0)
    x_ref, z_ref = slsqp_max(f, A, b, a, p0)
    if r is None or not r.ok:
        return                                   # the caller then runs SLSQP itself
    assert np.all(A @ r.p - b <= 1e-9 * a) and r.p @ r.p <= a * a * (1 + 1e-9)
    assert r.z >= f(p0)[0] - 1e-12
    assert r.z >= z_ref - 1e-8 or np.linalg.norm(r.p - x_ref) > 1e-3   # another local max


def test_boundary_max_accepts_most_cases():
    # the fast path is worth having only if it usually certifies its answer
    ok = 0
    for seed in range(100):
        rng = np.random.default_rng(1000 + seed)
        A, b, a = piece(rng)
        c = rng.standard_normal(2)

        def f(p, c=c):
            return float(c @ p - 0.02 * p @ p), c - 0.04 * p
        r = boundary_max(f, A, b, a, flat_max(c, A, b, a))
        ok += int(r is not None and r.ok)
    assert ok >= 80, ok


def test_boundary_max_interior_start_is_refused():
    A = np.array([[0.0, -1.0], [1.0, 1.0] / np.sqrt(2), [-1.0, 0.0]])
    b = np.array([1.0, 1.0, 1.0])
    assert boundary_max(lambda p: (0.0, np.zeros(2)), A, b, 0.5, np.zeros(2)) is None


def test_boundary_max_moves_along_the_arc():
    # max of y - 0.1 x² over the unit disc (big triangle): at (0, 1)
    A = np.array([[0.0, -1.0], [1.0, 1.0] / np.sqrt(2), [-1.0, 1.0] / np.sqrt(2)])
    b = np.array([5.0, 5.0, 5.0])

    def f(p):
        return float(p[1] - 0.1 * p[0] ** 2), np.array([-0.2 * p[0], 1.0])
    r = boundary_max(f, A, b, 1.0, np.array([math.cos(1.0), math.sin(1.0)]))
    assert r.ok and np.allclose(r.p, [0.0, 1.0], atol=1e-8)


def test_boundary_max_stops_at_a_kink():
    # max of y − 0.5|x| over the unit disc: at (0, 1), where the derivative along the arc
    # jumps (cone laws have such kinks at d_t = 0 or d_s = 0); accepted as a local maximum
    A = np.array([[0.0, -1.0], [1.0, 1.0] / np.sqrt(2), [-1.0, 1.0] / np.sqrt(2)])
    b = np.array([5.0, 5.0, 5.0])

    def f(p):
        return float(p[1] - 0.5 * abs(p[0])), np.array([-0.5 * np.sign(p[0]), 1.0])
    r = boundary_max(f, A, b, 1.0, np.array([math.cos(0.3), math.sin(0.3)]))
    assert r.ok and np.allclose(r.p, [0.0, 1.0], atol=1e-8)


def test_boundary_max_turns_corners():
    # x + 0.2 y over {y <= 0.5} ∩ unit disc (a large triangle), from the corner (−√0.75, 0.5):
    # along the edge to the other corner, then down the arc to (1, 0.2)/‖(1, 0.2)‖
    A = np.array([[0.0, 1.0], [-1.0, -1.0] / np.sqrt(2), [1.0, -1.0] / np.sqrt(2)])
    b = np.array([0.5, 3.0 / np.sqrt(2), 3.0 / np.sqrt(2)])
    c = np.array([1.0, 0.2])
    r = boundary_max(lambda p: (float(c @ p), c), A, b, 1.0, np.array([-math.sqrt(0.75), 0.5]))
    assert r is not None and r.ok
    assert np.allclose(r.p, c / np.linalg.norm(c), atol=1e-8), r.p
