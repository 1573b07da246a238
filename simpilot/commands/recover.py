"""`simpilot recover LOG.partial`: finalise what a killed run's unfinished log holds."""

from __future__ import annotations

import argparse

from ..sinks.mcap_log import recover


def main(args: argparse.Namespace) -> int:
    path, log = recover(args.log)
    end = f", t = 0 .. {log.time_s[-1]:.2f} s" if log.time_s.size else ""
    print(f"recovered {log.time_s.size} complete tick(s) of {log.replicas.size} replica(s){end}: {path}")
    return 0
