"""The head-up display a person flies by, drawn by pygame (a loop sink, decoupled from the tick rate).

Seed 000 Sec. 3-4: a gunsight reticle of 50 mil radius with 10 mil tick marks (one tick is the OCM's
indifference threshold), driven in elevation by the disturbance; the target symbol placed by the line
of sight to the target. The tick marks are drawn along the reticle's horizontal and vertical diameters,
every `tick_mil` (the seed names the spacing, not the layout). All in the boresight frame, in visual angle:
the window's centre is the boresight, and a direction is drawn where it meets the screen of the display file
(`screen.Screen.offset_px`: D tan(angle) from the centre, D the eye's distance). Attitude: a horizon line (through the point
`pitch` below the boresight, tilted by `bank`) and a bank pointer on a scale at the top. Text: the run
timer, the countdown to the scoring window, progress, the input device.

Frames are drawn every 1 / `frame_hz` of wall-clock time (about 60 Hz against the loop's 100 Hz), in the
loop's thread after the tick's controls, so drawing shares each tick's slack (`benchmarks/realtime.py`
measures that the ticks keep their deadlines with it); an unpaced run (a virtual stick) is not slowed
by drawing more frames than a screen shows.
"""

from __future__ import annotations

import math
import time
from typing import Callable

import numpy as np
import pygame

from ..blocks import Stream
from .hud_spec import MIL_PER_DEG, HudSpec
from .screen import Screen
from .window import close_window, ends_run, open_window

BACKGROUND = (8, 12, 10)
RETICLE = (40, 255, 110)
TARGET = (255, 180, 0)
HORIZON = (90, 170, 255)
PREDICTOR = (255, 90, 220)
TEXT = (220, 230, 220)
FRAME_HZ = 60.0


class Hud:
    """Loop sink drawing the HUD; `countdown` before the run and `end_screen` after it."""

    INSTRUCTION = "keep the reticle on the target"

    def __init__(self, surface: pygame.Surface, spec: HudSpec, *, screen: Screen, duration_s: float, run_in_s: float,
                 device: Callable[[], str], frame_hz: float = FRAME_HZ):
        self.surface, self.spec, self.screen = surface, spec, screen
        self.signals = spec.signals
        self.duration_s, self.run_in_s, self.frame_hz = duration_s, run_in_s, frame_hz
        self.device = device  # () -> the input's notice line
        w, h = surface.get_size()
        self.centre = np.array([w / 2, h / 2])
        self.font = pygame.font.Font(None, 26)
        self.big = pygame.font.Font(None, 120)
        self.frames = 0
        self._next_frame_wall_s = 0.0
        self.dt_s = 0.01

    # --- geometry: boresight frame (visual angle) -> pixels ---------------------------------------------
    def px(self, azimuth_deg: float, elevation_deg: float) -> tuple[int, int]:
        """The pixel of a direction `azimuth_deg` right and `elevation_deg` above the boresight."""
        dx, dy = self.screen.offset_px(azimuth_deg * MIL_PER_DEG, elevation_deg * MIL_PER_DEG)
        return int(round(self.centre[0] + dx)), int(round(self.centre[1] - dy))

    def start(self, stream: Stream) -> None:
        self.dt_s = stream.dt_s
        self.frames, self._next_frame_wall_s = 0, 0.0

    def record(self, k: int, values: np.ndarray) -> None:
        now = time.perf_counter()
        if now < self._next_frame_wall_s:
            return
        self._next_frame_wall_s = max(self._next_frame_wall_s + 1.0 / self.frame_hz, now)  # no catching up
        self.draw(self.spec.roles(values[0]), k * self.dt_s)
        pygame.display.flip()
        self.frames += 1

    def _resting(self) -> None:
        """The picture behind the countdown."""
        self._reticle(0.0)

    def draw(self, at: dict[str, float], t_s: float) -> None:
        """One frame: `at` gives each of `hud_spec.ROLES` in deg (`HudSpec.roles`: trims added)."""
        self.surface.fill(BACKGROUND)
        if self.spec.attitude:
            self._attitude(at["bank"], at["pitch"])
        self._reticle(at["reticle_elevation"])
        self._target(at["target_azimuth"], at["target_elevation"])
        if self.spec.predictor_elevation:
            self._predictor(at["predictor_azimuth"], at["predictor_elevation"])
        self._text(t_s)

    def _predictor(self, azimuth_deg: float, elevation_deg: float) -> None:
        """A hollow diamond where the predictive display puts the target (held at the display's edge)."""
        w, h = self.surface.get_size()
        x, y = self.px(azimuth_deg, elevation_deg)
        x, y = min(max(x, 10), w - 11), min(max(y, 10), h - 11)
        pygame.draw.polygon(self.surface, PREDICTOR, [(x, y - 10), (x + 10, y), (x, y + 10), (x - 10, y)], 2)

    def _reticle(self, elevation_deg: float) -> None:
        cx, cy = self.px(0.0, elevation_deg)
        r = self.screen.radius_px(self.spec.reticle_radius_mil)
        pygame.draw.circle(self.surface, RETICLE, (cx, cy), int(round(r)), 2)
        pygame.draw.circle(self.surface, RETICLE, (cx, cy), 3)  # the pipper
        n = int(self.spec.reticle_radius_mil // self.spec.tick_mil)
        for i in range(1, n + (self.spec.reticle_radius_mil % self.spec.tick_mil > 0)):
            dx, dy = self.screen.offset_px(i * self.spec.tick_mil, i * self.spec.tick_mil)
            for sx in (-1, 1):
                pygame.draw.line(self.surface, RETICLE, (cx + sx * dx, cy - 5), (cx + sx * dx, cy + 5), 2)
                pygame.draw.line(self.surface, RETICLE, (cx - 5, cy + sx * dy), (cx + 5, cy + sx * dy), 2)

    def _target(self, azimuth_deg: float, elevation_deg: float) -> None:
        w, h = self.surface.get_size()
        x, y = self.px(azimuth_deg, elevation_deg)
        inside = 8 <= x < w - 8 and 8 <= y < h - 8
        x, y = min(max(x, 8), w - 9), min(max(y, 8), h - 9)  # off the display: held at its edge
        pygame.draw.circle(self.surface, TARGET, (x, y), 6 if inside else 4)
        if inside:
            pygame.draw.line(self.surface, TARGET, (x - 16, y), (x + 16, y), 3)  # wings
            pygame.draw.line(self.surface, TARGET, (x, y - 10), (x, y), 3)       # fin

    def _attitude(self, bank_deg: float, pitch_deg: float) -> None:
        """Horizon: `pitch` below the boresight along the bank-tilted vertical; bank scale and pointer."""
        phi = math.radians(bank_deg)
        along = np.array([math.cos(phi), -math.sin(phi)])   # right bank: the horizon's right end rises
        down = np.array([math.sin(phi), math.cos(phi)])
        foot = self.centre + down * self.screen.radius_px(pitch_deg * MIL_PER_DEG)
        w, h = self.surface.get_size()
        for sign in (-1, 1):  # two bars with a gap around the boresight
            a, b = foot + sign * along * 60, foot + sign * along * math.hypot(w, h)
            pygame.draw.line(self.surface, HORIZON, a, b, 2)
        scale = 0.434 * min(w, h)  # the bank scale's radius, px: inside the window's height
        for mark in (-90, -60, -45, -30, -15, 0, 15, 30, 45, 60, 90):
            m = math.radians(mark)
            p = self.centre + scale * np.array([math.sin(m), -math.cos(m)])
            q = self.centre + (scale - (14 if mark % 30 == 0 else 8)) * np.array([math.sin(m), -math.cos(m)])
            pygame.draw.line(self.surface, HORIZON, p, q, 2)
        pointer = self.centre + (scale - 18) * np.array([math.sin(-phi), -math.cos(-phi)])
        pygame.draw.circle(self.surface, HORIZON, pointer, 5)

    def _text(self, t_s: float) -> None:
        w, h = self.surface.get_size()
        if t_s < self.run_in_s:
            phase = f"run-in: scoring starts in {self.run_in_s - t_s:4.1f} s"
        else:
            phase = "scoring"
        self._write(f"t {t_s:6.1f} s of {self.duration_s:.1f} s   {phase}", (12, 10))
        self._write(self.device(), (12, h - 58))
        frac = min(1.0, t_s / self.duration_s) if self.duration_s > 0 else 1.0
        pygame.draw.rect(self.surface, TEXT, (12, h - 28, w - 24, 12), 1)
        pygame.draw.rect(self.surface, TEXT, (12, h - 28, int((w - 24) * frac), 12))

    def _write(self, text: str, at: tuple[int, int], font=None) -> None:
        self.surface.blit((font or self.font).render(text, True, TEXT), at)

    # --- before and after the run ----------------------------------------------------------------------
    def countdown(self, seconds: int) -> None:
        """`seconds`, 2, 1 over the centred reticle before the first tick (the window's close ends it:
        KeyboardInterrupt, as Ctrl-C)."""
        for left in range(seconds, 0, -1):
            until = pygame.time.get_ticks() + 1000
            while pygame.time.get_ticks() < until:
                for event in pygame.event.get():
                    if ends_run(event):
                        raise KeyboardInterrupt
                self.surface.fill(BACKGROUND)
                self._resting()
                label = self.big.render(str(left), True, TEXT)
                self.surface.blit(label, label.get_rect(center=(self.centre[0], self.centre[1] * 0.4)))
                self._write(f"{self.INSTRUCTION}; {self.duration_s:.0f} s; Esc ends the run", (12, 10))
                self._write(self.device(), (12, self.surface.get_size()[1] - 58))
                pygame.display.flip()
                pygame.time.wait(15)

    def end_screen(self, rows: list[str | tuple[str, ...]], wait_s: float) -> None:
        """The run's results; held until a key, a click or the window's close, at most `wait_s`. A row is a line
        of text (wrapped at the window's edge) or a tuple of cells, set in columns as wide as their widest cell
        (the numbers, between the first two cells and the last, right-aligned)."""
        self.surface.fill(BACKGROUND)
        w = self.surface.get_size()[0]
        cells = [r for r in rows if isinstance(r, tuple)]
        widths = [max(self.font.size(r[i])[0] for r in cells if i < len(r)) for i in range(max(map(len, cells), default=0))]
        y = 40
        for row in rows:
            if isinstance(row, tuple):
                x = 40
                for i, (cell, width) in enumerate(zip(row, widths)):
                    right = 1 < i < len(row) - 1  # the numbers
                    self._write(cell, (x + (width - self.font.size(cell)[0] if right else 0), y))
                    x += width + 24
                y += 30
                continue
            for line in self._wrapped(row, w - 80):
                self._write(line, (40, y))
                y += 30
        pygame.display.flip()
        _hold(wait_s, esc_interrupts=False)

    def _wrapped(self, text: str, width_px: int) -> list[str]:
        """`text` in lines no wider than `width_px` (broken at spaces; a word wider than that stands alone)."""
        lines, line = [], ""
        for word in text.split(" "):
            trial = f"{line} {word}" if line else word
            if line and self.font.size(trial)[0] > width_px:
                lines.append(line)
                line = word
            else:
                line = trial
        return lines + [line]

    def close(self) -> None:
        """The window is the fly command's to close."""


def message_screen(title: str, screen: Screen, lines: list[str], wait_s: float) -> None:
    """A window of its own showing `lines` (a study's break) until a key, a click or `wait_s` (Esc or closing
    it: KeyboardInterrupt, as Ctrl-C)."""
    surface = open_window(title, screen)
    try:
        font = pygame.font.Font(None, 40)
        surface.fill(BACKGROUND)
        for i, line in enumerate(lines):
            label = font.render(line, True, TEXT)
            surface.blit(label, label.get_rect(center=(surface.get_width() / 2, surface.get_height() / 3 + 50 * i)))
        pygame.display.flip()
        _hold(wait_s, esc_interrupts=True)
    finally:
        close_window()


def _hold(wait_s: float, esc_interrupts: bool) -> None:
    """Keep what is on screen until a key, a click or the window's close, at most `wait_s`; with `esc_interrupts`
    Esc or the close is KeyboardInterrupt (as Ctrl-C) instead."""
    until = pygame.time.get_ticks() + int(wait_s * 1000)
    while pygame.time.get_ticks() < until:
        for event in pygame.event.get():
            if esc_interrupts and ends_run(event):
                raise KeyboardInterrupt
            if event.type in (pygame.QUIT, pygame.KEYDOWN, pygame.MOUSEBUTTONDOWN):
                return
        pygame.time.wait(30)
