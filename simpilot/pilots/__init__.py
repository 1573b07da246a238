"""Pilot models behind one registry: each kind reads its TOML section and is designed on a design plant.

``make_pilot(name, ...)`` = ``design(plant, read(section, context, variant), dt)``; every pilot is a
`blocks.Pilot`, and a linear one also gives its exact `discrete_system()`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from ..blocks import Pilot
from ..config import Section
from ..errors import ConfigError
from ..plant import DesignPlant
from . import null
from .context import PilotContext, no_variant
from .crossover import block as crossover
from .crossover import report as crossover_report
from .crossover.reading import read_axes_parameters
from .ocm import block as ocm
from .ocm import report as ocm_report
from .ocm.reading import read_parameters
from .structural import design as structural
from .structural import report as structural_report
from .structural.reading import read_settings


@dataclass(frozen=True)
class PilotKind:
    summary: str
    read: Callable[[Section, PilotContext, str | None], Any]  # [pilots.<name>] -> parameters
    design: Callable[[DesignPlant, Any, float], Pilot]       # (plant, parameters, dt) -> block
    has_section: bool = True                                 # it needs a [pilots.<name>] table
    #: what `simpilot predict` prints of the designed pilot: (pilot, plant, variant) -> lines
    report: Callable[[Any, DesignPlant, str | None], list[str]] | None = None
    #: why its runs have no remnant to fit the OCM's noises to ('' when they do: a person's, a noisy model's)
    no_remnant: str = ""


def _no_parameters(sec: Section, context: PilotContext, variant: str | None) -> None:
    no_variant("none", variant)


PILOTS = {
    "none": PilotKind("hands off: every control at trim", _no_parameters, null.design, has_section=False,
                      no_remnant="it moves no control"),
    "crossover": PilotKind("McRuer's crossover model, one channel per axis (seed 002)", read_axes_parameters,
                           crossover.design, report=crossover_report.report,
                           no_remnant="its channels add no remnant, so the OCM's noise ratios have nothing to fit"),
    "ocm": PilotKind("the Optimal Control Model (Kleinman, Baron & Levison; seed 000)", read_parameters, ocm.design,
                     report=ocm_report.report),
    "structural": PilotKind("Hess's structural model, one switching channel per axis (seed 003)", read_settings,
                            structural.design, report=structural_report.report),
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
