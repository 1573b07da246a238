"""The design plant: the vehicle's linear model driven by the disturbance's filter through its exogenous
inputs, with every linear signal as an output; the loop flies the same composition."""

import dataclasses

import numpy as np
import pytest

from simpilot import runner
from simpilot.task import load_task
from tests.conftest import ROOT, record, shifted_lab_task

GUST = ROOT / "tests" / "data" / "gust_task.toml"


@pytest.fixture(scope="module")
def gust():
    return load_task(GUST)


def test_composition_of_a_vehicle_driven_by_the_disturbance(gust):
    """x = [d1, d2, x]: A = [[A_d, 0], [B_w C_w, A_v]]; the gust's feedthrough reaches the rate output."""
    m = gust.plant.model
    assert m.state_names == ["d1", "d2", "x"]
    np.testing.assert_array_equal(m.A, [[-1.0, 0.0, 0.0], [1.0, -2.0, 0.0], [0.0, 0.5, -0.5]])
    np.testing.assert_array_equal(m.B, [[0.0], [0.0], [2.0]])
    np.testing.assert_array_equal(m.E, [[3.4641016151377544], [0.0], [0.0]])
    rate = m.output_index(["x_rate_deg_s"])[0]
    np.testing.assert_array_equal(m.C[rate], [0.0, 0.5, -0.5])  # 0.5 g - 0.5 x, g = d2
    np.testing.assert_array_equal(m.D[rate], [2.0])
    np.testing.assert_array_equal(m.C[m.output_index(["error_deg"])[0]], [0.0, 0.0, -1.0])


@pytest.mark.parametrize("pilot", ["none", "crossover"])
def test_the_loop_flies_the_plants_exact_discrete_loop(gust, pilot):
    """Under the sines, after the run-in (the vehicle's pole at -0.5 1/s), the window RMS of every score
    equals the exact discrete loop's statistics: the exogenous input is the held disturbance sample."""
    p = gust.make_pilot(pilot)
    pred = p.predict(gust.plant)
    out = runner.run(gust, p, n_replicas=2, seed=3)
    for name in gust.scores:
        if name == "u" and pilot == "none":
            assert not np.any(out.scores[name]) and pred.rms(name, "discrete") == 0
            continue
        np.testing.assert_allclose(out.scores[name], pred.rms(name, "discrete"), rtol=1e-8)
        assert pred.rms(name, "discrete") == pytest.approx(pred.rms(name), rel=0.02)  # continuous: exact delays


def test_the_hands_off_prediction_is_the_disturbance_alone(task):
    """The null pilot leaves the F-14 untouched (its unreachable modes, some unstable, are left out):
    mu error = -pipper, RMS = the sines' or the filter's own."""
    pred = task.make_pilot("none").predict(task.plant)
    assert pred.rms("mu_error_deg", "discrete") == pytest.approx(task.sines.variance ** 0.5, rel=1e-12)
    assert pred.rms("lambda_deg", "discrete") == 0 and pred.slowest_decay_per_s == float("inf")
    noisy = dataclasses.replace(task, disturbance=dataclasses.replace(task.disturbance, kind="filtered_noise"))
    pred = noisy.make_pilot("none").predict(noisy.plant)
    variance = task.shaping_filter.variance()
    assert pred.rms("mu_error_deg", "discrete") == pytest.approx(variance ** 0.5, rel=1e-12)
    # the frequency-domain integral starts at 1e-4 rad/s: it leaves out S(0) 1e-4 / pi = 3.8e-4 of the
    # variance of this low-pass spectrum (S(0) = 12 deg^2 s), 1.9e-4 of the RMS
    missing = task.shaping_filter.spectrum(0.0) * 1e-4 / np.pi / variance / 2
    assert pred.rms("mu_error_deg") == pytest.approx(variance ** 0.5 * (1 - missing), rel=1e-5)
    assert pred.slowest_decay_per_s == pytest.approx(0.25, rel=1e-9)  # the filter's slower pole


def test_an_operating_point_shifts_the_outputs_and_not_the_loop(small, tmp_path):
    """x_deg reported about an operating point of 5 deg: the pilots regulate the deviation, so the run
    is the same loop shifted, and the predicted mean square gains y0^2."""
    task_file = shifted_lab_task(tmp_path)
    shifted = load_task(task_file)
    assert shifted.plant.operating_point["x_deg"] == 5.0 and shifted.plant.operating_point["error_deg"] == -5.0
    for pilot in ("crossover", "ocm"):
        base, moved = record(small, pilot, n=2, seed=1, duration=3.0)[2], record(shifted, pilot, n=2, seed=1, duration=3.0)[2]
        np.testing.assert_allclose(moved.signal("x_deg") - 5.0, base.signal("x_deg"), rtol=0, atol=1e-12)
        np.testing.assert_allclose(moved.signal("u"), base.signal("u"), rtol=0, atol=1e-12)
        pred, pred0 = shifted.make_pilot(pilot).predict(shifted.plant), small.make_pilot(pilot).predict(small.plant)
        assert pred.continuous["x_deg"] == pytest.approx(pred0.continuous["x_deg"] + 25.0, rel=1e-12)
        assert pred.rms("u") == pytest.approx(pred0.rms("u"), rel=1e-12)
