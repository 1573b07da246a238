"""How far the nonlinear JSBSim pursuit's scores are from the linear predictions, and where the gap comes from
(issue 11, item 5).

For each pilot (and the OCM at the -25 dB motor noise seed 001 calls typical), on the JSBSim task under its
filtered-noise disturbance (the disturbance the predictions model, as `simpilot montecarlo` flies):

* ``linear``: the pilot's own prediction on the design plant (the vehicle linearised about the trimmed turn)
  and the exact statistics of the discrete loop on it;
* ``linearised``: the same pilot flying the design model itself as a vehicle (`LinearVehicle`), the same run,
  replicas and seed: the linear answer over the task's run (the stationary predictions need the loop's
  slowest mode to have decayed, which for the OCM's lateral estimator takes hours);
* ``nonlinear``: Monte Carlo of the JSBSim aircraft, RMS over the window, 95 % CI over replicas;
* ``drift``: the same pilot flying the same aircraft with the reticle still: what the nonlinear aircraft
  does that its linearisation does not (its trim holds to 1e-12 and its fuel is frozen, so this is mostly
  the rotating earth's Coriolis force, turning with the heading, acting on the neutral turn-geometry modes,
  and the nonlinear response to the pilot's own inputs and remnant), and how the pilot answers it;
* ``LOS linearisation``: along the nonlinear runs, the RMS of the exact displayed LOS errors minus the
  design model's outputs at the same state (y0 + C x, `JsbsimVehicle.design_state`): the geometry's part.

Writes ``nonlinear_gap.md`` and ``nonlinear_gap.csv``.
"""

from __future__ import annotations

import csv
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import executors
from ..blocks import Stream
from ..errors import SimulationError
from ..loop import Loop
from ..signals import SignalMap
from ..sinks.scores import ScoreAccumulator
from ..statistics import mean_ci
from ..task import Task, load_task
from ..vehicles.linear import LinearVehicle

#: (label, pilot, task overrides)
CASES = (("ocm", "ocm", {}), ("ocm, motor noise -25 dB", "ocm", {"pilots.ocm.motor_noise_ratio_db": -25.0}),
         ("crossover", "crossover", {}), ("structural", "structural", {}))
LOS = ("mu_deg", "lambda_deg")
#: a still reticle: the filter's noise this weak (the OCM is designed at the task's intensity)
STILL = 1e-12


class LinearisationError:
    """Sink: mean square over the window of each LOS output minus the design model's y0 + C x at the state."""

    def __init__(self, vehicle, start_tick: int):
        model = vehicle.design_model()
        names = model.system.output_names
        self.vehicle, self.start_tick = vehicle, start_tick
        self._C = model.system.C[[names.index(n) for n in LOS]]
        self._y0 = np.array([model.operating_point[n] for n in LOS])
        self.signals = LOS

    def start(self, stream: Stream) -> None:
        self._sum = np.zeros((stream.n_replicas, len(LOS)))
        self.n = 0

    def record(self, k: int, values: np.ndarray) -> None:
        if k >= self.start_tick:
            linear = self._y0 + self.vehicle.design_state() @ self._C.T
            self._sum += (values - linear) ** 2
            self.n += 1

    def rms(self) -> dict[str, float]:
        return {n: float(np.sqrt(self._sum[:, i].mean() / self.n)) for i, n in enumerate(LOS)}

    def close(self) -> None:
        """Nothing to release."""


@dataclass(frozen=True)
class Row:
    case: str
    score: str
    continuous: float | None
    discrete: float | None
    linearised: float | None
    nonlinear: float | None
    low: float | None
    high: float | None
    drift: float | None
    los_error: float | None
    note: str = ""


def _fly(task: Task, pilot, n: int, seed: int, sinks_extra=(), linearised: bool = False):
    """Scores (and the extra sinks) of `n` replicas over the task's run, of the JSBSim vehicle or (`linearised`)
    of its design model flown as a linear vehicle."""
    vehicle = task.make_vehicle()
    signals = task.signals
    if linearised:
        vehicle = LinearVehicle(f"{vehicle.name} (linearised)", vehicle.design_model(), task.dt_s)
        signals = SignalMap(vehicle.output_signals, task.make_disturbance().output_signals, vehicle.input_signals,
                            task.derived)
    loop = Loop(vehicle, task.make_disturbance(), pilot, signals, task.dt_s)
    scores = ScoreAccumulator(task.scores, signals, int(round(task.run_in_s / task.dt_s)))
    extra = tuple(make(vehicle) for make in sinks_extra)
    loop.run(n_replicas=n, seed=seed, duration_s=task.duration_s, sinks=(scores, *extra))
    return scores.results(), extra


def case_rows(task_path: Path, label: str, pilot_name: str, overrides: dict, n: int, seed: int) -> list[Row]:
    task = load_task(task_path, "filtered_noise", overrides=overrides)
    still = load_task(task_path, "filtered_noise", overrides={**overrides, "disturbance.intensity": STILL})
    pilot = task.make_pilot(pilot_name)
    pred = pilot.predict(task.plant)
    start = int(round(task.run_in_s / task.dt_s))
    try:
        linear, _ = _fly(task, pilot, n, seed, linearised=True)
    except SimulationError as exc:
        linear = {s: None for s in task.scores}
        note = f"linearised: {exc}"
    else:
        note = ""
    try:
        scores, (lin,) = _fly(task, pilot, n, seed, (lambda v: LinearisationError(v, start),))
        drift, _ = _fly(still, pilot, n, seed)
    except SimulationError as exc:  # a pilot the aircraft throws off is a row of the report
        return [Row(label, s, pred.rms(s), pred.rms(s, "discrete"), _rms(linear[s]), None, None, None, None, None,
                    f"{note}; nonlinear: {exc}" if note else str(exc)) for s in task.scores]
    los = lin.rms()
    rows = []
    for s in task.scores:
        est = mean_ci(scores[s] ** 2)
        lo, hi = est.interval()
        los_key = {"mu_error_deg": "mu_deg", "lambda_deg": "lambda_deg"}.get(s)
        rows.append(Row(label, s, pred.rms(s), pred.rms(s, "discrete"), _rms(linear[s]), float(np.sqrt(est.mean)),
                        float(np.sqrt(max(lo, 0.0))), float(np.sqrt(hi)), _rms(drift[s]),
                        los.get(los_key) if los_key else None, note))
    return rows


def _case_job(task_path: Path, args: tuple, _report) -> list[Row]:
    return case_rows(task_path, *args)


def _rms(per_replica: np.ndarray | None) -> float | None:
    """The RMS across replicas of per-replica RMS scores (sqrt of the mean mean square)."""
    return None if per_replica is None else float(np.sqrt(np.mean(per_replica ** 2)))


def _f(x: float | None) -> str:
    return "" if x is None else f"{x:.4g}"


def report(out: Path, task_path: Path | None = None, progress: bool = True, n: int = 8, seed: int = 0) -> list[Path]:
    from ..data import resolve

    path = task_path or resolve(Path("tasks") / "a4_windup_turn.toml")
    t0 = time.perf_counter()
    jobs = [executors.Job(_case_job, path, (label, pilot, overrides, n, seed), 1.0, label)
            for label, pilot, overrides in CASES]
    rows = [row for case in executors.current().run(jobs, "nonlinear gap cases", unit="cases") for row in case]
    out.mkdir(parents=True, exist_ok=True)
    md, table = out / "nonlinear_gap.md", out / "nonlinear_gap.csv"
    lines = [f"# The nonlinear pursuit against its linearisation ({path.name}, {n} replicas, seed {seed}, "
             f"{time.perf_counter() - t0:.0f} s)", "",
             "linear: the pilot's prediction (continuous) and the exact discrete loop on the design model; linearised: the "
             "design model flown as the vehicle over the same run, replicas and seed; nonlinear: "
             "Monte Carlo of the JSBSim aircraft [95 % CI]; drift: the same with the reticle still; LOS lin. error: "
             "RMS of the exact LOS error minus the design model's output at the same state.", "",
             "| case | score | continuous | discrete | linearised, same run | nonlinear [95 % CI] | nonlinear / linearised "
             "| drift | LOS lin. error |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r.nonlinear is None:
            lines.append(f"| {r.case} | {r.score} | {_f(r.continuous)} | {_f(r.discrete)} | {_f(r.linearised)} "
                         f"| did not finish: {r.note} | | | |")
            continue
        ratio = f"{r.nonlinear / r.linearised:.2f}" if r.linearised else ""
        lines.append(f"| {r.case} | {r.score} | {_f(r.continuous)} | {_f(r.discrete)} | {_f(r.linearised)} | "
                     f"{r.nonlinear:.4g} [{r.low:.4g}, {r.high:.4g}] | {ratio} | {_f(r.drift)} | {_f(r.los_error)} |")
    md.write_text("\n".join(lines) + "\n")
    with table.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["case", "score", "continuous", "discrete", "linearised", "nonlinear", "ci_low", "ci_high", "drift",
                    "los_error", "note"])
        for r in rows:
            w.writerow([r.case, r.score, r.continuous, r.discrete, r.linearised, r.nonlinear, r.low, r.high, r.drift,
                        r.los_error, r.note])
    if progress:
        print("\n".join(lines))
    return [md, table]
