"""A pilot model's steady-state predictions, as mean squares of the run's signals.

`continuous` is the model's own prediction (the OCM's covariance solution, Hess's switch-averaged
loop, the crossover pilot's frequency-domain loop); `discrete` the exact stationary statistics of
the loop the simulation runs (`closed_loop.discrete_loop`), which separate discretisation from
error; `slowest_decay_per_s` the slowest loop mode the forcing reaches, for choosing a run-in.
Mean squares are of the absolute signals: E[s^2] = s_0^2 + Var(s), s_0 the operating-point value,
and root sums of squares are carried by the task's signal map.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .blocks import LinearPilot
from .closed_loop import discrete_loop
from .plant import DesignPlant


@dataclass(frozen=True)
class Prediction:
    model: str                              # what `continuous` is
    continuous: dict[str, float]            # E[s^2] by signal name
    discrete: dict[str, float] | None = None
    slowest_decay_per_s: float | None = None

    def rms(self, name: str, which: str = "continuous") -> float | None:
        table = self.continuous if which == "continuous" else self.discrete
        return None if table is None or name not in table else float(np.sqrt(table[name]))


def complete(plant: DesignPlant, deviations: dict[str, float]) -> dict[str, float]:
    """Mean squares of deviations -> of the absolute signals, with the root sums of squares added."""
    ms = {n: v + plant.operating_point.get(n, 0.0) ** 2 for n, v in deviations.items()}
    return plant.signals.mean_squares(ms)


def with_exact_loop(plant: DesignPlant, pilot: LinearPilot, model: str, continuous: dict[str, float]) -> Prediction:
    """`continuous` beside the exact statistics of the discrete loop the linear `pilot` closes."""
    loop = discrete_loop(plant, pilot.displays, pilot.discrete_system(), pilot.dt)
    return Prediction(model, complete(plant, continuous), complete(plant, loop.mean_squares()),
                      loop.slowest_decay_per_s())
