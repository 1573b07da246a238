"""The structural pilot's multi-axis prediction: the design plant closed by every axis with its switch
averaged (seed 003 Eqs 6-7), each axis's remnant scaled by its own error variance."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ...closed_loop import FrequencyLoop
from ...plant import DesignPlant
from .model import StructuralAxis


@dataclass(frozen=True)
class AveragedPrediction:
    """Stationary statistics of the loop with every switch averaged and the output-injected remnant of
    each axis scaled by its error variance, sigma^2 = A + B sigma^2. An axis with B_ii >= 1 has no
    such closure (its remnant alone would carry more than its error variance): its remnant is scaled
    by the remnant-free A_i instead (`running` False); the others close among themselves."""

    variance: dict[str, float]  # every linear signal and control, remnant included (deviations)
    A: np.ndarray               # remnant-free error variances of the axes
    B: np.ndarray               # error variance of axis i per unit error variance scaling axis j's remnant
    running: np.ndarray         # bool per axis: remnant follows the running error variance

    @property
    def error_variance(self) -> np.ndarray:
        """The sigma_ed^2 that scales each axis's remnant."""
        f, x = self.running, self.A.copy()
        if f.any():
            rhs = self.A[f] + self.B[np.ix_(f, ~f)] @ self.A[~f]
            x[f] = np.linalg.solve(np.eye(int(f.sum())) - self.B[np.ix_(f, f)], rhs)
        return x


def _running_axes(B: np.ndarray) -> np.ndarray:
    f = np.diag(B) < 1
    if f.any() and np.max(np.abs(np.linalg.eigvals(B[np.ix_(f, f)]))) >= 1:
        f[:] = False
    return f


def averaged_prediction(plant: DesignPlant, axes: list[StructuralAxis]) -> AveragedPrediction:
    """Frequency-domain statistics of `plant` closed by `axes` with the switch averaged: u = Y(jw) e + n
    (`closed_loop.FrequencyLoop`), n each axis's remnant rho sigma_ed^2 / (K Y_de)^2 (1/T_3)^2 /
    (w^2 + (1/T_3)^2) at its control."""
    displays = [a.display for a in axes]
    ctrl = [plant.controls.index(a.control) for a in axes]
    n_u = len(plant.controls)

    def describing_function(omega: np.ndarray) -> np.ndarray:
        Y = np.zeros((len(omega), n_u, len(axes)), complex)
        for i, a in enumerate(axes):
            Y[:, ctrl[i], i] = a.model.averaged(omega)
        return Y

    loop = FrequencyLoop(plant, displays, describing_function)
    spectra = np.zeros((len(loop.omega), n_u))
    for a, j in zip(axes, ctrl):  # remnant PSD per unit sigma_ed^2
        spectra[:, j] = a.model.remnant_shape(loop.omega) * a.model.p.rho / (a.element.gain * a.model.p.display_gain) ** 2
    rem = loop.remnant_mean_squares(spectra)[:, ctrl]
    dist = loop.disturbance_mean_squares()
    disp = [loop.names.index(d) for d in displays]
    gains = np.array([a.model.p.display_gain for a in axes])
    A = gains**2 * dist[disp]
    B = gains[:, None] ** 2 * rem[disp]
    pred = AveragedPrediction({}, A, B, _running_axes(B))
    var = dist + rem @ pred.error_variance
    return dataclasses.replace(pred, variance=dict(zip(loop.names, map(float, var))))
