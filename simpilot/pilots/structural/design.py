"""The structural pilot of a task: every axis designed by the rule (`rule`), the remnants scaled by
the switch-averaged prediction (`prediction`), the multi-axis loop checked with the switches held."""

from __future__ import annotations

import itertools

import numpy as np

from ...errors import NumericalError
from ...plant import DesignPlant
from .block import StructuralAxesPilot, StructuralPilot
from .model import StructuralModel
from .prediction import averaged_prediction
from .reading import StructuralSettings
from .rule import axis_plant, design_axis, displaced_plants


def design(plant: DesignPlant, settings: StructuralSettings, dt: float) -> StructuralAxesPilot:
    """Each axis designed by the rule; each remnant scaled by the running error variance from its
    averaged-loop closure value, or held at the remnant-free variance where there is no closure; the
    loop checked in every combination of held switch positions."""
    rule = settings.rule
    designs = []
    for display, control in settings.axes:
        nominal = axis_plant(plant, display, control, dt)
        displaced = displaced_plants(plant, nominal, display, control, dt, rule.sight)
        designs.append((display, control, design_axis(nominal, settings.rows, dt, rule, displaced)))
    switching = dict(dwell_1_s=settings.dwell_1_s, dwell_0_min_s=settings.dwell_0_min_s)
    time_constant = settings.remnant_variance_time_constant_s

    def axes(variances=None, running=None):
        return [StructuralPilot(StructuralModel(d.params), d.element(), dt, display, control, **switching,
                                variance_time_constant_s=time_constant if running is None or running[i] else np.inf,
                                initial_error_variance=1.0 if variances is None else float(variances[i]),
                                display_offset=None if (y0 := plant.display_offsets([display])) is None else float(y0[0]))
                for i, (display, control, d) in enumerate(designs)]

    prediction = averaged_prediction(plant, [a.axis for a in axes()])
    pilot = StructuralAxesPilot(axes(prediction.error_variance, prediction.running), plant.controls,
                                designs=tuple(d for _, _, d in designs), prediction=prediction, plant=plant,
                                slowest_mode_rad_s=settings.rule.slowest_mode_rad_s)
    dwell_max = settings.dwell_1_s[1]
    for positions in itertools.product((0, 1), repeat=len(designs)):
        rate = pilot.growth_rates[positions] = pilot.growth_rate(plant, positions)
        # error tracking (all switches at 0, where they spend most time) must be stable; a combination
        # with switches at 1 lasts at most one dwell and may not double a mode within it
        limit = 0.0 if not any(positions) else np.log(2) / dwell_max
        if rate >= limit:
            raise NumericalError(f"structural pilot: the designed loop with switch positions {positions} grows at "
                                 f"{rate:.3g} 1/s (limit {limit:.3g})")
    return pilot
