"""`conegrasp plan` against random antipodal sampling, at equal wall time (proven ρ^S).

For each generated object (millimetres, the ``franka-mm`` hand, SFCe pads, μ = 0.5):

* **plan**: :func:`conegrasp.plan.plan` with ``--time-limit T`` (workers = 0), its best
  ``plan_score`` (the proven lower end ``rho_s_certified``);
* **random antipodal**: the planner's own candidate sampler (friction-cone pairs, the hand
  collision-checked, the pads re-closed; the same seed), but candidates taken in random order
  without the screening or the refinement, each scored for ρ^S with the same proof budget,
  until the same wall time T has passed; its best ``rho_s_certified``.

Both are reported absolute (mm) and relative to the grasp's size (``rho_s_rel`` = ρ / L, L half
the pads' distance). This compares the planner's choice (screening by the fixed-contact quality,
the refinement) against the same scorer on unselected samples; it is not the Dex-Net
robust-Ferrari–Canny baseline of issue 27 (not built yet).

    python experiments/plan_vs_sampling.py [--time 30] [--out experiments/out/plan_vs_sampling.json]
    python experiments/plan_vs_sampling.py --correlation 20   # does the screening predict rho^S?
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

from conegrasp.plan import CERTIFY_TIME, PlanOptions, load_plan_object, plan, score_candidates
from conegrasp.plan_candidates import antipodal_candidates
from conegrasp.batch import DEFAULT_RHO_CAP_REL
from conegrasp.gripper import get_gripper, torsional_friction


def objects(directory: Path) -> dict:
    rng = np.random.default_rng(0)
    out = {}
    out["box"] = trimesh.creation.box(extents=[40, 30, 60])
    out["cylinder-24"] = trimesh.creation.cylinder(radius=15, height=60, sections=24)
    out["cone-24"] = trimesh.creation.cone(radius=20, height=50, sections=24)
    out["capsule"] = trimesh.creation.capsule(height=40, radius=12, count=[24, 24])
    s = trimesh.creation.icosphere(subdivisions=3, radius=25)
    s.vertices *= (1 + 0.01 * rng.standard_normal((len(s.vertices), 1)))   # a "scanned" sphere
    out["noisy-sphere"] = s
    paths = {}
    for name, m in out.items():
        p = directory / f"{name}.stl"
        m.export(p)
        paths[name] = p
    return paths


def random_antipodal(path: Path, T: float, seed: int) -> dict:
    """Best proven ρ^S of random candidates scored until T seconds."""
    t0 = time.perf_counter()
    grip = get_gripper("franka-mm")
    obj = load_plan_object(path, units="mm")
    mu = 0.5
    opts = PlanOptions("parallel-jaw", grip, None, "SFCe", mu, torsional_friction(mu, grip.pad_radius),
                       1, 200, T, seed, 0, 0.0, 0.0, CERTIFY_TIME, 0)
    rng = np.random.default_rng(seed)
    cands = antipodal_candidates(obj, opts, rng, t0 + 0.25 * T, {})
    order = rng.permutation(len(cands))
    base = {"object": obj.spec, "units": obj.units, "contact": "SFCe", "mu": mu,
            "mu_s": opts.mu_s, "rho_cap": DEFAULT_RHO_CAP_REL * obj.diag,
            "rho_start": 0.01 * obj.diag, "scores": ["zeta0", "mu_min", "rho_s"],
            "certify_time": CERTIFY_TIME}
    best, best_rel, scored = 0.0, 0.0, 0
    for k in order:
        if time.perf_counter() - t0 >= T:
            break
        cands[k]["id"] = int(k)
        row, = score_candidates({**base, "cands": [cands[k]]})
        scored += 1
        if row["status"] == "scored" and row["rho_s_certified"]:
            if row["rho_s_certified"] > best:
                best, best_rel = row["rho_s_certified"], row["rho_s_certified"] / row["quality_length"]
    return {"best": best, "best_rel": best_rel, "scored": scored, "candidates": len(cands),
            "time": time.perf_counter() - t0}


def screening_correlation(path: Path, k: int, seed: int) -> dict:
    """Spearman correlation of ``screen_score`` with the proven ρ^S over k random force-closure
    candidates (how well the screening predicts what the proof then finds)."""
    from scipy.stats import spearmanr

    grip = get_gripper("franka-mm")
    obj = load_plan_object(path, units="mm")
    mu = 0.5
    opts = PlanOptions("parallel-jaw", grip, None, "SFCe", mu, torsional_friction(mu, grip.pad_radius),
                       1, 4 * k, 1e9, seed, 0, 0.02 * obj.diag, 0.0, CERTIFY_TIME, 0)
    rng = np.random.default_rng(seed + 1)
    cands = antipodal_candidates(obj, opts, rng, time.perf_counter() + 60, {})
    base = {"object": obj.spec, "units": obj.units, "contact": "SFCe", "mu": mu,
            "mu_s": opts.mu_s, "rho_cap": DEFAULT_RHO_CAP_REL * obj.diag,
            "rho_start": 0.01 * obj.diag, "certify_time": CERTIFY_TIME}
    xs, ys = [], []
    for j in rng.permutation(len(cands)):
        if len(xs) >= k:
            break
        cands[j]["id"] = int(j)
        row, = score_candidates({**base, "cands": [cands[j]], "scores": ["zeta0", "rho_s"]})
        if row["status"] == "scored" and row["force_closure"] and row["rho_s_certified"] is not None:
            xs.append(row["screen_score"])
            ys.append(row["rho_s_certified"])
    rho = spearmanr(xs, ys).statistic if len(xs) > 2 else float("nan")
    return {"n": len(xs), "spearman": float(rho)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time", type=float, default=30.0, help="seconds per object and method")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="experiments/out/plan_vs_sampling.json")
    ap.add_argument("--correlation", type=int, default=0, metavar="K",
                    help="instead: the Spearman correlation of screen_score with the proven rho^S "
                         "over K random force-closure candidates per object")
    args = ap.parse_args(argv)
    if args.correlation:
        with tempfile.TemporaryDirectory() as d:
            print("| object | candidates | Spearman(screen_score, proven rho^S) |\n|---|---|---|")
            for name, path in objects(Path(d)).items():
                c = screening_correlation(path, args.correlation, args.seed)
                print(f"| {name} | {c['n']} | {c['spearman']:.2f} |", flush=True)
        return
    results = []
    with tempfile.TemporaryDirectory() as d:
        for name, path in objects(Path(d)).items():
            t = time.perf_counter()
            res = plan(path, None, gripper="franka-mm", mu=0.5, n=5, time_limit=args.time,
                       seed=args.seed, progress=False)
            top = res.rows[0]
            p = {"best": top["plan_score"], "source": top["plan_score_source"],
                 "best_rel": top["plan_score"] / top["quality_length"],
                 "time": time.perf_counter() - t, "candidates": res.candidates,
                 "rho_scored": res.rho_scored, "refined_steps": res.refined_steps,
                 "stage": top["stage"]}
            b = random_antipodal(path, args.time, args.seed)
            results.append({"object": name, "plan": p, "random": b})
            print(f"{name}: plan {p['best']:.4g} mm (rel {p['best_rel']:.3f}, {p['source']}, "
                  f"{p['stage']}, {p['time']:.0f} s) vs random {b['best']:.4g} mm "
                  f"(rel {b['best_rel']:.3f}, {b['scored']} scored, {b['time']:.0f} s)", flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"time": args.time, "seed": args.seed, "results": results}, indent=1))
    print("\n| object | plan: proven ρ^S (mm) | ρ/L | random antipodal: proven ρ^S (mm) | ρ/L | ratio |")
    print("|---|---|---|---|---|---|")
    for r in results:
        p, b = r["plan"], r["random"]
        ratio = p["best"] / b["best"] if b["best"] > 0 else float("inf")
        print(f"| {r['object']} | {p['best']:.4g} | {p['best_rel']:.3f} | {b['best']:.4g} | "
              f"{b['best_rel']:.3f} | {ratio:.2f} |")


if __name__ == "__main__":
    main()
