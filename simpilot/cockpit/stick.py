"""The stick: which device axis drives which control, with inversion, dead band and full-scale travel.

Every input device gives raw axes in [-1, 1] (a joystick's as pygame reads them; the mouse and the arrow
keys as axes x and y; the tests' virtual joystick likewise), and one `StickMap` turns them into the task's
controls (in, or the control's own unit):

    u = s * full_scale * sign(r) * max(0, |r| - d) / (1 - d),   s = -1 when inverted, d the dead band,

so the map is continuous, full travel gives full scale, and a model pilot driving a virtual stick is
reproduced exactly through its inverse (`StickMap.raw`) wherever |u| is below full scale.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..config import did_you_mean, read_toml
from ..errors import ConfigError

#: SDL's joystick axes in HID usage order (a device numbers those it has in this order)
AXIS_NAMES = ("x", "y", "z", "rx", "ry", "rz", "slider", "dial")
DEFAULT_STICK = "stick.toml"


@dataclass(frozen=True)
class Axis:
    control: str
    axis: int        # the device axis index (AXIS_NAMES)
    invert: bool
    dead_band: float
    full_scale: float


@dataclass(frozen=True)
class StickConfig:
    path: str
    text: str
    device: str               # a joystick whose name contains it ("" = any)
    axes: tuple[Axis, ...]
    mouse_travel_px: float
    key_rate_per_s: float
    key_return_per_s: float


def default_stick_path() -> Path:
    return Path(str(resources.files(__package__) / DEFAULT_STICK))


def load_stick(path: str | Path | None = None) -> StickConfig:
    """A stick file (`DEFAULT_STICK` when None): every name and number checked, unknown keys refused."""
    path = Path(path) if path is not None else default_stick_path()
    root, text = read_toml(path)
    stick, mouse, keys = root.section("stick"), root.section("mouse"), root.section("keyboard")
    axes, seen = [], set()
    for sec in root.sections("axes"):
        control, name = sec.name("control"), sec.name("axis")
        if name not in AXIS_NAMES:
            raise ConfigError(f"{sec.where}: unknown axis {name!r}{did_you_mean(name, AXIS_NAMES)} "
                              f"(known: {', '.join(AXIS_NAMES)})")
        if control in seen:
            raise ConfigError(f"{sec.where}: control {control!r} is given an axis twice")
        seen.add(control)
        dead_band = sec.number("dead_band", nonnegative=True)
        if dead_band >= 1:
            raise ConfigError(f"{sec.where}: 'dead_band' = {dead_band} must be below 1 (a fraction of the travel)")
        axes.append(Axis(control, AXIS_NAMES.index(name), sec.boolean("invert", False), dead_band,
                         sec.number("full_scale", positive=True)))
    config = StickConfig(str(path), text, stick.string("device", ""), tuple(axes),
                         mouse.number("travel_px", positive=True), keys.number("rate_per_s", positive=True),
                         keys.number("return_per_s", positive=True))
    root.refuse_unknown()
    return config


class StickMap:
    """A stick config's axes for a task's controls: raw device axes -> controls (in), and back."""

    def __init__(self, config: StickConfig, controls: tuple[str, ...]):
        self.config = config
        by_control = {a.control: a for a in config.axes}
        self.controls = tuple(controls)
        unmapped = [c for c in controls if c not in by_control]
        if unmapped:
            raise ConfigError(f"{config.path}: no axis drives the task's control{'s' if len(unmapped) > 1 else ''} "
                              f"{', '.join(unmapped)} (it flies {', '.join(controls)}); give each an [[axes]] entry "
                              f"in a stick file (--stick FILE), e.g. control = {unmapped[0]!r}, axis = \"slider\"")
        mapped = [by_control[c] for c in controls]  # in the task's order
        self.axes = np.array([a.axis for a in mapped])
        self._scale = np.array([(-1.0 if a.invert else 1.0) * a.full_scale for a in mapped])
        self._dead = np.array([a.dead_band for a in mapped])
        self.n_axes = int(self.axes.max()) + 1  # a device needs at least this many

    def apply(self, raw: np.ndarray) -> np.ndarray:
        """Controls (in) from the device's raw axes (at least `n_axes` of them, each clipped to [-1, 1])."""
        r = np.clip(raw[self.axes], -1.0, 1.0)
        return self._scale * np.sign(r) * np.maximum(np.abs(r) - self._dead, 0.0) / (1 - self._dead)

    def raw(self, controls_in: np.ndarray) -> np.ndarray:
        """The raw axes (`n_axes`, clipped to [-1, 1]) that `apply` maps to `controls_in`: its inverse, outside
        the dead band (zero stays at centre)."""
        x = controls_in / self._scale
        out = np.zeros(self.n_axes)
        out[self.axes] = np.clip(np.sign(x) * (self._dead + (1 - self._dead) * np.abs(x)) * (x != 0), -1.0, 1.0)
        return out
