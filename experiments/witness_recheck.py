"""The issue-8 measurement: does `check` at `tolerance`'s own ρ2 still answer force-closure?

    python experiments/witness_recheck.py [N] [SEED]      (run with PYTHONPATH=<a checkout> to
                                                           measure another version)

For N random plane grasps that are force-closure at ρ = 0 (3–6 mixed contacts, the tests'
generator, drawn here with the public API so that older versions run it too), runs Algorithm 2
(ε_ρ = 1e-3) and then Problem 1 at its ρ2 (where the search found a verified witness) with
``check``'s defaults. A force-closure answer there is a false force-closure: a placement within
ρ2 refutes it. Prints the count.
"""

import sys
import time

import numpy as np

import conegrasp as cg
from conegrasp.surfaces import Plane

TYPES = ("FPC", "PCwF", "SFCl", "SFCe")


def plane_problem(rng):
    m = int(rng.integers(3, 7))
    cs = []
    for i in range(m):
        n = rng.standard_normal(3)
        n /= np.linalg.norm(n)
        p = -n * rng.uniform(5.0, 20.0) + 4.0 * rng.standard_normal(3)
        cs.append(cg.Contact(TYPES[rng.integers(4)], p, n, rng.uniform(0.1, 0.8),
                             rng.uniform(0.2, 5.0), where=f"contacts[{i}]"))
    g = cg.Grasp(tuple(cs))
    return cg.UncertainGrasp(g, tuple(Plane(c.position, c.normal) for c in g.contacts))


def main(n: int = 30, seed: int = 7) -> int:
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    done = false_fc = tried = 0
    while done < n and tried < 20 * n:
        tried += 1
        P = plane_problem(rng)
        if cg.Oracle(rng=0).test(P.grasp, 1.0).force_closure is not True:
            continue
        ru = min(P.default_rho_upper(), 0.5 * P.grasp.scale())
        res = cg.solve_problem2(P, 1.0, ru, 1e-3)
        done += 1
        if res.rho2 >= ru:  # force-closure up to rho^U: no witness to test against
            continue
        chk = cg.solve_problem1(P, 1.0, float(res.rho2))
        if chk.force_closure is True:
            false_fc += 1
    print(f"{cg.__file__}: {done} grasps, check at tolerance's rho2 answered force-closure in "
          f"{false_fc} ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(*(int(a) for a in sys.argv[1:3])))
