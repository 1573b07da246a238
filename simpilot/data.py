"""The shipped task and aircraft files, found from any folder: a relative path that does not exist
here is looked up in the source checkout and in the installed copy (``<prefix>/share/simpilot``); a
bare name (``f14_tracking``) names ``tasks/<name>.toml``."""

from __future__ import annotations

import sys
from pathlib import Path


def roots() -> tuple[Path, ...]:
    return (Path(__file__).resolve().parents[1], Path(sys.prefix) / "share" / "simpilot")


def resolve(path: Path) -> Path:
    if path.exists() or path.is_absolute():
        return path
    wanted = [path]
    if not path.suffix and path.parent == Path("."):
        wanted.append(Path("tasks") / f"{path.name}.toml")
    for candidate in (root / p for p in wanted for root in roots()):
        if candidate.is_file():
            return candidate
    return path
