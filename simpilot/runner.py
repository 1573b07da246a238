"""One run of a task: its blocks in the loop with the score and log sinks, and the log's lifecycle;
batches of replicas split into seeded chunks run in parallel processes.

A completed or Ctrl-C-interrupted run leaves a finalised MCAP whose metadata says which; any error
removes the unfinished log.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import pickle
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from importlib import metadata as importlib_metadata
from pathlib import Path

import numpy as np

from . import __version__, noise
from .blocks import Pilot
from .errors import SimulationError
from .loop import Loop, RunResult
from .sinks.mcap_log import McapLog
from .sinks.scores import ScoreAccumulator
from .task import Task

_PACKAGES = ("numpy", "scipy", "mcap", "mcap-protobuf-support", "protobuf")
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


def run_metadata(task: Task, loop: Loop, seed: int, n_replicas: int, duration_s: float) -> dict[str, str]:
    """Everything needed to reproduce the run (no wall-clock time: same seed, same bytes)."""
    filt = task.disturbance.filter_path
    return {
        "task_path": str(task.path),
        "task_toml": task.text,
        "vehicle_path": str(task.vehicle_path),
        "vehicle_toml": task.vehicle_path.read_text(encoding="utf-8"),
        "disturbance_filter_path": str(filt),
        "disturbance_filter_toml": filt.read_text(encoding="utf-8"),
        "pilot": loop.pilot.name,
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


def run(task: Task, pilot: Pilot, *, n_replicas: int = 1, seed: int | np.random.SeedSequence = 0,
        duration_s: float | None = None, realtime: bool = False, log_path: str | Path | None = None) -> RunOutcome:
    duration = task.duration_s if duration_s is None else duration_s
    if not duration > task.run_in_s:
        raise SimulationError(
            f"duration {duration:g} s must exceed the task's run-in of {task.run_in_s:g} s "
            "(scores are taken after it)"
        )
    loop = Loop(task.make_vehicle(), task.make_disturbance(), pilot, task.signals, task.dt_s)
    scores = ScoreAccumulator(task.scores, task.signals, int(round(task.run_in_s / task.dt_s)))
    log = None if log_path is None else McapLog(log_path)
    sinks = (scores,) if log is None else (scores, log)
    t0 = time.perf_counter()
    try:
        result = loop.run(n_replicas=n_replicas, seed=seed, duration_s=duration, realtime=realtime, sinks=sinks)
        wall = time.perf_counter() - t0
        path = None
        if log is not None:
            # the metadata holds what the blocks drew at reset (the sines' phases)
            meta = run_metadata(task, loop, seed, n_replicas, duration)
            if result.timing is not None:
                meta["realtime"] = result.timing.summary()
            path = log.finish(result.status, meta, None if result.timing is None else result.timing.lateness_s)
    finally:
        for sink in sinks:  # an unfinished log is removed
            sink.close()
    return RunOutcome(result, scores.results(), (task.run_in_s, result.time_s), path, wall)


def _chunk_scores(task: Task, pilot: Pilot, n_replicas: int, seed: np.random.SeedSequence,
                  duration_s: float, parallel: bool) -> dict[str, np.ndarray]:
    with noise.drawn_inline() if parallel else contextlib.nullcontext():  # every core runs a chunk
        out = run(task, pilot, n_replicas=n_replicas, seed=seed, duration_s=duration_s)
    if out.result.status == "interrupted":  # Ctrl-C: the batch ends as interrupted (exit 130), in any process
        raise KeyboardInterrupt
    return out.scores


def _pickled_chunk_scores(blocks: bytes, n_replicas: int, seed: np.random.SeedSequence,
                          duration_s: float) -> dict[str, np.ndarray]:
    task, pilot = pickle.loads(blocks)
    return _chunk_scores(task, pilot, n_replicas, seed, duration_s, parallel=True)


def run_scores(task: Task, pilot: Pilot, *, n_replicas: int, seed: int, duration_s: float,
               chunks: int = 1) -> tuple[dict[str, np.ndarray], float]:
    """Per-replica scores of an unlogged batch, split into `chunks` seeded sub-batches run in parallel:
    chunk i seeded by SeedSequence(seed).spawn(chunks)[i], the first in this process and the others in
    worker processes; a single chunk runs here with the plain seed. Results depend on (seed, chunks)
    only."""
    t0 = time.perf_counter()
    chunks = max(1, min(chunks, n_replicas))
    if chunks == 1:
        scores = _chunk_scores(task, pilot, n_replicas, seed, duration_s, parallel=False)
        return scores, time.perf_counter() - t0
    sizes = [n_replicas // chunks + (i < n_replicas % chunks) for i in range(chunks)]
    seeds = np.random.SeedSequence(seed).spawn(chunks)
    # the other chunks in worker processes, the first one here meanwhile; the blocks are pickled before
    # the first chunk starts (the pool pickles on a thread, which would race with this chunk's reset)
    blocks = pickle.dumps((task, pilot))
    with ProcessPoolExecutor(chunks - 1, mp_context=multiprocessing.get_context("fork")) as pool:
        others = pool.map(_pickled_chunk_scores, [blocks] * (chunks - 1), sizes[1:], seeds[1:],
                          [duration_s] * (chunks - 1))
        parts = [_chunk_scores(task, pilot, sizes[0], seeds[0], duration_s, parallel=True)] + list(others)
    scores = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
    return scores, time.perf_counter() - t0
