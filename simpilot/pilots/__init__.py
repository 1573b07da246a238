"""Pilot models behind one registry: each kind reads its TOML section and is designed on a design plant.

``make_pilot(name, ...)`` = ``design(plant, read(section, context, variant), dt)``; every pilot is a
`blocks.Pilot`, and a linear one also gives its exact `discrete_system()`.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, Callable

from ..blocks import Pilot
from ..config import Section
from ..errors import ConfigError
from ..plant import DesignPlant
from .context import PilotContext


def _member(where: str | None) -> Callable | None:
    """``"module:name"`` (a module under simpilot.pilots) -> that function, the module imported when a pilot of the
    kind is first read, designed or reported: a command imports only the pilots it uses."""
    if where is None:
        return None
    module, name = where.split(":")
    return getattr(importlib.import_module(f"{__name__}.{module}"), name)


@dataclass(frozen=True)
class PilotKind:
    summary: str
    reads: str      # "module:function": [pilots.<name>] -> parameters, (section, context, variant)
    designs: str    # "module:function": (plant, parameters, dt) -> a `blocks.Pilot`
    has_section: bool = True                                 # it needs a [pilots.<name>] table
    #: "module:function" of what `simpilot predict` prints of the designed pilot: (pilot, plant, variant) -> lines
    reports: str | None = None
    #: why its runs have no remnant to fit the OCM's noises to ('' when they do: a person's, a noisy model's)
    no_remnant: str = ""

    @property
    def read(self) -> Callable[[Section, PilotContext, str | None], Any]:
        return _member(self.reads)

    @property
    def design(self) -> Callable[[DesignPlant, Any, float], Any]:
        return _member(self.designs)

    @property
    def report(self) -> Callable[[Any, DesignPlant, str | None], list[str]] | None:
        return _member(self.reports)


PILOTS = {
    "none": PilotKind("hands off: every control at trim", "null:read", "null:design", has_section=False,
                      no_remnant="it moves no control"),
    "crossover": PilotKind("McRuer's crossover model, one channel per axis (seed 002)",
                           "crossover.reading:read_axes_parameters", "crossover.block:design",
                           reports="crossover.report:report",
                           no_remnant="its channels add no remnant, so the OCM's noise ratios have nothing to fit"),
    "ocm": PilotKind("the Optimal Control Model (Kleinman, Baron & Levison; seed 000)", "ocm.reading:read_parameters",
                     "ocm.block:design", reports="ocm.report:report"),
    "structural": PilotKind("Hess's structural model, one switching channel per axis (seed 003)",
                            "structural.reading:read_settings", "structural.design:design",
                            reports="structural.report:report"),
}


def make_pilot(name: str, pilots: Section, context: PilotContext, plant: DesignPlant, dt: float,
               variant: str | None = None) -> Pilot:
    """The pilot called `name`, its parameters read from `pilots` (a task's ``[pilots]``; a key its reading does not
    know is an error), designed on `plant`."""
    if name not in PILOTS:
        raise ConfigError(f"unknown pilot {name!r}; known: {', '.join(PILOTS)}")
    kind = PILOTS[name]
    if kind.has_section and not pilots.has(name):
        raise ConfigError(f"{pilots.where}: no [pilots.{name}] table: the task does not define the {name} pilot")
    section = pilots.section(name, default_empty=True)
    parameters = kind.read(section, context, variant)
    section.refuse_unknown()
    return kind.design(plant, parameters, dt)
