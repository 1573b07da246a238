"""Monte Carlo check of a pilot model's steady-state predictions.

N replicas run for a run-in plus a measurement window. For each score the Monte Carlo
estimate is sqrt(mean over replicas of the window mean square), with the interval
[sqrt(M - h), sqrt(M + h)], M +- h the Student-t interval of the mean square. It is
compared with the continuous-time prediction of the model and with the exact stationary
statistics of the simulated discrete loop (which separate discretisation from error).
A score agrees when it is within `tolerance` of the prediction or the prediction is in the CI.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .analysis import mean_ci
from .errors import SimulationError
from .pilots import make_pilot
from .pilots.ocm import OcmPilot, discrete_rms
from .pilots.structural import StructuralAxesPilot
from .runner import run_scores
from .task import Task

#: run-in long enough for the slowest loop mode's variance deficit to fall below 1 %
RUN_IN_VARIANCE_FRACTION = 0.01


@dataclass(frozen=True)
class ScoreCheck:
    name: str
    continuous: float | None
    discrete: float | None
    mc: float
    mc_low: float
    mc_high: float

    def difference(self, reference: float | None) -> float | None:
        return None if reference is None else self.mc / reference - 1.0

    def agrees(self, reference: float | None, tolerance: float) -> bool | None:
        if reference is None:
            return None
        return abs(self.mc / reference - 1.0) <= tolerance or self.mc_low <= reference <= self.mc_high


@dataclass(frozen=True)
class MonteCarloReport:
    pilot: str
    n_replicas: int
    disturbance: str
    run_in_s: float
    window_s: float
    slowest_decay_per_s: float | None
    checks: list[ScoreCheck]
    wall_s: float
    chunks: int


def predictions(task: Task, pilot) -> tuple[dict[str, float], dict[str, float] | None, float] | None:
    """(continuous, discrete-loop or None, slowest decay 1/s) RMS predictions for pilots that have them:
    the OCM's covariance solution and its exact discrete loop; the structural pilot's switch-averaged
    frequency-domain statistics (Hess's approximation; a real switch has no exact discrete statistics)
    and the decay of its error-tracking loop."""
    def with_scores(var):
        return {sc.name: float(np.sqrt(sum(var[s] for s in sc.signals))) for sc in task.scores}

    if isinstance(pilot, OcmPilot):
        disc, decay = discrete_rms(task, pilot)
        return (with_scores({k: v**2 for k, v in pilot.solution.output_rms().items()}),
                with_scores({k: v**2 for k, v in disc.items()}), decay)
    if isinstance(pilot, StructuralAxesPilot):
        decay = -pilot.growth_rates[(0,) * len(pilot.axes)]
        return with_scores(pilot.prediction.variance), None, decay
    return None


def montecarlo(task: Task, pilot_name: str, n_replicas: int, seed: int = 0,
               run_in_s: float | None = None, window_s: float | None = None,
               chunks: int = 1) -> MonteCarloReport:
    if n_replicas < 2:
        raise SimulationError("a Monte Carlo check needs at least 2 replicas")
    pilot = make_pilot(pilot_name, task)
    pred = predictions(task, pilot)
    decay = None if pred is None else pred[2]
    if run_in_s is None:
        run_in_s = task.run_in_s
        if decay is not None:
            run_in_s = max(run_in_s, np.log(1 / RUN_IN_VARIANCE_FRACTION) / (2 * decay))
        run_in_s = float(np.ceil(run_in_s / task.dt_s) * task.dt_s)
    window = task.measurement_s if window_s is None else window_s
    long = dataclasses.replace(task, run_in_s=run_in_s)
    scores, wall = run_scores(long, pilot_name, n_replicas=n_replicas, seed=seed,
                              duration_s=run_in_s + window, chunks=chunks)
    checks = []
    for name, rms in scores.items():
        est = mean_ci(rms**2)
        lo, hi = est.interval()
        checks.append(ScoreCheck(
            name,
            None if pred is None else pred[0][name],
            None if pred is None or pred[1] is None else pred[1][name],
            float(np.sqrt(est.mean)), float(np.sqrt(max(lo, 0.0))), float(np.sqrt(hi)),
        ))
    return MonteCarloReport(pilot_name, n_replicas, task.disturbance.kind, run_in_s, window, decay,
                            checks, wall, chunks)
