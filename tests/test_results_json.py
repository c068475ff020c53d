"""Results write themselves: ``to_dict()`` / ``to_json()`` are the CLI's JSON, in JSON types only;
``_repr_html_`` shows a small table; ``tolerance`` rows carry ``in_band``."""

import importlib
import json
import math

import pytest

import conegrasp as cg
from conegrasp.cli import main


def _capture(monkeypatch, module: str, name: str) -> list:
    """Every result the CLI gets from ``module.name`` (the CLI imports it at call time)."""
    mod = importlib.import_module(module)
    orig, got = getattr(mod, name), []

    def wrapper(*args, **kw):
        got.append(orig(*args, **kw))
        return got[-1]

    monkeypatch.setattr(mod, name, wrapper)
    return got


def _json_types_only(x, path="$"):
    """Only dict (str keys), list, str, int, float (finite), bool and None, all the way down."""
    if isinstance(x, dict):
        for k, v in x.items():
            assert isinstance(k, str), path
            _json_types_only(v, f"{path}.{k}")
    elif isinstance(x, list):
        for i, v in enumerate(x):
            _json_types_only(v, f"{path}[{i}]")
    else:
        assert x is None or type(x) in (str, int, float, bool), (path, type(x))
        assert not isinstance(x, float) or math.isfinite(x), path


def _same(a, b, path="$"):
    """Equal JSON values; floats to round-off (quality_normalized is recomputed)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), (path, set(a) ^ set(b))
        for k in a:
            _same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{path}[{i}]")
    elif isinstance(a, float) and isinstance(b, float):
        assert a == pytest.approx(b, rel=1e-9, abs=1e-15), (path, a, b)
    else:
        assert a == b and type(a) is type(b), (path, a, b)


def _cli_json(capsys, argv):
    code = main(argv)
    out = capsys.readouterr().out
    assert code in (0, 1, 4), out
    return json.loads(out)


@pytest.mark.parametrize("argv", [
    ["check", "wedge", "--rho", "4"],                    # not force-closure: a verified twist
    ["check", "wedge", "--rho", "1", "--starts", "2"],   # force-closure by the local search
    ["check", "pipe"],                                   # fixed contacts: certified forces
])
def test_check_json_is_the_results_to_json(argv, capsys, monkeypatch):
    got = _capture(monkeypatch, "conegrasp.problem1", "solve_problem1")
    cli = _cli_json(capsys, argv + ["--json"])
    (res,) = got
    d = res.to_dict()
    _json_types_only(d)
    _same(json.loads(res.to_json()), cli)
    _same(d, json.loads(json.dumps(d, allow_nan=False)))
    assert cli["oracle"] == res.oracle.to_dict() and cli["units"] == "mm"
    assert d["zeta_star_upper"] is None or math.isfinite(d["zeta_star_upper"])
    assert len(d["twist"]) == 6 and len(d["contacts"]) == res.placement.shape[0]


def test_tolerance_json_is_the_results_to_json(capsys, monkeypatch):
    got = _capture(monkeypatch, "conegrasp.problem2", "solve_problem2")
    cli = _cli_json(capsys, ["tolerance", "wedge", "--root", "secant", "--eps-rho", "1e-2",
                             "--certify", "--certify-time", "2", "--json", "--quiet"])
    (res,) = got
    assert res.certificate is not None    # certify_result updated the very result in place
    d = res.to_dict()
    _json_types_only(d)
    assert cli == {**json.loads(res.to_json()), "rho_upper_source": "file"}
    assert cli["certificate"] == json.loads(res.certificate.to_json())
    assert set(cli) == {
        "spec", "rho_s", "rho1", "rho2", "kappa", "rho_upper", "eps_rho", "method", "status",
        "zeta_star_at_0", "zeta_star_at_rho_upper", "iterations", "evaluations", "time",
        "rho_s_upper_certified", "rho_s_lower_certified", "proven", "undecided_from",
        "rechecks", "recheck_iterations", "zero_band", "decision_band", "margin",
        "certificate", "rho_s_certified", "bracket_ratio", "units", "mesh_repairs", "witness",
        "rho_upper_source"}
    assert "root" not in cli and "rho_s_upper" not in cli and cli["eps_rho"] == 0.01
    assert not hasattr(res, "rho_s_upper")
    assert cli["rho_s"] <= cli["rho_s_upper_certified"]
    assert all(it["in_band"] is (abs(it["zeta_star"]) <= cli["decision_band"])
               for it in cli["iterations"] + cli["recheck_iterations"])


def test_tolerance_and_curve_json_on_the_pipe(capsys, monkeypatch):
    # past kappa_crit = 11.3 the nominal pipe grasp fails: a verified witness at rho = 0
    got = _capture(monkeypatch, "conegrasp.problem2", "solve_problem2")
    cli = _cli_json(capsys, ["tolerance", "pipe", "--kappa", "20", "--json", "--quiet"])
    (res,) = got
    assert cli == {**json.loads(res.to_json()), "rho_upper_source": "file"}
    assert cli["status"] == "not force-closure at rho = 0" and cli["witness"]["verified"]
    assert cli["rho_s_upper_certified"] == 0.0 and "certificate" not in cli
    monkeypatch.undo()
    got = _capture(monkeypatch, "conegrasp.problem2", "solve_problem3")
    cli = _cli_json(capsys, ["curve", "pipe", "--kappa", "20", "--json", "--quiet"])
    (curve,) = got
    assert cli == json.loads(curve.to_json()) == curve.to_dict()
    assert cli["critical_kappa"] == pytest.approx(11.3083, abs=1e-4)
    assert cli["critical_kappa_resolved"] is True and cli["method"] == "decoupled"


def test_curve_json_with_infinite_kappa(capsys, monkeypatch):
    got = _capture(monkeypatch, "conegrasp.problem2", "solve_problem3")
    argv = ["curve", "wedge", "--kappa", "1", "inf", "--eps-rho", "5e-2", "--root", "secant",
            "--margin", "0", "--json", "--quiet"]
    cli = _cli_json(capsys, argv)
    (curve,) = got
    d = curve.to_dict()
    _json_types_only({k: v for k, v in d.items() if k not in ("kappa", "critical_kappa")})
    assert cli == json.loads(curve.to_json()) == d
    # κ = ∞ is written as the CLI always wrote it: the string "inf"
    assert d["kappa"] == [1.0, "inf"] and d["critical_kappa"] == "inf"
    assert d["form_closure"] is True and d["per_kappa"][1]["kappa"] == "inf"
    assert [r.eps_rho for r in curve.per_kappa] == [0.05, 0.05]
    # the text output reads the same dict
    from conegrasp.cli import text_curve

    assert "stays force-closure for every kappa" in text_curve(cli)


def test_global_tolerance_json(capsys, monkeypatch):
    pytest.importorskip("pyscipopt")
    got = _capture(monkeypatch, "conegrasp.problem2", "solve_problem2_global")
    cli = _cli_json(capsys, ["tolerance", "wedge", "--method", "global", "--eps-rho", "0.5",
                             "--time-limit", "30", "--json", "--quiet"])
    (res,) = got
    assert cli == {**json.loads(res.to_json()), "rho_upper_source": "file"}
    assert set(cli) == {"spec", "kappa", "method", "rho_s", "rho_s_lower",
                        "rho_s_lower_certified", "rho_s_upper_certified", "width", "rho_upper",
                        "eps_rho", "status", "time_limit_hit", "proven", "iterations", "time",
                        "units", "mesh_repairs", "rho_upper_source"}
    assert cli["rho_s_lower"] == cli["rho_s_lower_certified"] == cli["rho_s"]
    assert cli["rho_s_lower"] <= 2.5 <= cli["rho_s_upper_certified"] + 1e-9
    assert cli["width"] == pytest.approx(cli["rho_s_upper_certified"] - cli["rho_s_lower"])
    # the text and the exit status read the proven upper end from rho_s_upper_certified
    from conegrasp.cli import text_tolerance, verdict_code

    hi = cli["rho_s_upper_certified"]
    assert f", {hi:.6f}], status: {cli['status']}" in text_tolerance(cli)
    assert verdict_code("tolerance", cli) == 0
    assert verdict_code("tolerance", {**cli, "rho_s_lower": None, "rho_s_upper_certified": 0.0}) == 1


def test_in_band_marks_rows_within_the_decision_band(wedge):
    res = cg.solve_problem2(wedge, 1.0, 4.0, 5e-2, root="secant")
    band = res.to_dict()["decision_band"]
    rows = [{"loop": 1, "rho1": 0.0, "rho2": 4.0, "rho": 2.0, "zeta_star": -1e-14,
             "verdict": "not force-closure"},
            {"loop": 2, "rho1": 0.0, "rho2": 2.0, "rho": 1.0, "zeta_star": -0.5 * band,
             "verdict": "undecided"},
            {"loop": 3, "rho1": 1.0, "rho2": 2.0, "rho": 1.5, "zeta_star": -2.0 * band,
             "verdict": "force-closure"},
            {"loop": 4, "rho1": 1.5, "rho2": 2.0, "rho": 1.75, "zeta_star": 0.01,
             "verdict": "not force-closure"}]
    d = cg.Problem2Result(**{**res.__dict__, "iterations": rows}).to_dict()
    assert [r["in_band"] for r in d["iterations"]] == [True, True, False, False]
    assert "in_band" not in rows[0]     # the result's own rows are left as they are
    assert band == pytest.approx(wedge.grasp.scale() * 1e-8)


def test_to_dict_needs_the_problem(wedge):
    res = cg.solve_problem2(wedge, 1.0, 4.0, 5e-2, root="secant")
    bare = cg.Problem2Result(**{**res.__dict__, "problem": None})
    with pytest.raises(ValueError, match="problem"):
        bare.to_dict()
    assert bare.to_dict(wedge) == res.to_dict()


def test_html_tables(wedge):
    r1 = cg.solve_problem1(wedge, 1.0, 4.0, n_starts=2)
    h = r1._repr_html_()
    assert h.startswith("<table>") and "not force-closure (certified)" in h
    assert f"{r1.zeta_star:.6g}" in h and "ρ" in h and "time (s)" in h
    r2 = cg.solve_problem2(wedge, 1.0, 4.0, 5e-2, root="secant")
    h = r2._repr_html_()
    assert f"[{r2.rho1:.6g}, {r2.rho2:.6g}]" in h and f"{r2.rho_s:.6g}" in h
    # without a proof over the regions only the nominal grasp is proven (0), up to the witness
    assert r2.rho_s_lower_certified == 0.0 and f"[0, {r2.rho_s_upper_certified:.6g}]" in h
    curve = cg.solve_problem3(wedge, [1.0, math.inf], 4.0, 5e-2, root="secant")
    h = curve._repr_html_()
    assert "ρ^S(κ = inf)" in h and "κ_crit" in h and "<td style=\"text-align:left\">inf</td>" in h
    o = cg.Oracle().test(wedge.grasp, 1.0)
    assert "force-closure" in o._repr_html_() and o.to_dict()["evidence"] == "forces"
    _json_types_only(o.to_dict())
    assert json.loads(o.to_json()) == o.to_dict()


def test_proofs_write_json(wedge):
    from conegrasp.proof import certify_regions

    pr = certify_regions(wedge, 0.5, 1.0, time_limit=2.0)
    assert json.loads(pr.to_json()) == json.loads(json.dumps(pr.to_dict()))
    assert pr._repr_html_().startswith("<table>") and pr.status in pr._repr_html_()
    assert json.loads(pr.to_json())["status"] == pr.status
