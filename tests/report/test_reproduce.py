"""`conegrasp reproduce` in quick mode: every file is written and the numbers are sane.

The full run (paper settings) is marked slow.
"""

import csv
import math

import pytest

mpimg = pytest.importorskip("matplotlib.image")   # the [view] extra

from conegrasp.data import paper
from conegrasp.report.paper_report import write_report
from conegrasp.report.reproduce import CONFIG, main, render, reproduce

FILES = ["fig08_wedge_zeta_rho.png", "fig09_wedge_r1_trajectory.png", "fig10_wedge_rho_kappa.png",
         "fig12_pipe_zeta_rho.png", "fig13_pipe_rho_kappa.png", "table1_wedge.csv",
         "table1_wedge.md", "table2_pipe.csv", "table2_pipe.md", "report.md", "results.json"]


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    return out, reproduce(out, progress=False, quick=True)


def test_files_written(quick):
    out, r = quick
    for f in FILES:
        assert (out / f).exists() and (out / f).stat().st_size > 0, f
    for f in FILES[:5]:
        img = mpimg.imread(out / f)
        assert img.shape[0] > 300 and img.shape[1] > 500      # a real figure, not a stub


def test_numbers_in_quick_mode(quick):
    _, r = quick
    ex = paper
    W, P = r["results"]["wedge"], r["results"]["pipe"]
    assert W["p1"]["0"]["zeta_star"] == pytest.approx(ex.WEDGE["zeta_rho0"]["value"], abs=2e-6)
    assert W["p1"]["4"]["zeta_star"] == pytest.approx(ex.WEDGE["zeta_rho4"]["value"], abs=2e-6)
    assert P["p1"]["0"]["zeta_star"] == pytest.approx(ex.PIPE["zeta_rho0"]["value"], abs=2e-5)
    assert P["p1"]["3"]["zeta_star"] == pytest.approx(ex.PIPE["zeta_rho3"]["value"], abs=2e-5)
    for rec in (W["p1"]["4"], P["p1"]["3"]):
        assert rec["certificate_ok"] and rec["placements_in_regions"]
    # coarse bisection still brackets the paper's rho^S
    for res, exp in ((W, ex.WEDGE), (P, ex.PIPE)):
        a2 = res["alg2"]
        assert a2["rho1"] <= exp["rho_s"]["value"] + 1e-4 and exp["rho_s"]["value"] <= a2["rho2"] + 1e-4
    assert 11.2 < P["critical_kappa"] < 11.4 and math.isinf(W["critical_kappa"])
    inf_w = [p for p in W["alg3"] if math.isinf(p["kappa"])][0]
    assert inf_w["rho_s"] > 1.2                                   # form-closure
    assert [p for p in P["alg3"] if math.isinf(p["kappa"])][0]["rho_s"] == 0.0
    # the paper's r6* typo is detected by recomputation
    pc = W["paper_point"]
    assert pc["zeta_i_paper_u"][5] < 0 < pc["zeta_i_fixed_r6"][5]


def test_tables_and_report(quick):
    out, _ = quick
    with open(out / "table2_pipe.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) >= 15 and rows[0]["paper_rho"] == "1.5"
    assert float(rows[0]["zeta_star_scaled"]) == pytest.approx(-0.4673, abs=2e-4)
    text = (out / "report.md").read_text()
    for needle in ("Quick mode", "typo", "2.4844", "not unique", "Pentium", "13.84", "24.81",
                   "1.02", "1.52", "κ at which ρ^S reaches 0", "mirror"):
        assert needle in text, needle


def _without_load_line(text: str) -> list:
    return [ln for ln in text.splitlines() if not ln.startswith("Load average")]


def test_render_from_results_json_gives_the_same_report(quick, tmp_path):
    """results.json keeps every number (inf included): re-rendering reproduces report.md."""
    out, _ = quick
    (tmp_path / "results.json").write_bytes((out / "results.json").read_bytes())
    text = render(tmp_path)
    assert _without_load_line(text) == _without_load_line((out / "report.md").read_text())
    assert (tmp_path / "table1_wedge.csv").read_text() == (out / "table1_wedge.csv").read_text()


def test_report_takes_the_paper_statements_from_data(quick, tmp_path, monkeypatch):
    """The errata prose, quotes and machine are read from conegrasp.data.paper, not hard-coded."""
    _, r = quick
    monkeypatch.setitem(paper.ERRATA["table1[8].rho1"], "report", "ERRATUM-T1 {printed}->{correct}")
    monkeypatch.setitem(paper.ERRATA["table1[8].rho1"], "printed", 9.8765)
    monkeypatch.setitem(paper.ERRATA["pipe.S2.range"], "report", "ERRATUM-S2 “{printed}”")
    monkeypatch.setitem(paper.ERRATA["wedge.r_star_rho4[5][0]"], "report",
                        "ERRATUM-R6 {printed} {correct} {zeta_printed:.1e} {zeta_correct:.1e}")
    monkeypatch.setitem(paper.PIPE["kappa_zero"], "quote", "QUOTE-KAPPA")
    monkeypatch.setattr(paper, "PAPER_TIMES_KIND", "MACHINE-KIND")
    text = write_report(tmp_path, r["results"], {}, wall=1.0, jobs=1, config=CONFIG)
    for needle in ("ERRATUM-T1 9.8765->2.4844", "ERRATUM-S2 “π/2 ≤ φ2 ≤ π”", "ERRATUM-R6 −2.5999 −4.0000",
                   "“QUOTE-KAPPA”", "The paper's times are MACHINE-KIND;"):
        assert needle in text, needle
    for gone in ("transposition typo", "**typo in the paper**", "sweep angle", "about 2003"):
        assert gone not in text, gone
    assert (tmp_path / "report.md").read_text() == text


def test_main_writes_and_reports(tmp_path, capsys, monkeypatch):
    import conegrasp.report.reproduce as rp

    calls = {}

    def fake(out, progress, quick, jobs):
        calls.update(out=out, progress=progress, quick=quick, jobs=jobs)
        return {"out_dir": str(out), "files": [], "results": {}, "time": 0.0}

    monkeypatch.setattr(rp, "reproduce", fake)
    assert main(["--out", str(tmp_path), "--quick", "--quiet", "--jobs", "1"]) == 0
    assert calls == {"out": str(tmp_path), "progress": False, "quick": True, "jobs": 1}
    assert "report" in capsys.readouterr().out


@pytest.mark.slow
def test_full_reproduction(tmp_path):
    r = reproduce(tmp_path, progress=False)
    ex = paper
    P = r["results"]["pipe"]
    assert P["alg2"]["rho_s"] == pytest.approx(ex.PIPE["rho_s"]["value"], abs=3e-4)
    assert r["results"]["wedge"]["alg2"]["rho_s"] == pytest.approx(ex.WEDGE["rho_s"]["value"], abs=3e-4)
    assert len(P["alg2"]["iterations"]) == len(ex.TABLE2)
