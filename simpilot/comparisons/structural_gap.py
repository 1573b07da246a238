"""How far the structural pilot's prediction is from its own Monte Carlo on a task, and why (issue 10, item 5).

For each design (K_edot at `rate_gain_fraction` of its critical gain), switch (the position-1 dwell range,
or the switch frozen at position 0) and remnant (flown as designed: running or fixed error-variance
scaling; or off), the RMS of the scored signals from three predictions beside a Monte Carlo of the
realisation (`runner.run_scores`, 95 % CIs over replicas by `statistics.mean_ci`, as `montecarlo` does):

* ``hess``: the switch-averaged loop of Eqs 6-7 (log-magnitude and phase averaged), remnant closure
  (`prediction.averaged_prediction`), the prediction `simpilot montecarlo` checked until now;
* ``mean_df``: the loop closed by the arithmetic mean (1 - P1) Y_p0 + P1 Y_p1, the best linear
  approximation of the random switch, with the remnant scaled as flown but no switching injection;
* ``switching``: ``mean_df`` plus the switch's own injection z(t) w(t) as a remnant whose spectrum is the
  renewal switch's spectrum convolved with w's (`prediction.switching_prediction`).

Writes ``structural_gap.md`` and ``structural_gap.csv``.
"""

from __future__ import annotations

import csv
import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..errors import NumericalError
from ..montecarlo import AGREES, RUN_IN_VARIANCE_FRACTION, VERDICT_WORD, ScoreCheck
from ..pilots.structural.block import StructuralAxesPilot, StructuralPilot
from ..pilots.structural.design import design
from ..pilots.structural.model import StructuralAxis, StructuralModel
from ..pilots.structural.prediction import SwitchedAxis, averaged_prediction, switching_prediction
from ..pilots.structural.reading import StructuralSettings, read_settings
from ..runner import run_scores
from ..statistics import mean_ci
from ..task import Task, load_task

FRACTIONS = (0.8, 0.9, 0.95)
DWELLS = ((0.5, 5.0), (0.5, 1.0), (2.0, 5.0))
REMNANTS = ("as flown", "off")
PREDICTIONS = ("hess", "mean_df", "switching")
#: agreement as `simpilot montecarlo` judges it: in the CI or within this relative bound
TOLERANCE = 0.02


@dataclass(frozen=True)
class Config:
    rate_gain_fraction: float
    dwell_1_s: tuple[float, float]
    remnant: str = "as flown"  # or "off"
    switch: str = "random"     # or "0": held at the error position

    @property
    def label(self) -> str:
        sw = "random" if self.switch == "random" else f"held at {self.switch}"
        return (f"K_edot {self.rate_gain_fraction:g} x critical, dwell_1 {self.dwell_1_s[0]:g}-{self.dwell_1_s[1]:g} s, "
                f"switch {sw}, remnant {self.remnant}")


@dataclass(frozen=True)
class Row:
    config: Config
    signal: str
    hess: float | None           # None with the switch held (Eqs 6-7 at P1 = 0 are mean_df, scaled as designed)
    mean_df: float
    switching: float | None      # None: the injection loop has no stationary solution
    mc: float
    mc_low: float
    mc_high: float
    loop_gain: float | None      # Perron root of the injection loop (switching prediction)
    switching_share: float | None  # share of the axis's control variance carried by the injection
    P1: tuple[float, ...]
    wall_s: float

    def check(self) -> ScoreCheck:
        return ScoreCheck(self.signal, None, None, self.mc, self.mc_low, self.mc_high)


def variant(pilot: StructuralAxesPilot, **changes) -> StructuralAxesPilot:
    """The designed pilot with every axis rebuilt by `StructuralPilot` with `changes` (remnant, switch,
    dwell_1_s, ...); the rest as designed."""
    axes = []
    for a in pilot.axes:
        kw = dict(dwell_1_s=a._dwell1, dwell_0_min_s=a._dwell0_min, variance_time_constant_s=a.variance_time_constant_s,
                  initial_error_variance=a.initial_error_variance, display_offset=a._offset)
        kw.update(changes)
        axes.append(StructuralPilot(a.model, a.element, a.dt, a.displays[0], a.controls[0], **kw))
    return StructuralAxesPilot(axes, pilot.controls, designs=pilot.designs, plant=pilot._plant,
                               growth_rates=pilot.growth_rates, slowest_mode_rad_s=pilot.slowest_mode_rad_s)


def switched_axes(pilot: StructuralAxesPilot) -> list[SwitchedAxis]:
    """Each axis as flown (`StructuralPilot.switched_axis`)."""
    return [a.switched_axis for a in pilot.axes]


def hess_prediction(plant, pilot: StructuralAxesPilot, remnant: bool = True) -> dict[str, float]:
    """Eqs 6-7 with the remnant closure (`averaged_prediction`); without remnant, rho = 0."""
    axes = [a.axis if remnant else StructuralAxis(StructuralModel(dataclasses.replace(a.model.p, rho=0.0)), a.element,
                                                  a.displays[0], a.controls[0]) for a in pilot.axes]
    return averaged_prediction(plant, axes).variance


def settings_for(task: Task, fraction: float, dwell: tuple[float, float]) -> StructuralSettings:
    s = read_settings(task.pilots.section("structural"), task.context)
    return dataclasses.replace(s, rule=dataclasses.replace(s.rule, rate_gain_fraction=fraction), dwell_1_s=tuple(dwell))


def signals_of(pilot: StructuralAxesPilot) -> tuple[str, ...]:
    """Every axis's display, then every axis's control (mu_error_deg, lambda_deg, delta_ep_in, delta_ap_in)."""
    return tuple(a.displays[0] for a in pilot.axes) + tuple(a.controls[0] for a in pilot.axes)


def monte_carlo(task: Task, pilot: StructuralAxesPilot, replicas: int, seed: int, window_s: float | None,
                run_in_s: float | None, chunks: int) -> dict[str, tuple[float, float, float]]:
    """sqrt(mean window mean square) and its 95 % interval per signal, as `montecarlo.montecarlo` reports,
    with its default run-in (the error-tracking loop's slowest mode decayed to 1 % of its variance)."""
    if run_in_s is None:
        decay = -pilot.growth_rate(task.plant, (0,) * len(pilot.axes))  # the error-tracking loop's slowest mode
        run_in_s = max(task.run_in_s, np.log(1 / RUN_IN_VARIANCE_FRACTION) / (2 * decay))
        run_in_s = float(np.ceil(run_in_s / task.dt_s) * task.dt_s)
    window = task.measurement_s if window_s is None else window_s
    scores, _ = run_scores(dataclasses.replace(task, run_in_s=run_in_s), pilot, n_replicas=replicas, seed=seed,
                           duration_s=run_in_s + window, chunks=chunks, desc="Monte Carlo, structural")
    out = {}
    for name in signals_of(pilot):
        est = mean_ci(scores[name] ** 2)
        lo, hi = est.interval()
        out[name] = (float(np.sqrt(est.mean)), float(np.sqrt(max(lo, 0.0))), float(np.sqrt(hi)))
    return out


def default_configs() -> list[Config]:
    configs = [Config(f, d, r) for f in FRACTIONS for d in DWELLS for r in REMNANTS]
    configs += [Config(f, DWELLS[0], r, "0") for f in FRACTIONS for r in REMNANTS]  # the error loop alone
    return configs


def run_config(task: Task, pilot: StructuralAxesPilot, c: Config, replicas: int, seed: int, window_s, run_in_s,
               chunks: int) -> list[Row]:
    t0 = time.perf_counter()
    plant = task.plant
    remnant = c.remnant != "off"
    hess = hess_prediction(plant, pilot, remnant) if c.switch == "random" else None
    flown = variant(pilot, **({} if remnant else {"remnant": False}), **({} if c.switch == "random" else {"switch": c.switch}))
    axes = switched_axes(flown)
    mean_df = switching_prediction(plant, axes, injection=False).variance
    try:
        sw = switching_prediction(plant, axes)
        switching, gain, share = sw.variance, sw.loop_gain, sw.switching_share
    except NumericalError:
        switching, gain, share = None, None, None
    mc = monte_carlo(task, flown, replicas, seed, window_s, run_in_s, chunks)
    wall = time.perf_counter() - t0
    axis_of = {a.controls[0]: i for i, a in enumerate(pilot.axes)} | {a.displays[0]: i for i, a in enumerate(pilot.axes)}
    rows = []
    for name in signals_of(pilot):
        i = axis_of.get(name)
        rows.append(Row(c, name, None if hess is None else float(np.sqrt(hess[name])), float(np.sqrt(mean_df[name])),
                        None if switching is None else float(np.sqrt(switching[name])), *mc[name],
                        gain, None if share is None or i is None else float(share[i]),
                        tuple(a.switch.P1 for a in axes), wall))
    return rows


def run_study(task_path: str | Path, progress: bool = True, replicas: int = 40, duration_s: float | None = None,
              *, configs: list[Config] | None = None, seed: int = 0, run_in_s: float | None = None,
              chunks: int = 2, disturbance: str = "filtered_noise") -> list[Row]:
    """Every configuration's rows (one per signal). `duration_s`: the Monte Carlo's scoring window (default
    the task's); `disturbance`: as `simpilot montecarlo` (default its filtered noise)."""
    task = load_task(task_path, disturbance)
    configs = default_configs() if configs is None else configs
    designs: dict[tuple, StructuralAxesPilot] = {}
    rows = []
    for c in tqdm(configs, desc="structural gap", disable=not progress):
        key = (c.rate_gain_fraction, tuple(c.dwell_1_s))
        if key not in designs:
            designs[key] = design(task.plant, settings_for(task, *key), task.dt_s)
        rows += run_config(task, designs[key], c, replicas, seed, duration_s, run_in_s, chunks)
    return rows


def _ratio(x: float | None, ref: float) -> str:
    return "-" if x is None else f"{x / ref - 1:+.0%}"


def _agrees(row: Row, x: float | None) -> str:
    return VERDICT_WORD[row.check().against(x, TOLERANCE)]


def write_outputs(rows: list[Row], out: Path) -> list[Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "structural_gap.csv"
    with open(csv_path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["rate_gain_fraction", "dwell_1_min_s", "dwell_1_max_s", "switch", "remnant", "signal",
                    *PREDICTIONS, "mc", "mc_low", "mc_high", "injection_loop_gain", "switching_share", "P1", "wall_s"])
        for r in rows:
            c = r.config
            w.writerow([c.rate_gain_fraction, *c.dwell_1_s, c.switch, c.remnant, r.signal,
                        *(f"{v:.6g}" if v is not None else "" for v in (r.hess, r.mean_df, r.switching)),
                        f"{r.mc:.6g}", f"{r.mc_low:.6g}", f"{r.mc_high:.6g}",
                        "" if r.loop_gain is None else f"{r.loop_gain:.4f}",
                        "" if r.switching_share is None else f"{r.switching_share:.4f}",
                        " ".join(f"{p:.4g}" for p in r.P1), f"{r.wall_s:.1f}"])
    lines = ["# Structural pilot: prediction against its own Monte Carlo", "",
             "RMS (deg, in). MC = sqrt(mean window mean square) [95 % CI] over replicas; hess = switch-averaged "
             "loop (Eqs 6-7, log-magnitude and phase averaged) with the remnant closure; mean_df = the loop closed "
             "by (1 - P1) Y_p0 + P1 Y_p1, remnant as flown; switching = mean_df plus the switch's own injection "
             "z(t) w(t) as a remnant (`switching_prediction`). Differences are prediction / MC - 1; 'agrees' as "
             f"`simpilot montecarlo` (in the CI or within {TOLERANCE:.0%}, the CI no wider than that band; else undecided). Injection loop gain: Perron root of the "
             "switching prediction's fixed point (remnant closure and injection; it amplifies by about 1 / (1 - gain)).", "",
             "| configuration | signal | hess | mean_df | switching | MC [95% CI] | hess | switching | hess agrees "
             "| switching agrees | loop gain |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.config.label} | {r.signal} | {'-' if r.hess is None else f'{r.hess:.4g}'} | {r.mean_df:.4g} | "
                     f"{'-' if r.switching is None else f'{r.switching:.4g}'} | {r.mc:.4g} [{r.mc_low:.4g}, {r.mc_high:.4g}] | "
                     f"{_ratio(r.hess, r.mc)} | {_ratio(r.switching, r.mc)} | {_agrees(r, r.hess)} | "
                     f"{_agrees(r, r.switching)} | {'-' if r.loop_gain is None else f'{r.loop_gain:.3f}'} |")
    scored = [r for r in rows if r.switching is not None and r.hess is not None]
    if scored:
        def median_abs(attr):
            return float(np.median([abs(np.log(getattr(r, attr) / r.mc)) for r in scored]))
        n_h = sum(r.check().against(r.hess, TOLERANCE) == AGREES for r in scored)
        n_s = sum(r.check().against(r.switching, TOLERANCE) == AGREES for r in scored)
        lines += ["", f"Over {len(scored)} scores with a switching prediction: hess agrees in {n_h}, switching in {n_s}; "
                  f"median |ln(pred / MC)| hess {median_abs('hess'):.3f}, mean_df {median_abs('mean_df'):.3f}, "
                  f"switching {median_abs('switching'):.3f}."]
    md = out / "structural_gap.md"
    md.write_text("\n".join(lines) + "\n")
    return [md, csv_path]


def report(out: Path, task_path: Path | None = None, progress: bool = True) -> list[Path]:
    """`simpilot compare structural-gap`: the study on the F-14 task (or `task_path`)."""
    from ..data import resolve
    from . import TASKS

    return write_outputs(run_study(task_path or resolve(TASKS / "f14_tracking.toml"), progress=progress), out)
