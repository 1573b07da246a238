"""Pure delays of sampled signals: a ring of the last samples of an array signal."""

from __future__ import annotations

import numpy as np


class DelayLine:
    """x[k - d] for 0 <= d <= max_delay after `push(x[k])`; zero before the first push.

    Storage is slot-major, (depth, *sample_shape) with depth = max_delay + 1: every delayed sample is
    one contiguous array, and for samples shaped (width, n_replicas) `history()` is one
    (depth * width, n_replicas) matrix (for a FIR over the whole line). The sample x[k - d] sits in
    slot (position - 1 - d) mod depth; the next push overwrites slot `position`.
    """

    def __init__(self, max_delay: int):
        if max_delay < 0:
            raise ValueError(f"max_delay must be >= 0, got {max_delay}")
        self.depth = max_delay + 1
        self.position = 0
        self._buffer = np.zeros((self.depth, 0))

    def reset(self, sample_shape: tuple[int, ...]) -> None:
        self._buffer = np.zeros((self.depth, *sample_shape))
        self._slots = list(self._buffer)  # one view per slot
        self.position = 0

    def push(self, x: np.ndarray) -> None:
        self._slots[self.position][...] = x
        self.position = (self.position + 1) % self.depth

    def next_slot(self) -> np.ndarray:
        """The slot the next sample goes to, to be filled in place and then `commit`ted (no copy)."""
        return self._slots[self.position]

    def commit(self) -> None:
        self.position = (self.position + 1) % self.depth

    def delayed(self, d: int) -> np.ndarray:
        """x[k - d], a view valid until the next push."""
        return self._slots[(self.position - 1 - d) % self.depth]

    def delayed_rows(self, d: np.ndarray) -> np.ndarray:
        """x[k - d_i][i] for each row i of the sample (a copy)."""
        return self._buffer[(self.position - 1 - d) % self.depth, np.arange(len(d))]

    def history(self) -> np.ndarray:
        """Every slot, slot by slot: (depth * width, ...) for samples shaped (width, ...)."""
        return self._buffer.reshape(self.depth * self._buffer.shape[1], *self._buffer.shape[2:])
