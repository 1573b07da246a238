"""RMS scores over the measurement window, accumulated during the run (no log needed)."""

from __future__ import annotations

import numpy as np

from ..blocks import Stream
from ..signals import SignalMap


class ScoreAccumulator:
    """Each score is the RMS of its signal over the ticks k >= start_tick, per replica (seed 000 Sec. 4:
    standard deviations of errors and controls). A root-sum-square signal is scored from the sums of
    squares of its terms, E[s^2] = sum_i E[x_i^2] (`SignalMap.mean_squares`): sigma_LOS =
    sqrt(sigma_mu^2 + sigma_lambda^2) without its per-tick square root."""

    def __init__(self, scores: tuple[str, ...], signals: SignalMap, start_tick: int):
        self.scores, self.start_tick, self._map = tuple(scores), start_tick, signals
        self.signals = signals.mean_square_terms(self.scores)  # what the sink reads
        self._sum = np.zeros((0, len(self.signals)))
        self.n_ticks = 0

    def start(self, stream: Stream) -> None:
        # signal-major, as the loop's own arrays, so every operation runs over contiguous replicas
        self._sum = np.zeros((stream.n_replicas, len(self.signals)), order="F")
        self._square = np.zeros_like(self._sum)
        self.n_ticks = 0

    def record(self, k: int, values: np.ndarray) -> None:
        if k < self.start_tick:
            return
        np.multiply(values, values, out=self._square)
        self._sum += self._square
        self.n_ticks += 1

    def record_block(self, k0: int, values: np.ndarray) -> None:
        """`record` of the ticks k0, k0 + 1, ... of values (n_ticks, n_replicas, n_signals) at once."""
        window = values[max(0, self.start_tick - k0):]
        self._sum += np.einsum("tij,tij->ij", window, window)
        self.n_ticks += len(window)

    def results(self) -> dict[str, np.ndarray]:
        """Score -> per-replica RMS over the window; empty when no tick fell in it."""
        if self.n_ticks == 0:
            return {}
        mean_squares = self._sum / self.n_ticks
        ms = self._map.mean_squares({n: mean_squares[:, j] for j, n in enumerate(self.signals)})
        return {name: np.sqrt(ms[name]) for name in self.scores}

    def close(self) -> None:
        """Nothing to release."""
