"""The hands-off pilot: every control stays at trim."""

from __future__ import annotations

import numpy as np

from ..blocks import Needs
from ..closed_loop import FrequencyLoop
from ..config import Section
from ..decomposition import SpectralModel
from ..linear.discrete import DiscreteSystem
from ..plant import DesignPlant
from ..prediction import Prediction, with_exact_loop
from .context import PilotContext, no_variant


#: what the hands-off prediction is
HANDS_OFF = "hands-off: the disturbance alone"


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

    def describing_function(self, omega: np.ndarray) -> np.ndarray:
        """No response: (n_omega, n_controls, 0)."""
        return np.zeros((len(omega), len(self.controls), 0))

    def predict(self, plant: DesignPlant) -> Prediction:
        """The open loop: the signals the disturbance alone produces."""
        loop = FrequencyLoop(plant, (), self.describing_function)
        return with_exact_loop(plant, self, HANDS_OFF, dict(zip(loop.names, loop.disturbance_mean_squares())))

    def spectral_model(self, plant: DesignPlant) -> SpectralModel:
        """The open loop, the disturbance its only source (`decomposition`)."""
        return SpectralModel(HANDS_OFF, (), self.describing_function, ())

    def parameters(self) -> dict:
        return {}

    def close(self) -> None:
        """Nothing to release."""


def read(sec: Section, context: PilotContext, variant: str | None) -> None:
    """A pilot without parameters: only its variant is checked (it has none)."""
    no_variant("none", variant)


def design(plant: DesignPlant, params: None, dt: float) -> NullPilot:
    return NullPilot(plant.controls, dt)
