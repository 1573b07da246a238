"""Stick input from pygame: a joystick, plugged and unplugged while flying, else the mouse and arrow keys.

Every device gives raw axes in [-1, 1], read by `PygameInput.poll` once per tick and mapped to the controls
by the person pilot's `StickMap` (`stick`). The window's close button and Esc end the run as Ctrl-C does
(at a tick boundary, the log finalised).
"""

from __future__ import annotations

import math
import signal

import numpy as np
import pygame

from ..catalogue import STICK_INPUTS as INPUTS
from ..errors import ConfigError
from .stick import AXIS_NAMES, StickConfig, StickMap
from .virtual import VirtualJoystick
from .window import ends_run


#: the keys that drive raw axes without a joystick, as (key for +1, key for -1) per axis index: the arrows x and
#: y (Up pushes), W / S the z axis (a collective or throttle lever), D / A the rz axis (pedals)
KEY_AXES = (0, 1, 2, 5)
KEY_PAIRS = ((pygame.K_RIGHT, pygame.K_LEFT), (pygame.K_DOWN, pygame.K_UP), (pygame.K_w, pygame.K_s),
             (pygame.K_d, pygame.K_a))


class PygameInput:
    """The raw stick: the connected joystick whose name contains the config's `device` (the first found;
    one plugged in while flying is taken up, one pulled out hands over to the mouse), else the mouse (its
    offset from the window's centre, `travel_px` being full travel, while the pointer is in the window)
    plus the keys (`KEY_PAIRS`: the arrows, Up pushes and Down pulls; W / S a lever; D / A pedals; an axis
    ramps at `rate_per_s` while held and returns at `return_per_s`; they also stand in for the axes of
    `KEY_AXES` a joystick lacks). `virtual` is plugged in as a joystick is, and `paced=False` lets it fly
    unpaced."""

    def __init__(self, config: StickConfig, stick_map: StickMap, window: pygame.Surface, *, mode: str = "auto",
                 virtual: VirtualJoystick | None = None, paced: bool = True):
        if mode not in INPUTS:
            raise ConfigError(f"unknown input {mode!r}; known: {', '.join(INPUTS)}")
        if (mode == "virtual") != (virtual is not None):
            raise ConfigError("--input virtual takes a virtual stick (and only it does)")
        if not paced and virtual is None:
            raise ConfigError("only a virtual stick can fly unpaced: a person needs real time")
        self.config, self.stick_map, self.paced = config, stick_map, paced
        self._mode, self._centre = mode, np.array(window.get_size(), dtype=float) / 2
        self._joystick = None
        self._keys = [0.0] * len(KEY_AXES)
        self._last_t = 0.0
        self._quit_sent = False
        self.notice = ""  # the last device change, for the HUD
        pygame.joystick.init()
        if virtual is not None:
            self.plug(virtual)
        elif mode != "mouse":
            for i in range(pygame.joystick.get_count()):
                if self._joystick is None:
                    self._offer(pygame.joystick.Joystick(i))
        if mode == "joystick" and self._joystick is None:
            wanted = f" whose name contains {config.device!r}" if config.device else ""
            raise ConfigError(f"no joystick{wanted} is connected (--input joystick); connect one, or fly with "
                              "--input mouse (the mouse and arrow keys)")
        if self._joystick is None:
            self.notice = "no joystick: mouse and arrow keys"
            pygame.mouse.set_pos(*self._centre)

    @property
    def kind(self) -> str:
        if self._joystick is None:
            return "mouse and keys"
        return "virtual" if isinstance(self._joystick, VirtualJoystick) else "joystick"

    @property
    def describe(self) -> str:
        return "mouse and arrow keys" if self._joystick is None else self._joystick.get_name()

    def _offer(self, device) -> None:
        """Take up a joystick that matches the config's `device` and has the axes the map reads."""
        name = device.get_name()
        if self.config.device and self.config.device not in name:
            return
        have = device.get_numaxes()
        missing = [i for i in range(have, self.stick_map.n_axes) if i in self.stick_map.axes]
        if any(i not in KEY_AXES for i in missing):
            self.notice = f"{name}: {have} axes, the stick map reads {self.stick_map.n_axes}; ignored"
            return
        self.plug(device)
        if missing:  # the keys stand in for the axes the device lacks (a collective on W / S)
            self.notice += f" (axes {', '.join(AXIS_NAMES[i] for i in missing)} on the keys)"

    def plug(self, device) -> None:
        """Fly with `device` (a pygame joystick or a `VirtualJoystick`) from the next poll."""
        self._joystick = device
        self.notice = f"joystick: {device.get_name()}"

    def reset(self, rng: np.random.Generator) -> None:
        self._keys = [0.0] * len(KEY_AXES)
        self._last_t = 0.0
        if isinstance(self._joystick, VirtualJoystick):
            self._joystick.reset(rng)

    def _events(self) -> None:
        for event in pygame.event.get():
            if ends_run(event):
                if not self._quit_sent:  # ends the run like Ctrl-C: at a tick boundary, the log finalised
                    self._quit_sent = True
                    signal.raise_signal(signal.SIGINT)
            elif event.type == pygame.JOYDEVICEADDED and self._joystick is None and self._mode != "mouse":
                self._offer(pygame.joystick.Joystick(event.device_index))
            elif (event.type == pygame.JOYDEVICEREMOVED and self._joystick is not None
                  and event.instance_id == self._joystick.get_instance_id()):
                self.notice = f"{self._joystick.get_name()} unplugged: mouse and arrow keys"
                self._joystick = None

    def poll(self, t_s: float, displays: np.ndarray) -> np.ndarray:
        """The raw axes of this tick (`stick_map.n_axes` of them)."""
        self._events()
        n = self.stick_map.n_axes
        device = self._joystick
        keys = self._key_axes(t_s)
        if device is not None:
            if isinstance(device, VirtualJoystick):
                device.update(t_s, displays)
            have = device.get_numaxes()
            return np.array([device.get_axis(i) if i < have else keys[i] for i in range(n)])
        raw = keys
        if pygame.mouse.get_focused():
            raw[:2] += (np.array(pygame.mouse.get_pos(), dtype=float) - self._centre) / self.config.mouse_travel_px
        return np.clip(raw[:n], -1.0, 1.0)

    def _key_axes(self, t_s: float) -> np.ndarray:
        """The raw axes the keys drive (`KEY_PAIRS`), the others 0: each ramps at the key rate while its key is held
        and returns towards 0 at the return rate, within [-1, 1] (on floats: four of them, every tick)."""
        dt, self._last_t = t_s - self._last_t, t_s
        pressed = pygame.key.get_pressed()
        ramp, back = self.config.key_rate_per_s * dt, self.config.key_return_per_s * dt
        raw = np.zeros(max(self.stick_map.n_axes, max(KEY_AXES) + 1))
        for a, (plus, minus) in enumerate(KEY_PAIRS):
            held, k = pressed[plus] - pressed[minus], self._keys[a]
            k = k + held * ramp if held else k - math.copysign(min(abs(k), back), k)
            self._keys[a] = raw[KEY_AXES[a]] = min(max(k, -1.0), 1.0)
        return raw

    def close(self) -> None:
        """The run's part: a virtual stick's pilot is closed (a next run resets it); the device stays plugged."""
        if isinstance(self._joystick, VirtualJoystick):
            self._joystick.close()
