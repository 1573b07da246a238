"""Task TOML -> `Task`: vehicle, disturbance, displays, controls, scores and pilot parameters."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from .config import Section, read_toml
from .disturbance import FilteredNoise, ShapingFilter, SinesDesign, SumOfSines, design_sines, state_amplitudes
from .errors import ConfigError
from .vehicles import Aircraft, load_aircraft

DISTURBANCE_KINDS = ("sum_of_sines", "filtered_noise")


@dataclass(frozen=True)
class DisturbanceSpec:
    kind: str
    states: tuple[str, ...]
    noise: str
    output: str
    intensity: float
    n_sines: int
    period_s: float
    band_power_fraction: float


@dataclass(frozen=True)
class ScoreSpec:
    """RMS over the window; several signals combine as sqrt(sum of mean squares)."""

    name: str
    signals: tuple[str, ...]


@dataclass(frozen=True)
class Task:
    name: str
    path: Path
    text: str
    aircraft: Aircraft
    dt_s: float
    run_in_s: float
    measurement_s: float
    disturbance: DisturbanceSpec
    displays: tuple[str, ...]
    controls: tuple[str, ...]
    scores: tuple[ScoreSpec, ...]
    pilots: Section

    @property
    def duration_s(self) -> float:
        return self.run_in_s + self.measurement_s

    @property
    def signal_names(self) -> list[str]:
        """Everything the loop can log or score: vehicle outputs, then its inputs."""
        m = self.aircraft.model
        return m.output_names + m.input_names

    @property
    def signal_units(self) -> list[str]:
        m = self.aircraft.model
        return [s.unit for s in m.outputs] + [s.unit for s in m.inputs]

    @cached_property
    def disturbance_index(self) -> np.ndarray:
        return np.array(self.aircraft.model.state_index(list(self.disturbance.states), "disturbance state"), dtype=int)

    @cached_property
    def vehicle_index(self) -> np.ndarray:
        d = set(self.disturbance_index.tolist())
        return np.array([i for i in range(len(self.aircraft.model.states)) if i not in d], dtype=int)

    @cached_property
    def shaping_filter(self) -> ShapingFilter:
        m = self.aircraft.model
        d = self.disturbance_index
        w = [s.name for s in m.noises].index(self.disturbance.noise)
        out = m.output_index([self.disturbance.output], "disturbance output")[0]
        return ShapingFilter(
            A=m.A[np.ix_(d, d)],
            E=m.E[np.ix_(d, [w])],
            c=m.C[out, d],
            intensity=self.disturbance.intensity,
        )

    @cached_property
    def sines(self) -> SinesDesign:
        s = self.disturbance
        return design_sines(self.shaping_filter, s.n_sines, s.period_s, s.band_power_fraction)

    @cached_property
    def sine_state_amplitudes(self) -> np.ndarray:
        return state_amplitudes(self.shaping_filter, self.sines)

    def make_disturbance(self) -> SumOfSines | FilteredNoise:
        if self.disturbance.kind == "sum_of_sines":
            return SumOfSines(self.shaping_filter, self.sines, self.dt_s)
        return FilteredNoise(self.shaping_filter, self.dt_s)


def load_task(path: str | Path, disturbance_kind: str | None = None) -> Task:
    """Read a task file and its vehicle; `disturbance_kind` overrides the file's choice."""
    root, text = read_toml(path)
    t = root.section("task")
    aircraft = load_aircraft(t.path("vehicle"))
    model = aircraft.model
    dt = t.number("dt_s", positive=True)
    dsec = root.section("disturbance")
    kind = disturbance_kind or dsec.choice("kind", DISTURBANCE_KINDS)
    if kind not in DISTURBANCE_KINDS:
        raise ConfigError(f"unknown disturbance kind {kind!r}; known: {', '.join(DISTURBANCE_KINDS)}")
    noise = dsec.string("noise")
    if noise not in [s.name for s in model.noises]:
        raise ConfigError(f"{dsec.where}: unknown noise input {noise!r} of the vehicle")
    _known(dsec, "states", model.state_names, "disturbance state")
    if dsec.string("output") not in model.output_names:
        raise ConfigError(f"{dsec.where}: unknown disturbance output {dsec.string('output')!r}")
    dist = DisturbanceSpec(
        kind=kind,
        states=tuple(dsec.strings("states")),
        noise=noise,
        output=dsec.string("output"),
        intensity=dsec.number("intensity", positive=True),
        n_sines=dsec.integer("n_sines", minimum=1),
        period_s=dsec.number("period_s", positive=True),
        band_power_fraction=dsec.number("band_power_fraction", positive=True),
    )
    dsec_displays, csec = root.section("displays"), root.section("controls")
    displays = _known(dsec_displays, "names", model.output_names, "display")
    controls = _known(csec, "names", model.input_names, "control")
    scores = [
        ScoreSpec(sec.string("name"), _known(sec, "signals", model.output_names + model.input_names, "signal"))
        for sec in root.sections("scores")
    ]
    task = Task(
        name=t.string("name"),
        path=Path(path),
        text=text,
        aircraft=aircraft,
        dt_s=dt,
        run_in_s=t.number("run_in_s", nonnegative=True),
        measurement_s=t.number("measurement_s", positive=True),
        disturbance=dist,
        displays=displays,
        controls=controls,
        scores=tuple(scores),
        pilots=root.section("pilots", default_empty=True),
    )
    _check_partition(task, root.where)
    return task


def pilot_axes(task: Task, pilot: str) -> list[tuple[Section, str, str]]:
    """The [[pilots.<pilot>.axes]] of a task as (section, display, control): each names one of the
    task's displays and controls, there is at least one, and no control is driven twice."""
    sec = task.pilots.section(pilot)
    axes = []
    for a in sec.sections("axes"):
        display, control = a.string("display"), a.string("control")
        if display not in task.displays:
            raise ConfigError(f"{a.where}: display {display!r} is not one of the task's displays")
        if control not in task.controls:
            raise ConfigError(f"{a.where}: control {control!r} is not one of the task's controls")
        axes.append((a, display, control))
    if not axes:
        raise ConfigError(f"{sec.where}: no [[pilots.{pilot}.axes]]")
    if len({c for _, _, c in axes}) != len(axes):
        raise ConfigError(f"{sec.where}: two axes drive the same control")
    return axes


def _known(sec: Section, key: str, known: list[str], what: str) -> tuple[str, ...]:
    names = sec.strings(key)
    bad = [n for n in names if n not in known]
    if bad:
        raise ConfigError(f"{sec.where}: unknown {what} {', '.join(map(repr, bad))}; known: {', '.join(known)}")
    return tuple(names)


def _check_partition(task: Task, where: str) -> None:
    """The disturbance states must be a self-contained filter the vehicle does not feed back into."""
    m = task.aircraft.model
    d, v = task.disturbance_index, task.vehicle_index
    w = [s.name for s in m.noises].index(task.disturbance.noise)
    problems = []
    if np.any(m.A[np.ix_(v, d)]):
        problems.append("vehicle states depend on disturbance states")
    if np.any(m.A[np.ix_(d, v)]):
        problems.append("disturbance states depend on vehicle states")
    if np.any(m.B[d]):
        problems.append("controls drive disturbance states")
    if np.any(m.E[v, w]):
        problems.append("the disturbance noise drives vehicle states")
    out = m.output_index([task.disturbance.output])[0]
    if np.any(m.C[out, v]) or np.any(m.D[out]):
        problems.append(f"output {task.disturbance.output!r} depends on more than the disturbance states")
    if np.max(np.linalg.eigvals(m.A[np.ix_(d, d)]).real) >= 0:
        problems.append("the shaping filter is not stable")
    if problems:
        raise ConfigError(f"{where}: [disturbance] cannot be separated: {'; '.join(problems)}")
