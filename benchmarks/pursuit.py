"""JSBSim pursuit throughput: real-time factor per FDM instance with the OCM flying, the Python side's cost
per tick against bare `fdm.run()` and where it goes, and Monte Carlo throughput for 1, 2 and 4 worker processes.

tasks/a4_windup_turn.toml (JSBSim A4, 100 Hz, one FDM step per tick), OCM pilot, sum-of-sines reticle,
scores accumulated, no log. "Per instance" = simulated seconds each FDM advances per wall second
(n_replicas x duration / wall). The bare figure steps the same number of trimmed FDMs the same number
of times with nothing else, in the loop's order (tick by tick, one FDM after another: 50 FDMs stepped in
turn miss their caches more than one stepped alone), in the same process, right after the run.

The per-tick breakdown comes from a second run of the same case with timers: each component's methods are
wrapped to add their wall time (time.perf_counter around the call) less that of the timed calls inside them,
so every microsecond is counted once; "other" is the rest of the timed run (the loop's own lines, the score
sink, `advance`'s own lines, the timers themselves, whose overhead makes the timed total exceed the untimed).

    python benchmarks/pursuit.py [--duration 30] [--replicas 1 10 50] [--mc-replicas 8]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import simpilot.loop
from simpilot.loop import Loop  # noqa: E402
from simpilot.runner import run_scores  # noqa: E402
from simpilot.sinks.scores import ScoreAccumulator  # noqa: E402
from simpilot.task import load_task  # noqa: E402
from simpilot.vehicles.jsbsim.fdm import make_fdm, set_state, start_engines  # noqa: E402

TASK = Path(__file__).resolve().parents[1] / "tasks" / "a4_windup_turn.toml"
#: the breakdown's components, in the order printed ("other" is what is left)
COMPONENTS = ("fdm.run", "property I/O", "geometry/outputs", "target", "stick map, speed law", "pilot", "disturbance",
              "signal plans", "checks", "other")


class Timers:
    """Exclusive wall time per component of the methods `wrap` replaces (module docstring); `restore` puts them back."""

    def __init__(self):
        self.seconds = dict.fromkeys(COMPONENTS, 0.0)
        self._inner: list[float] = []  # per open timed call, the time of the timed calls inside it
        self._replaced: list[tuple[object, str, object]] = []

    def replace(self, owner, name: str, new) -> None:
        self._replaced.append((owner, name, vars(owner).get(name)))
        setattr(owner, name, new)

    def wrap(self, owner, name: str, component: str) -> None:
        method, seconds, inner, clock = getattr(owner, name), self.seconds, self._inner, time.perf_counter

        def timed(*args):
            inner.append(0.0)
            t0 = clock()
            try:
                return method(*args)
            finally:
                spent = clock() - t0
                seconds[component] += spent - inner.pop()
                if inner:
                    inner[-1] += spent
        self.replace(owner, name, timed)

    def restore(self) -> None:
        for owner, name, old in reversed(self._replaced):
            if old is None:
                delattr(owner, name)
            else:
                setattr(owner, name, old)
        self._replaced = []


def timed_run(task, pilot, n: int, duration: float) -> tuple[float, dict[str, float]]:
    """(wall of the timed closed-loop run, seconds per component)."""
    vehicle, disturbance, signals = task.make_vehicle(), task.make_disturbance(), task.signals
    timers = Timers()
    for name, component in (("_run_fdms", "fdm.run"), ("_set_commands", "property I/O"),
                            ("_get_properties", "property I/O"), ("_set_outputs", "geometry/outputs"),
                            ("outputs", "geometry/outputs"), ("commands", "stick map, speed law"),
                            ("_check", "checks")):
        timers.wrap(vehicle, name, component)
    timers.wrap(vehicle.target, "advance", "target")
    timers.wrap(pilot, "step", "pilot")
    timers.wrap(disturbance, "outputs", "disturbance")
    timers.wrap(disturbance, "advance", "disturbance")
    timers.wrap(simpilot.loop, "check_divergence", "checks")
    make_plan = signals.plan

    def plan(names):
        made = make_plan(names)
        timers.wrap(made, "evaluate", "signal plans")
        return made
    timers.replace(signals, "plan", plan)
    try:
        loop = Loop(vehicle, disturbance, pilot, signals, task.dt_s)
        t0 = time.perf_counter()
        loop.run(n_replicas=n, seed=0, duration_s=duration, sinks=(ScoreAccumulator(task.scores, signals, 0),))
        wall = time.perf_counter() - t0
    finally:
        timers.restore()
    seconds = timers.seconds
    seconds["other"] = wall - sum(seconds.values())
    return wall, seconds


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
    runs = [fdm.run for fdm in fdms]
    t0 = time.perf_counter()
    for _ in range(int(round(duration / task.dt_s))):
        for run in runs:
            for _ in range(vehicle.spec.substeps):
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
    per_tick, bare_per_tick = {}, {}
    for n in args.replicas:
        wall, bare = loop_run(task, pilot, n, args.duration)
        per, bare_per = wall / (ticks * n) * 1e6, bare / (ticks * n) * 1e6
        per_tick[n], bare_per_tick[n] = per, bare_per
        print(f"  {n:>8} {wall:>8.2f} {n * args.duration / wall:>20.0f} {n * args.duration / bare:>17.0f} "
              f"{per:>16.1f} {bare_per:>17.1f} {per - bare_per:>9.1f} us ({(per - bare_per) / per:.0%})")
    timed = {n: timed_run(task, pilot, n, args.duration) for n in args.replicas}
    print("\n  Per tick, us per replica, by component (the timed run; module docstring):")
    print(f"  {'replicas':<24}" + "".join(f"{n:>9}" for n in args.replicas))
    for component in COMPONENTS:
        print(f"  {component:<24}" + "".join(f"{timed[n][1][component] / (ticks * n) * 1e6:>9.1f}" for n in args.replicas))
    print(f"  {'timed total':<24}" + "".join(f"{timed[n][0] / (ticks * n) * 1e6:>9.1f}" for n in args.replicas))
    print(f"  {'untimed total (above)':<24}" + "".join(f"{per_tick[n]:>9.1f}" for n in args.replicas))
    print(f"  {'bare fdm.run()':<24}" + "".join(f"{bare_per_tick[n]:>9.1f}" for n in args.replicas))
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
