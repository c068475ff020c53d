"""Smoke test of the benchmark driver (not a timing test)."""

import json

import pytest

from conegrasp.report.bench import main


def test_bench_oracle_section_json(capsys):
    rc = main(["--only", "oracle", "--repeats", "1", "--qhull-repeats", "1", "--edges", "4",
               "--json"])
    assert rc == 0
    rep = json.loads(capsys.readouterr().out)
    rows = rep["oracle"]
    assert {r["method"] for r in rows} == {"oracle verdict", "oracle zeta*", "qhull FC 4-edge"}
    by = {(r["grasp"], r["method"]): r for r in rows}
    assert by[("wedge rho=0", "oracle verdict")]["force_closure"] is True
    assert by[("wedge r*(rho=4)", "oracle zeta*")]["force_closure"] is False
    # the oracle's ζ* lies in the qhull bracket on both grasps
    for g in ("wedge rho=0", "wedge r*(rho=4)"):
        q, o = by[(g, "qhull FC 4-edge")], by[(g, "oracle zeta*")]
        assert q["zeta_lower"] - 1e-9 <= o["zeta_star"] <= q["zeta_upper"] + 1e-9
    assert rep["paper"]["alg2_time"] == 13.84


def test_bench_text_and_bad_args(capsys):
    assert main(["--only", "oracle", "--repeats", "1", "--qhull-repeats", "1", "--edges", "4"]) == 0
    out = capsys.readouterr().out
    assert "(a) fixed-contact oracle" in out and "qhull FC 4-edge" in out
    assert main(["--edges", "2"]) == 2
    assert main(["--repeats", "0"]) == 2
    assert main(["--no-such-option"]) == 2


def test_blas_threads_limits_inside_and_restores_after():
    """numerics.blas_threads, the one BLAS thread limit (bench, batch and single_blas_thread use it)."""
    from conegrasp.numerics import blas_threads, single_blas_thread
    from conegrasp.report.bench import blas_thread_counts

    before = blas_thread_counts()
    if not before:
        pytest.skip("threadpoolctl finds no BLAS library in this process")
    with blas_threads(1):
        assert set(blas_thread_counts().values()) == {1}
        with blas_threads(None):  # None leaves the setting alone
            assert set(blas_thread_counts().values()) == {1}
    assert blas_thread_counts() == before
    assert single_blas_thread(blas_thread_counts)() == {k: 1 for k in before}
    assert blas_thread_counts() == before
    for bad in (0, -1, 1.5):
        with pytest.raises(ValueError, match="blas_threads"):
            with blas_threads(bad):
                pass


def test_bench_reports_blas_threads_and_restores_them(capsys):
    from conegrasp.report.bench import blas_thread_counts

    before = blas_thread_counts()
    assert main(["--only", "oracle", "--repeats", "1", "--qhull-repeats", "1", "--edges", "4",
                 "--json", "--blas-threads", "1"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert [b["before"] for b in rep["blas_threads"]] == list(before.values())
    assert all(b["after"] == 1 for b in rep["blas_threads"])
    assert blas_thread_counts() == before


def test_paper_slsqp_baseline_finds_the_worst_placement_and_is_reported():
    # the baseline of section (b): the paper's (40) by plain SLSQP (finite differences,
    # unscaled); two starts here (the benchmark runs 20)
    from conegrasp.data.examples import wedge_problem
    from conegrasp.report.bench import paper_slsqp, render

    u, ps, z = paper_slsqp(wedge_problem(), 1.0, 4.0, starts=2)
    assert z == pytest.approx(5.6618e-02, abs=2e-4)      # the paper's zeta*(rho = 4)
    rows = [{"method": "decoupled", "median_s": 0.1, "min_s": 0.1, "cpu_s": 0.1, "repeats": 3,
             "force_closure": False, "zeta_star": z, "paper_zeta_star": z, "paper_time_s": 1.0},
            {"method": "paper-slsqp", "median_s": 12.0, "min_s": 12.0, "cpu_s": 12.0,
             "repeats": 1, "force_closure": False, "zeta_star": z, "paper_zeta_star": z,
             "paper_time_s": 1.0, "baseline": True}]
    text = render({"machine": "m", "load": "0", "algorithm1": rows})
    assert "decoupled is 120x faster than the baseline (target >= 100x)" in text


def test_bench_reports_progress_per_case_on_stderr(capsys):
    assert main(["--only", "oracle", "algorithm2", "--repeats", "1", "--qhull-repeats", "1",
                 "--edges", "4", "--roots", "secant", "--json"]) == 0
    cap = capsys.readouterr()
    lines = [l for l in cap.err.splitlines() if l.startswith("[bench ")]
    # 2 grasps x (verdict, zeta*, qhull) + one Algorithm-2 root
    assert len(lines) == 7, cap.err
    assert any("(c) Algorithm 2 (secant" in l for l in lines)
    json.loads(cap.out)  # stdout stays the report alone
    assert main(["--only", "oracle", "--repeats", "1", "--qhull-repeats", "1", "--edges", "4",
                 "--quiet"]) == 0
    assert "[bench " not in capsys.readouterr().err
