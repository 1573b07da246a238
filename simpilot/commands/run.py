"""`simpilot run TASK`: fly a task, print its RMS scores with confidence intervals, write the log."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import SimulationError
from ..runner import run
from ..statistics import mean_ci
from ..task import load_task


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def main(args: argparse.Namespace) -> int:
    task = load_task(args.task, args.disturbance)
    if args.replicas < 1:
        raise SimulationError(f"--replicas must be >= 1, got {args.replicas}")
    log_path = None
    if not args.no_log:
        log_path = args.log or Path("logs") / f"{args.task.stem}-{args.pilot}-seed{args.seed}.mcap"
    out = run(task, task.make_pilot(args.pilot), n_replicas=args.replicas, seed=args.seed, duration_s=args.duration,
              realtime=args.realtime, log_path=log_path)
    res = out.result
    print(f"{task.name}")
    print(f"  pilot {args.pilot}, {res.n_replicas} replica(s), {res.time_s:.2f} s at {1 / task.dt_s:g} Hz, "
          f"seed {args.seed}, disturbance {task.disturbance.kind}")
    if res.status == "interrupted":
        print(f"  interrupted by the user at t = {res.time_s:.2f} s")
    lo, hi = out.window_s
    if out.scores:
        units = task.signals.units
        print(f"RMS scores over {lo:.2f}-{hi:.2f} s, mean across replicas [95% CI]:")
        for name, values in out.scores.items():
            est = mean_ci(values)
            ci = "(one replica: no CI)" if est.n < 2 else f"[{_fmt(est.interval()[0])}, {_fmt(est.interval()[1])}]"
            print(f"  {name:<16} {_fmt(est.mean):>10} {units[name]:<4} {ci}")
    else:
        print(f"no scores: the run ended before the scoring window starts at {lo:.2f} s")
    if res.timing is not None:
        print(f"  {res.timing.summary()}")
    rate = res.n_replicas * res.time_s / out.wall_s if out.wall_s > 0 else float("inf")
    print(f"wall time {out.wall_s:.2f} s ({rate:,.0f} replica-seconds per second)")
    if out.log_path is not None:
        print(f"log: {out.log_path} ({res.status})")
    return 130 if res.status == "interrupted" else 0

