"""Hess's structural model: elements, the stability-limit property, the switch, measurement."""

import dataclasses

import numpy as np
import pytest

from simpilot.analysis import describing_function
from simpilot.comparisons.hess import WindowRecorder, experiment
from simpilot.errors import ConfigError
from simpilot.pilots.crossover.block import CrossoverPilot
from simpilot.pilots.crossover.model import CrossoverAxis
from simpilot.pilots.structural.block import StructuralPilot
from simpilot.pilots.structural.model import StructuralModel, rate_loop_critical_ratio
from simpilot.pilots.structural.reading import read_cases
from simpilot.statistics import mean_ci
from tests.conftest import HESS


@pytest.fixture(scope="module")
def hess():
    cases, exp = read_cases(HESS)
    return {c.name: c for c in cases}, exp


def test_elements_match_closed_forms(hess):
    cases, _ = hess
    c = cases["K/s^2"]
    p = c.params
    m = StructuralModel(p)
    w = np.array([0.3, 2.0, 11.0])
    s = 1j * w
    a = 1 / p.T1_s
    np.testing.assert_allclose(m.Y_pn(s), 100 / (s**2 + 2 * 0.707 * 10 * s + 100))
    np.testing.assert_allclose(m.Y_f(s), s / (s + a))
    np.testing.assert_allclose(m.Y_m(s), p.K2 * s / (s + a) ** 2)
    inner = m.Y_pn(s) / (1 + m.Y_pn(s) * (m.Y_f(s) + m.Y_m(s)))
    np.testing.assert_allclose(m.inner(s), inner, rtol=1e-12)
    np.testing.assert_allclose(m.pilot(s, 0), p.K_e * np.exp(-0.14 * s) * inner, rtol=1e-12)
    np.testing.assert_allclose(m.pilot(s, 1), p.K_edot * s * np.exp(-0.34 * s) * inner, rtol=1e-12)
    # Eqs 6-7: log-magnitude and phase averages
    y = m.averaged(w)
    y0, y1 = m.pilot(s, 0), m.pilot(s, 1)
    np.testing.assert_allclose(np.log(np.abs(y)), 0.8 * np.log(np.abs(y0)) + 0.2 * np.log(np.abs(y1)))


def test_table_gains_sit_at_the_rate_loop_stability_limit(hess):
    """K_edot as large as absolute stability of the switch-1 loop allows: under the reading used the
    critical gain / Table 1 value is 1.008 (K), 0.968 (K/s), 1.138 (K/s^2), 0.964 (K/s peripheral) and
    1.009 (the third-order element at K = 1); no gain stabilises it for K/s(s-1); the rejected reading
    Y_m = K2 / (s + 1/T)^k misses by half (0.484 for K/s)."""
    cases, _ = hess
    for name, ratio in (("K", 1.008), ("K/s", 0.968), ("K/s^2", 1.138), ("K/s peripheral", 0.964)):
        assert rate_loop_critical_ratio(cases[name]) == pytest.approx(ratio, abs=5e-4), name
    assert rate_loop_critical_ratio(cases["K/s(s-1)"]) is None
    c = cases["K/s"]
    assert rate_loop_critical_ratio(c, StructuralModel(c.params, "position")) == pytest.approx(0.484, abs=5e-4)
    third = cases["K/s(s^2+1.414s+1)"]
    at_unit_gain = dataclasses.replace(third, element=dataclasses.replace(third.element, gain=1.0))
    assert rate_loop_critical_ratio(at_unit_gain) == pytest.approx(1.009, abs=5e-4)


def _structural_run(case, exp, n, duration, **kw):
    ex = experiment(case, exp)
    pilot = StructuralPilot(StructuralModel(case.params), case.element, ex.dt_s, "error", "u", **kw)
    res = ex.loop(pilot).run(n_replicas=n, seed=2, duration_s=duration)
    return pilot, res


def test_switch_time_fraction(hess):
    """40 replicas x 400 s with position-1 dwells of 2.75 s on average: P1 lies in the 99 % interval
    of the mean time fraction in position 1."""
    cases, exp = hess
    pilot, res = _structural_run(cases["K/s^2"], exp, 40, 400.0, remnant=False)
    lo, hi = mean_ci(pilot.time_in_1 / res.n_ticks, level=0.99).interval()
    assert lo < 0.2 < hi and hi - lo < 0.04


def test_fourier_describing_function_recovers_a_known_linear_pilot(hess):
    """A gain and an exact 0.2 s delay on K/s in periodic steady state: U/E = K e^{-j w tau}."""
    cases, exp = hess
    ex = experiment(cases["K/s"], exp)
    pilot = CrossoverPilot([CrossoverAxis("error", "u", 2.0, 0.0, 0.0, 0.2)], ("u",), ex.dt_s)
    start, n = 6000, 4096
    rec = WindowRecorder(start, n)
    ex.loop(pilot).run(n_replicas=2, seed=0, duration_s=(start + n) * ex.dt_s, sinks=(rec,))
    e, u = rec.data
    Y = describing_function(u, e, ex.sines.harmonics)
    expected = np.broadcast_to(2.0 * np.exp(-1j * ex.sines.omega_rad_s * 0.2), Y.shape)
    np.testing.assert_allclose(Y, expected, rtol=1e-6)


def test_switch_held_at_zero_matches_the_linear_model(hess):
    """Without remnant and with the switch held at 0 the measured Y_p is the model's Y_p0 up to
    the half-tick lag of the held display (a phase of omega dt / 2)."""
    cases, exp = hess
    case = cases["K/s"]
    ex = experiment(case, exp)
    model = StructuralModel(case.params)
    pilot = StructuralPilot(model, case.element, ex.dt_s, "error", "u", remnant=False, switch="0")
    start, n = 4000, 4096
    rec = WindowRecorder(start, n)
    ex.loop(pilot).run(n_replicas=1, seed=0, duration_s=(start + n) * ex.dt_s, sinks=(rec,))
    e, u = rec.data
    w = ex.sines.omega_rad_s
    Y = describing_function(u, e, ex.sines.harmonics)[0]
    ratio = Y / (model.pilot(1j * w, 0) * np.exp(-1j * w * ex.dt_s / 2))
    assert np.max(np.abs(20 * np.log10(np.abs(ratio)))) < 0.2
    assert np.max(np.abs(np.degrees(np.angle(ratio)))) < 1.0


@pytest.mark.parametrize("old,new,match", [
    ("P1 = 0.05\nT1_s = 5.0\n\n[[cases]]\nname = \"K/s\"", "P1 = 1.5\nT1_s = 5.0\n\n[[cases]]\nname = \"K/s\"",
     r"cases\[0\]: P1 = 1.5 is a probability and must be <= 1"),
    ("num = [1.0]\nden = [1.0]\n", "num = [1.0, 0.0]\nden = [1.0]\n",
     r"cases\[0\]: controlled element is improper \(num degree > den degree\)"),
    ("tau_0_s = 0.14", "tau_0_s = -0.14", r"model: 'tau_0_s' = -0.14 must be >= 0"),
])
def test_bad_parameter_files(tmp_path, old, new, match):
    text = HESS.read_text()
    assert text.count(old) == 1
    bad = tmp_path / "hess.toml"
    bad.write_text(text.replace(old, new))
    with pytest.raises(ConfigError, match=match):
        read_cases(bad)
