"""What `simpilot predict --pilot crossover` says of the channels."""

from __future__ import annotations

from ...plant import DesignPlant
from .block import CrossoverPilot


def report(pilot: CrossoverPilot, plant: DesignPlant, variant: str | None) -> list[str]:
    lines = ["  crossover-model channels Y_p = K (T_L s + 1) / (T_I s + 1) e^(-tau s):"]
    for a in pilot.axes:
        lines.append(f"    {a.display} -> {a.control}: K {a.gain:g}, T_L {a.lead_s:g} s, T_I {a.lag_s:g} s, "
                     f"tau {a.delay_s:g} s")
    return lines
