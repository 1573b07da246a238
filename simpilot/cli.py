"""Command line: ``simpilot run`` and ``simpilot info``. Errors exit 2 with one line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from . import __version__
from .analysis import mean_ci
from .config import read_toml
from .disturbance import crest_factor
from .errors import SimpilotError
from .pilots import PILOTS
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
        return {"run": cmd_run, "info": cmd_info}[args.command](args)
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
