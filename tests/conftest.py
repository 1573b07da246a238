from pathlib import Path

import pytest

from simpilot.task import load_task
from simpilot.vehicles import load_aircraft

ROOT = Path(__file__).resolve().parents[1]
TASK = ROOT / "tasks" / "f14_tracking.toml"
AIRCRAFT = ROOT / "aircraft" / "f14_tracking.toml"


@pytest.fixture(scope="session")
def aircraft():
    return load_aircraft(AIRCRAFT)


@pytest.fixture(scope="session")
def task():
    return load_task(TASK)


def write_variant(tmp_path: Path, source: Path, old: str, new: str, name: str | None = None) -> Path:
    """A copy of a data file with one text replaced (the original must contain it once)."""
    text = source.read_text()
    assert text.count(old) == 1, f"{old!r} must occur once in {source}"
    text = text.replace(old, new)
    if source == TASK:
        text = text.replace('vehicle = "../aircraft/f14_tracking.toml"', f'vehicle = "{AIRCRAFT}"')
    out = tmp_path / (name or source.name)
    out.write_text(text)
    return out
