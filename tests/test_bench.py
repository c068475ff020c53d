"""Smoke test of the benchmark driver (not a timing test)."""

import json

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


def test_limit_blas_threads_roundtrip():
    from conegrasp.report.bench import limit_blas_threads

    info = limit_blas_threads(None)
    for b in info:
        assert b["before"] == b["after"] >= 1
    if info:
        before = info[0]["before"]
        assert all(b["after"] == 1 for b in limit_blas_threads(1))
        assert all(b["after"] == before for b in limit_blas_threads(before))
