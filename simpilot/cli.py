"""Command line: ``simpilot run | info | predict | montecarlo | compare``. Errors exit 2 with one line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__
from .commands import compare, info, montecarlo, predict, run
from .comparisons import COMPARISONS
from .disturbances import KINDS as DISTURBANCE_KINDS
from .errors import SimpilotError
from .pilots import PILOTS

COMMANDS = {"run": run.main, "info": info.main, "montecarlo": montecarlo.main, "predict": predict.main,
            "compare": compare.main}


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="simpilot", description="Pilot-in-the-loop flight simulator.")
    p.add_argument("--version", action="version", version=f"simpilot {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="fly a task and print its RMS scores")
    r.add_argument("task", type=Path, help="task TOML file")
    r.add_argument("--pilot", default="crossover", choices=sorted(PILOTS), help="pilot model (default crossover)")
    r.add_argument("--duration", type=float, default=None, help="seconds of sim time (default: run-in + window)")
    r.add_argument("--seed", type=int, default=0, help="seed of the run's random generator (default 0)")
    r.add_argument("--replicas", type=int, default=1, help="independent replicas in one batch (default 1)")
    r.add_argument("--realtime", action="store_true", help="pace ticks to the wall clock and report lateness")
    r.add_argument("--disturbance", choices=DISTURBANCE_KINDS, default=None,
                   help="override the task's reticle disturbance")
    r.add_argument("--log", type=Path, default=None,
                   help="MCAP output (default logs/<task>-<pilot>-seed<N>.mcap)")
    r.add_argument("--no-log", action="store_true", help="write no log")

    i = sub.add_parser("info", help="summarise a task or aircraft file, eigenvalues beside the printed ones")
    i.add_argument("file", type=Path)

    mc = sub.add_parser("montecarlo", help="replicas against the pilot model's steady-state predictions")
    mc.add_argument("task", type=Path)
    mc.add_argument("--pilot", action="append", choices=sorted(PILOTS),
                    help="pilot model (default ocm); repeat to run several and print their scores side by side")
    mc.add_argument("--replicas", type=int, default=200)
    mc.add_argument("--seed", type=int, default=0)
    mc.add_argument("--run-in", type=float, default=None,
                    help="seconds before the window (default: long enough for the slowest loop mode)")
    mc.add_argument("--window", type=float, default=None, help="scoring window, s (default: the task's)")
    mc.add_argument("--disturbance", choices=DISTURBANCE_KINDS, default="filtered_noise",
                    help="reticle disturbance (default filtered_noise: the OCM's own model)")
    mc.add_argument("--tolerance", type=float, default=0.02, help="relative agreement bound (default 0.02)")
    mc.add_argument("--chunks", type=int, default=2,
                    help="seeded sub-batches run in parallel processes (default 2; results depend on it)")

    cp = sub.add_parser("compare", help="redraw a seed's tables and figures (PNG, markdown, CSV)")
    cp.add_argument("name", choices=sorted(COMPARISONS))
    cp.add_argument("--task", type=Path, default=None, help="task file (default tasks/f14_tracking.toml)")
    cp.add_argument("--out", type=Path, default=None, help="output folder (default logs/compare/NAME)")

    pr = sub.add_parser("predict", help="a pilot model's steady-state predictions for a task")
    pr.add_argument("task", type=Path)
    pr.add_argument("--pilot", choices=sorted(PILOTS), default="ocm",
                    help="ocm (default): covariance solution; structural: designed parameters and the "
                         "switch-averaged prediction; crossover, none: the frequency-domain loop; each beside the "
                         "exact statistics of the simulated loop where the pilot is linear")
    pr.add_argument("--variant", default=None, help="a [pilots.ocm.variants.NAME] of the task")
    pr.add_argument("--disturbance", choices=DISTURBANCE_KINDS, default=None,
                    help="override the task's reticle disturbance")
    pr.add_argument("--all", action="store_true", help="every signal, state and control, not just the scores")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except SimpilotError as exc:
        print(f"simpilot: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"simpilot: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("simpilot: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
