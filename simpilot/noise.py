"""Seeded white-noise samples for a block, one (n_replicas, width) array per tick.

numpy's generators release the GIL while they fill an array, so drawing blocks of ticks on a worker
thread overlaps random-number generation with the loop. The values are those of
``rng.standard_normal((n_ticks, n_replicas, width))`` read tick by tick (`next`) or a span of ticks
at once (`take`): the block size and the thread change nothing but the wall time.
"""

from __future__ import annotations

import contextlib
import queue
import threading
import weakref

import numpy as np

#: draw ahead on a worker thread (see `drawn_inline`)
THREADED = True


@contextlib.contextmanager
def drawn_inline():
    """Streams started within draw their noise on the loop's own thread: for batch processes that
    already fill every core, where a worker thread would only compete with them."""
    global THREADED
    threaded, THREADED = THREADED, False
    try:
        yield
    finally:
        THREADED = threaded


#: ticks drawn at once: many on a worker thread (fewer hand-overs), few inline (a block stays in cache)
BLOCK_TICKS = {True: 64, False: 8}
#: blocks a worker thread may draw ahead of the loop
QUEUE_BLOCKS = 3


class NoiseSource:
    """The noise of one block over its runs: `reset` starts a stream (closing the last), `close` ends it."""

    def __init__(self, width: int):
        self.width = width
        self._stream: _Stream | None = None

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None:
        self.close()
        self._stream = _Stream(rng, (BLOCK_TICKS[THREADED], n_replicas, self.width))
        self.next = self._stream.next  # bound straight to the stream: the hot path has no extra call

    def next(self) -> np.ndarray:
        """The next tick's sample, (n_replicas, width)."""
        raise RuntimeError("NoiseSource.next before reset")

    def take(self, n_ticks: int) -> np.ndarray:
        """The next n_ticks ticks' samples at once, (n_ticks, n_replicas, width): those of n_ticks calls of `next`."""
        if self._stream is None:
            raise RuntimeError("NoiseSource.take before reset")
        return self._stream.take(n_ticks)

    def close(self) -> None:
        if self._stream is not None:
            self._stream.close()
            self._stream = None
            del self.next

    def __getstate__(self) -> dict:  # a designed block is shipped to batch processes between runs
        return {k: v for k, v in self.__dict__.items() if k not in ("_stream", "next")} | {"_stream": None}


class _Stream:
    """A stream's blocks, drawn ahead on a worker thread that ends when the stream is closed or dropped (the
    thread holds the queue, never the stream, so a block's stream is freed with the block)."""

    def __init__(self, rng: np.random.Generator, block_shape: tuple[int, int, int]):
        self._rng, self._shape = rng, block_shape
        self._current = np.zeros((0, *block_shape[1:]))
        self._i = 0
        self._threaded = THREADED
        if self._threaded:
            self._queue: queue.Queue = queue.Queue(maxsize=QUEUE_BLOCKS)
            self._stop = threading.Event()
            threading.Thread(target=_produce, args=(rng, block_shape, self._queue, self._stop), daemon=True).start()
            weakref.finalize(self, self._stop.set)

    def _refill(self) -> None:
        self._current = self._queue.get() if self._threaded else self._rng.standard_normal(self._shape)
        self._i = 0

    def next(self) -> np.ndarray:
        if self._i == len(self._current):
            self._refill()
        sample = self._current[self._i]
        self._i += 1
        return sample

    def take(self, n_ticks: int) -> np.ndarray:
        parts = []
        while n_ticks:
            if self._i == len(self._current):
                self._refill()
            parts.append(self._current[self._i:self._i + n_ticks])
            self._i += len(parts[-1])
            n_ticks -= len(parts[-1])
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    def close(self) -> None:
        if self._threaded:
            self._stop.set()


def _produce(rng: np.random.Generator, shape: tuple[int, int, int], blocks: queue.Queue, stop: threading.Event) -> None:
    """Fill `blocks` with rng.standard_normal(shape) draws, in order, until `stop` is set."""
    while not stop.is_set():
        block = rng.standard_normal(shape)
        while not stop.is_set():
            try:
                blocks.put(block, timeout=0.1)
                break
            except queue.Full:
                continue
