"""Time-domain block of a linear vehicle: exact ZOH stepping of a replica batch."""

from __future__ import annotations

import numpy as np

from ..statespace import zoh


class LinearVehicle:
    """x[k+1] = Phi x[k] + G u[k] for states shaped (n_replicas, n); inputs held over each tick.

    Only the states it owns are integrated: disturbance states that the vehicle dynamics do
    not depend on are supplied by the disturbance block.
    """

    def __init__(self, A: np.ndarray, B: np.ndarray, dt: float):
        d = zoh(A, B, dt)
        self.n_states = A.shape[0]
        self._PhiT = np.ascontiguousarray(d.Phi.T)
        self._GT = np.ascontiguousarray(d.G_late.T)
        self.x = np.zeros((0, self.n_states))
        self._tmp = self.x

    def reset(self, rng: np.random.Generator, n_replicas: int) -> np.ndarray:
        """Start every replica at trim (zero perturbation)."""
        self.x = np.zeros((n_replicas, self.n_states))
        self._tmp = np.empty_like(self.x)
        return self.x

    def step(self, u: np.ndarray) -> np.ndarray:
        np.matmul(self.x, self._PhiT, out=self._tmp)
        self._tmp += u @ self._GT
        self.x, self._tmp = self._tmp, self.x
        return self.x
