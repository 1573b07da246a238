"""Shared by the benchmark scripts: the F-14 task file and the Monte Carlo batch arguments."""

from __future__ import annotations

import argparse
from pathlib import Path

TASK = Path(__file__).resolve().parents[1] / "tasks" / "f14_tracking.toml"


def batch_arguments(doc: str) -> argparse.ArgumentParser:
    """A parser of --replicas (default 1000) and --duration (default 90 s), described by the script's docstring
    (the script adds its own options)."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--replicas", type=int, default=1000)
    ap.add_argument("--duration", type=float, default=90.0, help="sim seconds per replica (default 90)")
    return ap
