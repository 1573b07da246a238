"""Crossover pilot: exact discrete realisation, and the F-14 channels of the task file."""

import dataclasses

import numpy as np
import pytest

from simpilot import runner
from simpilot.analysis import loop_margins
from simpilot.errors import ConfigError
from simpilot.pilots import make_pilot
from simpilot.pilots.crossover import CrossoverAxis, CrossoverPilot, closed_loop, read_axes


@pytest.mark.parametrize(
    "gain,lead,lag,delay",
    [(0.3, 0.0, 0.0, 0.2), (0.5, 1.5, 0.25, 0.137), (-2.0, 0.4, 0.1, 0.0), (1.0, 0.0, 0.5, 0.005)],
)
def test_step_response_is_exact_at_samples(gain, lead, lag, delay):
    """A step display is exactly a held signal, so the sampled output must equal the continuous
    step response K [1 - (1 - T_L/T_I) e^{-(t - tau)/T_I}] for t >= tau (K for a pure gain)."""
    dt = 0.01
    axis = CrossoverAxis("e", "u", gain, lead, lag, delay)
    pilot = CrossoverPilot([axis], ("e",), ("u",), dt)
    pilot.reset(None, 1)
    t = np.arange(400) * dt
    out = np.array([pilot.step(np.ones((1, 1)))[0, 0] for _ in t])
    te = np.clip(t - delay, 0.0, None)
    response = gain if lag == 0 else gain * (1 - (1 - lead / lag) * np.exp(-te / lag))
    expected = np.where(t >= delay - 1e-12, response, 0.0)
    np.testing.assert_allclose(out, expected, atol=1e-12)


def test_frequency_response_formula():
    axis = CrossoverAxis("e", "u", 2.0, 1.0, 0.1, 0.25)
    w = 3.0
    expected = 2.0 * (1 + 3j) / (1 + 0.3j) * np.exp(-0.75j)
    assert axis.frequency_response(np.array([w]))[0] == pytest.approx(expected)


def test_task_channels_are_stable_with_the_documented_margins(task):
    pilot = make_pilot("crossover", task)
    cl = closed_loop(task, pilot)
    assert cl.spectral_radius() < 1.0
    # elevation channel alone: crossover near 1.73 rad/s with 34 deg phase margin (task file)
    axis = next(a for a in read_axes(task) if a.display == "mu_error_deg")
    w = np.logspace(-1, 1.3, 4000)
    L = -axis.frequency_response(w) * task.aircraft.model.frequency_response(w, "mu_error_deg", "delta_ep_in")
    mg = loop_margins(w, L)
    assert mg.crossover_rad_s == pytest.approx(1.73, abs=0.03)
    assert mg.phase_margin_deg == pytest.approx(34.0, abs=1.5)


def test_loop_reproduces_the_closed_loop_frequency_response(task):
    """After a long run-in, the window RMS of each score equals sum |T(e^{jw dt})|^2 a^2/2 over
    the sines (whole periods: Parseval), T from the discrete closed-loop map."""
    long = dataclasses.replace(task, run_in_s=500.0)
    out = runner.run(long, "crossover", n_replicas=2, seed=4)
    pilot = make_pilot("crossover", task)
    cl = closed_loop(task, pilot)
    g = task.sine_state_amplitudes
    for name in ("mu_error_deg", "lambda_deg", "delta_ep_in", "delta_ap_in"):
        ms = sum(abs(cl.response(name, w, gi, task.dt_s)) ** 2 / 2 for w, gi in zip(task.sines.omega_rad_s, g))
        np.testing.assert_allclose(out.scores[name], np.sqrt(ms), rtol=1e-5)


def test_bad_axes_are_refused(task):
    with pytest.raises(ConfigError, match="improper"):
        CrossoverAxis("e", "u", 1.0, 0.5, 0.0, 0.1)
    bad = dataclasses.replace(task, displays=("mu_error_rate_deg_s",))
    with pytest.raises(ConfigError, match="not one of the task's displays"):
        read_axes(bad)
