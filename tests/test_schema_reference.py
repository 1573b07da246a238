"""The file-format reference (`simpilot.schema`, the documentation's ``formats/`` pages) is the loaders' own schema:
every key the loaders' source asks for is reached by a shipped file, every key of every shipped task file is in
it, and a page gives each key's type, default, bounds and unit."""

import pytest

from simpilot.config import read_toml
from simpilot.schema import FORMATS, formats, page, unit, unreached

from .conftest import ROOT

pytestmark = pytest.mark.xdist_group("schema_reference")  # one worker reads every file once (`found`)


@pytest.fixture(scope="module")
def found():
    return formats()


def test_every_loader_key_is_documented(found):
    assert set(found) == set(FORMATS)
    assert unreached(found, ROOT / "simpilot") == []


def _paths(data: dict, table: tuple = ()):
    """(table, key) of every key of a parsed file."""
    for key, value in data.items():
        yield table, key
        if isinstance(value, dict):
            yield from _paths(value, table + (key,))
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            for item in value:
                yield from _paths(item, table + (f"{key}[]",))


def _documented(tables: dict, table: tuple, key: str) -> bool:
    """Whether (table, key) is in the reference: a table of names matches any name, and a key read as any value
    (documentation such as ``source``, ``reference``) holds anything."""
    for i in range(len(table)):
        parent = tables.get(table[:i], {}).get(table[i].removesuffix("[]"))
        if parent is not None and parent.kind == "any":
            return True
    for documented, keys in tables.items():
        if len(documented) == len(table) and all(d == t or d.isupper() or "." in d for d, t in zip(documented, table)):
            if key in keys or any(k.isupper() or "." in k for k in keys):
                return True
    return any(len(d) < len(table) and "DOTTED.KEY" in keys for d, keys in tables.items())


def test_every_key_of_every_shipped_task_is_in_the_reference(found):
    for path in sorted((ROOT / "tasks").glob("*.toml")):
        root, _ = read_toml(path)
        if "task" not in root.data:
            continue
        missing = [(t, k) for t, k in _paths(root.data) if not _documented(found["task"], t, k)
                   and not (t and t[0] == "variants" and len(t) > 2)]  # a variant's set: any key of the task
        assert missing == [], path


def test_a_page_gives_type_default_bounds_and_unit(found):
    text = page("task", found["task"], 1)
    row = next(line for line in text.splitlines() if line.startswith("| `run_in_s` |"))
    assert "| number |" in row and "| s |" in row and ">= 0" in row
    assert next(line for line in text.splitlines() if line.startswith("| `kind` |")).count("``sum_of_sines``") == 1
    assert unit("pipper_rate_deg_s") == "deg/s" and unit("motor_noise_ratio_db") == "dB" and unit("names") == ""
