"""The hover task of seed 001 (Baron 1981): the multi-cue OCM across Table 3's twelve conditions.

Each condition is a variant of the task (default tasks/ah1_hover.toml) named ``cNN_SHIP_MOTION[_delay]``
(SHIP still|moving, MOTION fixed|gseat|platform): the factors are read from the names, so the condition
table is the task file's. Per condition: the OCM's prediction of every score (its covariance solution, and
the exact statistics of the simulated loop) and two Monte Carlo checks, with the OCM's own filtered-noise
model of the ship (the agreement check) and with the experiment's sums of sines (the prediction of which is
the noise equivalent's, as in the seed).

The seed's stated findings (Sec. III, "Model-data comparisons", Figs 3-5) are then checked on the
predictions and on the Monte Carlo means:

* motion cues: g-seat some improvement in rail-rail error, platform more, for each delay (Fig 3, averaged over
  ship motion); the remaining error terms the same trend;
* no delay-motion interaction: the motion effect on rail-rail error (fixed minus platform) is the same at both
  delays, to within INTERACTION_FRACTION of its mean;
* attitudes (Fig 4, averaged over delay and ship motion): g-seat only a very slight effect, platform lower
  rms attitudes, more so for roll than pitch (both in degrees and relative to each attitude's rms);
* visual delay increases every measure (errors, states, controls), in every condition pair;
* ship motion increases the errors, the attitudes and the controls (the model's prediction; Fig 5).

Writes ``hover.md``, ``hover.csv`` and ``hover.png``.
"""

from __future__ import annotations

import csv
import dataclasses
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from .. import executors
from ..errors import ConfigError, SimpilotError
from ..montecarlo import DISAGREES, UNDECIDED, VERDICT_WORD, Plan, plan, report as mc_report
from ..runner import chunk_jobs, concatenate
from ..task import Task, load_task

REPLICAS, CHUNKS, SEED = 100, 2, 0
#: a Monte Carlo rms agrees with its prediction within its 95 % CI or this relative difference (`montecarlo`)
TOLERANCE = 0.02
#: a delay-motion interaction smaller than this fraction of the mean motion effect counts as none
INTERACTION_FRACTION = 0.2
#: a g-seat effect on an attitude below this fraction counts as "very slight"
SLIGHT_FRACTION = 0.05
CONDITION = re.compile(r"^c(\d+)_(still|moving)_(fixed|gseat|platform)(_delay)?$")
#: a condition flown with the vestibular model of Fig 2 (the option): vestibular_cNN
VESTIBULAR = re.compile(r"^vestibular_c(\d+)$")
MOTIONS = ("fixed", "gseat", "platform")
#: the seed's measures, by the task's score names
ERRORS = ("x_ft", "y_ft", "h_deck_ft")
ATTITUDES = ("theta_deg", "phi_deg")
CONTROLS = ("collective_in", "pitch_cyclic_in", "roll_cyclic_in", "pedal_in")
LABELS = {
    "x_ft": "rail-rail error (ft)",
    "y_ft": "bow-stern error (ft)",
    "h_deck_ft": "height above pad (ft)",
    "h_ft": "height above mean deck (ft)",
    "theta_deg": "pitch (deg)",
    "phi_deg": "roll (deg)",
    "collective_in": "collective (in)",
    "pitch_cyclic_in": "pitch cyclic (in)",
    "roll_cyclic_in": "roll cyclic (in)",
    "pedal_in": "pedal (in)",
}


@dataclass(frozen=True)
class Condition:
    number: int
    variant: str
    ship: bool
    delay: bool
    motion: str
    vestibular: bool = False

    @property
    def label(self) -> str:
        return f"{self.number}{' + vestibular' if self.vestibular else ''}"

    def row(self) -> list[str]:
        """Table 3's columns: ship motion, visual delay, motion base, g-seat."""
        on = lambda b: "ON" if b else "OFF"  # noqa: E731
        return [on(self.ship), on(self.delay), on(self.motion == "platform"), on(self.motion == "gseat")]


def conditions(task: Task) -> list[Condition]:
    """The task's condition variants, in number order (ConfigError when there are none or numbers repeat), then
    those flown with the vestibular model."""
    out = []
    for name, _ in task.variants:
        m = CONDITION.match(name)
        if m:
            out.append(Condition(int(m[1]), name, m[2] == "moving", bool(m[4]), m[3]))
    out.sort(key=lambda c: c.number)
    if not out or len({c.number for c in out}) != len(out):
        raise ConfigError(
            f"{task.path}: no condition variants cNN_(still|moving)_(fixed|gseat|platform)[_delay], "
            "or two with one number"
        )
    by_number = {c.number: c for c in out}
    for name, _ in task.variants:
        m = VESTIBULAR.match(name)
        if m and int(m[1]) in by_number:
            out.append(dataclasses.replace(by_number[int(m[1])], variant=name, vestibular=True))
    return out


@dataclass
class Case:
    condition: Condition
    plan: Plan | None = None
    failure: str = ""
    mc: dict[str, dict[str, tuple[float, float, float]]] = field(default_factory=dict)  # kind -> score -> rms, CI
    agrees: dict[str, str | None] = field(default_factory=dict)  # score -> MC (filtered noise) verdict

    def predicted(self, score: str) -> float:
        return self.plan.prediction.rms(score)


def design_case(shared, args, report) -> Case:
    path, cond, run_in_s, window_s = args
    case = Case(cond)
    try:
        case.plan = plan(load_task(path, "filtered_noise", cond.variant), "ocm", run_in_s, window_s)
    except SimpilotError as exc:
        case.failure = str(exc)
    report(1.0)
    return case


def run_conditions(
    path: Path,
    replicas: int = REPLICAS,
    run_in_s: float | None = None,
    window_s: float | None = None,
    numbers: tuple[int, ...] | None = None,
    vestibular: bool = True,
) -> list[Case]:
    """Every condition (or those numbered; with the vestibular option's too) designed, then flown with filtered
    noise and, with the ship moving, with the experiment's sines, on the current executor."""
    cases, _ = design_conditions(path, run_in_s, window_s, numbers, vestibular)
    fly_conditions(path, cases, replicas)
    return cases


def design_conditions(path: Path, run_in_s: float | None, window_s: float | None, numbers: tuple[int, ...] | None,
                      vestibular: bool, beside: Sequence[executors.Job] = ()) -> tuple[list[Case], list]:
    """(cases, values): the conditions' designs (`run_conditions`), and the values of the jobs `beside`, run in the
    same batch ahead of them on the current executor."""
    conds = [c for c in conditions(load_task(path))
             if (numbers is None or c.number in numbers) and (vestibular or not c.vestibular)]
    jobs = [executors.Job(design_case, None, (path, c, run_in_s, window_s), label=c.variant) for c in conds]
    values = executors.current().run([*beside, *jobs], "designs", unit="designs")
    return values[len(beside):], values[:len(beside)]


def fly_conditions(path: Path, cases: list[Case], replicas: int) -> None:
    """The designed cases' Monte Carlo checks (`run_conditions`), on the current executor."""
    mc_jobs, owners = [], []
    for c in cases:
        if c.plan is None:
            continue
        for kind in ("filtered_noise", "sum_of_sines") if c.condition.ship else ("filtered_noise",):
            task = load_task(path, kind, c.condition.variant, {"task.run_in_s": c.plan.task.run_in_s})
            js = chunk_jobs(task, c.plan.pilot, replicas, SEED, c.plan.duration_s, CHUNKS, together=CHUNKS)
            mc_jobs += js
            owners += [(c, kind)] * len(js)
    parts = executors.current().run(mc_jobs, "Monte Carlo")
    for c in cases:
        for kind in {kind for o, kind in owners if o is c}:
            mine = [r for r, (o, k) in zip(parts, owners) if o is c and k == kind]
            checks = mc_report(c.plan, concatenate(mine), 0.0, CHUNKS).checks
            c.mc[kind] = {k.name: (k.mc, k.mc_low, k.mc_high) for k in checks}
            if kind == "filtered_noise":
                c.agrees = {k.name: k.verdict(TOLERANCE) for k in checks}


def _mean(cases: list[Case], value, **factors) -> float:
    """The mean of value(case) over the cases whose condition has the given factors."""
    vals = [value(c) for c in cases if all(getattr(c.condition, k) == v for k, v in factors.items())]
    return float(np.mean(vals))


@dataclass(frozen=True)
class Finding:
    statement: str
    holds: bool
    predicted: str  # the numbers behind it, from the prediction
    simulated: str  # the same from the Monte Carlo means (filtered noise)
    simulated_holds: bool


#: a score's value per case, as the model predicts it and as the Monte Carlo (filtered noise) measured it
SOURCES = {
    "predicted": lambda s: lambda c: c.predicted(s),
    "simulated": lambda s: lambda c: c.mc["filtered_noise"][s][0],
}


def findings(cases: list[Case]) -> list[Finding]:
    """Seed 001's stated findings, each on the prediction and on the Monte Carlo (module docstring), from the
    conditions as the seed modelled them (without the vestibular option)."""
    cases = [c for c in cases if not c.condition.vestibular]
    out = []

    def both(statement, test):
        res = {k: test(get) for k, get in SOURCES.items()}
        out.append(
            Finding(statement, res["predicted"][0], res["predicted"][1], res["simulated"][1], res["simulated"][0])
        )

    def motion_order(get):
        parts, ok = [], True
        for delay in (False, True):
            m = [_mean(cases, get("x_ft"), delay=delay, motion=mo) for mo in MOTIONS]
            ok &= m[0] > m[1] > m[2]
            parts.append(f"{'128' if delay else '70'} ms: FB {m[0]:.2f} > G {m[1]:.2f} > MB {m[2]:.2f} ft")
        return ok, "; ".join(parts)

    both(
        "Fig 3: the g-seat gives some improvement in rail-rail error, platform motion more (each delay, mean over ship)",
        motion_order,
    )

    def other_errors(get):
        parts, ok = [], True
        for s in ERRORS[1:]:
            m = [_mean(cases, get(s), motion=mo) for mo in MOTIONS]
            ok &= m[0] > m[1] > m[2]
            parts.append(f"{s}: {m[0]:.3g} > {m[1]:.3g} > {m[2]:.3g}")
        return ok, "; ".join(parts)

    both("the remaining error terms show the same trend (FB > G > MB, mean over delay and ship)", other_errors)

    def interaction(get):
        effect = [
            _mean(cases, get("x_ft"), delay=d, motion="fixed") - _mean(cases, get("x_ft"), delay=d, motion="platform")
            for d in (False, True)
        ]
        contrast = abs(effect[1] - effect[0]) / abs(np.mean(effect))
        return bool(contrast < INTERACTION_FRACTION), (
            f"FB - MB rail-rail: {effect[0]:.2f} ft at 70 ms, {effect[1]:.2f} ft "
            f"at 128 ms; difference {100 * contrast:.0f} % of the mean effect "
            f"(none below {100 * INTERACTION_FRACTION:.0f} %)"
        )

    both("no delay-motion interaction in rail-rail error (Fig 3)", interaction)

    def attitude_means(get):
        return {s: [_mean(cases, get(s), motion=mo) for mo in MOTIONS] for s in ATTITUDES}

    def attitudes(get):
        m = attitude_means(get)
        parts = [f"{s}: FB {v[0]:.3g}, G {v[1]:.3g} ({100 * (v[1] / v[0] - 1):+.1f} %), MB {v[2]:.3g} "
                 f"({100 * (v[2] / v[0] - 1):+.1f} %)" for s, v in m.items()]
        ok = all(abs(1 - v[1] / v[0]) < SLIGHT_FRACTION and v[2] < v[0] for v in m.values())
        return ok, "; ".join(parts)

    both(f"Fig 4: g-seat only a very slight effect on attitudes (< {100 * SLIGHT_FRACTION:.0f} %), platform motion "
         "demonstrably lower (mean over delay and ship)", attitudes)

    def roll_more(relative: bool):
        def test(get):
            m = attitude_means(get)
            drop = {s: (v[0] - v[2]) / (v[0] if relative else 1.0) for s, v in m.items()}
            unit = "" if relative else " deg"
            scale = 100 if relative else 1
            return drop["phi_deg"] > drop["theta_deg"], (
                f"FB - MB roll {scale * drop['phi_deg']:.3g}{' %' if relative else unit}, "
                f"pitch {scale * drop['theta_deg']:.3g}{' %' if relative else unit}")
        return test

    both("Fig 4: platform motion helps roll more than pitch, in degrees", roll_more(False))
    both("Fig 4: platform motion helps roll more than pitch, relative to each attitude's fixed-base rms", roll_more(True))

    def paired(factor: str, scores):
        def test(get):
            worst, ok = None, True
            for c in cases:
                if getattr(c.condition, factor):
                    continue
                twin = _twin(cases, c.condition, factor)
                for s in scores:
                    r = get(s)(twin) / get(s)(c) - 1
                    ok &= r > 0
                    worst = (r, s, c.condition.number) if worst is None or r < worst[0] else worst
            return ok, f"smallest increase {100 * worst[0]:+.1f} % ({worst[1]}, condition {worst[2]} and its twin)"

        return test

    all_scores = ERRORS + ("h_ft",) + ATTITUDES + CONTROLS
    both(
        "visual delay increases every measure: errors, attitudes and controls (every condition pair)",
        paired("delay", all_scores),
    )
    both(
        "ship motion increases the errors, attitudes and controls (every condition pair; Fig 5)",
        paired("ship", all_scores),
    )
    return out


def _twin(cases: list[Case], c: Condition, factor: str) -> Case:
    """The case whose condition differs from c in `factor` (ship or delay) only."""
    other = "delay" if factor == "ship" else "ship"
    return next(
        t
        for t in cases
        if t.condition.motion == c.motion
        and getattr(t.condition, factor) != getattr(c, factor)
        and getattr(t.condition, other) == getattr(c, other)
        and not t.condition.vestibular
    )


COLUMNS = [
    "condition",
    "variant",
    "ship",
    "delay",
    "motion",
    "score",
    "predicted",
    "predicted_discrete",
    "mc_noise",
    "mc_noise_low",
    "mc_noise_high",
    "verdict",
    "mc_sines",
    "mc_sines_low",
    "mc_sines_high",
    "failure",
]


def write_outputs(cases: list[Case], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    flown = [c for c in cases if c.plan is not None]
    scores = list(flown[0].plan.task.scores) if flown else []
    with open(out / "hover.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for c in cases:
            k = c.condition
            head = [k.label, k.variant, k.ship, k.delay, k.motion]
            if c.plan is None:
                w.writerow(head + [""] * 10 + [c.failure])
                continue
            for s in scores:
                noise, sines = c.mc["filtered_noise"][s], c.mc.get("sum_of_sines", {}).get(s, ("",) * 3)
                w.writerow(
                    head
                    + [
                        s,
                        repr(c.predicted(s)),
                        repr(c.plan.prediction.rms(s, "discrete")),
                        *map(repr, noise),
                        c.agrees.get(s),
                        *(repr(v) if v != "" else v for v in sines),
                        "",
                    ]
                )
    md = [
        "# Seed 001: the hover task, the multi-cue OCM across the twelve conditions",
        "",
        "## Table 3: experimental conditions (from the task's variants)",
        "",
        "| condition | ship motion | visual delay | motion base | g-seat | variant |",
        "|---|---|---|---|---|---|",
    ]
    md += [
        f"| {c.condition.number} | " + " | ".join(c.condition.row()) + f" | {c.condition.variant} |"
        for c in cases
        if not c.condition.vestibular
    ]
    md += [
        "",
        "## Predicted rms scores (OCM covariance solution; the seed's Table 5)",
        "",
        "| condition | " + " | ".join(LABELS.get(s, s) for s in scores) + " |",
        "|---" * (len(scores) + 1) + "|",
    ]
    for c in cases:
        if c.plan is None:
            md.append(f"| {c.condition.label} | no design: {c.failure} |")
            continue
        md.append(f"| {c.condition.label} | " + " | ".join(f"{c.predicted(s):.3g}" for s in scores) + " |")
    md += [
        "",
        f"## Monte Carlo ({REPLICAS} replicas per condition): rms [95 % CI], with the OCM's filtered-noise ship "
        f"(agreement with the prediction: within its CI or {100 * TOLERANCE:g} %) and with the experiment's sums of sines",
        "",
        "| condition | score | predicted | MC, filtered noise | agrees | MC, sines |",
        "|---|---|---|---|---|---|",
    ]
    for c in flown:
        for s in scores:
            noise = c.mc["filtered_noise"][s]
            sines = c.mc.get("sum_of_sines", {}).get(s)
            md.append(
                f"| {c.condition.label} | {s} | {c.predicted(s):.3g} | {noise[0]:.3g} [{noise[1]:.3g}, {noise[2]:.3g}] "
                f"| {VERDICT_WORD[c.agrees[s]]} | "
                + ("-" if sines is None else f"{sines[0]:.3g} [{sines[1]:.3g}, {sines[2]:.3g}]")
                + " |"
            )
    verdicts = [v for c in flown for v in c.agrees.values()]
    md += [
        "",
        f"{verdicts.count(DISAGREES)} of {len(verdicts)} scores outside their 95 % CI and {100 * TOLERANCE:g} % "
        "of the prediction: about 5 % are expected by chance, and they come in groups (one seed for every condition "
        f"gives neighbouring conditions the same luck); {verdicts.count(UNDECIDED)} undecided (a CI wider than the "
        f"{100 * TOLERANCE:g} % band).",
    ]
    written = [out / "hover.md", out / "hover.csv"]
    complete = len(flown) == len(cases) and {c.condition.number for c in cases if not c.condition.vestibular} == set(
        range(1, 13)
    )
    if complete:
        md += [
            "",
            "## The seed's stated findings",
            "",
            "| finding | prediction | numbers (predicted) | Monte Carlo | numbers (simulated) |",
            "|---|---|---|---|---|",
        ]
        for f in findings(cases):
            md.append(
                f"| {f.statement} | {'holds' if f.holds else 'does not hold'} | {f.predicted} | "
                f"{'holds' if f.simulated_holds else 'does not hold'} | {f.simulated} |"
            )
        md += _vestibular_table(cases)
        _figures([c for c in cases if not c.condition.vestibular], plt, out / "hover.png")
        written.append(out / "hover.png")
    (out / "hover.md").write_text("\n".join(md) + "\n")
    return written


def ah1s_section(seed_vehicle: Path) -> list[str]:
    """JSBSim's ah1s at the condition (`vehicles.jsbsim.rotor_hover`): its trim and its modes beside those of the
    seed's model (the airframe, rotor and SAS of Appendix A), the slowest first."""
    from ..linear.model_file import load_model_file
    from ..vehicles.jsbsim.rotor_hover import COMMANDS, linearise, prepare, trim

    md = ["", "## JSBSim's ah1s at 40 ft and 15 kt, beside the seed's model (not flown: aircraft/huey_cobra_hover.toml)", ""]
    try:
        fdm = prepare(15.0, 40.0)
        t = trim(fdm, 15.0, 40.0)
        A, _ = linearise(fdm, t)
    except SimpilotError as exc:
        return md + [f"no trim: {exc}"]
    md.append(f"Trim in {t.iterations} Newton iterations: " + ", ".join(f"{c.split('/')[1]} {v:.4f}" for c, v in
              zip(COMMANDS, t.commands)) + f", theta {np.degrees(t.theta_rad):.2f} deg, phi {np.degrees(t.phi_rad):.2f} "
              f"deg, rotor {t.rotor_rpm:.1f} rpm, largest acceleration {np.max(np.abs(t.residual)):.1e}.")
    ours = np.linalg.eigvals(load_model_file(seed_vehicle).model.A)
    theirs = np.linalg.eigvals(A)
    order = lambda ev: sorted(ev[np.abs(ev) > 1e-6], key=lambda z: -z.real)[:10]  # noqa: E731 (the free integrators out)
    md += ["", "| | seed 001 Appendix A (29 states) | JSBSim ah1s (10 rigid-body states) |", "|---|---|---|"]
    for i, (a, b) in enumerate(zip(order(ours), order(theirs))):
        md.append(f"| {i + 1} | {a.real:+.4f} {a.imag:+.4f}j | {b.real:+.4f} {b.imag:+.4f}j |")
    return md


def _vestibular_table(cases: list[Case]) -> list[str]:
    """The platform conditions with and without the vestibular model (predicted rms, relative change)."""
    plain = {c.condition.number: c for c in cases if not c.condition.vestibular}
    rows = [c for c in cases if c.condition.vestibular and c.plan is not None]
    if not rows:
        return []
    shown = ERRORS + ATTITUDES
    md = [
        "",
        "## The vestibular model of Fig 2 (option): platform conditions, predicted rms without -> with it",
        "",
        "| condition | " + " | ".join(LABELS[s] for s in shown) + " |",
        "|---" * (len(shown) + 1) + "|",
    ]
    for c in rows:
        base = plain[c.condition.number]
        md.append(
            f"| {c.condition.number} | "
            + " | ".join(
                f"{base.predicted(s):.3g} -> {c.predicted(s):.3g} ({100 * (c.predicted(s) / base.predicted(s) - 1):+.1f} %)"
                for s in shown
            )
            + " |"
        )
    return md


def _figures(cases: list[Case], plt, path: Path) -> None:
    """Figs 3-5 of the seed redrawn: rail-rail error vs motion cueing per delay, attitudes vs motion cueing,
    rail-rail error vs ship movement per delay (lines predicted, dots Monte Carlo)."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    pred, sim = SOURCES["predicted"], SOURCES["simulated"]
    x = np.arange(3)
    for delay, colour in ((False, "C0"), (True, "C1")):
        label = "128 ms" if delay else "70 ms"
        axes[0].plot(
            x, [_mean(cases, pred("x_ft"), delay=delay, motion=m) for m in MOTIONS], "-", color=colour, label=label
        )
        axes[0].plot(x, [_mean(cases, sim("x_ft"), delay=delay, motion=m) for m in MOTIONS], "o", color=colour)
        axes[2].plot(
            [0, 1],
            [_mean(cases, pred("x_ft"), delay=delay, ship=s) for s in (False, True)],
            "-",
            color=colour,
            label=label,
        )
        axes[2].plot([0, 1], [_mean(cases, sim("x_ft"), delay=delay, ship=s) for s in (False, True)], "o", color=colour)
    for s, colour in (("theta_deg", "C2"), ("phi_deg", "C3")):
        axes[1].plot(x, [_mean(cases, pred(s), motion=m) for m in MOTIONS], "-", color=colour, label=LABELS[s])
        axes[1].plot(x, [_mean(cases, sim(s), motion=m) for m in MOTIONS], "o", color=colour)
    for ax, title in zip(
        axes,
        (
            "Fig 3: motion cues, rail-rail error",
            "Fig 4: motion cues, attitudes",
            "Fig 5: ship movement, rail-rail error",
        ),
    ):
        ax.set_title(title, fontsize=10)
        ax.legend(fontsize=8)
    axes[0].set(xticks=x, xticklabels=["FB", "G", "MB"], ylabel="rms rail-rail error (ft)")
    axes[1].set(xticks=x, xticklabels=["FB", "G", "MB"], ylabel="rms attitude (deg)")
    axes[2].set(xticks=[0, 1], xticklabels=["OFF", "ON"], ylabel="rms rail-rail error (ft)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report(out: Path, task_path: Path | None = None, progress: bool = True) -> list[Path]:
    from ..data import resolve

    path = Path(task_path or resolve(Path("tasks") / "ah1_hover.toml"))
    # JSBSim's ah1s (2 s of its own) is trimmed beside the designs, on a worker of theirs
    ah1s = executors.Job(_ah1s_job, None, (load_task(path).vehicle_path,), label="JSBSim's ah1s")
    cases, (section,) = design_conditions(path, None, None, None, True, beside=[ah1s])
    fly_conditions(path, cases, REPLICAS)
    written = write_outputs(cases, out)
    with open(out / "hover.md", "a") as f:
        f.write("\n".join(section) + "\n")
    return written


def _ah1s_job(shared, args, report) -> list[str]:
    (seed_vehicle,) = args
    section = ah1s_section(seed_vehicle)
    report(1.0)
    return section
