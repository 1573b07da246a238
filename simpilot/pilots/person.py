"""A person at the stick (`simpilot fly`): each tick the input's raw axes, mapped to the controls.

The pilot declares the task's displays (what its HUD shows them, and what a model pilot driving a virtual
stick perceives) and the controls its stick map drives; it needs the wall clock (a person's hand) unless
its input is a virtual stick flown unpaced, flies one replica, and predicts nothing. Its `telemetry()` is
the raw stick of every tick (each axis the map reads, and whether a joystick or the mouse and keys gave
it), which the log keeps beside the controls (`/simpilot/stick`).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ..blocks import Needs
from ..cockpit.stick import AXIS_NAMES, StickMap

#: the `device` column of the raw stick: what gave the tick's axes
DEVICE_CODES = {"mouse and keys": 0.0, "joystick": 1.0, "virtual": 2.0}


class StickInput(Protocol):
    """Where the raw axes come from (`cockpit.inputs.PygameInput`)."""

    paced: bool  # it needs real time (anything but an unpaced virtual stick)
    kind: str    # a DEVICE_CODES key: what gives the axes now
    describe: str

    def reset(self, rng: np.random.Generator) -> None: ...

    def poll(self, t_s: float, displays: np.ndarray) -> np.ndarray:
        """The raw axes in [-1, 1] at `t_s` (at least the stick map's `n_axes`); `displays` (1-D) are the
        tick's displays, for a virtual stick driven by a model pilot."""

    def close(self) -> None: ...


class PersonPilot:
    name = "person"

    def __init__(self, displays: tuple[str, ...], stick_map: StickMap, stick: StickInput, dt_s: float,
                 screen: dict | None = None):
        self.displays, self.controls = tuple(displays), stick_map.controls
        self.stick_map, self.stick, self.dt = stick_map, stick, dt_s
        self.screen = screen  # the display's geometry (`Screen.geometry`), recorded with the parameters
        #: who moves the stick: a person, or a model pilot through the virtual stick (its runs are not people's)
        self.operator = "virtual" if stick.kind == "virtual" else "person"
        self.needs = Needs(realtime=stick.paced, max_replicas=1)
        self._raw: list[np.ndarray] = []
        self._device: list[float] = []

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None:
        self.stick.reset(rng)
        self._raw, self._device = [], []

    def step(self, displays: np.ndarray) -> np.ndarray:
        raw = self.stick.poll(len(self._raw) * self.dt, displays[0])[:self.stick_map.n_axes]
        self._raw.append(raw.copy())
        self._device.append(DEVICE_CODES[self.stick.kind])
        return self.stick_map.apply(raw)[None, :]

    def telemetry(self) -> dict[str, dict[str, np.ndarray]]:
        """The raw stick of every tick flown: ``{"stick": {"y_raw": ..., "x_raw": ..., "device": ...}}``."""
        raw = np.array(self._raw).reshape(len(self._raw), self.stick_map.n_axes)
        columns = {f"{AXIS_NAMES[i]}_raw": raw[:, i] for i in sorted(set(self.stick_map.axes.tolist()))}
        return {"stick": columns | {"device": np.array(self._device)}}

    def predict(self, plant) -> None:
        """A person has no model prediction (`simpilot fit` estimates one from the log)."""
        return None

    def parameters(self) -> dict:
        config = self.stick_map.config
        return {"operator": self.operator, "input": self.stick.describe, "stick_file": config.path,
                "stick_toml": config.text, "device_codes": DEVICE_CODES, "display": self.screen}

    def close(self) -> None:
        self.stick.close()
