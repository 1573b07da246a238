"""One run of a task: its blocks in the loop with the score and log sinks, and the log's lifecycle;
batches of replicas split into seeded chunks, run by the current executor (`executors`).

A completed or interrupted (Ctrl-C, SIGTERM) run leaves a finalised MCAP whose metadata says which;
any error removes the unfinished log; a killed run leaves a recoverable ``.partial``.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import platform
import time
from dataclasses import dataclass
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from . import __version__, executors, noise
from .blocks import Disturbance, Pilot, Sink
from .errors import ConfigError, Interrupted
from .loop import Loop, RunResult, Timing, stopping_on_signals
from .resources import (MEASURED_FROM_REPLICAS, TIMED_FROM_REPLICA_TICKS, LogPlan, check_memory,
                        check_wall_time)
from .sinks.scores import ScoreAccumulator
from .task import Task

if TYPE_CHECKING:  # the log's module (mcap, protobuf) is imported by the runs that log
    from .sinks.mcap_log import Series

_PACKAGES = ("numpy", "scipy", "jsbsim", "mcap", "mcap-protobuf-support", "protobuf", "foxglove-schemas-protobuf")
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
    from .sinks.mcap_log import TIMING_TOPIC, Series
    return Series(TIMING_TOPIC, "Timing", {"lateness_s": timing.lateness_s,
                                           "overrun": (timing.lateness_s >= timing.dt_s).astype(float)})


def pilot_series(pilot: Pilot) -> tuple[Series, ...]:
    """What a pilot recorded per tick besides its controls (`telemetry()`: a person's raw stick)."""
    from .sinks.mcap_log import Series
    telemetry = getattr(pilot, "telemetry", None)
    return () if telemetry is None else tuple(
        Series(f"/simpilot/{name}", name.capitalize(), columns) for name, columns in telemetry().items())


def run(task: Task, pilot: Pilot, *, n_replicas: int = 1, seed: int | np.random.SeedSequence = 0,
        duration_s: float | None = None, realtime: bool = False, log_path: LogRequest | str | Path | None = None,
        progress: Callable[[int, np.ndarray | None], None] | None = None,
        viewers: tuple[Sink, ...] = (), disturbance: Disturbance | None = None) -> RunOutcome:
    """One run with its scores, (`log_path`) its log and its `viewers` (sinks its caller made and closes), of the
    task's disturbance or the block given (a recorded run's sines at their phases: `importing`).
    What it needs is checked before the first tick: the log's size against the disk, the memory of
    `n_replicas` against what is available (a batch's chunk: where it runs), the log's name (reserved, locked, never an input file). A run shorter than the task's run-in flies
    and logs, and has no scores."""
    duration = task.duration_s if duration_s is None else duration_s
    loop = Loop(task.make_vehicle(), disturbance or task.make_disturbance(), pilot, task.signals, task.dt_s)
    scores = _score_sink(task)
    request = _request(log_path)
    sinks: tuple = (scores,)
    # from the memory check to the log's finalisation a signal only stops the loop (a second one
    # cannot cut the finalisation); one that came before the first tick leaves the run empty
    with stopping_on_signals(loop) as arrived:
        try:
            check_memory(loop, n_replicas)
            check_wall_time(loop, n_replicas, int(round(duration / task.dt_s)), realtime)
            if request is not None:
                log_plan(task, n_replicas, duration, request).check(request.path)
                from .sinks.mcap_log import McapLog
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


def _score_sink(task: Task) -> ScoreAccumulator:
    """The sink of a run's scores: the task's, over its window."""
    return ScoreAccumulator(task.scores, task.signals, int(round(task.run_in_s / task.dt_s)))


def run_together(task: Task, pilot: Pilot, *, chunks: Sequence[tuple[int, int | np.random.SeedSequence]],
                 duration_s: float, progress: Callable[[int, np.ndarray | None], None] | None = None
                 ) -> list[RunOutcome]:
    """Unlogged runs of `run`, one per chunk (n_replicas, seed), flown side by side where the fused loop pays
    (`Loop.run_together`: each chunk's numbers are its own run's to rounding); their memory and wall time are
    checked as one batch's."""
    loop = Loop(task.make_vehicle(), task.make_disturbance(), pilot, task.signals, task.dt_s)
    sinks = [_score_sink(task) for _ in chunks]
    n_replicas = sum(n for n, _ in chunks)
    with stopping_on_signals(loop) as arrived:
        check_memory(loop, n_replicas)
        check_wall_time(loop, n_replicas, int(round(duration_s / task.dt_s)), False)
        t0 = time.perf_counter()
        results = loop.run_together([(n, seed, (sink,)) for (n, seed), sink in zip(chunks, sinks)],
                                    duration_s=duration_s, progress=progress)
        wall = time.perf_counter() - t0
    return [RunOutcome(r, sink.results(), (task.run_in_s, r.time_s), None, wall,
                       r.stopped_by or (arrived[0] if arrived else None)) for r, sink in zip(results, sinks)]


def _chunk(shared: tuple[Task, Pilot], args: tuple, report: Callable[[float], None]) -> dict[str, np.ndarray]:
    """A job of `chunk_jobs`: its unlogged chunks' per-replica scores in chunk order (flown by `run_together`,
    their memory checked where they run), its replica-seconds to `report`."""
    task, pilot = shared
    chunks, duration_s, inline, vehicle_sha256 = args
    check_vehicle_file(task, vehicle_sha256)
    n_replicas = sum(n for n, _ in chunks)

    def ticks(k: int, _lateness) -> None:
        report(k * task.dt_s * n_replicas)

    with noise.drawn_inline() if inline else contextlib.nullcontext():  # every core runs a chunk
        outs = run_together(task, pilot, chunks=chunks, duration_s=duration_s, progress=ticks)
    stopped = [out.stopped_by for out in outs if out.stopped_by is not None]
    if stopped:  # the batch ends as interrupted
        raise Interrupted(stopped[0])
    return concatenate([out.scores for out in outs])


def file_sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def check_vehicle_file(task: Task, sha256: str) -> None:
    """The vehicle file a chunk builds its vehicle from (on its worker) is the one its batch began with."""
    try:
        same = file_sha256(task.vehicle_path) == sha256
    except OSError as exc:
        raise ConfigError(f"{task.vehicle_path}: cannot be read where the chunk runs ({exc.strerror or exc}): the "
                          "workers need the task's files at the same paths") from None
    if not same:
        raise ConfigError(f"{task.vehicle_path} is not the file the batch began with (changed since, or another copy "
                          "where the chunk runs)")


def check_chunks(n_replicas: int, chunks: int) -> None:
    """A batch's chunks each hold a replica at least."""
    if not 1 <= chunks <= n_replicas:
        raise ConfigError(f"{chunks} chunk(s) of {n_replicas} replica(s): a batch has 1 to {n_replicas} chunks "
                          "(each holds at least one replica)")


def chunk_sizes(n_replicas: int, chunks: int) -> list[int]:
    """Replicas per chunk: as even as they divide, the first ones one larger."""
    chunks = max(1, min(chunks, n_replicas))
    return [n_replicas // chunks + (i < n_replicas % chunks) for i in range(chunks)]


def chunk_jobs(task: Task, pilot: Pilot, n_replicas: int, seed: int, duration_s: float,
               chunks: int, together: int = 1) -> list[executors.Job]:
    """An unlogged batch as seeded chunks: chunk i of several seeded by SeedSequence(seed).spawn(chunks)[i], a
    single chunk by the plain seed; a job holds `together` (at least 1) consecutive chunks (`run_together`: side by
    side where the fused loop pays, which is faster than one after another, fewer products for the same replicas).
    Results depend on (seed, chunks) only, and on `together` only to rounding, wherever the chunks run."""
    sizes = chunk_sizes(n_replicas, chunks)
    seeds = [seed] if len(sizes) == 1 else np.random.SeedSequence(seed).spawn(len(sizes))
    shared, sha256, pairs = (task, pilot), file_sha256(task.vehicle_path), list(zip(sizes, seeds))
    per_job = max(1, together)
    groups = [tuple(pairs[i:i + per_job]) for i in range(0, len(pairs), per_job)]
    return [executors.Job(_chunk, shared, (group, duration_s, len(sizes) > 1, sha256),
                          sum(n for n, _ in group) * duration_s) for group in groups]


def run_scores(task: Task, pilot: Pilot, *, n_replicas: int, seed: int, duration_s: float,
               chunks: int = 1, desc: str = "Monte Carlo") -> tuple[dict[str, np.ndarray], float]:
    """Per-replica scores of an unlogged batch of `chunk_jobs`, run by the current executor (`executors.using`;
    default: this machine's processes), with a progress line of every chunk's replica-seconds on a terminal.
    An interrupted or failed batch leaves no worker running."""
    t0 = time.perf_counter()
    executor = executors.current()
    check_local_resources(executor, task, pilot, chunk_sizes(n_replicas, chunks), duration_s)
    parts = executor.run(chunk_jobs(task, pilot, n_replicas, seed, duration_s, chunks), desc)
    return concatenate(parts), time.perf_counter() - t0


def check_local_resources(executor: executors.Executor, task: Task, pilot: Pilot, sizes: list[int],
                          duration_s: float) -> None:
    """Refuse, before any chunk starts, the replicas this machine would hold at once (`check_memory`) and a chunk
    that would run for more than a week (`check_wall_time`); each chunk checks its own too, where it runs."""
    n, ticks = executor.local_replicas(sizes), int(round(duration_s / task.dt_s))
    if n >= MEASURED_FROM_REPLICAS or max(sizes) * ticks >= TIMED_FROM_REPLICA_TICKS:
        loop = Loop(task.make_vehicle(), task.make_disturbance(), pilot, task.signals, task.dt_s)
        check_memory(loop, n)
        check_wall_time(loop, max(sizes), ticks)


def concatenate(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Chunks' per-replica scores, one after the other."""
    return {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
