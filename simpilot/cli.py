"""Command line: ``simpilot run | info | predict | montecarlo | compare``. Errors exit 2 with one line."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from . import __version__
from .analysis import mean_ci
from .comparisons import COMPARISONS, run_comparison
from .config import read_toml
from .disturbance import crest_factor
from .errors import SimpilotError
from .montecarlo import montecarlo
from .pilots import PILOTS, make_pilot
from .pilots.ocm_solver import read_parameters, solve
from .runner import run
from .task import DISTURBANCE_KINDS, Task, load_task
from .vehicles import Aircraft, load_aircraft, match_eigenvalues


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="simpilot", description="Pilot-in-the-loop flight simulator.")
    p.add_argument("--version", action="version", version=f"simpilot {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="fly a task and print its RMS scores")
    r.add_argument("task", type=Path, help="task TOML file")
    r.add_argument("--pilot", default="crossover", choices=sorted(PILOTS), help="pilot model (default crossover)")
    r.add_argument("--duration", type=float, default=None, help="seconds of sim time (default: run-in + window)")
    r.add_argument("--seed", type=int, default=0, help="seed of the run's random generator (default 0)")
    r.add_argument("--replicas", type=int, default=1, help="independent replicas in one batch (default 1)")
    r.add_argument("--realtime", action="store_true", help="pace ticks to the wall clock and report lateness")
    r.add_argument("--disturbance", choices=DISTURBANCE_KINDS, default=None,
                   help="override the task's reticle disturbance")
    r.add_argument("--log", type=Path, default=None,
                   help="MCAP output (default logs/<task>-<pilot>-seed<N>.mcap)")
    r.add_argument("--no-log", action="store_true", help="write no log")

    i = sub.add_parser("info", help="summarise a task or aircraft file, eigenvalues beside the printed ones")
    i.add_argument("file", type=Path)

    mc = sub.add_parser("montecarlo", help="replicas against the pilot model's steady-state predictions")
    mc.add_argument("task", type=Path)
    mc.add_argument("--pilot", action="append", choices=sorted(PILOTS),
                    help="pilot model (default ocm); repeat to run several and print their scores side by side")
    mc.add_argument("--replicas", type=int, default=200)
    mc.add_argument("--seed", type=int, default=0)
    mc.add_argument("--run-in", type=float, default=None,
                    help="seconds before the window (default: long enough for the slowest loop mode)")
    mc.add_argument("--window", type=float, default=None, help="scoring window, s (default: the task's)")
    mc.add_argument("--disturbance", choices=DISTURBANCE_KINDS, default="filtered_noise",
                    help="reticle disturbance (default filtered_noise: the OCM's own model)")
    mc.add_argument("--tolerance", type=float, default=0.02, help="relative agreement bound (default 0.02)")
    mc.add_argument("--chunks", type=int, default=2,
                    help="seeded sub-batches run in parallel processes (default 2; results depend on it)")

    cp = sub.add_parser("compare", help="redraw a seed's tables and figures (PNG, markdown, CSV)")
    cp.add_argument("name", choices=sorted(COMPARISONS))
    cp.add_argument("--task", type=Path, default=None, help="task file (default tasks/f14_tracking.toml)")
    cp.add_argument("--out", type=Path, default=None, help="output folder (default logs/compare/NAME)")

    pr = sub.add_parser("predict", help="a pilot model's steady-state predictions for a task (OCM or structural)")
    pr.add_argument("task", type=Path)
    pr.add_argument("--pilot", choices=("ocm", "structural"), default="ocm",
                    help="ocm (default): covariance solution; structural: designed parameters and the "
                         "switch-averaged prediction")
    pr.add_argument("--variant", default=None, help="a [pilots.ocm.variants.NAME] of the task")
    pr.add_argument("--all", action="store_true", help="every output, state and control, not just the scores")
    return p


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def cmd_run(args: argparse.Namespace) -> int:
    task = load_task(args.task, args.disturbance)
    if args.replicas < 1:
        raise SimpilotError(f"--replicas must be >= 1, got {args.replicas}")
    log_path = None
    if not args.no_log:
        log_path = args.log or Path("logs") / f"{args.task.stem}-{args.pilot}-seed{args.seed}.mcap"
    out = run(task, args.pilot, n_replicas=args.replicas, seed=args.seed, duration_s=args.duration,
              realtime=args.realtime, log_path=log_path)
    res = out.result
    print(f"{task.name}")
    print(f"  pilot {args.pilot}, {res.n_replicas} replica(s), {res.time_s:.2f} s at {1 / task.dt_s:g} Hz, "
          f"seed {args.seed}, disturbance {task.disturbance.kind}")
    if res.status == "interrupted":
        print(f"  interrupted by the user at t = {res.time_s:.2f} s")
    lo, hi = out.window_s
    if out.scores:
        units = dict(zip(task.signal_names, task.signal_units))
        print(f"RMS scores over {lo:.2f}-{hi:.2f} s, mean across replicas [95% CI]:")
        for name, values in out.scores.items():
            est = mean_ci(values)
            unit = units[next(s for s in task.scores if s.name == name).signals[0]]
            ci = "(one replica: no CI)" if est.n < 2 else f"[{_fmt(est.interval()[0])}, {_fmt(est.interval()[1])}]"
            print(f"  {name:<16} {_fmt(est.mean):>10} {unit:<4} {ci}")
    else:
        print(f"no scores: the run ended before the scoring window starts at {lo:.2f} s")
    if res.timing is not None:
        print(f"  {res.timing.summary()}")
    rate = res.n_replicas * res.time_s / out.wall_s if out.wall_s > 0 else float("inf")
    print(f"wall time {out.wall_s:.2f} s ({rate:,.0f} replica-seconds per second)")
    if out.log_path is not None:
        print(f"log: {out.log_path} ({res.status})")
    return 130 if res.status == "interrupted" else 0


def _print_aircraft(ac: Aircraft) -> None:
    m = ac.model
    print(f"{ac.name}\n  source: {ac.source}\n  file: {ac.path}")
    print(f"  {len(m.states)} states, {len(m.inputs)} inputs, {len(m.noises)} noise inputs, {len(m.outputs)} outputs")
    for label, group in (("states", m.states), ("inputs", m.inputs), ("noises", m.noises), ("outputs", m.outputs)):
        print(f"  {label}: " + ", ".join(f"{s.name} [{s.unit}]" for s in group))
    eig = m.eigenvalues()
    if ac.reference_eigenvalues is None:
        print("  eigenvalues:")
        for e in sorted(eig, key=lambda z: -abs(z)):
            print(f"    {e.real:12.5g} {e.imag:+12.5g}j")
        return
    comp, printed = match_eigenvalues(eig, ac.reference_eigenvalues)
    print(f"  eigenvalues, rebuilt vs printed ({ac.reference_eigenvalues_source}):")
    print(f"    {'rebuilt':>26}  {'printed':>26}  error")
    for c, p in zip(comp, printed):
        err = f"rel {abs(c - p) / abs(p):.1e}" if abs(p) > 0.01 else f"abs {abs(c - p):.1e}"
        print(f"    {c.real:12.5g} {c.imag:+12.5g}j  {p.real:12.5g} {p.imag:+12.5g}j  {err}")


def _print_task(task: Task) -> None:
    print(f"{task.name}\n  file: {task.path}")
    print(f"  dt {task.dt_s:g} s, run-in {task.run_in_s:g} s, scoring window {task.measurement_s:g} s")
    d = task.disturbance
    f = task.shaping_filter
    print(f"  disturbance: {d.kind}; filter states {', '.join(d.states)}, output {d.output}, "
          f"noise intensity {d.intensity:g}, variance {f.variance():.4g}")
    s = task.sines
    print(f"  sum of {len(s.harmonics)} sines, T_m {s.period_s:g} s, total variance {s.variance:.4g} "
          f"(crest factor {crest_factor(s, np.random.default_rng(0).uniform(0, 2 * np.pi, len(s.harmonics))):.2f} "
          "for seed-0 phases):")
    print(f"    {'k':>4} {'omega rad/s':>12} {'amplitude':>10} {'band rad/s':>20}")
    for i, (k, w, a) in enumerate(zip(s.harmonics, s.omega_rad_s, s.amplitude)):
        band = f"{s.band_edges_rad_s[i]:.3f}-{s.band_edges_rad_s[i + 1]:.3f}"
        print(f"    {k:>4} {w:>12.4f} {a:>10.4f} {band:>20}")
    print(f"  displays: {', '.join(task.displays)}")
    print(f"  controls: {', '.join(task.controls)}")
    print(f"  scores: {', '.join(sc.name for sc in task.scores)}")
    print(f"  pilots: {', '.join(PILOTS)}")
    _print_aircraft(task.aircraft)


def _pct(x: float | None) -> str:
    return "" if x is None else f"{100 * x:+.2f}%"


def cmd_montecarlo(args: argparse.Namespace) -> int:
    task = load_task(args.task, args.disturbance)
    reports = []
    print(f"{task.name}")
    print("  MC = sqrt(mean window mean square) [95% CI]; continuous = the model's prediction (OCM: its "
          "covariance solution, for its own filtered-noise reticle; structural: Hess's switch-averaged "
          "frequency-domain approximation); discrete = exact statistics of the simulated loop with this disturbance")
    for name in args.pilot or ["ocm"]:
        rep = montecarlo(task, name, args.replicas, args.seed, args.run_in, args.window, args.chunks)
        reports.append(rep)
        decay = "" if rep.slowest_decay_per_s is None else f" (slowest loop mode decays at {rep.slowest_decay_per_s:.4g} 1/s)"
        print(f"\n  Monte Carlo: pilot {rep.pilot}, {rep.n_replicas} replicas, disturbance {rep.disturbance}, "
              f"seed {args.seed}, {rep.chunks} parallel chunk(s)")
        print(f"  run-in {rep.run_in_s:g} s{decay}, window {rep.window_s:g} s, wall {rep.wall_s:.1f} s")
        print(f"  {'score':<14} {'continuous':>10} {'discrete':>10} {'Monte Carlo':>10} {'95% CI':>21} "
              f"{'MC/cont':>8} {'MC/disc':>8}  agrees (<= {100 * args.tolerance:g}% or in CI)")
        for c in rep.checks:
            cont = "" if c.continuous is None else f"{c.continuous:.4g}"
            disc = "" if c.discrete is None else f"{c.discrete:.4g}"
            agree = c.agrees(c.continuous, args.tolerance)
            verdict = "" if agree is None else ("yes" if agree else "NO")
            print(f"  {c.name:<14} {cont:>10} {disc:>10} {c.mc:>10.4g} {f'[{c.mc_low:.4g}, {c.mc_high:.4g}]':>21} "
                  f"{_pct(c.difference(c.continuous)):>8} {_pct(c.difference(c.discrete)):>8}  {verdict}")
    if len(reports) > 1:
        print("\n  side by side, Monte Carlo [95% CI]:")
        print(f"  {'score':<14} " + " ".join(f"{r.pilot:>28}" for r in reports))
        for i, c in enumerate(reports[0].checks):
            cells = [f"{r.checks[i].mc:.4g} [{r.checks[i].mc_low:.4g}, {r.checks[i].mc_high:.4g}]" for r in reports]
            print(f"  {c.name:<14} " + " ".join(f"{x:>28}" for x in cells))
    return 0


def cmd_predict(args: argparse.Namespace) -> int:
    task = load_task(args.task)
    if args.pilot == "structural":
        return _predict_structural(task)
    params = read_parameters(task, args.variant)
    t0 = time.perf_counter()
    sol = solve(task.aircraft.model, params)
    wall = time.perf_counter() - t0
    rms = sol.output_rms()
    units = dict(zip(task.signal_names, task.signal_units))
    units.update({s.name: s.unit for s in task.aircraft.model.states})
    print(f"{task.name}\n  OCM steady state{'' if args.variant is None else f', variant {args.variant}'}: "
          f"delay {params.delay_s:g} s, observation noise {10 * np.log10(params.observation_noise_ratio):.1f} dB, "
          f"motor noise {10 * np.log10(params.motor_noise_ratio):.1f} dB, "
          f"disturbance intensity {params.disturbance_intensity:g}")
    print(f"  solved in {wall:.3f} s, {sol.iterations} fixed-point iterations")
    print("  displays (modality, attention, threshold -> describing-function gain, noise intensity):")
    for d, N, V in zip(params.displays, sol.threshold_gains, np.diag(sol.V_y)):
        print(f"    {d.name:<22} {d.modality:<8} f={d.attention:<5g} a={d.threshold:<5g} N={N:.3g}  V_y={V:.3g}")
    print(f"  motor time constants {np.diag(sol.T_N).round(4).tolist()} s (rate weights {sol.rate_weights.round(6).tolist()}), "
          f"V_u {np.diag(sol.V_u).tolist()}")
    print("  predicted standard deviations:")
    for sc in task.scores:
        value = float(np.sqrt(sum(rms[s] ** 2 for s in sc.signals)))
        print(f"    sigma {sc.name:<16} {value:.4g} {units[sc.signals[0]]}")
    w = np.array([0.3, 1.0, 2.0, 5.0])
    Yp = sol.describing_function(w)
    print(f"  describing function Y_p (display -> control), |Y_p| dB / phase deg at omega = {w.tolist()} rad/s:")
    for j, c in enumerate(params.controls):
        for i, d in enumerate(params.displays):
            cells = "  ".join(f"{20 * np.log10(abs(y)):6.1f}/{np.degrees(np.angle(y)):7.1f}" for y in Yp[:, j, i])
            print(f"    {d.name:>22} -> {c:<12} {cells}")
    if args.all:
        print("  every output, state and control:")
        for name, value in rms.items():
            print(f"    {name:<22} {value:.4g} {units.get(name, '')}")
    return 0


def _predict_structural(task: Task) -> int:
    t0 = time.perf_counter()
    pilot = make_pilot("structural", task)
    wall = time.perf_counter() - t0
    pred = pilot.prediction
    print(f"{task.name}\n  Hess structural pilot, parameters by the automatic rule (designed in {wall:.2f} s):")
    for i, d in enumerate(pilot.designs):
        p = d.params
        print(f"    {d.plant}: Table row {d.row!r} (k = {p.k}), sign {d.sign:+d}, T1 {p.T1_s:g} s, K2 {p.K2:g}, P1 {p.P1:g}")
        print(f"      K_e {p.K_e:.4g} (stable {d.K_e_range[0]:.4g}..{d.K_e_range[1]:.4g}), K_edot {p.K_edot:.4g} "
              f"(stable {d.K_edot_range[0]:.4g}..{d.K_edot_range[1]:.4g}), equivalent gain K_p {d.equivalent_gain:.4g}")
        print(f"      averaged loop: crossover {d.crossover_rad_s:.3g} rad/s, phase margin {d.phase_margin_deg:.1f} deg, "
              f"plant slope there {d.slope:.2f}")
        print(f"      remnant: B_ii {pred.B[i, i]:.3g}, scaled by "
              + (f"the running error variance (closure {pred.error_variance[i]:.4g})" if pred.running[i]
                 else f"the remnant-free error variance {pred.A[i]:.4g} (no closure)"))
    rates = ", ".join(f"{pos}: {r:.3g}" for pos, r in pilot.growth_rates.items())
    print(f"  frozen-switch loop growth rates (1/s, modes faster than the rule's slowest): {rates}")
    print(f"  switch-averaged prediction (disturbance {task.disturbance.kind}), standard deviations:")
    units = dict(zip(task.signal_names, task.signal_units))
    for sc in task.scores:
        value = float(np.sqrt(sum(pred.variance[s] for s in sc.signals)))
        print(f"    sigma {sc.name:<16} {value:.4g} {units[sc.signals[0]]}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    out = args.out or Path("logs") / "compare" / args.name
    t0 = time.perf_counter()
    written = run_comparison(args.name, out, args.task, progress=sys.stderr.isatty())
    print(f"{args.name}: {len(written)} files in {out} ({time.perf_counter() - t0:.1f} s)")
    for path in written:
        print(f"  {path}")
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    root, _ = read_toml(args.file)
    if root.has("task"):
        _print_task(load_task(args.file))
    elif root.has("model"):
        _print_aircraft(load_aircraft(args.file))
    else:
        raise SimpilotError(f"{args.file}: neither a task ([task]) nor an aircraft ([model]) file")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        commands = {"run": cmd_run, "info": cmd_info, "montecarlo": cmd_montecarlo, "predict": cmd_predict,
                    "compare": cmd_compare}
        return commands[args.command](args)
    except SimpilotError as exc:
        print(f"simpilot: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"simpilot: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("simpilot: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
