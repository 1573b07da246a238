"""`simpilot compare NAME`: redraw a seed's tables and figures (PNG, markdown, CSV); `compare run LOG.mcap`:
a run's describing function and remnant beside the fitted OCM's and the structural pilot's."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .. import executors
from ..comparisons import run_comparison
from ..data import resolve


def main(args: argparse.Namespace) -> int:
    out = args.out or Path("logs") / "compare" / args.name
    t0 = time.perf_counter()
    if args.name == "run":
        from ..comparisons.run_fit import report

        written = report(args.log, out, sys.stderr.isatty())
    else:
        with executors.opened(args.cluster, args.scheduler):
            written = run_comparison(args.name, out, args.task and resolve(args.task), progress=sys.stderr.isatty())
    print(f"{args.name}: {len(written)} files in {out} ({time.perf_counter() - t0:.1f} s)")
    for path in written:
        print(f"  {path}")
    return 0
