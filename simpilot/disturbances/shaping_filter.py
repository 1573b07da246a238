"""A shaping filter: white noise through a stable linear filter (seed 000 Sec. 3: the reticle; seed 001:
the Dryden gusts and the ship's heave).

The filter x_d' = A x_d + E w, outputs C x_d, w white with two-sided intensity W I (one or several
independent noise inputs, each column of E scaled to its own channel). Its `output` r = c x_d (the signal
a sum of sines reproduces) has the two-sided spectrum S(omega) = W sum_k |c (j omega I - A)^-1 E_k|^2 and
the variance (1/pi) int_0^inf S d omega = c X c', A X + X A' + E W E' = 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

from ..errors import ConfigError
from ..linear.resolvent import Resolvent
from ..linear.statespace import StateSpace, noise_covariance, stationary_covariance

if TYPE_CHECKING:
    from .sines import SinesDesign

#: below this condition number of its eigenvectors a filter's A is diagonalised for the band power's logarithm
DIAGONALISABLE_COND = 1e8


@dataclass(frozen=True)
class ShapingFilter:
    """`model` (states, one white-noise input, outputs; no inputs), noise intensity W, and the output r."""

    model: StateSpace
    intensity: float
    output: str

    def __post_init__(self) -> None:
        if self.model.B.shape[1] or self.model.E.shape[1] < 1:
            raise ConfigError("a shaping filter has white-noise inputs and no control inputs")
        if np.max(np.linalg.eigvals(self.model.A).real) >= 0:
            raise ConfigError("the shaping filter is not stable")
        self.model.output_index([self.output], "filter output")
        self.stationary_factor()  # a filter its noise does not wholly reach is refused here
        if self.n_noises == 1 and not self.variance() > 0:  # several noises: a named output may be still
            raise ConfigError(f"the filter's output {self.output!r} receives none of its white noise")

    @staticmethod
    def _factor(covariance: np.ndarray) -> np.ndarray:
        """L with L L' = covariance, for drawing the filter's states."""
        try:
            return np.linalg.cholesky(covariance)
        except np.linalg.LinAlgError:
            raise ConfigError("the shaping filter's white noise does not reach every state (its state "
                              "covariance is singular): remove the states it does not reach") from None

    @cached_property
    def stationary_covariance(self) -> np.ndarray:
        """X, the stationary state covariance: A X + X A' + E W E' = 0 (read-only: it is shared)."""
        X = stationary_covariance(self.A, self.E, self.W)
        X.flags.writeable = False
        return X

    @cached_property
    def _eigen(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """A = V diag(lambda) V^-1 as (lambda, V, V^-1) when A's eigenvectors are well conditioned, else None."""
        lam, V = np.linalg.eig(self.A)
        return (lam, V, np.linalg.inv(V)) if np.linalg.cond(V) < DIAGONALISABLE_COND else None

    def stationary_factor(self) -> np.ndarray:
        """L with L L' = X, the stationary state covariance (A X + X A' + E W E' = 0)."""
        return self._factor(self.stationary_covariance)

    @property
    def W(self) -> np.ndarray:
        """The noise inputs' intensity matrix, W I."""
        return self.intensity * np.eye(self.E.shape[1])

    @property
    def n_noises(self) -> int:
        return self.E.shape[1]

    @property
    def A(self) -> np.ndarray:
        return self.model.A

    @property
    def E(self) -> np.ndarray:
        return self.model.E

    @property
    def c(self) -> np.ndarray:
        return self.model.C[self.model.output_index([self.output])[0]]

    @cached_property
    def _resolvent(self) -> Resolvent:
        return Resolvent(self.A)

    def state_responses(self, omega_rad_s: float | np.ndarray) -> np.ndarray:
        """(j omega I - A)^-1 E: the state response to a unit complex exponential at each noise input,
        (n, k) for one frequency, (n_omega, n, k) for an array of them."""
        omega = np.asarray(omega_rad_s, float)
        out = self._resolvent.apply(omega.ravel(), self.E)
        return out.reshape(*omega.shape, *out.shape[1:])

    def state_response(self, omega_rad_s: float | np.ndarray) -> np.ndarray:
        """The state response of a one-input filter, (n,) or (n_omega, n) (sines stand in for one noise)."""
        if self.n_noises != 1:
            raise ConfigError(f"the filter has {self.n_noises} noise inputs: a sum of sines stands in for one")
        return self.state_responses(omega_rad_s)[..., 0]

    def spectrum(self, omega_rad_s: float) -> float:
        """Two-sided power spectral density of r, (unit of r)^2 s / rad."""
        return self.intensity * float(np.sum(np.abs(self.c @ self.state_responses(omega_rad_s)) ** 2))

    def variance(self) -> float:
        """Var r = c X c' with A X + X A' + E W E' = 0."""
        return float(self.c @ self.stationary_covariance @ self.c)

    def discretised(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(Phi, L): x_d[k+1] = Phi x_d[k] + L z[k], z ~ N(0, I), exact: Phi = e^{A dt} and
        L L' = int_0^dt e^{As} E W E' e^{A's} ds (Van Loan)."""
        return scipy.linalg.expm(self.A * dt), self._factor(noise_covariance(self.A, self.E, self.W, dt))

    def band_power(self, lo: float, hi: float) -> float:
        """(1/pi) int_lo^hi S(omega) d omega = c (P(hi) - P(lo)) c': the variance carried by the band [lo, hi],
        from the frequency-limited covariance of `limited_covariance`, exact."""
        return float(self.c @ (self.limited_covariance(hi) - self.limited_covariance(lo)) @ self.c)

    def limited_covariance(self, omega_rad_s: float) -> np.ndarray:
        """P(w) = (1/2pi) int_-w^w (j v I - A)^-1 E W E' (j v I - A)^-H dv = L X + X L^H, X the stationary
        covariance and L = (j/2pi) log((A + j w I)(A - j w I)^-1) (the frequency-limited Gramian, Gawronski &
        Juang 1990, Int. J. Systems Sci. 21(2)); the principal logarithm is the right branch for a stable A. For a
        diagonalisable A = V diag(lambda) V^-1 the logarithm acts on each (lambda + j w) / (lambda - j w); a
        defective one (a repeated pole) takes scipy's `logm`."""
        X = self.stationary_covariance
        if omega_rad_s == 0 or np.isinf(omega_rad_s):
            return np.zeros_like(X) if omega_rad_s == 0 else X.copy()
        if self._eigen is not None:
            lam, V, V_inv = self._eigen
            L = (V * ((0.5j / np.pi) * np.log((lam + 1j * omega_rad_s) / (lam - 1j * omega_rad_s)))) @ V_inv
        else:
            jw = 1j * omega_rad_s * np.eye(self.A.shape[0])
            L = (0.5j / np.pi) * scipy.linalg.logm(np.linalg.solve((self.A - jw).T, (self.A + jw).T).T)
        return (L @ X + X @ L.conj().T).real

    def band_edge(self, power_fraction: float) -> float:
        """Frequency below which `power_fraction` of the variance lies."""
        from scipy import optimize  # here: its import costs a run more than its design (`design_cache`)

        total = self.variance()
        f = lambda w: self.band_power(0.0, w) - power_fraction * total  # noqa: E731
        hi = 1.0
        while f(hi) < 0:
            hi *= 2.0
        return optimize.brentq(f, 1e-9, hi, xtol=1e-10)


@dataclass(frozen=True)
class DisturbanceModel:
    """A disturbance as a pilot models it: the shaping filter, with, when it is flown as a sum of sines,
    those sines and the filter's state amplitudes g_i under them (periodic steady state
    x_d(t) = sum_i Im[g_i e^{j(w_i t + phi_i)}])."""

    filter: ShapingFilter
    sines: "SinesDesign | None" = None
    state_amplitudes: np.ndarray | None = None
