"""`simpilot montecarlo TASK`: replicas against the pilot models' steady-state predictions."""

from __future__ import annotations

import argparse

from ..data import resolve
from ..errors import SimulationError
from ..montecarlo import montecarlo
from ..task import load_task

#: exit code of a Monte Carlo whose replicas disagree with a prediction
EXIT_DISAGREES = 1


def _pct(x: float | None) -> str:
    return "" if x is None else f"{100 * x:+.2f}%"


def main(args: argparse.Namespace) -> int:
    task = load_task(resolve(args.task), args.disturbance, args.variant)
    reports = []
    disagree = []
    print(task.title)
    print("  MC = sqrt(mean window mean square) [95% CI]; continuous = the pilot model's own prediction; "
          "discrete = exact statistics of the simulated loop with this disturbance")
    for name in args.pilot or ["ocm"]:
        task.check_pilot(name)  # every pilot refused before the first one runs
    diverged = []
    for name in args.pilot or ["ocm"]:
        try:
            rep = montecarlo(task, name, args.replicas, args.seed, args.run_in, args.window, args.chunks)
        except SimulationError as exc:  # a pilot the flown vehicle throws off is a result, not the end of the check
            if len(args.pilot or ["ocm"]) == 1:
                raise
            print(f"\n  Monte Carlo: pilot {name}: did not finish: {exc}")
            diverged.append(name)
            continue
        reports.append(rep)
        decay = "" if rep.slowest_decay_per_s is None else f" (slowest loop mode decays at {rep.slowest_decay_per_s:.4g} 1/s)"
        print(f"\n  Monte Carlo: pilot {rep.pilot}, {rep.n_replicas} replicas, disturbance {rep.disturbance}, "
              f"seed {args.seed}, {rep.chunks} parallel chunk(s)")
        if rep.prediction is not None:
            print(f"  continuous: {rep.prediction.model}")
        print(f"  run-in {rep.run_in_s:g} s{decay}, window {rep.window_s:g} s, wall {rep.wall_s:.1f} s")
        print(f"  {'score':<14} {'continuous':>10} {'discrete':>10} {'Monte Carlo':>10} {'95% CI':>21} "
              f"{'MC/cont':>8} {'MC/disc':>8}  agrees (<= {100 * args.tolerance:g}% or in CI, or via discrete)")
        for c in rep.checks:
            cont = "" if c.continuous is None else f"{c.continuous:.4g}"
            disc = "" if c.discrete is None else f"{c.discrete:.4g}"
            agree = c.verdict(args.tolerance)
            verdict = "" if agree is None else ("yes" if agree else "NO")
            if agree is False:
                disagree.append(f"{rep.pilot} {c.name}")
            print(f"  {c.name:<14} {cont:>10} {disc:>10} {c.mc:>10.4g} {f'[{c.mc_low:.4g}, {c.mc_high:.4g}]':>21} "
                  f"{_pct(c.difference(c.continuous)):>8} {_pct(c.difference(c.discrete)):>8}  {verdict}")
    if len(reports) > 1:
        print("\n  side by side, Monte Carlo [95% CI]:")
        print(f"  {'score':<14} " + " ".join(f"{r.pilot:>28}" for r in reports))
        for i, c in enumerate(reports[0].checks):
            cells = [f"{r.checks[i].mc:.4g} [{r.checks[i].mc_low:.4g}, {r.checks[i].mc_high:.4g}]" for r in reports]
            print(f"  {c.name:<14} " + " ".join(f"{x:>28}" for x in cells))
    if disagree or diverged:
        print(f"\n  disagrees with its prediction: {', '.join(disagree + [f'{p} (did not finish)' for p in diverged])}")
        return EXIT_DISAGREES
    return 0
