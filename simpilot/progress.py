"""Progress lines on stderr (tqdm) for work that lasts longer than `DELAY_S`; nothing when stderr is
not a terminal (pipes, CI, batch jobs)."""

from __future__ import annotations

import sys
import threading
import time
from contextlib import contextmanager
from typing import Callable, Iterator

import numpy as np
from tqdm import tqdm

#: work shorter than this shows no progress line
DELAY_S = 2.0
tqdm.monitor_interval = 0  # no monitor thread in a process that forks a batch's workers


#: a batch's worker processes show no lines of their own (their client shows the batch's)
SILENT = False


def enabled() -> bool:
    return not SILENT and sys.stderr.isatty()


def bar(total: float, desc: str, unit: str = "s sim") -> tqdm:
    """A progress bar that appears after `DELAY_S` and leaves no line behind."""
    return tqdm(total=total, desc=desc, unit=unit, delay=DELAY_S, disable=not enabled(), leave=False,
                file=sys.stderr, dynamic_ncols=True, bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} {unit} "
                "[{elapsed}<{remaining}{postfix}]")


@contextmanager
def stage(desc: str) -> Iterator[None]:
    """An elapsed-time line for a step of unknown length (a pilot's design), after `DELAY_S`."""
    if not enabled():
        yield
        return
    done = threading.Event()
    t0 = time.monotonic()

    def show() -> None:
        if done.wait(DELAY_S):
            return
        with tqdm(total=None, bar_format="{desc}", leave=False, file=sys.stderr) as line:
            while True:
                line.set_description_str(f"{desc} ... {time.monotonic() - t0:.0f} s")
                if done.wait(0.5):
                    break

    worker = threading.Thread(target=show, daemon=True)
    worker.start()
    try:
        yield
    finally:
        done.set()
        worker.join()


def run_ticks(line: tqdm, dt_s: float) -> Callable[[int, np.ndarray | None], None]:
    """The loop's progress callback: simulated seconds on `line`, and in real time the lateness so far."""

    def update(k: int, lateness_s: np.ndarray | None) -> None:
        if lateness_s is not None and lateness_s.size:
            line.set_postfix_str(f"lateness p99 {np.percentile(lateness_s, 99) * 1e3:.2f} ms, "
                                 f"max {lateness_s.max() * 1e3:.2f} ms", refresh=False)
        line.update(k * dt_s - line.n)

    return update
