"""Seed 000 Sec. 4 against its own words: the pipper intensity inferred, the OCM's conventions compared,
the preliminary model variants, every stated effect checked (``simpilot compare f14-study``).

The study never states how strong the pipper disturbance is. Its text fixes it: the indifference threshold
"turned out to be about the same as the predicted elevation SD score" (Sec. 4, Table 4.2). The scores
grow monotonically with the intensity W of the white noise into the reticle filter, so W is the root of
sigma_mu(W) = a (a = 0.57 deg, the elevation error's threshold), and "about the same" (taken as within
`ABOUT_THE_SAME`) gives its range. Every other statement of Sec. 4 is then a check, not an input.

Each row of the report is a variant of the task (``[variants.NAME]`` of tasks/f14_tracking.toml): the
baseline, unit intensity, and each alternative convention some OCM source uses, each with the intensity
its own conventions imply. The effects of Figs 4.1-4.6 are measured the way the text describes them.
"""

from __future__ import annotations

import csv
import functools
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy import optimize

from .. import executors
from ..pilots.ocm.reading import apply_variant, read_parameters
from ..pilots.ocm.solver import OcmParameters, db_to_ratio, optimal_attention, solve
from ..prediction import complete
from ..task import Task, load_task

#: "about the same": within this relative distance (the study rounds its words to a tick mark of 0.57 deg)
ABOUT_THE_SAME = 0.15
#: "the same order of magnitude": a ratio between 1/ORDER and ORDER
ORDER = 10.0
#: "relatively insensitive" / "minimal": a change below this fraction over the range the text names
INSENSITIVE = 0.10
#: an effect the study prints as a number and shows on a figure: at least this fraction
VISIBLE = 0.01
#: "substantial" reduction: at least this fraction
SUBSTANTIAL = 0.30
SCORES = ("mu_error_deg", "lambda_deg", "los_deg", "delta_ep_in", "delta_ap_in")
RATES = ("mu_error_rate_deg_s", "lambda_rate_deg_s")
GROUPS = {"elevation": ("mu_error_deg", "mu_error_rate_deg_s"), "azimuth": ("lambda_deg", "lambda_rate_deg_s")}
#: the rows of the conventions table: (task variant or None for the baseline, what it is, its source)
CONVENTIONS = (
    (None, "baseline: V_y = pi rho sigma_y^2 / N^2, N = erfc(a / (sqrt 2 sigma_y)); V_u = pi rho_m limit^2 (Table 4.1's "
     "limits); error and rate share the indicator's attention; exact delay; T_N = 0.1 s",
     "Kleinman, Baron & Levison 1970; seed 001 eqs 2.5-2.8; seed 000 Table 4.1 and Sec. 4's words on motor noise"),
    ("unit_intensity", "baseline conventions, pipper intensity 1 (1 deg rms: the former default)", "none (a guess)"),
    ("motor_noise_control", "motor noise -60 dB of each control's variance", "seed 001 eq. 2.13"),
    ("motor_noise_commanded", "motor noise -60 dB of the commanded control's variance", "Poopaka 1980 (NASA CR-163593)"),
    ("motor_noise_typical", "motor noise -25 dB of the control variance: seed 001's convention and value",
     "seed 001 eq. 2.13 and its text; Levison's laboratory value"),
    ("attention_per_variable", "each display variable its own share of the indicator's attention (0.25 each)",
     "seed 001 (attention 'the reciprocal of the number of variables')"),
    ("rate_thresholds_off", "no threshold on the error rates (the 0.2 deg/s of Table 4.1 left out)",
     "none (a reading examined: the lambda-dot display is unused at its threshold)"),
)
#: Sec. 4's preliminary formulations: (task variant, description)
PRELIMINARY = (
    ("preliminary_throttle_airspeed", "delta_ep, delta_ap and throttle, airspeed included (45/45/10 attention)"),
    ("preliminary_aileron", "delta_ep, delta_ap, airspeed omitted (Table 4.1's 45/45 attention)"),
    ("preliminary_rudder", "delta_ep, delta_rp, airspeed omitted (Table 4.1's 45/45 attention)"),
)


@dataclass(frozen=True)
class Case:
    """One variant of the task with the OCM parameters of its sub-studies."""

    task: Task
    params: OcmParameters

    @classmethod
    def load(cls, path: Path, variant: str | None) -> "Case":
        task = load_task(path, variant=variant)
        return cls(task, read_parameters(task.pilots.section("ocm"), task.context, dict(task.pilot_variants).get("ocm")))

    def variant_params(self, name: str) -> OcmParameters:
        """The OCM variant `name` applied to this case's own parameters (the motion cues on a row's conventions)."""
        return apply_variant(self.params, self.task.pilots.section("ocm").section("variants").section(name))

    def rms(self, params: OcmParameters | None = None, scale: float = 1.0, names=SCORES) -> dict[str, float]:
        """Predicted RMS of `names` with the disturbance intensity times `scale`."""
        plant = self.task.plant
        s = solve(plant.model, plant.noise_intensity * scale, params or self.params)
        ms = complete(plant, {k: v**2 for k, v in s.output_rms().items()})
        return {n: float(np.sqrt(ms[n])) for n in names}

    @property
    def intensity(self) -> float:
        return self.task.disturbance.intensity

    @property
    def elevation_threshold_deg(self) -> float:
        return next(d.threshold for d in self.params.displays if d.name == "mu_error_deg")


@dataclass(frozen=True)
class Inference:
    """W with sigma_mu(W) = a, and the range where sigma_mu is within ABOUT_THE_SAME of a."""

    intensity: float
    low: float
    high: float
    threshold_deg: float

    @property
    def pipper_rms_deg(self) -> float:
        return float(np.sqrt(self.intensity))  # the reticle filter gives 1 deg rms at unit intensity


def infer_intensity(case: Case, with_range: bool = True) -> Inference:
    """The pipper intensity Sec. 4's words imply for this case's conventions: sigma_mu(W) = a (monotone in W);
    without `with_range`, low = high = W."""
    a = case.elevation_threshold_deg

    def root(target: float) -> float:
        @functools.lru_cache
        def f(log_w):
            return np.log(case.rms(scale=np.exp(log_w) / case.intensity)["mu_error_deg"] / target)

        lo = hi = np.log(case.intensity)  # bracket by doubling away from the file's intensity
        while f(lo) > 0:
            lo -= np.log(2)
        while f(hi) < 0:
            hi += np.log(2)
        return float(np.exp(optimize.brentq(f, lo, hi, xtol=1e-4))) if lo < hi else float(np.exp(lo))

    w = root(a)
    if not with_range:
        return Inference(w, w, w, a)
    return Inference(w, root(a / (1 + ABOUT_THE_SAME)), root(a * (1 + ABOUT_THE_SAME)), a)


def _shares(case: Case) -> dict[str, float]:
    """Each visual display's attention over its group's fraction (1, or 1/2 when attention is per variable)."""
    fractions = case.task.pilots.section("ocm").data["attention"]
    return {d: next(x.attention for x in case.params.displays if x.name == d) / fractions[g]
            for g, names in GROUPS.items() for d in names}


def _with_attention(case: Case, f_elevation: float) -> OcmParameters:
    """Elevation gets f, azimuth 1 - f (each display its share of its group's fraction)."""
    shares = _shares(case)
    group = {d: f_elevation if g == "elevation" else 1 - f_elevation for g, names in GROUPS.items() for d in names}
    return case.params.replace(displays=tuple(replace(d, attention=group[d.name] * shares[d.name])
                                              if d.name in group else d for d in case.params.displays))


def change(new: float, old: float) -> float:
    return new / old - 1.0


def effects(case: Case, base: dict[str, float]) -> dict[str, float]:
    """The six Sec. 4 effects as the text states them (fractions; see `STATEMENTS`), `base` the case's scores."""
    p = case.params
    out = {}
    groups = {g: list(n) for g, n in GROUPS.items()}
    split, best = optimal_attention(case.task.plant.model, case.task.plant.noise_intensity, p, groups, _shares(case))
    best_rms = case.rms(best.params)
    out["attention_optimum_elevation"] = split["elevation"]
    out["attention_baseline_over_optimum"] = change(base["los_deg"], best_rms["los_deg"])
    lo, hi = case.rms(_with_attention(case, 0.3)), case.rms(_with_attention(case, 0.7))
    out["attention_mu_swing"] = abs(change(hi["mu_error_deg"], lo["mu_error_deg"]))
    out["attention_lambda_swing"] = abs(change(hi["lambda_deg"], lo["lambda_deg"]))
    out["attention_los_swing"] = abs(change(hi["los_deg"], lo["los_deg"]))
    rho = p.observation_noise_ratio
    noisy = case.rms(p.replace(observation_noise_ratio=rho * 10 ** 0.6))
    out["observation_plus_6db_los"] = change(noisy["los_deg"], base["los_deg"])
    motor = [case.rms(p.replace(motor_noise_ratio=db_to_ratio(db)))["los_deg"] for db in (-70.0, -60.0, -50.0, -40.0)]
    out["motor_60_to_50_los"] = change(motor[2], motor[1])
    out["motor_70_to_40_los"] = change(max(motor), min(motor))
    delays = [case.rms(p.replace(delay_s=t))["los_deg"] for t in (0.27, 0.37)]
    out["delay_270_to_370_los"] = change(delays[1], delays[0])
    motion = case.variant_params("motion")
    out["motion_improvement_los"] = -change(case.rms(motion)["los_deg"], base["los_deg"])
    noisy_motion = case.rms(motion.replace(observation_noise_ratio=rho * 10 ** 0.6))["los_deg"]
    out["motion_improvement_los_plus_6db"] = -change(noisy_motion, noisy["los_deg"])
    quiet = db_to_ratio(-120.0)
    out["motion_improvement_los_without_motor_noise"] = -change(
        case.rms(motion.replace(motor_noise_ratio=quiet))["los_deg"], case.rms(p.replace(motor_noise_ratio=quiet))["los_deg"])
    fine = case.rms(case.variant_params("visual_resolution"))
    for k, name in (("mu", "mu_error_deg"), ("lambda", "lambda_deg"), ("los", "los_deg")):
        out[f"resolution_{k}_reduction"] = -change(fine[name], base[name])
    out["resolution_mu_over_threshold"] = fine["mu_error_deg"] / 0.05
    return out


@dataclass(frozen=True)
class Statement:
    """A sentence of seed 000 Sec. 4, how simpilot measures it, and the bound its words set."""

    key: str
    quote: str
    where: str
    measure: str                      # what is computed, in words
    value: callable                   # (scores, effects, context) -> float
    holds: callable                   # value -> bool
    bound: str                        # the bound, in words
    input: bool = False               # used to infer the intensity (holds by construction at the inferred W)


STATEMENTS = (
    Statement("threshold_about_elevation_sd",
              "the indifference threshold ... turned out to be about the same as the predicted elevation SD score",
              "Sec. 4, Table 4.2 text", "sigma_mu / 0.57 deg", lambda s, e, c: s["mu_error_deg"] / c["threshold"],
              lambda v: abs(v - 1) <= ABOUT_THE_SAME, f"within {ABOUT_THE_SAME:.0%} of 1", input=True),
    Statement("azimuth_below_threshold",
              "the predicted SD score can be less than the assumed threshold, as was the case for the predicted "
              "azimuth score", "Sec. 4, Table 4.2 text", "sigma_lambda / 0.57 deg",
              lambda s, e, c: s["lambda_deg"] / c["threshold"], lambda v: v < 1, "below 1"),
    Statement("azimuth_same_order",
              "the azimuth error is the same order of magnitude as the elevation error", "Sec. 4, Table 4.2 text",
              "sigma_lambda / sigma_mu", lambda s, e, c: s["lambda_deg"] / s["mu_error_deg"],
              lambda v: 1 / ORDER <= v <= ORDER, f"between 1/{ORDER:g} and {ORDER:g}"),
    Statement("attention_compensates",
              "while the individual error components were sensitive to attention, they tended to vary in a "
              "compensating manner ... the total (vector) LOS error was relatively insensitive", "Sec. 4, Fig 4.1",
              "LOS swing / smaller component swing, elevation attention 0.3 -> 0.7",
              lambda s, e, c: e["attention_los_swing"] / min(e["attention_mu_swing"], e["attention_lambda_swing"]),
              lambda v: v < 1, "below 1"),
    Statement("equal_attention_near_optimum",
              "the baseline assumption of equal attention ... yielded a LOS error score within [withheld] of the "
              "score obtained with optimal allocation", "Sec. 4, Fig 4.1",
              "sigma_LOS(0.5/0.5) / sigma_LOS(cost-optimal split) - 1",
              lambda s, e, c: e["attention_baseline_over_optimum"], lambda v: abs(v) < INSENSITIVE,
              f"below {INSENSITIVE:.0%} (\"within\", a small number)"),
    Statement("observation_noise_sensitive",
              "a 6 dB increase in observation noise ... caused the predicted LOS error score to change by "
              "[withheld]. This sensitivity is greater than that typically predicted for either laboratory "
              "tracking or simulated flight tasks", "Sec. 4, Fig 4.2",
              "LOS change for +6 dB, over the same change in the laboratory K/s task (tasks/lab_ks_tracking.toml)",
              lambda s, e, c: e["observation_plus_6db_los"] / c["lab_plus_6db"], lambda v: v > 1, "above 1"),
    Statement("motor_noise_insensitive",
              "predicted LOS error score is relatively insensitive to motor noise/signal ratio over the range "
              "explored ... (between -50 and -60dB)", "Sec. 4, Fig 4.3", "LOS change, motor noise -60 -> -50 dB",
              lambda s, e, c: e["motor_60_to_50_los"], lambda v: abs(v) < INSENSITIVE, f"below {INSENSITIVE:.0%}"),
    Statement("delay_insensitive",
              "predicted LOS error was relatively insensitive to time delay, varying by [withheld] over the range "
              "explored (270 to 370 msec)", "Sec. 4, Fig 4.4", "LOS change, delay 0.27 -> 0.37 s",
              lambda s, e, c: e["delay_270_to_370_los"], lambda v: abs(v) < 2 * INSENSITIVE,
              f"below {2 * INSENSITIVE:.0%} (a 37 % longer delay)"),
    Statement("motion_minimal",
              "The predicted benefits of non-visual motion cueing are minimal -- [withheld] improvement in LOS "
              "error at high workload (-20dB observation noise)", "Sec. 4, Fig 4.5",
              "LOS improvement with motion cues at -20 dB", lambda s, e, c: e["motion_improvement_los"],
              lambda v: VISIBLE <= v < INSENSITIVE, f"between {VISIBLE:.0%} (printed, and seen in the figure) and "
              f"{INSENSITIVE:.0%}"),
    Statement("motion_fades_with_noise",
              "with this small difference disappearing as observation noise increases", "Sec. 4, Fig 4.5",
              "improvement at -14 dB / improvement at -20 dB",
              lambda s, e, c: e["motion_improvement_los_plus_6db"] / e["motion_improvement_los"],
              lambda v: v < 1, "below 1"),
    Statement("motion_from_motor_noise",
              "The small performance effects shown in Figure 4.5 arise from the inclusion of the motor noise",
              "Sec. 4, Fig 4.5", "motion improvement with the motor noise minus without it (-120 dB)",
              lambda s, e, c: e["motion_improvement_los"] - e["motion_improvement_los_without_motor_noise"],
              lambda v: v >= VISIBLE, f"at least {VISIBLE:.0%} (the effect the figure shows)"),
    Statement("resolution_azimuth_substantial",
              "Figure 4.6 shows a substantial reduction in the predicted azimuth error", "Sec. 4, Fig 4.6",
              "azimuth reduction with 0.05 deg thresholds", lambda s, e, c: e["resolution_lambda_reduction"],
              lambda v: v >= SUBSTANTIAL, f"at least {SUBSTANTIAL:.0%}"),
    Statement("resolution_elevation_less",
              "The elevation error is less directly dependent on the associated threshold", "Sec. 4, Fig 4.6",
              "elevation reduction / azimuth reduction",
              lambda s, e, c: e["resolution_mu_reduction"] / e["resolution_lambda_reduction"],
              lambda v: v < 1, "below 1"),
    Statement("resolution_elevation_above_threshold",
              "the predicted error in Figure 4.6 is [withheld] the assumed threshold (elevation; 'less directly "
              "dependent on the associated threshold')", "Sec. 4, Fig 4.6", "sigma_mu(0.05 deg thresholds) / 0.05 deg",
              lambda s, e, c: e["resolution_mu_over_threshold"], lambda v: v >= 2, "at least 2 (not tied to it)"),
)


@dataclass(frozen=True)
class Row:
    """One variant of the task: its inferred and used intensities, scores, effects and statement values."""

    variant: str | None
    description: str
    source: str
    inference: Inference | None
    intensity: float
    scores: dict[str, float]
    effects: dict[str, float]
    values: dict[str, float]

    @property
    def name(self) -> str:
        return self.variant or "baseline"

    def holds(self, st: Statement) -> bool:
        return bool(st.holds(self.values[st.key]))


def lab_sensitivity(lab_path: Path) -> float:
    """sigma_e change for +6 dB observation noise in the laboratory K/s task (its own parameters)."""
    task = load_task(lab_path)
    p = read_parameters(task.pilots.section("ocm"), task.context)
    plant = task.plant
    rms = [solve(plant.model, plant.noise_intensity, p.replace(observation_noise_ratio=p.observation_noise_ratio * k))
           .output_rms()["error_deg"] for k in (1.0, 10 ** 0.6)]
    return change(rms[1], rms[0])


def evaluate(case: Case, lab_plus_6db: float, variant: str | None, description: str, source: str,
             infer: bool = True) -> Row:
    scores = case.rms()
    fx = effects(case, scores)
    context = {"threshold": case.elevation_threshold_deg, "lab_plus_6db": lab_plus_6db}
    values = {st.key: float(st.value(scores, fx, context)) for st in STATEMENTS}
    inference = infer_intensity(case) if infer else None
    return Row(variant, description, source, inference, case.intensity, scores, fx, values)


def preliminary(path: Path) -> list[tuple[str, str, dict[str, float]]]:
    """Sec. 4's three preliminary formulations: the LOS errors, their rates and delta_ep."""
    out = []
    for variant, description in PRELIMINARY:
        case = Case.load(path, variant)
        names = ("mu_error_deg", "lambda_deg", *RATES, "delta_ep_in")
        out.append((variant, description, case.rms(names=names)))
    return out


def spread(rows: list[tuple[str, str, dict[str, float]]]) -> dict[str, float]:
    """max / min - 1 of each variable across the formulations (the study's 'spread')."""
    return {n: max(r[2][n] for r in rows) / min(r[2][n] for r in rows) - 1 for n in rows[0][2]}


#: Sec. 4 on the preliminary formulations, and the bound its words set on their spread
PRELIMINARY_STATEMENT = ("These model variations resulted in a spread of [withheld] in each of the predicted LOS "
                         "error and error-rate variables and in the delta_ep control variable. We therefore felt "
                         "that predictions of performance trends would not be compromised")
PRELIMINARY_BOUND = INSENSITIVE


@dataclass(frozen=True)
class Study:
    rows: list[Row]
    preliminary: list[tuple[str, str, dict[str, float]]]
    lab_plus_6db: float
    intensity_curve: list[tuple[float, dict[str, float]]]  # baseline scores against W


def _convention_job(path: Path, args: tuple, _report) -> Row:
    lab, variant, description, source = args
    return evaluate(Case.load(path, variant), lab, variant, description, source, infer=variant != "unit_intensity")


def run_study(path: Path, lab_path: Path) -> Study:
    """Every convention evaluated (one batch on the current executor), the preliminary formulations, the intensity
    curve."""
    lab = lab_sensitivity(lab_path)
    jobs = [executors.Job(_convention_job, path, (lab, *convention), 1.0, f"convention {convention[0] or 'baseline'}")
            for convention in CONVENTIONS]
    rows = executors.current().run(jobs, "conventions", unit="conventions")
    base = Case.load(path, None)
    curve = [(w, base.rms(scale=w / base.intensity)) for w in np.geomspace(0.25, 25.0, 13)]
    return Study(rows, preliminary(path), lab, curve)


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def write_outputs(study: Study, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    written = []
    csv_path = out / "f14_study.csv"
    with open(csv_path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["table", "row", "quantity", "value"])
        for r in study.rows:
            w.writerow(["intensity", r.name, "used", _fmt(r.intensity)])
            if r.inference:
                for k in ("intensity", "low", "high"):
                    w.writerow(["intensity", r.name, f"inferred_{k}", _fmt(getattr(r.inference, k))])
            for k, v in (r.scores | r.effects).items():
                w.writerow(["scores" if k in r.scores else "effects", r.name, k, _fmt(v)])
            for st in STATEMENTS:
                w.writerow(["statements", r.name, st.key, _fmt(r.values[st.key])])
                w.writerow(["statements", r.name, f"{st.key}_holds", int(r.holds(st))])
        for variant, _, scores in study.preliminary:
            for k, v in scores.items():
                w.writerow(["preliminary", variant, k, _fmt(v)])
        for k, v in spread(study.preliminary).items():
            w.writerow(["preliminary", "spread", k, _fmt(v)])
    written.append(csv_path)

    base = study.rows[0]
    inf = base.inference
    lines = ["# The F-14 study (seed 000 Sec. 4) against its own words", "",
             "Steady-state OCM predictions of `tasks/f14_tracking.toml` and its variants "
             "(`simpilot predict tasks/f14_tracking.toml --variant NAME`).", "",
             "## The pipper intensity, inferred", "",
             f"Sec. 4: the indifference threshold (a = {inf.threshold_deg:g} deg) \"turned out to be about the same as "
             "the predicted elevation SD score\". sigma_mu grows monotonically with the intensity W of the noise into "
             f"the reticle filter, so W solves sigma_mu(W) = a: **W = {inf.intensity:.3g}** (pipper "
             f"{inf.pipper_rms_deg:.3g} deg rms); \"about the same\" read as within {ABOUT_THE_SAME:.0%} gives "
             f"W in [{inf.low:.3g}, {inf.high:.3g}] (pipper {np.sqrt(inf.low):.3g}-{np.sqrt(inf.high):.3g} deg rms). "
             "Each convention below implies its own W, found the same way.", "",
             "## Conventions", "",
             "| row | what | source | W used | W inferred [range] | " + " | ".join(SCORES) + " |",
             "|---|---|---|---|---|" + "---|" * len(SCORES)]
    for r in study.rows:
        inferred = "-" if r.inference is None else f"{r.inference.intensity:.3g} [{r.inference.low:.3g}, {r.inference.high:.3g}]"
        lines.append(f"| {r.name} | {r.description} | {r.source} | {r.intensity:.3g} | {inferred} | "
                     + " | ".join(f"{r.scores[s]:.4g}" for s in SCORES) + " |")
    lines += ["", "Effects of Sec. 4, as changes relative to each row's own scores (attention_optimum_elevation: the "
              "cost-optimal share of attention to elevation; resolution_mu_over_threshold: a ratio):", "",
              "| effect | " + " | ".join(r.name for r in study.rows) + " |", "|---|" + "---|" * len(study.rows)]
    for k in base.effects:
        lines.append(f"| {k} | " + " | ".join(f"{round(r.effects[k], 3) + 0.0:+.3f}" for r in study.rows) + " |")  # a rounded 0 unsigned
    lines += ["", "## The seed's statements", "",
              f"Measured value, and whether it lies within the bound the words set (the bounds: {ABOUT_THE_SAME:.0%} for "
              f"\"about the same\", a factor {ORDER:g} for an order of magnitude, {INSENSITIVE:.0%} for \"relatively "
              f"insensitive\" and \"minimal\", {SUBSTANTIAL:.0%} for \"substantial\"). A statement marked *input* fixed W "
              "for its row.", "",
              "| statement | seed | measured | bound | " + " | ".join(r.name for r in study.rows) + " |",
              "|---|---|---|---|" + "---|" * len(study.rows)]
    for st in STATEMENTS:
        cells = [f"{r.values[st.key]:.3g} {'yes' if r.holds(st) else '**no**'}" for r in study.rows]
        lines.append(f"| \"{st.quote}\"{' (*input*)' if st.input else ''} | {st.where} | {st.measure} | {st.bound} | "
                     + " | ".join(cells) + " |")
    lines += ["", f"Laboratory reference of Fig 4.2: +6 dB observation noise changes the K/s task's error by "
              f"{study.lab_plus_6db:+.1%}.", "",
              "## The preliminary formulations (Sec. 4)", "",
              "| formulation | " + " | ".join(study.preliminary[0][2]) + " |", "|---|" + "---|" * len(study.preliminary[0][2])]
    for variant, description, scores in study.preliminary:
        lines.append(f"| {variant}: {description} | " + " | ".join(f"{v:.4g}" for v in scores.values()) + " |")
    spreads = spread(study.preliminary)
    lines.append("| spread (max / min - 1) | " + " | ".join(f"{v:.1%}" for v in spreads.values()) + " |")
    wide = [n for n, v in spreads.items() if v >= PRELIMINARY_BOUND]
    lines += ["", f"\"{PRELIMINARY_STATEMENT}\" (Sec. 4): read as every spread below {PRELIMINARY_BOUND:.0%}: "
              + ("holds." if not wide else f"**does not hold** for {', '.join(wide)}.")]
    md = out / "f14_study.md"

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    ws = [w for w, _ in study.intensity_curve]
    for score in ("mu_error_deg", "lambda_deg", "los_deg"):
        ax1.loglog(ws, [s[score] for _, s in study.intensity_curve], label=score)
    ax1.axhline(inf.threshold_deg, color="k", lw=0.8, ls=":", label="threshold 0.57 deg")
    ax1.axvspan(inf.low, inf.high, color="C0", alpha=0.15, label="W: sigma_mu about the threshold")
    ax1.axvline(inf.intensity, color="C0", lw=0.8)
    ax1.set_xlabel("pipper noise intensity W (1 = 1 deg rms pipper)")
    ax1.set_ylabel("predicted SD (deg)")
    ax1.set_title("Inferring the pipper intensity (Table 4.2 text)", fontsize=10)
    ax1.legend(fontsize=7)
    ax1.grid(alpha=0.3, which="both")
    keys = list(base.effects)
    x = np.arange(len(keys))
    for i, r in enumerate(study.rows):
        ax2.bar(x + i * 0.8 / len(study.rows), [r.effects[k] for k in keys], 0.8 / len(study.rows), label=r.name)
    ax2.set_xticks(x + 0.4, keys, rotation=75, fontsize=6)
    ax2.set_yscale("symlog", linthresh=0.05)  # the effects span 1e-4 to 10: small ones stay visible
    ax2.set_ylabel("effect (fraction; symlog)")
    ax2.set_title("Sec. 4 effects per convention", fontsize=10)
    ax2.legend(fontsize=6, ncol=2)
    ax2.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    png = out / "f14_study.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    lines += ["", "![inference and effects](f14_study.png)", ""]
    md.write_text("\n".join(lines) + "\n")
    return written + [png, md]
