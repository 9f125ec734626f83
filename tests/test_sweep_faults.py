"""Sweeps after faults, run as a user runs them: every fault is injected by the test itself
(its own killed worker, its own corrupted chunk, its own FIFO, its own signals), each bounded
in time.  Also: what a sweep refuses before it solves anything, and what ``pms solve``
imports."""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from pms_analytic.model.model import ModelError
from pms_analytic.model.study import Designs, designs, parse_study
from tests.conftest import PAPER_MODEL, ROOT, PmsRun, run_pms

psutil = pytest.importorskip("psutil")

STUDY = '''[study]
method = "{method}"
samples = {n}
seed = {seed}

[[parameter]]
name = "ekw"
target = "engine.translational.w"
scale = [0.85, 1.15]

[[parameter]]
name = "ez"
target = "engine.position.z"
offset = [-8.0, 8.0]
'''

MEASURED = ROOT / "models" / "transverse_3mount_measured.toml"


def study_file(tmp_path: Path, n: int = 12, seed: int = 5, method: str = "random", name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(STUDY.format(n=n, seed=seed, method=method))
    return p


def env() -> dict:
    return {**os.environ, "PYTHONPATH": str(ROOT)}


def pms(*args, timeout: float = 120, extra_env: dict | None = None) -> PmsRun:
    """``pms`` from the project folder, in the test process (``run_pms`` of tests/conftest.py:
    exit status, output and error as a user sees them); never a traceback.  The runs that
    are signalled or killed start a process of their own (``start``)."""
    return run_pms(*args, cwd=ROOT, env=extra_env, timeout=timeout)


def start(*args, **kw) -> subprocess.Popen:
    """``python -m pms.cli.main ARGS`` in a process of its own (for the signals and kills)."""
    return subprocess.Popen([sys.executable, "-m", "pms.cli.main", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT, env=env(), **kw)


def wait_for(cond, timeout: float, step: float = 0.02) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(step)
    return False


def children(pid: int) -> list:
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def done_chunks(table: Path) -> int:
    try:
        return len(json.loads((Path(f"{table}.parts") / "manifest.json").read_text())["done"])
    except (OSError, ValueError, KeyError):
        return 0


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted sweep (12 designs in chunks of 3) to compare with."""
    d = tmp_path_factory.mktemp("ref")
    study = study_file(d)
    table = d / "whole.csv"
    p = pms("sweep", PAPER_MODEL, study, "-o", table, "--chunk", 3, "--workers", 1)
    assert p.returncode == 0, p.stderr
    return study.read_text(), table.read_bytes()


def limited(tmp_path: Path, study_text: str, name: str = "t.csv", limit: int = 6) -> tuple[Path, Path]:
    study = tmp_path / "s.toml"
    study.write_text(study_text)
    table = tmp_path / name
    p = pms("sweep", PAPER_MODEL, study, "-o", table, "--chunk", 3, "--workers", 1, "--limit", limit)
    assert p.returncode == 5 and "not finished" in p.stderr and not table.exists(), p.stderr
    return study, table


# ---- resume: checksums, a bad or missing manifest, changed inputs


def test_a_corrupted_or_swapped_chunk_is_solved_again_and_the_run_says_so(tmp_path, reference):
    study, table = limited(tmp_path, reference[0], limit=9)  # chunks 0, 1, 2
    parts = Path(f"{table}.parts")
    first = parts / "chunk-000000.parquet"
    first.write_bytes(first.read_bytes()[:100])  # truncated
    (parts / "chunk-000001.parquet").write_bytes((parts / "chunk-000002.parquet").read_bytes())  # copied over
    (parts / "chunk-000002.npz").write_bytes(b"not an npz")
    p = pms("sweep", PAPER_MODEL, study, "-o", table, "--chunk", 3, "--workers", 1, "--resume")
    assert p.returncode == 0, p.stderr
    for i in (0, 1, 2):
        assert f"solving chunk {i} again" in p.stderr
    assert table.read_bytes() == reference[1]


@pytest.mark.parametrize("damage", ["deleted", "garbage", "not a dict"])
def test_a_deleted_or_bad_manifest_is_one_line_and_the_table_is_still_right(tmp_path, reference, damage):
    study, table = limited(tmp_path, reference[0])
    manifest = Path(f"{table}.parts") / "manifest.json"
    if damage == "deleted":
        manifest.unlink()
    else:
        manifest.write_text("{truncated" if damage == "garbage" else "[1, 2]")
    p = pms("sweep", PAPER_MODEL, study, "-o", table, "--chunk", 3, "--workers", 1, "--resume")
    assert p.returncode == 0, p.stderr
    warning = [line for line in p.stderr.splitlines() if "cannot be checked" in line]
    assert len(warning) == 1 and ("missing" in warning[0] if damage == "deleted" else "unreadable" in warning[0])
    assert table.read_bytes() == reference[1]


@pytest.mark.slow
def test_resume_refuses_a_changed_curve_file_and_names_it(tmp_path):
    model_dir = tmp_path / "m"
    (model_dir / "curves").mkdir(parents=True)
    model = model_dir / "measured.toml"
    model.write_text(MEASURED.read_text())
    for f in (ROOT / "models" / "curves").iterdir():
        (model_dir / "curves" / f.name).write_bytes(f.read_bytes())
    study = tmp_path / "s.toml"
    study.write_text(STUDY.format(n=8, seed=1, method="random").replace(
        'target = "engine.position.z"\noffset = [-8.0, 8.0]', 'target = "powertrain.mass"\nscale = [0.9, 1.1]'))
    table = tmp_path / "t.csv"
    assert pms("sweep", model, study, "-o", table, "--chunk", 2, "--workers", 1, "--limit", 2).returncode == 5
    curve = model_dir / "curves" / "engine_mount_w.csv"
    lines = curve.read_text().splitlines()
    scaled = [ln if ln.startswith("#") or not ln[:1].strip("-").replace(".", "").isdigit() else
              f"{ln.split(',')[0]},{float(ln.split(',')[1]) * 1.5!r}" for ln in lines]
    curve.write_text("\n".join(scaled) + "\n")
    p = pms("sweep", model, study, "-o", table, "--chunk", 2, "--workers", 1, "--resume")
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert "curves/engine_mount_w.csv" in p.stderr and "contents changed" in p.stderr
    assert not table.exists()


def test_a_resume_mismatch_names_the_keys_that_changed(tmp_path, reference):
    study, table = limited(tmp_path, reference[0])
    study.write_text(reference[0].replace("seed = 5", "seed = 6").replace("[0.85, 1.15]", "[0.8, 1.15]"))
    p = pms("sweep", PAPER_MODEL, study, "-o", table, "--chunk", 3, "--workers", 1, "--resume")
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert "study.seed (5 there, 6 now)" in p.stderr and "parameter[0].scale" in p.stderr
    assert "sha" not in p.stderr.lower()
    p = pms("sweep", PAPER_MODEL, study, "-o", table, "--chunk", 3, "--workers", 1, "--resume",
            "--kinematics", "exact")
    assert "option kinematics ('paper' there, 'exact' now)" in p.stderr


def test_a_changed_engine_does_not_refuse_a_resume():
    from pms.studies.parts import differences, fingerprint
    from pms_analytic.model.options import Options

    study = ROOT / "models" / "studies" / "shangguan2011_lhs.toml"
    a = fingerprint(str(PAPER_MODEL), str(study), [str(PAPER_MODEL), str(study)], Options(engine="numpy"), 10, 2)
    b = fingerprint(str(PAPER_MODEL), str(study), [str(PAPER_MODEL), str(study)], Options(engine="compiled"), 10, 2)
    assert a["options"]["engine"] == "numpy" and b["options"]["engine"] == "compiled"  # recorded
    assert differences(a, b, "m", "s") == []
    c = fingerprint(str(PAPER_MODEL), str(study), [], Options(kinematics="exact"), 10, 2)
    assert differences(a, c, "m", "s") == ["option kinematics ('paper' there, 'exact' now)"]


# ---- interruptions: Ctrl-C at any moment, SIGTERM, SIGHUP, SIGKILL


@pytest.mark.parametrize("when", ["at start-up", "before the first chunk", "after a chunk"])
def test_ctrl_c_at_any_moment_then_resume_gives_the_uninterrupted_table(tmp_path, reference, when):
    study = tmp_path / "s.toml"
    study.write_text(reference[0])
    table = tmp_path / "t.csv"
    args = ("sweep", PAPER_MODEL, study, "-o", table, "--chunk", 3, "--workers", 1)
    proc = start(*args)
    if when == "at start-up":  # importing (past the interpreter's own start)
        time.sleep(0.3)
    elif when == "before the first chunk":
        assert wait_for(lambda: (Path(f"{table}.parts") / "manifest.json").exists(), 60, 0.002)
    else:
        assert wait_for(lambda: done_chunks(table) >= 1, 60, 0.005)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert "Traceback" not in err
    if proc.returncode == 0:  # it finished before the signal landed: nothing to resume
        assert table.read_bytes() == reference[1]
        return
    assert proc.returncode == 130 and "interrupted" in err, err
    p = pms(*args, "--resume")
    assert p.returncode == 0, p.stderr
    assert table.read_bytes() == reference[1]
    assert not Path(f"{table}.parts").exists() and not Path(f"{table}.lock").exists()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_and_sighup_behave_like_ctrl_c(tmp_path, reference, sig):
    study = tmp_path / "s.toml"
    study.write_text(reference[0])
    table = tmp_path / "t.csv"
    args = ("sweep", PAPER_MODEL, study, "-o", table, "--chunk", 3, "--workers", 1)
    proc = start(*args)
    assert wait_for(lambda: done_chunks(table) >= 1, 60, 0.005)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    if proc.returncode == 0:
        return
    assert proc.returncode == 130 and "interrupted after" in err and "--resume" in err, err
    assert pms(*args, "--resume").returncode == 0 and table.read_bytes() == reference[1]


SLOW = '''[study]
method = "random"
samples = {n}
seed = 2

[[parameter]]
name = "ekw"
target = "engine.translational.w"
scale = [0.85, 1.15]
'''


#: how a slow study is swept: exact kinematics on the numpy engine (sweep's default engine is
#: the compiled one, whose first run in a fresh checkout compiles for a minute: a fault test
#: must not depend on that)
SLOW_ARGS = ("--kinematics", "exact", "--engine", "numpy")


def slow_study(tmp_path: Path, n: int = 1200) -> Path:
    """A sweep that takes a few seconds on two local workers (with SLOW_ARGS)."""
    p = tmp_path / "slow.toml"
    p.write_text(SLOW.format(n=n))
    return p


@pytest.mark.slow
def test_sigkill_of_the_main_process_takes_its_workers_and_frees_a_pipe(tmp_path):
    table = tmp_path / "t.parquet"
    proc = start("sweep", PAPER_MODEL, slow_study(tmp_path, 600), "-o", table, *SLOW_ARGS,
                 "--workers", 2, "--chunk", 50)
    assert wait_for(lambda: len(children(proc.pid)) >= 2 and done_chunks(table) >= 1, 90)
    workers = children(proc.pid)
    proc.kill()  # SIGKILL: no handler runs
    t0 = time.monotonic()
    out = proc.stdout.read()  # EOF only when no process holds the pipe (`pms sweep | tee log` ends)
    assert time.monotonic() - t0 < 15 and out == ""
    proc.wait(timeout=10)
    assert wait_for(lambda: not any(w.is_running() and w.status() != psutil.STATUS_ZOMBIE for w in workers), 15)
    # what the killed run left (its lock, its chunks, a temporary file of a dead pid) is taken over
    stale = tmp_path / f".{table.name}.{proc.pid}.abcd.tmp"
    stale.write_bytes(b"x" * 1000)
    p = pms("sweep", PAPER_MODEL, slow_study(tmp_path, 40), "-o", tmp_path / "small.csv", "--workers", 1)
    assert p.returncode == 0
    p = pms("sweep", PAPER_MODEL, slow_study(tmp_path, 600), "-o", table, *SLOW_ARGS, "--workers", 2,
            "--chunk", 50, "--resume", timeout=180)
    assert p.returncode == 0, p.stderr
    assert not stale.exists() and pq.read_table(table).num_rows == 600 * 6 * 4  # 4 mounts: 3 and the strut


@pytest.mark.slow
def test_a_killed_local_worker_is_replaced_and_its_chunk_solved_again(tmp_path):
    table = tmp_path / "t.csv"
    study = slow_study(tmp_path, 600)
    ref = tmp_path / "ref.csv"
    assert pms("sweep", PAPER_MODEL, study, "-o", ref, *SLOW_ARGS, "--workers", 1,
               "--chunk", 50).returncode == 0
    proc = start("sweep", PAPER_MODEL, study, "-o", table, *SLOW_ARGS, "--workers", 2, "--chunk", 50)
    assert wait_for(lambda: len(children(proc.pid)) >= 2 and done_chunks(table) >= 1, 90)
    victim = [c for c in children(proc.pid) if "multiprocessing" in " ".join(c.cmdline())][-1]
    victim.kill()
    out, err = proc.communicate(timeout=180)
    assert proc.returncode == 0, err
    assert "worker process died (killed by SIGKILL)" in err and "again" in err
    assert table.read_bytes() == ref.read_bytes()


@pytest.mark.slow
def test_a_worker_that_keeps_dying_stops_the_run_with_one_line(tmp_path):
    table = tmp_path / "t.csv"
    proc = start("sweep", PAPER_MODEL, slow_study(tmp_path, 400), "-o", table, *SLOW_ARGS,
                 "--workers", 2, "--chunk", 50)
    stop = threading.Event()

    def killer():  # every worker, as soon as it has started
        while not stop.is_set():
            for c in children(proc.pid):
                if "multiprocessing" in " ".join(c.cmdline()) and "resource_tracker" not in " ".join(c.cmdline()):
                    try:
                        if time.time() - c.create_time() > 0.1:  # before it can finish a chunk
                            c.kill()
                    except psutil.NoSuchProcess:
                        pass
            time.sleep(0.05)

    t = threading.Thread(target=killer, daemon=True)
    t.start()
    try:
        out, err = proc.communicate(timeout=180)
    finally:
        stop.set()
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert proc.returncode == 5 and len(errors) == 1, err
    assert "died" in errors[0] and "times" in errors[0] and "--resume" in errors[0]
    assert not table.exists() and not Path(f"{table}.lock").exists()


# ---- Dask: a bad address, no scheduler, a scheduler that stops, no workers


def test_a_bad_scheduler_address_or_an_unreachable_one_is_one_line_in_bounded_time(tmp_path):
    study = study_file(tmp_path)
    p = pms("sweep", PAPER_MODEL, study, "--scheduler", "garbage", timeout=30)
    assert p.returncode == 2 and p.stderr.strip() == ("error: --scheduler 'garbage': not a Dask scheduler address "
                                                      "(tcp://HOST:PORT)")
    t0 = time.monotonic()
    p = pms("sweep", PAPER_MODEL, study, "-o", tmp_path / "t.csv", "--scheduler", "tcp://127.0.0.1:9",
            timeout=60, extra_env={"PMS_DASK_CONNECT_SECONDS": "3"})
    assert time.monotonic() - t0 < 30
    errors = [line for line in p.stderr.splitlines() if line.strip()]
    assert p.returncode == 5 and len(errors) == 1 and "no Dask scheduler answered within 3 s" in errors[0], p.stderr


@pytest.mark.slow
def test_a_dask_cluster_without_workers_is_said_and_then_stops(tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=0, host="127.0.0.1", dashboard_address=None) as cluster:
        t0 = time.monotonic()
        p = pms("sweep", PAPER_MODEL, study_file(tmp_path), "-o", tmp_path / "t.csv", "--scheduler",
                cluster.scheduler_address, timeout=60, extra_env={"PMS_DASK_NO_WORKER_SECONDS": "2"})
        assert time.monotonic() - t0 < 40
    assert p.returncode == 5, p.stderr
    assert "has no workers: waiting up to 2 s" in p.stderr and "had no workers for 2 s" in p.stderr
    assert "--resume" in p.stderr


@pytest.mark.slow
def _close_within(cluster, seconds: float) -> None:
    """Close a LocalCluster, waiting at most ``seconds`` (its shutdown has hung once on a
    loaded machine; the test's subject is the sweep, not Dask's teardown)."""
    with contextlib.suppress(TimeoutError):
        cluster.close(timeout=seconds)


def test_a_dask_worker_killed_mid_sweep_and_then_a_stopped_scheduler(tmp_path):
    distributed = pytest.importorskip("distributed")
    study = slow_study(tmp_path, 160)
    ref = tmp_path / "ref.csv"
    assert pms("sweep", PAPER_MODEL, study, "-o", ref, *SLOW_ARGS, "--workers", 1,
               "--chunk", 10).returncode == 0
    table = tmp_path / "t.csv"
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None,
                                       processes=True)
    try:
        with distributed.Client(cluster) as client:
            pids = list(client.run(os.getpid).values())
        proc = start("sweep", PAPER_MODEL, study, "-o", table, *SLOW_ARGS, "--chunk", 10,
                     "--scheduler", cluster.scheduler_address)
        assert wait_for(lambda: done_chunks(table) >= 1, 90)
        os.kill(pids[0], signal.SIGKILL)  # the nanny starts another; the scheduler retries its task
        _, err = proc.communicate(timeout=180)
        assert proc.returncode == 0, err
        assert table.read_bytes() == ref.read_bytes()
        table2 = tmp_path / "t2.csv"
        proc = start("sweep", PAPER_MODEL, study, "-o", table2, *SLOW_ARGS, "--chunk", 10,
                     "--scheduler", cluster.scheduler_address)
        assert wait_for(lambda: done_chunks(table2) >= 1, 90)
        t0 = time.monotonic()
        _close_within(cluster, 60)  # its workers, then its scheduler (Scheduler.stop() alone keeps
        _, err = proc.communicate(timeout=90)  # the client's comm open: Dask then took 30 s to say so)
    finally:
        _close_within(cluster, 60)
    assert time.monotonic() - t0 < 60
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert proc.returncode == 5 and len(errors) == 1 and "--resume" in errors[0], err
    assert "Traceback" not in err


# ---- outputs: a FIFO, a directory, a dangling symlink, a missing folder, the inputs, a lock


def test_sweep_writes_into_a_fifo_and_leaves_it_a_fifo(tmp_path, reference):
    study = tmp_path / "s.toml"
    study.write_text(reference[0])
    fifo = tmp_path / "out.csv"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(open(fifo, "rb").read()), daemon=True)
    reader.start()
    p = pms("sweep", PAPER_MODEL, study, "-o", fifo, "--chunk", 3, "--workers", 1, timeout=60)
    reader.join(10)
    assert p.returncode == 0, p.stderr
    assert fifo.is_fifo() and got == [reference[1]]


def test_bad_outputs_are_refused_before_solving_naming_the_users_path(tmp_path):
    study = study_file(tmp_path, n=10 ** 6)  # would take minutes: refused at once or never
    (tmp_path / "dir.csv").mkdir()
    dangling = tmp_path / "link.csv"
    dangling.symlink_to(tmp_path / "nowhere" / "x.csv")
    cases = {tmp_path / "dir.csv": "Is a directory", dangling: "symlink",
             tmp_path / "missing" / "t.csv": "does not exist"}
    for out, words in cases.items():
        t0 = time.monotonic()
        p = pms("sweep", PAPER_MODEL, study, "-o", out, timeout=60)
        assert p.returncode == 2 and time.monotonic() - t0 < 20, p.stderr
        assert p.stderr.startswith(f"error: {out}: ") and words in p.stderr and ".tmp" not in p.stderr, p.stderr
        assert p.stderr.count("\n") == 1
    assert not (tmp_path / "missing").exists() and not (tmp_path / "nowhere").exists()
    assert not list(tmp_path.glob("*.parts"))


@pytest.mark.slow
def test_o_naming_any_file_the_command_reads_is_refused(tmp_path):
    model_dir = tmp_path / "m"
    (model_dir / "curves").mkdir(parents=True)
    model = model_dir / "measured.toml"
    model.write_text(MEASURED.read_text())
    for f in (ROOT / "models" / "curves").iterdir():
        (model_dir / "curves" / f.name).write_bytes(f.read_bytes())
    curve = model_dir / "curves" / "engine_mount_w.csv"
    before = curve.read_bytes()
    p = pms("solve", model, "--format", "csv", "-o", curve)
    assert p.returncode == 2 and "is the input file" in p.stderr and curve.read_bytes() == before
    p = pms("modes", model, "-o", model_dir / "curves" / "transmission_mount_w_loop.csv")
    assert p.returncode == 2 and "is the input file" in p.stderr
    study = study_file(tmp_path)
    for out in (study, model):
        p = pms("sweep", PAPER_MODEL if out == study else model, study, "-o", out.with_suffix(".csv"))
        assert p.returncode in (0, 3, 4)  # another file: fine
    (tmp_path / "s.csv").unlink()
    link = tmp_path / "curve.csv"
    link.symlink_to(curve)
    p = pms("sweep", model, study_file(tmp_path).with_name("s.toml"), "-o", link)
    assert p.returncode == 2 and "is the input file" in p.stderr and curve.read_bytes() == before


@pytest.mark.slow
def test_a_second_sweep_into_the_same_table_is_refused_and_the_first_is_unharmed(tmp_path):
    study = slow_study(tmp_path, 600)
    table = tmp_path / "t.csv"
    ref = tmp_path / "ref.csv"
    slow = SLOW_ARGS  # the first sweep must outlast the second's start-up
    assert pms("sweep", PAPER_MODEL, study, "-o", ref, *slow, "--workers", 1, "--chunk", 50).returncode == 0
    first = start("sweep", PAPER_MODEL, study, "-o", table, *slow, "--workers", 1, "--chunk", 50)
    assert wait_for(lambda: Path(f"{table}.lock").exists() and done_chunks(table) >= 1, 60)
    for extra in ((), ("--resume",)):
        p = pms("sweep", PAPER_MODEL, study, "-o", table, *slow, "--chunk", 50, *extra)
        assert p.returncode == 2 and f"another pms sweep (pid {first.pid}) is writing this table" in p.stderr
    _, err = first.communicate(timeout=120)
    assert first.returncode == 0, err
    assert table.read_bytes() == ref.read_bytes() and not Path(f"{table}.lock").exists()


def test_a_stale_lock_of_a_dead_pid_is_taken_over(tmp_path, reference):
    study = tmp_path / "s.toml"
    study.write_text(reference[0])
    table = tmp_path / "t.csv"
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    Path(f"{table}.lock").write_text(f"{dead.pid}\n")
    p = pms("sweep", PAPER_MODEL, study, "-o", table, "--chunk", 3, "--workers", 1)
    assert p.returncode == 0 and table.read_bytes() == reference[1] and not Path(f"{table}.lock").exists()


def test_a_limit_run_without_requirements_says_no_table_and_exits_5(tmp_path, reference):
    study = tmp_path / "s.toml"
    study.write_text(reference[0])
    p = pms("sweep", PAPER_MODEL, study, "-o", tmp_path / "t.csv", "--chunk", 3, "--workers", 1, "--limit", 3)
    assert p.returncode == 5 and "no table was written" in p.stderr and "--resume" in p.stderr
    p = pms("sweep", PAPER_MODEL, study, "-o", tmp_path / "t.csv", "--workers", 1, "--resume")  # its chunks kept
    assert p.returncode == 0 and (tmp_path / "t.csv").read_bytes() == reference[1]
    p = pms("sweep", PAPER_MODEL, study, "--chunk", 3, "--workers", 1, "--limit", 3)
    assert p.returncode == 5 and "Not finished: 1 of 4 chunks" in p.stdout


# ---- what a study may ask for


def test_column_names_and_csv_unsafe_names_are_refused_at_read_time(paper_model):
    base = STUDY.format(n=4, seed=1, method="random")
    for name in ("static_converged", "requirement", "margin", "margin_relative", "case_pass", "design_pass",
                 "mode1_Hz", "mode6_dominant", "mode3_decoupling_percent", "design", "converged", "w_mm"):
        with pytest.raises(ModelError, match="is a column of the result table"):
            parse_study(base.replace('"ekw"', f'"{name}"'), paper_model, "s.toml")
    for name in ("a,b", 'a"b', "a\nb", " a"):
        with pytest.raises(ModelError, match="s.toml: parameter\\[0\\].name: .*column name"):
            parse_study(base.replace('"ekw"', json.dumps(name)), paper_model, "s.toml")


def corners(n: int) -> str:
    targets = [f"{m}.{g}.{a}" for m in ("engine", "transmission", "torque_strut/mount1")
               for g in ("translational", "rotational") for a in "uvw"]
    targets += [f"{m}.{g}.{a}" for m in ("engine", "transmission", "torque_strut/mount1")
                for g, axes in (("position", "xyz"), ("orientation", "uvw")) for a in axes]
    body = '[study]\nmethod = "corners"\n'
    for i, t in enumerate(targets[:n]):
        kind = ("offset = [-1.0, 1.0]" if ".position." in t else "angle = [-1.0, 1.0]" if ".orientation." in t
                else "scale = [0.9, 1.1]")
        body += f'\n[[parameter]]\nname = "p{i}"\ntarget = "{t}"\n{kind}\n'
    return body


@pytest.mark.parametrize("text, count", [
    (STUDY.format(n=10 ** 12, seed=1, method="random"), "1e+12 designs"),
    (STUDY.format(n=10 ** 12, seed=1, method="lhs"), "1e+12 designs"),
    (corners(30), "1.074e+09 designs"),
    (STUDY.format(n=1, seed=1, method="grid").replace("samples = 1\n", "levels = 100\n") + "".join(
        f'\n[[parameter]]\nname = "q{i}"\ntarget = "{t}"\nscale = [0.9, 1.1]\n'
        for i, t in enumerate(["transmission.translational.u", "transmission.translational.v",
                               "transmission.translational.w", "engine.translational.u"])), "1e+12 designs"),
])
def test_a_study_too_large_is_refused_at_once_naming_count_cost_and_limit(tmp_path, text, count):
    study = tmp_path / "big.toml"
    study.write_text(text)
    t0 = time.monotonic()
    p = pms("sweep", PAPER_MODEL, study, "-o", tmp_path / "t.parquet", timeout=30)
    assert time.monotonic() - t0 < 15 and p.returncode == 2, p.stderr
    assert p.stderr.count("\n") == 1 and count in p.stderr and "--max-designs" in p.stderr
    assert re.search(r"about [0-9.]+ (hours|days|years) of solving", p.stderr) and "limit of 1e+07 designs" in p.stderr
    assert not (tmp_path / "t.parquet.parts").exists()


def test_the_limit_can_be_raised_and_an_lhs_too_large_to_draw_names_the_streamed_method(tmp_path):
    study = study_file(tmp_path, n=30)
    p = pms("sweep", PAPER_MODEL, study, "--max-designs", 20)
    assert p.returncode == 2 and "30 designs" in p.stderr
    assert pms("sweep", PAPER_MODEL, study, "--max-designs", 30, "--workers", 1).returncode == 0
    big = study_file(tmp_path, n=10 ** 9, method="lhs", name="lhs.toml")
    p = pms("sweep", PAPER_MODEL, big, "--max-designs", 10 ** 10)
    assert p.returncode == 2 and "drawn at once" in p.stderr and "'random'" in p.stderr


@pytest.mark.parametrize("method", ["grid", "corners", "random", "lhs"])
def test_designs_drawn_block_by_block_are_the_designs_drawn_at_once(paper_model, method):
    text = corners(5) if method == "corners" else STUDY.format(n=97, seed=4, method=method)
    if method == "grid":
        text = text.replace("samples = 97\n", "levels = 7\n")
    st = parse_study(text, paper_model)
    whole = designs(st)
    src = Designs(st)
    assert src.count == len(whole)
    for size in (1, 5, 13):
        assert np.array_equal(np.vstack([src.block(s, s + size) for s in range(0, src.count, size)]), whole)


# ---- chunks and start-up


def test_chunks_are_sized_for_the_task_overhead_and_bounded():
    from pms.studies.run import MAX_CHUNK_ROWS, OVERHEAD, TASK_SECONDS, chunk_size, design_seconds
    from pms_analytic.model.options import Options

    for opts in (Options(), Options(kinematics="exact"), Options(engine="compiled")):
        for D in (10, 2000, 10 ** 6):
            for K, modes in ((6, False), (1, True), (40, False)):
                C = chunk_size(D, K, opts, modes)
                assert 1 <= C <= D and C * K <= max(MAX_CHUNK_ROWS, K)
                if C < D and C * K < MAX_CHUNK_ROWS - K:  # not bounded by the designs or the memory
                    assert TASK_SECONDS <= OVERHEAD * C * design_seconds(K, opts, modes) * 1.01
    assert chunk_size(10 ** 6, 6, Options(engine="compiled")) >= 1000  # about 1000+ designs per task
    assert chunk_size(10 ** 6, 6, Options(), given=77) == 77


def test_pms_solve_imports_no_other_command_nor_numba_mujoco_scipy_dask_or_pyarrow():
    code = ("import sys, contextlib, io\nfrom pms.cli.main import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            f"    assert main(['solve', {str(PAPER_MODEL)!r}]) == 0\n"
            "print(' '.join(sorted(sys.modules)))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env(), cwd=ROOT,
                       timeout=60)
    loaded = set(p.stdout.split())
    assert "pms_analytic.statics.analysis" in loaded
    for mod in ("pms.cli.commands.frf", "pms.cli.commands.animate", "pms.cli.commands.optimize", "pms.cli.commands.sweep",
                "pms.cli.commands.modes", "pms.cli.commands.mujoco", "pms_mujoco.dynamics", "numba", "mujoco", "scipy",
                "dask", "distributed", "pyarrow", "matplotlib"):
        assert mod not in loaded, mod


def test_temporary_files_of_dead_writers_are_removed_and_a_live_ones_kept(tmp_path):
    from pms.files import atomic_write

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    names = [f".t.csv.{dead.pid}.k2_x.tmp", f".t.csv.tmp{dead.pid}", f".t.csv.{os.getpid()}.abc.tmp", ".u.csv.1.a.tmp"]
    for n in names:
        (tmp_path / n).write_text("x")
    atomic_write(tmp_path / "t.csv", "new\n")  # the next write to t.csv cleans its dead writers' files
    assert sorted(os.listdir(tmp_path)) == sorted(names[2:] + ["t.csv"])
