"""Every benchmark runs as docs/guide/benchmarks.md runs it (``python benchmarks/NAME.py`` from the repository root, so its
folder is first on sys.path), at its smallest case; and no script in benchmarks/ shadows a module that
simpilot or its dependencies import (``benchmarks/jsbsim.py`` once did: ``import jsbsim`` took the script)."""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "benchmarks"
#: each benchmark's smallest case: the options that make it take seconds, and a line its report must hold
SMALLEST = {
    "loop.py": (["--duration", "0.2", "--repeats", "1", "--replicas", "1", "4"], "replica-s/s"),
    "ocm.py": (["--replicas", "2", "--duration", "0.5", "--no-sweep"], "F-14 baseline solve"),
    "structural.py": (["--replicas", "2", "--duration", "0.5", "--repeats", "1"], "F-14 structural pilot"),
    "pursuit.py": (["--duration", "0.2", "--replicas", "1", "--mc-replicas", "2"], "x real time"),
    "realtime.py": (["--duration", "0.5", "--tasks", "lab_ks_tracking"], "lateness"),
    "executors.py": (["--workers", "1", "--chunks", "2", "--f14-replicas", "1", "--f14-duration", "0.2",
                      "--jsbsim-replicas", "1", "--jsbsim-duration", "0.2", "--noop-jobs", "4", "--tiny-jobs", "2",
                      "--repeats", "1", "--f14-campaign", "2", "2", "--jsbsim-campaign", "2", "2"], "embedded"),
    "against.py": (["--repeats", "1", "--replicas", "2", "--duration", "1", "--measurements", "crossover_loop"],
                   "crossover_loop"),
    "waits.py": (["--repeats", "1", "--only", "help"], "ratio > 1: better here"),
}
#: the other commit a side-by-side benchmark checks out
BASELINES = {"against.py": "7b5dc83", "waits.py": "3bed035"}
SCRIPTS = sorted(p.name for p in BENCHMARKS.glob("*.py") if p.name != "common.py")


def test_every_benchmark_has_a_smallest_case():
    assert sorted(SMALLEST) == SCRIPTS


@pytest.mark.parametrize("name", sorted(p.stem for p in BENCHMARKS.glob("*.py")))
def test_no_benchmark_shadows_a_module(name):
    """Outside benchmarks/, no importable module (the standard library, site-packages) has a script's name."""
    path = [p for p in sys.path if Path(p or ".").resolve() != BENCHMARKS]
    saved = sys.path
    try:
        sys.path = path
        assert importlib.util.find_spec(name) is None, f"benchmarks/{name}.py shadows the module {name}"
    finally:
        sys.path = saved


@pytest.mark.parametrize("name", SCRIPTS)
def test_the_benchmark_runs_its_smallest_case(name):
    args, expected = SMALLEST[name]
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy"}
    done = subprocess.run([sys.executable, f"benchmarks/{name}", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=300, env=env)
    if name in BASELINES and not has_history(BASELINES[name]):  # a checkout without it says so
        assert done.returncode == 1 and "is not in this clone's history" in done.stderr, done.stderr[-3000:]
        return
    assert done.returncode == 0, done.stderr[-3000:]
    assert expected in done.stdout, done.stdout[-3000:]


def has_history(commit: str = "7b5dc83") -> bool:
    return subprocess.run(["git", "cat-file", "-e", f"{commit}^{{commit}}"], cwd=ROOT, capture_output=True).returncode == 0
