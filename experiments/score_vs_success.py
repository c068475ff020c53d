"""What the batch's scores predict: ROC AUC against physics labels from MuJoCo (issue 24, item 4).

Objects (metres, trimesh primitives; MuJoCo collides a mesh by its convex hull, so the one
non-convex object is built of convex pieces): a box, a cylinder, a cone of half-angle 30°
(sitting on its base), a capsule, an ellipsoid, the box ten times as dense ("heavy box") and a
mug (wall of 24 sectors, bottom, a handle of three bars; :func:`mug_pieces`). Poses (Franka
preset): half from :func:`conegrasp.gripper.antipodal_poses` (closing
axis within ``--max-angle`` of the normal at a surface point), half from :func:`random_poses`
(a random closing axis through a random point of the object's box: faces, edges, rims, slips);
for the cone a third of them are replaced by pinches across its base rim (:func:`rim_poses`).

Label (a physics engine, not the package's contact model)
    MuJoCo (``pip install mujoco``; an experiments-only dependency). A Panda-like hand: a
    kinematic (mocap) palm at the grasp pose with two fingers on slide joints along its x axis,
    coupled by a joint equality as the Franka hand's fingers are geared together (independent
    fingers let a load along the closing axis carry the object and both fingers along it),
    each ending in a disc pad (radius 8 mm, the ``franka`` preset's a) with friction μ = 0.5
    and torsional friction (2/3)·μ·a (condim 4), stiff contacts on both sides (:data:`CONTACT`).
    The object floats (gravity off) while the fingers close under 5 N with damping (about
    0.1 m/s) and then squeeze with the grip force (70 N, ramped); gravity (−z in the object's
    frame at the start) is switched on, the hand lifts 10 cm and shakes (±2 cm, ±15° at 2 Hz
    about all axes, faded in over its first period). Success: the object's centre of mass moved
    less than 1.5 cm in the hand body's frame from where it was when gravity came on.
    Only the pads collide (no palm or finger bodies), so a pose whose hand would hit the
    object is not penalised; the same holds for the scores.

Scores (``conegrasp.batch``, workers=0, SFCe pads, μ = 0.5, the object's mass, the ``franka``
gripper with ``settle=True``: the contacts where the squeeze leaves the free object, see
:func:`conegrasp.gripper.settle`; ``--no-settle``: the first touch): ``rank_score``,
``rank_score_first_touch`` (the same column at the first touch), ``quality_normalized``, −``zeta0``, −``mu_min``, ``gravity`` (70 N), ``rho_s`` and
``rho_s_rel`` (with ``--rho``, on the first ``--n-rho`` grasps of each object), and the
antipodal cosine baseline (the smaller cosine between the closing axis and the two contact
normals at the pads' first touch, the planner's own signal). AUC is over the scored grasps (misses: their success
rate is listed apart), with 95 % bootstrap intervals (1,000 resamples, seeded).

Outputs (``--out``, default experiments/out; file stem ``--name``, default
``score_vs_success``): ``<name>.csv`` (one row per grasp), ``<name>.md`` (the AUC table per
object and pooled), ``<name>_roc.png`` and ``<name>_bins.png`` (success rate against each
score in quintile bins).

Usage: python experiments/score_vs_success.py [--n 120] [--rho] [--n-rho 30] [--seed 0]
       [--name NAME] [--no-settle]
The recorded tables: ``--n 100 --rho --n-rho 20 --seed 0`` and ``--n 100 --seed 1 --name
score_vs_success_seed1`` (held out), each ~40 min on the shared 2-core machine; seeds 2 and 3
(``--n 200``); seeds 4–11 (``--n 150 --seed S --name score_vs_success_seedS``, ~12 min each,
two at a time): 4–7 after the settle's quarter turn and ``rank_score``'s pad-share discount,
8–11 after ``push_ratio`` too, held out from all three (docs/batch.md).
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
GRIP_FORCE = 70.0
PAD_RADIUS = 0.008
PAD_HALF_THICK = 0.002
DENSITY = 500.0
SUCCESS_SHIFT = 0.015
TIMESTEP = 0.001
CONTACT = 'solref="0.002 1" solimp="0.99 0.999 0.0005"'
"""Both sides of every pad-object contact (MuJoCo averages the two geoms' parameters): the
stiffest time constant the 1 ms step allows, and an impedance near 1, so that a pad sinks
into the object a fraction of a millimetre under the grip force (MuJoCo's soft contacts
are mass-scaled: with the object's default solref 0.02 and solimp 0.9-0.95, a 24 g cone
squeezed with 16 N let the pads sink 3.3 mm, and at 70 N they passed through its rim)."""


def mug_pieces(R=0.04, r_in=0.035, H=0.09, n=24):
    """Convex pieces of a mug (metres): a wall of n sectors, a bottom disc and a handle of
    three bars; the object is their union (MuJoCo collides each piece as a convex hull)."""
    import trimesh

    pieces = []
    for k in range(n):
        a0, a1 = 2 * np.pi * k / n, 2 * np.pi * (k + 1) / n
        pts = [[rr * np.cos(a), rr * np.sin(a), z] for a in (a0, a1) for rr in (r_in, R)
               for z in (0.0, H)]
        pieces.append(trimesh.convex.convex_hull(np.array(pts)))
    pieces.append(trimesh.creation.cylinder(radius=r_in + 0.001, height=0.006, sections=n,
                                            transform=trimesh.transformations.translation_matrix(
                                                [0, 0, 0.003])))
    for ext, c in (((0.03, 0.01, 0.008), (R + 0.012, 0, 0.075)),
                   ((0.03, 0.01, 0.008), (R + 0.012, 0, 0.015)),
                   ((0.008, 0.01, 0.068), (R + 0.023, 0, 0.045))):
        pieces.append(trimesh.creation.box(extents=ext,
                                           transform=trimesh.transformations.translation_matrix(c)))
    return pieces


def objects():
    """name -> (trimesh mesh in metres, density kg/m^3, convex pieces for MuJoCo or None)."""
    import trimesh

    box = trimesh.creation.box(extents=(0.05, 0.04, 0.08))
    cyl = trimesh.creation.cylinder(radius=0.025, height=0.08, sections=48)
    r = 0.03
    cone = trimesh.creation.cone(radius=r, height=r / math.tan(math.radians(30)), sections=64)
    cap = trimesh.creation.capsule(height=0.05, radius=0.02, count=[24, 24])
    ell = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    ell.apply_scale([0.03, 0.022, 0.04])
    pieces = mug_pieces()
    mug = trimesh.boolean.union(pieces, engine="manifold")
    out = {"box": (box, DENSITY), "cylinder": (cyl, DENSITY), "cone": (cone, DENSITY),
           "capsule": (cap, DENSITY), "ellipsoid": (ell, DENSITY),
           "heavy box": (box.copy(), 10 * DENSITY), "mug": (mug, DENSITY)}
    return {k: (m, rho, pieces if k == "mug" else None) for k, (m, rho) in out.items()}


def random_poses(mesh, n, gripper, rng):
    """Hand poses with a random closing axis through a random point of the object's box
    (shrunk to 60 %) and a random approach axis: pinches of every kind, on faces, edges and
    rims, including ones that slip (the antipodal sampler's are mostly good)."""
    rng = np.random.default_rng(rng)
    lo, hi = mesh.bounds
    mid, half = 0.5 * (lo + hi), 0.3 * (hi - lo)
    out = []
    for _ in range(n):
        x = rng.standard_normal(3)
        x /= np.linalg.norm(x)
        a = rng.standard_normal(3)
        z = a - (a @ x) * x
        z /= np.linalg.norm(z)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        T[:3, 3] = mid + rng.uniform(-1, 1, 3) * half - gripper.depth * z
        out.append(T)
    return np.array(out)


def rim_poses(n, gripper, rng, z_range=(-0.004, 0.012), tilt_deg=12.0):
    """Pinches across the cone's base rim (z = 0): a near-horizontal closing axis (random
    yaw, tilt up to ``tilt_deg``) at a height in ``z_range``, random approach axis."""
    rng = np.random.default_rng(rng)
    out = []
    for _ in range(n):
        yaw, tilt = rng.uniform(0, 2 * math.pi), math.radians(rng.uniform(-tilt_deg, tilt_deg))
        x = np.array([math.cos(yaw) * math.cos(tilt), math.sin(yaw) * math.cos(tilt), math.sin(tilt)])
        a = rng.standard_normal(3)
        z = a - (a @ x) * x
        z /= np.linalg.norm(z)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        T[:3, 3] = np.array([0, 0, rng.uniform(*z_range)]) + rng.normal(0, 0.003, 3) * [1, 1, 0] \
            - gripper.depth * z
        out.append(T)
    return np.array(out)


# ---------------------------------------------------------------------------
# the MuJoCo trial
# ---------------------------------------------------------------------------

def _mjcf(mesh, mass, h, pieces=None):
    """An MJCF model: the object (free body; one convex mesh geom per piece, the mass shared
    by volume) and the two-pad hand (welded to a mocap target)."""
    pieces = [mesh] if pieces is None else pieces
    mu_s = 2.0 / 3.0 * MU * PAD_RADIUS
    vols = np.array([float(p.volume) for p in pieces])
    assets, geoms = [], []
    for i, (p, vol) in enumerate(zip(pieces, vols)):
        v = " ".join(f"{x:.9g}" for x in np.asarray(p.vertices).ravel())
        f = " ".join(str(int(j)) for j in np.asarray(p.faces).ravel())
        assets.append(f'<mesh name="obj{i}" vertex="{v}" face="{f}"/>')
        geoms.append(f'<geom type="mesh" mesh="obj{i}" contype="2" conaffinity="1" condim="4" {CONTACT} '
                     f'friction="{MU} {mu_s} 0" mass="{mass * vol / vols.sum():.9g}"/>')
    com = np.asarray(mesh.center_mass)
    pad = (f'type="cylinder" size="{PAD_RADIUS} {PAD_HALF_THICK}" condim="4" {CONTACT} '
           f'friction="{MU} {mu_s} 0" contype="1" conaffinity="2" euler="0 90 0"')
    return f"""
<mujoco>
  <option timestep="{TIMESTEP}" gravity="0 0 0" cone="elliptic" impratio="10">
    <flag multiccd="enable"/>
  </option>
  <asset>{"".join(assets)}</asset>
  <worldbody>
    <body name="object" pos="0 0 0">
      <freejoint/>
      {"".join(geoms)}
      <site name="com" pos="{com[0]:.9g} {com[1]:.9g} {com[2]:.9g}"/>
    </body>
    <body name="target" mocap="true"/>
    <body name="hand">
      <freejoint name="hand"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.002 0.002 0.002"/>
      <body name="fplus">
        <joint name="jplus" type="slide" axis="-1 0 0" limited="true" range="0 {h}" damping="50"/>
        <geom {pad} pos="{h + PAD_HALF_THICK} 0 0" mass="0.05"/>
      </body>
      <body name="fminus">
        <joint name="jminus" type="slide" axis="1 0 0" limited="true" range="0 {h}" damping="50"/>
        <geom {pad} pos="{-h - PAD_HALF_THICK} 0 0" mass="0.05"/>
      </body>
    </body>
  </worldbody>
  <equality>
    <weld body1="hand" body2="target" solref="0.005 1"/>
    <joint joint1="jplus" joint2="jminus" polycoef="0 1 0 0 0" solref="0.002 1"/>
  </equality>
  <actuator>
    <motor joint="jplus" ctrlrange="0 {2 * GRIP_FORCE}"/>
    <motor joint="jminus" ctrlrange="0 {2 * GRIP_FORCE}"/>
  </actuator>
</mujoco>"""


def _quat(R):
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])


def _in_hand(d, body, site):
    """The site's position in the hand body's frame (the hand itself, not its mocap target,
    which it follows through a soft weld)."""
    return d.xmat[body].reshape(3, 3).T @ (d.site_xpos[site] - d.xpos[body])


def _fade_in(s):
    """0 → 1 over s in [0, 1] with zero slope at both ends (smoothstep); 1 beyond."""
    s = min(1.0, max(0.0, s))
    return s * s * (3 - 2 * s)


def simulate(model_xml, pose, depth, rng) -> tuple[bool, float]:
    """One trial: (success, the object's shift in the hand frame, metres)."""
    import mujoco
    from scipy.spatial.transform import Rotation

    m = mujoco.MjModel.from_xml_string(model_xml)
    d = mujoco.MjData(m)
    # the hand frame of the grasp pose, with the pads' centre at the pose's depth
    R0 = pose[:3, :3]
    p0 = pose[:3, 3] + depth * R0[:, 2]          # the pads' midpoint: the hand body's origin
    d.mocap_pos[0], d.mocap_quat[0] = p0, _quat(R0)
    hand = m.joint("hand").qposadr[0]
    d.qpos[hand:hand + 3], d.qpos[hand + 3:hand + 7] = p0, _quat(R0)
    mujoco.mj_forward(m, d)
    site = m.site("com").id
    hand_body = m.body("hand").id
    phase_close, phase_squeeze, phase_hold, phase_lift, phase_shake = 0.45, 0.6, 0.8, 1.2, 2.0
    ref = None
    freq, amp, ang = 2.0, 0.02, math.radians(15)
    phases = rng.uniform(0, 2 * math.pi, 6)
    t = 0.0
    while t < phase_shake:
        if t < phase_close:
            force = 5.0
        else:
            force = 5.0 + (GRIP_FORCE - 5.0) * min(1.0, (t - phase_close) / (phase_squeeze - phase_close))
        d.ctrl[:] = force
        if t >= phase_squeeze and ref is None:
            m.opt.gravity[:] = (0.0, 0.0, -9.81)
        pos, R = p0.copy(), R0.copy()
        if t >= phase_hold:
            s = min(1.0, (t - phase_hold) / (phase_lift - phase_hold))
            pos = pos + np.array([0, 0, 0.1 * (3 * s * s - 2 * s ** 3)])
        if t >= phase_lift:
            # the shake, faded in over its first period so that the hand's motion and velocity
            # stay continuous (a sudden offset of up to 2 cm and 15 deg is a blow, not a shake)
            w = 2 * math.pi * freq * (t - phase_lift)
            e = _fade_in(freq * (t - phase_lift))
            pos = pos + amp * e * np.sin(w + phases[:3])
            R = Rotation.from_rotvec(ang * e * np.sin(w + phases[3:])).as_matrix() @ R
        d.mocap_pos[0], d.mocap_quat[0] = pos, _quat(R)
        mujoco.mj_step(m, d)
        t += TIMESTEP
        if ref is None and t >= phase_squeeze:   # where the object is when gravity comes on
            ref = _in_hand(d, hand_body, site)
    rel = _in_hand(d, hand_body, site)
    shift = float(np.linalg.norm(rel - ref))
    return bool(shift < SUCCESS_SHIFT and np.all(np.isfinite(rel))), shift


# ---------------------------------------------------------------------------
# scores and statistics
# ---------------------------------------------------------------------------

def auc(score, label):
    """ROC AUC (ties count half); NaN with one class only."""
    s, y = np.asarray(score, float), np.asarray(label, bool)
    pos, neg = s[y], s[~y]
    if len(pos) == 0 or len(neg) == 0:
        return math.nan
    from scipy.stats import rankdata

    r = rankdata(np.concatenate([pos, neg]))
    return float((r[:len(pos)].sum() - len(pos) * (len(pos) + 1) / 2) / (len(pos) * len(neg)))


def auc_ci(score, label, rng, n_boot=1000):
    s, y = np.asarray(score, float), np.asarray(label, bool)
    keep = np.isfinite(s)
    s, y = s[keep], y[keep]
    a = auc(s, y)
    if not math.isfinite(a):
        return a, math.nan, math.nan, len(s)
    boots = []
    for _ in range(n_boot):
        i = rng.integers(0, len(s), len(s))
        b = auc(s[i], y[i])
        if math.isfinite(b):
            boots.append(b)
    lo, hi = np.quantile(boots, [0.025, 0.975]) if boots else (math.nan, math.nan)
    return a, float(lo), float(hi), len(s)


SCORE_COLUMNS = ("rank_score", "rank_score_first_touch", "quality_normalized", "zeta0",
                 "mu_min", "gravity", "rho_s", "rho_s_rel", "antipodal_cos")
"""The scores compared; each is oriented so that larger predicts success (see ``oriented``)."""


def oriented(row, name):
    v = row.get(name)
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return math.nan
    return -float(v) if name in ("quality_normalized", "zeta0", "mu_min") else float(v)


def label_of(name):
    return {"quality_normalized": "−quality_normalized", "zeta0": "−zeta0",
            "mu_min": "−mu_min"}.get(name, name)


def antipodal_cos(pose, jc):
    """min over the pads of cos(closing axis, inward normal) at the pads' first touch: the
    planner's alignment signal (NaN on a miss)."""
    if jc.miss is not None:
        return math.nan
    x = np.asarray(pose, float)[:3, 0]
    n = np.asarray(jc.normals, float)
    return float(min(n[0] @ -x, n[1] @ x))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=120, help="poses per object")
    ap.add_argument("--rho", action="store_true", help="also rho_s on the first --n-rho grasps")
    ap.add_argument("--n-rho", type=int, default=30)
    ap.add_argument("--max-angle", type=float, default=30.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--objects", default=None, help="comma list (default: all)")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "out"))
    ap.add_argument("--name", default="score_vs_success", help="output file stem")
    ap.add_argument("--no-settle", action="store_true",
                    help="score the first-touch contacts only (the batch's default gripper)")
    args = ap.parse_args(argv)

    import h5py

    import conegrasp as cg
    from conegrasp.batch import read_results
    from dataclasses import replace

    from conegrasp.gripper import PRESETS, antipodal_poses, close_fingers

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    first_touch = PRESETS["franka"]
    grip = first_touch if args.no_settle else replace(first_touch, settle=True)
    rng = np.random.default_rng(args.seed)
    rows = []
    objs = objects()
    if args.objects:
        objs = {k: objs[k] for k in args.objects.split(",")}
    for oi, (name, (mesh, density, pieces)) in enumerate(objs.items()):
        mass = density * float(mesh.volume)
        n_rand = args.n // 2
        poses = np.concatenate([
            antipodal_poses(mesh, args.n - n_rand, grip, rng=args.seed + oi,
                            max_angle_deg=args.max_angle),
            random_poses(mesh, n_rand, grip, rng=1000 + args.seed + oi)])
        if name == "cone":   # a third of its poses across the base rim (see rim_poses)
            k = args.n // 3
            poses[-k:] = rim_poses(k, grip, 2000 + args.seed)
        tmp = Path(tempfile.mkdtemp())
        try:
            mesh.export(tmp / "object.obj", digits=12)
            h5 = tmp / "object.h5"
            with h5py.File(h5, "w") as f:
                f["grasps/transforms"] = poses
                f["object/file"] = "object.obj"
                f["object/scale"] = 1.0
                f["object/friction"] = MU
                f["object/mass"] = mass
            t0 = time.perf_counter()
            cg.batch(h5, tmp / "fixed", mesh_root=tmp, workers=0, progress=False, gripper=grip,
                     scores="zeta0,mu_min,gravity", grip_force=GRIP_FORCE)
            scored = {r["grasp"]: r for r in read_results(tmp / "fixed").to_pylist()}
            t_fixed = time.perf_counter() - t0
            if grip.settle:   # the same scores at the first-touch contacts, for comparison
                cg.batch(h5, tmp / "first", mesh_root=tmp, workers=0, progress=False,
                         gripper=first_touch, scores="zeta0,gravity", grip_force=GRIP_FORCE)
                for r in read_results(tmp / "first").to_pylist():
                    scored[r["grasp"]]["rank_score_first_touch"] = r["rank_score"]
            if args.rho and args.n_rho > 0:
                cg.batch(h5, tmp / "rho", mesh_root=tmp, workers=0, progress=False,
                         gripper=grip, scores="zeta0,rho_s", limit=args.n_rho)
                for r in read_results(tmp / "rho").to_pylist():
                    scored[r["grasp"]]["rho_s"] = r["rho_s"]
                    scored[r["grasp"]]["rho_s_rel"] = r["rho_s_rel"]
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        xml = _mjcf(mesh, mass, grip.half_opening, pieces)
        # what the single centre ray of the previous gripper model saw at the same poses
        centre = close_fingers(replace(first_touch, pad_rays=0), mesh, poses)
        # the planner's alignment signal, at the pads' first touch (not the settled contacts)
        touch = close_fingers(first_touch, mesh, poses)
        t0 = time.perf_counter()
        for k, T in enumerate(poses):
            ok, shift = simulate(xml, T, grip.depth, rng)
            r = scored[k]
            row = {"object": name, "grasp": k, "success": int(ok), "shift": shift,
                   "status": r["status"], "mass": mass}
            for c in SCORE_COLUMNS:
                row[c] = (antipodal_cos(T, touch[k]) if c == "antipodal_cos" else r.get(c))
            row["pad_fraction_min"] = (min(r["pad_contact_fraction"])
                                       if r.get("pad_contact_fraction") else None)
            row["edge_contacts"] = sum(r["pad_edge_contact"]) if r.get("pad_edge_contact") else None
            row["centre_ray_miss"] = centre[k].miss
            rows.append(row)
        t_sim = time.perf_counter() - t0
        got = [r for r in rows if r["object"] == name]
        print(f"{name}: {len(got)} poses, success {np.mean([r['success'] for r in got]):.2f}, "
              f"scores {t_fixed:.1f} s, simulation {t_sim:.1f} s", flush=True)

    with open(out / f"{args.name}.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    report(rows, out, np.random.default_rng(args.seed + 1), args)


def report(rows, out, rng, args):
    names = list(dict.fromkeys(r["object"] for r in rows))
    groups = [(n, [r for r in rows if r["object"] == n]) for n in names] + [("pooled", rows)]
    lines = ["# Scores against MuJoCo lift-and-shake labels", "",
             f"Objects: {len(names)}; poses: {len(rows)} ({args.n} per object: half antipodal "
             f"within {args.max_angle:g}°, half random pinches); μ = {MU}, grip force {GRIP_FORCE:g} N. AUC over the "
             "scored grasps, [95 % bootstrap interval]; n = grasps with the score.",
             f"Seed {args.seed} (poses and shake phases). Scores at "
             + ("the pads' first touch" if args.no_settle else
                "the contacts where the squeeze leaves the free object (Gripper.settle; "
                "rank_score_first_touch: the same at the first touch)")
             + "; antipodal_cos at the first touch.", ""]
    header = "| object | grasps (scored) | success | misses (success) | " + " | ".join(
        label_of(c) for c in SCORE_COLUMNS) + " |"
    lines += [header, "|" + "---|" * (4 + len(SCORE_COLUMNS))]
    for name, g in groups:
        sc = [r for r in g if r["status"] == "scored"]
        ms = [r for r in g if r["status"] == "miss"]
        y = [r["success"] for r in sc]
        cells = []
        for c in SCORE_COLUMNS:
            a, lo, hi, n = auc_ci([oriented(r, c) for r in sc], y, rng)
            cells.append("–" if not math.isfinite(a) else f"{a:.2f} [{lo:.2f}, {hi:.2f}] n={n}")
        succ_m = f"{np.mean([r['success'] for r in ms]):.2f}" if ms else "–"
        lines.append(f"| {name} | {len(g)} ({len(sc)}) | {np.mean([r['success'] for r in g]):.2f} | "
                     f"{len(ms)} ({succ_m}) | " + " | ".join(cells) + " |")
    grazed = [r for r in rows if r["status"] == "scored" and r["centre_ray_miss"]]
    lines += ["", f"Poses the centre ray alone misses but the pads touch: {len(grazed)} "
              f"(success in MuJoCo {np.mean([r['success'] for r in grazed]) if grazed else math.nan:.2f}), "
              + ", ".join(f"{n} {sum(r['object'] == n for r in grazed)}" for n in names) + "."]
    (out / f"{args.name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    try:
        plots(rows, out, args.name)
    except Exception as exc:   # plots are a convenience; the table is the result
        print(f"plots skipped: {exc.__class__.__name__}: {exc}")


def plots(rows, out, name="score_vs_success"):
    from matplotlib.figure import Figure

    sc = [r for r in rows if r["status"] == "scored"]
    y = np.array([r["success"] for r in sc], bool)
    fig = Figure(figsize=(6, 5))
    ax = fig.add_subplot()
    for c in SCORE_COLUMNS:
        s = np.array([oriented(r, c) for r in sc])
        keep = np.isfinite(s)
        if keep.sum() < 2 or len(set(y[keep])) < 2:
            continue
        order = np.argsort(-s[keep])
        yy = y[keep][order]
        tpr = np.concatenate([[0], np.cumsum(yy) / yy.sum()])
        fpr = np.concatenate([[0], np.cumsum(~yy) / (~yy).sum()])
        ax.plot(fpr, tpr, label=f"{label_of(c)} ({auc(s[keep], y[keep]):.2f})")
    ax.plot([0, 1], [0, 1], "k:", lw=0.8)
    ax.set_xlabel("false positive rate")
    ax.set_ylabel("true positive rate")
    ax.legend(fontsize=7)
    ax.set_title("pooled ROC, MuJoCo labels")
    fig.savefig(out / f"{name}_roc.png", dpi=120)
    fig = Figure(figsize=(10, 8))
    for i, c in enumerate(SCORE_COLUMNS):
        ax = fig.add_subplot(3, 4, i + 1)
        s = np.array([oriented(r, c) for r in sc])
        keep = np.isfinite(s)
        if keep.sum() >= 5:
            edges = np.unique(np.quantile(s[keep], np.linspace(0, 1, 6)))
            b = np.clip(np.searchsorted(edges, s[keep], side="right") - 1, 0, len(edges) - 2)
            rate = [y[keep][b == j].mean() if np.any(b == j) else np.nan
                    for j in range(len(edges) - 1)]
            ax.plot(0.5 * (edges[1:] + edges[:-1]), rate, "o-")
        ax.set_title(label_of(c), fontsize=8)
        ax.set_ylim(-0.05, 1.05)
    fig.suptitle("success rate against each score (quintile bins)")
    fig.savefig(out / f"{name}_bins.png", dpi=120)


if __name__ == "__main__":
    main()
