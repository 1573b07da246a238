"""The reticle disturbance: a shaping filter driven by white noise, or a sum of sines
that stands in for it (seed 000, Sec. 3).

The filter x_d' = A x_d + E w, r = c x_d (w white, two-sided intensity W) has the
two-sided spectrum S(omega) = W |c (j omega I - A)^-1 E|^2 and the variance
(1/pi) int_0^inf S d omega.  The sum of sines puts each sine at an integer
multiple of 2 pi / T_m and gives it the power of S over the band it stands for,
so the total variance equals the filter's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy import integrate, optimize

from .errors import ConfigError
from .noise import NoiseStream
from .statespace import noise_covariance, stationary_covariance


@dataclass(frozen=True)
class ShapingFilter:
    """x_d' = A x_d + E w,  r = c x_d, w white with intensity W."""

    A: np.ndarray
    E: np.ndarray
    c: np.ndarray
    intensity: float

    def state_response(self, omega_rad_s: float) -> np.ndarray:
        """(j omega I - A)^-1 E: the state response to a unit complex exponential input."""
        n = self.A.shape[0]
        return np.linalg.solve(1j * omega_rad_s * np.eye(n) - self.A, self.E[:, 0])

    def spectrum(self, omega_rad_s: float) -> float:
        """Two-sided power spectral density of r, (unit of r)^2 s / rad."""
        return self.intensity * abs(self.c @ self.state_response(omega_rad_s)) ** 2

    def variance(self) -> float:
        """Var r = c X c' with A X + X A' + E W E' = 0."""
        X = stationary_covariance(self.A, self.E, np.array([[self.intensity]]))
        return float(self.c @ X @ self.c)

    def band_power(self, lo: float, hi: float) -> float:
        """(1/pi) int_lo^hi S(omega) d omega: variance carried by the band [lo, hi]."""
        val, _ = integrate.quad(self.spectrum, lo, hi, limit=200, epsabs=1e-14, epsrel=1e-10)
        return val / np.pi

    def band_edge(self, power_fraction: float) -> float:
        """Frequency below which `power_fraction` of the variance lies."""
        total = self.variance()
        f = lambda w: self.band_power(0.0, w) - power_fraction * total  # noqa: E731
        hi = 1.0
        while f(hi) < 0:
            hi *= 2.0
        return optimize.brentq(f, 1e-9, hi, xtol=1e-10)


@dataclass(frozen=True)
class SinesDesign:
    """Sines at omega_i = k_i 2 pi / T_m with amplitudes a_i = sqrt(2 P_i)."""

    harmonics: np.ndarray
    omega_rad_s: np.ndarray
    amplitude: np.ndarray
    band_edges_rad_s: np.ndarray
    period_s: float

    @property
    def variance(self) -> float:
        return float(np.sum(self.amplitude**2) / 2.0)


def design_sines(
    filt: ShapingFilter, n_sines: int, period_s: float, band_power_fraction: float
) -> SinesDesign:
    """Spread `n_sines` distinct harmonics of 2 pi / T_m log-uniformly from the first harmonic
    to the band edge holding `band_power_fraction` of the filter's variance; each sine takes
    the filter power between the geometric midpoints to its neighbours (first band from 0,
    last band to infinity)."""
    if n_sines < 1:
        raise ConfigError(f"n_sines must be >= 1, got {n_sines}")
    if not 0 < band_power_fraction < 1:
        raise ConfigError(f"band_power_fraction must be in (0, 1), got {band_power_fraction}")
    w0 = 2 * np.pi / period_s
    k_top = max(n_sines, int(np.ceil(filt.band_edge(band_power_fraction) / w0)))
    grid = np.geomspace(1.0, k_top, n_sines)
    k = np.zeros(n_sines, dtype=int)
    for i, g in enumerate(grid):
        k[i] = max(int(round(g)), k[i - 1] + 1 if i else 1)
    omega = k * w0
    edges = np.concatenate([[0.0], np.sqrt(omega[:-1] * omega[1:]), [np.inf]])
    power = np.array([filt.band_power(edges[i], edges[i + 1]) for i in range(n_sines)])
    return SinesDesign(k, omega, np.sqrt(2.0 * power), edges, period_s)


def state_amplitudes(filt: ShapingFilter, design: SinesDesign) -> np.ndarray:
    """g_i = a_i H_x(j w_i) / (c H_x(j w_i)), shape (n_sines, n_states): the filter's steady-state
    state amplitudes under the sines, so that x_d(t) = sum_i Im[g_i e^{j(w_i t + phi_i)}] and
    c x_d(t) = sum_i a_i sin(w_i t + phi_i)."""
    return np.array([a * filt.state_response(w) / (filt.c @ filt.state_response(w))
                     for a, w in zip(design.amplitude, design.omega_rad_s)])


class SumOfSines:
    """Disturbance states of the filter in periodic steady state under the sines:

    x_d(t) = sum_i Im[g_i e^{j(omega_i t + phi_i)}],  g_i = a_i H_x(j omega_i) / (c H_x(j omega_i)),
    so that r(t) = c x_d(t) = sum_i a_i sin(omega_i t + phi_i) exactly, with every state
    consistent (e.g. pipper rate = r'). Phases are uniform on [0, 2 pi), drawn per replica.
    """

    def __init__(self, filt: ShapingFilter, design: SinesDesign, dt: float):
        self.design = design
        self.dt = dt
        self._g = state_amplitudes(filt, design)
        self.n_states = filt.A.shape[0]
        self.phases = np.zeros((0, len(design.omega_rad_s)))
        self._k = 0

    def reset(self, rng: np.random.Generator, n_replicas: int) -> np.ndarray:
        self.phases = rng.uniform(0.0, 2 * np.pi, size=(n_replicas, len(self.design.omega_rad_s)))
        z = self._g[None, :, :] * np.exp(1j * self.phases)[:, :, None]  # (n, s, d)
        # x = sin(w t) @ Re z + cos(w t) @ Im z, flattened over (replica, state)
        self._re = np.ascontiguousarray(z.real.transpose(1, 0, 2).reshape(z.shape[1], -1))
        self._im = np.ascontiguousarray(z.imag.transpose(1, 0, 2).reshape(z.shape[1], -1))
        self._n = n_replicas
        self._k = 0
        return self._evaluate()

    def _evaluate(self) -> np.ndarray:
        wt = self.design.omega_rad_s * (self._k * self.dt)
        return (np.sin(wt) @ self._re + np.cos(wt) @ self._im).reshape(self._n, self.n_states)

    def step(self) -> np.ndarray:
        self._k += 1
        return self._evaluate()


class FilteredNoise:
    """The shaping filter driven by white noise, discretised exactly:
    x_d[k+1] = Phi x_d[k] + L z[k], L L' = int_0^dt e^{As} E W E' e^{A's} ds, z ~ N(0, I);
    x_d[0] is drawn from the stationary covariance, so no run-in is needed for it."""

    def __init__(self, filt: ShapingFilter, dt: float):
        W = np.array([[filt.intensity]])
        self._PhiT = scipy.linalg.expm(filt.A * dt).T
        self._LT = np.linalg.cholesky(noise_covariance(filt.A, filt.E, W, dt)).T
        self._X0T = np.linalg.cholesky(stationary_covariance(filt.A, filt.E, W)).T
        self.n_states = filt.A.shape[0]
        self.x = np.zeros((0, self.n_states))
        self._noise = None

    def reset(self, rng: np.random.Generator, n_replicas: int) -> np.ndarray:
        self.x = rng.standard_normal((n_replicas, self.n_states)) @ self._X0T
        if self._noise is not None:
            self._noise.close()
        self._noise = NoiseStream(rng, self.x.shape)
        return self.x

    def close(self) -> None:
        """Stop the noise worker (the loop calls this when a run ends)."""
        if self._noise is not None:
            self._noise.close()

    def step(self) -> np.ndarray:
        self.x = self.x @ self._PhiT + self._noise.next() @ self._LT
        return self.x


def crest_factor(design: SinesDesign, phases: np.ndarray, n_points: int = 8192) -> float:
    """max |r| / rms r over one period T_m for one set of phases."""
    t = np.linspace(0.0, design.period_s, n_points, endpoint=False)
    r = np.sin(np.outer(t, design.omega_rad_s) + phases) @ design.amplitude
    return float(np.max(np.abs(r)) / np.sqrt(np.mean(r**2)))
