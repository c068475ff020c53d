"""What a plan writes: its result, the ranked rows (one Parquet file), a grasp file per grasp."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError

PUBLIC = ("rank", "grasp", "stage", "hand", "status", "plan_score", "plan_score_source",
          "screen_score", "rho_nguyen", "rho_upper_regular",
          "pose", "width", "contact_positions", "contact_normals", "contact_faces",
          "contact_mu_s", "force_closure", "zeta0", "mu_min", "quality_normalized",
          "quality_length", "rank_score", "rho_s", "rho_s_rel", "rho_s_certified",
          "rho_s_upper_certified", "rho_s_bracket_ratio", "rho_s_certificate", "rho_s_status",
          "rho_s_evaluations", "pad_contact_fraction", "time", "time_zeta0", "time_mu_min",
          "time_rho_s", "time_certificate", "spec")
"""The columns of a returned row (the Parquet file's, in order)."""


@dataclass
class PlanResult:
    """What :func:`conegrasp.plan.plan` returns.

    Attributes
    ----------
    out : Path or None
        The Parquet file written.
    rows : list of dict
        The returned grasps, ranked (``rank`` 1 first), with the batch's columns.
    candidates : int
        Candidate grasps generated (collision-free, both pads touching).
    screened, force_closure, rho_scored, refined_steps : int
    specs : list of str
        Grasp files written (``emit_specs``).
    time : float
        Wall-clock seconds.
    time_limit_hit : bool
    workers : int
    tried : dict
        What the candidate generation tried and rejected, by reason.
    pictures : list of str
        PNG files of the top grasps (``show``).
    phase_times : dict
        Wall-clock seconds of each phase (candidates, screening, rho_s, refine, final).
    """

    out: Path | None
    rows: list
    candidates: int
    screened: int
    force_closure: int
    rho_scored: int
    refined_steps: int
    specs: list = field(default_factory=list)
    time: float = 0.0
    time_limit_hit: bool = False
    workers: int = 0
    tried: dict = field(default_factory=dict)
    pictures: list = field(default_factory=list)
    phase_times: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The summary as the command line's JSON (rows without their long columns)."""
        keep = ("rank", "grasp", "stage", "plan_score", "plan_score_source", "screen_score", "rho_s",
                "rho_s_certified", "rho_s_upper_certified", "rho_s_rel", "zeta0", "mu_min",
                "quality_normalized", "rank_score", "spec")
        return {"out": None if self.out is None else str(self.out),
                "returned": len(self.rows), "candidates": self.candidates,
                "screened": self.screened, "force_closure": self.force_closure,
                "rho_scored": self.rho_scored, "refined_steps": self.refined_steps,
                "time": self.time, "time_limit_hit": self.time_limit_hit,
                "workers": self.workers, "tried": dict(self.tried), "specs": list(self.specs),
                "pictures": list(self.pictures), "phase_times": dict(self.phase_times),
                "grasps": [{k: r.get(k) for k in keep} for r in self.rows]}


def round_mu_s(v: float) -> float:
    """μ_s as a grasp file writes it (12 significant digits), so an emitted spec scores the same."""
    return float(f"{v:.12g}")


def public_row(r: dict) -> dict:
    """A returned row: the :data:`PUBLIC` columns of a scored row."""
    out = {k: r.get(k) for k in PUBLIC}
    for k in ("rho_s_upper_certified",):   # inf stays inf (no witness up to the cap)
        if out[k] is not None:
            out[k] = float(out[k])
    return out


def _schema():
    import pyarrow as pa

    f64, i64, s, b = pa.float64(), pa.int64(), pa.string(), pa.bool_()
    lf = pa.list_(f64)
    llf = pa.list_(lf)
    types = {"rank": i64, "grasp": i64, "stage": s, "hand": s, "status": s, "plan_score": f64,
             "plan_score_source": s, "screen_score": f64, "rho_nguyen": f64,
             "rho_upper_regular": f64, "pose": lf,
             "width": f64, "contact_positions": llf,
             "contact_normals": llf, "contact_faces": pa.list_(i64), "contact_mu_s": lf,
             "force_closure": b, "zeta0": f64, "mu_min": f64, "quality_normalized": f64,
             "quality_length": f64, "rank_score": f64, "rho_s": f64, "rho_s_rel": f64,
             "rho_s_certified": f64, "rho_s_upper_certified": f64, "rho_s_bracket_ratio": f64,
             "rho_s_certificate": s, "rho_s_status": s, "rho_s_evaluations": i64,
             "pad_contact_fraction": lf, "time": f64, "time_zeta0": f64, "time_mu_min": f64,
             "time_rho_s": f64, "time_certificate": f64, "spec": s}
    return pa.schema([(k, types[k]) for k in PUBLIC])


def write_plan(rows: list, out, meta: dict) -> Path:
    """Write the ranked rows to one Parquet file (``meta`` as JSON in its schema metadata)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out)
    if out.exists() and out.is_dir():
        raise InputError("out", f"{out} is a directory; give a file such as plan.parquet")
    table = pa.Table.from_pylist(rows, schema=_schema())
    table = table.replace_schema_metadata({b"conegrasp.plan": json.dumps(meta, default=str)})
    tmp = out.with_name(f".{out.name}.tmp")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(table, tmp)
        tmp.replace(out)
    except OSError as exc:
        raise InputError("out", f"cannot write {out}: {exc.strerror or exc.__class__.__name__}") from None
    return out


def grasp_spec(row: dict, obj, opts) -> dict:
    """The grasp file of a returned grasp: the object mesh and its contacts, which ``check``,
    ``tolerance`` and ``show`` load into the problem the planner scored."""
    contacts = []
    mus = row.get("contact_mu_s") or [0.0] * len(row["contact_positions"])
    for p, nrm, ms in zip(row["contact_positions"], row["contact_normals"], mus):
        c = {"type": opts.contact, "position": [float(x) for x in p],
             "normal": [float(x) for x in nrm], "mu": float(opts.mu)}
        if opts.contact in ("SFCe", "SFCl"):
            c["mu_s"] = round_mu_s(float(ms))
        contacts.append(c)
    spec = {"name": f"plan-{row['rank']:02d}",
            "description": (f"conegrasp plan: rank {row['rank']}, {opts.hand}, "
                            f"plan_score {row.get('plan_score')}"),
            "units": obj.units, "object": dict(obj.spec), "contacts": contacts}
    if opts.rho_upper is not None:     # the planner's cap; none: the regular radius, as loaded
        spec["rho_upper"] = float(f"{opts.rho_upper:.12g}")
    return spec


def write_specs(rows: list, obj, opts, directory) -> list[str]:
    """One YAML grasp file per row in ``directory`` (``grasp_01.yaml``, ...); sets ``row["spec"]``."""
    import yaml

    d = Path(directory)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError("emit_specs", f"cannot create {d}: {exc.strerror or exc}") from None
    paths = []
    for r in rows:
        p = d / f"grasp_{r['rank']:02d}.yaml"
        text = yaml.safe_dump(grasp_spec(r, obj, opts), sort_keys=False, default_flow_style=None,
                              width=200)
        try:
            p.write_text(text)
        except OSError as exc:
            raise InputError("emit_specs", f"cannot write {p}: {exc.strerror or exc}") from None
        r["spec"] = str(p)
        paths.append(str(p))
    return paths
