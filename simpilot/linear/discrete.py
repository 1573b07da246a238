"""Discrete-time linear systems and their feedback loops (the exact maps the realisations run).

A `DiscreteSystem` is x[k+1] = Phi x[k] + G u[k], y[k] = C x[k] + D u[k]; its last `noise_inputs`
inputs are unit white noises n[k] ~ N(0, I). Series (`then`), side-by-side (`beside`) and routed
(`route`) connections build a pilot's map from its parts; `feedback_matrix` closes a loop and
`growth_rate` reads its stability.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.linalg

from ..errors import NumericalError


@dataclass(frozen=True)
class DiscreteSystem:
    """x[k+1] = Phi x[k] + G u[k],  y[k] = C x[k] + D u[k]; the last `noise_inputs` inputs are unit
    white noises."""

    Phi: np.ndarray
    G: np.ndarray
    C: np.ndarray
    D: np.ndarray
    noise_inputs: int = 0

    @property
    def n_states(self) -> int:
        return self.Phi.shape[0]

    @staticmethod
    def gain(K: np.ndarray | float) -> "DiscreteSystem":
        K = np.atleast_2d(np.asarray(K, float))
        return DiscreteSystem(np.zeros((0, 0)), np.zeros((0, K.shape[1])), np.zeros((K.shape[0], 0)), K)

    @staticmethod
    def delay(n_ticks: int) -> "DiscreteSystem":
        """y[k] = u[k - n] (SISO shift register)."""
        if n_ticks == 0:
            return DiscreteSystem.gain(1.0)
        Phi = np.eye(n_ticks, k=-1)
        G, C = np.zeros((n_ticks, 1)), np.zeros((1, n_ticks))
        G[0, 0], C[0, -1] = 1.0, 1.0
        return DiscreteSystem(Phi, G, C, np.zeros((1, 1)))

    def _noiseless(self, other: "DiscreteSystem") -> None:
        if self.noise_inputs or other.noise_inputs:
            raise ValueError("series and side-by-side connections take systems without noise inputs")

    def then(self, other: "DiscreteSystem") -> "DiscreteSystem":
        """Series connection: self's output drives other's input."""
        self._noiseless(other)
        n1, n2 = self.Phi.shape[0], other.Phi.shape[0]
        Phi = np.block([[self.Phi, np.zeros((n1, n2))], [other.G @ self.C, other.Phi]])
        G = np.vstack([self.G, other.G @ self.D])
        C = np.hstack([other.D @ self.C, other.C])
        return DiscreteSystem(Phi, G, C, other.D @ self.D)

    def beside(self, other: "DiscreteSystem") -> "DiscreteSystem":
        """Block-diagonal union: inputs and outputs stacked, no interaction."""
        self._noiseless(other)
        return DiscreteSystem(scipy.linalg.block_diag(self.Phi, other.Phi), scipy.linalg.block_diag(self.G, other.G),
                              scipy.linalg.block_diag(self.C, other.C), scipy.linalg.block_diag(self.D, other.D))


def route(channels: Sequence[DiscreteSystem], inputs: Sequence[int], outputs: Sequence[int],
          n_inputs: int, n_outputs: int) -> DiscreteSystem:
    """SISO channels side by side, channel i reading input inputs[i] and driving output outputs[i]
    (of n_inputs and n_outputs)."""
    together = channels[0]
    for c in channels[1:]:
        together = together.beside(c)
    into = np.zeros((len(channels), n_inputs))
    into[np.arange(len(channels)), list(inputs)] = 1.0
    out = np.zeros((n_outputs, len(channels)))
    out[list(outputs), np.arange(len(channels))] = 1.0
    return DiscreteSystem.gain(into).then(together).then(DiscreteSystem.gain(out))


def feedback_matrix(plant: DiscreteSystem, controller: DiscreteSystem) -> np.ndarray:
    """State matrix over [x_p; x_c] of the loop u = controller(y), y = plant(u) (positive feedback):
    with u = F (C_c x_c + D_c C_p x_p), F = (I - D_c D_p)^-1, and y = C_p x_p + D_p u."""
    m = controller.D.shape[0]
    I_DD = np.eye(m) - controller.D @ plant.D
    if abs(np.linalg.det(I_DD)) < 1e-12:
        raise NumericalError("the feedback loop is not well posed (I - D_c D_p is singular)")
    F = np.linalg.inv(I_DD)
    u = F @ np.hstack([controller.D @ plant.C, controller.C])  # u over [x_p; x_c]
    y = np.hstack([plant.C, np.zeros((plant.C.shape[0], controller.Phi.shape[0]))]) + plant.D @ u
    return scipy.linalg.block_diag(plant.Phi, controller.Phi) + np.vstack([plant.G @ u, controller.G @ y])


def growth_rate(M: np.ndarray, dt: float, slowest_rad_s: float = 0.0) -> np.ndarray:
    """max Re s (1/s) over the poles s = ln(z) / dt of the discrete state matrix M (or a stack of them)
    with |s| >= slowest_rad_s: < 0 when every mode at least that fast decays. A positive
    slowest_rad_s leaves out modes too slow to matter over a run (and the pole at s = 0 of an
    integrator whose rate alone is fed back). Poles at z = 0 (delay registers) decay at once."""
    z = np.linalg.eigvals(M)
    with np.errstate(divide="ignore"):
        s = np.log(z.astype(complex)) / dt
    s = np.where((np.abs(z) > 1e-300) & (np.abs(s) >= slowest_rad_s), s.real, -np.inf)
    return np.max(s, axis=-1)


def loop_growth_rate(plant: DiscreteSystem, controller: DiscreteSystem, dt: float,
                     slowest_rad_s: float = 0.0) -> float:
    """`growth_rate` of the loop u = controller(y), y = plant(u)."""
    return float(growth_rate(feedback_matrix(plant, controller), dt, slowest_rad_s))
