"""The hover display a person flies seed 001's task by (a loop sink, drawn as the HUD is: `hud.Hud`).

Four instruments side by side, none over another, each with its scale, ticks and units, and a legend under
them that names every symbol:

- left, a top view of the deck: the hover point at the centre, the ship's centreline through it (bow up), the
  helicopter at its (rail-rail right, bow-stern up) error with its nose along its heading; ticks every
  `position_tick_ft`, the view spanning +- `position_range_ft`;
- centre, an attitude indicator: the horizon tilted by bank and displaced by pitch (pitch lines every 5 deg,
  bank marks on its rim), and the deck's line tilted by the ship's roll and pitch relative to it, drawn
  shorter and with end marks so that both show when the ship is still;
- right, a height scale: the helicopter's height above the landing pad (the error the pilot sees) against
  the pad at the centre, the deck's heave beside it, ticks every 5 ft;
- top, a heading tape: the heading under a fixed pointer, ticks every 5 deg, labels every 10 deg.

The instruments' sizes are fractions of the window; their scales are in ft and deg, not visual angle (they
are instruments, not a view of the world).
"""

from __future__ import annotations

import math

import numpy as np
import pygame

from .compensatory_display import CompensatoryDisplay
from .hud import BACKGROUND, HORIZON, RETICLE, TARGET, TEXT, Hud
from .hud_spec import HoverSpec, HudSpec

DECK = (170, 140, 100)
DIM = (120, 130, 120)
#: the attitude indicator's pitch scale, px per deg of the ball's radius / 17.5 deg
PITCH_SPAN_DEG = 17.5
#: the heading tape: the half span shown, deg
HEADING_SPAN_DEG = 30.0
#: top view ticks, ft; height scale ticks, ft
POSITION_TICK_FT, HEIGHT_TICK_FT = 10.0, 5.0


class HoverDisplay(Hud):
    INSTRUCTION = "hold the hover point over the deck at the pad's height"

    def __init__(self, surface: pygame.Surface, spec: HoverSpec, **kw):
        super().__init__(surface, spec, **kw)
        w, h = surface.get_size()
        self.small = pygame.font.Font(None, 20)
        top = 0.15 * h  # below the timer line and the heading tape
        side = min(0.45 * w, 0.60 * h)
        self.view_centre = np.array([0.07 * w + side / 2, top + side / 2])
        self.view_half_px = side / 2
        self.scale_x, self.scale_top, self.scale_bottom = 0.86 * w, top, top + side
        self.ball_radius = min(0.105 * w, 0.2 * side)
        self.ball_centre = np.array([0.07 * w + side + 0.05 * w + self.ball_radius, top + 0.05 * h + self.ball_radius])
        self.tape = (0.34 * w, 0.70 * w, 0.085 * h)  # left, right, baseline y
        self.legend_top = top + side + 62

    def position_px(self, rail_rail_ft: float, bow_stern_ft: float) -> tuple[int, int]:
        """The top view's pixel of a position error (rail-rail right, bow-stern up), held at the view's edge."""
        r = self.spec.position_range_ft
        x, y = np.clip(np.array([rail_rail_ft, bow_stern_ft]) / r, -1, 1) * self.view_half_px
        return int(round(self.view_centre[0] + x)), int(round(self.view_centre[1] - y))

    def height_px(self, height_ft: float) -> int:
        """The height scale's pixel row of a height above the pad, held at the scale's ends."""
        mid, half = (self.scale_top + self.scale_bottom) / 2, (self.scale_bottom - self.scale_top) / 2
        return int(round(mid - np.clip(height_ft / self.spec.height_range_ft, -1, 1) * half))

    def _resting(self) -> None:
        self._top_view({role: 0.0 for role in ("rail_rail", "bow_stern", "heading")})

    def draw(self, at: dict[str, float], t_s: float) -> None:
        self.surface.fill(BACKGROUND)
        self._top_view(at)
        self._height(at["height"], at["ship_heave"])
        if self.spec.bank or self.spec.pitch:
            self._attitude_ball(at["bank"], at["pitch"], at["ship_roll"], at["ship_pitch"])
        if self.spec.heading:
            self._heading(at["heading"])
        self._legend()
        self._text(t_s)

    def _label(self, text: str, at: tuple[float, float], anchor: str = "center", colour=TEXT) -> None:
        label = self.small.render(text, True, colour)
        self.surface.blit(label, label.get_rect(**{anchor: (int(at[0]), int(at[1]))}))

    def _top_view(self, at: dict[str, float]) -> None:
        c, half, r = self.view_centre, self.view_half_px, self.spec.position_range_ft
        left, top, bottom = c[0] - half, c[1] - half, c[1] + half
        pygame.draw.rect(self.surface, DIM, (left, top, 2 * half, 2 * half), 1)
        for y in np.arange(top, bottom, 12):  # the ship's centreline, dashed, bow up
            pygame.draw.line(self.surface, DECK, (c[0], y), (c[0], min(y + 6, bottom)), 1)
        self._label("bow", (c[0] + 6, top + 4), "topleft", DECK)
        n = int(r // POSITION_TICK_FT)
        for i in range(-n, n + 1):
            d = i * POSITION_TICK_FT / r * half
            pygame.draw.line(self.surface, DIM, (c[0] + d, bottom), (c[0] + d, bottom + 6), 1)
            pygame.draw.line(self.surface, DIM, (left - 6, c[1] - d), (left, c[1] - d), 1)
            self._label(f"{i * POSITION_TICK_FT:+.0f}" if i else "0", (c[0] + d, bottom + 16))
            self._label(f"{i * POSITION_TICK_FT:+.0f}" if i else "0", (left - 9, c[1] - d), "midright")
        self._label("rail-rail, ft (starboard +)", (c[0], bottom + 34))
        self._label("bow-stern ft", (left, top - 12), "midleft")
        pygame.draw.circle(self.surface, RETICLE, c.astype(int), 8, 2)  # the hover point
        x, y = self.position_px(at["rail_rail"], at["bow_stern"])
        psi = math.radians(at["heading"])
        pygame.draw.circle(self.surface, TARGET, (x, y), 7)
        pygame.draw.line(self.surface, TARGET, (x, y), (x + 18 * math.sin(psi), y - 18 * math.cos(psi)), 3)

    def _height(self, height_ft: float, heave_ft: float) -> None:
        x, top, bottom = self.scale_x, self.scale_top, self.scale_bottom
        pygame.draw.line(self.surface, DIM, (x, top), (x, bottom), 2)
        n = int(self.spec.height_range_ft // HEIGHT_TICK_FT)
        for i in range(-n, n + 1):
            y = self.height_px(i * HEIGHT_TICK_FT)
            pygame.draw.line(self.surface, DIM, (x - 5, y), (x + 5, y), 1)
            self._label(f"{i * HEIGHT_TICK_FT:+.0f}" if i else "0", (x + 48, y), "midleft")
        pygame.draw.line(self.surface, RETICLE, (x - 22, self.height_px(0.0)), (x + 22, self.height_px(0.0)), 3)  # pad
        pygame.draw.line(self.surface, DECK, (x + 12, self.height_px(-heave_ft)), (x + 40, self.height_px(-heave_ft)), 3)
        y = self.height_px(height_ft)
        pygame.draw.polygon(self.surface, TARGET, [(x - 30, y - 8), (x - 30, y + 8), (x - 12, y)])
        self._label("height above pad, ft", (x, top - 12))

    def _attitude_ball(self, bank_deg: float, pitch_deg: float, ship_roll_deg: float, ship_pitch_deg: float) -> None:
        c, R = self.ball_centre, self.ball_radius
        per_deg = R / PITCH_SPAN_DEG
        pygame.draw.circle(self.surface, DIM, c.astype(int), int(R), 1)
        for mark in (-60, -45, -30, -20, -10, 0, 10, 20, 30, 45, 60):  # bank marks on the rim, 0 at the top
            m = math.radians(mark)
            u = np.array([math.sin(m), -math.cos(m)])
            pygame.draw.line(self.surface, DIM, c + u * R, c + u * (R + (10 if mark % 30 == 0 else 6)), 1)
        phi = math.radians(bank_deg)
        along, down = np.array([math.cos(phi), -math.sin(phi)]), np.array([math.sin(phi), math.cos(phi)])
        u = np.array([math.sin(-phi), -math.cos(-phi)])
        pygame.draw.polygon(self.surface, HORIZON, [c + u * R, c + u * (R - 12) + along * 6, c + u * (R - 12) - along * 6])
        horizon = c + down * np.clip(pitch_deg * per_deg, -R, R)
        pygame.draw.line(self.surface, HORIZON, horizon - along * R * 0.9, horizon + along * R * 0.9, 2)
        for ladder in (-15, -10, -5, 5, 10, 15):  # pitch lines every 5 deg above (+) and below (-) the horizon
            p = horizon - down * ladder * per_deg
            if np.linalg.norm(p - c) < R * 0.85:
                half = R * (0.25 if ladder % 10 == 0 else 0.15)
                pygame.draw.line(self.surface, HORIZON, p - along * half, p + along * half, 1)
                if ladder % 10 == 0:
                    self._label(f"{abs(ladder)}", p + along * (half + 12), colour=HORIZON)
        deck_phi = math.radians(bank_deg - ship_roll_deg)
        d_along = np.array([math.cos(deck_phi), -math.sin(deck_phi)])
        d_down = np.array([math.sin(deck_phi), math.cos(deck_phi)])
        deck = c + d_down * np.clip((pitch_deg - ship_pitch_deg) * per_deg, -R, R)
        pygame.draw.line(self.surface, DECK, deck - d_along * R * 0.5, deck + d_along * R * 0.5, 4)
        for end in (-1, 1):  # the deck's edges
            e = deck + end * d_along * R * 0.5
            pygame.draw.line(self.surface, DECK, e, e + d_down * 10, 3)
        pygame.draw.line(self.surface, TEXT, c - (30, 0), c - (10, 0), 3)  # the aircraft's wings
        pygame.draw.line(self.surface, TEXT, c + (10, 0), c + (30, 0), 3)
        pygame.draw.circle(self.surface, TEXT, c.astype(int), 3)
        self._label("attitude, deg: pitch lines 5, bank marks 10", (c[0], c[1] + R + 22))

    def _heading(self, heading_deg: float) -> None:
        left, right, y = self.tape
        mid, per_deg = (left + right) / 2, (right - left) / (2 * HEADING_SPAN_DEG)
        pygame.draw.line(self.surface, DIM, (left, y), (right, y), 1)
        first = math.ceil((heading_deg - HEADING_SPAN_DEG) / 5) * 5
        for mark in range(first, int(heading_deg + HEADING_SPAN_DEG) + 1, 5):
            x = mid + (mark - heading_deg) * per_deg
            pygame.draw.line(self.surface, DIM, (x, y), (x, y - (10 if mark % 10 == 0 else 5)), 1)
            if mark % 10 == 0:
                self._label(f"{mark % 360:03d}", (x, y - 20))
        pygame.draw.polygon(self.surface, TARGET, [(mid, y + 2), (mid - 7, y + 13), (mid + 7, y + 13)])
        self._label("heading, deg", (right + 12, y - 8), "midleft")

    def _legend(self) -> None:
        """What each symbol is, three to a row under the instruments."""
        w = self.surface.get_size()[0]
        entries = [("dot", TARGET, "helicopter (its line: the nose)"), ("ring", RETICLE, "hover point over the deck"),
                   ("dash", DECK, "ship's centreline, bow up"), ("line", HORIZON, "horizon (and pitch lines)"),
                   ("deck", DECK, "deck, rolled and pitched"), ("wings", TEXT, "the aircraft (attitude)"),
                   ("triangle", TARGET, "height above the pad"), ("bar", RETICLE, "the pad"),
                   ("bar", DECK, "deck heave")]
        for i, (symbol, colour, text) in enumerate(entries):
            x, y = 0.07 * w + (i % 3) * 0.31 * w, self.legend_top + (i // 3) * 22
            s = np.array([x + 12, y])
            if symbol == "dot":
                pygame.draw.circle(self.surface, colour, s.astype(int), 5)
            elif symbol == "ring":
                pygame.draw.circle(self.surface, colour, s.astype(int), 6, 2)
            elif symbol == "dash":
                pygame.draw.line(self.surface, colour, s - (0, 8), s - (0, 2), 1)
                pygame.draw.line(self.surface, colour, s + (0, 2), s + (0, 8), 1)
            elif symbol == "triangle":
                pygame.draw.polygon(self.surface, colour, [s - (6, 6), s + (-6, 6), s + (6, 0)])
            else:  # a line of some weight
                weight = {"line": 2, "deck": 4, "wings": 3, "bar": 3}[symbol]
                pygame.draw.line(self.surface, colour, s - (12, 0), s + (12, 0), weight)
            self._label(text, (x + 32, y), "midleft")


def display_for(spec: HudSpec | HoverSpec) -> type[Hud]:
    """The display a task's ``[hud]`` asks for: the hover display, the compensatory display, or the gunsight HUD."""
    if isinstance(spec, HoverSpec):
        return HoverDisplay
    return CompensatoryDisplay if spec.compensatory else Hud
