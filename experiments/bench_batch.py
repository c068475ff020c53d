"""Benchmark of ``conegrasp batch`` (issue 11): throughput and rho^S time per grasp.

Object: a capsule of 2,048 faces (height 0.06 m, radius 0.03 m, squashed to 0.75
along y), poses from :func:`conegrasp.gripper.antipodal_poses` with the Franka
preset (ACRONYM-like), SFCe pads with mu = 0.5. Prints:

1. zeta0 + mu_min in this process (one core): grasps per second;
2. rho^S per force-closure grasp, one core: the batch settings (secant root,
   rho^U grown from 0.01 x diagonal up to 0.1 x diagonal, eps_rho 1% of it) beside the library's
   defaults for Algorithm 2 (bisection, eps_rho = 1e-4, rho^U = 0.1 x diagonal);
3. zeta0 + mu_min through a LocalCluster with 1 and with 2 workers (rows per
   second of scoring: from the first chunk sent to the last rows written; and, as
   earlier releases measured it, with the client's set-up and the cluster's shutdown,
   and with the start-up as well).

Usage: python experiments/bench_batch.py [--n 400] [--n-rho 12] [--out DIR]
"""

from __future__ import annotations

import argparse
import shutil
import sys
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # this checkout's conegrasp


def make_object(path: Path):
    import trimesh

    m = trimesh.creation.capsule(height=0.06, radius=0.03, count=[32, 32])
    m.apply_scale([1.0, 0.75, 1.0])
    m.export(path)
    return m


def write_dataset(folder: Path, n: int, seed: int = 0) -> Path:
    import h5py

    from conegrasp.gripper import PRESETS, antipodal_poses

    mesh = make_object(folder / "capsule.obj")
    poses = antipodal_poses(mesh, n, PRESETS["franka"], rng=seed)
    h5 = folder / "capsule.h5"
    with h5py.File(h5, "w") as f:
        f["grasps/transforms"] = poses
        f["grasps/qualities/flex/object_in_gripper"] = np.zeros(len(poses))
        f["object/file"] = "capsule.obj"
        f["object/scale"] = 1.0
        f["object/friction"] = 0.5
    return h5


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=400, help="poses for the throughput runs")
    ap.add_argument("--n-rho", type=int, default=12, help="force-closure grasps timed for rho^S "
                    "(0: skip)")
    ap.add_argument("--out", default=None, help="keep the dataset and results here")
    args = ap.parse_args(argv)
    import conegrasp as cg
    from conegrasp.batch import read_results

    folder = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="cg-bench-batch-"))
    folder.mkdir(parents=True, exist_ok=True)
    h5 = write_dataset(folder, args.n)
    import trimesh
    print(f"object: capsule, {len(trimesh.load(folder / 'capsule.obj').faces)} faces; {args.n} poses")

    # 1. zeta0 + mu_min, one core, in process
    out = folder / "serial.parquet"
    shutil.rmtree(out, ignore_errors=True)
    c0 = time.process_time()
    r = cg.batch(h5, out, workers=0, scores="zeta0,mu_min", progress=False)
    cpu = time.process_time() - c0
    rows = read_results(out).to_pylist()
    scored = [x for x in rows if x["status"] == "scored"]
    t_sc = sum(x["time"] for x in scored)
    print(f"[1] zeta0+mu_min, 1 core in process: {r.rate:.1f} rows/s overall "
          f"({len(scored)} scored, {r.misses} misses); scored grasps alone "
          f"{len(scored) / t_sc:.1f} grasps/s (median {1e3 * statistics.median(x['time'] for x in scored):.1f} ms: "
          f"zeta0 {1e3 * statistics.median(x['time_zeta0'] for x in scored):.1f} ms, "
          f"mu_min {1e3 * statistics.median(x['time_mu_min'] for x in scored):.1f} ms)")
    print(f"    CPU time of this process: {cpu:.1f} s = {len(rows) / cpu:.1f} rows/s per core "
          "(the wall-clock figures above include waiting for a shared machine)")
    fc = [x["grasp"] for x in scored if x["force_closure"]][:args.n_rho]
    print(f"    force-closure at mu = 0.5: {sum(1 for x in scored if x['force_closure'])} of {len(scored)}")

    # 2. rho^S per force-closure grasp, one core
    if args.n_rho > 0:
        rho_section(folder, h5, fc)
    cluster_section(h5, folder)
    if not args.out:
        shutil.rmtree(folder, ignore_errors=True)


def rho_section(folder, h5, fc):
    import conegrasp as cg
    from conegrasp.batch import read_results

    out = folder / "rho.parquet"
    shutil.rmtree(out, ignore_errors=True)
    import h5py
    with h5py.File(h5) as f:
        T = f["grasps/transforms"][()]
    sub = folder / "fc.h5"
    with h5py.File(sub, "w") as f:
        f["grasps/transforms"] = T[fc]
        f["object/file"] = "capsule.obj"
        f["object/scale"] = 1.0
        f["object/friction"] = 0.5
    c0 = time.process_time()
    cg.batch(sub, out, workers=0, scores="rho_s", progress=False)
    cpu = time.process_time() - c0
    rows = read_results(out).to_pylist()
    times = [x["time_rho_s"] for x in rows if x["status"] == "scored"]
    print(f"[2] rho^S (batch: secant, growing rho^U), {len(times)} grasps: "
          f"median {statistics.median(times):.3f} s, max {max(times):.3f} s; "
          f"rho_s median {statistics.median(x['rho_s'] for x in rows):.3e} m; "
          f"CPU {cpu / max(1, len(rows)):.2f} s per grasp (mean); Algorithm-1 runs per grasp "
          f"median {statistics.median(x['rho_s_evaluations'] for x in rows):g}")
    # the library's Algorithm-2 defaults on the same problems
    from conegrasp.batch import load_object
    from conegrasp.cones.models import Contact
    from conegrasp.grasp import Grasp
    from conegrasp.gripper import torsional_friction
    from conegrasp.uncertain import UncertainGrasp
    from conegrasp.problem2 import solve_problem2
    obj = load_object(folder / "capsule.obj")
    ref_t, ref_c, diffs = [], [], []
    for x in rows[:max(3, len(rows) // 2)]:
        P, N = np.array(x["contact_positions"]), np.array(x["contact_normals"])
        cs = tuple(Contact("SFCe", P[i], N[i], 0.5, torsional_friction(0.5, 0.008)) for i in range(2))
        prob = UncertainGrasp(Grasp(cs), (obj.surface, obj.surface))
        t0, c0 = time.perf_counter(), time.process_time()
        res = solve_problem2(prob, 1.0, rho_upper=min(prob.rho_upper_regular(), 0.1 * obj.diag))
        ref_t.append(time.perf_counter() - t0)
        ref_c.append(time.process_time() - c0)
        diffs.append(abs(res.rho_s - x["rho_s"]))
    print(f"    library defaults (bisection, eps_rho = 1e-4), {len(ref_t)} of them: median "
          f"{statistics.median(ref_t):.3f} s, max {max(ref_t):.3f} s (CPU mean {statistics.mean(ref_c):.2f} s); "
          f"|rho_s difference| max {max(diffs):.2e} m")



def cluster_section(h5, folder):
    """3. LocalCluster, 1 and 2 workers."""
    import conegrasp as cg

    rates, old = {}, {}
    for w in (1, 2):
        out = folder / f"cluster{w}.parquet"
        shutil.rmtree(out, ignore_errors=True)
        r = cg.batch(h5, out, workers=w, scores="zeta0,mu_min", progress=False, chunk_size=25)
        n = r.scored + r.misses + r.errors
        rates[w] = n / r.scoring
        old[w] = n / (r.time - r.startup)
        print(f"[3] LocalCluster {w} worker(s): {rates[w]:.1f} rows/s scoring (first chunk sent to "
              f"last rows written); {old[w]:.1f} rows/s with the client's set-up and the "
              f"cluster's shutdown; {n / r.time:.1f} rows/s with the {r.startup:.1f} s start-up too")
    print(f"    2 workers / 1 worker: {rates[2] / rates[1]:.2f}x "
          f"({old[2] / old[1]:.2f}x with set-up and shutdown)")


if __name__ == "__main__":
    main()
