"""The hands-off pilot: every control stays at trim."""

from __future__ import annotations

import numpy as np

from ..blocks import Needs
from ..closed_loop import FrequencyLoop
from ..linear.discrete import DiscreteSystem
from ..plant import DesignPlant
from ..prediction import Prediction, with_exact_loop


class NullPilot:
    name = "none"
    needs = Needs()
    displays: tuple[str, ...] = ()

    def __init__(self, controls: tuple[str, ...], dt: float):
        self.controls, self.dt = tuple(controls), dt
        self._zeros = np.zeros((0, len(self.controls)))

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None:
        self._zeros = np.zeros((len(self.controls), n_replicas)).T

    def step(self, displays: np.ndarray) -> np.ndarray:
        return self._zeros

    def discrete_system(self) -> DiscreteSystem:
        return DiscreteSystem.gain(np.zeros((len(self.controls), 0)))

    def predict(self, plant: DesignPlant) -> Prediction:
        """The open loop: the signals the disturbance alone produces."""
        loop = FrequencyLoop(plant, (), lambda w: np.zeros((len(w), len(self.controls), 0)))
        return with_exact_loop(plant, self, "hands-off: the disturbance alone",
                               dict(zip(loop.names, loop.disturbance_mean_squares())))

    def parameters(self) -> dict:
        return {}

    def close(self) -> None:
        """Nothing to release."""


def design(plant: DesignPlant, params: None, dt: float) -> NullPilot:
    return NullPilot(plant.controls, dt)
