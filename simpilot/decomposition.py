"""A pilot model's prediction read the way OCM researchers read it: each signal's variance by source and by
frequency band, and which displays the pilot uses.

The loop is the design plant closed by the pilot's describing function Y(jw) (`closed_loop.FrequencyLoop`);
every source is independent of the others, so each signal's variance is the sum of one term per source,

    sigma_s^2 = sum_k (1/pi) int_0^inf |T_s,k(jw)|^2 dw,

with T_s,k the loop's response of signal s to source k: the disturbance (each white input of its shaping
filter through T_d H_x, or each sine line |T_d g|^2 / 2 at its frequency), the vehicle's known forcings
(`plant.Forcing`: lines at their frequencies) and each of the pilot's own noises,
injected at the controls (T_n n_k, n_k the source's two-sided amplitude at each control: for the OCM the
observation noise on display i, Y_p,perceived[:, i] sqrt(V_y,i), and the motor noise on control j,
(T_N jw + I)^-1[:, j] sqrt(V_u,j)). The band terms split each integral at `BAND_EDGES_RAD_S`. The terms add up
to the model's own prediction (to the grid's and the delay approximation's precision: `Decomposition.gap`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from .closed_loop import OMEGA, FrequencyLoop
from .plant import DesignPlant

#: the bands' edges, rad/s: periods over 200 s (2 pi / 200), then decades up to the neuromuscular range
BAND_EDGES_RAD_S = (2 * np.pi / 200, 0.1, 1.0, 10.0)


@dataclass(frozen=True)
class Source:
    """One of a pilot's own noises: its two-sided amplitude at each control on the grid `closed_loop.OMEGA`,
    (len(OMEGA), n_controls) complex, |.|^2 its power spectral density there."""

    name: str
    amplitude: np.ndarray


@dataclass(frozen=True)
class DisplayUse:
    """How much the pilot uses one display: its threshold's describing-function gain N (1: no threshold), its
    observation-noise intensity, and the share of each commanded control's variance its own innovations drive
    (the OCM's estimate is driven by the filter's innovations, white and independent display by display)."""

    display: str
    threshold_gain: float
    noise_intensity: float
    command_share: dict[str, float]


@dataclass(frozen=True)
class SpectralModel:
    """What a pilot's prediction is made of, in the frequency domain."""

    model: str                               # the prediction it decomposes
    displays: tuple[str, ...]
    describing_function: Callable[[np.ndarray], np.ndarray]  # omega -> (n_omega, n_controls, n_displays)
    sources: tuple[Source, ...]              # the pilot's own noises
    filtered_disturbance: bool = False       # the model sees the disturbance as its shaping filter (the OCM's)
    display_use: tuple[DisplayUse, ...] = ()


@dataclass(frozen=True)
class Decomposition:
    """`variance[s, k, b]`: signal s's variance from source k in band b (deviations from the operating point,
    the signals' units squared); `predicted[s]` the model's own variance of s."""

    model: str
    signals: tuple[str, ...]
    sources: tuple[str, ...]
    band_edges_rad_s: tuple[float, ...]
    variance: np.ndarray
    predicted: dict[str, float]
    display_use: tuple[DisplayUse, ...] = ()

    def total(self, signal: str) -> float:
        return float(self.variance[self.signals.index(signal)].sum())

    def gap(self, signal: str) -> float:
        """(sum of the terms - the model's own variance) / the model's own variance."""
        own = self.predicted[signal]
        return self.total(signal) / own - 1 if own > 0 else 0.0

    def band_labels(self) -> list[str]:
        e = [f"{x:.3g}" for x in self.band_edges_rad_s]
        return [f"<{e[0]}"] + [f"{a}-{b}" for a, b in zip(e, e[1:])] + [f">{e[-1]}"]


def _band_integrals(psd: np.ndarray, edges: Sequence[float]) -> np.ndarray:
    """(1/pi) int of the two-sided spectra psd (n_omega on OMEGA, n) over each band: (n, n_bands)."""
    from scipy.integrate import cumulative_trapezoid  # not on a run's path: scipy.integrate is slow to import

    log_w = np.log(OMEGA)
    cum = cumulative_trapezoid(psd * OMEGA[:, None], log_w, axis=0, initial=0.0) / np.pi
    at = np.array([np.interp(np.log(e), log_w, np.arange(len(OMEGA))) for e in edges])  # fractional indices
    lo, frac = np.floor(at).astype(int), at - np.floor(at)
    marks = cum[lo] * (1 - frac[:, None]) + cum[np.minimum(lo + 1, len(OMEGA) - 1)] * frac[:, None]
    marks = np.vstack([np.zeros((1, psd.shape[1])), marks, cum[-1:]])
    return np.diff(marks, axis=0).T


def _lines_by_band(omega_rad_s, mean_squares, edges: Sequence[float]) -> np.ndarray:
    """Spectral lines (mean squares (n_lines, n) at omega_rad_s) summed into the bands: (n, n_bands)."""
    mean_squares = np.asarray(mean_squares, float)
    by_band = np.zeros((mean_squares.shape[1], len(edges) + 1))
    np.add.at(by_band.T, np.searchsorted(np.asarray(edges), omega_rad_s), mean_squares)
    return by_band


def decompose(plant: DesignPlant, spectral: SpectralModel, predicted: dict[str, float],
              signals: Sequence[str], edges: Sequence[float] = BAND_EDGES_RAD_S) -> Decomposition:
    """The variance of each of `signals` (linear signals, controls and root sums of squares of them) by
    source and band; `predicted` the model's own mean squares (`Prediction.continuous`)."""
    loop = FrequencyLoop(plant, spectral.displays, spectral.describing_function)
    T_d, T_n = loop.transfers(OMEGA)
    dist = plant.disturbance
    terms: list[tuple[str, np.ndarray]] = []  # (source, (n_loop_signals, n_bands))
    if dist.sines is not None and not spectral.filtered_disturbance:
        Ts, _ = loop.transfers(dist.sines.omega_rad_s)
        lines = np.abs(np.einsum("fsd,fd->fs", Ts, dist.state_amplitudes)) ** 2 / 2  # (n_sines, n_signals)
        terms.append(("disturbance (sum of sines)", _lines_by_band(dist.sines.omega_rad_s, lines, edges)))
    else:
        f = dist.filter
        H_x = f.state_responses(OMEGA)
        for k in range(H_x.shape[2]):
            psd = np.abs(np.einsum("fsd,fd->fs", T_d, H_x[:, :, k])) ** 2 * f.intensity
            terms.append(("disturbance" if H_x.shape[2] == 1 else f"disturbance w{k}", _band_integrals(psd, edges)))
    for forcing, response in loop.forcing_responses():  # the vehicle's known forcing: a line (or a constant)
        terms.append((forcing.name, _lines_by_band([forcing.omega_rad_s], [forcing.mean_square(response)], edges)))
    for src in spectral.sources:
        psd = np.abs(np.einsum("fsm,fm->fs", T_n, src.amplitude)) ** 2
        terms.append((src.name, _band_integrals(psd, edges)))
    rows = {n: i for i, n in enumerate(loop.names)}
    signals = tuple(signals)
    var = np.zeros((len(signals), len(terms), len(edges) + 1))
    for k, (_, by_band) in enumerate(terms):
        for b in range(len(edges) + 1):
            cell = plant.signals.mean_squares({n: float(by_band[i, b]) for n, i in rows.items()})
            var[:, k, b] = [cell[s] for s in signals]
    # the model's own variances: its mean squares less the operating point's, root sums of squares from their terms
    own = plant.signals.mean_squares({n: predicted[n] - plant.operating_point.get(n, 0.0) ** 2 for n in rows
                                      if n in predicted})
    return Decomposition(spectral.model, signals, tuple(t[0] for t in terms), tuple(edges), var,
                         {s: own[s] for s in signals}, spectral.display_use)


def decompose_pilot(plant: DesignPlant, pilot, signals: Sequence[str],
                    edges: Sequence[float] = BAND_EDGES_RAD_S) -> Decomposition | None:
    """`decompose` of a designed pilot's own prediction (None for a pilot without one: a person)."""
    prediction = pilot.predict(plant)
    if prediction is None:
        return None
    return decompose(plant, pilot.spectral_model(plant), prediction.continuous, signals, edges)


def report(d: Decomposition, units: dict[str, str]) -> list[str]:
    """What `simpilot predict --decompose` prints: per score, % of its variance by source and band."""
    bands = d.band_labels()
    width = max(len(s) for s in d.sources) + 2
    lines = [f"  variance by source and frequency band (rad/s), % of each score's variance ({d.model}):"]
    for i, s in enumerate(d.signals):
        total = d.total(s)
        unit = units.get(s, "")
        lines.append(f"    {s}: sigma^2 {total:.4g} {unit}^2 (the model's own {d.predicted[s]:.4g}, "
                     f"{100 * d.gap(s):+.2f} %)")
        lines.append(f"      {'source':<{width}}{'all':>7}" + "".join(f"{b:>12}" for b in bands))
        share = 100 * d.variance[i] / total if total > 0 else np.zeros_like(d.variance[i])
        for k, src in enumerate(d.sources):
            lines.append(f"      {src:<{width}}{share[k].sum():7.1f}" + "".join(f"{x:12.1f}" for x in share[k]))
        lines.append(f"      {'all':<{width}}{100.0 if total > 0 else 0.0:7.1f}"
                     + "".join(f"{x:12.1f}" for x in share.sum(axis=0)))
    if d.display_use:
        controls = list(d.display_use[0].command_share)
        lines.append("  displays the pilot uses: threshold gain N, observation-noise intensity V_y, and the share "
                     "of each commanded control's variance its innovations drive:")
        for u in d.display_use:
            cells = "  ".join(f"{c} {100 * u.command_share[c]:5.1f} %" for c in controls)
            lines.append(f"    {u.display:<22} N={u.threshold_gain:<8.3g} V_y={u.noise_intensity:<10.3g} {cells}")
    return lines
