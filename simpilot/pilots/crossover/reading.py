"""``[pilots.crossover]`` of a task file -> the crossover axes."""

from __future__ import annotations

from ...config import Section
from ..context import PilotContext, no_variant, read_axes
from .model import CrossoverAxis


def read_axes_parameters(sec: Section, context: PilotContext, variant: str | None = None) -> list[CrossoverAxis]:
    no_variant("crossover", variant)
    sec.accept("source")  # documentation
    return [CrossoverAxis(display=display, control=control, gain=a.number("gain"),
                          lead_s=a.number("lead_s", 0.0, nonnegative=True),
                          lag_s=a.number("lag_s", 0.0, nonnegative=True),
                          delay_s=a.number("delay_s", nonnegative=True))
            for a, display, control in read_axes(sec, context, "crossover")]
