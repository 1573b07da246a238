"""The laboratory compensatory display (a task's ``[hud]`` with ``kind = "compensatory"``): the error alone.

A fixed reference (two bars either side of the window's centre and a centre mark) and the error marker (a bar
with a dot) displaced from it by the error, up for a positive target elevation (right for a positive azimuth
when the task gives one), in visual angle as the HUD is (`screen.Screen`); a predictive display's symbol, the
hollow diamond, where the task gives one. Nothing else is on the screen while the run flies: no timer, no
attitude, no text (the countdown before the run and the end screen after it are the HUD's).
"""

from __future__ import annotations

import pygame

from .hud import BACKGROUND, RETICLE, TARGET, Hud

#: the reference bars' and the error marker's half width, and the reference's gap at the centre, px
REFERENCE_HALF_PX, MARKER_HALF_PX, GAP_PX = 120, 40, 50


class CompensatoryDisplay(Hud):
    INSTRUCTION = "keep the moving bar on the fixed reference"

    def _resting(self) -> None:
        self._reference()
        self._marker(0.0, 0.0)

    def draw(self, at: dict[str, float], t_s: float) -> None:
        self.surface.fill(BACKGROUND)
        self._reference()
        if self.spec.predictor_elevation:
            self._predictor(at["predictor_azimuth"], at["predictor_elevation"])
        self._marker(at["target_azimuth"], at["target_elevation"])

    def _reference(self) -> None:
        cx, cy = self.px(0.0, 0.0)
        for sign in (-1, 1):
            pygame.draw.line(self.surface, RETICLE, (cx + sign * GAP_PX, cy), (cx + sign * REFERENCE_HALF_PX, cy), 3)
        pygame.draw.line(self.surface, RETICLE, (cx, cy - 8), (cx, cy + 8), 2)

    def _marker(self, azimuth_deg: float, elevation_deg: float) -> None:
        w, h = self.surface.get_size()
        x, y = self.px(azimuth_deg, elevation_deg)
        x, y = min(max(x, MARKER_HALF_PX), w - MARKER_HALF_PX - 1), min(max(y, 4), h - 5)  # held at the edge
        pygame.draw.line(self.surface, TARGET, (x - MARKER_HALF_PX, y), (x + MARKER_HALF_PX, y), 4)
        pygame.draw.circle(self.surface, TARGET, (x, y), 5)
