"""The pygame window a person flies in: opened with one clear message when there is no display."""

from __future__ import annotations

import contextlib
import os
import sys

import pygame

from ..errors import ConfigError
from .screen import Screen

#: SDL drivers that draw into memory only (tests, benchmarks): no window, every pixel still drawn
HEADLESS_DRIVERS = ("dummy", "offscreen")
NO_DISPLAY = ("run `simpilot fly` in a desktop session, or set SDL_VIDEODRIVER=dummy with --input virtual "
              "for a run nobody watches")


@contextlib.contextmanager
def _quiet_stderr():
    """SDL's own probing messages (e.g. about Wayland) kept off the terminal: the error says it once."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def open_window(title: str, screen: Screen) -> pygame.Surface:
    """The display surface of the `screen`'s window (or its whole screen), or ConfigError saying why there is
    none and what to do. SDL falls back to drawing off screen when there is no display: that is refused unless
    asked for (SDL_VIDEODRIVER)."""
    try:
        with _quiet_stderr():
            pygame.display.init()
            pygame.font.init()
            surface = pygame.display.set_mode(screen.window_px, pygame.FULLSCREEN if screen.fullscreen else 0)
    except pygame.error as exc:
        pygame.quit()
        raise ConfigError(f"no display to fly in (SDL: {exc}): {NO_DISPLAY}") from None
    if headless() and os.environ.get("SDL_VIDEODRIVER") not in HEADLESS_DRIVERS:
        pygame.quit()
        raise ConfigError(f"no display to fly in (no X11 or Wayland display is set): {NO_DISPLAY}")
    pygame.display.set_caption(title)
    return surface


def ends_run(event: pygame.event.Event) -> bool:
    """The person asks to stop: the window's close button or Esc."""
    return event.type == pygame.QUIT or (event.type == pygame.KEYDOWN and event.key == pygame.K_ESCAPE)


def desktop_mismatch(screen: Screen) -> list[str]:
    """A warning when the desktop's pixels are not the display file's: its angles are then not the eye's."""
    if headless():
        return []
    sizes = pygame.display.get_desktop_sizes()
    if (screen.width_px, screen.height_px) in sizes:
        return []
    found = ", ".join(f"{w} x {h}" for w, h in sizes)
    return [f"warning: {screen.path} describes a screen of {screen.width_px} x {screen.height_px} px, but the desktop "
            f"is {found} px: the HUD's visual angles are wrong unless the file describes this screen (--display FILE)"]


def headless() -> bool:
    """The window is drawn in memory only (nobody can see it)."""
    return pygame.display.get_driver() in HEADLESS_DRIVERS


def close_window() -> None:
    pygame.quit()
