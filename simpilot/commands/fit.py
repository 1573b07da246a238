"""`simpilot fit LOG.mcap`: the OCM's free parameters estimated from a run's scores, describing function and
remnant (`pilots.ocm.fit`), with 95 % confidence intervals beside the task's values, and the measured scores
beside the fitted OCM's and the task's OCM's."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from ..measurement import logged_task, measure
from ..pilots.ocm.fit import OcmFit, OcmRunModel, fit
from ..sinks.mcap_log import read_log
from ..statistics import mean_ci

ERROR_MODELS = {"replicas": "the spread across the replicas",
                "spectrum": "the run's own noise spectrum (Levison's var Y ~ S_nn / |E|^2, multivariate)"}


def fit_log(log_path: Path, fix: tuple[str, ...] = ()) -> tuple[OcmFit, OcmRunModel, dict]:
    """The fit of a log, its model, and its summary (JSON-serialisable): `summary`."""
    log = read_log(log_path)
    if log.recovered:
        print(f"simpilot: {log.recovered}; fitting what it holds", file=sys.stderr)
    with logged_task(log, log_path) as task:
        measurement = measure(task, log, log_path)
        result, model = fit(task, measurement, fix)
        nominal = np.exp(model.predict(tuple(p.nominal for p in model.parameters))[measurement.blocks["scores"]])
    return result, model, summary(result, dict(zip(measurement.scores, nominal.tolist())))


def summary(result: OcmFit, nominal_scores: dict[str, float]) -> dict:
    m = result.measurement
    fitted = result.fitted_scores()
    scores = {}
    for name, rms in m.score_rms.items():
        est = mean_ci(rms)
        scores[name] = {"measured": est.mean, "ci95": None if est.n < 2 else list(est.interval()),
                        "fitted_ocm": fitted[name], "task_ocm": nominal_scores[name]}
    return {
        "log": str(m.log_path), "task": result.task_title, "pilot": m.pilot, "replicas": m.n_replicas,
        "window_s": list(m.window_s), "periods": m.periods, "pairs": [list(p) for p in m.pairs],
        "forcing_rad_s": m.omega_rad_s.tolist(), "gaps_rad_s": m.gap_omega_rad_s.tolist(),
        "error_model": m.error_model, "score_se_raised_by_the_ocm": result.raised,
        "parameters": [{"name": p.name, "unit": p.unit, "task": p.nominal, "fitted": p.estimate,
                        "se": None if p.fixed else p.se, "ci95": list(p.ci), "held": p.fixed, "at_bound": p.at_bound}
                       for p in result.parameters],
        "chi2": result.chi2, "dof": result.dof, "reduced_chi2": result.reduced_chi2, "covariance_scale": result.scale,
        "residuals": {k: {"used": n, "of": total, "rms": rms, "max_abs": top}
                      for k, (n, total, rms, top) in result.residual_summary().items()},
        "scores": scores, "solves": result.solves, "evaluations": result.evaluations, "wall_s": result.wall_s,
    }


def _value(p: dict) -> str:
    if p["held"]:
        return f"{p['fitted']:.4g} (held)"
    flag = " (at bound)" if p["at_bound"] else ""
    return f"{p['fitted']:.4g} [{p['ci95'][0]:.4g}, {p['ci95'][1]:.4g}]{flag}"


def text(s: dict) -> list[str]:
    """What `fit` prints."""
    lo, hi = s["window_s"]
    lines = [f"OCM fitted to {s['log']}: {s['task']}",
             f"  pilot {s['pilot']}, {s['replicas']} replica(s), window {lo:.2f}-{hi:.2f} s ({s['periods']} period(s)), "
             f"{len(s['forcing_rad_s'])} forcing harmonics, {len(s['gaps_rad_s'])} gaps; pairs "
             + ", ".join(f"{u}/{e}" for e, u in s["pairs"]),
             f"  standard errors from {ERROR_MODELS[s['error_model']]}"]
    if s["score_se_raised_by_the_ocm"]:
        raised = ", ".join(f"{k} x{v:.2f}" for k, v in s["score_se_raised_by_the_ocm"].items())
        lines.append(f"  score SEs raised to the fitted OCM's exact window statistics where those are larger: {raised}")
    lines.append(f"  {'parameter':<32} {'task':>8}   fitted [95% CI]")
    for p in s["parameters"]:
        lines.append(f"  {p['name'] + (' (' + p['unit'] + ')' if p['unit'] else ''):<32} {p['task']:>8.4g}   {_value(p)}")
    inflated = "" if s["covariance_scale"] == 1 else f"; intervals widened by sqrt({s['covariance_scale']:.3g})"
    lines.append(f"  chi2 {s['chi2']:.1f} on {s['dof']:.1f} expected (reduced {s['reduced_chi2']:.2f}){inflated}")
    lines.append("  normalised residuals: " + "; ".join(
        f"{k} {v['used']}{'' if v['used'] == v['of'] else ' of ' + str(v['of'])}: RMS {v['rms']:.2f}, max {v['max_abs']:.2f}"
        for k, v in s["residuals"].items()))
    lines.append(f"  {'score (RMS)':<18} {'measured':>10} {'fitted OCM':>11} {'task OCM':>9}")
    for name, v in s["scores"].items():
        ci = "" if v["ci95"] is None else f" [{v['ci95'][0]:.4g}, {v['ci95'][1]:.4g}]"
        lines.append(f"  {name:<18} {v['measured']:>10.4g} {v['fitted_ocm']:>11.4g} {v['task_ocm']:>9.4g}{ci}")
    lines.append(f"  {s['solves']} OCM solutions, {s['evaluations']} evaluations, {s['wall_s']:.1f} s")
    return lines


def markdown(s: dict) -> str:
    lo, hi = s["window_s"]
    out = [f"# OCM fitted to {s['log']}", "", f"{s['task']}; pilot {s['pilot']}, {s['replicas']} replica(s), "
           f"window {lo:.2f}-{hi:.2f} s, standard errors from {ERROR_MODELS[s['error_model']]}.", "",
           "| parameter | task | fitted | SE | 95 % CI | |", "|---|---|---|---|---|---|"]
    for p in s["parameters"]:
        se = "" if p["se"] is None else f"{p['se']:.3g}"
        note = "held" if p["held"] else "at bound" if p["at_bound"] else ""
        out.append(f"| {p['name']} | {p['task']:.4g} | {p['fitted']:.4g} | {se} | "
                   f"[{p['ci95'][0]:.4g}, {p['ci95'][1]:.4g}] | {note} |")
    out += ["", f"chi2 {s['chi2']:.2f} on nu = {s['dof']:.2f} (reduced {s['reduced_chi2']:.3f}, covariance scaled by "
            f"{s['covariance_scale']:.3g}).", "", "| score | measured (RMS) | fitted OCM | task OCM |", "|---|---|---|---|"]
    out += [f"| {k} | {v['measured']:.4g} | {v['fitted_ocm']:.4g} | {v['task_ocm']:.4g} |" for k, v in s["scores"].items()]
    return "\n".join(out) + "\n"


def main(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    _, _, s = fit_log(args.log, tuple(args.fix or ()))
    s["wall_s"] = time.perf_counter() - t0
    print("\n".join(text(s)))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        for path, content in ((args.out.with_suffix(".json"), json.dumps(s, indent=1) + "\n"),
                              (args.out.with_suffix(".md"), markdown(s))):
            path.write_text(content, encoding="utf-8")  # an OSError names its path (cli)
            print(f"  wrote {path}")
    return 0
