"""Comparison scripts that redraw the seeds' tables and figures (``simpilot compare NAME``)."""

from __future__ import annotations

from pathlib import Path

from ..data import resolve
from ..errors import ConfigError
from ..task import load_task

#: the shipped task files, found from any folder
TASKS = Path("tasks")


def f14_sensitivity(out: Path, task_path: Path | None = None, progress: bool = True) -> list[Path]:
    from .f14_sensitivity import run_sweeps, write_outputs

    task = load_task(task_path or resolve(TASKS / "f14_tracking.toml"))
    points, split, best = run_sweeps(task, progress)
    return write_outputs(points, split, best, out)


def hess(out: Path, task_path: Path | None = None, progress: bool = True) -> list[Path]:
    from .hess import run_all, write_outputs

    return write_outputs(run_all(task_path or resolve(TASKS / "hess_table1.toml"), progress=progress), out)


COMPARISONS = {"f14-sensitivity": f14_sensitivity, "hess": hess}


def run_comparison(name: str, out: Path, task_path: Path | None = None, progress: bool = True) -> list[Path]:
    if name not in COMPARISONS:
        raise ConfigError(f"unknown comparison {name!r}; known: {', '.join(COMPARISONS)}")
    return COMPARISONS[name](out, task_path, progress)
