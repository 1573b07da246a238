"""Seed 000 Sec. 4 sensitivity studies of the OCM on the F-14 task (Figs 4.1-4.6), redrawn.

Each study varies one parameter of the baseline and records the predicted standard
deviations of the task's scores: attention split between elevation and azimuth (with the
cost-optimal split), observation noise -26..-14 dB, motor noise -70..-40 dB, delay
0.27..0.37 s, visual-only against visual + motion cues across observation noise, and
visual-resolution thresholds (0.05 deg) across observation noise. Writes one PNG per
figure, ``f14_sensitivity.csv`` (every point) and ``f14_sensitivity.md`` (tables).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .. import executors
from ..pilots.ocm.reading import read_parameters
from ..pilots.ocm.solver import OcmParameters, OcmSolution, db_to_ratio, optimal_attention, solve
from ..prediction import complete
from ..task import Task

SCORES = ("mu_error_deg", "lambda_deg", "los_deg", "delta_ep_in", "delta_ap_in")
GROUPS = {"elevation": ("mu_error_deg", "mu_error_rate_deg_s"), "azimuth": ("lambda_deg", "lambda_rate_deg_s")}


@dataclass(frozen=True)
class Point:
    study: str
    series: str
    x: float
    scores: dict[str, float]


def _scores(task: Task, solution: OcmSolution) -> dict[str, float]:
    ms = complete(task.plant, {k: v**2 for k, v in solution.output_rms().items()})
    return {name: float(np.sqrt(ms[name])) for name in task.scores}


def _baseline(task: Task, variant: str | None = None) -> OcmParameters:
    return read_parameters(task.pilots.section("ocm"), task.context, variant)


def _with_attention(params: OcmParameters, f_elevation: float) -> OcmParameters:
    share = {n: f_elevation for n in GROUPS["elevation"]} | {n: 1 - f_elevation for n in GROUPS["azimuth"]}
    return params.replace(displays=tuple(replace(d, attention=share.get(d.name, d.attention)) for d in params.displays))


def cases(task: Task) -> list[tuple[str, str, float, OcmParameters]]:
    """(study, series, x, parameters) for every point of every study."""
    base = _baseline(task)
    motion = _baseline(task, "motion")
    resolution = _baseline(task, "visual_resolution")
    out = []
    for f in np.round(np.arange(0.1, 0.91, 0.05), 2):
        out.append(("attention", "baseline", float(f), _with_attention(base, f)))
    noise_db = np.arange(-26.0, -13.9, 1.0)
    for db in noise_db:
        for series, p in (("visual", base), ("visual+motion", motion), ("visual resolution 0.05 deg", resolution)):
            out.append(("observation_noise", series, float(db), p.replace(observation_noise_ratio=db_to_ratio(db))))
    for db in np.arange(-70.0, -39.9, 5.0):
        out.append(("motor_noise", "baseline", float(db), base.replace(motor_noise_ratio=db_to_ratio(db))))
    for tau in np.round(np.arange(0.27, 0.3701, 0.01), 2):
        out.append(("delay", "baseline", float(tau), base.replace(delay_s=float(tau))))
    return out


def _solve_job(task: Task, args: tuple, _report) -> dict[str, float]:
    (params,) = args
    return _scores(task, solve(task.plant.model, task.plant.noise_intensity, params))


def run_sweeps(task: Task) -> tuple[list[Point], dict[str, float], dict[str, float]]:
    """All study points (their OCM solves as one batch on the current executor), the optimal attention split, and
    the scores at that optimum."""
    plant = task.plant
    todo = cases(task)
    jobs = [executors.Job(_solve_job, task, (params,), 1.0, f"{study} {series} {x:g}")
            for study, series, x, params in todo]
    points = [Point(study, series, x, scores)
              for (study, series, x, _), scores in zip(todo, executors.current().run(jobs, "OCM solves", unit="solves"))]
    groups = {g: list(names) for g, names in GROUPS.items()}
    split, best = optimal_attention(plant.model, plant.noise_intensity, _baseline(task), groups)
    return points, split, _scores(task, best)


FIGURES = {
    "attention": ("Fig 4.1: effect of attention", "attention to elevation (azimuth = 1 - f)", ("mu_error_deg", "lambda_deg", "los_deg")),
    "observation_noise": ("Figs 4.2, 4.5, 4.6: observation noise, cues, thresholds", "observation noise/signal ratio (dB)", ("los_deg", "mu_error_deg", "lambda_deg")),
    "motor_noise": ("Fig 4.3: effect of motor noise", "motor noise/signal ratio (dB)", ("los_deg", "mu_error_deg", "lambda_deg")),
    "delay": ("Fig 4.4: effect of time delay", "time delay (s)", ("los_deg", "mu_error_deg", "lambda_deg")),
}


def write_outputs(points: list[Point], split: dict[str, float], best: dict[str, float], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    written = []
    csv_path = out / "f14_sensitivity.csv"
    with open(csv_path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["study", "series", "x", *SCORES])
        for p in points:
            w.writerow([p.study, p.series, p.x, *(f"{p.scores[s]:.6g}" for s in SCORES)])
        w.writerow(["attention_optimum", "optimal", split["elevation"], *(f"{best[s]:.6g}" for s in SCORES)])
    written.append(csv_path)
    lines = ["# F-14 OCM sensitivity studies (seed 000 Sec. 4)", "",
             "Predicted standard deviations (deg, in) of the steady-state OCM; every other parameter at the "
             "baseline of `tasks/f14_tracking.toml`.", ""]
    for study, (title, xlabel, shown) in FIGURES.items():
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        lines += [f"## {title}", "", f"| series | {xlabel} | " + " | ".join(SCORES) + " |",
                  "|---|---|" + "---|" * len(SCORES)]
        series = sorted({p.series for p in points if p.study == study}, key=lambda s: (s != "visual", s))
        styles = ["-", "--", ":", "-."]
        for si, name in enumerate(series):
            pts = [p for p in points if p.study == study and p.series == name]
            xs = [p.x for p in pts]
            for score, color in zip(shown, ("C0", "C1", "C2")):
                if len(series) > 1 and score != "los_deg" and name != "visual":
                    continue
                ax.plot(xs, [p.scores[score] for p in pts], styles[si % 4], color=color,
                        label=f"{score} ({name})" if len(series) > 1 else score)
            lines += [f"| {name} | {p.x:g} | " + " | ".join(f"{p.scores[s]:.4g}" for s in SCORES) + " |" for p in pts]
        if study == "attention":
            ax.axvline(split["elevation"], color="k", lw=0.8)
            ax.plot([split["elevation"]], [best["los_deg"]], "k*", label="optimal split (min J)")
            lines += ["", f"Cost-optimal split: elevation {split['elevation']:.3f}, azimuth {split['azimuth']:.3f}; "
                      f"sigma_LOS {best['los_deg']:.4g} deg there."]
        ax.set_xlabel(xlabel)
        ax.set_ylabel("predicted standard deviation (deg)")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        png = out / f"{study}.png"
        fig.savefig(png, dpi=110)
        plt.close(fig)
        written.append(png)
        lines.append("")
    md = out / "f14_sensitivity.md"
    md.write_text("\n".join(lines) + "\n")
    written.append(md)
    return written
