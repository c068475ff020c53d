"""The conegrasp command: the JSON contract (docs/cli.md, "Text and JSON output") and
one-line errors."""

import json
import math
import subprocess
import sys

import pytest

from conegrasp.cli import main


def run(*args):
    p = subprocess.run([sys.executable, "-m", "conegrasp", *args], capture_output=True, text=True,
                       timeout=600)
    return p.returncode, p.stdout, p.stderr


def test_check_json_contract():
    code, out, err = run("check", "wedge", "--rho", "4", "--json")
    assert code == 0, err
    d = json.loads(out)
    for key in ("force_closure", "zeta_star", "twist", "contacts", "kappa", "rho", "method"):
        assert key in d
    assert d["force_closure"] is False
    assert abs(d["zeta_star"] - 5.6618e-2) < 2e-5
    assert len(d["twist"]) == 6 and len(d["contacts"]) == 7
    assert d["oracle"]["verified"] is True


def test_tolerance_json_contract(capsys):
    assert main(["tolerance", "wedge", "--root", "secant", "--json", "--quiet"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert abs(d["rho_s"] - 2.5) < 2e-4
    assert all({"rho1", "rho2", "rho", "zeta_star"} <= set(it) for it in d["iterations"])


def test_tolerance_margin(capsys):
    assert main(["tolerance", "wedge", "--eps-rho", "1e-2", "--margin", "0.01", "--json",
                 "--quiet"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["margin"] == 0.01 and d["rho_s"] < 2.4
    assert all("margin_met" in it for it in d["iterations"])
    assert main(["tolerance", "wedge", "--margin", "0.01", "--method", "global", "--quiet"]) == 2
    err = capsys.readouterr().err
    try:
        import pyscipopt  # noqa: F401
        assert "margin" in err
    except ImportError:          # a core install: the missing [global] extra is named first
        assert "[global]" in err


def test_curve_json_contract(capsys):
    assert main(["curve", "wedge", "--kappa", "1", "3", "inf", "--eps-rho", "1e-3", "--root",
                 "secant", "--json", "--quiet"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["kappa"][:2] == [1.0, 3.0] and len(d["rho_s"]) == 3
    assert d["rho_s"][0] >= d["rho_s"][1] - 1e-3 >= d["rho_s"][2] - 2e-3


@pytest.mark.parametrize("args, field", [
    (["check", "wedge", "--kappa", "0.5"], "kappa"),
    (["check", "wedge", "--rho", "-1"], "rho"),
    (["check", "wedge", "--kappa", "abc"], "kappa"),
    (["check", "no-such-file.yaml"], "spec"),
    (["check", "wedge", "--method", "magic"], "method"),
    (["tolerance", "wedge", "--eps-rho", "0"], "eps_rho"),
])
def test_bad_input_one_line(args, field, capsys):
    code = main(args)
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and field in err and "Traceback" not in err


def test_bad_file_one_line(tmp_path):
    f = tmp_path / "g.yaml"
    f.write_text("contacts:\n  - {type: PCwF, position: [0, 0, 0], normal: [0, 0, 0], mu: 0.5}\n")
    code, out, err = run("check", str(f), "--json")
    assert code == 2 and out == ""
    assert err.strip().count("\n") == 0 and "contacts[0].normal" in err


# ---------------------------------------------------------------------------
# command-line habits: --version, help with defaults, several SPECs, stdin, exit codes
# ---------------------------------------------------------------------------

BOX = """
name: box
contacts:
  - {type: SFCe, position: [-20, 0, 4], normal: [1, 0, 0], mu: 0.4, mu_s: 1.0, surface: plane}
  - {type: SFCe, position: [20, 0, 4], normal: [-1, 0, 0], mu: 0.4, mu_s: 1.0, surface: plane}
  - {type: PCwF, position: [0, 5, -20], normal: [0, 0, 1], mu: 0.4, surface: plane}
"""
# two frictionless fingers: never force-closure
PINCH = """{"name": "pinch", "contacts": [
  {"type": "FPC", "position": [-1, 0, 0], "normal": [1, 0, 0]},
  {"type": "FPC", "position": [1, 0, 0], "normal": [-1, 0, 0]}]}"""


def run_in(stdin, *args):
    p = subprocess.run([sys.executable, "-m", "conegrasp", *args], capture_output=True, text=True,
                       timeout=600, input=stdin)
    return p.returncode, p.stdout, p.stderr


def test_version(capsys):
    import conegrasp

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"conegrasp {conegrasp.__version__}"


def test_help_shows_defaults_and_bench_options(capsys):
    assert main(["check", "--help"]) == 0
    h = " ".join(capsys.readouterr().out.split())   # help lines wrap anywhere
    assert "(default: 1.0)" in h and "(default: 0.0)" in h and "(default: decoupled)" in h
    assert "default 8 for decoupled" in h and "--exit-code" in h
    assert main(["tolerance", "--help"]) == 0
    h = capsys.readouterr().out
    assert "(default: bisection)" in h and "--plot" in h
    assert main(["bench", "--help"]) == 0
    h = capsys.readouterr().out
    assert "--repeats" in h and "(default: 50)" in h and "--only" in h


def test_every_option_has_help():
    import argparse

    from conegrasp.cli import build_parser

    for cmd in ("check", "tolerance", "curve", "show", "bench", "reproduce"):
        p = build_parser(cmd)
        sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
        for action in sub.choices[cmd]._actions:
            assert action.help, f"{cmd} {action.option_strings or action.dest} has no help"


def test_methods_match_search():
    from conegrasp.cli import METHODS
    from conegrasp.problem1 import METHODS as SEARCH_METHODS

    assert METHODS == tuple(SEARCH_METHODS)


def test_several_specs_json_lines_and_exit_code(tmp_path, capsys):
    f = tmp_path / "pinch.json"
    f.write_text(PINCH)
    code = main(["check", "wedge", str(f), "--json", "--exit-code", "--starts", "2"])
    rows = [json.loads(line) for line in capsys.readouterr().out.strip().splitlines()]
    assert [r["spec"] for r in rows] == ["wedge", "pinch"]
    assert [r["force_closure"] for r in rows] == [True, False]
    assert code == 1  # the worst of the two: not force-closure
    assert main(["check", "wedge", "--exit-code"]) == 0
    assert "FORCE-CLOSURE" in capsys.readouterr().out
    # without --exit-code the status is 0 whatever the verdict
    assert main(["check", str(f)]) == 0
    capsys.readouterr()


def test_several_specs_with_a_bad_one(capsys):
    assert main(["check", "wedge", "no-such.yaml", "--json"]) == 2
    out, err = capsys.readouterr()
    assert json.loads(out)["spec"] == "wedge"
    assert err.count("\n") == 1 and "no-such.yaml" in err and "spec" in err


def test_stdin_pipe():
    code, out, err = run_in(BOX, "check", "-", "--json", "--exit-code", "--starts", "2")
    assert code == 0, err
    d = json.loads(out)
    assert d["spec"] == "box" and d["force_closure"] is True


def test_stdin_json_and_bad_input(monkeypatch, capsys):
    import io

    def with_stdin(text, *args):
        monkeypatch.setattr("sys.stdin", io.StringIO(text))
        return main(list(args))

    assert with_stdin(PINCH, "check", "-", "--exit-code") == 1
    assert capsys.readouterr().out.startswith("pinch: NOT FORCE-CLOSURE")
    assert with_stdin("", "check", "-") == 2
    err = capsys.readouterr().err
    assert "spec" in err and err.count("\n") == 1
    assert with_stdin("contacts: [", "check", "-") == 2
    assert "malformed YAML" in capsys.readouterr().err
    assert with_stdin(BOX, "check", "-", "-") == 2
    capsys.readouterr()


def test_check_quiet_is_git_diff_quiet(capsys):
    assert main(["check", "wedge", "--rho", "4", "--quiet"]) == 1
    assert main(["check", "wedge", "-q"]) == 0
    assert capsys.readouterr().out == ""


def test_exit_code_undecided(monkeypatch, capsys):
    import conegrasp.cli as cli

    assert cli.verdict_code("check", {"force_closure": None}) == cli.EXIT_UNDECIDED == 4
    assert cli.verdict_code("tolerance", {"rho_s": 0.0, "status": "bisection"}) == 4
    assert cli.verdict_code("tolerance", {"rho_s": 0.0, "status": "not force-closure at rho = 0"}) == 1
    assert cli.verdict_code("tolerance", {"rho_s": 2.5, "status": "secant"}) == 0
    real = cli.cmd_check

    def undecided(args, spec):
        d = real(args, spec)
        d["force_closure"] = None
        return d

    monkeypatch.setattr(cli, "cmd_check", undecided)
    assert main(["check", "wedge", "--exit-code", "--json"]) == 4
    capsys.readouterr()


def test_text_certified_at_rho0(capsys):
    assert main(["check", "wedge"]) == 0
    out = capsys.readouterr().out
    assert "(certified: fixed contacts at rho = 0, verified forces)" in out
    assert "not a proof" not in out
    assert main(["check", "wedge", "--rho", "1", "--starts", "2"]) == 0
    assert "not a proof over the regions" in capsys.readouterr().out


def test_tolerance_text_and_json(capsys):
    from conegrasp.cli import text_tolerance

    assert main(["tolerance", "wedge", "--root", "secant", "--eps-rho", "1e-2", "--json", "--quiet"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "secant" and "root" not in d and d["zero_band"] > 0
    assert all(it["in_band"] is False for it in d["iterations"])  # none near zeta* = 0 here
    t = text_tolerance(d)
    assert "verdict at r*" in t and "sets rho1 = rho only on a force-closure answer" in t
    assert "proven:" in t and d["rho_s"] <= (d["rho_s_upper_certified"] or math.inf)
    assert all(it["verdict"] in t for it in d["iterations"])
    d["rho_upper"] = 33.01562118716424  # printed to what it means
    assert "rho^U = 33.0156," in text_tolerance(d) and "33.01562118" not in text_tolerance(d)
    # a loop within the tolerance band is marked and explained
    d["iterations"][0]["zeta_star"] = -2.5e-12
    t = text_tolerance(d)
    assert "(*)" in t and "tolerance band" in t


def test_curve_unresolved_kappa_crit(capsys):
    from conegrasp.cli import text_curve

    d = {"spec": "squeeze", "time": 1.0, "kappa": [1.0], "rho_s": [0.5], "form_closure": False,
         "critical_kappa": 2810746.465691, "critical_kappa_resolved": False,
         "kappa_resolution": 5e4}
    t = text_curve(d)
    assert "beyond solver resolution" in t and "2810746.465691" not in t and "> 5e+04" in t
    d.update(critical_kappa=11.30834, critical_kappa_resolved=True)
    assert "stops being force-closure at kappa = 11.3083" in text_curve(d)


def test_kappa_resolution_threshold():
    from conegrasp.problem2 import KAPPA_RESOLUTION_FACTOR, kappa_resolution
    from conegrasp.numerics import DEFAULT

    # the pipe: mu0 = 0.4, no torsion: 0.4 / (100 * 1e-7) = 4e4, far above its kappa_crit 11.3
    assert kappa_resolution(example_problem("pipe")) == pytest.approx(
        0.4 / (KAPPA_RESOLUTION_FACTOR * DEFAULT.decision))


def example_problem(name):
    from conegrasp.data.examples import example

    return example(name)


def test_show_command(tmp_path, capsys):
    pytest.importorskip("matplotlib")          # the [view] extra
    out = tmp_path / "w.png"
    assert main(["show", "wedge", "--rho", "4", "--out", str(out), "--dpi", "60", "--exit-code",
                 "--view", "30", "-40"]) == 1
    assert out.stat().st_size > 5000 and f"view written to {out}" in capsys.readouterr().out
    assert main(["show", "wedge", "--out", str(tmp_path / "w.bmp")]) == 2
    err = capsys.readouterr().err
    assert "out" in err and err.count("\n") == 1


def test_tolerance_plot(tmp_path, capsys):
    mpimg = pytest.importorskip("matplotlib.image")   # the [view] extra

    p1 = tmp_path / "tol.png"
    assert main(["tolerance", "wedge", "--root", "secant", "--eps-rho", "1e-2", "--quiet",
                 "--plot", str(p1), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["plot"] == str(p1)
    img = mpimg.imread(p1)
    assert img.shape[0] > 300 and img[..., :3].std() > 0.05


def test_bench_through_the_cli(capsys):
    assert main(["bench", "--only", "oracle", "--repeats", "1", "--qhull-repeats", "1",
                 "--edges", "4", "--json"]) == 0
    assert "oracle" in json.loads(capsys.readouterr().out)
    assert main(["bench", "--edges", "2"]) == 2


# ---------------------------------------------------------------------------
# curve --exit-code: each kappa read as tolerance reads its one; a verified failure decides
# ---------------------------------------------------------------------------

def _curve(capsys, *args):
    code = main(["curve", *args, "--eps-rho", "1e-2", "--root", "secant", "--json", "--quiet",
                 "--exit-code"])
    return code, json.loads(capsys.readouterr().out)


def test_curve_exit_code_mapping():
    from conegrasp.cli import verdict_code

    def curve(*points):
        return {"per_kappa": [{"rho_s": r, "status": s} for r, s in points]}

    fc, nfc = (2.5, "secant"), (0.0, "not force-closure at rho = 0")
    und = (0.0, "undecided at rho = 0")
    assert verdict_code("curve", curve(fc, fc)) == 0
    assert verdict_code("curve", curve(fc, nfc)) == 1
    assert verdict_code("curve", curve(fc, und)) == 4
    # one verified failure refutes "force-closure at every kappa", whatever the rest says
    assert verdict_code("curve", curve(und, nfc, fc)) == 1
    assert verdict_code("curve", curve((0.0, "quality margin not met at rho = 0"))) == 4
    assert verdict_code("curve", curve()) == 4


def test_curve_exit_code_force_closure(capsys):
    # the wedge is form-closure: rho^S > 0 at every kappa, even without friction
    code, d = _curve(capsys, "wedge", "--kappa", "1", "inf")
    assert code == 0 and min(d["rho_s"]) > 0
    assert main(["curve", "--help"]) == 0
    h = " ".join(capsys.readouterr().out.split())
    assert "--exit-code exit status carries the verdict over the curve" in h


def test_curve_exit_code_refuted_and_undecided(capsys):
    from conegrasp.cli import text_curve
    from conegrasp.data.examples import example
    from conegrasp.oracle import Oracle
    from conegrasp.problem2 import critical_kappa

    # the pipe stops being force-closure at kappa_crit = 11.31: past it a verified twist at rho = 0
    code, d = _curve(capsys, "pipe", "--kappa", "20")
    assert code == 1 and d["per_kappa"][0]["status"] == "not force-closure at rho = 0"
    assert main(["curve", "pipe", "--kappa", "20", "--json", "--quiet"]) == 0
    capsys.readouterr()
    # just past kappa_crit the margin is below the oracle's decision tolerance: undecided
    p = example("pipe")
    ck, oracle = critical_kappa(p), Oracle(value=False)
    near = [ck * (1 + e) for e in (1e-8, 3e-9, 3e-8, 1e-7)]
    near = [k for k in near if oracle.test(p.grasp, k).force_closure is None]
    if not near:
        pytest.skip("the oracle decides every kappa near kappa_crit (no undecided case to run)")
    code, d = _curve(capsys, "pipe", "--kappa", repr(near[0]))
    assert code == 4 and d["per_kappa"][0]["status"] == "undecided at rho = 0"
    assert "(undecided at rho = 0)" in text_curve(d)
    # with a refuted kappa beside it the curve is refuted
    code, _ = _curve(capsys, "pipe", "--kappa", repr(near[0]), "20")
    assert code == 1


def test_eps_rho_is_one_name_with_tol_a_hidden_alias(capsys):
    for cmd in ("tolerance", "curve", "batch"):
        assert main([cmd, "--help"]) == 0
        h = capsys.readouterr().out
        assert "--eps-rho" in h and "--tol" not in h, cmd
    base = ["tolerance", "wedge", "--root", "secant", "--json", "--quiet"]
    assert main(base + ["--eps-rho", "0.05"]) == 0
    new = json.loads(capsys.readouterr().out)
    assert main(base + ["--tol", "0.05"]) == 0
    old = json.loads(capsys.readouterr().out)
    assert new["eps_rho"] == old["eps_rho"] == 0.05 and new["rho_s"] == old["rho_s"]
    assert main(["curve", "wedge", "--kappa", "1", "--tol", "nope"]) == 2
    err = capsys.readouterr().err
    assert "eps_rho: not a number" in err and err.count("\n") == 1
