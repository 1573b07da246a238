"""Where users wait (issue 29's table): every figure, this tree against another commit, side by side in one run.

    python benchmarks/waits.py [--baseline 3bed035] [--repeats 3] [--only NAME ...] [--long] [--suite]

Three kinds of row, each measured in fresh processes alternating between the trees (A B A B ...), so that drift
of the machine's speed affects both alike; the other commit is checked out into a temporary git worktree:

* a command: the whole process's wall time (``python -c 'from simpilot.cli import main; ...'`` with the tree on
  PYTHONPATH, in a temporary folder so that logs and figures go there). Exit codes are not checked beyond being
  the same in both trees (a ``montecarlo`` that exits 3 is still timed). The comparisons that take minutes
  (``compare hover``, ``compare delay``) run with ``--long`` only. The commands share one design cache
  (``simpilot.design_cache``) for the run, warmed by one untimed ``run`` of the F-14 task first: what a user
  waits for after the first run of a task. ``run_f14_no_log_first`` is that first run, its cache empty.
* a throughput: a figure printed by a snippet that uses only what both trees have (``load_task``, ``Loop``,
  ``ScoreAccumulator``), the best of three runs inside its process: the crossover loop's replica-seconds per
  second at 1 and 1,000 replicas on the F-14, and the JSBSim A-4's real-time factor per FDM with the OCM at 1
  and 50 replicas (simulated seconds each FDM advances per wall second), over a whole run of the task (its 20 s
  run-in and 81.92 s scoring window, as ``simpilot run`` and ``montecarlo`` fly it), and at 50 replicas over 4 s
  as well, where building the 50 FDMs (1.4-2 ms each, in the run's reset) is a quarter of the run.
* the suite (``--suite``): the README's test command in a fresh clone of each tree, with this virtualenv (and
  the clone's own design cache, empty).

Printed per row: the minimum and median of each tree, the median of the pairwise ratios (other / this for a
time, this / other for a throughput: above 1 is better here either way) and the issue's goal.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import baseline_worktree

ROOT = Path(__file__).resolve().parents[1]
#: simpilot.design_cache.CACHE_ENV (not imported: the driver runs no simpilot of its own)
CACHE_ENV = "SIMPILOT_CACHE_DIR"
DRIVER = "import sys; from simpilot.cli import main; raise SystemExit(main(sys.argv[1:]))"
#: a loop's throughput: argv task, pilot, replicas, sim seconds ("whole": the task's run-in and scoring window, as
#: `simpilot run` and `montecarlo` fly it); prints n x duration / best wall (replica-s/s)
THROUGHPUT = """
import sys, time
from simpilot.loop import Loop
from simpilot.sinks.scores import ScoreAccumulator
from simpilot.task import load_task
task = load_task(sys.argv[1]); pilot = task.make_pilot(sys.argv[2])
n, duration = int(sys.argv[3]), (task.duration_s if sys.argv[4] == "whole" else float(sys.argv[4]))
loop = Loop(task.make_vehicle(), task.make_disturbance(), pilot, task.signals, task.dt_s)
walls = []
for _ in range(3):
    t0 = time.perf_counter()
    loop.run(n_replicas=n, seed=0, duration_s=duration, sinks=(ScoreAccumulator(task.scores, task.signals, 0),))
    walls.append(time.perf_counter() - t0)
print(n * duration / min(walls))
"""
F14, A4 = "{root}/tasks/f14_tracking.toml", "{root}/tasks/a4_windup_turn.toml"
#: name -> (kind, arguments, whether it is long, the goal as the issue states it, unit)
ROWS = {
    "help": ("command", ["--help"], False, "<= 0.3 s", "s"),
    "run_f14_no_log": ("command", ["run", F14, "--no-log"], False, "<= 0.8 s", "s"),
    "run_f14_no_log_first": ("first command", ["run", F14, "--no-log"], False, "", "s"),
    "loop_crossover_1": ("throughput", [F14, "crossover", "1", "20"], False, ">= 1,500", "replica-s/s"),
    "loop_crossover_1000": ("throughput", [F14, "crossover", "1000", "20"], False, "not slower", "replica-s/s"),
    "jsbsim_a4_ocm_1": ("throughput", [A4, "ocm", "1", "whole"], False, ">= 150x", "x real time"),
    "jsbsim_a4_ocm_50": ("throughput", [A4, "ocm", "50", "whole"], False, ">= 500x per FDM", "x real time"),
    "jsbsim_a4_ocm_50_4s": ("throughput", [A4, "ocm", "50", "4"], False, "", "x real time"),
    "predict_ah1_hover": ("command", ["predict", "{root}/tasks/ah1_hover.toml", "--pilot", "ocm"], False, "<= 5 s", "s"),
    "predict_f14_structural": ("command", ["predict", F14, "--pilot", "structural"], False, "", "s"),
    "hq_hess_table1": ("command", ["hq", "{root}/tasks/hess_table1.toml"], False, "<= 10 s", "s"),
    "compare_hess": ("command", ["compare", "hess", "--out", "out"], False, "<= 10 s", "s"),
    "compare_hess_statements": ("command", ["compare", "hess-statements", "--out", "out"], False, "<= 10 s", "s"),
    "compare_f14_study": ("command", ["compare", "f14-study", "--out", "out"], False, "<= 20 s", "s"),
    "compare_hover": ("command", ["compare", "hover", "--out", "out"], True, "<= 60 s", "s"),
    "compare_delay": ("command", ["compare", "delay", "--out", "out"], True, "<= 90 s", "s"),
}


def _environment(tree: Path, design_cache: str | None = None) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), SDL_VIDEODRIVER="dummy")
    env.pop(CACHE_ENV, None)
    if design_cache is not None:
        env[CACHE_ENV] = design_cache
    return env


def measure(tree: Path, kind: str, args: list[str], design_cache: str) -> tuple[float, int]:
    """One fresh process in `tree`: (its figure, exit code); a command's figure is its wall time in seconds. A
    "first command" starts with an empty design cache, the others share `design_cache` (a tree older than the
    cache ignores it)."""
    code = THROUGHPUT if kind == "throughput" else DRIVER
    argv = [a.format(root=tree) for a in args]
    with tempfile.TemporaryDirectory() as cwd:
        env = _environment(tree, str(Path(cwd) / "designs") if kind == "first command" else design_cache)
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", code, *argv], cwd=cwd, env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        wall = time.perf_counter() - t0
    if done.returncode not in ((0,) if kind == "throughput" else (0, 1, 3)):
        sys.exit(f"waits.py: {' '.join(args)} in {tree} exited {done.returncode}:\n{done.stderr[-2000:]}")
    return (float(done.stdout.split()[-1]) if kind == "throughput" else wall), done.returncode


def suite_seconds(tree: Path) -> float:
    """The README's test command's wall time in a fresh clone of `tree` (its committed state), this virtualenv, its
    design cache the clone's own (empty)."""
    with tempfile.TemporaryDirectory() as tmp:
        clone = Path(tmp) / "clone"
        subprocess.run(["git", "-c", "advice.detachedHead=false", "clone", "-q", str(tree), str(clone)], check=True)
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "pytest"], cwd=clone, env=_environment(clone),
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        wall = time.perf_counter() - t0
    print(f"  suite in {tree.name}: {done.stdout.strip().splitlines()[-1] if done.stdout.strip() else 'no output'}")
    return wall


def row(name: str, unit: str, goal: str, other: list[float], this: list[float], higher_is_better: bool) -> str:
    ratios = [(y / x if higher_is_better else x / y) for x, y in zip(other, this)]
    pick = max if higher_is_better else min
    return (f"{name:<24} {pick(other):>11.4g} {statistics.median(other):>11.4g} {pick(this):>11.4g} "
            f"{statistics.median(this):>11.4g} {statistics.median(ratios):>8.2f}x  {unit:<12} {goal}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="3bed035", help="the other commit (default 3bed035, before issues 28 and 29)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--only", nargs="+", choices=sorted(ROWS), default=None, help="these rows only")
    ap.add_argument("--long", action="store_true", help="also the comparisons that take minutes")
    ap.add_argument("--suite", action="store_true", help="also the test suite, once per tree, in fresh clones")
    args = ap.parse_args()
    names = args.only or [n for n, spec in ROWS.items() if args.long or not spec[2]]
    with baseline_worktree(ROOT, args.baseline, "waits.py") as other, tempfile.TemporaryDirectory() as designs:
        measure(ROOT, "command", ROWS["run_f14_no_log"][1], designs)  # the rows after the first run of a task
        print(f"this tree vs {args.baseline}, {args.repeats} alternating fresh processes each (best: min time, max "
              "throughput; ratio > 1: better here)")
        print(f"{'figure':<24} {'other best':>11} {'other med':>11} {'this best':>11} {'this med':>11} {'ratio':>9}  "
              f"{'unit':<12} goal")
        for name in names:
            kind, command, _, goal, unit = ROWS[name]
            a, b = [], []
            for _ in range(args.repeats):
                (x, code_a), (y, code_b) = measure(other, kind, command, designs), measure(ROOT, kind, command, designs)
                if code_a != code_b:
                    print(f"  note: {name} exits {code_a} at {args.baseline}, {code_b} here")
                a.append(x)
                b.append(y)
            print(row(name, unit, goal, a, b, kind == "throughput"), flush=True)
        if args.suite:
            x, y = suite_seconds(other), suite_seconds(ROOT)
            print(row("test_suite", "s", "<= 120 s", [x], [y], False), flush=True)


if __name__ == "__main__":
    main()
