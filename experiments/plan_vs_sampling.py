"""`conegrasp plan` against Dex-Net-style antipodal sampling, at equal wall time (issue 27, item 4).

For each generated object (millimetres, the ``franka-mm`` hand, SFCe pads, μ = 0.5: a box, a
cylinder, a cone, a mug with a handle, a scanned-looking noisy box), each method gets the same
wall time T on one core:

* **plan**: :func:`conegrasp.plan.plan` with ``time_limit = T`` and ``objective="relative"``
  (``--objective``); its best grasp's proven lower end ``rho_s_certified`` over its L (half
  the pads' distance);
* **Dex-Net robust Ferrari–Canny**: antipodal samples (the planner's own sampler: friction-cone
  pairs, the hand collision-checked, the pads closed), each scored by the mean of a qhull
  Ferrari–Canny L1 quality with 8-edge linearised cones and soft-finger torsion over
  :data:`PERTURBATIONS` random perturbations of the contacts (σ = :data:`SIGMA_REL` × the
  object's diagonal, re-projected on the surface), as Dex-Net computes its robust quality;
  sampling and scoring until T. Its best sample by that score is then proven once (ρ^S with
  the proof, outside the budget: the judge's cost), and that proven ρ^S/L is reported;
* **sampling + conegrasp ρ^S**: the same kind of samples, each scored by ρ^S with its proof
  (the planner's scorer) until T; the best proven ρ^S/L.

Every method's ρ^S searches have the planner's ρ^U cap (none beyond each grasp's regular radius,
``PlanOptions.rho_upper``; until 2026-12-21 all three used the batch's 0.1 × the diagonal).

Printed: a table of the proven ρ^S/L and the ratios; plots of the best-so-far against time
(``--plots DIR``; the plan run as one point at its end).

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
from conegrasp.errors import InputError
from conegrasp.gripper import get_gripper, torsional_friction

PLAN_RHO_CAP = float("inf") if PlanOptions().rho_upper is None else PlanOptions().rho_upper
"""The ρ^U cap of every method's ρ^S: the planner's default."""


PERTURBATIONS = 10
"""Random perturbations of the contacts per robust Ferrari–Canny score."""

SIGMA_REL = 0.01
"""Standard deviation of a contact's perturbation, × the object's diagonal."""

CONE_EDGES = 8
"""Edges of the linearised friction cones of the Ferrari–Canny quality."""

NOISE = 0.08
"""The noisy box's vertex noise (mm, along the vertex normals; 3 mm edges). At 0.3 mm no
antipodal pair of its faces closes with μ = 0.5 (the planner and the oracle agree: μ_min
0.64–1.1 on every candidate)."""


def mug() -> "trimesh.Trimesh":
    """A mug: a cylinder with a closed-off bore and a handle (a torus arc's boolean union)."""
    body = trimesh.creation.cylinder(radius=20, height=50, sections=48)
    handle = trimesh.creation.torus(major_radius=12, minor_radius=3.5, major_sections=32,
                                    minor_sections=12)
    handle.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    handle.apply_translation([22, 0, 0])
    try:
        m = trimesh.boolean.union([body, handle], engine="manifold")
    except Exception:  # no boolean engine: the body alone
        m = body
    return m


def noisy_box(rng) -> "trimesh.Trimesh":
    """A scanned-looking box: subdivided, every vertex moved by noise along its normal."""
    m = trimesh.creation.box(extents=[45, 30, 55])
    for _ in range(4):
        m = m.subdivide()
    m.vertices += NOISE * rng.standard_normal((len(m.vertices), 1)) * m.vertex_normals
    return m


def objects(directory: Path) -> dict:
    rng = np.random.default_rng(0)
    out = {}
    out["box"] = trimesh.creation.box(extents=[40, 30, 60])
    out["cylinder-32"] = trimesh.creation.cylinder(radius=15, height=60, sections=32)
    out["cone-32"] = trimesh.creation.cone(radius=20, height=50, sections=32)
    out["mug"] = mug()
    out["noisy-box"] = noisy_box(rng)
    paths = {}
    for name, m in out.items():
        p = directory / f"{name}.stl"
        m.export(p)
        paths[name] = p
    return paths


def ferrari_canny(P, N, mu: float, mu_s, L: float) -> float:
    """The qhull Ferrari–Canny L1 quality of two contacts with ``CONE_EDGES``-edge linearised
    cones and soft-finger torsion (the wrenches ±μ_s n), torques over L (Dex-Net's
    ``ferrari_canny_L1`` with soft fingers): the distance from the origin to the hull's
    nearest facet, 0 when the origin is not inside."""
    from scipy.spatial import ConvexHull, QhullError

    W = []
    for p, n, ms in zip(P, N, mu_s):
        h = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
        e1 = np.cross(n, h)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
        for t in 2 * np.pi * np.arange(CONE_EDGES) / CONE_EDGES:
            f = n + mu * (np.cos(t) * e1 + np.sin(t) * e2)
            W.append(np.concatenate([f, np.cross(p, f) / L]))
        for sgn in (1.0, -1.0):
            W.append(np.concatenate([n, (np.cross(p, n) + sgn * ms * n) / L]))
    W = np.array(W)
    try:
        hull = ConvexHull(W)
    except (QhullError, ValueError):
        return 0.0
    d = -hull.equations[:, -1]           # facets n·x + c = 0 with outward n: distance −c
    return float(d.min()) if np.all(d > 0) else 0.0


def robust_ferrari_canny(surface, P, N, mu, mu_s, diag, rng) -> float:
    """Mean Ferrari–Canny over ``PERTURBATIONS`` perturbed contact placements (each contact
    moved by Gaussian noise and snapped back onto the surface, its normal taken there)."""
    c = P.mean(axis=0)
    L = float(np.max(np.linalg.norm(P - c, axis=1)))
    q = []
    for _ in range(PERTURBATIONS):
        Pp, Np = [], []
        for p in P:
            pt, n, _, _ = surface.closest_face(p + SIGMA_REL * diag * rng.standard_normal(3))
            Pp.append(pt)
            Np.append(n)
        q.append(ferrari_canny(np.array(Pp) - c, np.array(Np), mu, mu_s, L))
    return float(np.mean(q))


def _stream(obj, opts, rng, t_end, batch=8):
    """Antipodal samples in small batches until t_end (the planner's sampler)."""
    seen = 0
    while time.perf_counter() < t_end:
        cs = antipodal_candidates(obj, opts, rng, t_end, {})
        for c in cs:
            c["id"] = seen
            seen += 1
            yield c


def sampling_baselines(path: Path, T: float, seed: int) -> dict:
    """The two sampling baselines, T seconds each (module docstring)."""
    from conegrasp.plan import round_mu_s

    grip = get_gripper("franka-mm")
    obj = load_plan_object(path, units="mm")
    mu = 0.5
    mus = torsional_friction(mu, grip.pad_radius)
    opts = PlanOptions(gripper=grip, mu=mu, mu_s=mus, n=1, n_candidates=8, spread=0.0)
    base = {"object": obj.spec, "units": obj.units, "contact": "SFCe", "mu": mu,
            "mu_s": mus, "rho_cap": PLAN_RHO_CAP,
            "rho_start": 0.01 * obj.diag, "scores": ["zeta0", "mu_min", "rho_s"],
            "certify_time": CERTIFY_TIME, "rho_method": PlanOptions().rho_method}

    def proven(cand):
        row, = score_candidates({**base, "cands": [cand]})
        ok = row["status"] == "scored" and row["rho_s_certified"]
        return (row["rho_s_certified"] / row["quality_length"]) if ok else 0.0

    # Dex-Net: robust Ferrari–Canny
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    best, best_c, curve, n_fc = -1.0, None, [], 0
    for cand in _stream(obj, opts, rng, t0 + T):
        if time.perf_counter() - t0 >= T:
            break
        P = np.array(cand["positions"])
        N = np.array([obj.surface.normal_at(p, f) for p, f in zip(P, cand["faces"])])
        ms = [round_mu_s(mus * t) for t in cand["torsion_scale"]]
        q = robust_ferrari_canny(obj.surface, P, N, mu, ms, obj.diag, rng)
        n_fc += 1
        if q > best:
            best, best_c = q, cand
            curve.append((time.perf_counter() - t0, q))
    dex = {"robust_fc": best, "scored": n_fc, "curve_fc": curve,
           "best_rel": proven(best_c) if best_c is not None else 0.0}
    # the same samples scored by conegrasp's proven rho^S
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    best, curve, n = 0.0, [], 0
    for cand in _stream(obj, opts, rng, t0 + T):
        if time.perf_counter() - t0 >= T:
            break
        r = proven(cand)
        n += 1
        if r > best:
            best = r
            curve.append((time.perf_counter() - t0, r))
    rho = {"best_rel": best, "scored": n, "curve": curve}
    return {"dexnet": dex, "rho": rho}


def screening_correlation(path: Path, k: int, seed: int) -> dict:
    """Spearman correlation of ``screen_score`` with the proven ρ^S over k random force-closure
    candidates (how well the screening predicts what the proof then finds)."""
    from scipy.stats import spearmanr

    grip = get_gripper("franka-mm")
    obj = load_plan_object(path, units="mm")
    mu = 0.5
    opts = PlanOptions(gripper=grip, mu=mu, mu_s=torsional_friction(mu, grip.pad_radius), n=1,
                       n_candidates=4 * k, spread=0.02 * obj.diag)
    rng = np.random.default_rng(seed + 1)
    cands = antipodal_candidates(obj, opts, rng, time.perf_counter() + 60, {})
    base = {"object": obj.spec, "units": obj.units, "contact": "SFCe", "mu": mu,
            "mu_s": opts.mu_s, "rho_cap": PLAN_RHO_CAP,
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
    ap.add_argument("--plots", default=None, metavar="DIR", help="best-so-far plots into DIR")
    ap.add_argument("--objects", default=None, help="comma-separated subset of the objects")
    ap.add_argument("--objective", default="relative", choices=("absolute", "relative"),
                    help="the planner's objective (the comparison's measure is rho^S/L)")
    ap.add_argument("--candidates", type=int, default=1000,
                    help="the planner's n_candidates (at most; its phase's share of the time "
                         "usually ends generation first)")
    ap.add_argument("--no-fill", action="store_true",
                    help="the planner stops when its phases are done (fill_time=False)")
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
            if args.objects and name not in args.objects.split(","):
                continue
            t = time.perf_counter()
            try:
                res = plan(path, None, gripper="franka-mm", mu=0.5, n=5, time_limit=args.time,
                           seed=args.seed, progress=False, objective=args.objective,
                           fill_time=not args.no_fill, n_candidates=args.candidates)
            except InputError as exc:   # no grasp found
                print(f"{name}: plan: {exc}")
                p = {"best": 0.0, "best_rel": 0.0, "time": time.perf_counter() - t,
                     "candidates": 0, "rho_scored": 0, "refined_steps": 0, "stage": "none"}
            else:
                top = res.rows[0]
                ps = ((top["rho_s_certified"] or 0.0) if top["plan_score_source"] == "proven"
                      else 0.0)
                p = {"best": ps, "best_rel": ps / top["quality_length"],
                     "time": time.perf_counter() - t, "candidates": res.candidates,
                     "rho_scored": res.rho_scored, "refined_steps": res.refined_steps,
                     "stage": top["stage"]}
            b = sampling_baselines(path, args.time, args.seed)
            results.append({"object": name, "plan": p, **b})
            print(f"{name}: plan {p['best_rel']:.3f} ({p['stage']}, {p['candidates']} candidates,"
                  f" {p['rho_scored']} proven, {p['time']:.0f} s); Dex-Net robust FC "
                  f"{b['dexnet']['best_rel']:.3f} ({b['dexnet']['scored']} sampled); sampling + "
                  f"rho^S {b['rho']['best_rel']:.3f} ({b['rho']['scored']} proven)", flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"time": args.time, "seed": args.seed, "results": results}, indent=1))
    print(f"\nproven rho^S / L of the best grasp, {args.time:g} s per object and method "
          "(franka-mm, SFCe, mu = 0.5)\n")
    print("| object | plan | Dex-Net robust FC | sampling + ρ^S | plan / Dex-Net | plan / sampling |")
    print("|---|---|---|---|---|---|")
    wins = 0
    for r in results:
        p, x, y = r["plan"]["best_rel"], r["dexnet"]["best_rel"], r["rho"]["best_rel"]
        r1 = p / x if x > 0 else float("inf")
        r2 = p / y if y > 0 else float("inf")
        wins += min(r1, r2) >= 1.3
        print(f"| {r['object']} | {p:.3f} | {x:.3f} | {y:.3f} | {r1:.2f} | {r2:.2f} |")
    print(f"\nplan >= 1.3x both baselines on {wins} of {len(results)} objects")
    if args.plots:
        plot_curves(results, Path(args.plots), args.time)


def plot_curves(results, folder: Path, T: float) -> None:
    """Best-so-far against time: the ρ^S sampler's proven ρ^S/L, the Dex-Net sampler's robust
    Ferrari–Canny (its own axis) and the plan run's proven ρ^S/L at its end."""
    from conegrasp.report.plots import new_figure

    folder.mkdir(parents=True, exist_ok=True)
    for r in results:
        fig, ax = new_figure((6, 3.6))
        c = np.array(r["rho"]["curve"] or [(0.0, 0.0)])
        ax.step(np.r_[c[:, 0], T], np.r_[c[:, 1], c[-1, 1]], where="post",
                label="sampling + ρ^S (proven ρ^S/L)")
        ax.plot([r["plan"]["time"]], [r["plan"]["best_rel"]], "o", label="plan (proven ρ^S/L)")
        ax.axhline(r["dexnet"]["best_rel"], ls="--", color="gray",
                   label="Dex-Net best by robust FC (its proven ρ^S/L)")
        ax2 = ax.twinx()
        f = np.array(r["dexnet"]["curve_fc"] or [(0.0, 0.0)])
        ax2.step(np.r_[f[:, 0], T], np.r_[f[:, 1], f[-1, 1]], where="post", color="tab:red",
                 alpha=0.6, label="Dex-Net robust FC (right axis)")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("best proven ρ^S / L")
        ax2.set_ylabel("best robust Ferrari–Canny")
        ax.set_title(r["object"])
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, fontsize=6, loc="lower right")
        fig.tight_layout()
        fig.savefig(folder / f"plan_vs_sampling_{r['object']}.png", dpi=120)


if __name__ == "__main__":
    main()
