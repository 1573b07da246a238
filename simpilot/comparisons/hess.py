"""Hess's switch-averaged describing function against a real switch (seed 003, Table 1).

For each Table 1 case: the frequency-domain model (Eqs 1, 5-7), and `runs_per_case` time-domain
runs of the structural pilot with a randomly flipping switch on the same controlled element,
forced by a sum of sines (harmonics of 2 pi / T_m). Measured: Y_p = U/E at the forcing
frequencies, error-injected remnant Phi_nn_e = Phi_uu |1 + Y_p Y_c|^2 / |Y_p|^2 in the gaps
between them (Eq. 2, Y_p interpolated from the neighbouring harmonics). Reported per case: the
critical gain ratio of the error-rate loop under the reading used and the alternatives, crossover,
phase margin, effective delay, and model-minus-measured magnitude (dB), phase (deg) and remnant
(dB) with 95 % CIs over runs. Writes one Bode figure per case, ``hess.md`` and ``hess.csv``.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from .. import executors
from ..analysis import describing_function, gap_spectrum, interpolate_df
from ..blocks import Stream
from ..disturbances import ShapingFilter, SinesDesign, SumOfSines, design_sines
from ..errors import SimulationError
from ..linear.statespace import StateSpace, realise
from ..loop import Loop
from ..pilots.structural.block import StructuralPilot
from ..pilots.structural.model import (TOPOLOGIES, Y_M_FORMS, HessCase, StructuralAxis, StructuralModel,
                                       rate_loop_critical_ratio)
from ..pilots.structural.prediction import AveragedPrediction, averaged_prediction
from ..pilots.structural.reading import read_cases
from ..plant import DesignPlant, VehicleModel
from ..signals import Derived, Signal, SignalMap
from ..statistics import mean_ci
from ..vehicles import LinearVehicle


@dataclass(frozen=True)
class Experiment:
    """Compensatory tracking of Y_c: e = d - Y_c u, d from a two-pole filter scaled to unit rms and flown
    as a sum of sines (harmonics of 2 pi / T_m), T_m the measurement window."""

    case: HessCase
    dt_s: float
    run_in_s: float
    window_s: float
    vehicle_model: VehicleModel
    filter: ShapingFilter
    sines: SinesDesign
    signals: SignalMap

    @cached_property
    def plant(self) -> DesignPlant:
        return DesignPlant(self.vehicle_model, self.disturbance().design_model(), self.signals, ("u",))

    def disturbance(self) -> SumOfSines:
        return SumOfSines(self.filter, self.sines, self.dt_s)

    def loop(self, pilot) -> Loop:
        vehicle = LinearVehicle(f"Y_c = {self.case.name}", self.vehicle_model, self.dt_s, "seed 003 Table 1")
        return Loop(vehicle, self.disturbance(), pilot, self.signals, self.dt_s)

    def window_ticks(self) -> tuple[int, int]:
        """(first tick of the window, its length in ticks)."""
        return int(round(self.run_in_s / self.dt_s)), int(round(self.window_s / self.dt_s))


def experiment(case: HessCase, exp: dict) -> Experiment:
    a, b = exp["filter_poles_rad_s"]
    scale = np.sqrt(2 * a * b * (a + b))
    filt = StateSpace(np.array([[-a, 0.0], [1.0, -b]]), np.zeros((2, 0)), np.array([[0.0, 1.0]]), np.zeros((1, 0)),
                      np.array([[scale], [0.0]]), (Signal("d1", "1/s"), Signal("d2", "1")), (),
                      (Signal("disturbance", "1"),), (Signal("w", "1"),))
    shaping = ShapingFilter(filt, 1.0, "disturbance")
    el = case.element
    if len(np.trim_zeros(el.den, "f")) > 1:
        Ap, Bp, Cp, Dp = realise(el.gain * el.num, el.den)
    else:
        Ap, Bp, Cp, Dp = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[el.gain * el.num[-1] / el.den[-1]]])
    element = StateSpace(Ap, Bp, Cp, Dp, np.zeros((Ap.shape[0], 0)), tuple(Signal(f"x{i}", "1") for i in range(Ap.shape[0])),
                         (Signal("u", "1"),), (Signal("m", "1"),), ())
    error = Derived(Signal("error", "1", "displayed error e = d - m"), (("disturbance", 1.0), ("m", -1.0)))
    signals = SignalMap(element.outputs, filt.outputs, element.inputs, (error,))
    sines = design_sines(shaping, int(exp["n_sines"]), float(exp["period_s"]), float(exp["band_power_fraction"]))
    return Experiment(case, float(exp["dt_s"]), float(exp["run_in_s"]), float(exp["period_s"]),
                      VehicleModel(element, 1, {}), shaping, sines, signals)


class WindowRecorder:
    """Keeps error and control over the measurement window: `data` (2, n_replicas, n_window)."""

    signals = ("error", "u")

    def __init__(self, start_tick: int, n_window: int):
        self.first_tick, self.n = start_tick, n_window
        self.data = None

    def start(self, stream: Stream) -> None:
        self.data = np.zeros((2, stream.n_replicas, self.n))

    def record(self, k: int, values: np.ndarray) -> None:
        i = k - self.first_tick
        if 0 <= i < self.n:
            self.data[:, :, i] = values.T

    def close(self) -> None:
        """Nothing to release."""


@dataclass(frozen=True)
class CaseResult:
    case: HessCase
    ratios: dict[str, float | None]
    crossover_rad_s: float
    phase_margin_deg: float
    effective_delay_s: float
    omega: np.ndarray  # forcing frequencies
    model_df: np.ndarray
    measured_df: np.ndarray | None  # (runs, n_omega)
    gap_omega: np.ndarray
    model_remnant: np.ndarray
    measured_remnant: np.ndarray | None  # (runs, n_gaps)
    sigma_model: float
    sigma_measured: np.ndarray | None  # per run
    time_in_1: np.ndarray | None  # per run
    remnant_B: float
    running_variance: bool
    failure: str  # why the time-domain runs did not finish ("" when they did)


def table_pilot(ex: Experiment, model: StructuralModel, exp: dict) -> tuple[StructuralPilot, AveragedPrediction]:
    """The case's structural pilot as the experiment flies it (a real switch, the experiment's dwells), and its
    switch-averaged prediction, whose error variance scales the remnant (B >= 1: the running-variance scaling has
    no fixed point, so it is held at the remnant-free A)."""
    case = ex.case
    pred = averaged_prediction(ex.plant, [StructuralAxis(model, case.element, "error", "u")])
    pilot = StructuralPilot(model, case.element, ex.dt_s, "error", "u",
                            dwell_1_s=tuple(exp["dwell_1_s"]), dwell_0_min_s=float(exp["dwell_0_min_s"]),
                            variance_time_constant_s=float(exp["remnant_variance_time_constant_s"])
                            if pred.running[0] else np.inf, initial_error_variance=float(pred.error_variance[0]))
    return pilot, pred


def run_case(case: HessCase, exp: dict, seed: int) -> CaseResult:
    ex = experiment(case, exp)
    model = StructuralModel(case.params)
    s, dt = ex.sines, ex.dt_s
    pilot, pred = table_pilot(ex, model, exp)
    B, running, sigma2 = pred.B[0, 0], bool(pred.running[0]), pred.error_variance[0]
    start, n_win = ex.window_ticks()
    rec = WindowRecorder(start, n_win)
    runs = int(exp["runs_per_case"])
    mg, tau_e = model.margins(case.element)
    ratios = {f"{f}/{t}": rate_loop_critical_ratio(case, StructuralModel(case.params, f, t))
              for f in Y_M_FORMS for t in TOPOLOGIES}
    try:
        result = ex.loop(pilot).run(n_replicas=runs, seed=seed, duration_s=ex.run_in_s + ex.window_s, sinks=(rec,))
    except SimulationError as exc:  # a real switch can destabilise what the averaged model calls stable
        return CaseResult(case, ratios, mg.crossover_rad_s, mg.phase_margin_deg, tau_e, s.omega_rad_s,
                          model.averaged(s.omega_rad_s), None, np.zeros(0), np.zeros(0), None,
                          float(np.sqrt(sigma2)), None, None, B, running, str(exc))
    e, u = rec.data
    Y = describing_function(u, e, s.harmonics)
    gaps, Puu = gap_spectrum(u, dt, s.harmonics)
    yc = case.element(1j * gaps)
    Yg = np.array([interpolate_df(s.omega_rad_s, y, gaps) for y in Y])
    # error-injected remnant normalised by each run's error variance (as the seed plots it)
    rem = Puu * np.abs(1 + Yg * yc) ** 2 / np.abs(Yg) ** 2 / e.var(axis=1, keepdims=True)
    return CaseResult(case, ratios, mg.crossover_rad_s, mg.phase_margin_deg, tau_e, s.omega_rad_s,
                      model.averaged(s.omega_rad_s), Y, gaps, model.error_remnant(gaps, case.element, 1.0),
                      rem, float(np.sqrt(sigma2)), e.std(axis=1), pilot.time_in_1 / result.n_ticks, B, running, "")


def _case_job(exp: dict, args: tuple, _report) -> CaseResult:
    case, seed = args
    return run_case(case, exp, seed)


def run_cases(cases: list[HessCase], exp: dict, seed: int = 0) -> list[CaseResult]:
    """Every case (case i with seed + i), as one batch on the current executor."""
    jobs = [executors.Job(_case_job, exp, (c, seed + i), 1.0, f"case {c.name}") for i, c in enumerate(cases)]
    return executors.current().run(jobs, "Hess cases", unit="cases")


def run_all(path: Path, seed: int = 0) -> list[CaseResult]:
    cases, exp = read_cases(path)
    return run_cases(cases, exp, seed)


def _ci(values: np.ndarray) -> tuple[float, float]:
    est = mean_ci(values)
    return est.mean, est.half_width


def write_outputs(results: list[CaseResult], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    written = []
    rows = []
    md = ["# Hess structural model: switch-averaged describing function vs a real switch", "",
          "Reading of Fig. 1 used: Y_m = K2 s / (s + 1/T2)^k with T2 = T1, Y_f and Y_m both fed back from u_delta. "
          "Critical ratio = critical K_edot of the switch-1 (error-rate) loop / Table 1 K_edot "
          "('none': no gain stabilises that loop). Differences are measured minus model, averaged over the "
          "forcing (or gap) frequencies, mean and 95 % CI over runs. Remnant: error-injected, normalised by "
          "sigma_ed^2. B: remnant part of sigma_ed^2 = A + B sigma_ed^2; with B >= 1 the time-domain remnant "
          "is scaled by the remnant-free A instead of the running variance.", "",
          "| case | K | P1 | time in 1 | ratio (used) | alternatives | w_c rad/s | PM deg | tau_e s | B | sigma_ed model | sigma_ed measured | mean dB diff [CI] | mean phase diff deg [CI] | mean remnant dB diff [CI] |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        ratio = r.ratios["rate/parallel"]
        fmt = lambda v: "none" if v is None else f"{v:.3f}"  # noqa: E731
        alts = ", ".join(f"{k}: {fmt(v)}" for k, v in r.ratios.items() if k != "rate/parallel")
        time_in_1 = "-" if r.failure else f"{r.time_in_1.mean():.3f}"
        head = (f"| {r.case.name} | {r.case.element.gain:.3g} | {r.case.params.P1:g} | {time_in_1} | {fmt(ratio)} | "
                f"{alts} | {r.crossover_rad_s:.2f} | {r.phase_margin_deg:.1f} | {r.effective_delay_s:.3f} | "
                f"{r.remnant_B:.3g}{'' if r.running_variance else ' (fixed)'} | {r.sigma_model:.3f} | ")
        if r.failure:
            md.append(head + f"real switch: {r.failure} | - | - | - |")
            continue
        d_db = 20 * np.log10(np.abs(r.measured_df / r.model_df))
        d_ph = np.degrees(np.angle(r.measured_df / r.model_df))
        d_rem = 10 * np.log10(r.measured_remnant / r.model_remnant)
        db_m, db_h = _ci(d_db.mean(axis=1))
        ph_m, ph_h = _ci(d_ph.mean(axis=1))
        rm_m, rm_h = _ci(d_rem.mean(axis=1))
        md.append(head + f"{r.sigma_measured.mean():.3f} | {db_m:+.2f} [±{db_h:.2f}] | "
                  f"{ph_m:+.1f} [±{ph_h:.1f}] | {rm_m:+.2f} [±{rm_h:.2f}] |")
        for i, w in enumerate(r.omega):
            m1, h1 = _ci(d_db[:, i])
            m2, h2 = _ci(d_ph[:, i])
            rows.append([r.case.name, "describing_function", f"{w:.5g}", f"{20 * np.log10(abs(r.model_df[i])):.4g}",
                         f"{np.degrees(np.angle(r.model_df[i])):.4g}", f"{m1:.4g}", f"{h1:.4g}", f"{m2:.4g}", f"{h2:.4g}"])
        for i, w in enumerate(r.gap_omega):
            m1, h1 = _ci(d_rem[:, i])
            rows.append([r.case.name, "remnant_error_injected", f"{w:.5g}", f"{10 * np.log10(r.model_remnant[i]):.4g}",
                         "", f"{m1:.4g}", f"{h1:.4g}", "", ""])
        fig, ax = plt.subplots(3, 1, figsize=(6.4, 8.0), sharex=True)
        wf = np.logspace(np.log10(r.omega[0] * 0.7), np.log10(r.omega[-1] * 1.4), 400)
        model = StructuralModel(r.case.params)
        for label, y, style in (("averaged (Eqs 6-7)", model.averaged(wf), "-"),
                                ("switch 0", model.pilot(1j * wf, 0), ":"), ("switch 1", model.pilot(1j * wf, 1), "--")):
            ax[0].semilogx(wf, 20 * np.log10(np.abs(y)), style, label=label)
            ax[1].semilogx(wf, np.degrees(np.unwrap(np.angle(y))), style)
        # measured = model + difference, the phase difference wrapped (so runs unwrap alike)
        meas_db = 20 * np.log10(np.abs(r.model_df))[None, :] + d_db
        meas_ph = np.degrees(np.unwrap(np.angle(r.model_df)))[None, :] + d_ph
        ax[0].errorbar(r.omega, meas_db.mean(0), yerr=[_ci(c)[1] for c in meas_db.T], fmt="ko", ms=3, label="real switch (mean, 95% CI)")
        ax[1].errorbar(r.omega, meas_ph.mean(0), yerr=[_ci(c)[1] for c in meas_ph.T], fmt="ko", ms=3)
        rem_db = 10 * np.log10(r.measured_remnant)
        ax[2].semilogx(r.gap_omega, 10 * np.log10(r.model_remnant), "-", label="model Eq. 5")
        ax[2].errorbar(r.gap_omega, rem_db.mean(0), yerr=[_ci(c)[1] for c in rem_db.T], fmt="ko", ms=3, label="real switch")
        ax[0].set_ylabel("|Y_p| dB")
        ax[1].set_ylabel("phase deg")
        ax[2].set_ylabel("Phi_nn_e / sigma_ed^2 dB")
        ax[2].set_xlabel("omega (rad/s)")
        ax[0].set_title(f"Y_c = {r.case.name} (P1 = {r.case.params.P1:g})", fontsize=10)
        ax[0].legend(fontsize=7)
        ax[2].legend(fontsize=7)
        for a in ax:
            a.grid(alpha=0.3, which="both")
        fig.tight_layout()
        png = out / f"hess_{re.sub(r'[^A-Za-z0-9]+', '_', r.case.name).strip('_')}.png"
        fig.savefig(png, dpi=100)
        plt.close(fig)
        written.append(png)
    csv_path = out / "hess.csv"
    with open(csv_path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["case", "quantity", "omega_rad_s", "model_dB", "model_phase_deg",
                    "measured_minus_model_dB", "ci95_dB", "measured_minus_model_deg", "ci95_deg"])
        w.writerows(rows)
    written.append(csv_path)
    (out / "hess.md").write_text("\n".join(md) + "\n")
    written.append(out / "hess.md")
    return written
