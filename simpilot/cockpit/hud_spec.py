"""A task's ``[hud]`` table: which signals place the head-up display's symbols (seed 000 Sec. 3).

The display is drawn in the pursuer's boresight frame, in mil (milliradians: the seed's 50 mil reticle
radius is its 2.87 deg): the target symbol at (azimuth, elevation) of the line of sight, the reticle
displaced from the boresight in elevation by the disturbance (the seed's reticle "driven in elevation
by a sum-of-thirteen sine waves"), so that the displayed error is target minus reticle. Attitude is drawn
as a horizon line and a bank scale from bank and pitch plus their trim values (a linear vehicle's
outputs are perturbations about its trimmed turn). Only the target's elevation is required.

``kind = "compensatory"`` asks for a laboratory compensatory display instead (`compensatory_display`): a
fixed reference and the error marker moving from it (the target's elevation, and azimuth if given), a
predictor symbol where a predictive display gives one, and nothing else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import Section

MIL_PER_DEG = 1000.0 * math.pi / 180.0
#: what places the symbols, in this order: the target (right, up), the reticle (up), attitude, a predictor
#: symbol (where a predictive display puts the target once the controls given have acted: seed 002)
ROLES = ("target_azimuth", "target_elevation", "reticle_elevation", "bank", "pitch", "predictor_azimuth",
         "predictor_elevation")


@dataclass(frozen=True)
class HudSpec:
    target_elevation: str        # signal, deg: the target above the boresight
    target_azimuth: str = ""     # signal, deg: the target right of the boresight ("": 0)
    reticle_elevation: str = ""  # signal, deg: the reticle above the boresight (the disturbance; "": 0)
    bank: str = ""               # signal, deg: right wing down positive ("" with no pitch: no attitude drawn)
    pitch: str = ""              # signal, deg: nose up positive
    predictor_azimuth: str = ""    # signal, deg: the predictor symbol right of the boresight ("": 0)
    predictor_elevation: str = ""  # signal, deg: the predictor symbol above the boresight ("": no symbol)
    bank_trim_deg: float = 0.0   # added to `bank` (the trimmed turn's bank for a perturbation model)
    pitch_trim_deg: float = 0.0
    reticle_radius_mil: float = 50.0  # seed 000 Sec. 4: 50 mil, the largest allowable LOS error
    tick_mil: float = 10.0            # seed 000 Sec. 4: one tick mark, 10 mil
    compensatory: bool = False        # a laboratory compensatory display: the error marker and a fixed reference

    @property
    def signals(self) -> tuple[str, ...]:
        """What the display reads: the signals of the roles given, in ROLES order."""
        return tuple(getattr(self, role) for role in ROLES if getattr(self, role))

    @property
    def placement(self) -> tuple[str, ...]:
        """The signals that place the target and the reticle (the given ones of the first three ROLES)."""
        return tuple(n for n in (self.target_azimuth, self.target_elevation, self.reticle_elevation) if n)

    @property
    def attitude(self) -> bool:
        return bool(self.bank or self.pitch)

    def roles(self, values: np.ndarray) -> dict[str, float]:
        """Role -> value (deg) from `values` of `signals` (a role not given is 0), trims added."""
        given = dict(zip((r for r in ROLES if getattr(self, r)), (float(v) for v in values)))
        out = {role: given.get(role, 0.0) for role in ROLES}
        out["bank"] += self.bank_trim_deg
        out["pitch"] += self.pitch_trim_deg
        return out


#: what places the hover display's symbols (seed 001's task): the helicopter over the deck's hover point (ft:
#: rail-rail right, bow-stern up), its height above the pad (ft), attitude and heading (deg), the deck's motion
HOVER_ROLES = ("rail_rail", "bow_stern", "height", "bank", "pitch", "heading", "ship_heave", "ship_pitch", "ship_roll")


@dataclass(frozen=True)
class HoverSpec:
    """A hover display (seed 001): a top view of the position error over the deck, a height scale with the pad,
    an attitude indicator with the deck's roll and pitch, a heading scale."""

    rail_rail: str
    bow_stern: str
    height: str
    bank: str = ""
    pitch: str = ""
    heading: str = ""
    ship_heave: str = ""
    ship_pitch: str = ""
    ship_roll: str = ""
    position_range_ft: float = 30.0  # the top view's half width
    height_range_ft: float = 15.0    # the height scale's half height

    @property
    def signals(self) -> tuple[str, ...]:
        return tuple(getattr(self, role) for role in HOVER_ROLES if getattr(self, role))

    def roles(self, values: np.ndarray) -> dict[str, float]:
        given = dict(zip((r for r in HOVER_ROLES if getattr(self, r)), (float(v) for v in values)))
        return {role: given.get(role, 0.0) for role in HOVER_ROLES}


#: what a compensatory display draws (the rest of ROLES belongs to the gunsight)
COMPENSATORY_ROLES = ("target_azimuth", "target_elevation", "predictor_azimuth", "predictor_elevation")


def read_hud(sec: Section) -> HudSpec | HoverSpec | None:
    """``[hud]`` of a task file, or None when it has none (such a task cannot be flown by a person); ``kind =
    "hover"`` gives a hover display, "compensatory" a laboratory compensatory display, else the gunsight."""
    if not sec.data:
        return None
    sec.accept("source")
    kind = sec.choice("kind", ("gunsight", "compensatory", "hover"), "gunsight")
    if kind == "compensatory":
        optional = {role: sec.name(role) if sec.has(role) else "" for role in COMPENSATORY_ROLES[2:]}
        return HudSpec(target_elevation=sec.name("target_elevation"),
                       target_azimuth=sec.name("target_azimuth") if sec.has("target_azimuth") else "",
                       **optional, compensatory=True)
    if kind == "hover":
        named = {role: sec.name(role) for role in HOVER_ROLES[:3]}
        optional = {role: sec.name(role) if sec.has(role) else "" for role in HOVER_ROLES[3:]}
        return HoverSpec(**named, **optional,
                         position_range_ft=sec.number("position_range_ft", 30.0, positive=True),
                         height_range_ft=sec.number("height_range_ft", 15.0, positive=True))
    optional = {role: sec.name(role) if sec.has(role) else "" for role in ROLES if role != "target_elevation"}
    return HudSpec(target_elevation=sec.name("target_elevation"), **optional,
                   bank_trim_deg=sec.number("bank_trim_deg", 0.0), pitch_trim_deg=sec.number("pitch_trim_deg", 0.0),
                   reticle_radius_mil=sec.number("reticle_radius_mil", 50.0, positive=True),
                   tick_mil=sec.number("tick_mil", 10.0, positive=True))
