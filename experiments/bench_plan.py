"""Benchmark of the planner's screening (issue 27, item 5): today's oracle path against the fast
two-contact screening (:mod:`conegrasp.screen`), side by side in one run, and their agreement.

The grasps are the planner's own candidates on a capsule of ~2k faces (millimetres, the
``franka-mm`` hand, SFCe pads, μ = 0.5: :func:`conegrasp.plan_candidates.antipodal_candidates`),
so the pads' touched-patch μ_s (some contacts without torsion) are as the planner sees them.
Both paths score ``zeta0`` + ``mu_min`` (and ``quality_normalized``, which the planner ranks by):

* **oracle**: :func:`conegrasp.plan.score_candidates` with scores ``zeta0, mu_min`` (the batch's
  :func:`score_problem`: the certified oracle twice, ``minimum_friction`` with the two-contact
  hint), one core, in this process;
* **fast**: :func:`conegrasp.screen.screen_two` on the same contacts (after a warm-up call, so
  numba's compilation is not counted).

Rates are grasps per second of this process's CPU time (``time.process_time``: per core, so
other jobs on the machine count less) and of wall time. Then the agreement of the values.

Then (``--rho K``, default 30) issue 27's other speed figure: ρ^S with its proof (the
planner's and the batch's ``score_problem``: ``rho_s``, ``rho_s_certified``,
``rho_s_upper_certified`` with ``certify_time`` = :data:`conegrasp.plan.CERTIFY_TIME`) on the
first K force-closure candidates, the median seconds per grasp (CPU and wall), and the
candidate generation's rate (candidates per CPU second). With ``--baseline-tree DIR`` (an
older checkout, e.g. ``git worktree add DIR <commit>``) the same run also measures that tree,
side by side: its candidate generation, and the two figures of issue 27 (the fast screening's
rate, the best of ``--rounds`` rounds alternating between the trees, each of ``--reps`` passes
over the candidates; and ρ^S with its proof, the median per grasp) on the same candidates,
each tree in fresh subprocesses of its own (this tree's too), with the values of ρ^S of the
two compared grasp by grasp.

    python experiments/bench_plan.py [--n 200] [--seed 0] [--rho 30] [--reps 3] [--rounds 3]
                                     [--baseline-tree DIR]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np


def candidates(n: int, seed: int, folder: Path):
    import trimesh

    from conegrasp.gripper import get_gripper, torsional_friction
    from conegrasp.plan import PlanOptions, load_plan_object
    from conegrasp.plan_candidates import antipodal_candidates

    m = trimesh.creation.capsule(height=40, radius=12, count=[32, 32])
    path = folder / "capsule.stl"
    m.export(path)
    grip = get_gripper("franka-mm")
    obj = load_plan_object(path, units="mm")
    mu = 0.5
    mus = torsional_friction(mu, grip.pad_radius)
    opts = PlanOptions(gripper=grip, mu=mu, mu_s=mus, n=1, n_candidates=n, spread=0.0)
    c0 = time.process_time()
    cands = antipodal_candidates(obj, opts, np.random.default_rng(seed),
                                 time.perf_counter() + 600, {})
    rate = len(cands) / max(time.process_time() - c0, 1e-9)
    for k, c in enumerate(cands):
        c["id"] = k
    return obj, cands, mu, mus, len(m.faces), rate


_OLD_RATE = """
import sys, time, numpy as np
from conegrasp.gripper import get_gripper, torsional_friction
from conegrasp.plan import PlanOptions, load_plan_object
from conegrasp.plan_candidates import antipodal_candidates
grip = get_gripper("franka-mm"); obj = load_plan_object(sys.argv[1], units="mm")
mus = torsional_friction(0.5, grip.pad_radius)
try:
    opts = PlanOptions(gripper=grip, mu=0.5, mu_s=mus, n=1, n_candidates=int(sys.argv[2]), spread=0.0)
except TypeError:
    opts = PlanOptions("parallel-jaw", grip, None, "SFCe", 0.5, mus, 1, int(sys.argv[2]), 1e9,
                       0, 0, 0.0, 0.0, 0.0, 0)
c0 = time.process_time()
c = antipodal_candidates(obj, opts, np.random.default_rng(int(sys.argv[3])), time.perf_counter() + 600, {})
print(len(c), len(c) / (time.process_time() - c0))
"""


def baseline_rate(tree: str, mesh: Path, n: int, seed: int) -> tuple[int, float]:
    """Candidates and candidates per CPU second of the candidate generation of another
    checkout (a subprocess with that tree first on the path)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "PYTHONPATH": str(Path(tree).resolve())}
    out = subprocess.run([sys.executable, "-c", _OLD_RATE, str(mesh), str(n), str(seed)],
                         env=env, capture_output=True, text=True, check=True, cwd=tree)
    k, rate = out.stdout.split()[-2:]
    return int(k), float(rate)


def figures(mesh: Path, cands: list, mu: float, mus: float, rho_k: int, reps: int) -> dict:
    """Issue 27's two figures in this process (whichever tree ``conegrasp`` is imported
    from): the fast screening's rate (``screen_fast`` and the kernel ``screen_two``, best of
    ``reps`` passes, grasps per CPU second) and ρ^S with its proof (:func:`rho_timing`)."""
    from conegrasp.batch import DEFAULT_RHO_CAP_REL
    from conegrasp.plan import load_plan_object, screen_fast
    from conegrasp.screen import screen_two

    obj = load_plan_object(mesh, units="mm")
    base = {"object": obj.spec, "units": obj.units, "contact": "SFCe", "mu": mu,
            "mu_s": mus, "rho_cap": DEFAULT_RHO_CAP_REL * obj.diag,
            "rho_start": 0.01 * obj.diag, "certify_time": 0.0, "scores": ["zeta0", "mu_min"]}
    screen_fast(obj.surface, cands[:3], "SFCe", mu, mus)  # warm-up (numba)
    fast = screen_fast(obj.surface, cands, "SFCe", mu, mus)
    P = np.array([r["contact_positions"] for r in fast])
    N = np.array([r["contact_normals"] for r in fast])
    MS = np.array([r["contact_mu_s"] for r in fast])
    c_fast, c_kernel = [], []
    for _ in range(max(1, reps)):
        c0 = time.process_time()
        screen_fast(obj.surface, cands, "SFCe", mu, mus)
        c_fast.append(time.process_time() - c0)
        c0 = time.process_time()
        screen_two(P, N, mu, MS)
        c_kernel.append(time.process_time() - c0)
    n = len(cands)
    out = {"fast": n / min(c_fast), "kernel": n / min(c_kernel)}
    if rho_k:
        from conegrasp.plan import score_candidates

        from conegrasp.batch import ScoreOptions

        score_candidates({**base, "cands": cands[:1]})      # warm-up (solvers, surface)
        out["rho"] = rho_timing(base, cands, rho_k)
        if "rho_method" in getattr(ScoreOptions, "__dataclass_fields__", {}):
            out["rho_bracket"] = rho_timing(base, cands, rho_k, "bracket")
    return out


def _figures_worker(job: str, out: str) -> None:
    import json
    import pickle

    with open(job, "rb") as f:
        a = pickle.load(f)
    got = figures(Path(a["mesh"]), a["cands"], a["mu"], a["mus"], a["rho"], a["reps"])
    with open(out, "w") as f:
        json.dump(got, f)


def figures_of(tree: str, mesh: Path, cands: list, mu, mus, rho_k: int, reps: int,
               folder: Path) -> dict:
    """:func:`figures` of the checkout ``tree`` (first on the path) in a fresh subprocess."""
    import json
    import os
    import pickle
    import subprocess
    import sys

    tree = str(Path(tree).resolve())
    job, out = folder / f"job-{abs(hash(tree))}.pkl", folder / f"out-{abs(hash(tree))}.json"
    with open(job, "wb") as f:
        pickle.dump({"mesh": str(mesh), "cands": cands, "mu": mu, "mus": mus, "rho": rho_k,
                     "reps": reps}, f)
    env = {**os.environ, "PYTHONPATH": tree}
    subprocess.run([sys.executable, str(Path(__file__).resolve()), "--figures-worker", str(job),
                    str(out)], env=env, check=True, cwd=tree)
    with open(out) as f:
        return json.load(f)


def rho_timing(base: dict, cands: list, k: int, rho_method: str = "local") -> dict:
    """Seconds per force-closure grasp of ρ^S with its proof (median CPU and wall) on the
    first ``k`` force-closure candidates, by ``rho_method`` (``ScoreOptions.rho_method``)."""
    from conegrasp.plan import CERTIFY_TIME, score_candidates

    cpu, wall, proven, rows, part = [], [], 0, [], []
    for cand in cands:
        if len(cpu) >= k:
            break
        c0, w0 = time.process_time(), time.perf_counter()
        task = {**base, "cands": [cand], "scores": ["zeta0", "mu_min", "rho_s"],
                "certify_time": CERTIFY_TIME}
        if rho_method != "local":      # (an older tree's tasks have no such key)
            task["rho_method"] = rho_method
        row, = score_candidates(task)
        c, w = time.process_time() - c0, time.perf_counter() - w0
        if row["status"] == "scored" and row["force_closure"]:
            cpu.append(c)
            wall.append(w)
            part.append(row["time_rho_s"])
            proven += row["rho_s_certified"] is not None
            rows.append([cand["id"], row["rho_s"], row["rho_s_certified"],
                         row["rho_s_upper_certified"], row["rho_s_certificate"]])
    return {"n": len(cpu), "proven": proven, "rows": rows,
            "positive": sum(bool(r[2]) for r in rows),
            "cpu": float(np.median(cpu)) if cpu else np.nan,
            "wall": float(np.median(wall)) if wall else np.nan,
            "cpu_p90": float(np.percentile(cpu, 90)) if cpu else np.nan,
            "rho_part": float(np.median(part)) if part else np.nan}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="candidates scored by both paths")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rho", type=int, default=30, metavar="K",
                    help="force-closure grasps timed for rho^S with its proof (0: none)")
    ap.add_argument("--reps", type=int, default=3,
                    help="passes of the fast screening over the candidates (the best is kept)")
    ap.add_argument("--rounds", type=int, default=3,
                    help="with --baseline-tree: alternating rounds of the two trees' screening")
    ap.add_argument("--baseline-tree", default=None, metavar="DIR",
                    help="an older checkout measured side by side (candidate generation, "
                         "the screening's rate, rho^S with its proof)")
    ap.add_argument("--figures-worker", nargs=2, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.figures_worker:
        return _figures_worker(*args.figures_worker)
    from conegrasp.plan import score_candidates, screen_fast
    from conegrasp.batch import DEFAULT_RHO_CAP_REL

    with tempfile.TemporaryDirectory(prefix="cg-bench-plan-") as d:
        obj, cands, mu, mus, faces, gen_rate = candidates(args.n, args.seed, Path(d))
        print(f"object: capsule, {faces} faces; {len(cands)} two-pad candidates "
              "(franka-mm, SFCe, mu = 0.5)")
        print(f"candidate generation (antipodal_candidates): {gen_rate:.1f} candidates per CPU "
              "second (this tree)")
        if args.baseline_tree:
            k, r = baseline_rate(args.baseline_tree, Path(d) / "capsule.stl", args.n, args.seed)
            print(f"candidate generation of {args.baseline_tree}: {r:.1f} candidates per CPU "
                  f"second ({k} candidates); this tree / that: {gen_rate / r:.1f}x")
        base = {"object": obj.spec, "units": obj.units, "contact": "SFCe", "mu": mu,
                "mu_s": mus, "rho_cap": DEFAULT_RHO_CAP_REL * obj.diag,
                "rho_start": 0.01 * obj.diag, "certify_time": 0.0,
                "scores": ["zeta0", "mu_min"]}
        score_candidates({**base, "cands": cands[:3]})       # warm-up (solvers, surface)
        screen_fast(obj.surface, cands[:3], "SFCe", mu, mus)  # warm-up (numba)

        c0, w0 = time.process_time(), time.perf_counter()
        ref = score_candidates({**base, "cands": cands})
        c_ref, w_ref = time.process_time() - c0, time.perf_counter() - w0
        c0, w0 = time.process_time(), time.perf_counter()
        fast = screen_fast(obj.surface, cands, "SFCe", mu, mus)
        c_fast, w_fast = time.process_time() - c0, time.perf_counter() - w0
        from conegrasp.screen import screen_two
        P = np.array([r["contact_positions"] for r in fast])
        N = np.array([r["contact_normals"] for r in fast])
        MS = np.array([r["contact_mu_s"] for r in fast])
        c0 = time.process_time()
        screen_two(P, N, mu, MS)
        c_kernel = time.process_time() - c0
        rho = rho_timing({**base, "certify_time": 0.0}, cands, args.rho) if args.rho else None
        side = None
        if args.baseline_tree:      # both trees in fresh subprocesses, on the same candidates:
            # the screening in alternating rounds (the best of each tree kept, so a burst of
            # load on the shared machine does not decide), then rho^S once each
            here = str(Path(__file__).resolve().parents[1])
            trees = {"this tree": here, args.baseline_tree: args.baseline_tree}
            side = {name: {"fast": 0.0, "kernel": 0.0} for name in trees}
            mesh = Path(d) / "capsule.stl"
            for _ in range(max(1, args.rounds)):
                for name, tree in trees.items():
                    f = figures_of(tree, mesh, cands, mu, mus, 0, args.reps, Path(d))
                    for key in ("fast", "kernel"):
                        side[name][key] = max(side[name][key], f[key])
            if args.rho:
                for name, tree in trees.items():
                    got = figures_of(tree, mesh, cands, mu, mus, args.rho, 1, Path(d))
                    side[name].update({k: got[k] for k in ("rho", "rho_bracket") if k in got})

    n = len(cands)
    print(f"oracle path (score_candidates: zeta0, quality_normalized, mu_min): "
          f"{n / c_ref:.0f} grasps/s per core (CPU), {n / w_ref:.0f}/s wall")
    print(f"fast screening (screen_fast, the planner's path: the same three and the regular "
          f"radius): {n / c_fast:.0f} grasps/s per core (CPU), {n / w_fast:.0f}/s wall; "
          f"the kernel alone (screen_two): {n / c_kernel:.0f}/s per core")
    print(f"speed-up: {c_ref / c_fast:.1f}x (CPU), {w_ref / w_fast:.1f}x (wall)")

    ok = [(a, b) for a, b in zip(ref, fast) if a["status"] == "scored"]
    same_contacts = sum(np.allclose(a["contact_normals"], b["contact_normals"], atol=1e-12)
                        and np.allclose(a["contact_positions"], b["contact_positions"], atol=1e-9)
                        for a, b in ok)
    print(f"contacts: {same_contacts}/{len(ok)} candidates screened at the contacts the oracle path snaps to")
    verdict = sum(a["force_closure"] == b["force_closure"] for a, b in ok)
    print(f"agreement on {len(ok)} grasps: verdict {verdict}/{len(ok)}")
    for key, rel in (("zeta0", 1e-7), ("quality_normalized", 1e-7), ("mu_min", 2e-4)):
        pairs = [(a[key], b[key]) for a, b in ok if a["force_closure"] and a[key] is not None]
        if key == "mu_min":
            pairs = [(x, y) for a, b in ok for x, y in [(a[key], b[key])] if x is not None]
        same = [abs(y - x) <= rel * max(1.0 if key != "mu_min" else 0.0, abs(x))
                or (np.isinf(x) and np.isinf(y)) for x, y in pairs]
        d = [abs(y - x) / max(abs(x), 1e-300) for x, y in pairs if np.isfinite(x) and np.isfinite(y)]
        higher = sum(y > x for (x, y), s in zip(pairs, same) if not s)
        print(f"  {key}: {sum(same)}/{len(pairs)} equal to {rel:g} (relative); of the others "
              f"{higher} higher (a better twist than the oracle's ascent); largest relative "
              f"difference {max(d) if d else 0:.2e}" + (" (force-closure grasps)"
                                                          if key != "mu_min" else ""))
    if rho is not None:
        print(f"rho^S with its proof (score_problem, certify_time 2 s) on {rho['n']} force-closure "
              f"grasps ({rho['proven']} with a proven lower end): median {rho['cpu']:.3f} s CPU, "
              f"{rho['wall']:.3f} s wall per grasp (90th percentile {rho['cpu_p90']:.3f} s CPU)")
    if side is not None:
        print("\nside by side, each tree in fresh subprocesses on the same candidates (the "
              f"screening: best of {args.rounds} alternating rounds of {args.reps} passes; "
              "grasps per CPU second):")
        for name, f in side.items():
            line = (f"  {name}: screen_fast {f['fast']:.0f}/s, kernel (screen_two) "
                    f"{f['kernel']:.0f}/s")
            for key, what in (("rho", "rho^S with its proof"),
                              ("rho_bracket", "the same, rho_method='bracket'")):
                if key in f:
                    r = f[key]
                    line += (f";\n    {what}: median {r['cpu']:.3f} s CPU per grasp with zeta0 "
                             f"and mu_min, {r.get('rho_part', np.nan):.3f} s wall of rho_s "
                             f"and its proof alone (90th percentile {r['cpu_p90']:.3f} s CPU) on "
                             f"{r['n']} force-closure grasps, {r['positive']} with a proven "
                             "radius > 0")
            print(line)
        for name, f in side.items():
            if "rho_bracket" not in f:
                continue
            ra = {r[0]: r for r in f["rho_bracket"]["rows"]}
            rl = {r[0]: r for r in f["rho"]["rows"]}
            both = sorted(set(ra) & set(rl))
            closed = [g for g in both if ra[g][3] and ra[g][2] and
                      ra[g][3] / ra[g][2] <= 1.0100001]
            above = sum((ra[g][2] or 0) > (rl[g][3] or np.inf) * (1 + 1e-9) for g in both)
            rel = [ra[g][2] / rl[g][2] for g in both if ra[g][2] and rl[g][2]]
            wid = [ra[g][3] / ra[g][2] for g in both if ra[g][2] and ra[g][3]]
            print(f"  {name}, 'bracket' against 'local' on {len(both)} grasps: {len(closed)} "
                  f"closed by the proof and the witness (upper / proven <= 1.01); its proven "
                  f"radius / the local route's, median {np.median(rel) if rel else np.nan:.4f} "
                  f"(min {min(rel) if rel else np.nan:.4f}); upper / proven median "
                  f"{np.median(wid) if wid else np.nan:.4f}; proven radius above the local "
                  f"route's verified witness: {above}")
        a, b = side.values()
        print(f"  this tree / that: screen_fast {a['fast'] / b['fast']:.2f}x, kernel "
              f"{a['kernel'] / b['kernel']:.2f}x" + (
                  f", rho^S with its proof {b['rho']['cpu'] / a['rho']['cpu']:.2f}x faster "
                  "(median)" if "rho" in a else ""))
        if "rho" in a:
            ra = {r[0]: r for r in a["rho"]["rows"]}
            rb = {r[0]: r for r in b["rho"]["rows"]}
            both = sorted(set(ra) & set(rb))

            def same(x, y):
                return x == y or (x is not None and y is not None
                                  and abs(x - y) <= 1e-9 * max(abs(x), abs(y), 1e-300))
            for k, name in ((1, "rho_s"), (3, "rho_s_upper_certified"), (2, "rho_s_certified")):
                eq = sum(same(ra[g][k], rb[g][k]) for g in both)
                up = sum((ra[g][k] or 0) > (rb[g][k] or 0) and not same(ra[g][k], rb[g][k])
                         for g in both)
                print(f"  {name}: {eq}/{len(both)} grasps equal (1e-9 relative), {up} higher "
                      "in this tree")
            ratio = [ra[g][2] / ra[g][1] for g in both if ra[g][2] and ra[g][1]]
            ratio_b = [rb[g][2] / rb[g][1] for g in both if rb[g][2] and rb[g][1]]
            print(f"  proven radius / rho_s, median over the grasps with one: this tree "
                  f"{np.median(ratio) if ratio else np.nan:.4f} ({len(ratio)}), that "
                  f"{np.median(ratio_b) if ratio_b else np.nan:.4f} ({len(ratio_b)})")


if __name__ == "__main__":
    main()
