"""The hover display a person flies seed 001's task by (a loop sink, drawn as the HUD is: `hud.Hud`).

Left, a top view of the deck's hover point: the helicopter symbol at (rail-rail, bow-stern) error, heading
drawn as its nose; the view spans +- `position_range_ft`. Right, a height scale: the helicopter's height
above the landing pad (the error the pilot sees) against the pad at the centre, the deck's heave beside it.
Centre top, an attitude indicator: the horizon tilted by bank and displaced by pitch, and the deck's line
tilted by the ship's roll and pitch, as the scene shows them. Text as the HUD's.
"""

from __future__ import annotations

import math

import numpy as np
import pygame

from .hud import BACKGROUND, HORIZON, RETICLE, TARGET, TEXT, Hud
from .hud_spec import HoverSpec, HudSpec

DECK = (170, 140, 100)
#: attitude indicator: radius (px) and pixels per degree of pitch
BALL_PX, PX_PER_DEG = 110, 6.0


class HoverDisplay(Hud):
    INSTRUCTION = "hold the hover point over the deck at the pad's height"

    def __init__(self, surface: pygame.Surface, spec: HoverSpec, **kw):
        super().__init__(surface, spec, **kw)
        w, h = surface.get_size()
        self.view_centre = np.array([w * 0.33, h * 0.58])
        self.view_half_px = min(w, h) * 0.32
        self.scale_x, self.ball_centre = w * 0.80, np.array([w * 0.5, h * 0.2])

    def position_px(self, rail_rail_ft: float, bow_stern_ft: float) -> tuple[int, int]:
        """The top view's pixel of a position error (rail-rail right, bow-stern up), held at the view's edge."""
        r = self.spec.position_range_ft
        x, y = np.clip(np.array([rail_rail_ft, bow_stern_ft]) / r, -1, 1) * self.view_half_px
        return int(round(self.view_centre[0] + x)), int(round(self.view_centre[1] - y))

    def height_px(self, height_ft: float) -> int:
        h = self.surface.get_size()[1]
        half = h * 0.32
        return int(round(h * 0.58 - np.clip(height_ft / self.spec.height_range_ft, -1, 1) * half))

    def _resting(self) -> None:
        self._top_view({role: 0.0 for role in ("rail_rail", "bow_stern", "heading")})

    def draw(self, at: dict[str, float], t_s: float) -> None:
        self.surface.fill(BACKGROUND)
        self._top_view(at)
        self._height(at["height"], at["ship_heave"])
        if self.spec.bank or self.spec.pitch:
            self._attitude_ball(at["bank"], at["pitch"], at["ship_roll"], at["ship_pitch"])
        self._text(t_s)

    def _top_view(self, at: dict[str, float]) -> None:
        c, half = self.view_centre, self.view_half_px
        pygame.draw.rect(self.surface, RETICLE, (c[0] - half, c[1] - half, 2 * half, 2 * half), 1)
        pygame.draw.line(self.surface, DECK, (c[0] - half, c[1] + half), (c[0] + half, c[1] - half), 2)  # deck marking
        pygame.draw.circle(self.surface, RETICLE, c.astype(int), 8, 2)  # the hover point
        x, y = self.position_px(at["rail_rail"], at["bow_stern"])
        psi = math.radians(at["heading"])
        nose = (x + 18 * math.sin(psi), y - 18 * math.cos(psi))
        pygame.draw.circle(self.surface, TARGET, (x, y), 7)
        pygame.draw.line(self.surface, TARGET, (x, y), nose, 3)
        self._write(f"+-{self.spec.position_range_ft:g} ft", (int(c[0] - half), int(c[1] + half + 6)))

    def _height(self, height_ft: float, heave_ft: float) -> None:
        x = self.scale_x
        top, bottom = self.height_px(self.spec.height_range_ft), self.height_px(-self.spec.height_range_ft)
        pygame.draw.line(self.surface, RETICLE, (x, top), (x, bottom), 2)
        pygame.draw.line(self.surface, RETICLE, (x - 20, self.height_px(0.0)), (x + 20, self.height_px(0.0)), 2)  # pad
        pygame.draw.line(
            self.surface, DECK, (x + 30, self.height_px(-heave_ft)), (x + 60, self.height_px(-heave_ft)), 3
        )
        y = self.height_px(height_ft)
        pygame.draw.polygon(self.surface, TARGET, [(x - 30, y - 8), (x - 30, y + 8), (x - 12, y)])
        self._write(f"height above pad +-{self.spec.height_range_ft:g} ft", (int(x - 90), int(bottom + 6)))

    def _attitude_ball(self, bank_deg: float, pitch_deg: float, ship_roll_deg: float, ship_pitch_deg: float) -> None:
        c = self.ball_centre
        pygame.draw.circle(self.surface, HORIZON, c.astype(int), BALL_PX, 1)
        for angle, offset, colour in (
            (bank_deg, pitch_deg, HORIZON),
            (bank_deg - ship_roll_deg, pitch_deg - ship_pitch_deg, DECK),
        ):
            phi = math.radians(angle)
            along, down = np.array([math.cos(phi), -math.sin(phi)]), np.array([math.sin(phi), math.cos(phi)])
            foot = c + down * np.clip(offset * PX_PER_DEG, -BALL_PX, BALL_PX)
            pygame.draw.line(self.surface, colour, foot - along * BALL_PX * 0.9, foot + along * BALL_PX * 0.9, 2)
        pygame.draw.line(self.surface, TEXT, c - (30, 0), c + (30, 0), 3)  # the aircraft's wings


def display_for(spec: HudSpec | HoverSpec) -> type[Hud]:
    """The display a task's ``[hud]`` asks for: the hover display, or the gunsight HUD."""
    return HoverDisplay if isinstance(spec, HoverSpec) else Hud
