"""Time delay in the pilot-vehicle loop, and the predictive display (seed 002, "influence of time delay on
pilot-aircraft (UAV) system characteristics": more lead, more error, a higher resonant peak, PIO tendency
from about 0.3 s; "suppression of time delay by use of predictive display").

The task (default: the K/s laboratory task) is flown with its vehicle's transport delay swept from 0 to
1.5 s (`task.vehicle_delay_s`), by the OCM, the structural pilot and the crossover pilot (adapted by
McRuer's rules), with three displays: the plain error; the model-based predictor (variant ``predictor``:
the output predicted over the delay by the vehicle's linear model); and the lead form (variant
``lead_predictor``: x + T_pr x'), T_pr chosen per pilot and delay to minimise that pilot's predicted
sigma_e (seed 002: "selection of pilot and pilot-vehicle system characteristics ... for each T_pr; definition
of min sigma_e -> T_pr"), over T_pr / tau in LEAD_GRID (to tau / 4; to tau / 2 for the structural pilot, whose
design takes up to 20 s at the longer delays, STRUCTURAL_LEAD_GRID).

Per case: the pilot's predicted sigma_e (its own model, continuous) beside the Monte Carlo (RMS over the
window, 95 % CI over replicas), and from `handling.assessment` the loop's crossover, resonant peak Gamma,
compensation delta-phi at the closed-loop bandwidth, MAI's delta-phi and the predicted PR; per display and
delay the displayed element's phase delay and Gibson phase rate. PIO onset per display: the first delay at
which the element's phase delay exceeds the PIO limit (`handling/criteria.toml`), its phase rate exceeds
Gibson's, or a pilot's Neal-Smith point (its compensation, Gamma) falls beyond Level 2.
Writes ``delay.md``, ``delay.csv`` and ``delay.png``.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import executors
from ..errors import NumericalError, SimpilotError
from ..handling.assessment import OMEGA, PilotAxis, VehicleAxis, optional, pilot_axis, vehicle_axis
from ..handling.axis import axis_response
from ..handling.ratings import criteria
from ..montecarlo import Plan, plan, report as mc_report
from ..runner import chunk_jobs, concatenate
from ..task import load_task

DELAYS_S = (0.0, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5)
#: display -> the task variant that makes it (None: the task itself)
DISPLAYS = {"plain": None, "predictor": "predictor", "lead": "lead_predictor"}
PILOTS = ("ocm", "structural", "crossover")
REPLICAS, CHUNKS, SEED = 40, 2, 0
#: the error whose sigma is reported (the true error, whatever the display shows)
ERROR = "error_deg"


@dataclass
class Case:
    display: str
    delay_s: float
    pilot: str
    lead_s: float | None = None
    plan: Plan | None = None
    loop: PilotAxis | None = None
    element: VehicleAxis | None = None
    failure: str = ""
    mc: tuple[float, float, float] | None = None  # (rms, low, high)
    extra: dict = field(default_factory=dict)

    @property
    def sigma(self) -> float | None:
        return None if self.plan is None or self.plan.prediction is None else self.plan.prediction.rms(ERROR)


def _task(path: Path, display: str, delay: float, lead_s: float | None, run_in_s: float | None, window_s: float | None):
    overrides = {"task.vehicle_delay_s": delay}
    if lead_s is not None:
        overrides["task.prediction_lead_s"] = lead_s
    if window_s is not None:
        overrides["task.measurement_s"] = window_s
    if run_in_s is not None:
        overrides["task.run_in_s"] = run_in_s
    return load_task(path, "filtered_noise", DISPLAYS[display], overrides)


#: the lead form's T_pr / tau tried for each pilot and delay
LEAD_GRID = (0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5)
STRUCTURAL_LEAD_GRID = (0.0, 0.5, 1.0, 1.5)


def optimal_lead_s(path: Path, delay: float, pilot: str) -> float:
    """The T_pr of the pilot's grid x delay that minimises its predicted sigma_e (a design that fails counts as
    infinite); NumericalError when none designs."""
    best, best_sigma = None, np.inf
    grid = STRUCTURAL_LEAD_GRID if pilot == "structural" else LEAD_GRID
    for k in grid:
        try:
            t = _task(path, "lead", delay, k * delay, None, None)
            sigma = t.make_pilot(pilot).predict(t.plant).rms(ERROR)
        except SimpilotError:
            continue
        if sigma < best_sigma:
            best, best_sigma = k * delay, sigma
    if best is None:
        raise NumericalError(f"no lead-form display T_pr in {[k * delay for k in grid]} s gives a {pilot} design")
    return float(best)


def design_case(shared, args, report) -> Case:
    """One (display, delay, pilot): the pilot, its Monte Carlo plan and its loop's criteria."""
    path, display, delay, pilot, run_in_s, window_s = args
    case = Case(display, delay, pilot)
    try:
        if display == "lead":
            case.lead_s = optimal_lead_s(path, delay, pilot)
        task = _task(path, display, delay, case.lead_s, run_in_s, window_s)
        case.plan = plan(task, pilot)
        spec = task.handling[0]
        p = case.plan.pilot
        resp = axis_response(task.plant, p.displays, p.describing_function, spec, OMEGA)
        case.loop = pilot_axis(pilot, resp, spec, case.plan.prediction)
        case.element = vehicle_axis(task.plant, spec, resp.sign)
    except SimpilotError as exc:
        case.failure = str(exc)
    report(1.0)
    return case


def run_sweep(path: Path, delays=DELAYS_S, pilots=PILOTS, displays=tuple(DISPLAYS), replicas: int = REPLICAS,
              run_in_s: float | None = None, window_s: float | None = None) -> list[Case]:
    """Every case designed (one batch), then every case's Monte Carlo (one batch) on the current executor."""
    ex = executors.current()
    keys = [(d, tau, p) for d in displays for tau in delays for p in pilots if d == "plain" or tau > 0]
    # the costliest first (the structural pilot's design grows with the delay; the lead form designs it 4 times),
    # so that the pool's last jobs are short
    order = sorted(range(len(keys)), key=lambda i: (keys[i][2] != "structural", keys[i][0] != "lead", -keys[i][1]))
    jobs = [executors.Job(design_case, None, (path, *keys[i], run_in_s, window_s), label="{}, {:g} s, {}".format(*keys[i]))
            for i in order]
    designed = ex.run(jobs, "designs", unit="designs")
    cases = [designed[order.index(i)] for i in range(len(keys))]
    flown = [c for c in cases if c.plan is not None]
    mc_jobs, owners = [], []
    for c in flown:
        js = chunk_jobs(c.plan.task, c.plan.pilot, replicas, SEED, c.plan.duration_s, CHUNKS, together=CHUNKS)
        mc_jobs += js
        owners += [c] * len(js)
    parts = ex.run(mc_jobs, "Monte Carlo")
    for c in flown:
        mine = [r for r, o in zip(parts, owners) if o is c]
        scores = concatenate(mine)
        check = next(k for k in mc_report(c.plan, scores, 0.0, CHUNKS).checks if k.name == ERROR)
        c.mc = (check.mc, check.mc_low, check.mc_high)
    return cases


def pio_onsets(cases: list[Case]) -> dict[str, dict[str, float | None]]:
    """Per display: the first delay each PIO indicator flags (None: none in the sweep)."""
    c = criteria()
    out: dict[str, dict[str, float | None]] = {}
    for display in dict.fromkeys(x.display for x in cases):
        mine = sorted((x for x in cases if x.display == display), key=lambda x: x.delay_s)
        flags: dict[str, float | None] = {"phase delay": None, "Gibson phase rate": None}
        for x in mine:
            o = x.element.open if x.element is not None else None
            if o is not None and flags["phase delay"] is None and c.bandwidth_pio(o.phase_delay_s):
                flags["phase delay"] = x.delay_s
            if o is not None and flags["Gibson phase rate"] is None and c.gibson_pio(o.phase_rate_deg_hz):
                flags["Gibson phase rate"] = x.delay_s
        for pilot in dict.fromkeys(x.pilot for x in mine):
            key = f"Neal-Smith Level 3, {pilot}"
            flags[key] = next((x.delay_s for x in mine if x.pilot == pilot and x.loop is not None and x.loop.closed
                               and x.loop.compensation_deg is not None
                               and c.neal_smith_level(x.loop.compensation_deg, x.loop.closed.resonant_peak_db) == 3),
                              None)
        out[display] = flags
    return out


COLUMNS = ("display", "delay_s", "pilot", "T_pr_s", "sigma_e_predicted", "sigma_e_mc", "mc_low", "mc_high",
           "crossover_rad_s", "phase_margin_deg", "resonant_peak_db", "compensation_deg", "mai_delta_phi_deg",
           "pr", "element_phase_delay_s", "element_phase_rate_deg_hz", "failure")


def rows(cases: list[Case]) -> list[list]:
    out = []
    for x in cases:
        lp, el = x.loop, x.element
        o = el.open if el is not None else None
        out.append([x.display, x.delay_s, x.pilot, x.lead_s, x.sigma, *(x.mc or (None,) * 3),
                    lp and lp.crossover_rad_s, lp and lp.phase_margin_deg, lp and lp.closed and lp.closed.resonant_peak_db,
                    lp and lp.compensation_deg, lp and lp.delta_phi_deg, lp and lp.pr,
                    o and o.phase_delay_s, o and o.phase_rate_deg_hz, x.failure])
    return out


def write_outputs(cases: list[Case], out: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    table = rows(cases)
    with open(out / "delay.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        w.writerows([[("" if v is None else repr(v) if isinstance(v, float) else v) for v in r] for r in table])
    onsets = pio_onsets(cases)
    md = ["# Time delay and the predictive display (seed 002)", "",
          "sigma_e: the true error's RMS (deg); predicted by the pilot's own model, Monte Carlo with its 95 % CI. "
          "Gamma: closed-loop resonant peak; delta-phi: the pilot's compensation at the closed-loop bandwidth "
          "(Neal-Smith convention, lead positive); PR: the MAI formula's prediction (structural and OCM); "
          "tau_p and phase rate: the displayed element's (undefined where its phase never reaches -180 deg).", "",
          "| display | delay s | pilot | T_pr s | sigma_e predicted | sigma_e MC [95 % CI] | crossover rad/s | Gamma dB "
          "| delta-phi deg | PR | tau_p s | phase rate deg/Hz |", "|" + "---|" * 12]
    for r in table:
        d = dict(zip(COLUMNS, r))
        mc = "-" if d["sigma_e_mc"] is None else f"{d['sigma_e_mc']:.3g} [{d['mc_low']:.3g}, {d['mc_high']:.3g}]"
        if d["failure"]:
            md.append(f"| {d['display']} | {d['delay_s']:g} | {d['pilot']} | {optional(d['T_pr_s'])} | no design: "
                      f"{d['failure']} | | | | | | | |")
            continue
        md.append(f"| {d['display']} | {d['delay_s']:g} | {d['pilot']} | {optional(d['T_pr_s'])} | {optional(d['sigma_e_predicted'])} "
                  f"| {mc} | {optional(d['crossover_rad_s'])} | {optional(d['resonant_peak_db'])} | {optional(d['compensation_deg'])} "
                  f"| {optional(d['pr'], '{:.2f}')} | {optional(d['element_phase_delay_s'])} | {optional(d['element_phase_rate_deg_hz'])} |")
    md += ["", "## PIO onset: the first delay each indicator flags", "", "| display | indicator | delay s |", "|---|---|---|"]
    for display, flags in onsets.items():
        md += [f"| {display} | {k} | {optional(v, '{:g}')} |" for k, v in flags.items()]
    (out / "delay.md").write_text("\n".join(md) + "\n")
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    styles = {"plain": "-", "predictor": "--", "lead": ":"}
    for pilot, colour in zip(PILOTS, ("C0", "C1", "C2")):
        for display, ls in styles.items():
            mine = [x for x in cases if x.pilot == pilot and x.display in (display, "plain" if display != "plain" else "")
                    and (x.display == display or x.delay_s == 0) and x.plan is not None]
            if not mine:
                continue
            mine.sort(key=lambda x: x.delay_s)
            tau = [x.delay_s for x in mine]
            axes[0].plot(tau, [x.sigma for x in mine], ls, color=colour, label=f"{pilot}, {display}")
            axes[0].errorbar(tau, [x.mc[0] for x in mine], yerr=[[x.mc[0] - x.mc[1] for x in mine],
                                                                 [x.mc[2] - x.mc[0] for x in mine]],
                             fmt="o", color=colour, ms=3, capsize=2)
            axes[1].plot(tau, [x.loop.closed.resonant_peak_db if x.loop and x.loop.closed else np.nan for x in mine],
                         ls, color=colour, marker=".")
    axes[0].set(xlabel="vehicle delay (s)", ylabel="sigma_e (deg): lines predicted, dots Monte Carlo", title="tracking error")
    axes[1].set(xlabel="vehicle delay (s)", ylabel="closed-loop resonant peak (dB)", title="resonant peak Gamma")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "delay.png", dpi=110)
    plt.close(fig)
    return [out / "delay.md", out / "delay.csv", out / "delay.png"]


def report(out: Path, task_path: Path | None = None, progress: bool = True) -> list[Path]:
    from ..data import resolve

    return write_outputs(run_sweep(Path(task_path or resolve(Path("tasks") / "lab_ks_tracking.toml"))), out)
