"""Hess (seed 003) against its own statements: each claim the Discussion makes of the model, measured.

Every statement is computed from the switch-averaged frequency-domain model (Eqs 1, 5-7; "model")
and, where it is about a measured quantity, from the time-domain runs with a real random switch of
`simpilot compare hess` (`hess.run_case`; "real switch", mean and 95 % CI over runs). Remnant
shapes are judged on Phi_nn_e / sigma_ed^2 in dB against the three shapes the seed contrasts:
flat, Pew's 0.04 w^-0.8 and a first-order process A / (1 + (w / w_b)^2). Writes
``hess_statements.md`` (statement | seed reference | test | measured | holds | cause) and
``hess_statements.csv``.
"""

from __future__ import annotations

import csv
import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..analysis import loop_margins
from ..data import resolve
from ..pilots.structural.model import HessCase, StructuralModel, critical_gains
from ..pilots.structural.reading import read_cases
from ..statistics import mean_ci
from .hess import CaseResult, run_cases

#: Pew's remnant exponent, Phi_nn_e / sigma_ed^2 = 0.04 w^-0.8 (seed 003, Discussion, Y_c = K/s)
PEW_EXPONENT = -0.8
PEW_LEVEL_DB = 10 * np.log10(0.04)
#: a log-log remnant slope |n| <= 0.4 is nearer flat (0) than Pew's rise (-0.8): the seed's own contrast
FLAT_LIMIT = abs(PEW_EXPONENT) / 2
#: apparent lead: |Y_p| rising >= 10 dB/decade near crossover, halfway from a gain (0) to a first-order lead (+20)
LEAD_LIMIT_DB_DEC = 10.0
#: "low frequency" for phase and remnant: up to 1 rad/s (the seed gives no edge; below w_c / 4 in every case)
LOW_BAND_TOP = 1.0
REAL_RULE = "; real switch: holds if the whole 95 % CI of the mean over runs does"
#: the single-factor share of a change that makes a factor "responsible" for it: a majority
MAJORITY = 0.5


@dataclass(frozen=True)
class Statement:
    """One claim of seed 003 and what simpilot measures of it."""

    key: str        # short id
    statement: str  # quoted or paraphrased from seed 003
    where: str      # where it is in the seed
    source: str     # "model" (switch averaged, Eqs 1, 5-7) or "real switch" (time-domain runs)
    test: str       # what is measured and the threshold that decides `holds`, with its reason
    measured: str
    holds: bool
    cause: str = ""  # why it does not hold ("" when it does)


# --- measures ----------------------------------------------------------------------------------------
def loglog_slope(omega: np.ndarray, db: np.ndarray) -> float:
    """n of Phi ~ w^n: least-squares slope of dB / 10 against log10 w (last axis)."""
    x = np.log10(omega)
    x = x - x.mean()
    return np.sum((db - db.mean(axis=-1, keepdims=True)) / 10 * x, axis=-1) / np.sum(x * x)


def db_per_decade(omega: np.ndarray, db: np.ndarray) -> float:
    """Least-squares slope of a dB curve against log10 w (dB/decade)."""
    return 10 * loglog_slope(omega, db)


def shape_errors(omega: np.ndarray, db: np.ndarray) -> dict[str, float]:
    """Residual standard error (dB, sqrt(SSR / (n - p))) of the best flat (p = 1), Pew w^-0.8 (p = 1,
    level free) and first-order 10 log10 A - 10 log10(1 + (w / w_b)^2) (p = 2) fits."""
    n = len(omega)
    out = {}
    for name, shape in (("flat", np.zeros_like(omega)), ("pew", 10 * PEW_EXPONENT * np.log10(omega))):
        r = db - shape
        out[name] = float(np.sqrt(np.sum((r - r.mean()) ** 2) / (n - 1)))
    wb = np.logspace(-2, 3, 1001)[:, None]
    r = db[None, :] + 10 * np.log10(1 + (omega[None, :] / wb) ** 2)
    ssr = np.sum((r - r.mean(axis=1, keepdims=True)) ** 2, axis=1)
    out["first-order"] = float(np.sqrt(ssr.min() / max(n - 2, 1)))
    out["w_b"] = float(wb[np.argmin(ssr), 0])
    out["pew_level_db"] = float(np.mean(db - 10 * PEW_EXPONENT * np.log10(omega)))  # at w = 1 rad/s
    return out


def _ci_text(values: np.ndarray, fmt: str = "{:+.2f}") -> tuple[float, float, str]:
    est = mean_ci(np.asarray(values, float))
    return est.mean, est.half_width, f"{fmt.format(est.mean)} [±{est.half_width:.2f}]"


def _decide(values: np.ndarray, lo: float = -np.inf, hi: float = np.inf, fmt: str = "{:+.2f}") -> tuple[bool, str, str]:
    """Real-switch rows: holds if the whole 95 % CI of the mean over runs lies in [lo, hi]. Returns
    (holds, "mean [±h]", cause): the cause is set when the CI meets [lo, hi] without lying in it (undecided
    at this run count); a CI wholly outside is a plain failure, explained by the caller."""
    m, h, txt = _ci_text(values, fmt)
    ok = lo <= m - h and m + h <= hi
    undecided = not ok and m + h >= lo and m - h <= hi
    cause = f"undecided at {len(values)} runs: the 95 % CI [{m - h:.3g}, {m + h:.3g}] crosses the threshold" if undecided else ""
    return ok, txt, cause


def _grid(lo: float, hi: float) -> np.ndarray:
    return np.logspace(np.log10(lo), np.log10(hi), 200)


def _remnant_db(model: StructuralModel, case: HessCase, omega: np.ndarray) -> np.ndarray:
    return 10 * np.log10(model.error_remnant(omega, case.element, 1.0))


def _measured_remnant_db(r: CaseResult) -> np.ndarray:
    return 10 * np.log10(r.measured_remnant)


def _measured_phase_deg(r: CaseResult) -> np.ndarray:
    """(runs, n_omega) phase of the measured Y_p, unwrapped like the model's (measured / model wrapped)."""
    return np.degrees(np.unwrap(np.angle(r.model_df)))[None, :] + np.degrees(np.angle(r.measured_df / r.model_df))


def measured_margins(r: CaseResult) -> tuple[np.ndarray, np.ndarray]:
    """Per run: crossover (rad/s) and phase margin (deg) of the measured Y_p Y_c at the forcing frequencies up to
    w_n, the last 0 dB crossing (at the lowest sines the measurement is remnant-dominated and may dip below 0 dB)."""
    sel = r.omega <= r.case.params.omega_n_rad_s
    L = r.measured_df[:, sel] * r.case.element(1j * r.omega[sel])[None, :]
    m = [loop_margins(r.omega[sel], row, crossing="last") for row in L]
    return np.array([x.crossover_rad_s for x in m]), np.array([x.phase_margin_deg for x in m])


class _Bandwidth(StructuralModel):
    """The model with 1/T_3 imposed (a diagnostic of the overdamped Y_c = K inner loop)."""

    def __init__(self, p, bandwidth: float):
        super().__init__(p)
        self._b = bandwidth

    def neuromuscular_frequency(self) -> float:
        return self._b


# --- remnant shapes ---------------------------------------------------------------------------------
def _remnant_statements(by: dict[str, CaseResult]) -> list[Statement]:
    out = []
    flat_test = (f"log-log slope n of Phi_nn_e (Phi ~ w^n) over {{band}}; holds if |n| <= {FLAT_LIMIT:g}: nearer flat "
                 f"than Pew's w^-0.8, the shape the seed contrasts it with (K/s)")
    k = by.get("K")
    if k is not None:
        p = k.case.params
        w = _grid(k.omega[0], p.omega_n_rad_s)
        model = StructuralModel(p)
        db = _remnant_db(model, k.case, w)
        n = float(loglog_slope(w, db))
        cause = ""
        if abs(n) > FLAT_LIMIT:
            roots = np.sort(np.abs(np.roots(model.inner_tf()[1]).real))
            slow = _Bandwidth(p, float(roots[-2]))
            n_alt = float(loglog_slope(w, _remnant_db(slow, k.case, w)))
            cause = (f"Eq. 5 multiplies the flat output remnant by |1 + Y_p Y_c|^2 / |Y_p|^2, which rises as the pilot's "
                     f"first-order lag falls off; the remnant filter's 1/T_3 = {model.neuromuscular_frequency():.2f} rad/s "
                     f"(overdamped inner loop, roots {', '.join(f'{-x:.3g}' for x in roots)}: simpilot takes sqrt(r1 r2) of the "
                     f"two fastest) is far above that lag. With 1/T_3 = the lag root {roots[-2]:.2f} rad/s instead the slope "
                     f"would be n = {n_alt:+.2f}: the seed's 'undamped natural frequency of the closed-loop neuromuscular "
                     f"roots' is ambiguous for real roots, and the flat spectrum suggests Hess's roots were not these")
        out.append(Statement("K flat", "Y_c = K: 'The model and experimental injected remnant spectra are quite flat in "
                             "the frequency range of interest.'", "Discussion, Y_c = K (Fig. 2)", "model",
                             flat_test.format(band=f"{w[0]:.2f}-{w[-1]:g} rad/s (lowest forcing frequency to w_n)"),
                             f"n = {n:+.2f}; spread {db.max() - db.min():.1f} dB", abs(n) <= FLAT_LIMIT, cause))
        if k.measured_remnant is not None:
            sel = k.gap_omega <= p.omega_n_rad_s
            ns = loglog_slope(k.gap_omega[sel], _measured_remnant_db(k)[:, sel])
            ok, txt, cause = _decide(ns, -FLAT_LIMIT, FLAT_LIMIT)
            est = mean_ci(ns)
            n_model = float(loglog_slope(k.gap_omega[sel], 10 * np.log10(k.model_remnant[sel])))
            within = abs(n_model - est.mean) <= est.half_width
            out.append(Statement("K flat", "Y_c = K: remnant 'quite flat'", "Discussion, Y_c = K (Fig. 2)", "real switch",
                                 flat_test.format(band=f"the {sel.sum()} gaps {k.gap_omega[sel][0]:.2f}-"
                                                  f"{k.gap_omega[sel][-1]:.2f} rad/s") + REAL_RULE,
                                 f"n = {txt} ({len(ns)} runs); model at the same gaps n = {n_model:+.2f}", ok,
                                 cause or ("" if ok else "as the model (row above): the measured remnant follows the "
                                           "model's rise" + (" within the CI" if within else
                                                             f", though not within the CI ({n_model - est.mean:+.2f})"))))
    ks = by.get("K/s")
    if ks is not None:
        p = ks.case.params
        model = StructuralModel(p)
        wc = model.margins(ks.case.element)[0].crossover_rad_s
        w = _grid(ks.omega[0], wc)
        n = float(loglog_slope(w, _remnant_db(model, ks.case, w)))
        rise_test = (f"log-log slope n below crossover ({{band}}); holds if n <= -{FLAT_LIMIT:g}: a rise nearer Pew's "
                     f"w^-0.8 than flat")
        out.append(Statement("K/s rise", "Y_c = K/s: 'the model is indicating a low-frequency rise in remnant power', "
                             "like Pew's 0.04 w^-0.8", "Discussion, Y_c = K/s (Fig. 3)", "model",
                             rise_test.format(band=f"{w[0]:.2f}-{wc:.2f} rad/s"), f"n = {n:+.2f} (Pew -0.8)",
                             n <= -FLAT_LIMIT, "" if n <= -FLAT_LIMIT else f"the model's remnant slope below crossover is {n:+.2f}"))
        w_all = _grid(ks.omega[0], p.omega_n_rad_s)
        e = shape_errors(w_all, _remnant_db(model, ks.case, w_all))
        ok = e["pew"] < e["first-order"]
        shape_test = ("residual standard error (dB) of the best Pew w^-0.8 (level free) and first-order (level, break "
                      "free) fits over {band}; holds if ")
        out.append(Statement("K/s Pew", "Y_c = K/s: 'rather than resembling the first-order process suggested by Levison "
                             "et al., the remnant looks more like that offered by Pew'", "Discussion, Y_c = K/s (Fig. 3)",
                             "model", shape_test.format(band=f"{w_all[0]:.2f}-{w_all[-1]:g} rad/s") + "Pew's is smaller",
                             f"Pew {e['pew']:.2f} dB (level {e['pew_level_db']:+.1f} dB at 1 rad/s; Pew's "
                             f"{PEW_LEVEL_DB:+.1f}), first-order {e['first-order']:.2f} dB (w_b {e['w_b']:.2g}), "
                             f"flat {e['flat']:.2f} dB", ok,
                             "" if ok else "a first-order shape fits the model's spectrum better than a power law"))
        if ks.measured_remnant is not None:
            db = _measured_remnant_db(ks)
            sel = ks.gap_omega <= wc
            ok, txt, cause = _decide(loglog_slope(ks.gap_omega[sel], db[:, sel]), hi=-FLAT_LIMIT)
            n_model = float(loglog_slope(ks.gap_omega[sel], 10 * np.log10(ks.model_remnant[sel])))
            out.append(Statement("K/s rise", "Y_c = K/s: low-frequency rise in remnant power, like Pew's w^-0.8",
                                 "Discussion, Y_c = K/s (Fig. 3)", "real switch",
                                 rise_test.format(band=f"the {sel.sum()} gaps {ks.gap_omega[sel][0]:.2f}-"
                                                  f"{ks.gap_omega[sel][-1]:.2f} rad/s") + REAL_RULE,
                                 f"n = {txt} (Pew -0.8); model at the same gaps n = {n_model:+.2f}", ok,
                                 cause or ("" if ok else f"the lowest gap is {ks.gap_omega[0]:.2f} rad/s (no gaps between "
                                           f"the lowest sines); the model's slope at these gaps is {n_model:+.2f}")))
            sel = ks.gap_omega <= p.omega_n_rad_s
            errs = [shape_errors(ks.gap_omega[sel], row) for row in db[:, sel]]
            ok, txt, cause = _decide([x["pew"] - x["first-order"] for x in errs], hi=0.0)
            out.append(Statement("K/s Pew", "Y_c = K/s: remnant more like Pew's w^-0.8 than a first-order process",
                                 "Discussion, Y_c = K/s (Fig. 3)", "real switch",
                                 shape_test.format(band=f"the {sel.sum()} gaps up to w_n") + "Pew's is smaller: "
                                 "Pew minus first-order < 0" + REAL_RULE,
                                 f"Pew - first-order = {txt} dB; Pew level {np.mean([x['pew_level_db'] for x in errs]):+.1f} dB "
                                 f"at 1 rad/s (Pew's {PEW_LEVEL_DB:+.1f}, one- or two-sided unknown)", ok,
                                 cause or ("" if ok else "the measured spectrum bends over at high frequency, which the "
                                           "first-order shape fits and a power law does not")))
    k2 = by.get("K/s^2")
    if k2 is not None:
        p = k2.case.params
        model = StructuralModel(p)
        w = _grid(k2.omega[0], p.omega_n_rad_s)
        e = shape_errors(w, _remnant_db(model, k2.case, w))
        ok = e["first-order"] < min(e["pew"], e["flat"])
        fo_test = ("residual standard error (dB, per fitted parameter count) of flat, Pew w^-0.8 and first-order fits "
                   "over {band}; holds if the first-order one is the smallest")
        out.append(Statement("K/s^2 first-order", "Y_c = K/s^2: 'The model-generated remnant spectrum now appears more "
                             "like a first-order process.'", "Discussion, Y_c = K/s^2 (Fig. 4)", "model",
                             fo_test.format(band=f"{w[0]:.2f}-{w[-1]:g} rad/s"),
                             f"first-order {e['first-order']:.2f} dB (w_b {e['w_b']:.2g} rad/s"
                             + (": below the band, so its -20 dB/decade asymptote" if e["w_b"] < w[0] else "")
                             + f"), Pew {e['pew']:.2f} dB, flat {e['flat']:.2f} dB", ok,
                             "" if ok else "the model spectrum falls too steadily: a power law fits it as well"))
        if k2.measured_remnant is not None:
            sel = k2.gap_omega <= p.omega_n_rad_s
            errs = [shape_errors(k2.gap_omega[sel], row) for row in _measured_remnant_db(k2)[:, sel]]
            ok, txt, cause = _decide([x["first-order"] - min(x["pew"], x["flat"]) for x in errs], hi=0.0)
            out.append(Statement("K/s^2 first-order", "Y_c = K/s^2: remnant 'more like a first-order process'",
                                 "Discussion, Y_c = K/s^2 (Fig. 4)", "real switch",
                                 fo_test.format(band=f"the {sel.sum()} gaps up to w_n") + ": first-order minus the "
                                 "better other < 0" + REAL_RULE,
                                 f"first-order - best other = {txt} dB; w_b median "
                                 f"{np.median([x['w_b'] for x in errs]):.2g} rad/s", ok,
                                 cause or ("" if ok else "over the measured gaps the spectrum falls about as a power law")))
    return out


# --- apparent lead (K/s^2, K/s(s-1)) -------------------------------------------------------------------
def _lead_statements(r: CaseResult, where: str, quote: str) -> list[Statement]:
    model = StructuralModel(r.case.params)
    wc = r.crossover_rad_s
    w = _grid(wc / 2, 2 * wc)
    band = f"{w[0]:.2f}-{w[-1]:.2f} rad/s (an octave either side of the model's w_c)"
    avg = db_per_decade(w, 20 * np.log10(np.abs(model.averaged(w))))
    held0 = db_per_decade(w, 20 * np.log10(np.abs(model.pilot(1j * w, 0))))
    test = (f"slope of |Y_p| (dB/decade) over {band}; holds if >= {LEAD_LIMIT_DB_DEC:g}: halfway from a gain (0) to a "
            f"first-order lead (+20)")
    out = [Statement(f"{r.case.name} lead", quote, where, "model", test, f"{avg:+.1f} dB/decade", avg >= LEAD_LIMIT_DB_DEC,
                     "" if avg >= LEAD_LIMIT_DB_DEC else "the averaged describing function shows no lead near crossover")]
    ok = held0 >= LEAD_LIMIT_DB_DEC and held0 >= avg / 2
    out.append(Statement(f"{r.case.name} inner loops", "the lead 'is attributable to the closed-loop characteristics of "
                         "the inner feedback loops in the model, not to the error rate utilization'", where, "model",
                         f"the same slope with the switch held in position 0 (no error rate); holds if >= "
                         f"{LEAD_LIMIT_DB_DEC:g} dB/decade and at least half the averaged slope",
                         f"{held0:+.1f} dB/decade (averaged {avg:+.1f})", ok,
                         "" if ok else "the lead comes with the error-rate path (switch position 1)"))
    if r.measured_df is not None:
        sel = (r.omega >= w[0]) & (r.omega <= w[-1])
        if sel.sum() >= 2:
            ok, txt, cause = _decide(db_per_decade(r.omega[sel], 20 * np.log10(np.abs(r.measured_df[:, sel]))),
                                     lo=LEAD_LIMIT_DB_DEC, fmt="{:+.1f}")
            out.append(Statement(f"{r.case.name} lead", quote, where, "real switch",
                                 test.replace(band, f"the {sel.sum()} forcing frequencies in {band}") + REAL_RULE,
                                 f"{txt} dB/decade", ok, cause or ("" if ok else "the real switch flattens the lead")))
    return out


def _unstable_statements(r: CaseResult) -> list[Statement]:
    where = "Discussion, Y_c = K/s(s-1) (Fig. 5)"
    out = _lead_statements(r, where, "Y_c = K/s(s-1): 'The unstable dynamics again precipitate apparent lead equalization "
                           "in the model.'")
    ratio = r.ratios["rate/parallel"]
    fmt = lambda v: "none" if v is None else f"{v:.3f}"  # noqa: E731
    ok = ratio is not None and ratio >= 1
    cause = ""
    if not ok:
        model = StructuralModel(r.case.params)
        N, D, tau = model.loop_tf(r.case.element, 1)
        no_delay = critical_gains(N, D, 0.0)
        npn, dpn = model.pn  # the error-rate loop s Y_pn Y_c with the inner loop cut to Y_pn alone
        Nb = np.trim_zeros(r.case.element.gain * np.polymul([1.0, 0.0], np.polymul(npn, r.case.element.num)), "f")
        Db = np.trim_zeros(np.polymul(dpn, r.case.element.den), "f")
        while abs(Nb[-1]) < 1e-15 and abs(Db[-1]) < 1e-15:  # common powers of s
            Nb, Db = Nb[:-1], Db[:-1]
        bare = critical_gains(Nb, Db, tau)
        top = lambda iv: f"stable up to K_edot = {iv[-1][1]:.3g}" if iv else "no stable gain"  # noqa: E731
        cause = (f"no K_edot stabilises this loop under any reading of the unprinted Fig. 1 simpilot has; the inner "
                 f"feedback Y_f + Y_m is what forbids it: without the delays still {top(no_delay)}, with Y_pn alone "
                 f"as the inner loop (delays kept) {top(bare)}")
    out.append(Statement("K/s(s-1) rate loop", "K_edot 'made as large as possible under the single constraint of "
                         "guaranteeing only absolute stability in the rate tracking loop'", "Model Specifics, after the "
                         "remnant model (applies to every Table 1 row)", "model",
                         "critical K_edot of the switch-position-1 loop / Table 1 K_edot; holds if >= 1 (the Table gain "
                         "is stable)", f"{fmt(ratio)} (other readings of Fig. 1: "
                         + ", ".join(f"{k} {fmt(v)}" for k, v in r.ratios.items() if k != "rate/parallel") + ")", ok,
                         cause))
    flies = not r.failure
    out.append(Statement("K/s(s-1) real switch", "'the nonstationary aspects of the model are mitigated by the fact that "
                         "error rather than error rate control dominates' (P_1 <= 0.25)", "Data Fitting, after Table 1",
                         "real switch", "the time-domain runs with a random switch (position-1 dwell "
                         "0.5-5 s) stay bounded; holds if every run finishes",
                         "all runs finished" if flies else f"diverged: {r.failure}", flies,
                         "" if flies else "the switch-0 loop is stable (the element gain is chosen to centre it), so "
                         "the growth comes from the position-1 dwells (0.5-5 s) on the error-rate loop of the row above, "
                         "unstable for every gain; the averaged model (Eqs 6-7) hides it, and the seed never simulated "
                         "the switch"))
    return out


# --- peripheral vs foveal ---------------------------------------------------------------------------------
def _display_measures(case: HessCase, omega_1: float, extra: tuple[float, ...] = ()) -> dict[str, float]:
    """Model measures of the peripheral comparison: mean phase (deg) over the low band [w_1, 1 rad/s],
    phase at the band top w_n (and at the `extra` frequencies), crossover, phase margin, tau_e, and
    mean remnant (dB) over the low band."""
    model = StructuralModel(case.params)
    top = case.params.omega_n_rad_s
    w = _grid(omega_1, top)
    ph = np.degrees(np.unwrap(np.angle(model.averaged(w))))
    lo = w <= LOW_BAND_TOP
    mg, tau = model.margins(case.element)
    out = dict(lf_phase=float(ph[lo].mean()), hf_phase=float(ph[-1]), wc=mg.crossover_rad_s, pm=mg.phase_margin_deg,
               tau_e=tau, lf_remnant=float(_remnant_db(model, case, w[lo]).mean()))
    out.update({f"phase@{x:.3g}": float(np.interp(np.log(x), np.log(w), ph)) for x in extra})
    return out


#: the peripheral comparison: measure key, seed wording, direction (+1 increase, -1 decrease), unit
_DIRECTIONS = (
    ("hf_phase", "an increase in high-frequency phase lags (or 'effective' time delay)", -1, "deg"),
    ("lf_phase", "a decrease in low-frequency phase lags", +1, "deg"),
    ("wc", "a decrease in crossover frequency", -1, "rad/s"),
    ("pm", "a concomitant increase in phase margin", +1, "deg"),
    ("lf_remnant", "a significant increase in low-frequency remnant power", +1, "dB"),
)


def _measured_display(r: CaseResult) -> dict[str, np.ndarray | None]:
    """Per run, the real-switch counterparts of `_display_measures` (phase at w_n interpolated in log w
    between the forcing frequencies either side)."""
    ph = _measured_phase_deg(r)
    top = r.case.params.omega_n_rad_s
    wc, pm = measured_margins(r)
    rem_lo = r.gap_omega <= LOW_BAND_TOP
    return dict(hf_phase=np.array([np.interp(np.log(top), np.log(r.omega), row) for row in ph]),
                lf_phase=ph[:, r.omega <= LOW_BAND_TOP].mean(1), wc=wc, pm=pm,
                lf_remnant=_measured_remnant_db(r)[:, rem_lo].mean(1) if rem_lo.any() else None)


def _peripheral_statements(fov: CaseResult, per: CaseResult) -> list[Statement]:
    where = "Adapting to Displays of Varying Quality (Fig. 7 vs Fig. 3)"
    omega_1, top = fov.omega[0], fov.case.params.omega_n_rad_s
    mf, mp = _display_measures(fov.case, omega_1), _display_measures(per.case, omega_1)
    bands = dict(hf_phase=f"phase of Y_p at w_n = {top:g} rad/s, the top of the band used throughout",
                 lf_phase=f"mean phase of Y_p over {omega_1:.2f}-{LOW_BAND_TOP:g} rad/s",
                 wc="crossover of Y_p Y_c", pm="phase margin",
                 lf_remnant=f"mean Phi_nn_e / sigma_ed^2 (dB) over {omega_1:.2f}-{LOW_BAND_TOP:g} rad/s")
    out = []
    for key, words, sign, unit in _DIRECTIONS:
        d = mp[key] - mf[key]
        extra = ""
        if key == "hf_phase":
            extra = (f"; effective delay tau_e = (pi/2 - PM) / w_c {mf['tau_e']:.3f} -> {mp['tau_e']:.3f} s"
                     + (" (falls: the larger phase margin outweighs the lag)" if mp["tau_e"] < mf["tau_e"] else ""))
        ok = sign * d > 0
        out.append(Statement(f"peripheral {key}", f"peripheral vs foveal K/s: {words}", where, "model",
                             f"{bands[key]}, peripheral minus foveal; holds if {'> 0' if sign > 0 else '< 0'}",
                             f"{mf[key]:.3g} -> {mp[key]:.3g} {unit} ({d:+.3g}){extra}", ok,
                             "" if ok else "the Table 1 peripheral row moves the model the other way"))
    if fov.measured_df is not None and per.measured_df is not None:
        runs_f, runs_p = _measured_display(fov), _measured_display(per)
        tband = dict(bands, hf_phase=f"measured phase at w_n = {top:g} rad/s (interpolated between forcing frequencies)",
                     lf_phase=f"mean measured phase at the forcing frequencies <= {LOW_BAND_TOP:g} rad/s",
                     wc="crossover of the measured Y_p Y_c", pm="phase margin of the measured Y_p Y_c",
                     lf_remnant=f"mean measured remnant (dB) in the gaps <= {LOW_BAND_TOP:g} rad/s")
        for key, words, sign, unit in _DIRECTIONS:
            a, b = runs_f[key], runs_p[key]
            if a is None or b is None:
                continue
            ea, eb = mean_ci(a), mean_ci(b)
            d, h = eb.mean - ea.mean, float(np.hypot(ea.half_width, eb.half_width))
            ok = sign * d > h  # the difference of the two means, beyond its 95 % half-width
            sd = max(np.std(a, ddof=1), np.std(b, ddof=1))
            cause = ""
            if not ok:
                cause = (f"undecided: within the scatter (run-to-run SD up to {sd:.3g} {unit})" if abs(d) <= h else
                         "the measured change has the other sign")
                if key in ("lf_phase", "lf_remnant") and abs(d) <= h:
                    cause += ("; the lowest sines carry little of the disturbance power, so below 1 rad/s the "
                              "measurement is dominated by remnant")
            out.append(Statement(f"peripheral {key}", f"peripheral vs foveal K/s: {words}", where, "real switch",
                                 f"{tband[key]}, peripheral minus foveal (independent runs); holds if "
                                 f"{'>' if sign > 0 else '<'} 0 beyond the 95 % half-width sqrt(h_f^2 + h_p^2)",
                                 f"{ea.mean:.3g} -> {eb.mean:.3g} {unit} ({d:+.3g} ± {h:.2g})", ok, cause))
    out += _attribution(fov.case, per.case, omega_1, (fov.crossover_rad_s, float(fov.omega[fov.omega < top][-1])))
    return out


def _attribution(fov: HessCase, per: HessCase, omega_1: float, extra: tuple[float, ...]) -> list[Statement]:
    """Single-factor swaps: the foveal row with one of K_e, K_edot, K_2, P_1 set to its peripheral value; a
    factor's share = its change / the total change (interactions make the shares not sum to 1). `extra`:
    frequencies at which the high-frequency phase split is also reported (its sensitivity)."""
    where = "Adapting to Displays of Varying Quality"
    base, full = _display_measures(fov, omega_1, extra), _display_measures(per, omega_1, extra)
    shares = {}
    for f in ("K_e", "K_edot", "K2", "P1"):
        swapped = dataclasses.replace(fov, params=dataclasses.replace(fov.params, **{f: getattr(per.params, f)}))
        m = _display_measures(swapped, omega_1, extra)
        shares[f] = {k: (m[k] - base[k]) / (full[k] - base[k]) for k in base}

    def listing(key):
        return ", ".join(f"{f} {s[key]:+.0%}" for f, s in shares.items())

    def leads(factor, keys):
        return all(shares[factor][k] >= MAJORITY and max(shares, key=lambda f: shares[f][k]) == factor for k in keys)

    out = []
    ok = leads("P1", ("lf_remnant", "lf_phase"))
    out.append(Statement("peripheral P1", "'the increased error rate tracking P_1 is responsible for both the increase in "
                         "low-frequency remnant power and decrease in low-frequency phase lag'", where, "model",
                         f"share of each change (low-band measures above) from swapping P_1 alone; holds if P_1 has the "
                         f"largest share and >= {MAJORITY:.0%} ('responsible') for both",
                         f"LF remnant: {listing('lf_remnant')}; LF phase: {listing('lf_phase')}", ok,
                         "" if ok else "another factor carries the change"))
    k2, p1 = shares["K2"]["hf_phase"], shares["P1"]["hf_phase"]
    ok = 0.65 <= k2 < 0.75 and 0.25 <= p1 < 0.35
    sens = "; ".join(f"at {k[6:]} rad/s: K2 {shares['K2'][k]:+.0%}, P1 {shares['P1'][k]:+.0%}"
                     for k in base if k.startswith("phase@"))
    out.append(Statement("peripheral K2", "'The decrease in K_2 accounts for 70% of the increase in high-frequency phase "
                         "lag, the rest being attributable to the increase in P_1.'", where, "model",
                         f"share of the change of the phase at w_n = {fov.params.omega_n_rad_s:g} rad/s from swapping K_2 "
                         "alone and P_1 alone (the seed names no frequency: w_n is the band top used throughout; the split "
                         "elsewhere is listed); holds if they round to the seed's 70 % and 30 % (65-75 %, 25-35 %)",
                         f"at w_n: {listing('hf_phase')}; the split depends on the frequency: {sens}; tau_e: "
                         f"{listing('tau_e')}", ok,
                         "" if ok else "the shares differ from the seed's split at w_n"))
    ok = leads("K_e", ("wc", "pm"))
    out.append(Statement("peripheral K_e", "'the decrease in crossover frequency and increase in phase margin is due to "
                         "the decrease in the gain K_e'", where, "model",
                         f"share of each change from swapping K_e alone; holds if K_e has the largest share and >= "
                         f"{MAJORITY:.0%} for both", f"w_c: {listing('wc')}; PM: {listing('pm')}", ok,
                         "" if ok else "another factor carries the change"))
    return out


# --- crossover regression ---------------------------------------------------------------------------------
def _regression_statements(results: list[CaseResult]) -> list[Statement]:
    rows = [r for r in results if "peripheral" not in r.case.name]
    where = ("not in seed 003's text: the issue's reading of the data it matched (Figs 2-6; 'control difficulty' "
             "from K to K/s(s^2+1.414s+1), Conclusions)")
    quote = "crossover frequency falls as the order k of Y_c near crossover rises (crossover regression)"
    test = "w_c for each Table 1 row (peripheral excluded) by k; holds if every w_c at order k+1 is below every w_c at order k"

    order = {r.case.name: r.case.params.k for r in rows}

    def check(values: dict[str, float], half: dict[str, float] | None = None) -> tuple[bool, str]:
        """Every row at order k+1 below every row at k (with `half`: by more than the combined 95 % half-width)."""
        ks = sorted({order[n] for n in values})
        bad = []
        for a, b in zip(ks[:-1], ks[1:]):
            for x in (n for n in values if order[n] == a):
                for y in (n for n in values if order[n] == b):
                    margin = np.hypot(half[x], half[y]) if half else 0.0
                    if values[x] - values[y] <= margin:
                        bad.append((x, y))
        return not bad, "; ".join(f"{y} ({values[y]:.2f}) not below {x} ({values[x]:.2f})" for x, y in bad)

    model_wc = {r.case.name: r.crossover_rad_s for r in rows}
    ok, bad = check(model_wc)
    cause = ""
    if not ok:
        cause = f"{bad}. The seed gives no controlled-element gains; simpilot takes K = 1 (auto for two rows)"
        kr, ksr = next((r for r in rows if r.case.name == "K"), None), next((r for r in rows if r.case.name == "K/s"), None)
        if kr is not None and ksr is not None and kr.crossover_rad_s <= ksr.crossover_rad_s:
            model = StructuralModel(kr.case.params)
            g = 1 / abs(model.averaged(np.array([ksr.crossover_rad_s]))[0] * kr.case.element(1j * ksr.crossover_rad_s))
            cause += (f"; the K row's w_c scales with its K (Y_p does not depend on it): with the K/s row at "
                      f"K = {ksr.case.element.gain:g}, K > {g * kr.case.element.gain:.2f} would put the K row above it")
    text = ", ".join(f"{n} (k={order[n]}) {v:.2f}" for n, v in model_wc.items())
    out = [Statement("crossover regression", quote, where, "model", test, text + " rad/s", ok, cause)]
    model_ok = ok
    flown = [r for r in rows if r.measured_df is not None]
    if flown:
        est = {r.case.name: mean_ci(measured_margins(r)[0]) for r in flown}
        ok, bad = check({n: e.mean for n, e in est.items()}, {n: e.half_width for n, e in est.items()})
        missing = [r.case.name for r in rows if r.measured_df is None]
        text = ", ".join(f"{n} {e.mean:.2f} [±{e.half_width:.2f}]" for n, e in est.items()) + " rad/s"
        if missing:
            text += f"; not flown (diverged): {', '.join(missing)}"
        out.append(Statement("crossover regression", quote, where, "real switch",
                             test + " (mean over runs of the measured Y_p Y_c at the forcing frequencies), by more than "
                             "the combined 95 % half-width", text, ok,
                             "" if ok else bad + ("; as the model (row above)" if not model_ok else "")))
    return out


# --- the table -----------------------------------------------------------------------------------------
def evaluate(task_path: Path, runs_per_case: int | None = None, seed: int = 0) -> list[Statement]:
    """Every statement, from the Table 1 file `task_path` (its [experiment] flies the real switch;
    `runs_per_case` overrides its run count)."""
    cases, exp = read_cases(task_path)
    if runs_per_case is not None:
        exp = dict(exp, runs_per_case=int(runs_per_case))
    results = run_cases(cases, exp, seed)
    by = {r.case.name: r for r in results}
    out = _remnant_statements(by)
    if "K/s^2" in by:
        out += _lead_statements(by["K/s^2"], "Discussion, Y_c = K/s^2 (Fig. 4)",
                                "Y_c = K/s^2: 'a first-order lead is evident in the describing function'")
    if "K/s(s-1)" in by:
        out += _unstable_statements(by["K/s(s-1)"])
    if "K/s" in by and "K/s peripheral" in by:
        out += _peripheral_statements(by["K/s"], by["K/s peripheral"])
    out += _regression_statements(results)
    return out


COLUMNS = ("statement", "where", "source", "test", "measured", "holds", "cause")


def write_outputs(statements: list[Statement], out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    cell = lambda s: str(s).replace("|", "\\|").replace("\n", " ")  # noqa: E731
    md = ["# Hess structural model against seed 003's own statements", "",
          "model: the switch-averaged frequency-domain model (Eqs 1, 5-7); real switch: time-domain runs with a random "
          "switch (`simpilot compare hess`), mean [95 % CI] over runs. Remnant: error-injected, Phi_nn_e / sigma_ed^2. "
          f"{sum(s.holds for s in statements)} of {len(statements)} hold.", "",
          "| statement | seed reference | from | test (threshold) | measured | holds | cause |", "|---|---|---|---|---|---|---|"]
    md += [f"| {cell(s.statement)} | {cell(s.where)} | {s.source} | {cell(s.test)} | {cell(s.measured)} | "
           f"{'yes' if s.holds else 'no'} | {cell(s.cause)} |" for s in statements]
    md_path, csv_path = out / "hess_statements.md", out / "hess_statements.csv"
    md_path.write_text("\n".join(md) + "\n")
    with open(csv_path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(("key", *COLUMNS))
        w.writerows((s.key, *(getattr(s, c) for c in COLUMNS)) for s in statements)
    return [md_path, csv_path]


def report(out: Path, task_path: Path | None = None, progress: bool = True) -> list[Path]:
    """``simpilot compare hess-statements``."""
    return write_outputs(evaluate(task_path or resolve(Path("tasks") / "hess_table1.toml")), out)
