"""Every signal of every tick in memory (for tests and analyses of short runs)."""

from __future__ import annotations

import numpy as np

from ..blocks import Stream


class MemoryRecorder:
    """Keeps the signals it reads (all by default): `array()` is (n_ticks, n_replicas, n_signals)."""

    def __init__(self, signals: tuple[str, ...] | None = None):
        self.signals = signals
        self.names: tuple[str, ...] = ()
        self.frames: list[np.ndarray] = []

    def start(self, stream: Stream) -> None:
        self.names, self.frames = stream.names, []

    def record(self, k: int, values: np.ndarray) -> None:
        self.frames.append(values.copy())

    def array(self) -> np.ndarray:
        return np.stack(self.frames)

    def signal(self, name: str) -> np.ndarray:
        """One signal, (n_ticks, n_replicas)."""
        return self.array()[:, :, self.names.index(name)]

    def close(self) -> None:
        """Nothing to release."""
