"""Seeded white-noise samples, one (n_replicas, k) array per tick, drawn ahead on a worker thread.

numpy's generators release the GIL while they fill an array, so drawing blocks of ticks on a
second thread overlaps random-number generation with the loop. The values are those of
``rng.standard_normal((n_ticks, n_replicas, k))`` read tick by tick: the block size and the
thread change nothing but the wall time.
"""

from __future__ import annotations

import queue
import threading

import numpy as np


#: draw ahead on a worker thread (off when every core already runs a loop, e.g. parallel chunks)
THREADED = True


class NoiseStream:
    def __init__(self, rng: np.random.Generator, shape: tuple[int, int], block_ticks: int = 64, depth: int = 3):
        self._rng = rng
        self._shape = shape
        self._block = block_ticks
        self._queue: queue.Queue = queue.Queue(maxsize=depth)
        self._stop = threading.Event()
        self._current = np.zeros((0, *shape))
        self._i = 0
        self._threaded = THREADED
        if self._threaded:
            threading.Thread(target=self._produce, daemon=True).start()

    def _produce(self) -> None:
        while not self._stop.is_set():
            block = self._rng.standard_normal((self._block, *self._shape))
            while not self._stop.is_set():
                try:
                    self._queue.put(block, timeout=0.1)
                    break
                except queue.Full:
                    continue

    def next(self) -> np.ndarray:
        if self._i == len(self._current):
            if self._threaded:
                self._current = self._queue.get()
            else:
                self._current = self._rng.standard_normal((self._block, *self._shape))
            self._i = 0
        sample = self._current[self._i]
        self._i += 1
        return sample

    def close(self) -> None:
        self._stop.set()
