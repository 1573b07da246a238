"""Statistics of runs and loop properties from frequency responses.

* `ScoreAccumulator`: RMS of the task's scores over the measurement window, per replica
  (a loop sink, so scores need no log).
* `mean_ci`: mean across replicas with a Student-t confidence interval.
* `loop_margins`: crossover frequency and phase margin of an open loop L(j omega).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from .task import Task


class ScoreAccumulator:
    """Sums squares of the score signals for ticks k >= start_tick.

    score = sqrt(sum over its signals of mean square), i.e. the RMS for one signal and
    sigma_LOS = sqrt(sigma_mu^2 + sigma_lambda^2) for two (seed 000 Sec. 4).
    """

    def __init__(self, task: Task, start_tick: int):
        names = task.signal_names
        self.scores = task.scores
        self.start_tick = start_tick
        self.columns = tuple(sorted({names.index(s) for sc in task.scores for s in sc.signals}))
        self._where = {c: i for i, c in enumerate(self.columns)}
        self._sum = None
        self.n_ticks = 0

    def record(self, k: int, values: np.ndarray) -> None:
        if k < self.start_tick:
            return
        sq = values**2
        self._sum = sq if self._sum is None else self._sum + sq
        self.n_ticks += 1

    def results(self, task: Task) -> dict[str, np.ndarray]:
        """Score name -> per-replica value; empty when no tick fell in the window."""
        if self.n_ticks == 0:
            return {}
        ms = self._sum / self.n_ticks
        names = task.signal_names
        return {
            sc.name: np.sqrt(sum(ms[:, self._where[names.index(s)]] for s in sc.signals))
            for sc in self.scores
        }


@dataclass(frozen=True)
class Estimate:
    mean: float
    half_width: float  # nan with one sample
    n: int
    level: float

    def interval(self) -> tuple[float, float]:
        return self.mean - self.half_width, self.mean + self.half_width


def mean_ci(values: np.ndarray, level: float = 0.95) -> Estimate:
    """Mean with the two-sided Student-t interval mean +- t_{(1+level)/2, n-1} s / sqrt(n)."""
    v = np.asarray(values, float)
    n = v.size
    if n < 2:
        return Estimate(float(v.mean()), float("nan"), n, level)
    half = stats.t.ppf(0.5 + level / 2, n - 1) * v.std(ddof=1) / np.sqrt(n)
    return Estimate(float(v.mean()), float(half), n, level)


@dataclass(frozen=True)
class Margins:
    crossover_rad_s: float
    phase_margin_deg: float


def loop_margins(omega_rad_s: np.ndarray, L: np.ndarray, crossing: str = "last") -> Margins:
    """A frequency where |L| falls through 1 (log-interpolated; the highest one, or with
    crossing="first" the lowest: the crossover-model w_c when a resonance peaks above 0 dB
    beyond it) and 180 + arg L there, with the phase unwrapped from the lowest frequency."""
    mag = np.abs(L)
    down = np.where((mag[:-1] >= 1) & (mag[1:] < 1))[0]
    if down.size == 0:
        return Margins(float("nan"), float("nan"))
    i = down[-1] if crossing == "last" else down[0]
    f = np.log(mag[i]) / (np.log(mag[i]) - np.log(mag[i + 1]))
    w = np.exp(np.log(omega_rad_s[i]) + f * (np.log(omega_rad_s[i + 1]) - np.log(omega_rad_s[i])))
    phase = np.unwrap(np.angle(L))
    ph = phase[i] + f * (phase[i + 1] - phase[i])
    pm = (np.degrees(ph) + 180.0 + 180.0) % 360.0 - 180.0
    return Margins(float(w), float(pm))


# --- measurement with sum-of-sines forcing (shared by model runs and human runs) -----------------
def fourier(x: np.ndarray, bins: np.ndarray) -> np.ndarray:
    """DFT coefficients X_k = sum_n x_n e^{-j 2 pi k n / N} of the last axis at the given bins."""
    return np.fft.rfft(x, axis=-1)[..., bins]


def describing_function(u: np.ndarray, e: np.ndarray, harmonics: np.ndarray) -> np.ndarray:
    """Y(j w_k) = U(j w_k) / E(j w_k) at the forcing harmonics (windows of whole periods)."""
    return fourier(u, harmonics) / fourier(e, harmonics)


def gap_spectrum(x: np.ndarray, dt: float, harmonics: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two-sided PSD (dt / N) |X|^2 averaged over the bins strictly between consecutive forcing
    harmonics: (gap-centre frequencies rad/s, PSD of each gap, shape (..., n_gaps))."""
    N = x.shape[-1]
    X = np.fft.rfft(x, axis=-1)
    P = dt / N * np.abs(X) ** 2
    centres, values = [], []
    for a, b in zip(harmonics[:-1], harmonics[1:]):
        if b - a < 2:
            continue
        inner = np.arange(a + 1, b)
        centres.append(2 * np.pi * inner.mean() / (N * dt))
        values.append(P[..., inner].mean(axis=-1))
    return np.array(centres), np.stack(values, axis=-1)


def interpolate_df(harm_omega: np.ndarray, Y: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Y at other frequencies: log-magnitude and unwrapped phase interpolated linearly in log w."""
    lw = np.log(harm_omega)
    mag = np.interp(np.log(omega), lw, np.log(np.abs(Y)))
    ph = np.interp(np.log(omega), lw, np.unwrap(np.angle(Y)))
    return np.exp(mag + 1j * ph)
