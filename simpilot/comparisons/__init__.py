"""Comparison scripts that redraw the seeds' tables and figures (``simpilot compare NAME``)."""

from __future__ import annotations

from pathlib import Path

from ..data import resolve
from ..errors import ConfigError
from ..task import load_task

#: the shipped task files, found from any folder
TASKS = Path("tasks")


def _f14_sensitivity(out: Path, task_path: Path | None = None, progress: bool = True) -> list[Path]:
    from .f14_sensitivity import run_sweeps, write_outputs

    task = load_task(task_path or resolve(TASKS / "f14_tracking.toml"))
    points, split, best = run_sweeps(task)
    return write_outputs(points, split, best, out)


def _hess(out: Path, task_path: Path | None = None, progress: bool = True) -> list[Path]:
    from .hess import run_all, write_outputs

    return write_outputs(run_all(task_path or resolve(TASKS / "hess_table1.toml")), out)


def _f14_study(out: Path, task_path: Path | None = None, progress: bool = True) -> list[Path]:
    from .f14_study import run_study, write_outputs

    study = run_study(task_path or resolve(TASKS / "f14_tracking.toml"), resolve(TASKS / "lab_ks_tracking.toml"))
    return write_outputs(study, out) + _f14_sensitivity(out, task_path, progress)


def _hess_statements(out: Path, task_path: Path | None = None, progress: bool = True) -> list[Path]:
    from .hess_statements import report

    return report(out, task_path, progress)


def _structural_gap(out: Path, task_path: Path | None = None, progress: bool = True) -> list[Path]:
    from .structural_gap import report

    return report(out, task_path, progress)


def _nonlinear_gap(out: Path, task_path: Path | None = None, progress: bool = True) -> list[Path]:
    from .nonlinear_gap import report

    return report(out, task_path, progress)


def _delay(out: Path, task_path: Path | None = None, progress: bool = True) -> list[Path]:
    from .delay import report

    return report(out, task_path, progress)


def _hover(out: Path, task_path: Path | None = None, progress: bool = True) -> list[Path]:
    from .hover import report

    return report(out, task_path, progress)


#: name -> (output folder, task file or None, progress) -> files written; the functions are private so that
#: they never hide the submodule of the same name
COMPARISONS = {"f14-sensitivity": _f14_sensitivity, "f14-study": _f14_study, "hess": _hess,
               "hess-statements": _hess_statements, "structural-gap": _structural_gap,
               "nonlinear-gap": _nonlinear_gap, "delay": _delay, "hover": _hover}


def run_comparison(name: str, out: Path, task_path: Path | None = None, progress: bool = True) -> list[Path]:
    if name not in COMPARISONS:
        raise ConfigError(f"unknown comparison {name!r}; known: {', '.join(COMPARISONS)}")
    return COMPARISONS[name](out, task_path, progress)
