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


def _blas_threads():
    """{library path: threads} of every BLAS that threadpoolctl sees (numpy's, scipy's)."""
    import scipy.linalg  # noqa: F401  (load scipy's BLAS too)
    from threadpoolctl import threadpool_info

    return {i["filepath"]: i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}


def test_limit_blas_threads_roundtrip():
    from conegrasp.report.bench import limit_blas_threads

    seen = _blas_threads()
    if not seen:
        pytest.skip("no BLAS that threadpoolctl can control is loaded (numpy without a "
                    "known BLAS): there is nothing to limit")
    from threadpoolctl import threadpool_limits

    info = limit_blas_threads(None)               # only reports
    assert sorted(b["library"] for b in info) == sorted(path.rsplit("/", 1)[-1] for path in seen)
    assert sorted(b["before"] for b in info) == sorted(seen.values())
    assert all(b["before"] == b["after"] for b in info)
    original = threadpool_limits(limits=None)     # records every library's setting
    try:
        out = limit_blas_threads(1)
        assert all(b["after"] == 1 for b in out)
        assert set(_blas_threads().values()) == {1}   # what threadpoolctl itself now reports
        back = limit_blas_threads(max(seen.values()))
        assert all(b["before"] == 1 for b in back)
    finally:
        original.restore_original_limits()
    assert _blas_threads() == seen


def test_single_blas_thread_limits_inside_and_restores():
    from conegrasp.numerics import single_blas_thread

    seen = _blas_threads()
    if not seen:
        pytest.skip("no BLAS that threadpoolctl can control is loaded: nothing to limit")

    @single_blas_thread
    def inside(x):
        return _blas_threads(), x * 2

    during, value = inside(21)
    assert value == 42 and set(during.values()) == {1}
    assert _blas_threads() == seen                   # the caller's setting is back
