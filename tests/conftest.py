"""Shared fixtures. The suite runs on every core (pytest-xdist, `pyproject.toml`), each test process with one
BLAS thread: the products are small, and a second thread per process only spins against the other processes
(measured here: the same suite on 2 cores, 8.3 CPU-minutes with two BLAS threads per process, 4.8 with one)."""

import os
import sys

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):  # before numpy loads its BLAS
    os.environ.setdefault(_var, "1")
# compiled modules kept (__pycache__) for the workers and the commands the tests start, also where the environment
# says not to write them: each would compile simpilot again (measured on a fresh clone with PYTHONDONTWRITEBYTECODE
# set: the suite 208 s, 174 s with the cache)
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
sys.dont_write_bytecode = False

from pathlib import Path

import numpy as np
import pytest

from simpilot import design_cache

ROOT = Path(__file__).resolve().parents[1]
# the designs the tests (and the commands they start) keep, beside pytest's own cache rather than in the home folder
os.environ.setdefault(design_cache.CACHE_ENV, str(ROOT / ".pytest_cache" / "simpilot-designs"))

from simpilot.linear.model_file import load_model_file
from simpilot.loop import Loop
from simpilot.sinks.memory import MemoryRecorder
from simpilot.task import load_task

TASK = ROOT / "tasks" / "f14_tracking.toml"
AIRCRAFT = ROOT / "aircraft" / "f14_tracking.toml"
FILTER = ROOT / "tasks" / "reticle_filter.toml"
SMALL = ROOT / "tasks" / "lab_ks_tracking.toml"
HESS = ROOT / "tasks" / "hess_table1.toml"


@pytest.fixture(scope="session")
def aircraft():
    return load_model_file(AIRCRAFT)


@pytest.fixture(scope="session")
def task():
    return load_task(TASK)


@pytest.fixture(scope="session")
def small():
    return load_task(SMALL)


_DESIGNED: dict = {}


def designed(task, name: str):
    """The task's pilot `name`, designed once per test session (the F-14 structural pilot takes seconds);
    every run resets it."""
    key = (task.path, task.disturbance, task.dt_s, task.variant, repr(task.overrides), name)
    if key not in _DESIGNED:
        _DESIGNED[key] = task.make_pilot(name)
    return _DESIGNED[key]


def make_loop(task, pilot) -> Loop:
    """The task's vehicle and disturbance closed by `pilot` (a block, or the name of one of the task's pilots)."""
    if isinstance(pilot, str):
        pilot = designed(task, pilot)
    return Loop(task.make_vehicle(), task.make_disturbance(), pilot, task.signals, task.dt_s)


def record(task, pilot="crossover", n=3, seed=0, duration=5.0, **kw):
    """(loop, result, recorder) of a run keeping every signal."""
    loop = make_loop(task, pilot)
    rec = MemoryRecorder()
    result = loop.run(n_replicas=n, seed=seed, duration_s=duration, sinks=(rec,), **kw)
    return loop, result, rec


#: the F-14 task's elevation crossover channel, adapted by McRuer's rules (no gain in the file)
ADAPTED_ELEVATION = 'display = "mu_error_deg"\ncontrol = "delta_ep_in"\ndelay_s = 0.2\n'


def fixed_elevation(tmp_path: Path, gain: float) -> Path:
    """The F-14 task with its elevation crossover channel a pure gain (in/deg) instead of adapted."""
    return write_variant(tmp_path, TASK, ADAPTED_ELEVATION,
                         f'display = "mu_error_deg"\ncontrol = "delta_ep_in"\ngain = {gain}\ndelay_s = 0.2\n')


def shifted_lab_task(tmp_path: Path) -> Path:
    """The laboratory task with its vehicle's x_deg reported about an operating point of 5 deg."""
    vehicle = write_variant(tmp_path, ROOT / "aircraft" / "ks_element.toml", '[[outputs]]\nname = "x_deg"',
                            '[operating_point]\noutputs = { x_deg = 5.0 }\n\n[[outputs]]\nname = "x_deg"')
    path = write_variant(tmp_path, SMALL, 'vehicle = "../aircraft/ks_element.toml"', f'vehicle = "{vehicle}"')
    path.write_text(path.read_text().replace('filter = "lab_ks_filter.toml"', f'filter = "{SMALL.parent / "lab_ks_filter.toml"}"'))
    return path


def write_variant(tmp_path: Path, source: Path, old: str, new: str, name: str | None = None) -> Path:
    """A copy of a data file with one text replaced (the original must contain it once); a task copy
    keeps pointing at the repository's vehicle and filter files."""
    text = source.read_text()
    assert text.count(old) == 1, f"{old!r} must occur once in {source}"
    text = text.replace(old, new)
    if source == TASK:
        text = text.replace('vehicle = "../aircraft/f14_tracking.toml"', f'vehicle = "{AIRCRAFT}"')
        text = text.replace('filter = "reticle_filter.toml"', f'filter = "{FILTER}"')
        text = text.replace('table = "hess_table1.toml"', f'table = "{HESS}"')
    out = tmp_path / (name or source.name)
    out.write_text(text)
    return out


#: states no control reaches in the F-14 models (kinematics, washouts, target and LOS rows)
UNACTUATED = ("theta", "phi", "pit1", "yaw1", "vt", "wt", "lambda", "mu")


def assert_reference_B(model_file, rtol: float, atol: float) -> None:
    """The composed B matches each printed reference row (its [[reference.B]]); unactuated rows stay zero."""
    m = model_file.model
    for row in model_file.reference_B:
        i = m.state_index([row.name])[0]
        for inp, printed in row.inputs.items():
            value = m.B[i, m.input_index([inp])[0]]
            assert abs(value - printed) <= rtol * abs(printed) + atol, (row.name, inp, value, printed)
    for name in UNACTUATED:
        assert not np.any(m.B[m.state_index([name])[0]])


def assert_reference_outputs(model_file, rtol: float, atol: float) -> None:
    """Each printed output row ([[reference.outputs]]) matches the composed C row, state by state."""
    m = model_file.model
    for ref in model_file.reference_outputs:
        i = m.output_index([ref.name])[0]
        expected = np.zeros(len(m.states))
        for s, v in ref.states.items():
            expected[m.state_index([s])[0]] = v
        np.testing.assert_allclose(m.C[i], expected, rtol=rtol, atol=atol, err_msg=ref.name)
