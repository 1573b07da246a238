"""Every registered vehicle, disturbance and pilot against the block protocols of `simpilot.blocks`
(in the spirit of Gymnasium's `check_env`): declared names, shapes, declared order, the same seed
giving the same numbers, a second reset repeating a run, `close` safe twice, pickling for batch
processes, and a linear pilot's exact discrete system reproducing its steps."""

import dataclasses
import json
import pickle

import numpy as np
import pytest
from scipy import signal

from simpilot.blocks import Needs
from simpilot.disturbances import KINDS
from simpilot.pilots import PILOTS
from simpilot.plant import LEAD_SUFFIX, PREDICTED_SUFFIX, DisturbanceModel, VehicleModel
from simpilot.prediction import Prediction
from simpilot.signals import Signal
from simpilot.task import load_task
from tests.conftest import ROOT, SMALL, TASK, designed

TASKS = {"f14": TASK, "small": SMALL, "gust": ROOT / "tests" / "data" / "gust_task.toml",  # gust: an exogenous input
         "a4": ROOT / "tasks" / "a4_windup_turn.toml"}  # a nonlinear (JSBSim) vehicle
TICKS = 60
_LOADED = {name: load_task(path) for name, path in TASKS.items()}
# a vehicle behind a transport delay with its predictor displays (both kinds)
_LOADED["delayed"] = load_task(SMALL, variant="predictor", overrides={"task.vehicle_delay_s": 0.3})
_LOADED["lead"] = load_task(SMALL, variant="lead_predictor", overrides={"task.vehicle_delay_s": 0.3})
TASKS = TASKS | {"delayed": SMALL, "lead": SMALL}
#: (task, pilot) for every pilot each task defines
#: (the A-4's structural pilot takes 9 s to design and is the same block as the F-14's; `compare nonlinear-gap` flies it;
#: behind a delay it takes seconds too: `compare delay` flies it)
FLOWN = [(t, p) for t, task in _LOADED.items() for p, kind in PILOTS.items()
         if (not kind.has_section or task.pilots.has(p)) and (p != "structural" or t in ("f14", "small", "gust"))]


@pytest.fixture(scope="module", params=list(TASKS))
def any_task(request):
    return _LOADED[request.param]


def names_of(signals):
    assert all(isinstance(s, Signal) and s.unit for s in signals)
    names = [s.name for s in signals]
    assert len(set(names)) == len(names), names
    return names


def run_vehicle(vehicle, seed, n, ticks=TICKS):
    rng = np.random.default_rng(seed)
    vehicle.reset(np.random.default_rng(seed + 1), n)
    out = []
    for _ in range(ticks):
        u = rng.standard_normal((n, len(vehicle.input_signals)))
        w = rng.standard_normal((n, len(vehicle.exogenous_signals)))
        out.append(np.array(vehicle.outputs(u, w)))
        vehicle.advance(u, w)
    return np.array(out)


def test_vehicles_follow_the_protocol(any_task):
    vehicle = any_task.make_vehicle()
    inputs, outputs = names_of(vehicle.input_signals), names_of(vehicle.output_signals)
    names_of(vehicle.exogenous_signals)
    model = vehicle.design_model()
    assert isinstance(model, VehicleModel) and model.system.input_names[:model.n_controls] == inputs
    # its design model gives every output but the 3-D poses of a nonlinear vehicle, in order
    posed = {n for pose in getattr(vehicle, "poses", ()) for n in pose.signals}
    assert set(posed) <= set(outputs) and (not posed or not vehicle.linear)
    twins = {n + PREDICTED_SUFFIX for n in model.predicted} | {n + LEAD_SUFFIX for n, _ in model.lead}
    assert model.system.output_names == [n for n in outputs if n not in posed | twins]
    a, b = run_vehicle(vehicle, 3, 4), run_vehicle(vehicle, 3, 4)
    assert a.shape == (TICKS, 4, len(outputs)) and np.array_equal(a, b)  # reset again: the same run
    assert run_vehicle(vehicle, 3, 1).shape == (TICKS, 1, len(outputs))
    chosen = outputs[::-2]  # declared order: any subset, in the order asked for
    vehicle.observe(chosen)
    c = run_vehicle(vehicle, 3, 4)
    # another subset is another product (a linear vehicle steps its state and outputs in one): the BLAS may
    # group its sums otherwise, each tick rounding by at most one ulp per term of the largest value
    terms = model.system.A.shape[0] + len(inputs) + len(vehicle.exogenous_signals)
    np.testing.assert_allclose(c, a[:, :, [outputs.index(n) for n in chosen]], rtol=0,
                               atol=TICKS * terms * np.finfo(float).eps * np.max(np.abs(a)))
    json.dumps(vehicle.parameters())
    vehicle.close()
    vehicle.close()


def run_disturbance(dist, seed, n, ticks=TICKS):
    dist.reset(np.random.default_rng(seed), n)
    out = []
    for _ in range(ticks):
        out.append(np.array(dist.outputs()))
        dist.advance()
    return np.array(out)


@pytest.mark.parametrize("kind", KINDS)
def test_disturbances_follow_the_protocol(any_task, kind):
    task = dataclasses.replace(any_task, disturbance=dataclasses.replace(any_task.disturbance, kind=kind))
    dist = task.make_disturbance()
    dist.close()  # before any reset
    outputs = names_of(dist.output_signals)
    a, b, other = run_disturbance(dist, 5, 3), run_disturbance(dist, 5, 3), run_disturbance(dist, 6, 3)
    assert a.shape == (TICKS, 3, len(outputs)) and np.array_equal(a, b) and not np.allclose(a, other)
    assert not np.allclose(a[:, 0], a[:, 1])  # replicas draw their own phases or noise
    chosen = outputs[::-1]
    dist.observe(chosen)
    np.testing.assert_array_equal(run_disturbance(dist, 5, 3), a[:, :, ::-1])
    model = dist.design_model()
    assert isinstance(model, DisturbanceModel) and model.filter.model.output_names == outputs
    assert (model.sines is None) == (kind == "filtered_noise")
    json.dumps(dist.parameters())
    twin = pickle.loads(pickle.dumps(dist))
    np.testing.assert_array_equal(run_disturbance(twin, 5, 3)[:, :, ::-1], a)
    dist.close()
    dist.close()


def run_pilot(pilot, seed, n, displays):
    pilot.reset(np.random.default_rng(seed), n)
    return np.array([np.array(pilot.step(d)) for d in displays])


@pytest.mark.parametrize("task_name,name", FLOWN)
def test_pilots_follow_the_protocol(task_name, name):
    any_task = _LOADED[task_name]
    pilot = designed(any_task, name)
    pickle.loads(pickle.dumps(pilot)).close()  # as built, before any reset
    plant = any_task.plant
    assert pilot.name == name and isinstance(pilot.needs, Needs)
    assert tuple(pilot.controls) == plant.controls
    assert len(set(pilot.displays)) == len(pilot.displays) and set(pilot.displays) <= set(any_task.displays)
    shown = np.random.default_rng(9).standard_normal((TICKS, 3, len(pilot.displays)))
    a, b, other = (run_pilot(pilot, s, 3, shown) for s in (1, 1, 2))
    assert a.shape == (TICKS, 3, len(pilot.controls)) and np.array_equal(a, b)
    if name in ("ocm", "structural"):  # the pilots with noises and switches, which follow the seed
        assert not np.allclose(a, other)
    twin = pickle.loads(pickle.dumps(pilot))  # as batch processes receive it
    np.testing.assert_array_equal(run_pilot(twin, 1, 3, shown), a)
    json.dumps(pilot.parameters())
    prediction = pilot.predict(plant)
    assert isinstance(prediction, Prediction)
    assert set(any_task.scores) <= set(prediction.continuous)
    pilot.close()
    pilot.close()


@pytest.mark.parametrize("task_name,name", FLOWN)
def test_linear_pilots_discrete_system_is_their_step(task_name, name):
    """The declared order holds end to end: a linear pilot's exact map displays (then unit noises, drawn
    as the block draws them from its generator) -> controls equals its steps, column by column."""
    any_task = _LOADED[task_name]
    pilot = designed(any_task, name)
    if not callable(getattr(pilot, "discrete_system", None)):
        pytest.skip(f"the {name} pilot is not linear")
    d = pilot.discrete_system()
    shown = np.random.default_rng(9).standard_normal((TICKS, 1, len(pilot.displays)))
    u = run_pilot(pilot, 4, 1, shown)[:, 0]
    noise = np.random.default_rng(4).standard_normal((64, 1, d.noise_inputs))[:TICKS, 0]
    inputs = np.hstack([shown[:, 0], noise])
    if d.Phi.size:
        _, y, _ = signal.dlsim((d.Phi, d.G, d.C, d.D, any_task.dt_s), inputs)
    else:
        y = inputs @ d.D.T
    np.testing.assert_allclose(u, y, atol=1e-12 * max(1.0, np.max(np.abs(u))))
    pilot.close()
