"""Monte Carlo check of a pilot model's steady-state predictions.

N replicas run for a run-in plus a measurement window. For each score the Monte Carlo estimate is
sqrt(mean over replicas of the window mean square), with the interval [sqrt(M - h), sqrt(M + h)],
M +- h the Student-t interval of the mean square. It is compared with the pilot's own prediction
(`Pilot.predict`: the model's continuous-time prediction and the exact stationary statistics of
the simulated discrete loop, which separate discretisation from error). A check has three outcomes:

* **disagrees**: the CI excludes the prediction and the estimate lies more than `tolerance` from it;
* **agrees**: the CI is no wider than the tolerance band (2 tolerance x prediction) and the estimate lies
  within `tolerance` of the prediction or its CI holds it;
* **undecided** otherwise: the replicas cannot tell agreement within `tolerance` from disagreement (a CI
  wider than the band always contains some value beyond it); `replicas_to_decide` says how many replicas
  of the same spread would narrow the CI to the band.

Where the exact discrete statistics exist and lie within `tolerance` of the model's prediction, a score
that agrees with them agrees with the model (the Monte Carlo may then differ from the model by up to the
discretisation gap plus the sampling, each bounded).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from . import progress
from .resources import one_blas_thread
from .blocks import Pilot
from .errors import SimulationError
from .prediction import Prediction
from .runner import check_chunks, run_scores
from .statistics import half_width, mean_ci
from .task import Task

#: run-in long enough for the slowest loop mode's variance deficit to fall below 1 %
RUN_IN_VARIANCE_FRACTION = 0.01


AGREES, DISAGREES, UNDECIDED = "agrees", "disagrees", "undecided"
#: a verdict as the tables print it (None: no prediction to check)
VERDICT_WORD = {AGREES: "yes", DISAGREES: "NO", UNDECIDED: "undecided", None: "-"}
#: the most replicas `replicas_to_decide` looks for
MAX_REPLICAS_TO_DECIDE = 10**9


@dataclass(frozen=True)
class ScoreCheck:
    """One score's Monte Carlo estimate against its predictions (module docstring)."""

    name: str
    continuous: float | None
    discrete: float | None
    mc: float
    mc_low: float
    mc_high: float
    n: int = 0                    # replicas
    ms_sd: float = float("nan")   # the replicas' mean squares' standard deviation

    def difference(self, reference: float | None) -> float | None:
        """MC / reference - 1 (None without a reference, or for a reference of zero)."""
        return None if not reference else self.mc / reference - 1.0

    def against(self, reference: float | None, tolerance: float) -> str | None:
        """AGREES, DISAGREES or UNDECIDED against `reference` (None without one)."""
        if reference is None:
            return None
        if reference == 0:
            return AGREES if self.mc_high == 0 else DISAGREES if self.mc_low > 0 else UNDECIDED
        held = self.mc_low <= reference <= self.mc_high
        within = abs(self.mc / reference - 1.0) <= tolerance
        if not held and not within:
            return DISAGREES
        return AGREES if self.mc_high - self.mc_low <= 2 * tolerance * reference else UNDECIDED

    def verdict(self, tolerance: float) -> str | None:
        """Against the model's prediction: directly, or through the simulated loop's exact statistics (the
        replicas agree with them, and they lie within `tolerance` of the model's: the discretisation at the
        loop's dt and the sampling are each bounded, not summed)."""
        direct = self.against(self.continuous, tolerance)
        if direct in (None, AGREES) or self.discrete is None:
            return direct
        within = abs(self.discrete / self.continuous - 1.0) <= tolerance if self.continuous else self.discrete == 0
        return AGREES if within and self.against(self.discrete, tolerance) == AGREES else direct

    def replicas_to_decide(self, tolerance: float) -> int | None:
        """How many replicas of this spread would give a CI no wider than the tolerance band of the prediction
        (None without a prediction, a spread or a band; `MAX_REPLICAS_TO_DECIDE` when even that many would
        not)."""
        reference = self.continuous if self.continuous is not None else self.discrete
        if not reference or not self.n or not np.isfinite(self.ms_sd):
            return None
        mean_square, band = self.mc**2, 2 * tolerance * reference

        def narrow(n: int) -> bool:
            half = half_width(self.ms_sd, n)
            return np.sqrt(mean_square + half) - np.sqrt(max(mean_square - half, 0.0)) <= band

        lo, hi = max(self.n, 2), max(self.n, 2)
        while not narrow(hi):
            if hi >= MAX_REPLICAS_TO_DECIDE:
                return MAX_REPLICAS_TO_DECIDE
            lo, hi = hi, min(2 * hi, MAX_REPLICAS_TO_DECIDE)
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (lo, mid) if narrow(mid) else (mid, hi)
        return hi


@dataclass(frozen=True)
class MonteCarloReport:
    pilot: str
    prediction: Prediction | None
    n_replicas: int
    disturbance: str
    run_in_s: float
    window_s: float
    checks: list[ScoreCheck]
    wall_s: float
    chunks: int

    @property
    def slowest_decay_per_s(self) -> float | None:
        return None if self.prediction is None else self.prediction.slowest_decay_per_s


@dataclass(frozen=True)
class Plan:
    """A Monte Carlo check made ready: the pilot designed on the task, its prediction, the run-in and window."""

    task: Task  # with the run-in the check uses
    pilot_name: str
    pilot: Pilot
    prediction: Prediction | None
    window_s: float

    @property
    def duration_s(self) -> float:
        return self.task.run_in_s + self.window_s


def plan(task: Task, pilot_name: str, run_in_s: float | None = None, window_s: float | None = None) -> Plan:
    """Design the pilot and its prediction; the run-in by default is the task's, lengthened on a linear vehicle
    until the loop's slowest mode has lost all but `RUN_IN_VARIANCE_FRACTION` of its variance."""
    if window_s is not None and not window_s > 0:
        raise SimulationError(f"the Monte Carlo window must be > 0 s, got {window_s:g}")
    if run_in_s is not None and not run_in_s >= 0:
        raise SimulationError(f"the Monte Carlo run-in must be >= 0 s, got {run_in_s:g}")
    # one BLAS thread, as in every batch job: the same design wherever it is made
    with progress.stage(f"designing the {pilot_name} pilot and its prediction"), one_blas_thread():
        pilot = task.make_pilot(pilot_name)
        pred = pilot.predict(task.plant)
    decay = None if pred is None else pred.slowest_decay_per_s
    # a nonlinear vehicle flies the task's run: its long-run motion is not the linear loop's
    settles = decay is not None and np.isfinite(decay) and task.make_vehicle().linear
    if run_in_s is not None and settles and run_in_s > (settled := settled_after_s(decay)):
        raise SimulationError(f"a run-in of {run_in_s:g} s: the loop's slowest mode (decaying at {decay:.4g} 1/s) has "
                              f"settled to the arithmetic's precision after {settled:.4g} s; a longer run-in changes "
                              "nothing")
    if run_in_s is None:
        run_in_s = task.run_in_s
        if settles:
            run_in_s = max(run_in_s, np.log(1 / RUN_IN_VARIANCE_FRACTION) / (2 * decay))
        run_in_s = float(np.ceil(run_in_s / task.dt_s) * task.dt_s)
    window = task.measurement_s if window_s is None else window_s
    if window < task.dt_s:
        raise SimulationError(f"the Monte Carlo window ({window:g} s) is shorter than one tick ({task.dt_s:g} s)")
    return Plan(dataclasses.replace(task, run_in_s=run_in_s), pilot_name, pilot, pred, window)


def settled_after_s(decay_per_s: float) -> float:
    """The time after which a mode decaying at `decay_per_s` keeps less than the float precision of its variance
    deficit: exp(-2 decay t) = eps."""
    return float(np.log(1 / np.finfo(float).eps) / (2 * decay_per_s))


def report(p: Plan, scores: dict[str, np.ndarray], wall_s: float, chunks: int) -> MonteCarloReport:
    """The replicas' scores (per replica, over the window) against the plan's prediction."""
    pred = p.prediction
    checks = []
    for name, rms in scores.items():
        est = mean_ci(rms**2)
        lo, hi = est.interval()
        checks.append(ScoreCheck(
            name,
            None if pred is None else pred.rms(name),
            None if pred is None else pred.rms(name, "discrete"),
            float(np.sqrt(est.mean)), float(np.sqrt(max(lo, 0.0))), float(np.sqrt(hi)),
            len(rms), float(np.std(rms**2, ddof=1)) if len(rms) > 1 else float("nan"),
        ))
    n_replicas = len(next(iter(scores.values())))
    return MonteCarloReport(p.pilot_name, pred, n_replicas, p.task.disturbance.kind, p.task.run_in_s, p.window_s,
                            checks, wall_s, chunks)


def check_replicas(n_replicas: int) -> None:
    if n_replicas < 2:
        raise SimulationError("a Monte Carlo check needs at least 2 replicas")


def montecarlo(task: Task, pilot_name: str, n_replicas: int, seed: int = 0,
               run_in_s: float | None = None, window_s: float | None = None,
               chunks: int = 1) -> MonteCarloReport:
    """`n_replicas` in `chunks` (`runner.run_scores`, on the current executor) against the pilot's prediction."""
    check_replicas(n_replicas)
    check_chunks(n_replicas, chunks)
    p = plan(task, pilot_name, run_in_s, window_s)
    scores, wall = run_scores(p.task, p.pilot, n_replicas=n_replicas, seed=seed, duration_s=p.duration_s,
                              chunks=chunks, desc=f"Monte Carlo, {pilot_name}")
    return report(p, scores, wall, chunks)
