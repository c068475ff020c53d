"""How ζ*(0), μ_min and ρ^S rank parallel-jaw grasps (issue 11, item 6).

Objects: a synthetic set made with trimesh primitives, in metres (box,
cylinder, capsule, ellipsoid). Poses: :func:`conegrasp.gripper.antipodal_poses`
(an antipodal sampler: closing axis within 20° of the normal at a surface
point), Franka preset, SFCe pads with μ = 0.5. Scores come from
:func:`conegrasp.batch` (one row per grasp).

Label (a proxy, defined here, not a physics simulation)
    *pose-robust closure*: the hand pose is perturbed K = 16 times (translation
    N(0, σ_t = 2 mm) per axis, rotation by a random axis-angle with angle
    N(0, σ_θ = 3°)), the fingers are closed again on the mesh (ray casting, as
    in the batch) and the certified fixed-contact oracle tests force-closure at
    μ = 0.5. Label 1 when at least 90 % of the perturbed closings are
    force-closure. It shares the contact model with the scores (it is *not*
    an independent success measure such as ACRONYM's simulated shake); it
    asks which score best predicts robustness to the gripper's own pose error.

Outputs (``--out``, default experiments/out): ``rank_scores.csv`` (one row per
grasp), ``rank_scores.md`` (Spearman correlations between the scores, ROC AUC
of each against the label, per object and overall), ``rank_scores_scatter.png``
and ``rank_scores_roc.png``.

Usage: python experiments/rank_scores.py [--n 40] [--no-rho] [--workers 0] [--seed 0]
"""

from __future__ import annotations

import argparse
import csv
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # this checkout's conegrasp

MU = 0.5
K_PERTURB = 16
SIGMA_T = 0.002
SIGMA_DEG = 3.0
ROBUST_FRACTION = 0.9


def objects():
    import trimesh

    box = trimesh.creation.box(extents=(0.05, 0.04, 0.08))
    cyl = trimesh.creation.cylinder(radius=0.025, height=0.08, sections=32)
    cap = trimesh.creation.capsule(height=0.05, radius=0.02, count=[24, 24])
    ell = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    ell.apply_scale([0.03, 0.022, 0.04])
    return {"box": box, "cylinder": cyl, "capsule": cap, "ellipsoid": ell}


def robust_label(mesh, pose, rng) -> float:
    """Fraction of K perturbed closings that are certified force-closure at μ = MU."""
    from scipy.spatial.transform import Rotation

    from conegrasp.cones.models import Contact
    from conegrasp.grasp import Grasp
    from conegrasp.gripper import PRESETS, close_fingers, torsional_friction
    from conegrasp.oracle import Oracle

    g = PRESETS["franka"]
    mu_s = torsional_friction(MU, g.pad_radius)
    Ts = []
    for _ in range(K_PERTURB):
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        R = Rotation.from_rotvec(axis * math.radians(SIGMA_DEG) * rng.standard_normal()).as_matrix()
        T = pose.copy()
        # rotate about the pad midpoint, then shift
        c = pose[:3, 3] + g.depth * pose[:3, 2]
        T[:3, :3] = R @ pose[:3, :3]
        T[:3, 3] = c + rng.normal(0, SIGMA_T, 3) - g.depth * T[:3, 2]
        Ts.append(T)
    oracle = Oracle(value=False)
    ok = 0
    for jc in close_fingers(g, mesh, np.array(Ts)):
        if jc.miss is not None:
            continue
        grasp = Grasp(tuple(Contact("SFCe", jc.positions[i], jc.normals[i], MU, mu_s) for i in range(2)))
        ok += oracle.test(grasp, 1.0).force_closure is True
    return ok / K_PERTURB


def auc(score, label) -> float:
    """ROC AUC (Mann–Whitney, ties counted half): P(score of a positive > score of a negative)."""
    s, y = np.asarray(score, float), np.asarray(label, bool)
    pos, neg = s[y], s[~y]
    if len(pos) == 0 or len(neg) == 0:
        return math.nan
    greater = (pos[:, None] > neg[None, :]).sum()
    ties = (pos[:, None] == neg[None, :]).sum()
    return float((greater + 0.5 * ties) / (len(pos) * len(neg)))


def roc(score, label):
    s, y = np.asarray(score, float), np.asarray(label, bool)
    order = np.argsort(-s, kind="stable")
    y = y[order]
    tpr = np.concatenate([[0], np.cumsum(y) / max(1, y.sum())])
    fpr = np.concatenate([[0], np.cumsum(~y) / max(1, (~y).sum())])
    return fpr, tpr


def spearman(a, b) -> float:
    from scipy.stats import spearmanr

    a, b = np.asarray(a, float), np.asarray(b, float)
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 3:
        return math.nan
    return float(spearmanr(a[ok], b[ok]).statistic)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=40, help="poses per object")
    ap.add_argument("--no-rho", action="store_true", help="skip rho^S (fast)")
    ap.add_argument("--workers", type=int, default=0, help="batch workers (0: in process)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "out"))
    args = ap.parse_args(argv)
    import h5py
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import conegrasp as cg
    from conegrasp.gripper import PRESETS, antipodal_poses

    outdir = Path(args.out)
    outdir.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="cg-rank-"))
    rng = np.random.default_rng(args.seed)
    scores = "zeta0,mu_min" + ("" if args.no_rho else ",rho_s")
    table = []
    t0 = time.perf_counter()
    for name, mesh in objects().items():
        mesh.export(work / f"{name}.obj")
        poses = antipodal_poses(mesh, args.n, PRESETS["franka"], rng=rng)
        label = np.array([robust_label(mesh, T, rng) for T in poses])
        h5 = work / f"{name}.h5"
        with h5py.File(h5, "w") as f:
            f["grasps/transforms"] = poses
            f["grasps/qualities/robust_fraction"] = label
            f["object/file"] = f"{name}.obj"
            f["object/scale"] = 1.0
            f["object/friction"] = MU
        res = cg.batch(h5, work / f"{name}.parquet", scores=scores, workers=args.workers,
                       progress=False)
        rows = cg.read_results(work / f"{name}.parquet").to_pylist()
        print(f"{name}: {len(rows)} grasps, {res.misses} misses, {res.errors} errors, "
              f"{res.time:.1f} s", file=sys.stderr)
        for r in rows:
            if r["status"] != "scored":
                continue
            table.append({"object": name, "grasp": r["grasp"], "zeta0": r["zeta0"],
                          "mu_min": r["mu_min"], "rho_s": r["rho_s"],
                          "rho_s_upper_certified": r["rho_s_upper_certified"],
                          "robust_fraction": r["robust_fraction"],
                          "label": int(r["robust_fraction"] >= ROBUST_FRACTION)})
    shutil.rmtree(work, ignore_errors=True)
    elapsed = time.perf_counter() - t0
    with open(outdir / "rank_scores.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(table[0]))
        w.writeheader()
        w.writerows(table)

    # higher = better for every score
    keys = [("-zeta0", lambda r: -r["zeta0"]), ("-mu_min", lambda r: -r["mu_min"])]
    if not args.no_rho:
        keys.append(("rho_s", lambda r: r["rho_s"]))
    lines = ["# How zeta*(0), mu_min and rho^S rank grasps", "",
             f"{len(table)} scored grasps ({args.n} antipodal-sampled poses per object, Franka preset, "
             f"SFCe, mu = {MU}); label = pose-robust closure (>= {ROBUST_FRACTION:.0%} of {K_PERTURB} "
             f"closings under pose noise sigma_t = {SIGMA_T * 1e3:g} mm, sigma_theta = {SIGMA_DEG:g} deg "
             "certified force-closure; a proxy sharing the contact model, see the script). "
             f"Run time {elapsed:.0f} s.", "",
             "## Spearman rank correlation between the scores (all objects)", "",
             "| | " + " | ".join(k for k, _ in keys) + " |", "|---|" + "---|" * len(keys)]
    for ka, fa in keys:
        lines.append(f"| {ka} | " + " | ".join(
            f"{spearman([fa(r) for r in table], [fb(r) for r in table]):.3f}" for _, fb in keys) + " |")
    lines += ["", "## ROC AUC against the label", "",
              "| object | grasps | positives | " + " | ".join(k for k, _ in keys) + " |",
              "|---|---|---|" + "---|" * len(keys)]
    groups = [(o, [r for r in table if r["object"] == o]) for o in dict.fromkeys(r["object"] for r in table)]
    groups.append(("all", table))
    for o, rows in groups:
        y = [r["label"] for r in rows]
        lines.append(f"| {o} | {len(rows)} | {sum(y)} | " + " | ".join(
            f"{auc([f(r) for r in rows], y):.3f}" for _, f in keys) + " |")
    (outdir / "rank_scores.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))

    y = np.array([r["label"] for r in table], bool)
    raw = [("zeta0", "linear"), ("mu_min", "log")] + ([] if args.no_rho else [("rho_s", "log")])
    pairs = [(0, 1)] if len(raw) == 2 else [(0, 1), (0, 2), (1, 2)]
    fig, axes = plt.subplots(1, len(pairs), figsize=(4.4 * len(pairs), 3.8), squeeze=False)
    for ax, (i, j) in zip(axes[0], pairs):
        a = np.array([r[raw[i][0]] for r in table], float)
        b = np.array([r[raw[j][0]] for r in table], float)
        for mask, col, lab in ((~y, "tab:red", "label 0"), (y, "tab:green", "label 1")):
            ax.scatter(a[mask], b[mask], s=10, c=col, label=lab)
        ax.set_xlabel(raw[i][0]); ax.set_ylabel(raw[j][0])
        ax.set_xscale(raw[i][1] if raw[i][1] == "linear" else "symlog", **({} if raw[i][1] == "linear" else {"linthresh": 1e-4}))
        ax.set_yscale("symlog", linthresh=1e-4) if raw[j][1] == "log" else None
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(outdir / "rank_scores_scatter.png", dpi=120)
    fig, ax = plt.subplots(figsize=(4.5, 4.2))
    for k, f in keys:
        s = [f(r) for r in table]
        fpr, tpr = roc(s, y)
        ax.plot(fpr, tpr, label=f"{k} (AUC {auc(s, y):.2f})")
    ax.plot([0, 1], [0, 1], "k:", lw=0.8)
    ax.set_xlabel("false positive rate"); ax.set_ylabel("true positive rate")
    ax.set_title("pose-robust closure label")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(outdir / "rank_scores_roc.png", dpi=120)


if __name__ == "__main__":
    main()
