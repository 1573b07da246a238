"""One run of a task: the loop with its score and log sinks, and the log's lifecycle.

A completed or Ctrl-C-interrupted run leaves a finalised MCAP whose metadata says which;
any error removes the unfinished log.
"""

from __future__ import annotations

import json
import multiprocessing
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from importlib import metadata as importlib_metadata
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from . import __version__, noise
from .analysis import ScoreAccumulator
from .disturbance import SumOfSines
from .errors import SimulationError
from .log import McapLog
from .loop import Loop, RunResult
from .pilots import make_pilot
from .task import Task

_PACKAGES = ("numpy", "scipy", "mcap", "mcap-protobuf-support", "protobuf")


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


def run_metadata(task: Task, loop: Loop, pilot: str, seed: int, n_replicas: int, duration_s: float) -> dict[str, str]:
    """Everything needed to reproduce the run (no wall-clock time: same seed, same bytes)."""
    d = task.disturbance
    meta = {
        "task_path": str(task.path),
        "task_toml": task.text,
        "aircraft_path": str(task.aircraft.path),
        "aircraft_toml": task.aircraft.text,
        "pilot": pilot,
        "seed": str(seed),
        "rng": "numpy.random.default_rng(seed).spawn(2) -> (disturbance, pilot)",
        "dt_s": repr(task.dt_s),
        "n_replicas": str(n_replicas),
        "duration_s": repr(duration_s),
        "run_in_s": repr(task.run_in_s),
        "disturbance": d.kind,
        "signal_units": json.dumps(dict(zip(task.signal_names, task.signal_units))),
        "versions": json.dumps(versions(), sort_keys=True),
    }
    if hasattr(loop.pilot, "parameters"):  # parameters the pilot derived rather than read from the task
        meta["pilot_parameters"] = json.dumps(loop.pilot.parameters(), sort_keys=True)
    if isinstance(loop.disturbance, SumOfSines):
        s = task.sines
        meta["sines"] = json.dumps({
            "harmonics": s.harmonics.tolist(),
            "omega_rad_s": s.omega_rad_s.tolist(),
            "amplitude": s.amplitude.tolist(),
            "period_s": s.period_s,
            "phases_rad": loop.disturbance.phases.tolist(),
        })
    return meta


def run(
    task: Task,
    pilot: str,
    *,
    n_replicas: int = 1,
    seed: int = 0,
    duration_s: float | None = None,
    realtime: bool = False,
    log_path: str | Path | None = None,
) -> RunOutcome:
    duration = task.duration_s if duration_s is None else duration_s
    if not duration > task.run_in_s:
        raise SimulationError(
            f"duration {duration:g} s must exceed the task's run-in of {task.run_in_s:g} s "
            "(scores are taken after it)"
        )
    loop = Loop(task, make_pilot(pilot, task))
    start_tick = int(round(task.run_in_s / task.dt_s))
    scores = ScoreAccumulator(task, start_tick)
    log = None
    if log_path is not None:
        # the metadata (which holds the phases drawn at reset) is written when the log is finished
        log = McapLog(log_path, task.signal_names, task.dt_s, n_replicas)
    sinks = (scores,) if log is None else (scores, log)
    t0 = time.perf_counter()
    try:
        result = loop.run(n_replicas=n_replicas, seed=seed, duration_s=duration, realtime=realtime, sinks=sinks)
    except BaseException:
        if log is not None:
            log.abort()
        raise
    wall = time.perf_counter() - t0
    path = None
    if log is not None:
        meta = run_metadata(task, loop, pilot, seed, n_replicas, duration)
        if result.timing is not None:
            meta["realtime"] = result.timing.summary()
        path = log.finish(result.status, meta, None if result.timing is None else result.timing.lateness_s)
    window = (task.run_in_s, result.time_s)
    return RunOutcome(result, scores.results(task), window, path, wall)


def _chunk_scores(task: Task, pilot: str, n_replicas: int, seed: np.random.SeedSequence,
                  duration_s: float, blas_threads: int | None = None) -> dict[str, np.ndarray]:
    if blas_threads is not None:  # a parallel chunk: one BLAS thread, noise drawn inline
        noise.THREADED = False
    with threadpool_limits(blas_threads):
        out = run(task, pilot, n_replicas=n_replicas, seed=seed, duration_s=duration_s)
    if out.result.status != "completed":
        raise SimulationError("a Monte Carlo chunk was interrupted")
    return out.scores


def run_scores(task: Task, pilot: str, *, n_replicas: int, seed: int, duration_s: float,
               chunks: int = 1) -> tuple[dict[str, np.ndarray], float]:
    """Per-replica scores of an unlogged batch, split into `chunks` seeded sub-batches run in
    parallel processes (chunk i seeded by SeedSequence(seed).spawn(chunks)[i]; one chunk runs
    in this process with the plain seed). Results depend on (seed, chunks) only."""
    t0 = time.perf_counter()
    if chunks <= 1:
        scores = _chunk_scores(task, pilot, n_replicas, seed, duration_s)
        return scores, time.perf_counter() - t0
    chunks = min(chunks, n_replicas)
    sizes = [n_replicas // chunks + (i < n_replicas % chunks) for i in range(chunks)]
    seeds = np.random.SeedSequence(seed).spawn(chunks)
    with ProcessPoolExecutor(chunks, mp_context=multiprocessing.get_context("fork")) as pool:
        parts = list(pool.map(_chunk_scores, [task] * chunks, [pilot] * chunks, sizes, seeds,
                              [duration_s] * chunks, [1] * chunks))
    scores = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
    return scores, time.perf_counter() - t0
