"""`simpilot run TASK`: fly a task, print its RMS scores with confidence intervals, write the log."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from .. import progress
from ..data import resolve
from ..errors import ConfigError
from ..prediction import far_from_prediction
from ..resources import ANNOUNCE_LOG_BYTES, LESS_LOG, size_text
from ..runner import LogRequest, log_plan, run
from ..statistics import mean_ci
from ..task import Task, load_task


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def live_view(task: Task, pilot: str, seed: int, duration_s: float, where: str = "spawn"):
    """The run streamed to Rerun while it flies (`run --rerun [WHERE]`): its first replica, to a spawned viewer
    ("spawn"), a file (``*.rrd``) or a viewer or server's address (``rerun+http://...``)."""
    from ..viewers.rerun_live import RerunLive

    if where != "spawn" and not where.endswith(".rrd") and not where.startswith(("rerun://", "rerun+http://",
                                                                                   "rerun+https://")):
        raise ConfigError(f"--rerun {where}: a file OUT.rrd or an address rerun+http://HOST:PORT/proxy")
    return RerunLive(task.path.stem, pilot, seed, scores=task.scores, controls=task.controls,
                     disturbance=tuple(s.name for s in task.signals.disturbance),
                     poses=getattr(task.make_vehicle(), "poses", ()), hud=task.hud, variant=task.variant,
                     window_s=(task.run_in_s, duration_s), save=Path(where) if where.endswith(".rrd") else None,
                     url=where if where.startswith("rerun") else None)


def main(args: argparse.Namespace) -> int:
    task = load_task(resolve(args.task), args.disturbance, args.variant)
    log = None
    if not args.no_log:
        path = args.log or Path("logs") / f"{task.path.stem}-{args.pilot}-seed{args.seed}.mcap"
        log = LogRequest(path, args.overwrite, args.log_every, args.log_replicas)
    with progress.stage(f"designing the {args.pilot} pilot"):
        pilot = task.make_pilot(args.pilot)
    duration = task.duration_s if args.duration is None else args.duration
    if log is not None:
        plan = log_plan(task, args.replicas, duration, log)
        if plan.bytes >= ANNOUNCE_LOG_BYTES:
            print(f"simpilot: the log will take up to {size_text(plan.bytes)}; to write less: {LESS_LOG}",
                  file=sys.stderr)
    viewers = (live_view(task, args.pilot, args.seed, duration, args.rerun),) if args.rerun else ()
    try:
        with progress.bar(duration, "real time" if args.realtime else "run") as line:
            out = run(task, pilot, n_replicas=args.replicas, seed=args.seed, duration_s=args.duration,
                      realtime=args.realtime, log_path=log, progress=progress.run_ticks(line, task.dt_s),
                      viewers=viewers)
    finally:
        for viewer in viewers:
            viewer.close()
    res = out.result
    print(task.title)
    print(f"  pilot {args.pilot}, {res.n_replicas} replica(s), {res.time_s:.2f} s at {1 / task.dt_s:g} Hz, "
          f"seed {args.seed}, disturbance {task.disturbance.kind}")
    if out.stopped_by is not None:
        print(f"  interrupted ({signal.Signals(out.stopped_by).name}) at t = {res.time_s:.2f} s")
    lo, hi = out.window_s
    if out.scores:
        units = task.signals.units
        print(f"RMS scores over {lo:.2f}-{hi:.2f} s, mean across replicas [95% CI]:")
        for name, values in out.scores.items():
            est = mean_ci(values)
            ci = "(one replica: no CI)" if est.n < 2 else f"[{_fmt(est.interval()[0])}, {_fmt(est.interval()[1])}]"
            print(f"  {name:<16} {_fmt(est.mean):>10} {units[name]:<4} {ci}")
        for line in far_from_prediction(pilot.predict(task.plant), out.scores, args.pilot, units, hi - lo,
                                        task.measurement_s):
            print(f"simpilot: {line}", file=sys.stderr)
    else:
        print(f"no scores: the run ended before the scoring window starts at {lo:.2f} s")
    if res.timing is not None:
        print(f"  {res.timing.summary()}")
    rate = res.n_replicas * res.time_s / out.wall_s if out.wall_s > 0 else float("inf")
    print(f"wall time {out.wall_s:.2f} s ({rate:,.0f} replica-seconds per second)")
    if out.log_path is not None:
        print(f"log: {out.log_path} ({res.status}, {size_text(out.log_path.stat().st_size)})")
    return 0 if out.stopped_by is None else 128 + out.stopped_by
