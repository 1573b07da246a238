"""The reticle disturbance: sines' frequencies and power, consistency of the states, seeds."""

import numpy as np
import pytest

from simpilot.disturbances import FilteredNoise, SumOfSines, design_sines
from simpilot.errors import ConfigError


def band_power_closed_form(lo, hi, k=0.433**2, a=0.25, b=0.5):
    """(1/pi) int k / ((w^2 + a^2)(w^2 + b^2)) dw by partial fractions."""
    prim = lambda w: k / (b**2 - a**2) * (np.arctan(w / a) / a - np.arctan(w / b) / b)  # noqa: E731
    return (prim(hi) - prim(lo)) / np.pi


def test_sines_frequencies_are_distinct_harmonics(task):
    s = task.sines
    assert len(s.omega_rad_s) == 13
    w0 = 2 * np.pi / 81.92
    np.testing.assert_allclose(s.omega_rad_s / w0, s.harmonics, rtol=1e-12)
    assert np.all(np.diff(s.harmonics) > 0) and s.harmonics[0] == 1
    # the top sine sits at the band edge holding band_power_fraction of the variance
    edge = task.shaping_filter.band_edge(task.disturbance.band_power_fraction)
    assert s.omega_rad_s[-1] == pytest.approx(edge, abs=w0)
    assert band_power_closed_form(0, edge) == pytest.approx(0.999 * band_power_closed_form(0, np.inf), rel=1e-8)


def test_sines_power_matches_filter(task):
    s = task.sines
    for i in range(13):
        lo, hi = s.band_edges_rad_s[i], s.band_edges_rad_s[i + 1]
        power = band_power_closed_form(lo, hi, k=0.433**2 * task.disturbance.intensity)
        assert s.amplitude[i] ** 2 / 2 == pytest.approx(power, rel=1e-7)
    assert s.variance == pytest.approx(task.shaping_filter.variance(), rel=1e-9)


def run_outputs(dist, rng, n, ticks):
    dist.reset(rng, n)
    out = []
    for _ in range(ticks):
        out.append(dist.outputs().copy())
        dist.advance()
    return np.array(out)  # (ticks, replicas, outputs)


def test_sum_of_sines_outputs_are_consistent(task):
    """pipper(t) = sum a sin(w t + phi) exactly; the filter's other output, the pipper rate
    pip1 - 0.5 pip2, is its derivative; the window variance equals the design."""
    s, dt = task.sines, task.dt_s
    dist = SumOfSines(task.shaping_filter, s, dt)
    assert [o.name for o in dist.output_signals] == ["pipper_deg", "pipper_rate_deg_s"]
    y = run_outputs(dist, np.random.default_rng(5), 2, 8192)
    t = np.arange(8192) * dt
    pipper = np.sin(t[:, None] * s.omega_rad_s + dist.phases[0]) @ s.amplitude
    np.testing.assert_allclose(y[:, 0, 0], pipper, atol=1e-12)
    rate = np.cos(t[:, None] * s.omega_rad_s + dist.phases[0]) @ (s.amplitude * s.omega_rad_s)
    np.testing.assert_allclose(y[:, 0, 1], rate, atol=1e-12)
    assert np.mean(y[:, :, 0] ** 2, axis=0) == pytest.approx([s.variance] * 2, rel=1e-10)
    dist.observe(["pipper_rate_deg_s"])
    np.testing.assert_array_equal(run_outputs(dist, np.random.default_rng(5), 2, 50)[:, :, 0], y[:50, :, 1])


def test_sum_of_sines_phases_follow_the_seed(task):
    a = SumOfSines(task.shaping_filter, task.sines, task.dt_s)
    b = SumOfSines(task.shaping_filter, task.sines, task.dt_s)
    a.reset(np.random.default_rng(11), 3)
    b.reset(np.random.default_rng(11), 3)
    np.testing.assert_array_equal(a.phases, b.phases)
    b.reset(np.random.default_rng(12), 3)
    assert not np.allclose(a.phases, b.phases)
    assert np.all((a.phases >= 0) & (a.phases < 2 * np.pi))


def test_filtered_noise_is_stationary_with_the_filter_variance(task):
    """Many replicas, two time points: sample variance of the pipper within a 99.9% chi-square
    interval of the Lyapunov variance, at t = 0 and after 30 s."""
    from scipy import stats

    n = 4000
    dist = FilteredNoise(task.shaping_filter, task.dt_s)
    y = run_outputs(dist, np.random.default_rng(3), n, 3001)
    dist.close()
    var = task.shaping_filter.variance()
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], n - 1) / (n - 1)
    for sample in (y[0, :, 0], y[-1, :, 0]):
        assert lo * var < sample.var(ddof=1) < hi * var


def test_filtered_noise_over_spans_is_its_ticks(task):
    """`outputs_over` (a fused run's) gives, bit for bit, the outputs of `outputs` and `advance` tick by tick from the
    same seed, over spans of odd and even lengths; and so does a stepper with an operating point, which steps by
    its calls."""
    from simpilot.linear.stepper import LinearStepper

    spans, ticked = (FilteredNoise(task.shaping_filter, task.dt_s) for _ in range(2))
    spans.reset(np.random.default_rng(4), 7)
    ticked.reset(np.random.default_rng(4), 7)
    over = np.concatenate([spans.outputs_over(n) for n in (3, 8, 1, 64, 5)])
    one_by_one = []
    for _ in range(len(over)):
        one_by_one.append(ticked.outputs().copy())
        ticked.advance()
    assert np.array_equal(over, np.array(one_by_one))
    assert np.array_equal(spans.outputs(), ticked.outputs())
    rng = np.random.default_rng(5)
    Phi, G, C, D = 0.5 * rng.standard_normal((3, 3)), rng.standard_normal((3, 2)), rng.standard_normal((2, 3)), \
        np.array([[1.0, 0.0], [0.0, 0.0]])
    a, b = LinearStepper(Phi, G, C, D, np.array([1.0, 2.0])), LinearStepper(Phi, G, C, D, np.array([1.0, 2.0]))
    a.reset(np.ones((4, 3)))
    b.reset(np.ones((4, 3)))
    v = rng.standard_normal((5, 4, 2))
    want = []
    for vk in v:
        want.append(b.outputs(vk).copy())
        b.advance(vk)
    assert np.array_equal(a.outputs_over(v), np.array(want))
    for spans_or_ticks in (spans, ticked):
        spans_or_ticks.close()


def test_design_rejects_bad_parameters(task):
    with pytest.raises(ConfigError, match="n_sines must be >= 1, got 0"):
        design_sines(task.shaping_filter, 0, 81.92, 0.99)
    with pytest.raises(ConfigError, match=r"band_power_fraction must be in \(0, 1\), got 1.5"):
        design_sines(task.shaping_filter, 13, 81.92, 1.5)


def test_band_power_is_the_spectrums_integral_for_a_defective_filter():
    """The frequency-limited covariance against quadrature of the spectrum, on a filter whose A is not
    diagonalisable (a double real pole) beside a lightly damped pair."""
    from scipy import integrate

    from simpilot.disturbances import ShapingFilter
    from simpilot.linear.statespace import StateSpace
    from simpilot.signals import Signal

    A = np.array([[-0.5, 1.0, 0.0, 0.0], [0.0, -0.5, 0.0, 0.0], [0.0, 0.0, -0.1, 2.0], [0.0, 0.0, -2.0, -0.1]])
    sig = lambda n: Signal(n, "1")  # noqa: E731
    model = StateSpace(A, np.zeros((4, 0)), np.array([[1.0, 0.0, 0.3, 0.0]]), np.zeros((1, 0)),
                       np.array([[0.0], [1.0], [0.0], [1.0]]), tuple(map(sig, "abcd")), (), (sig("r"),), (sig("w"),))
    filt = ShapingFilter(model, 0.7, "r")
    for lo, hi in [(0.0, 0.3), (0.3, 1.9), (1.9, 2.1), (2.1, 50.0)]:
        quad, _ = integrate.quad(filt.spectrum, lo, hi, limit=400, epsabs=1e-14, epsrel=1e-12)
        assert filt.band_power(lo, hi) == pytest.approx(quad / np.pi, rel=1e-9)
    assert filt.band_power(0.0, np.inf) == pytest.approx(filt.variance(), rel=1e-12)
