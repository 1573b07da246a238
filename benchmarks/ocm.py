"""OCM benchmarks: solve time, the seed 000 sensitivity sweep, Monte Carlo throughput.

    python benchmarks/ocm.py [--replicas 1000] [--duration 90] [--no-sweep]

Targets: baseline solve < 0.5 s; whole sweep < 30 s; 1,000 replicas x 90 s at 100 Hz with the
OCM pilot >= 50,000 replica-seconds per wall second (aggregate real-time factor).
"""

from __future__ import annotations

import argparse
import time

from simpilot.comparisons.f14_sensitivity import cases, run_sweeps
from simpilot.pilots.ocm.reading import read_parameters
from simpilot.pilots.ocm.solver import solve
from simpilot.runner import run_scores
from simpilot.task import load_task

from common import TASK, batch_arguments

def main() -> None:
    ap = batch_arguments(__doc__)
    ap.add_argument("--sweep", action=argparse.BooleanOptionalAction, default=True,
                    help="time the whole sensitivity sweep too (default yes)")
    args = ap.parse_args()
    task = load_task(TASK, "filtered_noise")
    params = read_parameters(task.pilots.section("ocm"), task.context)
    plant = task.plant

    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        sol = solve(plant.model, plant.noise_intensity, params)
        times.append(time.perf_counter() - t0)
    print(f"F-14 baseline solve: best {min(times):.3f} s, median {sorted(times)[2]:.3f} s "
          f"({sol.iterations} fixed-point iterations)   target < 0.5 s")

    if args.sweep:
        t0 = time.perf_counter()
        run_sweeps(task)
        print(f"sensitivity sweep ({len(cases(task))} solves + optimal attention): {time.perf_counter() - t0:.1f} s"
              "   target < 30 s")

    pilot = task.make_pilot("ocm")
    _, one = run_scores(task, pilot, n_replicas=1, seed=0, duration_s=args.duration)
    per_replica = one * args.replicas
    print(f"\nMonte Carlo, OCM pilot, {args.duration:g} s at {1 / task.dt_s:g} Hz, filtered-noise reticle, no log")
    print(f"{'replicas':>9} {'chunks':>7} {'wall s':>8} {'replica-s/s':>12} {'vs per-replica loop':>20}")
    print(f"{1:>9} {1:>7} {one:>8.2f} {args.duration / one:>12,.0f} {'1.0x':>20}")
    for chunks in (1, 2):
        _, wall = run_scores(task, pilot, n_replicas=args.replicas, seed=0, duration_s=args.duration, chunks=chunks)
        rate = args.replicas * args.duration / wall
        print(f"{args.replicas:>9} {chunks:>7} {wall:>8.2f} {rate:>12,.0f} {per_replica / wall:>19.1f}x")
    print("per-replica loop: the same replicas run one at a time (one replica's time x replicas)")
    print("target: >= 50,000 replica-s/s at 1,000 replicas")


if __name__ == "__main__":
    main()
