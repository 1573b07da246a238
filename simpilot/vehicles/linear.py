"""A linear vehicle flown by its exact zero-order-hold map (the F-14 tracking model of seed 000)."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from ..blocks import VehicleSystem, check_divergence
from ..linear.discrete import DiscreteSystem
from ..linear.model_file import load_model_file
from ..linear.statespace import zoh
from ..linear.stepper import LinearStepper
from ..plant import VehicleModel
from ..signals import Signal


class LinearVehicle:
    """x[k+1] = Phi x[k] + G [u; w][k],  y = y0 + C x + D [u; w]: exact for controls u and exogenous
    inputs w held over each tick, and for the model's forcings (`plant.Forcing`), integrated exactly. Every replica
    starts at the operating point (x = 0); a state beyond the divergence limit stops the run (checked every
    simulated second). Without forcings that map is all it runs (`blocks.DiscreteVehicle`)."""

    linear = True

    def __init__(self, name: str, model: VehicleModel, dt: float, source: str = "", bases: tuple[Path, ...] = ()):
        self.name, self.dt, self.source = name, dt, source
        self.bases = bases  # the files the model file extends: their text goes into the log with it
        sys = model.system
        self.input_signals: tuple[Signal, ...] = sys.inputs[:model.n_controls]
        self.exogenous_signals: tuple[Signal, ...] = sys.inputs[model.n_controls:]
        self.output_signals: tuple[Signal, ...] = sys.outputs
        self._model = model
        disc = zoh(sys.A, sys.B, dt)
        self._Phi, self._G = disc.Phi, disc.G_late
        # the model's forcings (`plant.Forcing`): two more inputs each, [cos; sin] of w k dt, exact over the tick
        forcing = [(f.omega_rad_s, f.tick_columns(sys.A, dt)) for f in model.forcing]
        self._forcing_omega = np.array([w for w, _ in forcing])
        if forcing:
            self._G = np.hstack([self._G] + [cols for _, cols in forcing])
        self._check_every = max(1, int(round(1.0 / dt)))
        self._k = 0
        self._exogenous = bool(self.exogenous_signals)
        self.observe(sys.output_names)

    def observe(self, names: Sequence[str]) -> None:
        sys = self._model.system
        rows = sys.output_index(list(names), "vehicle output")
        self._y0 = np.array([self._model.operating_point.get(n, 0.0) for n in names])
        self._C, self._D = sys.C[rows], sys.D[rows]
        D = np.hstack([self._D, np.zeros((len(rows), 2 * len(self._forcing_omega)))])
        self._stepper = LinearStepper(self._Phi, self._G, self._C, D, self._y0)

    def discrete_system(self) -> VehicleSystem | None:
        """Its map over [u; w] and its observed outputs; None with forcings (inputs of its own)."""
        if self._forcing_omega.size:
            return None
        return VehicleSystem(DiscreteSystem(self._Phi, self._G, self._C, self._D), self._y0)

    def check_state(self, x: np.ndarray, t_s: float) -> None:
        check_divergence(x, self._model.system.state_names, t_s, "vehicle state")

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None:
        self._stepper.reset(np.zeros((n_replicas, self._Phi.shape[0])))
        self._v = np.zeros((n_replicas, self._G.shape[1]))  # [u; w; forcing] of the tick, filled in place
        self._k = 0

    def _inputs(self, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        """[u; w; cos, sin of each forcing] of tick k (u alone without the others), valid until the next call."""
        if not (self._exogenous or self._forcing_omega.size):
            return u
        v, n_u, n_w = self._v, u.shape[1], w.shape[1]
        v[:, :n_u] = u
        v[:, n_u:n_u + n_w] = w
        if self._forcing_omega.size:
            phase = self._forcing_omega * self._k * self.dt
            v[:, n_u + n_w:] = np.stack([np.cos(phase), np.sin(phase)], axis=1).ravel()
        return v

    def outputs(self, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        return self._stepper.outputs(self._inputs(u, w))

    def advance(self, u: np.ndarray, w: np.ndarray) -> None:
        self._stepper.advance(self._inputs(u, w))
        self._k += 1
        if self._k % self._check_every == 0:
            self.check_state(self._stepper.state, self._k * self.dt)

    def design_model(self) -> VehicleModel:
        return self._model

    def parameters(self) -> dict:
        out = {"kind": "linear", "model": self.name, "source": self.source}
        if self.bases:
            out["extends"] = {str(b): b.read_text(encoding="utf-8") for b in self.bases}
        return out

    def close(self) -> None:
        """Nothing to release."""


def load_linear_vehicle(path: str | Path, dt: float) -> LinearVehicle:
    """The vehicle of a linear-model file (`linear.model_file`)."""
    f = load_model_file(path)
    n_u = len(f.model.inputs) - f.n_exogenous
    return LinearVehicle(f.name, VehicleModel(f.model, n_u, dict(f.operating_point)), dt, str(f.path), f.bases)
