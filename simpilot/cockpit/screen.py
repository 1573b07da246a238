"""The screen a person flies on, and the visual angle of its pixels (``simpilot fly --display FILE``).

A display file gives the screen's size in mm and in pixels, the eye's distance from it, and the window the
run draws in (the whole screen, or a window of so many pixels). The eye sits on the normal through the
window's centre at `eye_distance_mm` D, so a direction theta off that normal meets the screen at D tan theta:
a symbol `azimuth` right and `elevation` up of the boresight is drawn at

    x = x_c + D tan(azimuth) * px_per_mm_x,   y = y_c - D tan(elevation) * px_per_mm_y,

and the reticle's 50 mil radius subtends 50 mil at the eye, on any screen. The window's half field of view
is atan(half its width (height) in mm / D) either way; `field_check` holds it against the excursions a pilot
model predicts. A screen file that does not describe the screen the run is drawn on gives wrong angles:
`fly` says so when the desktop's pixels differ from the file's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ..config import read_toml
from ..errors import ConfigError

DEFAULT_SCREEN = "screen.toml"
#: a symbol is expected to stay inside the window when its RMS times this does (3 sigma: 0.3 % outside)
FIELD_SIGMAS = 3.0


@dataclass(frozen=True)
class Screen:
    path: str
    text: str
    width_mm: float
    height_mm: float
    width_px: int
    height_px: int
    eye_distance_mm: float
    fullscreen: bool
    window_px: tuple[int, int]  # what is drawn in: the screen's pixels when fullscreen

    @property
    def px_per_mm(self) -> tuple[float, float]:
        return self.width_px / self.width_mm, self.height_px / self.height_mm

    def offset_px(self, azimuth_mil: float, elevation_mil: float) -> tuple[float, float]:
        """(right, up) pixels from the window's centre of a direction (azimuth, elevation) mil off the normal."""
        kx, ky = self.px_per_mm
        D = self.eye_distance_mm
        return D * math.tan(azimuth_mil / 1000.0) * kx, D * math.tan(elevation_mil / 1000.0) * ky

    def radius_px(self, angle_mil: float) -> float:
        """The radius (px, along the width) of a circle subtending `angle_mil` about the normal."""
        return self.offset_px(angle_mil, 0.0)[0]

    @property
    def half_field_mil(self) -> tuple[float, float]:
        """The window's half field of view (azimuth, elevation), mil."""
        kx, ky = self.px_per_mm
        w, h = self.window_px
        D = self.eye_distance_mm
        return 1000.0 * math.atan(w / 2 / kx / D), 1000.0 * math.atan(h / 2 / ky / D)

    def geometry(self) -> dict:
        """What a log records of the screen (`PersonPilot.parameters`)."""
        return {"display_file": self.path, "display_toml": self.text, "width_mm": self.width_mm,
                "height_mm": self.height_mm, "width_px": self.width_px, "height_px": self.height_px,
                "eye_distance_mm": self.eye_distance_mm, "fullscreen": self.fullscreen,
                "window_px": list(self.window_px), "px_per_mil": self.radius_px(1.0),
                "half_field_mil": list(self.half_field_mil)}

    def describe(self) -> str:
        az, el = self.half_field_mil
        w, h = self.window_px
        return (f"{'full screen' if self.fullscreen else 'window'} {w} x {h} px at {self.eye_distance_mm:g} mm: "
                f"{self.radius_px(1.0):.2f} px/mil, field +-{az:.0f} x +-{el:.0f} mil")


def default_screen_path() -> Path:
    return Path(str(resources.files(__package__) / DEFAULT_SCREEN))


def load_screen(path: str | Path | None = None) -> Screen:
    """A display file (`DEFAULT_SCREEN` when None): every number checked, unknown keys refused."""
    path = Path(path) if path is not None else default_screen_path()
    root, text = read_toml(path)
    screen, window = root.section("screen"), root.section("window")
    screen.accept("source")
    size_px = screen.integer("width_px", minimum=1), screen.integer("height_px", minimum=1)
    fullscreen = window.boolean("fullscreen", False)
    if fullscreen:
        window_px = size_px
    else:
        window_px = window.integer("width_px", minimum=1), window.integer("height_px", minimum=1)
        if window_px[0] > size_px[0] or window_px[1] > size_px[1]:
            raise ConfigError(f"{path}: the window ({window_px[0]} x {window_px[1]} px) is larger than the screen "
                              f"({size_px[0]} x {size_px[1]} px)")
    out = Screen(str(path), text, screen.number("width_mm", positive=True), screen.number("height_mm", positive=True),
                 *size_px, screen.number("eye_distance_mm", positive=True), fullscreen, window_px)
    root.refuse_unknown()
    return out


def field_check(screen: Screen, reticle_radius_mil: float, excursions_mil: dict[str, tuple[float, str]]) -> list[str]:
    """Refuse a window that cannot hold the reticle (ConfigError); a warning line per symbol whose predicted
    excursion, `FIELD_SIGMAS` times its RMS (`excursions_mil`: what -> (RMS mil, "azimuth" | "elevation")),
    passes the window's edge, with the share of the time a Gaussian signal of that RMS spends beyond it."""
    az, el = screen.half_field_mil
    if reticle_radius_mil >= min(az, el):
        raise ConfigError(f"{screen.path}: the window's field of view (+-{az:.0f} x +-{el:.0f} mil) cannot hold the "
                          f"reticle's {reticle_radius_mil:g} mil radius: a larger window, or the eye nearer the screen")
    out = []
    for what, (rms_mil, axis) in excursions_mil.items():
        edge = az if axis == "azimuth" else el
        if FIELD_SIGMAS * rms_mil > edge:
            outside = math.erfc(edge / rms_mil / math.sqrt(2))
            out.append(f"warning: {what} is predicted at {rms_mil:.0f} mil RMS ({FIELD_SIGMAS:g} x {rms_mil:.0f} = "
                       f"{FIELD_SIGMAS * rms_mil:.0f} mil) in a field of +-{edge:.0f} mil: off the window "
                       f"{100 * outside:.1f} % of the time ({screen.path})")
    return out
