"""The crossover pilot in the loop: independent sampled channels (`model`) on a batch of replicas."""

from __future__ import annotations

from dataclasses import fields

import numpy as np

from ... import design_cache
from ...blocks import Needs
from ...closed_loop import FrequencyLoop, discrete_loop, element_delay_s, element_response
from ...decomposition import SpectralModel
from ...delay import DelayLine
from ...linear.discrete import DiscreteSystem, growth_rate, route
from ...plant import DesignPlant
from ...prediction import Prediction, with_exact_loop
from ...signals import column_index
from ...errors import NumericalError
from .adaptation import Adapted, adapt
from .model import CrossoverAxis
from .reading import AdaptiveAxis, CrossoverSettings


#: what the crossover pilot's prediction is
CROSSOVER_MODEL = "crossover-model loop in continuous time (exact delays)"


class CrossoverPilot:
    """Each axis delays its held display exactly and passes it through its lead-lag; one state per axis,
    kept channel-major (one contiguous row of replicas per axis)."""

    name = "crossover"
    needs = Needs()

    def __init__(self, axes: list[CrossoverAxis], controls: tuple[str, ...], dt: float,
                 display_offsets: np.ndarray | None = None, adapted: dict | None = None):
        self.axes, self.dt = axes, dt
        self.adapted = adapted or {}  # (display, control) -> adaptation.Adapted of the axes McRuer's rules set
        self.displays = tuple(dict.fromkeys(a.display for a in axes))
        self.controls = tuple(controls)
        self._in = [self.displays.index(a.display) for a in axes]
        self._out = [self.controls.index(a.control) for a in axes]
        self._in_rows = column_index(self._in)
        self._drives_all = self._out == list(range(len(self.controls)))
        self.display_offsets = np.zeros(len(self.displays)) if display_offsets is None else display_offsets
        self._offsets = None if display_offsets is None else display_offsets[:, None]
        sampled = np.array([a.sampled(dt) for a in axes])  # (axis, [d, phi, g_late, g_early, c, d_K])
        self._late = sampled[:, 0].astype(int)
        self._early = np.maximum(self._late - 1, 0)  # for d = 0 its coefficient is zero and e[k] stands in
        self._uniform = bool(np.all(self._late == self._late[0]))
        self._line = DelayLine(int(self._late.max()))
        # [u; x[k+1]] = step @ [x; e[k-d]; e[k-d+1]], one row of replicas per axis
        phi, g_late, g_early, c, d_K = (np.diag(sampled[:, i]) for i in range(1, 6))
        zero = np.zeros_like(phi)
        self._step = np.block([[c, d_K, zero], [phi, g_late, g_early]])

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None:
        n_axes = len(self.axes)
        self._line.reset((n_axes, n_replicas))
        self._stack = np.zeros((3 * n_axes, n_replicas))   # [x; e[k-d]; e[k-d+1]]
        self._result = np.zeros((2 * n_axes, n_replicas))  # [u; x[k+1]]
        self._u = np.zeros((len(self.controls), n_replicas))

    def step(self, displays: np.ndarray) -> np.ndarray:
        errors = displays.T if self._offsets is None else displays.T - self._offsets
        line, stack, n_axes = self._line, self._stack, len(self.axes)
        line.push(errors[self._in_rows])
        if self._uniform:
            stack[n_axes:2 * n_axes] = line.delayed(int(self._late[0]))
            stack[2 * n_axes:] = line.delayed(int(self._early[0]))
        else:
            stack[n_axes:2 * n_axes] = line.delayed_rows(self._late)
            stack[2 * n_axes:] = line.delayed_rows(self._early)
        np.dot(self._step, stack, out=self._result)
        out = self._result[:n_axes]
        stack[:n_axes] = self._result[n_axes:]
        if self._drives_all:
            return out.T
        self._u[self._out] = out
        return self._u.T

    def discrete_system(self) -> DiscreteSystem:
        return route([a.discrete_system(self.dt) for a in self.axes], self._in, self._out,
                     len(self.displays), len(self.controls))

    def describing_function(self, omega: np.ndarray) -> np.ndarray:
        """Y_p(j omega): displays -> controls, (n_omega, n_controls, n_displays)."""
        Y = np.zeros((len(omega), len(self.controls), len(self.displays)), complex)
        for a, i, j in zip(self.axes, self._in, self._out):
            Y[:, j, i] = a.frequency_response(omega)
        return Y

    def predict(self, plant: DesignPlant) -> Prediction:
        loop = FrequencyLoop(plant, self.displays, self.describing_function)
        continuous = dict(zip(loop.names, loop.disturbance_mean_squares()))
        return with_exact_loop(plant, self, CROSSOVER_MODEL, continuous)

    def spectral_model(self, plant: DesignPlant) -> SpectralModel:
        """Its channels and no noise of its own: the disturbance is the only source (`decomposition`)."""
        return SpectralModel(CROSSOVER_MODEL, self.displays, self.describing_function, ())

    def parameters(self) -> dict:
        return {f"{a.display}->{a.control}": {"gain": a.gain, "lead_s": a.lead_s, "lag_s": a.lag_s,
                                              "delay_s": a.delay_s} for a in self.axes}

    def close(self) -> None:
        """Nothing to release."""


#: an adapted axis's own loop is checked without the modes slower than this (rad/s): they do not matter over
#: a run, and the loop all the axes close together is checked whole
SLOWEST_MODE_RAD_S = 0.01


def design(plant: DesignPlant, settings: CrossoverSettings, dt: float) -> CrossoverPilot:
    """The channels, an adaptive axis's by McRuer's rules on its element -(d display / d control) with the other
    controls at trim (`adaptation.adapt`, kept by `design_cache`; a transport delay the display sees counted with the
    pilot's); refused when the loop they close together is unstable."""
    s = plant.signals
    adapted = design_cache.cached(
        "crossover", (plant.vehicle, plant.disturbance, s.vehicle, s.disturbance, s.controls, s.derived, plant.controls,
                      settings, float(dt)),
        lambda: _adapt_axes(plant, settings, dt), _encode, _decode)
    axes = []
    for a in settings.axes:
        if isinstance(a, AdaptiveAxis):
            r = adapted[(a.display, a.control)]
            a = CrossoverAxis(a.display, a.control, r.gain, r.lead_s, r.lag_s, a.delay_s)
        axes.append(a)
    displays = tuple(dict.fromkeys(a.display for a in axes))
    pilot = CrossoverPilot(axes, plant.controls, dt, plant.display_offsets(displays), adapted)
    if adapted:
        loop = discrete_loop(plant, pilot.displays, pilot.discrete_system(), dt)
        if loop.spectral_radius() >= 1:
            raise NumericalError("crossover pilot: the axes adapted one at a time by McRuer's rules "
                                 f"({', '.join(f'{d}->{c}' for d, c in adapted)}) make an unstable loop together")
    return pilot


def _adapt_axes(plant: DesignPlant, settings: CrossoverSettings, dt: float) -> dict[tuple[str, str], Adapted]:
    """McRuer's rules on each adaptive axis, its own loop checked stable (`design` without its cache)."""
    adapted = {}
    for a in settings.axes:
        if isinstance(a, AdaptiveAxis):
            de = element_response(plant, a.display, a.control)

            def stable(K, T_L, T_I, a=a):  # the axis alone, modes slower than SLOWEST_MODE_RAD_S aside
                alone = CrossoverPilot([CrossoverAxis(a.display, a.control, K, T_L, T_I, a.delay_s)], plant.controls, dt)
                loop = discrete_loop(plant, alone.displays, alone.discrete_system(), dt)
                return growth_rate(loop.M, dt, SLOWEST_MODE_RAD_S) < 0

            try:
                tau = element_delay_s(plant, a.display, a.control)
                element = lambda w, de=de, tau=tau: -de(w) * np.exp(1j * np.asarray(w) * tau)  # noqa: E731
                adapted[(a.display, a.control)] = adapt(element, a.delay_s + tau, settings.rules, stable)
            except NumericalError as exc:
                raise NumericalError(f"crossover axis {a.display}->{a.control}: {exc}") from None
    return adapted


def _encode(adapted: dict[tuple[str, str], Adapted]) -> list:
    return [[d, c, {f.name: float(getattr(r, f.name)) for f in fields(Adapted)}] for (d, c), r in adapted.items()]


def _decode(kept: list) -> dict[tuple[str, str], Adapted]:
    return {(d, c): Adapted(**{f.name: float(r[f.name]) for f in fields(Adapted)}) for d, c, r in kept}
