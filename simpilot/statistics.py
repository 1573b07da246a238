"""Statistics across replicas: means with Student-t confidence intervals."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Estimate:
    mean: float
    half_width: float  # nan with one sample
    n: int
    level: float

    def interval(self) -> tuple[float, float]:
        return self.mean - self.half_width, self.mean + self.half_width


def half_width(sd: float, n: int, level: float = 0.95) -> float:
    """t_{(1+level)/2, n-1} sd / sqrt(n): the half-width of the Student-t interval of a mean of n samples."""
    from scipy.special import stdtrit  # here: scipy.special's import would cost every run's start-up 35 ms

    return float(stdtrit(n - 1, 0.5 + level / 2) * sd / np.sqrt(n))  # stdtrit: the Student-t quantile


def mean_ci(values: np.ndarray, level: float = 0.95) -> Estimate:
    """Mean with the two-sided Student-t interval mean +- t_{(1+level)/2, n-1} s / sqrt(n)."""
    v = np.asarray(values, float)
    n = v.size
    if n < 2:
        return Estimate(float(v.mean()), float("nan"), n, level)
    return Estimate(float(v.mean()), half_width(float(v.std(ddof=1)), n, level), n, level)
