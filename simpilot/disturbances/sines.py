"""A sum of sines that stands in for a shaping filter's output (seed 000 Sec. 3: 13 sines for the reticle).

Each sine sits at an integer multiple of 2 pi / T_m and takes the power of the filter's spectrum
over the band it stands for, so the total variance equals the filter's. The filter's states are
set to their periodic steady state under the sines, so every output of the filter (the pipper and
its rate) is consistent.
"""

from __future__ import annotations

from dataclasses import dataclass

from typing import Sequence

import numpy as np

from .. import design_cache
from ..errors import ConfigError
from ..signals import Signal
from .shaping_filter import DisturbanceModel, ShapingFilter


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


#: how `design_sines` places the sines: log-uniformly over the band (seed 000's 13 sines), or one at the
#: median of each of n equal shares of the variance (a narrow-band spectrum such as seed 001's ship heave)
SPACINGS = ("log", "equal_power")


def design_sines(
    filt: ShapingFilter, n_sines: int, period_s: float, band_power_fraction: float, spacing: str = "log"
) -> SinesDesign:
    """Spread `n_sines` distinct harmonics of 2 pi / T_m log-uniformly from the first harmonic
    to the band edge holding `band_power_fraction` of the filter's variance ("log"), or at the
    frequencies below which (i + 1/2) / n of the variance lies ("equal_power"); each sine takes
    the filter power between the geometric midpoints to its neighbours (first band from 0,
    last band to infinity)."""
    if n_sines < 1:
        raise ConfigError(f"n_sines must be >= 1, got {n_sines}")
    if not 0 < band_power_fraction < 1:
        raise ConfigError(f"band_power_fraction must be in (0, 1), got {band_power_fraction}")
    if spacing not in SPACINGS:
        raise ConfigError(f"unknown sines spacing {spacing!r}; known: {', '.join(SPACINGS)}")
    return design_cache.cached("sines", (filt, n_sines, float(period_s), float(band_power_fraction), spacing),
                               lambda: _spread(filt, n_sines, period_s, band_power_fraction, spacing),
                               _encode, _decode)


def _encode(d: SinesDesign) -> dict:
    return {"harmonics": d.harmonics.tolist(), "omega_rad_s": d.omega_rad_s.tolist(), "amplitude": d.amplitude.tolist(),
            "band_edges_rad_s": d.band_edges_rad_s.tolist(), "period_s": d.period_s}


def _decode(kept: dict) -> SinesDesign:
    return SinesDesign(np.array(kept["harmonics"], int), np.array(kept["omega_rad_s"], float),
                       np.array(kept["amplitude"], float), np.array(kept["band_edges_rad_s"], float),
                       float(kept["period_s"]))


def _spread(filt: ShapingFilter, n_sines: int, period_s: float, band_power_fraction: float,
            spacing: str) -> SinesDesign:
    """`design_sines` without its checks and its cache."""
    w0 = 2 * np.pi / period_s
    if spacing == "log":
        k_top = max(n_sines, int(np.ceil(filt.band_edge(band_power_fraction) / w0)))
        grid = np.geomspace(1.0, k_top, n_sines)
    else:
        grid = np.array([filt.band_edge((i + 0.5) / n_sines) for i in range(n_sines)]) / w0
    k = np.zeros(n_sines, dtype=int)
    for i, g in enumerate(grid):
        k[i] = max(int(round(g)), k[i - 1] + 1 if i else 1)
    omega = k * w0
    edges = np.concatenate([[0.0], np.sqrt(omega[:-1] * omega[1:]), [np.inf]])
    power = np.array([filt.band_power(edges[i], edges[i + 1]) for i in range(n_sines)])
    return SinesDesign(k, omega, np.sqrt(2.0 * power), edges, period_s)


def given_sines(harmonics: Sequence[int], amplitude: Sequence[float], period_s: float) -> SinesDesign:
    """Sines a task gives (a laboratory's forcing, [disturbance.sines]): harmonics k_i of 2 pi / T_m (ascending) and
    their amplitudes; each stands for the band between the geometric midpoints to its neighbours."""
    omega = np.asarray(harmonics, int) * 2 * np.pi / period_s
    edges = np.concatenate([[0.0], np.sqrt(omega[:-1] * omega[1:]), [np.inf]])
    return SinesDesign(np.asarray(harmonics, int), omega, np.asarray(amplitude, float), edges, period_s)


def merged_sines(designs: Sequence[SinesDesign]) -> SinesDesign:
    """The sines of several components of one period as one design, by harmonic (each keeps its amplitude on its
    own output)."""
    k = np.concatenate([d.harmonics for d in designs])
    order = np.argsort(k, kind="stable")
    return given_sines(k[order], np.concatenate([d.amplitude for d in designs])[order], designs[0].period_s)


def state_amplitudes(filt: ShapingFilter, design: SinesDesign) -> np.ndarray:
    """g_i = a_i H_x(j w_i) / (c H_x(j w_i)), shape (n_sines, n_states): the filter's steady-state
    state amplitudes under the sines, so that x_d(t) = sum_i Im[g_i e^{j(w_i t + phi_i)}] and
    c x_d(t) = sum_i a_i sin(w_i t + phi_i)."""
    return np.array([a * filt.state_response(w) / (filt.c @ filt.state_response(w))
                     for a, w in zip(design.amplitude, design.omega_rad_s)])


def crest_factor(design: SinesDesign, phases: np.ndarray, n_points: int = 8192) -> float:
    """max |r| / rms r over one period T_m for one set of phases."""
    t = np.linspace(0.0, design.period_s, n_points, endpoint=False)
    r = np.sin(np.outer(t, design.omega_rad_s) + phases) @ design.amplitude
    return float(np.max(np.abs(r)) / np.sqrt(np.mean(r**2)))


#: ticks whose [sin, cos] a tick-by-tick run evaluates at once
TRIG_BLOCK_TICKS = 64


class SumOfSines:
    """The filter's outputs in periodic steady state under the sines (a Disturbance block):

    x_d(t) = sum_i Im[g_i e^{j(omega_i t + phi_i)}], so r(t) = c x_d(t) = sum_i a_i sin(omega_i t + phi_i)
    exactly and every output C x_d is consistent with it (e.g. the pipper rate is r'). Phases are
    uniform on [0, 2 pi), drawn per replica at reset.
    """

    name = "sum_of_sines"

    def __init__(self, filt: ShapingFilter, design: SinesDesign, dt: float):
        self.filter, self.design, self.dt = filt, design, dt
        #: phases every replica starts with (a recorded run's: `fix_phases`), instead of drawn at reset
        self.fixed_phases: np.ndarray | None = None
        self.state_amplitudes = state_amplitudes(filt, design)
        self._amplitudes = self.state_amplitudes @ filt.model.C.T  # (n_sines, n_outputs), complex
        self.output_signals: tuple[Signal, ...] = filt.model.outputs
        self.phases = np.zeros((0, len(design.omega_rad_s)))
        self.observe(filt.model.output_names)

    def observe(self, names: Sequence[str]) -> None:
        self._observed = self.filter.model.output_index(list(names), "disturbance output")

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None:
        self.phases = rng.uniform(0.0, 2 * np.pi, size=(n_replicas, len(self.design.omega_rad_s)))
        if self.fixed_phases is not None:
            self.phases = np.broadcast_to(self.fixed_phases, self.phases.shape).copy()
        z = self._amplitudes.T[self._observed][:, None, :] * np.exp(1j * self.phases)[None]  # (k, n, s)
        # output j: y_j = [sin(w t), cos(w t)] @ [Re z_j; Im z_j], its own (2 s, n) matrix, so that it
        # does not depend on which other outputs are observed
        self._basis = np.ascontiguousarray(np.concatenate([z.real, z.imag], axis=2).transpose(0, 2, 1))
        self._y = np.zeros((len(self._observed), n_replicas))
        self._k, self._evaluated = 0, -1
        self._block_start, self._block = 0, np.zeros((0, 2 * len(self.design.omega_rad_s)))

    def fix_phases(self, phases_rad: dict[str, np.ndarray]) -> None:
        """Every replica starts the sines at the phases given for the filter's output (a recorded run's)."""
        if self.filter.output in phases_rad:
            self.fixed_phases = np.asarray(phases_rad[self.filter.output], float)

    def _trig(self, t_s: float | np.ndarray) -> np.ndarray:
        """[sin(omega_i t), cos(omega_i t)] at a time t_s (2 n_sines,), or at each of an array of them."""
        wt = np.multiply.outer(t_s, self.design.omega_rad_s)
        return np.concatenate([np.sin(wt), np.cos(wt)], axis=-1)

    def outputs(self) -> np.ndarray:
        if self._evaluated != self._k:
            row = self._k - self._block_start
            if not 0 <= row < len(self._block):  # the trig of TRIG_BLOCK_TICKS ticks at once, as `outputs_over`'s
                self._block_start, row = self._k, 0
                self._block = self._trig(np.arange(self._k, self._k + TRIG_BLOCK_TICKS) * self.dt)
            trig = self._block[row]
            for basis, y in zip(self._basis, self._y):
                np.dot(trig, basis, out=y)
            self._evaluated = self._k
        return self._y.T

    def outputs_over(self, n_ticks: int) -> np.ndarray:
        """`blocks.SpanDisturbance`: output j over the ticks is trig (n_ticks, 2 n_sines) @ its basis."""
        out = np.matmul(self._trig(np.arange(self._k, self._k + n_ticks) * self.dt), self._basis)  # (outputs, ticks, n)
        self._k += n_ticks
        return out.transpose(1, 2, 0)

    def advance(self) -> None:
        self._k += 1

    def design_model(self) -> DisturbanceModel:
        return DisturbanceModel(self.filter, self.design, self.state_amplitudes)

    def parameters(self) -> dict:
        d = self.design
        return {"kind": self.name, "output": self.filter.output, "intensity": self.filter.intensity,
                "harmonics": d.harmonics.tolist(), "omega_rad_s": d.omega_rad_s.tolist(),
                "amplitude": d.amplitude.tolist(), "period_s": d.period_s, "phases_rad": self.phases.tolist()}

    def close(self) -> None:
        """Nothing to release."""
