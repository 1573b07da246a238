"""A filter of several independent noises, some of its components flown as sums of sines (seed 001 Sec. III).

Seed 001's experiment drove the ship's deck by sums of four sines in each of heave, pitch and roll while the
helicopter flew in Dryden turbulence; its OCM modelled the deck's heave by filtered noise. This block flies
such a filter: the component that feeds each of `sines_outputs` (the states that output depends on and the
one noise input driving them, `component`) in periodic steady state under its own `design_sines`; every
other state as the filtered noise itself. The pilots' model of it is the whole filter (`design_model`): the
prediction of a run with sines is the prediction under their filtered-noise equivalents, as in the seed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import ConfigError
from ..linear.statespace import StateSpace
from ..signals import Signal
from .filtered_noise import FilteredNoise
from .shaping_filter import DisturbanceModel, ShapingFilter
from .sines import SinesDesign, SumOfSines, design_sines, given_sines, merged_sines


def component(model: StateSpace, output: str) -> list[int]:
    """The states `output` depends on, through the filter's dynamics (its states and those feeding them);
    they must be driven by one noise input that reaches no other state, and drive no other state."""
    A, E = model.A, model.E
    c = model.C[model.output_index([output], "disturbance output")[0]]
    states = set(np.flatnonzero(c))
    while True:
        grown = states | {j for i in states for j in np.flatnonzero(A[i])}
        if grown == states:
            break
        states = grown
    idx = sorted(states)
    others = [i for i in range(A.shape[0]) if i not in states]
    noises = np.flatnonzero(np.any(E[idx] != 0, axis=0))
    if idx and (len(noises) != 1 or np.any(E[others][:, noises] != 0) or np.any(A[np.ix_(others, idx)] != 0)):
        raise ConfigError(
            f"disturbance output {output!r}: its states ({', '.join(model.state_names[i] for i in idx)}) "
            "are not one component driven by one noise input of its own"
        )
    return idx


def _sub_filter(model: StateSpace, idx: list[int], intensity: float, output: str | None) -> ShapingFilter:
    """The filter restricted to states `idx` (and the noise inputs that reach them), its states as outputs."""
    noises = [k for k in range(model.E.shape[1]) if np.any(model.E[idx, k] != 0)]
    states = tuple(model.states[i] for i in idx)
    sub = StateSpace(
        model.A[np.ix_(idx, idx)],
        np.zeros((len(idx), 0)),
        np.eye(len(idx)),
        np.zeros((len(idx), 0)),
        model.E[np.ix_(idx, noises)],
        states,
        (),
        states,
        tuple(model.noises[k] for k in noises),
    )
    if output is None:
        return ShapingFilter(sub, intensity, states[0].name)
    c = model.C[model.output_index([output])[0]][idx]
    sub = StateSpace(
        sub.A,
        sub.B,
        np.vstack([sub.C, c]),
        np.zeros((len(idx) + 1, 0)),
        sub.E,
        states,
        (),
        states + (Signal("__sines_output", ""),),
        sub.noises,
    )
    return ShapingFilter(sub, intensity, "__sines_output")


@dataclass(frozen=True)
class SineComponent:
    """One output's component (its states in the whole filter, its filter alone) and the sines that fly it."""

    output: str
    states: tuple[int, ...]
    filter: ShapingFilter
    design: SinesDesign


def sine_components(filt: ShapingFilter, sines_outputs: Sequence[str], n_sines: int, period_s: float,
                    band_power_fraction: float, spacing: str = "log",
                    given: dict[str, tuple[Sequence[int], Sequence[float]]] | None = None) -> tuple[SineComponent, ...]:
    """The component of each of `sines_outputs` with its `design_sines`, or the (harmonics, amplitudes) `given` for
    it (`sines.given_sines`); an output with no states (a still ship) has none. ConfigError when two outputs share
    states."""
    out, taken = [], set()
    for name in sines_outputs:
        idx = component(filt.model, name)
        if not idx:
            continue
        if taken & set(idx):
            raise ConfigError(f"disturbance outputs {list(sines_outputs)}: two of them share states")
        sub = _sub_filter(filt.model, idx, filt.intensity, name)
        design = (given_sines(*given[name], period_s) if given and name in given
                  else design_sines(sub, n_sines, period_s, band_power_fraction, spacing))
        out.append(SineComponent(name, tuple(idx), sub, design))
        taken |= set(idx)
    return tuple(out)


class SinesAndNoise:
    """The `components` (`sine_components`) as their sums of sines, the rest of the filter as filtered noise
    (a Disturbance block; module docstring)."""

    name = "sines_and_noise"

    def __init__(self, filt: ShapingFilter, components: Sequence[SineComponent], dt: float, exact: bool = False):
        self.filter, self.dt, self.exact = filt, dt, exact
        model = filt.model
        self.designs: dict[str, SinesDesign] = {c.output: c.design for c in components}
        self._parts: list[tuple[str, list[int], SumOfSines | FilteredNoise]] = [
            (c.output, list(c.states), SumOfSines(c.filter, c.design, dt)) for c in components]
        taken = {i for c in components for i in c.states}
        rest = [i for i in range(model.A.shape[0]) if i not in taken]
        if rest:
            self._parts.append(("", rest, FilteredNoise(_sub_filter(model, rest, filt.intensity, None), dt)))
        for _, idx, block in self._parts:
            block.observe([model.state_names[i] for i in idx])
        self._order = np.concatenate([idx for _, idx, _ in self._parts]).astype(int)
        self.output_signals: tuple[Signal, ...] = model.outputs
        self.observe(model.output_names)

    def observe(self, names: Sequence[str]) -> None:
        rows = self.filter.model.output_index(list(names), "disturbance output")
        self._C = np.ascontiguousarray(self.filter.model.C[rows][:, self._order].T)  # (states in part order, outputs)

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None:
        for _, _, block in self._parts:
            block.reset(rng, n_replicas)

    def outputs(self) -> np.ndarray:
        x = np.concatenate([block.outputs() for _, _, block in self._parts], axis=1)  # (n_replicas, states)
        return x @ self._C

    def advance(self) -> None:
        for _, _, block in self._parts:
            block.advance()

    def outputs_over(self, n_ticks: int) -> np.ndarray:
        """`blocks.SpanDisturbance`: each part's states over the ticks, through the filter's outputs."""
        return np.concatenate([block.outputs_over(n_ticks) for _, _, block in self._parts], axis=2) @ self._C

    def design_model(self) -> DisturbanceModel:
        """The whole filter: the sines' filtered-noise equivalents (module docstring); with `exact` (sines a task
        gives, a laboratory's) and every state flown as sines, with those sines too, each component's state
        amplitudes in the whole filter's states, so that the loop's statistics are the sines' own."""
        parts = [(idx, block) for name, idx, block in self._parts if name]
        if not self.exact or len(parts) < len(self._parts):
            return DisturbanceModel(self.filter)
        n = self.filter.model.A.shape[0]
        rows = []
        for idx, block in parts:
            g = np.zeros((len(block.design.omega_rad_s), n), complex)
            g[:, idx] = block.state_amplitudes
            rows.append((block.design.harmonics, g))
        k = np.concatenate([h for h, _ in rows])
        order = np.argsort(k, kind="stable")
        return DisturbanceModel(self.filter, merged_sines([block.design for _, block in parts]),
                                np.concatenate([g for _, g in rows])[order])

    def fix_phases(self, phases_rad: dict[str, np.ndarray]) -> None:
        """Every replica starts each component's sines at the phases given for its output (a recorded run's)."""
        for name, _, block in self._parts:
            if name in phases_rad:
                block.fixed_phases = np.asarray(phases_rad[name], float)

    def parameters(self) -> dict:
        out = {"kind": self.name, "intensity": self.filter.intensity, "sines": {}}
        for name, idx, block in self._parts:
            p = block.parameters()
            if name:
                out["sines"][name] = {
                    k: p[k] for k in ("harmonics", "omega_rad_s", "amplitude", "period_s", "phases_rad")
                }
            else:
                out["noise_states"] = [self.filter.model.state_names[i] for i in idx]
        return out

    def close(self) -> None:
        for _, _, block in self._parts:
            block.close()
