"""Fault injection: runs killed (SIGKILL) or terminated (SIGTERM) at random ticks, two writers of one
log, a full disk (the file-size limit of a child process), targets that cannot be written."""

import os
import resource
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from simpilot.cli import main
from simpilot.sinks.mcap_log import read_log, recover
from tests.conftest import ROOT, SMALL, TASK

LONG_S = "3000"  # sim seconds: long enough to be cut anywhere


STARTED: list[subprocess.Popen] = []


@pytest.fixture(autouse=True)
def no_process_left():
    """A failing test leaves no run going (its process group is killed)."""
    yield
    while STARTED:
        proc = STARTED.pop()
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def simpilot(*args, cwd, preexec_fn=None):
    proc = subprocess.Popen([sys.executable, "-m", "simpilot.cli", *map(str, args)], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=preexec_fn,
                            env=os.environ | {"PYTHONPATH": str(ROOT)}, start_new_session=True)
    STARTED.append(proc)
    return proc


def wait_for_ticks(partial, min_bytes=150_000, timeout=60):
    """Until the unfinished log holds a few complete chunks."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        if partial.exists() and partial.stat().st_size >= min_bytes:
            return
        time.sleep(0.02)
    raise AssertionError(f"{partial} never grew")


def assert_prefix(log, folder):
    """`log` (cut) is a prefix of the uninterrupted run of the same seed, flown here in this process a second
    longer than the cut run got (the signals do not depend on the duration)."""
    n = log.time_s.size
    assert n > 0
    folder.mkdir()
    full_path = folder / "uncut.mcap"
    assert main(["run", str(SMALL), "--duration", f"{log.time_s[-1] + 1.0:.2f}", "--seed", "4", "--log",
                 str(full_path)]) == 0
    full = read_log(full_path)
    assert n < full.time_s.size
    np.testing.assert_array_equal(log.time_s, full.time_s[:n])
    for name in full.signals:
        np.testing.assert_array_equal(log[name], full[name][:, :n])


@pytest.mark.parametrize("delay_s", np.random.default_rng(2).uniform(0.0, 1.0, 2).round(2).tolist())
def test_sigkill_leaves_a_recoverable_prefix(tmp_path, delay_s):
    proc = simpilot("run", SMALL, "--duration", LONG_S, "--seed", 4, "--log", "k.mcap", cwd=tmp_path)
    partial = tmp_path / "k.mcap.partial"
    wait_for_ticks(partial)
    time.sleep(delay_s)
    proc.kill()
    proc.communicate(timeout=30)
    got = read_log(partial)
    assert got.recovered and "complete tick(s) recovered" in got.recovered
    assert got.metadata["seed"] == "4" and got.metadata["status"] == "running"
    assert_prefix(got, tmp_path / "uncut")
    path, fixed = recover(partial)
    assert path == tmp_path / "k.mcap" and not partial.exists()
    assert fixed.recovered is None and fixed.metadata["status"] == "recovered"
    assert fixed.metadata["n_ticks"] == str(got.time_s.size)
    np.testing.assert_array_equal(fixed["error_deg"], got["error_deg"])


def test_sigterm_finalises_the_log_as_interrupted(tmp_path):
    proc = simpilot("run", SMALL, "--duration", LONG_S, "--seed", 4, "--log", "t.mcap", cwd=tmp_path)
    wait_for_ticks(tmp_path / "t.mcap.partial")
    proc.terminate()
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 143, err
    assert "interrupted (SIGTERM)" in out and "Traceback" not in err
    got = read_log(tmp_path / "t.mcap")
    assert got.recovered is None and got.metadata["status"] == "interrupted"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.mcap"]
    assert_prefix(got, tmp_path / "uncut")


def test_two_writers_of_one_log(tmp_path):
    """--overwrite: the second is refused while the first writes; without it: the next free name (the first paced
    to the clock: it holds its log without taking a core from the other tests)."""
    first = simpilot("run", SMALL, "--duration", LONG_S, "--log", "w.mcap", "--overwrite", "--realtime", cwd=tmp_path)
    wait_for_ticks(tmp_path / "w.mcap.partial", min_bytes=1)
    second = simpilot("run", SMALL, "--duration", "6", "--log", "w.mcap", "--overwrite", cwd=tmp_path)
    _, err = second.communicate(timeout=60)
    assert second.returncode == 2
    assert err.strip() == ("simpilot: error: w.mcap: another simpilot run is writing this log (w.mcap.partial); "
                           "wait for it or give another --log")
    third = simpilot("run", SMALL, "--duration", "6", "--log", "w.mcap", cwd=tmp_path)
    out, err = third.communicate(timeout=60)
    assert third.returncode == 0 and "log: w-1.mcap (completed" in out, err
    first.send_signal(signal.SIGINT)
    _, err = first.communicate(timeout=30)
    assert first.returncode == 130, err
    assert read_log(tmp_path / "w.mcap").metadata["status"] == "interrupted"
    assert read_log(tmp_path / "w-1.mcap").metadata["status"] == "completed"


def _limit_file_size(n_bytes):
    return lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (n_bytes, n_bytes))


def test_a_log_larger_than_the_file_size_limit_is_refused_before_the_run(tmp_path):
    proc = simpilot("run", TASK, "--replicas", 3, "--log", "big.mcap", cwd=tmp_path,
                    preexec_fn=_limit_file_size(2_000_000))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert err.startswith("simpilot: error: the log of 3 replica(s) x 10192 ticks x 28 signals needs up to ")
    assert "above this process's file-size limit of 2 MB (ulimit -f); log less: --no-log" in err
    assert list(tmp_path.iterdir()) == []


def test_a_disk_that_fills_during_the_run_stops_it_and_keeps_its_complete_chunks(tmp_path):
    """The size check passed (patched away here), the file system refuses a write mid-run."""
    script = ("import sys; from simpilot import resources; resources.LogPlan.check = lambda self, path: None; "
              "from simpilot.cli import main; sys.exit(main(sys.argv[1:]))")
    proc = subprocess.Popen([sys.executable, "-c", script, "run", str(SMALL), "--duration", "600", "--log", "f.mcap"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_limit_file_size(300_000), env=os.environ | {"PYTHONPATH": str(ROOT)})
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("simpilot: error: f.mcap.partial: File too large at t = ")
    assert "the run was stopped, its complete chunks are kept (simpilot recover f.mcap.partial)" in lines[0]
    assert [p.name for p in tmp_path.iterdir()] == ["f.mcap.partial"]
    cut = float(lines[0].split("at t = ")[1].split(" s;")[0])
    got = read_log(tmp_path / "f.mcap.partial")
    assert got.recovered and 0 < got.time_s[-1] <= cut


def test_a_second_signal_does_not_cut_the_log(tmp_path):
    """Two SIGINTs 1 ms apart: the second comes while the first's run is being finalised."""
    proc = simpilot("run", SMALL, "--duration", LONG_S, "--log", "twice.mcap", cwd=tmp_path)
    wait_for_ticks(tmp_path / "twice.mcap.partial")
    proc.send_signal(signal.SIGINT)
    time.sleep(0.001)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and "interrupted (SIGINT)" in out and "log: twice.mcap (interrupted" in out, err
    assert read_log(tmp_path / "twice.mcap").metadata["status"] == "interrupted"
