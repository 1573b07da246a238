"""JSBSim pursuit throughput: real-time factor per FDM instance with the OCM flying, the Python side's cost
per tick against bare `fdm.run()`, and Monte Carlo throughput for 1, 2 and 4 worker processes.

tasks/a4_windup_turn.toml (JSBSim A4, 100 Hz, one FDM step per tick), OCM pilot, sum-of-sines reticle,
scores accumulated, no log. "Per instance" = simulated seconds each FDM advances per wall second
(n_replicas x duration / wall). The bare figure steps the same number of trimmed FDMs the same number
of times with nothing else, in the same process, right after the run.

    python benchmarks/pursuit.py [--duration 30] [--replicas 1 10 50] [--mc-replicas 8]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path


from simpilot.loop import Loop  # noqa: E402
from simpilot.runner import run_scores  # noqa: E402
from simpilot.sinks.scores import ScoreAccumulator  # noqa: E402
from simpilot.task import load_task  # noqa: E402
from simpilot.vehicles.jsbsim.fdm import make_fdm, set_state, start_engines  # noqa: E402

TASK = Path(__file__).resolve().parents[1] / "tasks" / "a4_windup_turn.toml"


def loop_run(task, pilot, n: int, duration: float) -> tuple[float, float]:
    """(wall of the closed-loop run, wall of bare fdm.run() for the same FDM steps) in seconds."""
    vehicle = task.make_vehicle()
    loop = Loop(vehicle, task.make_disturbance(), pilot, task.signals, task.dt_s)
    t0 = time.perf_counter()
    loop.run(n_replicas=n, seed=0, duration_s=duration, sinks=(ScoreAccumulator(task.scores, task.signals, 0),))
    wall = time.perf_counter() - t0
    fdms = [make_fdm(vehicle.spec.aircraft, vehicle.fdm_dt_s) for _ in range(n)]
    for fdm in fdms:
        set_state(fdm, vehicle.trim.state, vehicle.trim.commands)
        start_engines(fdm)
    steps = int(round(duration / task.dt_s)) * vehicle.spec.substeps
    t0 = time.perf_counter()
    for fdm in fdms:
        run = fdm.run
        for _ in range(steps):
            run()
    return wall, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="sim seconds per run (default 30)")
    ap.add_argument("--replicas", type=int, nargs="+", default=[1, 10, 50])
    ap.add_argument("--mc-replicas", type=int, default=8, help="replicas of each Monte Carlo batch (default 8)")
    args = ap.parse_args()
    task = load_task(TASK)
    pilot = task.make_pilot("ocm")
    ticks = int(round(args.duration / task.dt_s))
    print(f"{task.name}: OCM flying, {args.duration:g} s at 100 Hz")
    print(f"  {'replicas':>8} {'wall s':>8} {'x real time per FDM':>20} {'bare fdm.run() x':>17} "
          f"{'us/tick/replica':>16} {'of which fdm.run':>17} {'Python side':>12}")
    for n in args.replicas:
        wall, bare = loop_run(task, pilot, n, args.duration)
        per, bare_per = wall / (ticks * n) * 1e6, bare / (ticks * n) * 1e6
        print(f"  {n:>8} {wall:>8.2f} {n * args.duration / wall:>20.0f} {n * args.duration / bare:>17.0f} "
              f"{per:>16.1f} {bare_per:>17.1f} {per - bare_per:>9.1f} us ({(per - bare_per) / per:.0%})")
    mc_s = task.run_in_s + args.duration  # scores are taken after the task's run-in
    print(f"\n  Monte Carlo, {args.mc_replicas} replicas x {mc_s:g} s (run-in {task.run_in_s:g} s + {args.duration:g} s; "
          f"{os.cpu_count()} cores here):")
    print(f"  {'processes':>9} {'wall s':>8} {'replica-s per s':>16} {'speed-up':>9}")
    first = None
    for chunks in (1, 2, 4):
        _, wall = run_scores(task, pilot, n_replicas=args.mc_replicas, seed=0, duration_s=mc_s, chunks=chunks)
        first = first or wall
        print(f"  {chunks:>9} {wall:>8.2f} {args.mc_replicas * mc_s / wall:>16.0f} {first / wall:>8.2f}x")


if __name__ == "__main__":
    main()
