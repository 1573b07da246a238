"""Loop throughput: replica-seconds simulated per wall second (aggregate real-time factor).

F-14 task + crossover pilot at 100 Hz, sum-of-sines reticle, scores accumulated, for
1, 100 and 1,000 replicas, without and with the MCAP log; "per-replica" runs the same
replicas one at a time through the same loop (the plain loop a batch replaces).

    python benchmarks/loop.py [--duration 20] [--repeats 3] [--replicas 1 100 1000]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from simpilot.loop import Loop
from simpilot.sinks.mcap_log import McapLog
from simpilot.sinks.scores import ScoreAccumulator
from simpilot.task import load_task

from common import TASK


def batch_seconds(task, loop: Loop, n: int, duration: float, log: bool, folder: Path) -> float:
    sinks = [ScoreAccumulator(task.scores, task.signals, 0)]
    if log:
        sinks.append(McapLog(folder / f"bench-{n}.mcap"))
    t0 = time.perf_counter()
    res = loop.run(n_replicas=n, seed=0, duration_s=duration, sinks=tuple(sinks))
    if log:
        sinks[1].finish(res.status, {})
    return time.perf_counter() - t0


def best(f, repeats: int) -> float:
    return min(f() for _ in range(repeats))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="sim seconds per run (default 20)")
    ap.add_argument("--repeats", type=int, default=3, help="best of N (default 3)")
    ap.add_argument("--replicas", type=int, nargs="+", default=[1, 100, 1000], help="batch sizes (default 1 100 1000)")
    args = ap.parse_args()
    task = load_task(TASK)
    loop = Loop(task.make_vehicle(), task.make_disturbance(), task.make_pilot("crossover"), task.signals, task.dt_s)
    # the per-replica loop: n separate one-replica runs through the same loop (n x one run's time)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        single = best(lambda: batch_seconds(task, loop, 1, args.duration, False, folder), args.repeats)
        single_log = best(lambda: batch_seconds(task, loop, 1, args.duration, True, folder), 1)
        print(f"F-14 + crossover pilot, {1 / task.dt_s:g} Hz, {args.duration:g} s sim per run, best of {args.repeats}")
        print(f"{'replicas':>9} {'log':>4} {'wall s':>8} {'replica-s/s':>13} {'per-replica loop s':>19} {'batch speed-up':>15}")
        for n in args.replicas:
            for log in (False, True):
                reps = args.repeats if not log else 1
                wall = best(lambda n=n, log=log: batch_seconds(task, loop, n, args.duration, log, folder), reps)
                plain = n * (single_log if log else single)
                rate = n * args.duration / wall
                print(f"{n:>9} {'yes' if log else 'no':>4} {wall:>8.3f} {rate:>13,.0f} {plain:>19.2f} {plain / wall:>14.1f}x")
        print("target: >= 50,000 replica-s/s at 1,000 replicas without logging; "
              "against the last commit before the block framework: python benchmarks/against.py")


if __name__ == "__main__":
    main()
