"""The block protocols: every vehicle, disturbance, pilot and sink the loop runs follows one of these.

Contracts shared by every block:

* Arrays passed between blocks are floats shaped (n_replicas, n_columns), columns in the order the
  block declares; one call serves 1 or 1,000 replicas.
* Lifecycle: a block is built (read and designed) once; `reset(rng, n_replicas)` starts a run, and
  may be called again to start another; `close()` releases what a run holds (worker threads), and
  is safe twice and before any reset. `rng` is a generator the loop spawned for this block and this
  run (a block may draw from it or spawn from it); the same run seed gives the same numbers.
* Vehicles and disturbances declare `Signal`s (names with units), unique within the block; pilots
  name the signals they read and the vehicle inputs they give. `parameters()` is a JSON-serialisable
  dict of what the block derived or drew (recorded in the run's log).
* Fusion (`fused`): a block may also offer what lets the loop step a run of linear blocks as one
  discrete system: a vehicle its exact map (`DiscreteVehicle`), a disturbance its outputs over a span
  of ticks (`SpanDisturbance`), a linear pilot its display offsets and noises (`LinearPilot`). A run
  with a vehicle, disturbance or pilot that does not takes the generic loop. A sink may take a block
  of ticks at once (`Sink`); one that does not is given a fused run's ticks one by one.

`tests/test_conformance.py` checks every registered block against these contracts.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, Sequence

import numpy as np

from .errors import SimulationError
from .signals import Signal

if TYPE_CHECKING:
    from .linear.discrete import DiscreteSystem
    from .plant import DesignPlant, DisturbanceModel, VehicleModel
    from .prediction import Prediction

#: any signal or state beyond this magnitude means the closed loop has diverged
DIVERGENCE_LIMIT = 1e6


@dataclass(frozen=True)
class VehicleSystem:
    """A vehicle's exact map at the loop rate over its inputs v = [u; w] (its controls, then its exogenous
    inputs), from x = 0 at reset: x[k+1] = Phi x[k] + G v[k],  y[k] = y0 + C x[k] + D v[k] (its observed
    outputs, in the order of `observe`)."""

    system: "DiscreteSystem"
    output_offsets: np.ndarray  # y0


class Vehicle(Protocol):
    """What is flown: states integrated from the controls and the exogenous (disturbance) inputs.

    Its inputs are the pilot's stick and pedals as deviations from trim: at u = 0 the vehicle flies the
    operating point it starts at (its own trim holds the rest, e.g. throttle by a speed law)."""

    name: str
    linear: bool                           # it is its own design model (its loop's statistics are exact)
    input_signals: tuple[Signal, ...]      # the controls `advance` takes, in this order
    exogenous_signals: tuple[Signal, ...]  # the disturbance signals it takes (w), in this order
    output_signals: tuple[Signal, ...]     # everything `outputs` can give

    def observe(self, names: Sequence[str]) -> None:
        """The outputs `outputs` returns from now on, in this order (before `reset`)."""

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None:
        """Every replica at the operating point."""

    def outputs(self, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        """The observed outputs at the current tick, in absolute units, with controls u and exogenous
        inputs w applied at it: (n_replicas, n_observed)."""

    def advance(self, u: np.ndarray, w: np.ndarray) -> None:
        """One tick with u and w held over it, by the vehicle's own integration and sub-steps; raises
        SimulationError naming the replica and the cause when the vehicle fails."""

    def design_model(self) -> "VehicleModel":
        """The linear model pilots are designed on, about the operating point the vehicle starts at."""

    def parameters(self) -> dict: ...

    def close(self) -> None: ...


class DiscreteVehicle(Vehicle, Protocol):
    """A vehicle whose ticks are an exact discrete linear system (the linear vehicles)."""

    def discrete_system(self) -> VehicleSystem | None:
        """The map `outputs` and `advance` run, or None when they run more than it (a forcing of its own)."""

    def check_state(self, x: np.ndarray, t_s: float) -> None:
        """What `advance` checks every simulated second: the state x (n_replicas, n_states) at t_s."""


@dataclass(frozen=True)
class Pose:
    """A body a vehicle moves, for 3-D viewing: six of its output signals give its position in a local
    north-east-down frame and its attitude (3-2-1 Euler angles of its forward-right-down body axes).
    A vehicle that moves bodies lists them as `poses` (a tuple of Pose; absent means none)."""

    frame: str  # "pursuer", "target"
    signals: tuple[str, str, str, str, str, str]  # north_ft, east_ft, down_ft, roll_deg, pitch_deg, yaw_deg


class Disturbance(Protocol):
    """A forcing function: outputs that drive displays (the reticle) or the vehicle (gusts)."""

    name: str
    output_signals: tuple[Signal, ...]

    def observe(self, names: Sequence[str]) -> None:
        """The outputs `outputs` returns from now on, in this order (before `reset`)."""

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None: ...

    def outputs(self) -> np.ndarray:
        """The observed outputs at the current tick: (n_replicas, n_observed)."""

    def advance(self) -> None: ...

    def design_model(self) -> "DisturbanceModel":
        """The shaping filter a pilot models it by, and the form it is flown in (for predictions)."""

    def parameters(self) -> dict: ...

    def close(self) -> None: ...


class SpanDisturbance(Disturbance, Protocol):
    """A disturbance that gives a span of ticks in one evaluation."""

    def outputs_over(self, n_ticks: int) -> np.ndarray:
        """The observed outputs at the current tick and the n_ticks - 1 after it, (n_ticks, n_replicas,
        n_observed), as n_ticks of `outputs` and `advance` give them; it then stands n_ticks later."""


@dataclass(frozen=True)
class Needs:
    """What a pilot requires of a run (checked by the loop, not guessed)."""

    realtime: bool = False            # ticks paced to the wall clock (a person)
    max_replicas: int | None = None   # how many replicas one run may hold (a person: 1)


class Pilot(Protocol):
    """Closes the loop: displays at tick k in, controls held over [t_k, t_k+1) out (`simpilot.design` makes one).

    Attributes
    ----------
    name : str
        The pilot's kind (``"ocm"``, ``"structural"``, ``"crossover"``, ``"none"``, ``"person"``).
    displays, controls : tuple of str
        The signals `step` receives and the vehicle inputs it returns, in order.
    needs : Needs
        What the loop must give it beyond the displays.

    Methods ``reset(rng, n_replicas)``, ``step(displays)`` (an (n_replicas, len(displays)) array in, an
    (n_replicas, len(controls)) array out), ``predict(plant)`` (its steady-state `Prediction` or None),
    ``parameters()`` and ``close()``.
    """

    name: str
    displays: tuple[str, ...]  # signals `step` receives, in this order
    controls: tuple[str, ...]  # vehicle inputs `step` returns, in this order
    needs: Needs

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None: ...

    def step(self, displays: np.ndarray) -> np.ndarray:
        """(n_replicas, len(displays)) -> (n_replicas, len(controls)); the returned array may be reused
        by the next call."""

    def predict(self, plant: "DesignPlant") -> "Prediction | None":
        """The pilot model's steady-state predictions for `plant`, or None when it has none. A pilot with a
        prediction also gives its parts, `spectral_model(plant)` (`decomposition.SpectralModel`)."""

    def parameters(self) -> dict: ...

    def close(self) -> None: ...


class LinearPilot(Pilot, Protocol):
    """A pilot whose steps are a discrete linear system (the crossover, the OCM, the hands-off pilot)."""

    dt: float  # the tick its discrete system is exact at
    display_offsets: np.ndarray  # y0 of `discrete_system`, one per display (needed when it has displays)

    def discrete_system(self) -> "DiscreteSystem":
        """The exact map [displays[k] - y0; n[k]] -> controls[k] that `step` runs, in deviations from the
        design plant's operating point (display offsets y0, `DesignPlant.display_offsets`; controls are
        deviations from trim); n[k] its unit white noises (`noise_inputs` of them), which it draws as
        rng.standard_normal((n_ticks, n_replicas, noise_inputs)) read tick by tick from the generator
        `reset` gave it."""

    def noises(self, n_ticks: int) -> np.ndarray:
        """The n[k] of its next n_ticks steps, (n_ticks, n_replicas, noise_inputs), drawn as `step` draws
        them, for a run that steps `discrete_system` instead (needed when it has noise inputs)."""


@dataclass(frozen=True)
class Stream:
    """What a sink is told before the first tick."""

    names: tuple[str, ...]  # the columns of every `record`, in order
    units: tuple[str, ...]
    n_replicas: int
    dt_s: float


class Sink(Protocol):
    """Receives the signals of every tick (scores, logs, viewers). The loop starts it and feeds it; whoever
    made it closes it (the runner, after finishing a log with the run's metadata), because a run's end
    is not yet the sink's: `close()` on an unfinished log removes it.

    A sink may also take a block of ticks at once, ``record_block(k0, values)`` with values (n_ticks,
    n_replicas, len(stream.names)) of the ticks k0, k0 + 1, ...: the same as `record` of each in turn. A
    fused run gives blocks when every sink takes them (and then stops at whole simulated seconds), else
    tick by tick."""

    signals: tuple[str, ...] | None  # the signals it reads, or None for every signal of the run

    def start(self, stream: Stream) -> None: ...

    def record(self, k: int, values: np.ndarray) -> None:
        """values: (n_replicas, len(stream.names)) at tick k; copy what is kept."""

    def close(self) -> None: ...


def check_divergence(values: np.ndarray, names: Sequence[str], t_s: float, what: str = "signal") -> None:
    """SimulationError naming the first replica and column that is non-finite or beyond DIVERGENCE_LIMIT."""
    bad = ~np.isfinite(values) | (np.abs(values) > DIVERGENCE_LIMIT)
    if bad.any():
        replica, col = np.argwhere(bad)[0]
        raise SimulationError(f"{what} {names[col]!r} of replica {replica} diverged at t = {t_s:.2f} s "
                              f"(value {values[replica, col]:.3g}): the closed loop is unstable")
