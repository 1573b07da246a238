"""The fixed-rate loop: ordering, replicas, seeds, divergence, real time and stopping."""

import dataclasses

import numpy as np
import pytest

from simpilot.errors import SimulationError
from simpilot.loop import Loop, MemoryRecorder
from simpilot.pilots import make_pilot


def record(task, pilot="crossover", n=3, seed=0, duration=5.0, **kw):
    loop = Loop(task, make_pilot(pilot, task))
    rec = MemoryRecorder()
    result = loop.run(n_replicas=n, seed=seed, duration_s=duration, sinks=(rec,), **kw)
    return loop, result, rec.array()


def col(task, name):
    return task.signal_names.index(name)


def test_hands_off_error_is_minus_the_pipper(task):
    _, res, a = record(task, "none")
    assert res.status == "completed" and res.n_ticks == 500
    np.testing.assert_array_equal(a[:, :, col(task, "mu_error_deg")], -a[:, :, col(task, "pipper_deg")])
    assert not np.any(a[:, :, col(task, "lambda_deg")])


def test_same_seed_same_run_other_seed_other_run(task):
    _, _, a = record(task, seed=7)
    _, _, b = record(task, seed=7)
    _, _, c = record(task, seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_replicas_are_independent_draws(task):
    _, _, a = record(task, n=4)
    pip = a[:, :, col(task, "pipper_deg")]
    assert all(not np.allclose(pip[:, 0], pip[:, i]) for i in range(1, 4))


def test_pilot_acts_on_the_display_of_the_same_tick(task):
    """Order: display at t_k -> control held over [t_k, t_k+1). With the 0.2 s delay the
    first non-zero stick appears exactly 20 ticks after the first non-zero error."""
    _, _, a = record(task, n=1, duration=2.0)
    err = a[:, 0, col(task, "mu_error_deg")]
    stick = a[:, 0, col(task, "delta_ep_in")]
    first_err = np.flatnonzero(err)[0]
    first_stick = np.flatnonzero(stick)[0]
    assert first_stick - first_err == 20
    np.testing.assert_allclose(stick[20:40], 0.3 * err[0:20], rtol=1e-12)


def test_filtered_noise_disturbance_runs(task):
    noisy = dataclasses.replace(task, disturbance=dataclasses.replace(task.disturbance, kind="filtered_noise"))
    _, res, a = record(noisy, n=2)
    assert res.status == "completed"
    pip = a[:, :, col(task, "pipper_deg")]
    assert np.all(np.isfinite(pip)) and pip.std() > 0.1


def test_unstable_loop_is_reported(task, tmp_path):
    from tests.conftest import TASK, write_variant
    from simpilot.task import load_task

    path = write_variant(tmp_path, TASK, "gain = 0.3        # in/deg", "gain = -3.0")
    bad = load_task(path)
    with pytest.raises(SimulationError, match="diverged.*unstable"):
        record(bad, duration=60.0)


def test_stop_request_ends_at_a_tick_boundary(task):
    loop = Loop(task, make_pilot("crossover", task))

    class StopAt:
        columns = ()

        def record(self, k, values):
            if k == 123:
                loop.request_stop()

    res = loop.run(n_replicas=2, seed=0, duration_s=10.0, sinks=(StopAt(),))
    assert res.status == "interrupted" and res.n_ticks == 124


def test_realtime_paces_and_measures_lateness(task):
    import time

    t0 = time.perf_counter()
    _, res, _ = record(task, n=1, duration=0.5, realtime=True)
    wall = time.perf_counter() - t0
    assert wall >= 0.49  # the 50th tick waits for t0 + 0.49 s
    assert res.timing is not None and res.timing.lateness_s.shape == (50,)
    assert np.all(res.timing.lateness_s >= 0) and np.all(np.isfinite(res.timing.lateness_s))
    assert "overruns" in res.timing.summary()


def test_bad_run_parameters(task):
    loop = Loop(task, make_pilot("none", task))
    with pytest.raises(SimulationError, match="replicas"):
        loop.run(n_replicas=0, seed=0, duration_s=1.0)
    with pytest.raises(SimulationError, match="duration"):
        loop.run(n_replicas=1, seed=0, duration_s=-1.0)
