"""A joystick no person holds, for tests and for model pilots flown through a person's input path.

`VirtualJoystick` answers pygame's joystick calls (`get_name`, `get_numaxes`, `get_axis`,
`get_instance_id`) and is plugged in exactly as a connected joystick is (`inputs.PygameInput.plug`), so
its axes go through the same polling, axis map, dead band and logging as a real device's. Each tick its
axes are set by a script (t_s -> raw axes) or by a model pilot: the pilot's controls from the displays of
the tick, turned into raw axes by the stick map's inverse (`StickMap.raw`), as a person's hand would.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..blocks import Pilot
from .stick import StickMap

VIRTUAL_INSTANCE_ID = -1


class VirtualJoystick:
    def __init__(self, n_axes: int, *, script: Callable[[float], np.ndarray] | None = None,
                 pilot: Pilot | None = None, stick_map: StickMap | None = None):
        if (script is None) == (pilot is None):
            raise ValueError("a virtual joystick is driven by a script or by a pilot")
        if pilot is not None and (stick_map is None or tuple(pilot.controls) != stick_map.controls):
            raise ValueError("a pilot drives a virtual joystick through the stick map of its own controls")
        self.script, self.pilot, self.stick_map = script, pilot, stick_map
        self.describe = f"virtual ({pilot.name} pilot)" if pilot is not None else "virtual (script)"
        self._axes = np.zeros(n_axes)

    def get_name(self) -> str:
        return f"simpilot {self.describe}"

    def get_instance_id(self) -> int:
        return VIRTUAL_INSTANCE_ID

    def get_numaxes(self) -> int:
        return self._axes.size

    def get_axis(self, i: int) -> float:
        return float(self._axes[i])

    def reset(self, rng: np.random.Generator) -> None:
        """A driving pilot starts afresh from `rng` (its remnant draws)."""
        self._axes[:] = 0.0
        if self.pilot is not None:
            self.pilot.reset(rng, 1)

    def update(self, t_s: float, displays: np.ndarray) -> None:
        """The axes of the tick at `t_s`, from the script or from the pilot's controls for `displays` (1-D)."""
        if self.script is not None:
            self._axes[:] = np.clip(self.script(t_s), -1.0, 1.0)
        else:
            controls = self.pilot.step(displays[None, :])[0]
            self._axes[:self.stick_map.n_axes] = self.stick_map.raw(controls)

    def close(self) -> None:
        if self.pilot is not None:
            self.pilot.close()
