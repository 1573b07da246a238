"""What a pilot's TOML reading may check its names against, and the axes shared by channel pilots."""

from __future__ import annotations

from dataclasses import dataclass

from ..config import Section
from ..errors import ConfigError


@dataclass(frozen=True)
class PilotContext:
    """The task's displays (what a pilot may perceive) and controls (what it flies), in order."""

    displays: tuple[str, ...]
    controls: tuple[str, ...]


def read_axes(sec: Section, context: PilotContext, pilot: str) -> list[tuple[Section, str, str]]:
    """The ``[[pilots.<pilot>.axes]]`` of a pilot section as (section, display, control): each names one of the task's
    displays and controls, there is at least one, and no control is driven twice."""
    axes = []
    for a in sec.sections("axes"):
        display, control = a.string("display"), a.string("control")
        if display not in context.displays:
            raise ConfigError(f"{a.where}: display {display!r} is not one of the task's displays")
        if control not in context.controls:
            raise ConfigError(f"{a.where}: control {control!r} is not one of the task's controls")
        axes.append((a, display, control))
    if not axes:
        raise ConfigError(f"{sec.where}: no [[pilots.{pilot}.axes]]{sec.misspelling('axes')}")
    if len({c for _, _, c in axes}) != len(axes):
        raise ConfigError(f"{sec.where}: two axes drive the same control")
    return axes


def no_variant(name: str, variant: str | None) -> None:
    if variant is not None:
        raise ConfigError(f"pilot {name!r} has no variants (asked for {variant!r})")
