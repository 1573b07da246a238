"""The design cache: a kept design is the computed one bit for bit, it is read back, any input or any edit of
simpilot misses, and a cache that cannot be read or written only costs time."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from simpilot import design_cache
from simpilot.disturbances.sines import design_sines
from simpilot.task import load_task
from tests.conftest import TASK


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(design_cache.CACHE_ENV, str(tmp_path / "designs"))
    return tmp_path / "designs"


def kept(cache, kind: str) -> list:
    return sorted((cache / kind).glob("*.json"))


def sines(task, n_sines=None, period_s=None):
    d = task.disturbance
    return design_sines(task.shaping_filter, n_sines or d.n_sines, period_s or d.period_s, d.band_power_fraction,
                        d.spacing)


def assert_same(a, b):
    """Two sines designs alike field by field, bit for bit and type for type."""
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        assert type(x) is type(y) and np.asarray(x).dtype == np.asarray(y).dtype, f.name
        assert np.array_equal(x, y), f.name


def test_a_kept_design_is_the_computed_one(task, cache, monkeypatch):
    monkeypatch.setenv(design_cache.CACHE_ENV, "off")
    computed, pilot = sines(task), load_task(TASK).make_pilot("crossover")
    assert not cache.exists()
    monkeypatch.setenv(design_cache.CACHE_ENV, str(cache))
    for _ in range(2):  # a miss, then a hit
        assert_same(sines(task), computed)
        again = load_task(TASK).make_pilot("crossover")
        assert again.adapted == pilot.adapted and again.axes == pilot.axes
        assert len(kept(cache, "sines")) == len(kept(cache, "crossover")) == 1
    assert len(computed.harmonics) == 13 and list(pilot.adapted) == [("mu_error_deg", "delta_ep_in")]


def test_a_hit_is_read_from_its_file(task, cache):
    design = sines(task)
    path, = kept(cache, "sines")
    doubled = json.loads(path.read_text())
    doubled["amplitude"] = [2 * a for a in doubled["amplitude"]]
    path.write_text(json.dumps(doubled))
    np.testing.assert_array_equal(sines(task).amplitude, 2 * design.amplitude)
    path.write_text('{"harmonics": [1, 2')  # cut short: a miss, computed and kept again
    assert_same(sines(task), design)
    assert json.loads(path.read_text())["harmonics"] == design.harmonics.tolist()


def test_every_input_and_the_code_are_in_the_key(task, cache, monkeypatch):
    sines(task)
    sines(task, n_sines=12)
    sines(task, period_s=2 * task.disturbance.period_s)
    assert len(kept(cache, "sines")) == 3
    monkeypatch.setattr(design_cache, "code_version", lambda: "another simpilot")
    sines(task)
    assert len(kept(cache, "sines")) == 4
    f = task.shaping_filter
    scaled = dataclasses.replace(f, intensity=2 * f.intensity)
    assert design_cache.key("sines", scaled) != design_cache.key("sines", f) != design_cache.key("other", f)
    assert design_cache.key("sines", np.ones(2)) != design_cache.key("sines", np.ones(2, np.float32))
    assert design_cache.key("sines", (1, 2)) != design_cache.key("sines", (1, (2,)))
    with pytest.raises(TypeError, match="cannot key a object"):
        design_cache.key("sines", object())


def test_an_edit_of_any_source_file_changes_the_code_version(monkeypatch):
    before = design_cache.code_version.__wrapped__()
    read_bytes = Path.read_bytes
    monkeypatch.setattr(Path, "read_bytes", lambda p: read_bytes(p) + (b"#" if p.name == "loop.py" else b""))
    assert design_cache.code_version.__wrapped__() != before


@pytest.mark.parametrize("where", ["off", "a file", "no source"])
def test_a_cache_it_cannot_use_costs_only_time(task, tmp_path, monkeypatch, where):
    monkeypatch.setenv(design_cache.CACHE_ENV, "off")
    computed = sines(task)
    blocked = tmp_path / "blocked"
    blocked.write_text("not a folder")
    monkeypatch.setenv(design_cache.CACHE_ENV, {"off": "off", "a file": str(blocked)}.get(where, str(tmp_path)))
    if where == "no source":
        def unreadable():
            raise PermissionError(13, "Permission denied")

        monkeypatch.setattr(design_cache, "code_version", unreadable)
    assert_same(sines(task), computed)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["blocked"]
