"""What a run will need, known before its first tick: its log's size against the free disk (and the
file-size limit), its memory against the memory available; one message saying how much and what to
do when it cannot fit.

The log size is exact before compression (`mcap_log.message_bytes` per logged tick; LZ4 saves little
on noisy doubles). The memory is measured: the loop runs a few ticks at two small batch sizes under
`tracemalloc` and the per-replica slope is scaled to the batch.
"""

from __future__ import annotations

import math
import os
import resource
import shutil
import time
import tracemalloc
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from .errors import Interrupted, SimulationError
from .loop import Loop

#: batches below this size are not measured (their memory is a few hundred MB at most)
MEASURED_FROM_REPLICAS = 4096
TRIAL_REPLICAS = (256, 512)
TRIAL_TICKS = 5
#: the memory trials' pairs, their slopes' median taken (one pair's peaks can be a transient's)
TRIAL_REPEATS = 3
#: margin on the measured memory (allocator overhead, arrays tracemalloc does not see; a 10^6-replica
#: crossover run measured 812 B per replica here and took 1.19 kB of resident memory each)
MEMORY_MARGIN = 2.0
#: the longest run refused before it starts (a week), and the smallest run measured for it (shorter runs are
#: far from a week at any measured speed: 1e9 replica-ticks at 300 us per replica-tick, a JSBSim replica's, is 3.5 days)
MAX_WALL_S = 7 * 86400.0
TIMED_FROM_REPLICA_TICKS = 10**9
#: the most replicas of that trial (a JSBSim replica's FDM takes ~40 ms to load and trim)
TIMED_REPLICAS = 64
#: bytes the log's metadata (task, aircraft, filter files, parameters) may take
METADATA_BYTES = 1 << 20
#: a log larger than this is announced before the run starts
ANNOUNCE_LOG_BYTES = 100 * 10**6
LESS_LOG = "--no-log, --log-every N (every N-th tick) or --log-replicas A:B (a subset)"


def size_text(n_bytes: float) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:.3g} {unit}"
    return f"{n_bytes:.0f} B"


@dataclass(frozen=True)
class LogPlan:
    """How much of a run a log holds."""

    n_signals: int
    n_replicas: int   # logged
    n_ticks: int      # logged

    @property
    def bytes(self) -> int:
        from .sinks.mcap_log import message_bytes  # mcap and protobuf: for the runs that log
        return self.n_ticks * message_bytes(self.n_signals, self.n_replicas) + METADATA_BYTES

    def check(self, path: Path) -> None:
        """Refuse a log the disk or the file-size limit cannot hold."""
        need = self.bytes
        what = (f"the log of {self.n_replicas} replica(s) x {self.n_ticks} ticks x {self.n_signals} signals "
                f"needs up to {size_text(need)}")
        folder = next((p for p in (path.parent, *path.parent.parents) if p.exists()), Path("."))
        free = shutil.disk_usage(folder).free
        if need > free:
            raise SimulationError(f"{what}, and {folder} has {size_text(free)} free; log less: {LESS_LOG}")
        limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
        if limit != resource.RLIM_INFINITY and need > limit:
            raise SimulationError(f"{what}, above this process's file-size limit of {size_text(limit)} "
                                  f"(ulimit -f); log less: {LESS_LOG}")


def available_memory_bytes() -> int:
    """MemAvailable of /proc/meminfo (Linux), else the free physical pages."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def bytes_per_replica(loop: Loop) -> float:
    """Memory one more replica takes in `loop`: the median over TRIAL_REPEATS of the slope of tracemalloc's peak
    between two trial batches of a few ticks (blocks reset and closed as in a run); where it is not positive (a
    transient of fixed size is the peak of both trials: seen in the suite, 590 kB twice), the larger batch's peak
    per replica, which bounds it from above."""
    slopes, largest = [], 0.0
    was_tracing = tracemalloc.is_tracing()
    for _ in range(TRIAL_REPEATS):
        peaks = []
        for n in TRIAL_REPLICAS:
            if not was_tracing:
                tracemalloc.start()
            tracemalloc.reset_peak()
            base = tracemalloc.get_traced_memory()[0]
            trial = loop.run(n_replicas=n, seed=0, duration_s=TRIAL_TICKS * loop.dt)
            if trial.stopped_by is not None:  # a signal during the trial ends the run it was for
                raise Interrupted(trial.stopped_by)
            peaks.append(tracemalloc.get_traced_memory()[1] - base)
            if not was_tracing:
                tracemalloc.stop()
        slopes.append((peaks[1] - peaks[0]) / (TRIAL_REPLICAS[1] - TRIAL_REPLICAS[0]))
        largest = max(largest, peaks[1] / TRIAL_REPLICAS[1])
    slope = sorted(slopes)[len(slopes) // 2]  # the median of an odd number
    return slope if slope > 0 else largest


def seconds_per_tick(loop: Loop, n_replicas: int) -> float:
    """The loop's wall time per tick for `n_replicas`: the ticks of a two-second trial between its first and last
    progress report (the blocks' set-up left out), of at most `TIMED_REPLICAS`, scaled linearly beyond (an
    overestimate: a tick's fixed cost does not grow with the replicas)."""
    n = min(n_replicas, TIMED_REPLICAS)
    marks: list[float] = []
    every = max(1, int(round(1.0 / loop.dt)))  # the loop reports once per simulated second
    trial = loop.run(n_replicas=n, seed=0, duration_s=(2 * every + 1) * loop.dt,
                     progress=lambda _k, _late: marks.append(time.perf_counter()))
    if trial.stopped_by is not None:
        raise Interrupted(trial.stopped_by)
    return (marks[-1] - marks[0]) / (2 * every) * max(1.0, n_replicas / n)


def check_wall_time(loop: Loop, n_replicas: int, n_ticks: int, realtime: bool = False) -> None:
    """Refuse a run this machine would take longer than `MAX_WALL_S` to finish: a paced run takes its simulated
    time; another is measured when it holds at least `TIMED_FROM_REPLICA_TICKS` (shorter runs cannot take that
    long)."""
    if realtime and n_ticks * loop.dt > MAX_WALL_S:
        raise SimulationError(f"a paced run of {n_ticks * loop.dt:,.6g} s takes as long on the wall clock; at most "
                              f"{MAX_WALL_S / 86400:g} days")
    if realtime or n_replicas * n_ticks < TIMED_FROM_REPLICA_TICKS:
        return
    per_tick = seconds_per_tick(loop, n_replicas)
    wall = per_tick * n_ticks
    if wall > MAX_WALL_S:
        raise SimulationError(
            f"{n_replicas:,} replica(s) x {n_ticks:,} ticks ({n_ticks * loop.dt:,.6g} s) would take about "
            f"{wall / 86400:,.3g} days here ({per_tick * 1e6:,.0f} us per tick, measured); at most "
            f"{MAX_WALL_S / 86400:g} days: a shorter run, or fewer replicas per chunk")


def check_memory(loop: Loop, n_replicas: int) -> None:
    """Refuse a batch whose measured memory exceeds what is available."""
    if n_replicas < MEASURED_FROM_REPLICAS:
        return
    per = bytes_per_replica(loop) * MEMORY_MARGIN
    need = per * n_replicas
    free = available_memory_bytes()
    if need > free:
        fit = max(1, math.floor(free / per))
        raise SimulationError(
            f"{n_replicas} replicas need about {size_text(need)} of memory ({size_text(per)} each), and "
            f"{size_text(free)} is available; run at most ~{fit} replicas at once (split the batch over several seeds)")


_BLAS: list = []  # the process's threadpool controller, made once (`one_blas_thread`)


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """BLAS held to one thread while the block runs (a design's, a prediction's, a run's small products: a second
    thread only adds contention). scipy's own BLAS is loaded first, so that the limit reaches it; the libraries
    are found once per process (threadpoolctl's scan takes 3 ms and 0.1 MB, a transient that would stand out of
    `bytes_per_replica`'s trials), and limited through that controller after."""
    if not _BLAS:
        from importlib import import_module

        from threadpoolctl import ThreadpoolController

        import_module("scipy.linalg")
        _BLAS.append(ThreadpoolController())
    with _BLAS[0].limit(limits=1, user_api="blas"):
        yield
