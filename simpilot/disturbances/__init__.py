"""Forcing functions: a shaping filter, flown as a sum of sines or as the filtered noise itself."""

from __future__ import annotations

from ..catalogue import DISTURBANCE_KINDS as KINDS
from ..errors import ConfigError
from .filtered_noise import FilteredNoise
from .shaping_filter import ShapingFilter
from .sines import SinesDesign, SumOfSines, design_sines

def make_disturbance(kind: str, filt: ShapingFilter, sines: SinesDesign, dt: float) -> SumOfSines | FilteredNoise:
    """The disturbance block of `kind` for the filter (and its sines design)."""
    if kind == "sum_of_sines":
        return SumOfSines(filt, sines, dt)
    if kind == "filtered_noise":
        return FilteredNoise(filt, dt)
    raise ConfigError(f"unknown disturbance kind {kind!r}; known: {', '.join(KINDS)}")


__all__ = ["KINDS", "FilteredNoise", "ShapingFilter", "SinesDesign", "SumOfSines", "design_sines", "make_disturbance"]
