"""The edges a newcomer hit (issue 25): every bad request is one clear line and exit 2, nothing hangs, nothing is
accepted silently, and no worker outlives its campaign."""

import os
import resource
import signal
import subprocess
import sys
import time

import pytest

from simpilot import executors
from simpilot.cli import _parser, main
from tests.conftest import AIRCRAFT, ROOT, SMALL, TASK, write_variant

LAB = ["--run-in", "1", "--window", "1"]


def error_line(capsys, *args) -> str:
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1 and lines[0].startswith("simpilot: error: "), (code, out, err)
    assert "Traceback" not in err and "internal error" not in err and "WARN" not in err
    return lines[0].removeprefix("simpilot: error: ")


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """Two runs of the K/s task under the sines: hands off, and flown by the crossover pilot."""
    folder = tmp_path_factory.mktemp("logs")
    for pilot in ("none", "crossover"):
        assert main(["run", str(SMALL), "--pilot", pilot, "--disturbance", "sum_of_sines", "--duration", "30",
                     "--log", str(folder / f"{pilot}.mcap")]) == 0
    return folder


# ---- internal errors ----

def test_replay_into_a_folder_that_takes_no_file_is_one_error(capsys, logs, tmp_path):
    assert error_line(capsys, "replay", logs / "none.mcap", "--save", "/proc/x.rrd") == \
        "/proc/x.rrd: cannot write in /proc (No such file or directory)"
    closed = tmp_path / "closed"
    closed.mkdir()
    closed.chmod(0o500)
    if os.access(closed, os.W_OK):  # root ignores the mode: a folder that is not writable by any means instead
        closed = "/sys/kernel"
    assert "cannot write in" in error_line(capsys, "replay", logs / "none.mcap", "--save", f"{closed}/x.rrd")


def test_fit_of_a_run_without_remnant_says_what_fit_needs(capsys, logs):
    for pilot in ("none", "crossover"):
        for command in (["fit"], ["compare", "run"]):
            message = error_line(capsys, *command, logs / f"{pilot}.mcap")
            assert f"flown by the {pilot} pilot" in message and "fitting needs a run with remnant" in message


# ---- hangs ----

def test_a_local_cluster_is_bounded_by_the_machine(capsys):
    most, why = executors.max_local_workers()
    assert 1 <= most <= executors.WORKERS_PER_CORE * os.cpu_count()
    message = error_line(capsys, "montecarlo", SMALL, "--replicas", 2, "--cluster", "local:100000", *LAB)
    assert f"local:100000: this machine holds at most {most} workers" in message and "core(s)" in message


def test_sigterm_while_a_local_cluster_starts_stops_it_cleanly(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "simpilot.cli", "montecarlo", str(SMALL), "--replicas", "2",
                             "--cluster", "local:2", *LAB], cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    assert "MC = sqrt" in proc.stdout.readline() + proc.stdout.readline()  # the task read: the cluster starts next
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and not _children(proc.pid):  # a worker process is starting
        time.sleep(0.02)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 143 and "Traceback" not in err and "simpilot: interrupted (SIGTERM)" in err, err
    assert "SIGTERM: stopping once the cluster has started" in err


def test_a_run_in_past_the_loops_settling_and_a_run_of_years_are_refused(capsys):
    message = error_line(capsys, "montecarlo", SMALL, "--replicas", 2, "--run-in", "1e12")
    assert "a run-in of 1e+12 s: the loop's slowest mode" in message and "changes nothing" in message
    message = error_line(capsys, "montecarlo", SMALL, "--replicas", 2, "--run-in", "1", "--window", "1e12")
    assert "would take about" in message and "days here" in message and "us per tick, measured" in message
    # 1e14 ticks: more than a week however fast the loop goes (a fused run takes ~1 us per tick)
    assert "at most 7 days" in error_line(capsys, "run", SMALL, "--duration", "1e12", "--no-log")
    assert error_line(capsys, "run", SMALL, "--realtime", "--duration", "1e9", "--no-log") == \
        "a paced run of 1e+09 s takes as long on the wall clock; at most 7 days"


# ---- silent acceptance ----

def test_a_target_aircraft_jsbsim_lacks_is_refused(capsys, tmp_path):
    aircraft = write_variant(tmp_path, ROOT / "aircraft" / "a4_pursuit.toml", 'aircraft = "T38"', 'aircraft = "T3B"')
    task = write_variant(tmp_path, ROOT / "tasks" / "a4_windup_turn.toml", 'vehicle = "../aircraft/a4_pursuit.toml"',
                         f'vehicle = "{aircraft}"')
    task.write_text(task.read_text().replace('filter = "reticle_filter.toml"',
                                             f'filter = "{ROOT / "tasks" / "reticle_filter.toml"}"'))
    message = error_line(capsys, "run", task, "--duration", "1", "--no-log")
    assert "JSBSim has no aircraft 'T3B'; did you mean 'T38'?" in message


def test_a_run_shorter_than_a_tick_is_refused_and_leaves_no_log(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert error_line(capsys, "run", SMALL, "--duration", "0.001") == \
        "a duration of 0.001 s is shorter than one tick (0.01 s)"
    assert not list(tmp_path.rglob("*.mcap*"))


def test_a_huge_task_file_or_name_is_refused(capsys, tmp_path):
    name = 'name = "K/s compensatory tracking (laboratory single-axis task)"'
    big = write_variant(tmp_path, SMALL, name, 'name = "' + "K" * 10_000_000 + '"', "big.toml")
    assert "bytes, larger than a data file may be (262,144 bytes" in error_line(capsys, "run", big, "--no-log")
    long = write_variant(tmp_path, SMALL, name, 'name = "' + "K" * 5_000 + '"', "long.toml")
    long.write_text(long.read_text().replace('"../aircraft/ks_element.toml"', f'"{ROOT / "aircraft" / "ks_element.toml"}"')
                    .replace('"lab_ks_filter.toml"', f'"{ROOT / "tasks" / "lab_ks_filter.toml"}"'))
    assert "'name' is a name of 5,000 characters; at most 200" in error_line(capsys, "run", long, "--no-log")


def test_a_realtime_run_that_cannot_keep_pace_is_stopped_in_its_first_ticks(capsys):
    """300,000 replicas of the OCM (about 85 ms a tick here, against the 10 ms tick; the crossover's 14 ms was within
    the 10 ticks of lateness allowed on a fast hour, and ran to its end)."""
    t0 = time.monotonic()
    message = error_line(capsys, "run", SMALL, "--realtime", "--replicas", 300_000, "--duration", 30, "--no-log",
                         "--pilot", "ocm")
    assert message.startswith("cannot keep real time: 300,000 replica(s) take ") and "first 20 ticks" in message
    assert time.monotonic() - t0 < 15  # refused well before its 30 s of wall clock (2 s alone, more on a busy machine)


def test_more_chunks_than_replicas_and_a_repeated_sweep_value_are_refused(capsys):
    assert "10 chunk(s) of 4 replica(s)" in error_line(capsys, "montecarlo", SMALL, "--replicas", 4, "--chunks", 10,
                                                        *LAB)
    assert "1.0 repeats 1 (the same point twice)" in error_line(
        capsys, "montecarlo", SMALL, "--replicas", 2, "--sweep", "pilots.ocm.delay_s=1,1.0", *LAB)


def test_a_stick_file_missing_a_task_control_is_refused(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    stick = tmp_path / "one_axis.toml"
    stick.write_text('[stick]\ndevice = ""\n[[axes]]\ncontrol = "delta_ep_in"\naxis = "y"\ninvert = false\n'
                     'dead_band = 0.02\nfull_scale = 4.0\n[mouse]\ntravel_px = 250\n'
                     '[keyboard]\nrate_per_s = 1.5\nreturn_per_s = 3.0\n')
    message = error_line(capsys, "fly", TASK, "--input", "virtual", "--unpaced", "--duration", 1, "--no-log",
                         "--stick", stick)
    assert "no axis drives the task's control delta_ap_in" in message


def test_replay_keeps_an_existing_recording_unless_told(capsys, logs, tmp_path):
    rrd = tmp_path / "kept.rrd"
    rrd.write_text("mine")
    assert error_line(capsys, "replay", logs / "none.mcap", "--save", rrd) == f"{rrd} exists (--overwrite replaces it)"
    assert rrd.read_text() == "mine"
    assert main(["replay", str(logs / "none.mcap"), "--save", str(rrd), "--overwrite"]) == 0
    assert rrd.stat().st_size > 1000


# ---- misleading messages ----

@pytest.mark.parametrize("kind", ["fifo", "devnull", "devzero", "loop", "folder"])
def test_a_task_that_is_not_a_file_is_named_for_what_it_is(capsys, tmp_path, kind):
    path = tmp_path / kind
    expected = {"fifo": "is a named pipe (FIFO), not a TOML file", "devnull": "is a character device, not a TOML file",
                "devzero": "is a character device, not a TOML file", "loop": "a loop of symbolic links",
                "folder": "is a folder, not a TOML file"}[kind]
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "loop":
        path.symlink_to(tmp_path / "other")
        (tmp_path / "other").symlink_to(path)
    elif kind == "folder":
        path.mkdir()
    else:
        path = "/dev/null" if kind == "devnull" else "/dev/zero"
    assert error_line(capsys, "run", path, "--no-log") == f"{path}: {expected}"


def test_a_folder_as_a_log_and_an_aircraft_as_a_task_are_named(capsys, tmp_path):
    assert error_line(capsys, "replay", tmp_path) == f"{tmp_path}: is a folder, not a log"
    assert error_line(capsys, "hq", AIRCRAFT) == \
        f"{AIRCRAFT}: an aircraft (linear model) file, not a task file (a task names its vehicle in [task] vehicle)"


def test_a_campaign_table_on_a_full_disk_names_itself_and_the_resume(tmp_path):
    """The file system refuses the table's next chunk (the file-size limit stands in for a full disk)."""
    def limit():  # above a page: the pool's shared memory takes one
        resource.setrlimit(resource.RLIMIT_FSIZE, (8192, 8192))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails instead of killing

    done = subprocess.run([sys.executable, "-m", "simpilot.cli", "montecarlo", str(SMALL), "--replicas", "40",
                           "--chunks", "8", "--sweep", "pilots.ocm.delay_s=0.2,0.3", "--table", "t.csv", *LAB],
                          cwd=tmp_path, capture_output=True, text=True, preexec_fn=limit, timeout=120)
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip().splitlines()[-1] == "simpilot: error: t.csv: cannot write the table (File too large)"
    assert "chunk(s) are kept in t.csv; the same command with --resume t.csv runs the rest" in done.stdout


def test_a_table_that_is_not_csv_is_refused_before_any_name_is_taken(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "keep.toml").write_text("x = 1\n")
    message = error_line(capsys, "montecarlo", SMALL, "--replicas", 2, "--table", "keep.toml", *LAB)
    assert "a campaign table is a NAME.csv file, got 'keep.toml'" in message
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.toml"]


# ---- orphans ----

def test_a_killed_campaign_leaves_no_worker_alive(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "simpilot.cli", "montecarlo", str(SMALL), "--replicas", "4",
                             "--chunks", "2", "--run-in", "1", "--window", "3000"], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline, workers = time.monotonic() + 30, []
    while time.monotonic() < deadline and len(workers) < 2:
        time.sleep(0.1)
        workers = _children(proc.pid)
    assert len(workers) == 2
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.05)
    assert not any(_alive(w) for w in workers)


def _children(pid: int) -> list[int]:
    return [int(p) for p in subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout.split()]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as f:  # a zombie has died
        return f.read().split(") ")[1][0] != "Z"


# ---- help ----

def test_every_positional_and_option_is_documented():
    parser = _parser()
    parsers = dict(parser.subparsers.choices)
    for name, sub in list(parsers.items()):  # a command's own commands (study run, study report)
        for action in sub._actions:
            if isinstance(action.choices, dict):
                parsers.update({f"{name} {k}": v for k, v in action.choices.items()})
    missing = [f"{name} {a.option_strings or a.dest}" for name, sub in parsers.items() for a in sub._actions
               if not a.help]
    assert missing == []
    fit_help = parser.subparsers.choices["fit"].format_help()
    assert "observation_noise_ratio_db, motor_noise_ratio_db, delay_s" in " ".join(fit_help.split())
    assert "switching prediction" in " ".join(parser.subparsers.choices["predict"].format_help().split())


def test_an_unknown_option_points_at_its_commands_help(capsys):
    assert error_line(capsys, "run", SMALL, "--bogus") == "run: unrecognized arguments: --bogus (see simpilot run --help)"
