"""Fault injection: hostile files, concurrent and interrupted batches, damaged parts, a broken
environment. Each case checks the exit status, the one line on stderr and that no finished row
is lost or counted twice."""

import importlib
import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

h5py = pytest.importorskip("h5py")   # the [batch] extra (the batch faults)

import conegrasp as cg
from conegrasp.batch import LOCK_FILE, read_part, read_results
from conegrasp.cli import main
from conegrasp.errors import InputError

from _acronym import box_cases, write_box

B = importlib.import_module("conegrasp.batch")   # the module (cg.batch is the function)
S = importlib.import_module("conegrasp.batch_score")   # the scores of one grasp
ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
FAST = ["--workers", "0", "--scores", "zeta0,mu_min", "--quiet"]


def _one_error_line(capsys_or_text, start="conegrasp: error: "):
    text = capsys_or_text if isinstance(capsys_or_text, str) else capsys_or_text.readouterr().err
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, text
    assert lines[0].startswith(start) and "Traceback" not in text, text
    return lines[0]


def _grasps(out):
    ids = read_results(out).column("grasp").to_pylist()
    assert len(ids) == len(set(ids)), "a grasp has two rows"
    return ids


def _cli(tmp_path, *argv):
    return subprocess.run([sys.executable, "-m", "conegrasp", *map(str, argv)], cwd=tmp_path,
                          env=ENV, capture_output=True, text=True, timeout=300)


@pytest.fixture
def box(tmp_path):
    """The box dataset of 17 poses and a finished in-process run of it (chunks of 3)."""
    h5 = write_box(tmp_path)
    out = tmp_path / "o"
    cg.batch(h5, out, mesh_root=tmp_path, workers=0, scores="zeta0,mu_min", chunk_size=3,
             progress=False)
    return h5, out, read_results(out).to_pylist()


def _batch_argv(h5, out, *extra):
    return ["batch", str(h5), "--out", str(out), "--mesh-root", str(h5.parents[1]), *FAST,
            "--chunk-size", "3", *extra]


# ---------------------------------------------------------------------------
# hostile grasp files and options
# ---------------------------------------------------------------------------

def test_alias_bomb_check_exits_2_at_once(tmp_path, capsys):
    cur = "&b0 [" + ", ".join(["1"] * 10) + "]"
    for i in range(1, 10):
        cur = f"&b{i} [{cur}, " + ", ".join([f"*b{i - 1}"] * 9) + "]"
    path = tmp_path / "bomb.yaml"
    path.write_text(f"contacts:\n- type: PCwF\n  position: [0, 0, 0]\n  normal: [0, 0, 1]\n"
                    f"  mu: {cur}\n")
    assert path.stat().st_size < 600
    t = time.perf_counter()
    assert main(["check", str(path)]) == 2
    assert time.perf_counter() - t < 1.0
    line = _one_error_line(capsys)
    assert line.startswith("conegrasp: error: contacts[0].mu: stands for") and "cap of" in line


def test_starts_is_capped(capsys):
    assert main(["check", "wedge", "--starts", "1000000"]) == 2
    assert "<= 10000 (the cap)" in _one_error_line(capsys)


def test_debug_is_accepted_after_the_subcommand(tmp_path, capsys, monkeypatch):
    def boom(*a, **k):
        raise RuntimeError("injected\nsecond line")

    h5 = write_box(tmp_path)
    monkeypatch.setattr(B, "_batch_into", boom)
    assert main(_batch_argv(h5, tmp_path / "o")) == 3
    line = _one_error_line(capsys, "conegrasp: internal error: ")
    assert "RuntimeError: injected (rerun with --debug)" in line
    with pytest.raises(RuntimeError, match="injected"):
        main(_batch_argv(h5, tmp_path / "o", "--debug"))
    with pytest.raises(RuntimeError, match="injected"):
        main(["--debug"] + _batch_argv(h5, tmp_path / "o"))
    # the lock of the failed runs was released
    assert not (tmp_path / "o" / LOCK_FILE).exists()


@pytest.mark.parametrize("argv, field", [
    (["--sample", "2", "--seed", "-1"], "seed"),
    (["--mu", "1e308"], "mu"),
    (["--mu", "nan"], "mu"),
    (["--rho-upper", "1e300"], "rho_upper"),
    (["--gripper", "1e300,0.1,0.01"], "gripper.half_opening"),
    (["--chunk-size", "0"], "chunk_size"),
])
def test_bad_options_refused_before_the_output_exists(tmp_path, capsys, argv, field):
    h5 = write_box(tmp_path)
    out = tmp_path / "new"
    assert main(_batch_argv(h5, out) + argv) == 2
    assert _one_error_line(capsys).startswith(f"conegrasp: error: {field}: ")
    assert not out.exists()


@pytest.mark.parametrize("key, value, field", [
    ("object/friction", 1e308, "object/friction"),
    ("object/file", "../../etc/passwd", "object/file"),
    ("grasps/transforms", "group", "grasps/transforms"),
    ("grasps/transforms", np.array([b"0.5"] * 16).reshape(1, 4, 4), "grasps/transforms"),
])
def test_hostile_datasets_exit_2_naming_the_field(tmp_path, capsys, key, value, field):
    h5 = write_box(tmp_path)
    with h5py.File(h5, "a") as f:
        del f[key]
        if isinstance(value, str) and value == "group":
            f.create_group(key)
        else:
            f[key] = value
    out = tmp_path / "new"
    assert main(_batch_argv(h5, out)) == 2
    assert _one_error_line(capsys).startswith(f"conegrasp: error: {field}: ")
    assert not out.exists()


def test_allow_outside_follows_the_path(tmp_path):
    h5 = write_box(tmp_path)
    root = tmp_path / "grasps"   # the mesh is in ../meshes of this root
    with h5py.File(h5, "a") as f:
        del f["object/file"]
        f["object/file"] = "../meshes/box.obj"
    with pytest.raises(InputError, match="object/file: .*leads outside"):
        cg.batch(h5, tmp_path / "a", mesh_root=root, workers=0, scores="zeta0", progress=False)
    res = cg.batch(h5, tmp_path / "a", mesh_root=root, workers=0, scores="zeta0", limit=2,
                   allow_outside=True, progress=False)
    assert res.scored == 2


@pytest.mark.parametrize("out", ["/proc/conegrasp-out", "/sys/conegrasp-out", "FILE/sub"])
def test_unusable_output_directories(tmp_path, capsys, out):
    h5 = write_box(tmp_path)
    out = str(h5) + "/sub" if out == "FILE/sub" else out
    assert main(_batch_argv(h5, out)) == 2
    line = _one_error_line(capsys)
    assert line.startswith(f"conegrasp: error: out: cannot create {out}: ")


def test_bad_rows_become_error_rows(tmp_path):
    write_box(tmp_path)
    poses = box_cases()[0][:3]
    cols = [f"m{i}{j}" for i in range(4) for j in range(4)]
    lines = [",".join(cols)] + [",".join(repr(float(v)) for v in T.reshape(-1)) for T in poses]
    lines[2] = lines[2].replace("1.0", "x", 1)
    (tmp_path / "p.csv").write_text("\n".join(lines) + "\n")
    res = cg.batch(tmp_path / "p.csv", tmp_path / "c", mesh=tmp_path / "meshes" / "box.obj",
                   mu=0.5, workers=0, scores="zeta0", progress=False)
    rows = read_results(tmp_path / "c").to_pylist()
    assert [r["status"] for r in rows] == ["scored", "error", "scored"] and res.errors == 1
    assert rows[1]["error"] == "m00: row 2: not a number: 'x'"
    spec = {"contacts": [{"type": "PCwF", "position": [0, 0, 1], "normal": [0, 0, -1], "mu": 0.5}]}
    (tmp_path / "g.jsonl").write_text(json.dumps(spec) + "\n{oops\n"
                                      + '{"contacts": [], "contacts": []}\n' + json.dumps(spec) + "\n")
    cg.batch(tmp_path / "g.jsonl", tmp_path / "j", workers=0, scores="zeta0", progress=False)
    rows = read_results(tmp_path / "j").to_pylist()
    assert [r["status"] for r in rows] == ["scored", "error", "error", "scored"]
    assert "line 2: malformed JSON" in rows[1]["error"]
    assert "line 3: duplicate key" in rows[2]["error"]


# ---------------------------------------------------------------------------
# one writer per output; a changed dataset
# ---------------------------------------------------------------------------

_HOLDER = """
import sys, time
from conegrasp.batch import OutputLock
lock = OutputLock(sys.argv[1]).acquire()
print("locked", flush=True)
time.sleep(120)
"""


def test_a_second_writer_is_refused_naming_the_lock_and_its_pid(box, capsys):
    h5, out, before = box
    holder = subprocess.Popen([sys.executable, "-c", _HOLDER, str(out)], env=ENV,
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        assert main(_batch_argv(h5, out)) == 2
        line = _one_error_line(capsys)
        assert f"{out / LOCK_FILE} is held by process {holder.pid}" in line
    finally:
        holder.kill()
        holder.wait(timeout=30)
        holder.stdout.close()
    # the dead holder's lock file (with its PID) is still there: taken over
    assert str(holder.pid) in (out / LOCK_FILE).read_text()
    assert main(_batch_argv(h5, out)) == 0
    assert _grasps(out) == list(range(len(before)))
    assert not (out / LOCK_FILE).exists()


def test_two_concurrent_runs_never_duplicate_rows(tmp_path):
    n = 100   # the first run scores for several times the second's start-up
    poses = np.repeat(box_cases()[0][:2], n // 2, axis=0)
    h5 = write_box(tmp_path, poses=poses, labels=np.ones(n))
    out = tmp_path / "r"
    argv = [sys.executable, "-m", "conegrasp"] + _batch_argv(h5, out)[:-2] + ["--chunk-size", "1"]
    first = subprocess.Popen(argv, cwd=tmp_path, env=ENV, stderr=subprocess.PIPE, text=True,
                             stdout=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while not (out / LOCK_FILE).exists() and time.monotonic() < deadline:
            time.sleep(0.01)
        second = subprocess.run(argv, cwd=tmp_path, env=ENV, capture_output=True, text=True,
                                timeout=300)
        first_done = first.poll() is not None
        assert first.wait(timeout=300) == 0, first.stderr.read()
    finally:
        if first.poll() is None:
            first.kill()
        first.stderr.close()
    assert not first_done, "the first run ended before the second started: no overlap tested"
    assert second.returncode == 2
    assert "is held by process" in _one_error_line(second.stderr)
    assert _grasps(out) == list(range(n))


def test_a_changed_dataset_is_refused_on_rerun(box, capsys):
    h5, out, _ = box
    with h5py.File(h5, "a") as f:
        f["grasps/transforms"][0, 0, 3] += 1e-3    # one pose edited in place
    assert main(_batch_argv(h5, out)) == 2
    line = _one_error_line(capsys)
    assert "the dataset changed since" in line and "SHA-256" in line
    mesh = h5.parents[1] / "meshes" / "box.obj"
    with h5py.File(h5, "a") as f:
        f["grasps/transforms"][0, 0, 3] -= 1e-3
    assert main(_batch_argv(h5, out)) == 0         # the same bytes again
    capsys.readouterr()
    mesh.write_text(mesh.read_text() + "\n")
    assert main(_batch_argv(h5, out)) == 2
    assert "the mesh changed since" in _one_error_line(capsys)


# ---------------------------------------------------------------------------
# damaged part files, --repair, --retry-errors
# ---------------------------------------------------------------------------

def _damage(path: Path, how: str):
    data = bytearray(path.read_bytes())
    if how == "truncated":
        data = data[: len(data) // 2]
    elif how == "empty":
        data = bytearray()
    else:   # one bit flipped in the middle of the data
        data[len(data) // 2] ^= 0x04
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("how", ["truncated", "empty", "bitflip"])
def test_damaged_part_is_named_not_counted_and_repaired(box, capsys, how):
    h5, out, before = box
    parts = sorted(out.glob("part-*.parquet"))
    victim = parts[2]
    lost = set(r["grasp"] for r in read_results(out).to_pylist()) - set(
        g for p in parts if p != victim for g in read_part(p).column("grasp").to_pylist())
    _damage(victim, how)
    assert main(_batch_argv(h5, out)) == 2
    line = _one_error_line(capsys)
    assert f"damaged part file {victim.name}" in line and "--repair" in line
    with pytest.raises(InputError, match=f"damaged part file {victim.name}"):
        read_results(out)
    assert main(_batch_argv(h5, out, "--repair", "--json")) == 0
    cap = capsys.readouterr()
    d = json.loads(cap.out)
    assert d["damaged"] == 1 and d["skipped"] == len(before) - len(lost)
    assert d["scored"] + d["misses"] == len(lost) == 3
    assert f"set aside the damaged part file {victim.name}" in cap.err
    assert (out / f".damaged-{victim.name}").exists()
    after = read_results(out).to_pylist()
    assert [r["grasp"] for r in after] == [r["grasp"] for r in before]
    for a, b in zip(after, before):
        assert a["status"] == b["status"] and a["zeta0"] == b["zeta0"]


def test_retry_errors_rescores_error_rows_only(tmp_path, monkeypatch):
    h5 = write_box(tmp_path)
    out = tmp_path / "o"
    real = S.score_problem
    flaky = {1, 4, 7}   # force-closure pinches, one in each of three parts

    def sometimes(problem, opts, row, **kw):   # a transient fault (a worker's broken cache)
        if row["grasp"] in flaky:
            raise EOFError("injected: cache truncated")
        return real(problem, opts, row, **kw)

    kw = dict(mesh_root=tmp_path, workers=0, scores="zeta0,mu_min", chunk_size=3, progress=False)
    monkeypatch.setattr(S, "score_problem", sometimes)
    first = cg.batch(h5, out, **kw)
    assert first.errors == 3
    monkeypatch.setattr(S, "score_problem", real)
    again = cg.batch(h5, out, **kw)               # errors are rows: not retried by default
    assert again.skipped == 17 and again.scored == 0
    rows = {r["grasp"]: r for r in read_results(out).to_pylist()}
    assert {g for g, r in rows.items() if r["status"] == "error"} == flaky
    assert "EOFError: injected" in rows[1]["error"]
    before_parts = {p.name: p.read_bytes() for p in out.glob("part-*.parquet")}
    retry = cg.batch(h5, out, retry_errors=True, **kw)
    assert retry.retried == 3 and retry.skipped == 14 and retry.scored == 3 and retry.errors == 0
    after = {r["grasp"]: r for r in read_results(out).to_pylist()}
    assert sorted(after) == list(range(17)) and _grasps(out) == list(range(17))
    assert all(after[g]["status"] == "scored" and after[g]["zeta0"] < 0 for g in flaky)
    for g in set(rows) - flaky:   # the other rows are untouched
        assert after[g]["zeta0"] == rows[g]["zeta0"] and after[g]["status"] == rows[g]["status"]

    # a kill between writing a rewritten part and removing the old one: the rerun finishes
    # the rewrite (the old part goes), so no row is counted twice
    now = {p.name for p in out.glob("part-*.parquet")}
    old_name = next(n for n in before_parts if n not in now)
    (out / old_name).write_bytes(before_parts[old_name])
    assert _grasps(out) == list(range(17))          # read_results skips the superseded part
    rerun = cg.batch(h5, out, **kw)
    assert rerun.skipped == 17 and rerun.scored == 0 and not (out / old_name).exists()
    assert _grasps(out) == list(range(17))


# ---------------------------------------------------------------------------
# a full disk, a cluster that does not start, solver chatter
# ---------------------------------------------------------------------------

def _small_files(limit):
    def pre():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return pre


def test_a_full_disk_ends_in_one_line_and_keeps_the_rows(box):
    h5, out, before = box
    parts = sorted(out.glob("part-*.parquet"))
    kept = set(_grasps(out)) - set(read_part(parts[0]).column("grasp").to_pylist())
    parts[0].unlink()                       # three grasps left to score
    small = min(p.stat().st_size for p in parts[1:]) // 2
    run = subprocess.run([sys.executable, "-m", "conegrasp"] + _batch_argv(h5, out), cwd=h5.parent,
                         env=ENV, capture_output=True, text=True, timeout=300,
                         preexec_fn=_small_files(small))
    assert run.returncode == 2
    line = _one_error_line(run.stderr)
    assert line.startswith(f"conegrasp: error: out: cannot write a part file in {out}: ")
    assert "File too large" in line and "rows written before are kept" in line
    assert set(_grasps(out)) == kept and not list(out.glob(".*.tmp"))
    assert not (out / LOCK_FILE).exists()
    assert main(_batch_argv(h5, out)) == 0  # space again: the run resumes
    assert _grasps(out) == [r["grasp"] for r in before]


def test_a_cluster_that_does_not_start_is_one_line(tmp_path):
    h5 = write_box(tmp_path)
    env = {**ENV, "DASK_DISTRIBUTED__WORKER__PRELOAD": '["conegrasp_no_such_module"]'}
    run = subprocess.run([sys.executable, "-m", "conegrasp", "batch", str(h5), "--out",
                          str(tmp_path / "o"), "--mesh-root", str(tmp_path), "--workers", "1",
                          "--scores", "zeta0", "--quiet"], env=env, capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 2
    assert _one_error_line(run.stderr).startswith(
        "conegrasp: error: workers: the Dask cluster did not start: ")
    assert not (tmp_path / "o" / LOCK_FILE).exists() and not list((tmp_path / "o").glob("part-*"))


def test_solver_chatter_never_reaches_stdout(tmp_path, capfd, monkeypatch):
    import ctypes

    real = S.score_problem

    def chatty(problem, opts, row, **kw):
        ctypes.CDLL(None).printf(b"native solver: not positive definite\n")
        print("python solver: init_lin_sys_work failure")
        return real(problem, opts, row, **kw)

    monkeypatch.setattr(S, "score_problem", chatty)
    h5 = write_box(tmp_path)
    assert main(_batch_argv(h5, tmp_path / "o", "--json", "--limit", "2")) == 0
    cap = capfd.readouterr()
    d = json.loads(cap.out)                 # stdout is exactly the summary
    assert d["scored"] == 2
    assert "not positive definite" in cap.err and "init_lin_sys_work failure" in cap.err


# ---------------------------------------------------------------------------
# an existing cluster with workers started in another directory
# ---------------------------------------------------------------------------

def test_relative_mesh_root_on_a_scheduler_with_workers_elsewhere(tmp_path):
    h5 = write_box(tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    sched_file = tmp_path / "scheduler.json"
    procs = []
    try:
        procs.append(subprocess.Popen(["dask", "scheduler", "--scheduler-file", str(sched_file),
                                       "--host", "127.0.0.1", "--port", "0", "--no-dashboard"],
                                      cwd=elsewhere, env=ENV, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL))
        deadline = time.monotonic() + 60
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        procs.append(subprocess.Popen(["dask", "worker", "--scheduler-file", str(sched_file),
                                       "--nthreads", "1", "--nworkers", "1", "--no-dashboard"],
                                      cwd=elsewhere, env=ENV, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL))
        run = subprocess.run([sys.executable, "-m", "conegrasp", "batch", "grasps/box.h5",
                              "--out", "remote", "--mesh-root", ".", "--scheduler", address,
                              "--scores", "zeta0,mu_min", "--chunk-size", "4", "--quiet",
                              "--json"], cwd=tmp_path, env=ENV, capture_output=True, text=True,
                             timeout=300)
        assert run.returncode == 0, run.stderr
        assert json.loads(run.stdout)["workers"] == 1
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=20)
    cg.batch(h5, tmp_path / "local", mesh_root=tmp_path, workers=0, scores="zeta0,mu_min",
             chunk_size=4, progress=False)
    remote = read_results(tmp_path / "remote").to_pylist()
    local = read_results(tmp_path / "local").to_pylist()
    assert len(remote) == 17 and [r["grasp"] for r in remote] == [r["grasp"] for r in local]
    assert all(r["status"] != "error" for r in remote)
    for a, b in zip(remote, local):
        assert a["status"] == b["status"] and a["zeta0"] == b["zeta0"] and a["mu_min"] == b["mu_min"]


def test_wait_takes_the_lock_once_it_is_released(box, capsys):
    h5, out, before = box
    holder = subprocess.Popen([sys.executable, "-c", _HOLDER.replace("120", "2"), str(out)],
                              env=ENV, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        t = time.monotonic()
        assert main(_batch_argv(h5, out, "--wait")) == 0
        assert holder.poll() is not None and time.monotonic() - t > 0.5
    finally:
        holder.kill()
        holder.wait(timeout=30)
        holder.stdout.close()
    assert f"waiting for the lock {out / LOCK_FILE}" in capsys.readouterr().err
    assert _grasps(out) == [r["grasp"] for r in before]


def _private_tmpfs_works(tmp_path) -> bool:
    """Whether this machine lets a process mount a tmpfs in its own user and mount namespace."""
    import shutil

    if shutil.which("unshare") is None:
        return False
    probe = tmp_path / "probe"
    probe.mkdir()
    r = subprocess.run(["unshare", "-rm", "sh", "-c", f"mount -t tmpfs -o size=64k tmpfs {probe}"],
                       capture_output=True, timeout=30)
    return r.returncode == 0


@pytest.mark.parametrize("fs", ["read-only", "full"])
def test_read_only_and_full_file_systems(tmp_path, fs):
    """--out on a small tmpfs, read-only or filling up, in a private mount namespace."""
    if not _private_tmpfs_works(tmp_path):
        pytest.skip("no private tmpfs mounts here (unshare -rm)")
    h5 = write_box(tmp_path)
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    opts = "mount -o remount,ro {m} && " if fs == "read-only" else ""
    script = (f"mount -t tmpfs -o size=80k tmpfs {mnt} && {opts.format(m=mnt)}"
              f"{sys.executable} -m conegrasp batch {h5} --out {mnt}/o --mesh-root {tmp_path} "
              f"--workers 0 --scores zeta0 --quiet --chunk-size 1; echo rc=$? >&2; "
              f"{sys.executable} -c \"import conegrasp as cg, sys; "
              f"ids = cg.read_results('{mnt}/o').column('grasp').to_pylist(); "
              f"print(len(ids), len(set(ids)))\" 2>/dev/null; ls -a {mnt}/o 2>/dev/null")
    run = subprocess.run(["unshare", "-rm", "sh", "-c", script], env=ENV, capture_output=True,
                         text=True, timeout=300)
    err = [ln for ln in run.stderr.splitlines() if ln.strip()]
    assert err[-1] == "rc=2", run.stderr
    line = _one_error_line("\n".join(err[:-1]))
    if fs == "read-only":
        assert line == f"conegrasp: error: out: cannot create {mnt}/o: Read-only file system"
        return
    assert line.startswith(f"conegrasp: error: out: cannot write a part file in {mnt}/o: ")
    assert "No space left on device" in line and "rows written before are kept" in line
    out_lines = run.stdout.split()
    n, distinct = int(out_lines[0]), int(out_lines[1])
    assert 1 <= n < 17 and n == distinct           # the finished rows survive, once each
    assert LOCK_FILE not in out_lines and not any(x.endswith(".tmp") for x in out_lines)
