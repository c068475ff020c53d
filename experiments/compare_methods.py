"""Non-convex Algorithm 1 vs the sampler + SOCP oracle, on planes and meshes.

Runs, on the same cases,

* the paper's non-convex Algorithm 1 — ``nlp`` (multistart SLSQP on (40)) and
  ``decoupled`` (the package's structured local search on (40): block ascent
  with exact inner problems, polished by the NLP), and
* ``sample`` — sampling of the regions (area + rims), oracle checks (Clarabel
  SOCP, certified) and local search (:mod:`conegrasp.problem1.sample`),

and writes ``experiments/out/compare.csv``, ``compare.md`` and PNG plots:
ζ*, verdicts, ρ^S, times, and how often each method misses the worst case
found by the other. Cases: the wedge (analytic planes and its 6-vertex mesh),
the L-pipe (analytic patches and meshes at several resolutions, with face
normals and with smooth Phong normals, ``pipe-mesh-<n>`` / ``pipe-mesh-<n>-smooth``),
and four other meshed objects with mixed contact types (box, cylinder,
icosphere, ring). For the cases the certified method supports (planar discs,
the pipe's cylinder/torus patches) the local methods' ζ* is compared with the
proven bounds of :func:`conegrasp.problem1.global_.solve_problem1_global`. Also:
per-contact ρ^U with the singular feature it reaches, the one-line errors of
bad meshes, and a throughput benchmark.

Usage::

    python experiments/compare_methods.py            # default run (~10 min, 2 cores)
    python experiments/compare_methods.py --quick    # ~4 min
    python experiments/compare_methods.py --fine     # + pipe meshes: 128 facets (face normals), 256 (smooth)
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import pathlib
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

S3 = math.sqrt(3) / 2
PAPER = {"wedge_rho_s": 2.5000, "pipe_rho_s": 1.8880}  # expectations (paper, Tables 1 and 2)
MISS_TOL = 1e-6   # ζ* gap (relative to the grasp scale) that counts as a missed worst case
GLOBAL_TIME_LIMIT = 60.0  # s of SCIP per certified-bounds run


# ---------------------------------------------------------------------------
# cases
# ---------------------------------------------------------------------------

OTHER_GRASPS = {
    # crossing allowed for Problem 1 (ρ = 4 crosses the edges); ρ^S stays below the regular ρ^U
    "box": dict(mesh=("box", {}), allow_singular=True, rho_upper=None, rhos=(2.0, 4.0), contacts=[
        {"type": "SFCe", "position": [-30.0, 0.0, 12.0], "mu": 0.3, "mu_s": 0.3},
        {"type": "PCwF", "position": [30.0, 5.0, 12.0], "mu": 0.3},
        {"type": "PCwF", "position": [30.0, -5.0, -12.0], "mu": 0.3},
        {"type": "FPC", "position": [0.0, 0.0, -15.0]},
        {"type": "SFCl", "position": [0.0, 20.0, 0.0], "mu": 0.3, "mu_s": 0.3}]),
    "cylinder": dict(mesh=("cylinder", {}), allow_singular=False, rho_upper=8.0, rhos=(2.0, 6.0),
                     contacts=[
        {"type": "SFCe", "position": [0.0, 0.0, 30.0], "mu": 0.3, "mu_s": 0.3},
        {"type": "PCwF", "position": [15.0, 0.0, 5.0], "mu": 0.3},
        {"type": "PCwF", "position": [-7.5, 15 * S3, 5.0], "mu": 0.3},
        {"type": "PCwF", "position": [-7.5, -15 * S3, 5.0], "mu": 0.3},
        {"type": "FPC", "position": [0.0, 0.0, -30.0]}]),
    "icosphere": dict(mesh=("icosphere", {}), allow_singular=False, rho_upper=6.5, rhos=(2.0, 6.0),
                      contacts=[
        {"type": "SFCe", "position": [25.0, 0.0, 0.0], "mu": 0.3, "mu_s": 0.3},
        {"type": "PCwF", "position": [-12.5, 25 * S3, 0.0], "mu": 0.3},
        {"type": "SFCl", "position": [-12.5, -25 * S3, 0.0], "mu": 0.3, "mu_s": 0.3},
        {"type": "FPC", "position": [0.0, 0.0, 25.0]}]),
    "ring": dict(mesh=("ring", {}), allow_singular=False, rho_upper=6.0, rhos=(1.0, 4.0), contacts=[
        {"type": "PCwF", "position": [38.0, 0.0, 0.0], "mu": 0.4},
        {"type": "PCwF", "position": [-38.0, 0.0, 0.0], "mu": 0.4},
        {"type": "SFCe", "position": [0.0, 30.0, 8.0], "mu": 0.4, "mu_s": 0.4},
        {"type": "SFCe", "position": [0.0, 30.0, -8.0], "mu": 0.4, "mu_s": 0.4},
        {"type": "FPC", "position": [0.0, -22.0, 0.0]}]),
}


def _pipe_case(name: str) -> tuple[int, str]:
    """``pipe-mesh-<n>[-smooth]`` → (facets around, normal mode)."""
    parts = name.split("-")
    return int(parts[2]), (parts[3] if len(parts) > 3 else "faces")


def build(name: str):
    """(problem, rho_upper for ρ^S, ρ values for Problem 1) of a case by name."""
    from conegrasp.data.examples import pipe_problem, wedge_problem
    from conegrasp.data.test_objects import MESHES, mesh_problem, pipe_mesh_problem, wedge_mesh_problem

    if name == "wedge-planes":
        return wedge_problem(), 4.0, (2.0, 4.0)
    if name == "wedge-mesh":
        return wedge_mesh_problem(), 4.0, (2.0, 4.0)
    if name == "pipe-patches":
        return pipe_problem(), 3.0, (1.0, 3.0)
    if name.startswith("pipe-mesh-"):
        n, normals = _pipe_case(name)
        return pipe_mesh_problem(n, normals=normals), 3.0, (1.0, 3.0)
    spec = OTHER_GRASPS[name]
    mname, kw = spec["mesh"]
    P = mesh_problem(MESHES[mname](**kw), spec["contacts"], name=name,
                     allow_singular=spec["allow_singular"])
    ru = spec["rho_upper"] if spec["rho_upper"] is not None else P.rho_upper_regular()
    return P, ru, spec["rhos"]


# ---------------------------------------------------------------------------
# jobs (run in worker processes)
# ---------------------------------------------------------------------------

def _p1_kwargs(method: str, quick: bool) -> dict:
    if method == "nlp":
        return {"n_starts": 3 if quick else 6}
    if method == "sample":
        return {}
    return {}


def job_problem1(case: str, method: str, rho: float, quick: bool) -> dict:
    from conegrasp.problem1 import solve_problem1

    P, _, _ = build(case)
    t = time.perf_counter()
    r = solve_problem1(P, 1.0, rho, method=method, rng=0, **_p1_kwargs(method, quick))
    dt = time.perf_counter() - t
    row = {"kind": "problem1", "case": case, "method": method, "rho": rho,
           "zeta_star": r.zeta_star, "verdict": r.verdict, "certified": r.certified,
           "time_s": dt, "scale": P.grasp.scale()}
    if method == "sample":
        row["oracle_checks"] = r.extra["oracle_checks"]
        row["placements_per_s"] = r.extra["placements_per_second"]
    if r.force_closure is False:
        ver = r.verify(P)
        row["witness_ok"] = bool(ver["placements_in_regions"] and ver["certificate"].ok)
        row["max_move"] = float(np.max(np.linalg.norm(r.placement - P.grasp.positions, axis=1)))
    return row


def job_global(case: str, rho: float, time_limit: float) -> dict:
    """Certified bounds on ζ* (SCIP); meshes are not supported (InputError → n/a)."""
    from conegrasp.problem1.global_ import solve_problem1_global
    from conegrasp.errors import InputError

    P, _, _ = build(case)
    t = time.perf_counter()
    try:
        r = solve_problem1_global(P, 1.0, rho, time_limit=time_limit)
    except InputError as exc:
        return {"kind": "global", "case": case, "rho": rho, "supported": False,
                "reason": str(exc), "time_s": time.perf_counter() - t}
    return {"kind": "global", "case": case, "rho": rho, "supported": True,
            "zeta_lower": r.zeta_lower, "zeta_upper": r.zeta_upper,
            "status": r.extra.get("scip_status", r.extra.get("status")),
            "time_s": time.perf_counter() - t}


def job_problem2(case: str, method: str, eps: float, quick: bool, root: str) -> dict:
    from conegrasp.problem2 import solve_problem2

    P, ru, _ = build(case)
    t = time.perf_counter()
    kw = {"n_starts": 3, "n_starts_warm": 1} if method == "nlp" else {}
    res = solve_problem2(P, 1.0, rho_upper=ru, eps_rho=eps, method=method, root=root, rng=0, **kw)
    return {"kind": "problem2", "case": case, "method": method, "rho_upper": ru,
            "rho_s": res.rho_s, "evaluations": len(res.iterations), "status": res.status,
            "time_s": time.perf_counter() - t, "eps_rho": eps, "root": root}


def _run(job):
    fn, args = job
    try:
        return fn(*args)
    except Exception as exc:  # report, keep going
        return {"kind": "error", "job": f"{fn.__name__}{args}", "error": f"{type(exc).__name__}: {exc}"}


# ---------------------------------------------------------------------------
# reports that need no solver runs
# ---------------------------------------------------------------------------

def singular_report(cases) -> list[dict]:
    """Per-contact ρ^U of the mesh cases and the singular feature it reaches."""
    from conegrasp.surfaces.mesh import MeshSurface

    rows = []
    for case in cases:
        P, ru_used, rhos = build(case)
        for i, (c, s) in enumerate(zip(P.grasp.contacts, P.surfaces)):
            if not isinstance(s, MeshSurface):
                continue
            ru, feat = s.rho_upper_info(c.position)
            rows.append({"case": case, "contact": c.name, "type": c.type.value, "rho_upper": ru,
                         "feature": feat.get("kind", "-"),
                         "dihedral_deg": feat.get("dihedral_deg", math.nan),
                         "crosses_in_problem1": bool(ru < max(rhos)), "rho_max": max(rhos),
                         "rho_upper_used": ru_used, "allow_singular": P.allow_singular})
    return rows


def bad_mesh_report(tmp: pathlib.Path) -> list[tuple[str, str]]:
    """One-line errors for broken meshes and off-surface contacts."""
    import trimesh

    from conegrasp.errors import InputError
    from conegrasp.data.test_objects import box_mesh, wedge_mesh
    from conegrasp.surfaces.mesh import MeshSurface, load_mesh_object

    tmp.mkdir(parents=True, exist_ok=True)
    m = box_mesh()
    f = m.faces.copy(); f[0] = f[0][::-1]
    broken = {
        "open.stl": trimesh.Trimesh(m.vertices, m.faces[1:], process=False),
        "inverted.ply": trimesh.Trimesh(m.vertices, m.faces[:, ::-1], process=False),
        "mixed_winding.off": trimesh.Trimesh(m.vertices, f, process=False),
        "degenerate.obj": trimesh.Trimesh(np.vstack([m.vertices, m.vertices[:1]]),
                                          np.vstack([m.faces, [[0, 1, 8]]]), process=False),
    }
    out = []
    for fname, mesh in broken.items():
        mesh.export(tmp / fname)
        try:
            load_mesh_object({"mesh": fname}, tmp)
            out.append((fname, "(accepted!)"))
        except InputError as e:
            out.append((fname, str(e)))
    (tmp / "junk.glb").write_bytes(b"not a mesh")
    for spec, label in (({"mesh": "missing.stl"}, "missing file"), ({"mesh": "junk.glb"}, "junk.glb"),
                        ({"mesh": "open.stl", "scale": 0}, "scale 0")):
        try:
            load_mesh_object(spec, tmp)
            out.append((label, "(accepted!)"))
        except InputError as e:
            out.append((label, str(e)))
    s = MeshSurface(wedge_mesh())
    try:
        s.snap([-40.0, 25.0, 15.0], where="contacts[0]")
    except InputError as e:
        out.append(("contact 15 mm off the wedge", str(e)))
    return out


# ---------------------------------------------------------------------------
# main
# ---------------------------------------------------------------------------

def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer cases and resolutions (~2-3 min)")
    ap.add_argument("--out", default=str(HERE / "out"))
    ap.add_argument("--fine", action="store_true",
                    help="add the 128-facet pipe mesh with face normals (sampler) and the "
                         "256-facet one with smooth normals (decoupled; +5 min)")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--root", default="secant", choices=["bisection", "secant"],
                    help="root finder of Algorithm 2 (default: secant, fewer Problem-1 calls)")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    quick = args.quick
    t_all = time.perf_counter()

    pipe_res = (16, 32) if quick else (16, 32, 64) + ((128,) if args.fine else ())
    smooth_res = (16, 32) if quick else (16, 32, 64, 128) + ((256,) if args.fine else ())
    others = ["box", "cylinder"] if quick else ["box", "cylinder", "icosphere", "ring"]
    pipe_cases = ([f"pipe-mesh-{n}" for n in pipe_res]
                  + [f"pipe-mesh-{n}-smooth" for n in smooth_res])
    cases = ["wedge-planes", "wedge-mesh", "pipe-patches"] + pipe_cases + others
    p1_methods = ("nlp", "decoupled", "sample")
    eps = 1e-3

    def p2_methods(case):
        if not case.startswith("pipe-mesh-"):
            return ("sample", "decoupled")
        n, normals = _pipe_case(case)
        if normals == "smooth":  # time budget: decoupled everywhere, the sampler up to 32 facets
            return ("sample", "decoupled") if n <= 32 else ("decoupled",)
        return ("sample", "decoupled") if n < 64 else ("sample",)

    jobs = []
    # the expensive ρ^S jobs first (finest meshes first), so that the pool stays busy
    for case in sorted(cases, key=lambda c: -_pipe_case(c)[0] if c.startswith("pipe-mesh-") else 0):
        for method in p2_methods(case):
            jobs.append((job_problem2, (case, method, eps, quick, args.root)))
    for case in cases:
        _, _, rhos = build(case)
        for rho in rhos:
            for method in p1_methods:
                if case.startswith("pipe-mesh-") and (
                        (method == "nlp" and _pipe_case(case)[0] > 32) or _pipe_case(case)[0] > 64):
                    continue  # the multistart NLP is slow on fine meshes; Problem 1 up to 64 facets
                jobs.append((job_problem1, (case, method, rho, quick)))
            jobs.append((job_global, (case, rho, GLOBAL_TIME_LIMIT)))
    if not quick:
        jobs.append((job_problem2, ("wedge-mesh", "nlp", eps, quick, args.root)))

    print(f"{len(jobs)} jobs on {args.workers} workers", file=sys.stderr, flush=True)
    rows = []
    if args.workers > 1:
        with ProcessPoolExecutor(max_workers=args.workers) as ex:
            for k, row in enumerate(ex.map(_run, jobs)):
                rows.append(row)
                print(f"  [{k + 1}/{len(jobs)}] {row.get('case', row.get('job'))} "
                      f"{row.get('method', '')} {row.get('kind')} {row.get('time_s', 0):.1f}s",
                      file=sys.stderr, flush=True)
    else:
        for k, job in enumerate(jobs):
            rows.append(_run(job))
    sing = singular_report([c for c in cases if c not in ("wedge-planes", "pipe-patches")])
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        bad = bad_mesh_report(pathlib.Path(tmp))
    write_outputs(out, rows, sing, bad, sorted(set(pipe_res) | set(smooth_res)),
                  time.perf_counter() - t_all, quick, args.root)


def _misses(p1: list[dict]) -> list[dict]:
    """For each pair of methods: how often one finds a worse case than the other."""
    by = {}
    for r in p1:
        by.setdefault((r["case"], r["rho"]), {})[r["method"]] = r
    methods = sorted({r["method"] for r in p1})
    out = []
    for a in methods:
        for b in methods:
            if a == b:
                continue
            n = miss = vmiss = 0
            for group in by.values():
                if a in group and b in group:
                    n += 1
                    ra, rb = group[a], group[b]
                    if ra["zeta_star"] < rb["zeta_star"] - MISS_TOL * ra["scale"]:
                        miss += 1
                    if ra["verdict"] == "force-closure" and rb["verdict"] == "not force-closure":
                        vmiss += 1
            out.append({"method": a, "vs": b, "compared": n, "zeta_missed": miss,
                        "verdict_missed": vmiss})
    return out


def write_outputs(out, rows, sing, bad, pipe_res, total, quick, root):
    p1 = [r for r in rows if r.get("kind") == "problem1"]
    p2 = [r for r in rows if r.get("kind") == "problem2"]
    glob = {(r["case"], r["rho"]): r for r in rows if r.get("kind") == "global"}
    for r in p1:  # distance of the local answer from the certified bounds
        g = glob.get((r["case"], r["rho"]))
        if g is not None and g["supported"]:
            r["global_lower"], r["global_upper"] = g["zeta_lower"], g["zeta_upper"]
            r["lower_minus_local"] = g["zeta_lower"] - r["zeta_star"]
    errs = [r for r in rows if r.get("kind") == "error"]
    keys = ["kind", "case", "method", "rho", "zeta_star", "verdict", "certified", "witness_ok",
            "max_move", "rho_upper", "rho_s", "evaluations", "status", "time_s", "oracle_checks",
            "placements_per_s", "eps_rho", "root", "global_lower", "global_upper",
            "lower_minus_local"]
    with open(out / "compare.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for r in p1 + p2:
            w.writerow(r)

    def f(x, fmt="{:.6g}"):
        if x is None or (isinstance(x, float) and math.isnan(x)):
            return "-"
        return fmt.format(x) if isinstance(x, (float, int, np.floating)) and not isinstance(x, bool) else str(x)

    L = [f"# Non-convex Algorithm 1 vs sampler + SOCP oracle ({'quick' if quick else 'default'} run)", "",
         f"Total wall time {total:.0f} s on {os.cpu_count()} cores. Methods: `nlp` (paper's multistart "
         "SLSQP on (40)), `decoupled` (structured local search on (40), exact inner SOCPs, NLP polish), "
         "`sample` (region sampling + certified oracle checks + local search). "
         f"ρ^S by Algorithm 2 with root finder `{root}`, ε_ρ = 1e-3, κ = 1.", ""]
    L += ["## ρ^S", "", "| case | method | ρ^U | ρ^S | Problem-1 calls | time (s) | status |",
          "|---|---|---|---|---|---|---|"]
    for r in sorted(p2, key=lambda r: (r["case"], r["method"])):
        L.append(f"| {r['case']} | {r['method']} | {f(r['rho_upper'])} | {r['rho_s']:.4f} | "
                 f"{r['evaluations']} | {r['time_s']:.1f} | {r['status']} |")
    # paper checks
    L += ["", "Paper: wedge ρ^S = 2.5000, pipe ρ^S = 1.8880.", ""]
    L += ["## Pipe: ρ^S against mesh resolution", "",
          "Normals `faces`: each facet's own normal (piecewise constant; the worst case exploits the "
          "jumps between facets, ρ^S does not converge). Normals `smooth`: Phong normals (interpolated "
          "angle-weighted vertex normals, split at sharp edges), positions still on the flat facets.", "",
          "| facets around | faces | normals | method | ρ^S | error vs 1.8880 | error vs patches | time (s) |",
          "|---|---|---|---|---|---|---|---|"]
    patches = {r["method"]: r["rho_s"] for r in p2 if r["case"] == "pipe-patches"}
    from conegrasp.data.test_objects import pipe_mesh
    conv = {}
    for normals in ("faces", "smooth"):
        for n in sorted(set(pipe_res)):
            case = f"pipe-mesh-{n}" + ("" if normals == "faces" else "-smooth")
            rs = sorted((r for r in p2 if r["case"] == case), key=lambda r: r["method"])
            if not rs:
                continue
            nf = len(pipe_mesh(n).faces)
            for r in rs:
                e = r["rho_s"] - PAPER["pipe_rho_s"]
                ep = r["rho_s"] - patches.get(r["method"], math.nan)
                conv.setdefault(f"{normals}, {r['method']}", []).append((n, abs(e)))
                L.append(f"| {n} | {nf} | {normals} | {r['method']} | {r['rho_s']:.4f} | {e:+.4f} | "
                         f"{ep:+.4f} | {r['time_s']:.0f} |")
    L += ["", "## Problem 1: ζ*, verdicts, time", "",
          "Certified bounds: `conegrasp.problem1.global_.solve_problem1_global` (SCIP, "
          f"{GLOBAL_TIME_LIMIT:g} s limit) proves ζ_lower ≤ ζ* ≤ ζ_upper over the whole regions; "
          "`lower − local` = ζ_lower − the local method's ζ* (≤ 0 up to solver tolerance: the local "
          "method found the certified worst case or better; > 0: it missed it by that much). Meshes are "
          "not supported by the certified method: n/a.", "",
          "| case | ρ | method | ζ* | verdict | certified | witness verified | max ‖r*−r0‖ | time (s) | "
          "oracle checks | placements/s | certified ζ_upper | lower − local |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(p1, key=lambda r: (r["case"], r["rho"], r["method"])):
        g = glob.get((r["case"], r["rho"]))
        if g is None:
            gu = gd = "-"
        elif not g["supported"]:
            gu = gd = "n/a"
        else:
            gu, gd = f"{g['zeta_upper']:.5e}", f"{r['lower_minus_local']:+.2e}"
        L.append(f"| {r['case']} | {r['rho']:g} | {r['method']} | {r['zeta_star']:.5e} | {r['verdict']} | "
                 f"{r['certified']} | {f(r.get('witness_ok'))} | {f(r.get('max_move'), '{:.4f}')} | "
                 f"{r['time_s']:.2f} | {f(r.get('oracle_checks'))} | {f(r.get('placements_per_s'), '{:.0f}')} | "
                 f"{gu} | {gd} |")
    sup = [g for g in glob.values() if g["supported"]]
    if sup:
        L += ["", "Certified runs: " + ", ".join(
            f"{g['case']} ρ={g['rho']:g}: [{g['zeta_lower']:.6e}, {g['zeta_upper']:.6e}] "
            f"({g['time_s']:.1f} s, {g['status']})" for g in sorted(sup, key=lambda g: (g['case'], g['rho'])))
            + "."]
    uns = [g for g in glob.values() if not g["supported"]]
    if uns:
        L += ["", f"Certified method on meshes: `{uns[0]['reason']}`."]
    L += ["", f"## Misses (a method's ζ* below the other's by more than {MISS_TOL:g}·scale)", "",
          "| method | vs | compared | worst case missed | verdict missed |", "|---|---|---|---|---|"]
    for m in _misses(p1):
        L.append(f"| {m['method']} | {m['vs']} | {m['compared']} | {m['zeta_missed']} | {m['verdict_missed']} |")
    L += ["", "## Benchmark: oracle throughput in the sampler vs NLP time to the same answer", "",
          "| case | ρ | verdict | sampler time (s) | oracle checks | placements/s | nlp time (s) | nlp verdict |",
          "|---|---|---|---|---|---|---|---|"]
    by = {}
    for r in p1:
        by.setdefault((r["case"], r["rho"]), {})[r["method"]] = r
    for (case, rho), g in sorted(by.items()):
        if "sample" in g:
            s, n = g["sample"], g.get("nlp")
            L.append(f"| {case} | {rho:g} | {s['verdict']} | {s['time_s']:.2f} | {s['oracle_checks']} | "
                     f"{s['placements_per_s']:.0f} | {f(n and n['time_s'], '{:.2f}')} | {f(n and n['verdict'])} |")
    L += ["", "## Singular points: per-contact ρ^U on the meshes", "",
          f"Sharp edge: dihedral angle above {_sharp():g}°. ρ^U is the radius at which the contact's "
          "region first reaches a sharp edge or singular vertex. A region with ρ^U below the largest "
          "Problem-1 radius of its case crosses it there: without crossing allowed the run stops with "
          "a RegionError naming the contact and ρ^U; the box allows crossing (each face keeps its own "
          "normal). Algorithm 2's bracket [0, ρ^U used] never exceeds the regular bound.", "",
          "| case | contact | type | ρ^U | feature | dihedral (°) | crosses at ρ ≤ max Problem-1 ρ | max ρ | crossing allowed | ρ^U used for ρ^S |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for r in sing:
        L.append(f"| {r['case']} | {r['contact']} | {r['type']} | {f(r['rho_upper'], '{:.4f}')} | {r['feature']} | "
                 f"{f(r['dihedral_deg'], '{:.1f}')} | {'**yes**' if r['crosses_in_problem1'] else 'no'} | "
                 f"{f(r['rho_max'])} | {r['allow_singular']} | {f(r['rho_upper_used'])} |")
    L += ["", "## Bad meshes and off-surface contacts: one-line errors", ""]
    for what, msg in bad:
        L.append(f"- `{what}` → `{msg}`")
    if errs:
        L += ["", "## Jobs that failed", ""] + [f"- {e['job']}: {e['error']}" for e in errs]
    (out / "compare.md").write_text("\n".join(L) + "\n")
    plots(out, p1, conv)
    print("\n".join(L))


def _sharp():
    from conegrasp.surfaces.mesh import SHARP_ANGLE_DEG
    return SHARP_ANGLE_DEG


def plots(out, p1, conv):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if conv:
        fig, ax = plt.subplots(figsize=(5, 3.6))
        for method, pts in conv.items():
            n, e = zip(*pts)
            ax.loglog(n, np.maximum(e, 1e-5), "o-" if method.startswith("smooth") else "s--",
                      label=method)
        ticks = sorted({n for pts in conv.values() for n, _ in pts})
        ax.set_xticks(ticks)
        ax.set_xticklabels([str(t) for t in ticks])
        ax.minorticks_off()
        ax.set_xlabel("facets around the tube")
        ax.set_ylabel("|ρ^S − 1.8880|")
        ax.set_title("L-pipe mesh: ρ^S error vs resolution")
        ax.legend(); ax.grid(True, which="both", alpha=0.3)
        fig.tight_layout(); fig.savefig(out / "pipe_convergence.png", dpi=120); plt.close(fig)
    by = {}
    for r in p1:
        by.setdefault((r["case"], r["rho"]), {})[r["method"]] = r
    labels = [f"{c}\nρ={rho:g}" for c, rho in sorted(by)]
    methods = ["nlp", "decoupled", "sample"]
    fig, ax = plt.subplots(figsize=(max(6, 0.6 * len(labels)), 4))
    x = np.arange(len(labels))
    for k, m in enumerate(methods):
        t = [by[key].get(m, {}).get("time_s", np.nan) for key in sorted(by)]
        ax.bar(x + (k - 1) * 0.27, t, 0.27, label=m)
    ax.set_xticks(x); ax.set_xticklabels(labels, rotation=90, fontsize=7)
    ax.set_yscale("log"); ax.set_ylabel("time (s)"); ax.legend(); ax.set_title("Problem 1 time")
    fig.tight_layout(); fig.savefig(out / "problem1_time.png", dpi=120); plt.close(fig)
    fig, ax = plt.subplots(figsize=(4.6, 4.2))
    for m, mk in (("nlp", "x"), ("decoupled", "+")):
        xs, ys = [], []
        for key, g in by.items():
            if m in g and "sample" in g:
                xs.append(g[m]["zeta_star"]); ys.append(g["sample"]["zeta_star"])
        ax.scatter(xs, ys, marker=mk, label=f"sample vs {m}")
    lim = ax.get_xlim()
    ax.plot(lim, lim, "k:", lw=0.8)
    ax.axhline(0, color="grey", lw=0.5); ax.axvline(0, color="grey", lw=0.5)
    ax.set_xlabel("ζ* (non-convex Algorithm 1)"); ax.set_ylabel("ζ* (sampler + oracle)")
    ax.legend(); ax.set_title("ζ* on the same cases")
    fig.tight_layout(); fig.savefig(out / "zeta_scatter.png", dpi=120); plt.close(fig)


if __name__ == "__main__":
    main()
