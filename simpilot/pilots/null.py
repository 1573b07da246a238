"""The hands-off pilot: every control stays at trim."""

from __future__ import annotations

import numpy as np

from ..task import Task


class NullPilot:
    name = "none"

    def __init__(self, displays: tuple[str, ...], n_controls: int):
        self.displays = displays
        self.n_controls = n_controls
        self._zeros = np.zeros((0, n_controls))

    @classmethod
    def from_task(cls, task: Task) -> "NullPilot":
        return cls(task.displays, len(task.controls))

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None:
        self._zeros = np.zeros((n_replicas, self.n_controls))

    def step(self, displays: np.ndarray) -> np.ndarray:
        return self._zeros
