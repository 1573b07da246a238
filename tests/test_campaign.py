"""Campaigns (issue 13): the same numbers to the last bit embedded, on a Dask LocalCluster and through a scheduler
address; a killed worker loses nothing; Ctrl-C keeps the finished chunks and --resume completes the same table.
Only local clusters on the loopback interface, started and stopped here."""

import csv
import dataclasses
import multiprocessing
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from simpilot import cli, executors
from simpilot.campaigns import Campaign, parse_sweep, prepare, run_campaign
from simpilot.errors import ConfigError, SimulationError
from simpilot.results_table import ResultsTable
from simpilot.runner import chunk_jobs, concatenate, run_scores
from simpilot.task import load_task

pytestmark = pytest.mark.xdist_group("campaign")  # one worker starts `cluster` and flies `long_reference` once
ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "tasks" / "lab_ks_tracking.toml"
# observation noise x delay, as the F-14 campaign of docs/guide/monte-carlo.md, on the laboratory task (designs take 0.1 s)
GRID = (parse_sweep("pilots.ocm.observation_noise_ratio_db=-20,-14"), parse_sweep("pilots.ocm.delay_s=0.15,0.25"))
SMALL = Campaign(LAB, ("ocm",), GRID, n_replicas=4, seed=4, chunks=2, run_in_s=1.0, window_s=4.0)
# jobs of about a second each, so that a worker can be killed while it holds one
LONG = Campaign(LAB, ("ocm",), GRID[:1], n_replicas=2, seed=9, chunks=2, run_in_s=1.0, window_s=300.0)


def flown(c: Campaign, executor, table_path: Path | None = None, designed=lambda: None) -> dict:
    """(point, pilot, chunk) -> per-replica scores, each chunk through the campaign's table; `designed()` is called
    between the pilots' designs and the chunks."""
    with executors.using(executor):
        prep = prepare(c)
        designed()
        base = load_task(c.task_path, c.disturbance)
        table = None if table_path is None else ResultsTable.create(table_path, c.definition(base), c.keys,
                                                                   prep.scores)
        outcomes = run_campaign(prep, table)
    assert all(o.report is not None for o in outcomes)
    if table is None:
        return {(o.point.index, o.pilot): o.report for o in outcomes}
    table.close()
    return table.done


def same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(
        a[k].keys() == b[k].keys() and all(a[k][s].tobytes() == b[k][s].tobytes() for s in a[k]) for k in a)


@pytest.fixture(scope="module")
def cluster():
    executor = executors.DaskExecutor.local(2)
    yield executor
    executor.close()


@pytest.fixture(scope="module")
def long_reference():
    return flown(LONG, executors.Embedded(), Path(os.environ.get("TMPDIR", "/tmp")) / f"long-{os.getpid()}.csv")


def test_sweeps_are_read_and_checked():
    assert parse_sweep("pilots.ocm.delay_s=0.2, 0.3").values == (0.2, 0.3)
    assert parse_sweep("disturbance.kind=sum_of_sines,\"filtered_noise\"").values == ("sum_of_sines", "filtered_noise")
    assert parse_sweep("a.b=-20,true").values == (-20, True)
    for bad, says in (("delay_s=1", "dotted key"), ("a.b=", "empty value"), ("a.b=1,1", "repeats 1"), ("a.b", "KEY=")):
        with pytest.raises(ConfigError, match=says):
            parse_sweep(bad)
    with pytest.raises(ConfigError, match="does not fly"):
        Campaign(LAB, ("ocm",), (parse_sweep("pilots.crossover.x=1,2"),))
    with pytest.raises(ConfigError, match="more than once"):
        Campaign(LAB, ("ocm",), (parse_sweep("a.b=1"), parse_sweep("a.b=2")))
    points = SMALL.points()
    assert [dict(p.values) for p in points] == [
        {"pilots.ocm.observation_noise_ratio_db": o, "pilots.ocm.delay_s": d} for o in (-20, -14) for d in (0.15, 0.25)]
    with pytest.raises(ConfigError, match=r"point pilots.ocm.delay_s = 'x'.*delay_s"):
        prepare(Campaign(LAB, ("ocm",), (parse_sweep("pilots.ocm.delay_s=x"),), n_replicas=2))


def test_every_executor_gives_the_same_numbers(cluster, tmp_path, monkeypatch):
    embedded = flown(SMALL, executors.Embedded(), tmp_path / "embedded.csv")
    assert len(embedded) == 4 * 2
    assert same(embedded, flown(SMALL, cluster, tmp_path / "local.csv"))
    monkeypatch.setenv(executors.ENV_SCHEDULER, cluster.cluster.scheduler_address)
    with executors.opened() as remote:  # a second client of the running cluster, through its address
        assert isinstance(remote, executors.DaskExecutor) and remote.cluster is None
        assert same(embedded, flown(SMALL, remote, tmp_path / "remote.csv"))
    # a point is `simpilot montecarlo` at the point's values (the same seed at every point), one process or several
    point = SMALL.points()[3]
    task = load_task(LAB, "filtered_noise", overrides=dict(point.values))
    pilot = task.make_pilot("ocm")
    task = dataclasses.replace(task, run_in_s=1.0)
    with executors.using(executors.Embedded(1)):
        alone, _ = run_scores(task, pilot, n_replicas=4, seed=4, duration_s=5.0, chunks=2)
    got = {s: np.concatenate([embedded[(3, "ocm", k)][s] for k in range(2)]) for s in alone}
    assert all(got[s].tobytes() == alone[s].tobytes() for s in alone)
    # the tables hold the same bytes whatever ran them
    texts = {p.name: sorted(p.read_text().splitlines()) for p in tmp_path.glob("*.csv")}
    assert texts["embedded.csv"] == texts["local.csv"] == texts["remote.csv"]


def _kill_while_busy(busy, kill) -> tuple[list, callable]:
    """A thread's start and what it killed: once `busy()` names a worker running a job, wait 0.3 s and `kill` it."""
    killed: list = []

    def watch() -> None:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            victim = busy()
            if victim is not None:
                time.sleep(0.3)
                killed.append(kill(victim))
                return
            time.sleep(0.05)

    return killed, threading.Thread(target=watch, daemon=True).start


def test_a_killed_dask_worker_loses_nothing(cluster, tmp_path, long_reference):
    client = cluster.client

    def busy():
        return next((w for w, keys in client.processing().items() if any("simpilot-job" in str(k) for k in keys)), None)

    def kill(worker):
        pid = client.run(os.getpid, workers=[worker])[worker]
        os.kill(pid, signal.SIGKILL)
        return pid

    killed, start = _kill_while_busy(busy, kill)
    got = flown(LONG, cluster, tmp_path / "t.csv", start)
    assert killed and same(got, long_reference)


def test_a_killed_embedded_worker_loses_nothing(tmp_path, long_reference, capfd):
    before = set(multiprocessing.active_children())  # the cluster's workers among them

    def busy():
        return next((p for p in multiprocessing.active_children() if p not in before), None)

    killed, start = _kill_while_busy(busy, lambda proc: os.kill(proc.pid, signal.SIGKILL) or proc.pid)
    got = flown(LONG, executors.Embedded(2), tmp_path / "t.csv", start)
    assert killed and same(got, long_reference)
    assert "a worker process died (killed, or out of memory?)" in capfd.readouterr().err


def _dies(_shared, _args, _report):
    os.kill(os.getpid(), signal.SIGKILL)


def test_a_job_that_always_kills_its_worker_is_one_error():
    jobs = [executors.Job(_dies, None, ()), executors.Job(_dies, None, ())]
    with pytest.raises(SimulationError, match=f"died {executors.ALLOWED_FAILURES + 1} times"):
        executors.Embedded(2).run(jobs, "dying")


def test_an_unreachable_scheduler_is_one_error(monkeypatch):
    monkeypatch.setattr(executors, "CONNECT_TIMEOUT_S", 1)
    with pytest.raises(ConfigError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:9"):
        with executors.opened(scheduler="tcp://127.0.0.1:9"):
            pass


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_an_interrupted_campaign_resumes_to_the_same_table(tmp_path, monkeypatch, capsys):
    """Ctrl-C reaches the terminal's whole process group (the workers too): the campaign stops at once, keeping
    its finished chunks; the same command with --resume writes the table of an uninterrupted campaign."""
    monkeypatch.chdir(tmp_path)
    command = ["montecarlo", str(LAB), "--replicas", "8", "--chunks", "4", "--run-in", "1", "--window", "60",
               "--seed", "9", "--sweep", "pilots.ocm.observation_noise_ratio_db=-20,-14"]
    assert cli.main([*command, "--table", "whole.csv"]) in (0, 1, 3)
    part = subprocess.Popen([sys.executable, "-m", "simpilot.cli", *command, "--table", "part.csv"], cwd=tmp_path,
                            text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
                            preexec_fn=_default_sigint)  # as from a terminal, even under a runner that ignores SIGINT
    table = tmp_path / "part.csv"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(table.read_text().splitlines() if table.exists() else []) < 2:
        time.sleep(0.02)
    os.killpg(part.pid, signal.SIGINT)
    t0 = time.monotonic()
    out, err = part.communicate(timeout=30)
    assert part.returncode == 130 and err.strip() == "simpilot: interrupted (SIGINT)" and time.monotonic() - t0 < 5
    assert "--resume part.csv runs the rest" in out
    kept = len(table.read_text().splitlines()) - 1
    assert 0 < kept < 16 and kept % 2 == 0  # whole chunks of 2 replicas
    capsys.readouterr()
    assert cli.main([*command[:-2], "--seed", "10", "--resume", "part.csv"]) == 2
    assert "differs in seed" in capsys.readouterr().err
    assert cli.main([*command, "--resume", "part.csv"]) in (0, 1, 3)
    assert f"({kept // 2} chunk(s) already in it)" in capsys.readouterr().out
    for suffix in (".csv", ".points.csv"):
        assert (tmp_path / f"part{suffix}").read_bytes() == (tmp_path / f"whole{suffix}").read_bytes()
    pq = pytest.importorskip("pyarrow.parquet")
    parquet = pq.read_table(tmp_path / "part.parquet").to_pydict()
    with (tmp_path / "whole.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert parquet["rms_error_deg"] == [float(r["rms_error_deg"]) for r in rows] and len(rows) == 16
    assert parquet["pilots.ocm.observation_noise_ratio_db"] == [-20] * 8 + [-14] * 8


def test_a_chunk_refuses_a_vehicle_file_changed_since_its_batch_began(tmp_path):
    for name in ("lab_ks_tracking.toml", "lab_ks_filter.toml"):
        (tmp_path / name).write_text((ROOT / "tasks" / name).read_text())
    (tmp_path / "ks_element.toml").write_text((ROOT / "aircraft" / "ks_element.toml").read_text())
    task_file = tmp_path / "lab_ks_tracking.toml"
    task_file.write_text(task_file.read_text().replace("../aircraft/ks_element.toml", "ks_element.toml"))
    task = load_task(task_file, "filtered_noise")
    jobs = chunk_jobs(task, task.make_pilot("crossover"), 2, 0, 1.0, 1)
    (tmp_path / "ks_element.toml").write_text((tmp_path / "ks_element.toml").read_text() + "\n# edited\n")
    with pytest.raises(ConfigError, match="ks_element.toml is not the file the batch began with"):
        executors.Embedded(1).run(jobs, "chunk")


def test_chunks_sharing_a_job_give_their_own_scores_to_rounding():
    """`chunk_jobs(..., together=2)`: five chunks in three jobs of their replica-seconds, flown side by side, give
    the five one-chunk jobs' scores replica by replica to rounding, in the same order."""
    task = load_task(LAB, "filtered_noise")
    pilot = task.make_pilot("ocm")

    def scores(jobs):
        return concatenate([job.fn(job.shared, job.args, lambda done: None) for job in jobs])

    alone, paired = (chunk_jobs(task, pilot, 9, 3, 6.0, 5, together=k) for k in (1, 2))
    assert len(alone) == 5 and [job.work for job in paired] == [24.0, 24.0, 6.0]  # chunks of 2, 2, 2, 2 and 1
    assert len(chunk_jobs(task, pilot, 9, 3, 6.0, 5, together=0)) == 5  # a job holds a chunk at least
    expected, got = scores(alone), scores(paired)
    assert got.keys() == expected.keys() == set(task.scores)
    for name in task.scores:
        assert len(got[name]) == 9 and len(set(got[name])) == 9
        np.testing.assert_allclose(got[name], expected[name], rtol=1e-12, atol=0)


def test_a_dask_worker_with_other_versions_is_one_error():
    with pytest.raises(ConfigError, match=r"other versions than the client: numpy .* \(client 0.0\)"):
        executors._on_dask(None, None, (), 0, "topic", {"numpy": "0.0"})


def test_resume_reruns_a_chunk_whose_rows_do_not_match_their_digest(tmp_path, monkeypatch, capsys):
    """A finished table with one replica's score edited by hand: --resume finds the chunk's rows no longer match
    the digest written with them, runs that chunk again and finishes the table the campaign wrote; `--resume`
    alone finds the campaign's latest table."""
    monkeypatch.chdir(tmp_path)
    command = ["montecarlo", str(LAB), "--replicas", "4", "--chunks", "2", "--run-in", "1", "--window", "4",
               "--seed", "3", "--sweep", "pilots.ocm.delay_s=0.15,0.25"]
    code = cli.main([*command, "--table", "whole.csv"])
    assert code in (0, 1, 3)
    for suffix in (".csv", ".json"):
        (tmp_path / f"edited{suffix}").write_bytes((tmp_path / f"whole{suffix}").read_bytes())
    lines = (tmp_path / "edited.csv").read_text().splitlines()
    header = lines[0].split(",")
    row = lines[3].split(",")
    row[header.index("rms_error_deg")] = "3.532"  # a replica of point 0, chunk 1
    lines[3] = ",".join(row)
    (tmp_path / "edited.csv").write_text("\n".join(lines) + "\n")
    capsys.readouterr()
    assert cli.main([*command, "--resume", "edited.csv"]) == code
    out = capsys.readouterr().out
    assert "(3 chunk(s) already in it)" in out
    assert "note: chunk 1 of the ocm pilot at point 0 does not match its digest" in out
    for suffix in (".csv", ".points.csv"):
        assert (tmp_path / f"edited{suffix}").read_bytes() == (tmp_path / f"whole{suffix}").read_bytes()
    assert cli.main([*command, "--table", "edited.csv", "--resume", "edited.csv"]) == code  # the hint's command
    assert cli.main([*command, "--table", "other.csv", "--resume", "edited.csv"]) == 2
    assert "--table names another table than --resume" in capsys.readouterr().err
    assert cli.main([*command, "--resume"]) == 2  # none in logs/campaigns/
    assert "no table of this campaign in logs/campaigns/ to resume" in capsys.readouterr().err
    assert cli.main([*command, "--table", "whole.csv", "--resume"]) == code
    assert "table: edited.csv (4 chunk(s) already in it)" in capsys.readouterr().out  # the latest written
