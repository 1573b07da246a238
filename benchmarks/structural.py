"""Structural-pilot benchmarks on the F-14 task: design time, averaged prediction, loop throughput.

    python benchmarks/structural.py [--replicas 1000] [--duration 90] [--repeats 3]

No target is set for this pilot; the figures show where the time goes. The pilot is built once
(design + prediction) and then flown; one process, no log.
"""

from __future__ import annotations

import time

from simpilot.loop import Loop
from simpilot.pilots.structural.prediction import averaged_prediction
from simpilot.sinks.scores import ScoreAccumulator
from simpilot.task import load_task

from common import TASK, batch_arguments

def main() -> None:
    ap = batch_arguments(__doc__)
    ap.add_argument("--repeats", type=int, default=3, help="builds of the pilot timed, the best printed (default 3)")
    args = ap.parse_args()
    task = load_task(TASK)

    times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        pilot = task.make_pilot("structural")
        times.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    averaged_prediction(task.plant, [a.axis for a in pilot.axes])
    pred = time.perf_counter() - t0
    print(f"F-14 structural pilot: built (both axes designed, prediction, loop checks) in best {min(times):.2f} s; "
          f"the averaged prediction alone {pred:.2f} s")

    def fly(n: int) -> float:
        acc = ScoreAccumulator(task.scores, task.signals, int(round(task.run_in_s / task.dt_s)))
        loop = Loop(task.make_vehicle(), task.make_disturbance(), pilot, task.signals, task.dt_s)
        t0 = time.perf_counter()
        loop.run(n_replicas=n, seed=0, duration_s=args.duration, sinks=(acc,))
        return time.perf_counter() - t0

    one = fly(1)
    print(f"\nloop, structural pilot, {args.duration:g} s at {1 / task.dt_s:g} Hz, sum-of-sines reticle, no log")
    print(f"{'replicas':>9} {'wall s':>8} {'replica-s/s':>12} {'vs per-replica loop':>20}")
    print(f"{1:>9} {one:>8.2f} {args.duration / one:>12,.0f} {'1.0x':>20}")
    for n in sorted({min(100, args.replicas), args.replicas}):
        wall = fly(n)
        print(f"{n:>9} {wall:>8.2f} {n * args.duration / wall:>12,.0f} {one * n / wall:>19.1f}x")
    print("per-replica loop: the same replicas run one at a time (one replica's time x replicas)")


if __name__ == "__main__":
    main()
