"""The shaping filter driven by white noise (the OCM's own model of the reticle, seed 000 Sec. 3)."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..linear.stepper import LinearStepper
from ..noise import NoiseSource
from ..signals import Signal
from .shaping_filter import DisturbanceModel, ShapingFilter


class FilteredNoise:
    """The filter discretised exactly (a Disturbance block):
    x_d[k+1] = Phi x_d[k] + L z[k], L L' = int_0^dt e^{As} E W E' e^{A's} ds, z ~ N(0, I);
    x_d[0] is drawn from the stationary covariance, so no run-in is needed for it."""

    name = "filtered_noise"

    def __init__(self, filt: ShapingFilter, dt: float):
        self.filter, self.dt = filt, dt
        self._Phi, self._L = filt.discretised(dt)
        self._X0T = filt.stationary_factor().T
        self.output_signals: tuple[Signal, ...] = filt.model.outputs
        self._noise = NoiseSource(filt.A.shape[0])
        self.observe(filt.model.output_names)

    def observe(self, names: Sequence[str]) -> None:
        rows = self.filter.model.output_index(list(names), "disturbance output")
        C = self.filter.model.C[rows]
        self._stepper = LinearStepper(self._Phi, self._L, C, np.zeros((len(rows), self._L.shape[1])),
                                      np.zeros(len(rows)))

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None:
        self._stepper.reset(rng.standard_normal((n_replicas, self._Phi.shape[0])) @ self._X0T)
        self._noise.reset(rng, n_replicas)

    def outputs(self) -> np.ndarray:
        return self._stepper.outputs(None)

    def advance(self) -> None:
        self._stepper.advance(self._noise.next())

    def outputs_over(self, n_ticks: int) -> np.ndarray:
        """`blocks.SpanDisturbance`, by the recursion tick by tick over the span's noises (those `advance` draws)."""
        return self._stepper.outputs_over(self._noise.take(n_ticks))

    def design_model(self) -> DisturbanceModel:
        return DisturbanceModel(self.filter)

    def parameters(self) -> dict:
        return {"kind": self.name, "output": self.filter.output, "intensity": self.filter.intensity}

    def close(self) -> None:
        self._noise.close()
