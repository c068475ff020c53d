"""The text form of the commands' JSON objects (what ``conegrasp check``, ``tolerance`` and
``curve`` print without ``--json``): each reads the dict its result's ``to_dict`` wrote."""

from __future__ import annotations

import math


def _fmt(x, spec=".6e"):
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    return format(x, spec)


def _num(x) -> str:
    """A parameter as given (κ, ρ, ε): up to 6 significant digits, inf spelled out."""
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    return "inf" if math.isinf(x) else f"{x:.6g}"


def _certified_text(d) -> str:
    """The parenthesis after the verdict: what the verdict rests on."""
    o = d["oracle"]
    if d["force_closure"] and d["rho"] == 0 and o["evidence"] == "forces" and o["verified"]:
        # ρ = 0: the contacts are fixed, and the oracle's forces at them are the proof
        return " (certified: fixed contacts at rho = 0, verified forces)"
    c = d.get("certificate")
    if c is not None and c["status"] == "proven":
        return " (proven for every placement of the regions)"
    if c is not None and c["status"] == "not force-closure":
        return " (certified: a verified witness of the proof's branching)"
    if d["certified"]:
        return " (certified)"
    if d["force_closure"]:
        return " (no worse placement found; not a proof over the regions)"
    if c is not None and d["force_closure"] is None:
        return f" (the proof over the regions stopped: {c['reason']})"
    return ""


def text_check(d) -> str:
    lines = [f"{d['spec']}: {d['verdict'].upper()}{_certified_text(d)}",
             f"  kappa = {_num(d['kappa'])}, rho = {_num(d['rho'])}, method = {d['method']}, "
             f"time = {d['time']:.3f} s",
             f"  zeta* = {_fmt(d['zeta_star'])}   bracket [{_fmt(d['zeta_star_lower'])}, "
             f"{_fmt(d['zeta_star_upper'])}]"]
    band = d.get("zero_band")
    if band is not None and abs(d["zeta_star"]) <= d.get("decision_band", band):
        lines.append(f"  |zeta*| is within the tolerance band {d['decision_band']:.1e}: a local "
                     "search cannot tell such a zeta* from 0, so the answer is undecided unless a "
                     "verified consistent twist proves not force-closure")
    lines += ["  u* = [" + " ".join(f"{v:+.5f}" for v in d["twist"]) + "]",
              "  worst placement r*:"]
    for c in d["per_contact"]:
        lines.append(f"    {c['name']:>4} {c['type']:<5} [" + " ".join(f"{v:9.4f}" for v in c["placed"])
                     + f"]  moved {c['displacement']:.4f}  zeta_i = {c['zeta_i']:+.4e}")
    o = d["oracle"]
    lines.append(f"  oracle at r*: {o['verdict']}, evidence = {o['evidence']}, verified = {o['verified']}")
    if o["evidence"] == "forces":
        lines.append(f"    wrench residual {o['wrench_residual']:.2e}, cone violation {o['cone_violation']:.2e}")
    elif o["evidence"] == "twist":
        lines.append(f"    min_i zeta_i(u) = {o['twist_margin']:+.3e} (>= 0: consistent motion)")
    c = d.get("certificate")
    if c is not None:
        line = (f"  proof over the regions: {c['status']} ({c['products']} products, "
                f"{c['solves']} SOCPs, {c['time']:.2f} s; evidence verified = {c['verified']})")
        if c.get("witness"):
            line += f"; witness moved {c['witness']['displacement']:.6g}"
        lines.append(line)
    if d.get("out"):
        lines.append(f"  view written to {d['out']}")
    return "\n".join(lines)


def text_tolerance(d) -> str:
    if d.get("method") == "global":
        lo, hi = d["rho_s_lower"], d["rho_s_upper_certified"]
        return (f"{d['spec']}: rho^S = {_fmt(d['rho_s'], '.6f')} (the proven lower end); "
                f"bracket [{_fmt(lo, '.6f')}, {_fmt(hi, '.6f')}], status: {d['status']}, "
                f"kappa = {_num(d['kappa'])}, time = {d['time']:.2f} s\n  proven: {d['proven']}")
    lines = [f"{d['spec']}: rho^S = {d['rho_s']:.4f}  (kappa = {_num(d['kappa'])}, "
             f"rho^U = {_num(d['rho_upper'])}, eps = {_num(d['eps_rho'])}, {d['status']}, "
             f"{d['evaluations']} runs of Algorithm 1, {d['time']:.2f} s)",
             f"  bracket [rho1, rho2] = [{d['rho1']:.6f}, {d['rho2']:.6f}]",
             f"  proven: {d['proven']}"]
    c = d.get("certificate")
    if c is not None:
        lines.append(f"  proof over the regions: {c['status']}, {c['time']:.2f} s "
                     f"({len(c['attempts'])} radii tried; evidence verified = {c['verified']})"
                     + (f"; upper/lower = {c['ratio']:.4f}" if c.get("ratio") else ""))
    if d.get("margin"):
        lines.insert(1, f"  quality margin: every placement keeps zeta* <= -{d['margin']:g} "
                        f"(rho^S(delta), delta = {d['margin']:g})")
    if d.get("undecided_from") is not None:
        lines.append(f"  undecided (counted as not force-closure) from rho = {d['undecided_from']:.6g}")
    if d.get("rho_upper_source") == "grasp size":
        lines.append("  note: rho^U came from the grasp size (every surface is unbounded; give "
                     "plane polygons, a mesh or --rho-upper for an object-based rho^U)")
    if d["iterations"]:
        dband = d.get("decision_band")
        lines.append("  loop    rho1      rho2      rho       zeta*        verdict at r*")
        near = False
        for it in d["iterations"]:
            z = it["zeta_star"]
            mark = ""
            if dband is not None and (abs(z) <= dband or it.get("verdict") == "undecided"):
                mark, near = "  (*)", True
            if it.get("margin_met") is False and it.get("verdict") == "force-closure":
                mark += f"  (zeta* > -{d['margin']:g}: margin not met)"
            lines.append(f"  {it['loop']:>4}  {it['rho1']:.4f}  {it['rho2']:.4f}  {it['rho']:.4f}  "
                         f"{z:+.4e}  {it.get('verdict', '-')}{mark}")
        lines.append("  a loop sets rho1 = rho only on a force-closure answer"
                     + (" with zeta* <= -delta" if d.get("margin") else "")
                     + "; not force-closure and undecided set rho2 = rho (undecided counts as "
                       "unsafe)")
        if near:
            lines.append(f"  (*) tolerance band: |zeta*| <= {dband:.1e}; a force-closure answer "
                         "there would be undecided, a verified twist still proves not force-closure")
    if d.get("plot"):
        lines.append(f"  plot written to {d['plot']}")
    return "\n".join(lines)


def text_curve(d) -> str:
    lines = [f"{d['spec']}: rho^S - kappa curve ({d['time']:.1f} s)", "    kappa      rho^S"]
    per = d.get("per_kappa") or [{}] * len(d["kappa"])
    for k, r, pk in zip(d["kappa"], d["rho_s"], per):
        st = pk.get("status")
        # how the search ended, when it is more than "the bracket closed" (e.g. why rho^S = 0)
        note = f"  ({st})" if st and st not in ("bisection", "secant") else ""
        lines.append(f"  {_num(k):>8}   {r:.4f}{note}")
    fc = {True: "yes", False: "no", None: "unknown"}[d["form_closure"]]
    lines.append(f"  form-closure (rho^S > 0 as kappa -> inf): {fc}")
    ck = d["critical_kappa"]
    ck = float(ck) if isinstance(ck, str) else ck   # JSON writes κ = ∞ as "inf"
    if ck is None:
        pass
    elif math.isinf(ck):
        lines.append("  the nominal grasp stays force-closure for every kappa")
    elif not d.get("critical_kappa_resolved", True):
        lines.append(f"  the nominal grasp stays force-closure up to kappa = "
                     f"{d['kappa_resolution']:.0e} at least: kappa_crit > {d['kappa_resolution']:.0e} "
                     f"(beyond solver resolution; the bisection stopped at {ck:.3g}, where mu0/kappa "
                     "is below what the oracle can tell from zero friction)")
    else:
        lines.append(f"  the nominal grasp stops being force-closure at kappa = {ck:.4f}")
    if d.get("plot"):
        lines.append(f"  plot written to {d['plot']}")
    return "\n".join(lines)


# ---------------------------------------------------------------------------
