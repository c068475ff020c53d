"""The certified ζ* bracket (conegrasp.oracle.inner) on a corpus of random force-closure grasps.

    python experiments/zeta_bracket_corpus.py [N] [SEED]

For each force-closure plane grasp of the tests' generator (mixed FPC/PCwF/SFCl/SFCe
contacts, random friction), runs the oracle and then :func:`conegrasp.oracle.zeta_star_bracket`
and prints how many brackets verified, their relative gaps and times.
"""

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import conegrasp as cg  # noqa: E402
from conegrasp.oracle import zeta_star_bracket  # noqa: E402
from _randgrasps import force_closure_plane_problems  # noqa: E402


def main(n: int = 30, seed: int = 5) -> int:
    t0 = time.perf_counter()
    rows = []
    for P in force_closure_plane_problems(n, seed=seed):
        o = cg.Oracle(rng=0).test(P.grasp, 1.0)
        if o.force_closure is not True:
            continue
        b = zeta_star_bracket(o)
        rows.append((b.verified, b.relative_gap if b.verified else np.nan, b.time,
                     (b.upper - b.lower) if b.verified else np.nan, o.zeta_upper - o.zeta_lower))
    ver = [r for r in rows if r[0]]
    gaps = np.array([r[1] for r in ver])
    times = np.array([r[2] for r in rows])
    old = np.array([r[4] / abs(r[3] + 1e-300) for r in ver])
    print(f"{len(rows)} force-closure grasps, {len(ver)} brackets verified "
          f"({time.perf_counter() - t0:.0f} s)")
    print(f"  relative gap: median {np.median(gaps):.2e}, max {np.max(gaps):.2e}, "
          f"<= 1e-6 in {int(np.sum(gaps <= 1e-6))} of {len(ver)}")
    print(f"  time per bracket: median {np.median(times):.2f} s, max {np.max(times):.2f} s")
    print(f"  the simplex bound's width over the new width: median {np.median(old):.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main(*(int(a) for a in sys.argv[1:3])))
