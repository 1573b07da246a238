"""Pilot models behind one interface: ``reset(rng, n_replicas)``, ``step(displays) -> controls``."""

from __future__ import annotations

from ..errors import ConfigError
from ..task import Task
from .crossover import CrossoverPilot
from .null import NullPilot
from .ocm import OcmPilot
from .structural_design import structural_pilot

PILOTS = {
    "none": NullPilot.from_task,
    "crossover": CrossoverPilot.from_task,
    "ocm": OcmPilot.from_task,
    "structural": structural_pilot,
}


def make_pilot(name: str, task: Task):
    """The pilot called `name`, with its parameters read from the task file."""
    if name not in PILOTS:
        raise ConfigError(f"unknown pilot {name!r}; known: {', '.join(PILOTS)}")
    return PILOTS[name](task)
