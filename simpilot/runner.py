"""One run of a task: its blocks in the loop with the score and log sinks, and the log's lifecycle;
batches of replicas split into seeded chunks run in parallel processes.

A completed or interrupted (Ctrl-C, SIGTERM) run leaves a finalised MCAP whose metadata says which;
any error removes the unfinished log; a killed run leaves a recoverable ``.partial``.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import platform
import signal
import time
from dataclasses import dataclass
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Callable

import numpy as np

from . import __version__, noise, progress
from . import loop as loop_module
from .blocks import Pilot, Sink
from .errors import Interrupted, SimpilotError, SimulationError
from .loop import Loop, RunResult, Timing, stopping_on_signals
from .resources import LogPlan, check_memory
from .sinks.mcap_log import TIMING_TOPIC, McapLog, Series
from .sinks.scores import ScoreAccumulator
from .task import Task

_PACKAGES = ("numpy", "scipy", "mcap", "mcap-protobuf-support", "protobuf", "foxglove-schemas-protobuf")
#: how the run's generator is split among the blocks
RNG = "numpy.random.default_rng(seed).spawn(3) -> (disturbance, pilot, vehicle)"


def versions() -> dict[str, str]:
    out = {"simpilot": __version__, "python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            out[name] = "absent"
    return out


@dataclass(frozen=True)
class RunOutcome:
    result: RunResult
    scores: dict[str, np.ndarray]  # per replica, over the window
    window_s: tuple[float, float]
    log_path: Path | None
    wall_s: float
    #: the signal that interrupted the run or came while its log was finalised (the exit is 128 + it)
    stopped_by: int | None = None


def run_metadata(task: Task, loop: Loop, seed: int, n_replicas: int, duration_s: float) -> dict[str, str]:
    """Everything needed to reproduce the run (no wall-clock time: same seed, same bytes)."""
    filt = task.disturbance.filter_path
    return {
        "task_path": str(task.path),
        "task_toml": task.text,
        "task_variant": task.variant or "",
        "task_overrides": json.dumps(dict(task.overrides), sort_keys=True, default=str),
        "vehicle_path": str(task.vehicle_path),
        "vehicle_toml": task.vehicle_path.read_text(encoding="utf-8"),
        "disturbance_filter_path": str(filt),
        "disturbance_filter_toml": filt.read_text(encoding="utf-8"),
        "pilot": loop.pilot.name,
        "operator": getattr(loop.pilot, "operator", "model"),
        "seed": str(seed),
        "rng": RNG,
        "dt_s": repr(task.dt_s),
        "n_replicas": str(n_replicas),
        "duration_s": repr(duration_s),
        "run_in_s": repr(task.run_in_s),
        "disturbance": task.disturbance.kind,
        "signal_units": json.dumps(loop.signals.units),
        "versions": json.dumps(versions(), sort_keys=True),
        "vehicle_parameters": json.dumps(loop.vehicle.parameters(), sort_keys=True),
        "disturbance_parameters": json.dumps(loop.disturbance.parameters(), sort_keys=True),
        "pilot_parameters": json.dumps(loop.pilot.parameters(), sort_keys=True),
    }


@dataclass(frozen=True)
class LogRequest:
    """Where and how much a run logs: `path` (a name already taken gives the next free one,
    ``STEM-1.mcap``, ... unless `overwrite`), every `every`-th tick, the replicas `replicas`."""

    path: Path
    overwrite: bool = False
    every: int = 1
    replicas: slice | None = None


def _request(log: LogRequest | str | Path | None) -> LogRequest | None:
    return log if log is None or isinstance(log, LogRequest) else LogRequest(Path(log))


def log_plan(task: Task, n_replicas: int, duration_s: float, log: LogRequest) -> LogPlan:
    n_ticks = int(round(duration_s / task.dt_s))
    return LogPlan(len(task.signals.names), len(range(n_replicas)[log.replicas or slice(None)]),
                   -(-n_ticks // log.every))


def timing_series(timing: Timing) -> Series:
    """A real-time run's lateness per tick, and whether each tick overran (1) or not (0)."""
    return Series(TIMING_TOPIC, "Timing", {"lateness_s": timing.lateness_s,
                                           "overrun": (timing.lateness_s >= timing.dt_s).astype(float)})


def pilot_series(pilot: Pilot) -> tuple[Series, ...]:
    """What a pilot recorded per tick besides its controls (`telemetry()`: a person's raw stick)."""
    telemetry = getattr(pilot, "telemetry", None)
    return () if telemetry is None else tuple(
        Series(f"/simpilot/{name}", name.capitalize(), columns) for name, columns in telemetry().items())


def run(task: Task, pilot: Pilot, *, n_replicas: int = 1, seed: int | np.random.SeedSequence = 0,
        duration_s: float | None = None, realtime: bool = False, log_path: LogRequest | str | Path | None = None,
        progress: Callable[[int, np.ndarray | None], None] | None = None, memory_checked: bool = False,
        viewers: tuple[Sink, ...] = ()) -> RunOutcome:
    """One run with its scores, (`log_path`) its log and its `viewers` (sinks its caller made and closes).
    What it needs is checked before the first tick: the log's size against the disk, the memory of
    `n_replicas` against what is available (unless `memory_checked`: a batch's chunks, checked together),
    the log's name (reserved, locked, never an input file). A run shorter than the task's run-in flies
    and logs, and has no scores."""
    duration = task.duration_s if duration_s is None else duration_s
    loop = Loop(task.make_vehicle(), task.make_disturbance(), pilot, task.signals, task.dt_s)
    scores = ScoreAccumulator(task.scores, task.signals, int(round(task.run_in_s / task.dt_s)))
    request = _request(log_path)
    sinks: tuple = (scores,)
    # from the memory check to the log's finalisation a signal only stops the loop (a second one
    # cannot cut the finalisation); one that came before the first tick leaves the run empty
    with stopping_on_signals(loop) as arrived:
        try:
            if not memory_checked:
                check_memory(loop, n_replicas)
            if request is not None:
                log_plan(task, n_replicas, duration, request).check(request.path)
                sinks = (scores, McapLog(
                    request.path, overwrite=request.overwrite, every=request.every, replicas=request.replicas,
                    poses=getattr(loop.vehicle, "poses", ()),
                    inputs=(task.path, task.vehicle_path, task.disturbance.filter_path),
                    metadata=lambda: run_metadata(task, loop, seed, n_replicas, duration)))
            t0 = time.perf_counter()
            result = loop.run(n_replicas=n_replicas, seed=seed, duration_s=duration, realtime=realtime,
                              sinks=sinks + tuple(viewers), progress=progress)
            wall = time.perf_counter() - t0
            path = None
            if request is not None:
                timing = result.timing
                extra = {} if timing is None else {"realtime": timing.summary()}
                series = pilot_series(pilot) + (() if timing is None else (timing_series(timing),))
                path = sinks[1].finish(result.status, extra, series)
        finally:
            for sink in sinks:  # an unfinished log is removed
                sink.close()
    stopped = result.stopped_by or (arrived[0] if arrived else None)
    return RunOutcome(result, scores.results(), (task.run_in_s, result.time_s), path, wall, stopped)


def _init_worker() -> None:
    """A worker process: Ctrl-C is its parent's to handle (it ends the workers), SIGTERM kills it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    loop_module.HANDLE_SIGNALS = False


def _counter(done, n_replicas: int, dt_s: float, then: Callable[[], None] | None = None):
    """A loop progress callback adding this chunk's replica-seconds to `done` (a multiprocessing.Value
    every chunk of the batch shares)."""
    last = [0]

    def update(k: int, _lateness) -> None:
        with done.get_lock():
            done.value += (k - last[0]) * dt_s * n_replicas
        last[0] = k
        if then is not None:
            then()

    return update


def _chunk_scores(task: Task, pilot: Pilot, n_replicas: int, seed: np.random.SeedSequence,
                  duration_s: float, chunks: int, progress=None) -> dict[str, np.ndarray]:
    with noise.drawn_inline() if chunks > 1 else contextlib.nullcontext():  # every core runs a chunk
        out = run(task, pilot, n_replicas=n_replicas, seed=seed, duration_s=duration_s, progress=progress,
                  memory_checked=True)
    if out.stopped_by is not None:  # the batch ends as interrupted
        raise Interrupted(out.stopped_by)
    return out.scores


def _worker(conn, task: Task, pilot: Pilot, n_replicas: int, seed: np.random.SeedSequence, duration_s: float,
            chunks: int, done) -> None:
    """A chunk in a forked process (the blocks as they were at the fork): sends ("scores", scores) or
    ("error", a SimpilotError)."""
    _init_worker()
    try:
        result = ("scores", _chunk_scores(task, pilot, n_replicas, seed, duration_s, chunks,
                                          _counter(done, n_replicas, task.dt_s)))
    except SimpilotError as exc:
        result = ("error", exc)
    except BaseException as exc:  # noqa: BLE001 (reported in the parent as one line)
        result = ("error", SimulationError(f"a Monte Carlo worker failed: {type(exc).__name__}: {exc}"))
    conn.send(result)
    conn.close()


def _check_alive(workers: list) -> None:
    """A worker that died (killed, out of memory) is one error, not a hang (one that answered exits 0)."""
    for proc, _ in workers:
        if proc.exitcode not in (None, 0):
            raise SimulationError(f"a Monte Carlo worker process (pid {proc.pid}) died with exit code "
                                  f"{proc.exitcode} (killed, or out of memory?)")


def _collect(workers: list, show: Callable[[], None]) -> list[dict[str, np.ndarray]]:
    """Every worker's scores."""
    parts = []
    for proc, conn in workers:
        while not conn.poll(0.5):
            show()
        try:
            kind, value = conn.recv()
        except EOFError:
            raise SimulationError(f"a Monte Carlo worker process (pid {proc.pid}) died mid-answer") from None
        if kind == "error":
            raise value
        parts.append(value)
    return parts


def run_scores(task: Task, pilot: Pilot, *, n_replicas: int, seed: int, duration_s: float,
               chunks: int = 1, desc: str = "Monte Carlo") -> tuple[dict[str, np.ndarray], float]:
    """Per-replica scores of an unlogged batch, split into `chunks` seeded sub-batches run in parallel:
    chunk i seeded by SeedSequence(seed).spawn(chunks)[i], the first in this process and the others in
    forked worker processes; a single chunk runs here with the plain seed. Results depend on (seed,
    chunks) only. A progress line (replica-seconds of every chunk) shows on a terminal; an interrupted
    or failed batch leaves no worker running."""
    t0 = time.perf_counter()
    chunks = max(1, min(chunks, n_replicas))
    check_memory(Loop(task.make_vehicle(), task.make_disturbance(), pilot, task.signals, task.dt_s), n_replicas)
    with progress.bar(n_replicas * duration_s, desc, unit="replica-s") as line:
        if chunks == 1:
            scores = _chunk_scores(task, pilot, n_replicas, seed, duration_s, 1,
                                   progress.run_ticks(line, task.dt_s * n_replicas))
            return scores, time.perf_counter() - t0
        sizes = [n_replicas // chunks + (i < n_replicas % chunks) for i in range(chunks)]
        seeds = np.random.SeedSequence(seed).spawn(chunks)
        context = multiprocessing.get_context("fork")
        done = context.Value("d", 0.0)

        workers: list = []

        def show() -> None:  # every simulated second of this process's chunk, and while waiting
            line.update(done.value - line.n)
            _check_alive(workers)

        try:
            # forked before this process's chunk starts: each worker has the blocks before any reset
            for n, s in zip(sizes[1:], seeds[1:]):
                receive, send = context.Pipe(duplex=False)
                proc = context.Process(target=_worker, args=(send, task, pilot, n, s, duration_s, chunks, done),
                                       daemon=True)
                proc.start()
                send.close()
                workers.append((proc, receive))
            first = _chunk_scores(task, pilot, sizes[0], seeds[0], duration_s, chunks,
                                  _counter(done, sizes[0], task.dt_s, show))
            parts = [first] + _collect(workers, show)
        finally:
            for proc, _ in workers:
                if proc.is_alive():
                    proc.terminate()
                proc.join()
    scores = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
    return scores, time.perf_counter() - t0
