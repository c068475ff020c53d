"""The conegrasp command: JSON contract of DESIGN.md and one-line errors."""

import json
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


def test_curve_json_contract(capsys):
    assert main(["curve", "wedge", "--kappa", "1", "3", "inf", "--tol", "1e-3", "--root",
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
    (["tolerance", "wedge", "--tol", "0"], "eps_rho"),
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
