"""Reading TOML data files with one clear message per mistake.

`Section` wraps a TOML table together with where it came from, so every
accessor can name the file and the key that is wrong.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import ConfigError


def read_toml(path: str | Path) -> tuple["Section", str]:
    """Parse a TOML file; return its root section and its text (for run metadata)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such file")
    text = path.read_text(encoding="utf-8")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: malformed TOML: {exc}") from None
    return Section(data, str(path), path.parent), text


@dataclass(frozen=True)
class Section:
    """One TOML table, its location for messages, and the folder relative paths start from."""

    data: dict[str, Any]
    where: str
    folder: Path

    def _missing(self, key: str) -> ConfigError:
        return ConfigError(f"{self.where}: missing key '{key}'")

    def has(self, key: str) -> bool:
        return key in self.data

    def section(self, key: str, default_empty: bool = False) -> "Section":
        value = self.data.get(key)
        if value is None:
            if default_empty:
                return Section({}, f"{self.where}.{key}", self.folder)
            raise self._missing(key)
        if not isinstance(value, dict):
            raise ConfigError(f"{self.where}: '{key}' must be a table")
        return Section(value, f"{self.where}.{key}", self.folder)

    def sections(self, key: str) -> list["Section"]:
        """An array of tables (``[[key]]``); empty when absent."""
        value = self.data.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise ConfigError(f"{self.where}: '{key}' must be an array of tables ([[{key}]])")
        return [Section(v, f"{self.where}.{key}[{i}]", self.folder) for i, v in enumerate(value)]

    def string(self, key: str, default: str | None = None) -> str:
        value = self.data.get(key, default)
        if value is None:
            raise self._missing(key)
        if not isinstance(value, str):
            raise ConfigError(f"{self.where}: '{key}' must be a string, got {value!r}")
        return value

    def choice(self, key: str, options: tuple[str, ...], default: str | None = None) -> str:
        value = self.string(key, default)
        if value not in options:
            raise ConfigError(
                f"{self.where}: '{key}' = {value!r} is not one of {', '.join(options)}"
            )
        return value

    def number(
        self,
        key: str,
        default: float | None = None,
        *,
        positive: bool = False,
        nonnegative: bool = False,
    ) -> float:
        value = self.data.get(key, default)
        if value is None:
            raise self._missing(key)
        return check_number(value, f"{self.where}: '{key}'", positive=positive, nonnegative=nonnegative)

    def integer(self, key: str, default: int | None = None, *, minimum: int | None = None) -> int:
        value = self.data.get(key, default)
        if value is None:
            raise self._missing(key)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{self.where}: '{key}' must be an integer, got {value!r}")
        if minimum is not None and value < minimum:
            raise ConfigError(f"{self.where}: '{key}' = {value} must be >= {minimum}")
        return value

    def strings(self, key: str) -> list[str]:
        value = self.data.get(key)
        if value is None:
            raise self._missing(key)
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise ConfigError(f"{self.where}: '{key}' must be a list of strings")
        return list(value)

    def path(self, key: str) -> Path:
        """A file path, relative to the folder of the file that names it."""
        return (self.folder / self.string(key)).resolve()

    def numbers_except(self, reserved: tuple[str, ...]) -> dict[str, float]:
        """All keys but the reserved ones, as name -> finite number (matrix-row style tables)."""
        return {
            key: check_number(value, f"{self.where}: entry '{key}'")
            for key, value in self.data.items()
            if key not in reserved
        }


def check_number(
    value: Any, what: str, *, positive: bool = False, nonnegative: bool = False
) -> float:
    """A finite real number, else one ConfigError naming `what`."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{what} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(f"{what} is not finite ({value})")
    if positive and value <= 0:
        raise ConfigError(f"{what} = {value} must be > 0")
    if nonnegative and value < 0:
        raise ConfigError(f"{what} = {value} must be >= 0")
    return value
