"""The structural pilot's switch as a random gain (`prediction.SwitchProcess`, `switching_prediction`) and the
prediction-versus-Monte-Carlo study (`comparisons.structural_gap`)."""

import csv

import numpy as np
import pytest

from simpilot.comparisons.structural_gap import Config, Row, run_study, write_outputs
from simpilot.pilots.structural.block import StructuralPilot
from simpilot.pilots.structural.model import ControlledElement, StructuralModel, StructuralParameters
from simpilot.pilots.structural.prediction import SwitchProcess
from tests.conftest import SMALL


def _autocovariance(sp: SwitchProcess, lags: np.ndarray) -> np.ndarray:
    """(1/pi) int_0^inf Phi_z(w) cos(w tau) dw."""
    w = np.linspace(0, 400, 800001)
    S = sp.spectrum(w)
    return np.array([np.trapezoid(S * np.cos(w * t), w) / np.pi for t in lags])


def test_switch_spectrum_integrates_to_the_indicator_variance_and_is_the_telegraph_for_exponential_dwells():
    sp = SwitchProcess.of(0.2, (0.5, 5.0), 0.5)
    assert sp.P1 == pytest.approx(0.2)
    assert sp.dwell_0_mean_s == pytest.approx(11.0)
    assert _autocovariance(sp, np.array([0.0]))[0] == pytest.approx(0.16, rel=2e-3)
    # the minimum dwell binds: the time fraction falls below the asked P1
    assert SwitchProcess.of(0.9, (0.5, 1.0), 0.5).P1 == pytest.approx(0.75 / 1.25)
    # exponential dwells (rates a out of 0, b out of 1): P0 P1 2 (a + b) / (w^2 + (a + b)^2)
    a, b = 1 / 4.0, 1 / 2.0
    expo = _Exponential(4.0, 2.0)
    w = np.array([0.0, 0.1, 0.7, 3.0])
    P0, P1 = b / (a + b), a / (a + b)
    np.testing.assert_allclose(expo.spectrum(w), P0 * P1 * 2 * (a + b) / (w**2 + (a + b) ** 2), rtol=1e-6)
    assert SwitchProcess.of(0.0).spectrum(w).max() == 0.0


class _Exponential(SwitchProcess):
    """Both dwells exponential (position 1's characteristic function overridden)."""

    def __init__(self, mean0: float, mean1: float):
        super().__init__((mean1, mean1), 0.0, mean0)

    def characteristic(self, omega, position):
        if position == 1:
            return 1 / (1 + 1j * np.asarray(omega, float) * self.dwell_1_s[0])
        return super().characteristic(omega, position)


def test_switch_autocovariance_matches_the_realisations_switch():
    """200 replicas x 400 s of the block's own switch: the autocovariance of its position at 0, 1, 3 and 8 s
    lies within 0.012 of the renewal-process formula (0.16 at lag 0)."""
    p = StructuralParameters(k=1, K_e=1.0, K_edot=1.0, K2=0.0, P1=0.2, T1_s=5.0)
    element = ControlledElement("K/s", 1.0, np.array([1.0]), np.array([1.0, 0.0]))
    dt = 0.02
    pilot = StructuralPilot(StructuralModel(p), element, dt, "e", "u", remnant=False)
    n_rep, n_ticks = 200, 20000
    pilot.reset(np.random.default_rng(3), n_rep)
    pos = np.empty((n_ticks, n_rep))
    zero = np.zeros((n_rep, 1))
    for k in range(n_ticks):
        pilot.step(zero)
        pos[k] = pilot.position
    z = pos - pos.mean()
    lags = np.array([0.0, 1.0, 3.0, 8.0])
    measured = [np.mean(z[int(t / dt):] * z[:n_ticks - int(t / dt)]) for t in lags]
    # the block's dwells are whole ticks: the formula with its own tick-rounded means is what it flies
    np.testing.assert_allclose(measured, _autocovariance(SwitchProcess.of(0.2, (0.5, 5.0), 0.5), lags), atol=0.012)


def _row(signal, hess, switching, mc, lo, hi):
    return Row(Config(0.95, (0.5, 5.0)), signal, hess, hess, switching, mc, lo, hi, 0.9, 0.5, (0.05, 0.2), 1.0)


def test_write_outputs_tables_and_counts(tmp_path):
    rows = [_row("mu_error_deg", 0.19, 0.25, 0.25, 0.248, 0.252), _row("lambda_deg", 0.27, 0.73, 0.40, 0.33, 0.45),
            _row("delta_ep_in", 0.5, 0.5, 0.5, 0.45, 0.55)]  # the last: an interval wider than the 2 % band
    md, path = write_outputs(rows, tmp_path)
    text = md.read_text()
    assert "| -24% | +0% | NO | yes |" in text and "| -32% | +82% | NO | NO |" in text
    assert "| +0% | +0% | undecided | undecided |" in text
    assert "hess agrees in 0, switching in 1" in text
    with open(path) as fh:
        table = list(csv.DictReader(fh))
    assert [r["signal"] for r in table] == ["mu_error_deg", "lambda_deg", "delta_ep_in"] and table[1]["switching"] == "0.73"


def test_study_on_the_single_axis_task():
    """The study end to end on the K/s lab task, remnant off (its Monte Carlo short): Eqs 6-7 and the
    mean describing function are remnant-free linear loops below the Monte Carlo; the switching injection
    only adds variance."""
    rows = run_study(SMALL, progress=False, replicas=16, duration_s=40.0, configs=[Config(0.95, (0.5, 5.0), "off")],
                     run_in_s=30.0, disturbance="sum_of_sines")
    assert [r.signal for r in rows] == ["error_deg", "u"]
    for r in rows:
        assert r.mc_low <= r.mc <= r.mc_high
        assert r.switching > r.mean_df and 0 < r.loop_gain < 1


def test_a_held_switch_predicts_its_positions_loop(small):
    """A pilot whose switch is held at 0 is flown as that position's linear pilot: its switching prediction
    (P1 = 0, no injection) is Hess's averaged loop at P1 = 0, and differs from the randomly switched one."""
    import dataclasses

    from simpilot.comparisons.structural_gap import variant
    from simpilot.pilots.structural.prediction import averaged_prediction, switching_prediction

    pilot = small.make_pilot("structural")
    held = variant(pilot, switch="0")
    axes = [a.switched_axis for a in held.axes]
    assert [a.switch.P1 for a in axes] == [0.0] and axes[0].axis.model.p.P1 == 0.0
    zero = [dataclasses.replace(a.axis, model=StructuralModel(dataclasses.replace(a.model.p, P1=0.0)))
            for a in pilot.axes]
    sw, av = switching_prediction(small.plant, axes), averaged_prediction(small.plant, zero)
    assert sw.variance["error_deg"] == pytest.approx(av.variance["error_deg"], rel=5e-3)
    random = switching_prediction(small.plant, [a.switched_axis for a in pilot.axes])
    assert abs(random.variance["error_deg"] / sw.variance["error_deg"] - 1) > 0.01
    with pytest.raises(ValueError, match="model must be"):
        pilot.predict(small.plant, "hess")
