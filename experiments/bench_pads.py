"""Per-grasp time of ``conegrasp batch --scores zeta0,mu_min`` with and without pad bundles
(issue 24: "pad bundles add at most 30 % to the per-grasp time of zeta0,mu_min").

Object and poses as ``bench_batch.py`` (a 2,048-face capsule squashed to 0.75 along y, 300
antipodal Franka poses, SFCe pads, μ = 0.5), scored in this process (``workers=0``) with
three grippers, each run ``--rounds`` times in alternation in one process so that the
machine's load falls on all alike:

- ``centre ray``: the single ray from each pad centre (``pad_rays=0``, the model before the
  bundles);
- ``pad bundles``: the ``franka`` preset (29 rays per pad, the batch's default);
- ``pad bundles + settle``: the same with ``settle=True`` (where the squeeze leaves a free
  object whose first-touch contacts slip; :func:`conegrasp.gripper.settle`).

Reported per run: the CPU seconds of the whole batch call per pose (``time.process_time``,
so waiting for a core on a shared machine is not counted), the mean of the rows' ``time``
column over scored rows (wall clock, a row's own scoring), and the scored / miss / force-
closure counts; then the median over the rounds and the ratio to the centre ray's.

Usage: python experiments/bench_pads.py [--n 300] [--rounds 3]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # this checkout's conegrasp
sys.path.insert(0, str(Path(__file__).resolve().parent))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)

    import conegrasp as cg
    from conegrasp.batch import read_results
    from conegrasp.gripper import PRESETS

    from bench_batch import write_dataset

    grips = {"centre ray": replace(PRESETS["franka"], pad_rays=0),
             "pad bundles": PRESETS["franka"],
             "pad bundles + settle": replace(PRESETS["franka"], settle=True)}
    tmp = Path(tempfile.mkdtemp())
    try:
        h5 = write_dataset(tmp, args.n)
        cpu = {k: [] for k in grips}
        rows = {k: [] for k in grips}
        counts = {}
        cg.batch(h5, tmp / "warm", mesh_root=tmp, workers=0, progress=False,
                 scores="zeta0,mu_min", limit=5)   # imports and first solver set-up
        for r in range(args.rounds):
            for name, g in grips.items():
                out = tmp / f"{r}-{name.replace(' ', '_')}"
                c0 = time.process_time()
                cg.batch(h5, out, mesh_root=tmp, workers=0, progress=False, gripper=g,
                         scores="zeta0,mu_min")
                cpu[name].append((time.process_time() - c0) / args.n)
                got = read_results(out).to_pylist()
                sc = [x for x in got if x["status"] == "scored"]
                rows[name].append(statistics.fmean(x["time"] for x in sc))
                counts[name] = (len(sc), sum(x["status"] == "miss" for x in got),
                                sum(bool(x["force_closure"]) for x in sc))
                print(f"round {r + 1} {name}: {1e3 * cpu[name][-1]:.2f} ms CPU per pose, "
                      f"{1e3 * rows[name][-1]:.2f} ms per scored row", flush=True)
        base = statistics.median(cpu["centre ray"])
        base_row = statistics.median(rows["centre ray"])
        print(f"\n{args.n} poses, {args.rounds} rounds alternating, zeta0,mu_min, workers=0")
        print("| gripper | CPU ms per pose (median; all) | vs centre ray | ms per scored row "
              "(median) | vs centre ray | scored | misses | force-closure |")
        print("|---|---|---|---|---|---|---|---|")
        for name in grips:
            m, mr = statistics.median(cpu[name]), statistics.median(rows[name])
            s, ms, fc = counts[name]
            print(f"| {name} | {1e3 * m:.2f} ({', '.join(f'{1e3 * v:.2f}' for v in cpu[name])}) "
                  f"| {m / base - 1:+.0%} | {1e3 * mr:.2f} | {mr / base_row - 1:+.0%} "
                  f"| {s} | {ms} | {fc} |")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
