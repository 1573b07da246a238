"""Loop throughput: replica-seconds simulated per wall second (aggregate real-time factor).

F-14 task + crossover pilot at 100 Hz, sum-of-sines reticle, scores accumulated, for
1, 100 and 1,000 replicas, without and with the MCAP log; "per-replica" runs the same
replicas one at a time through the same loop (the plain loop a batch replaces). Without the log the
run is fused (`simpilot.fused`: one product per tick); the log reads the root sum of squares, which
is not linear, so a logged run takes the generic loop.

For the largest batch, the fused run's FLOPs per tick are counted as 2 x rows x cols x replicas for
each product a tick makes (`FusedSystem.products`: its one matrix M, and the combinations of a
delay line's window where it has them); the span's other work (the sines, the scores, the checks)
is not counted. The FLOP limit it is held against is the same products timed alone in a tight loop
on same-shaped arrays here (what the loop could reach with no overhead at all); a large matmul's
rate is printed beside it for scale.

    python benchmarks/loop.py [--duration 20] [--repeats 3] [--replicas 1 100 1000]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from simpilot.loop import Loop
from simpilot.resources import one_blas_thread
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


def seconds_alone(products: list[np.ndarray], n: int, repeats: int, calls: int = 200) -> float:
    """The best time of one tick's products alone: each (rows, cols) matrix by a (cols, n) array, in a tight loop."""
    operands = [(A, np.random.default_rng(0).standard_normal((A.shape[1], n)), np.empty((A.shape[0], n)))
                for A in products]

    def once() -> float:
        t0 = time.perf_counter()
        for _ in range(calls):
            for A, x, out in operands:
                np.dot(A, x, out=out)
        return (time.perf_counter() - t0) / calls

    with one_blas_thread():
        return best(once, repeats)


#: the size of the matmul whose rate is printed for scale
MATMUL = 1000


def matmul_gflops() -> float:
    """A MATMUL x MATMUL matmul's rate on one BLAS thread."""
    a = np.random.default_rng(0).standard_normal((MATMUL, MATMUL))

    def once() -> float:
        t0 = time.perf_counter()
        a @ a
        return time.perf_counter() - t0

    with one_blas_thread():
        return 2 * MATMUL**3 / best(once, 3) / 1e9


def flop_lines(task, loop: Loop, n: int, duration: float, wall: float, repeats: int) -> list[str]:
    """The fused run's FLOPs per tick against the same products alone (module docstring)."""
    fused = loop.fused
    if fused is None:
        return [f"{n:,} replicas: not fused (the generic loop is the faster for so many), no FLOP count"]
    flops = fused.flops_per_tick(n)
    shapes = " + ".join(f"2 x {A.shape[0]} x {A.shape[1]} x {n:,}" for A in fused.products(n))
    achieved = flops * (duration / task.dt_s) / wall / 1e9
    limit = flops / seconds_alone(fused.products(n), n, repeats) / 1e9
    return [f"{n:,} replicas, fused: {flops / 1e6:.2f} MFLOP per tick ({shapes}), {achieved:.2f} GFLOP/s achieved",
            f"FLOP limit: the same products alone {limit:.2f} GFLOP/s (a {MATMUL}x{MATMUL} matmul: "
            f"{matmul_gflops():.1f} GFLOP/s); achieved / limit = {achieved / limit:.2f}"]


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
        batch_seconds(task, loop, 1, 0.1, False, folder)  # the loop's first run fuses its blocks (kept for the others)
        single = best(lambda: batch_seconds(task, loop, 1, args.duration, False, folder), args.repeats)
        single_log = best(lambda: batch_seconds(task, loop, 1, args.duration, True, folder), 1)
        print(f"F-14 + crossover pilot, {1 / task.dt_s:g} Hz, {args.duration:g} s sim per run, best of {args.repeats}")
        print(f"{'replicas':>9} {'log':>4} {'wall s':>8} {'replica-s/s':>13} {'per-replica loop s':>19} {'batch speed-up':>15}")
        unlogged = {}
        for n in args.replicas:
            for log in (False, True):
                reps = args.repeats if not log else 1
                wall = best(lambda n=n, log=log: batch_seconds(task, loop, n, args.duration, log, folder), reps)
                plain = n * (single_log if log else single)
                rate = n * args.duration / wall
                print(f"{n:>9} {'yes' if log else 'no':>4} {wall:>8.3f} {rate:>13,.0f} {plain:>19.2f} {plain / wall:>14.1f}x")
                if not log:
                    unlogged[n] = wall
        n = max(args.replicas)
        batch_seconds(task, loop, n, min(args.duration, 1.0), False, folder)  # unlogged again: loop.fused is its system
        print("\n".join(flop_lines(task, loop, n, args.duration, unlogged[n], args.repeats)))
        print("targets: >= 1,500 replica-s/s at 1 replica and >= 0.5 of the FLOP limit at 1,000 replicas, without "
              "logging; against the last commit before the block framework: python benchmarks/against.py")


if __name__ == "__main__":
    main()
