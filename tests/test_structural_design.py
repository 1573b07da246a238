"""The structural pilot on an arbitrary plant: the parameter rule, the averaged-loop prediction,
and the two-axis F-14 pilot."""

import dataclasses
import json

import numpy as np
import pytest
from scipy import signal

from simpilot.errors import ConfigError, NumericalError
from simpilot.pilots.structural.block import StructuralAxesPilot, StructuralPilot
from simpilot.pilots.structural.model import StructuralModel, critical_gains, frozen_system
from simpilot.pilots.structural.prediction import (SWITCH_D_OMEGA, SWITCH_OMEGA_MAX, Convolution, SwitchProcess,
                                                   averaged_prediction)
from simpilot.pilots.structural.reading import read_cases
from simpilot.pilots.structural.rule import (AxisPlant, DesignRule, SightRotation, axis_plant, design_axis,
                                            displaced_plants, element_plant, intersection, stable_gain_ranges)
from simpilot.sinks.scores import ScoreAccumulator
from simpilot.statistics import mean_ci
from simpilot.task import load_task

from .conftest import HESS, SMALL, TASK, designed, make_loop, write_variant

DT = 0.01


@pytest.fixture(scope="module")
def rows():
    cases, _ = read_cases(HESS)
    by_name = {c.name: c for c in cases}
    return {by_name[n].params.k: by_name[n] for n in ("K", "K/s", "K/s^2", "K/s(s^2+1.414s+1)")}, by_name


def test_discrete_system_is_the_map_step_runs(rows):
    """The frozen-switch linear map equals the time-domain pilot tick for tick (switch held, no remnant)."""
    case = rows[0][1]
    e = np.random.default_rng(1).standard_normal(400)
    e[0] = 0.0  # the realisation's first rate sample is 0, the difference operator's is e[0] / dt
    for position in (0, 1):
        pilot = StructuralPilot(StructuralModel(case.params), case.element, DT, "e", "u", remnant=False,
                                switch=str(position))
        pilot.reset(np.random.default_rng(0), 1)
        u = np.array([pilot.step(np.array([[x]]))[0, 0] for x in e])
        d = pilot.frozen_system(position)
        _, y, _ = signal.dlsim((d.Phi, d.G, d.C, d.D, DT), e)
        np.testing.assert_allclose(u, y[:, 0], atol=1e-12 * np.max(np.abs(u)))


@pytest.mark.parametrize("name", ["K", "K/s", "K/s^2"])
def test_discrete_stability_limits_match_the_continuous_nyquist_test(rows, name):
    """Two independent stability tests agree: the discrete loop's eigenvalues (the realisation at
    100 Hz) and the exact-delay Nyquist count of the continuous loop with the sampled loop's extra
    lag: half a tick for each zero-order-held block with dynamics (the pilot's inner loop, and the
    element unless it is a pure gain) and, in switch position 1, for the backward-difference rate."""
    case = rows[1][name]
    model = StructuralModel(case.params)
    for position, gain in ((0, case.params.K_e), (1, case.params.K_edot)):
        unit = dataclasses.replace(case.params, K_e=1.0, K_edot=1.0)
        d = frozen_system(StructuralModel(unit), position, DT)
        discrete = stable_gain_ranges(element_plant(case.element, DT), d, DT, DesignRule())[-1][1]
        N, D, tau = model.loop_tf(case.element, position)
        held = 1 + (len(case.element.den) > 1) + position
        continuous = critical_gains(N, D, tau + held * DT / 2)[-1][1]
        assert discrete == pytest.approx(continuous, rel=5e-3), (position, gain)


@pytest.mark.parametrize("name", ["K", "K/s", "K/s^2", "K/s(s^2+1.414s+1)"])
def test_rule_gives_the_table_rows_back_on_their_own_elements(rows, name):
    by_k, by_name = rows
    case = by_name[name]
    d = design_axis(element_plant(case.element, DT), by_k, DT)
    assert (d.row, d.params.k, d.sign) == (name, case.params.k, 1)
    assert d.params.T1_s == case.params.T1_s and d.params.P1 == case.params.P1 and d.params.K2 == case.params.K2
    assert d.params.K_e == pytest.approx(case.params.K_e, rel=1e-6)
    assert d.params.K_edot == pytest.approx(0.95 * d.K_edot_range[1], rel=1e-9)
    if np.count_nonzero(case.element.den) == 1:  # a pure K/s^k: its gain at any frequency
        assert d.equivalent_gain == pytest.approx(case.element.gain, rel=1e-3)


def test_gains_scale_inversely_with_the_plant_gain(rows):
    by_k, by_name = rows
    el = by_name["K/s"].element
    d1 = design_axis(element_plant(el, DT), by_k, DT)
    d4 = design_axis(element_plant(dataclasses.replace(el, gain=4.0), DT), by_k, DT)
    assert d4.params.K_e == pytest.approx(d1.params.K_e / 4, rel=2e-3)
    assert d4.params.K_edot == pytest.approx(d1.params.K_edot / 4, rel=2e-3)
    assert d4.equivalent_gain == pytest.approx(4.0, rel=1e-3)


def test_stated_margins_are_kept_or_the_design_refused(rows):
    """A stated K_e gain margin and averaged-loop phase margin: a design that keeps them is unchanged, one that
    cannot is refused with the margin it misses."""
    by_k, by_name = rows
    plant = element_plant(by_name["K/s^2"].element, DT)
    d = design_axis(plant, by_k, DT)
    lo, hi = d.K_e_range
    gm_db = 20 * np.log10(min(hi / d.params.K_e, d.params.K_e / lo if lo else np.inf))
    kept = design_axis(plant, by_k, DT, DesignRule(min_gain_margin_db=gm_db - 0.1,
                                                   min_phase_margin_deg=d.phase_margin_deg - 1))
    assert kept == d
    with pytest.raises(NumericalError, match="K_e's gain margin .* below the stated"):
        design_axis(plant, {2: by_k[2]}, DT, DesignRule(min_gain_margin_db=gm_db + 0.5, T1_ladder=(0,)))
    with pytest.raises(NumericalError, match="phase margin"):
        design_axis(plant, {2: by_k[2]}, DT, DesignRule(min_phase_margin_deg=d.phase_margin_deg + 1, T1_ladder=(0,)))


def test_intersection_of_gain_ranges():
    assert intersection([[(0.0, 1.0), (2.0, np.inf)], [(0.5, 3.0)]]) == [(0.5, 1.0), (2.0, 3.0)]
    assert intersection([[(0.0, 1.0)], [(1.0, 2.0)]]) == []


def test_displaced_plants_narrow_the_gains_to_what_holds_on_every_member(rows):
    """Rule step 5: a design with a family keeps its gains inside the stable range on each member; a member
    with twice the plant's gain lowers K_e's upper limit by half and the design with it."""
    by_k, by_name = rows
    plant = element_plant(by_name["K/s^2"].element, DT)
    doubled = AxisPlant("2x", dataclasses.replace(plant.discrete, C=2 * plant.discrete.C), plant.Y_c)
    alone = design_axis(plant, by_k, DT)
    both = design_axis(plant, by_k, DT, displaced=(doubled,))
    assert both.K_e_range[1] == pytest.approx(alone.K_e_range[1] / 2, rel=3e-3)
    assert both.params.K_e < alone.params.K_e
    for member in (plant, doubled):
        for position, gain in ((0, both.params.K_e), (1, both.params.K_edot)):
            unit = frozen_system(StructuralModel(dataclasses.replace(both.params, K_e=both.sign, K_edot=both.sign)),
                                 position, DT)
            assert any(lo < abs(gain) < hi for lo, hi in stable_gain_ranges(member, unit, DT, DesignRule()))


def test_displaced_sight_rows_on_the_f14(task):
    """The azimuth display gains -e_0 roll and the elevation display +a_0 roll (rad), for +-displacement."""
    plant, dt = task.plant, task.dt_s
    sight = SightRotation("lambda_deg", "mu_error_deg", "phi_deg", 8.0)
    names = plant.discrete(dt).names
    C = plant.discrete(dt).C_v
    roll = C[names.index("phi_deg")]
    for display, sign in (("lambda_deg", -1.0), ("mu_error_deg", 1.0)):
        family = displaced_plants(plant, axis_plant(plant, display, "delta_ap_in", dt), display, "delta_ap_in", dt, sight)
        assert len(family) == 2
        for member, d in zip(family, (8.0, -8.0)):
            np.testing.assert_allclose(member.discrete.C[0], C[names.index(display)] + sign * np.deg2rad(d) * roll)
    rate = axis_plant(plant, "mu_error_rate_deg_s", "delta_ep_in", dt)
    assert displaced_plants(plant, rate, "mu_error_rate_deg_s", "delta_ep_in", dt, sight) == ()
    azimuth = axis_plant(plant, "lambda_deg", "delta_ap_in", dt)
    with pytest.raises(ConfigError, match="roll signal 'bank_deg' is not a linear signal"):
        displaced_plants(plant, azimuth, "lambda_deg", "delta_ap_in", dt, dataclasses.replace(sight, roll="bank_deg"))


def test_the_running_remnant_scaling_is_bounded(rows):
    """Errors far beyond the closure's variance raise the remnant's scaling to REMNANT_VARIANCE_CAP times it, no more."""
    from simpilot.pilots.structural.block import REMNANT_VARIANCE_CAP

    case = rows[1]["K/s"]
    axis = StructuralPilot(StructuralModel(case.params), case.element, DT, "e", "u", variance_time_constant_s=0.05,
                           initial_error_variance=0.5)
    axis.reset(np.random.default_rng(0), 3)
    for _ in range(200):
        axis.step(np.full((3, 1), 100.0))
    assert np.all(axis._var == pytest.approx(REMNANT_VARIANCE_CAP * 0.5))
    axis.close()


def test_a_plant_no_row_can_fly_is_refused(rows):
    with pytest.raises(NumericalError, match="K/s\\(s-1\\): no structural-model design satisfies the rule"):
        design_axis(element_plant(rows[1]["K/s(s-1)"].element, DT), rows[0], DT)


def _frozen(pilot: StructuralAxesPilot, dt: float, remnant: bool, prediction=None) -> list[StructuralPilot]:
    """The same axes with the switch held at 0 and P1 = 0, so the averaged model is exact."""
    out = []
    for i, a in enumerate(pilot.axes):
        running = prediction is None or prediction.running[i]
        out.append(StructuralPilot(StructuralModel(dataclasses.replace(a.model.p, P1=0.0)), a.element, dt,
                                   a.displays[0], a.controls[0], remnant=remnant, switch="0",
                                   variance_time_constant_s=10.0 if running else np.inf,
                                   initial_error_variance=1.0 if prediction is None else prediction.error_variance[i]))
    return out


def _held_switch_run(task, remnant: bool, n_replicas: int):
    """(Monte Carlo mean-square error estimate, averaged prediction) with the switch held at 0."""
    pilot = designed(task, "structural")
    pred = averaged_prediction(task.plant, [a.axis for a in _frozen(pilot, task.dt_s, False)])
    loop_pilot = StructuralAxesPilot(_frozen(pilot, task.dt_s, remnant, pred), task.controls)
    acc = ScoreAccumulator(("error_deg",), task.signals, int(round(task.run_in_s / task.dt_s)))
    make_loop(task, loop_pilot).run(n_replicas=n_replicas, seed=3, duration_s=task.run_in_s + task.measurement_s,
                                    sinks=(acc,))
    return mean_ci(acc.results()["error_deg"] ** 2), pred


def test_the_switching_convolution_is_scipys_fftconvolve_bit_for_bit():
    """The prediction's switching-remnant convolution on its own grid (a spectrum by the switch's kernel) and on odd
    lengths: `scipy.signal.fftconvolve(..., mode="same")`'s numbers exactly, the kernel transformed once."""
    rng = np.random.default_rng(3)
    n_w = int(round(SWITCH_OMEGA_MAX / SWITCH_D_OMEGA))
    kernel = SwitchProcess.of(0.3).spectrum(np.arange(-n_w, n_w + 1) * SWITCH_D_OMEGA)
    spectra = [rng.random(2 * n_w), rng.random(2 * n_w)]
    convolution = Convolution(2 * n_w, kernel)
    for spectrum in spectra:  # one kernel, several signals
        np.testing.assert_array_equal(convolution.same(spectrum), signal.fftconvolve(spectrum, kernel, mode="same"))
    for n, k in ((10, 21), (11, 7), (100, 100), (7, 3)):
        a, b = rng.standard_normal(n), rng.standard_normal(k)
        np.testing.assert_array_equal(Convolution(n, b).same(a), signal.fftconvolve(a, b, mode="same"))


def test_averaged_prediction_is_the_held_switch_loop_as_dt_goes_to_zero():
    """P1 = 0: the averaged loop is the linear loop. Under sines the window variance is the same for
    every phase draw, so the comparison is exact: the gap is the sampled loop's lag and halves with dt."""
    gaps = []
    for dt in (0.01, 0.005):
        task = dataclasses.replace(load_task(SMALL, "sum_of_sines"), dt_s=dt, run_in_s=80.0)
        est, pred = _held_switch_run(task, remnant=False, n_replicas=2)
        assert est.half_width < 1e-6 * est.mean
        gaps.append(est.mean / pred.A[0] - 1)
    assert 0 < gaps[1] < gaps[0] < 0.1
    assert gaps[0] / gaps[1] == pytest.approx(2.0, rel=0.15)


def test_remnant_closure_against_monte_carlo():
    """With the remnant following the running error variance, the error variance approaches the
    closure sigma^2 = A / (1 - B) (0 < B < 1 for K/s); at dt = 2.5 ms the sampled loop's own lag
    leaves a few per cent."""
    task = dataclasses.replace(load_task(SMALL), dt_s=0.0025, run_in_s=20.0)
    est, pred = _held_switch_run(task, remnant=True, n_replicas=128)
    assert pred.running.all() and 0.1 < pred.B[0, 0] < 1
    target = pred.variance["error_deg"]
    lo, hi = est.interval()
    assert lo <= target * 1.06 and target <= hi, (est, target)


@pytest.fixture(scope="module")
def f14_pilot(task):
    return designed(task, "structural")


def test_f14_designs(f14_pilot):
    """The rule on the F-14 (docs/guide/pilots.md): elevation on the K/s row, K_e 2.098, K_edot 0.805, crossover
    3.10 rad/s; azimuth on the K/s^2 row with T1 moved to 40 s, K_e 1.002, K_edot 2.370, crossover
    0.691 rad/s. Elevation's remnant closes (B 0.33); the azimuth loop is so sensitive to stick noise
    that its remnant alone would carry 24 times its error variance, so it is scaled by the remnant-free
    variance. Every combination of held switches decays (slowest -0.0082 1/s)."""
    el, az = f14_pilot.designs
    expected = ((el, "K/s", 5.0, 2.0977, 0.80474, 3.0979), (az, "K/s^2", 40.0, 1.0018, 2.3702, 0.69077))
    for d, row, T1, K_e, K_edot, crossover in expected:
        assert (d.row, d.sign, d.params.T1_s) == (row, 1, T1)
        assert (d.params.K_e, d.params.K_edot, d.crossover_rad_s) == pytest.approx((K_e, K_edot, crossover), rel=1e-4)
        lo, hi = d.K_e_range
        assert lo < d.params.K_e < hi and d.params.K_edot == pytest.approx(0.95 * d.K_edot_range[1], rel=1e-12)
    pred = f14_pilot.prediction
    assert pred.running.tolist() == [True, False]
    assert (pred.B[0, 0], pred.B[1, 1]) == pytest.approx((0.32843, 24.107), rel=1e-4)
    rates = f14_pilot.growth_rates
    assert rates[(0, 0)] == pytest.approx(-0.011234, rel=1e-3) and max(rates.values()) == pytest.approx(-0.0082, rel=1e-3)


def test_f14_prediction_on_a_rebuilt_plant_is_the_designed_one(task, f14_pilot):
    """predict(plant) on a plant other than the design plant (here an equal one, built again) works its
    prediction and run-in decay out on that plant."""
    other = load_task(TASK).plant
    assert other is not task.plant
    fresh, kept = f14_pilot.predict(other, "averaged"), f14_pilot.predict(task.plant, "averaged")
    assert fresh.slowest_decay_per_s == pytest.approx(kept.slowest_decay_per_s, rel=1e-9)
    assert fresh.slowest_decay_per_s == pytest.approx(0.011234, rel=1e-3)
    for name in task.scores:
        assert fresh.rms(name) == pytest.approx(kept.rms(name), rel=1e-9)


def test_f14_flies_with_the_structural_pilot(task, f14_pilot):
    """16 replicas of real switching over a 60 s run-in and the 81.92 s window: the elevation error is
    less than half the hands-off one (the pipper's own RMS, predicted exactly by the null pilot) in
    every replica, and above Hess's switch-averaged prediction (the 95 % interval lies above it: the
    averaged describing function flatters the real switch on this plant), while the prediction with
    the switch's own injection as remnant lies in that interval."""
    from simpilot import runner

    hands_off = task.make_pilot("none").predict(task.plant).rms("mu_error_deg", "discrete")
    assert hands_off == pytest.approx(task.sines.variance ** 0.5, rel=1e-9)
    long = dataclasses.replace(task, run_in_s=60.0)
    out = runner.run(long, f14_pilot, n_replicas=16, seed=0, duration_s=60.0 + task.measurement_s)
    mu = out.scores["mu_error_deg"]
    assert np.all(mu < 0.5 * hands_off)
    lo, hi = mean_ci(mu**2).interval()
    assert np.sqrt(lo) > f14_pilot.predict(task.plant, "averaged").rms("mu_error_deg")
    assert np.sqrt(lo) < f14_pilot.predict(task.plant).rms("mu_error_deg") < np.sqrt(hi)


@pytest.mark.parametrize("old,new,match", [
    ('rows = ["K", "K/s", "K/s^2", "K/s(s^2+1.414s+1)"]', 'rows = ["K", "K/s", "K/S^2"]', "not in"),
    ('rows = ["K", "K/s", "K/s^2", "K/s(s^2+1.414s+1)"]', 'rows = ["K/s", "K/s peripheral"]', "same order"),
    ('[[pilots.structural.axes]]\ndisplay = "lambda_deg"', '[[pilots.structural.axes]]\ndisplay = "lambda_rate"',
     "not one of the task's displays"),
    ('table = "hess_table1.toml"', 'table = "missing.toml"', "missing.toml"),
    ('rate_gain_fraction = 0.95', 'rate_gain_fraction = -1', "rate_gain_fraction"),
    ('rate_gain_fraction = 0.95', 'rate_gain_fraction = 0.95\n[pilots.structural.sight]\nazimuth = "lambda"\n'
     'elevation = "mu_error_deg"\nroll = "phi_deg"\ndisplacement_deg = 8.0', "azimuth 'lambda' is not a display"),
    ('rate_gain_fraction = 0.95', 'rate_gain_fraction = 0.95\n[pilots.structural.sight]\nazimuth = "lambda_deg"\n'
     'elevation = "mu_error_deg"\nroll = "phi_deg"\ndisplacement = 8.0', "displacement"),
])
def test_bad_structural_sections(tmp_path, old, new, match):
    path = write_variant(tmp_path, TASK, old, new)
    with pytest.raises(ConfigError, match=match):
        load_task(path).make_pilot("structural")


def test_cli_predict_montecarlo_side_by_side_and_log_metadata(capsys, tmp_path):
    from simpilot.cli import main
    from simpilot.sinks.mcap_log import read_log

    assert main(["predict", str(SMALL), "--pilot", "structural"]) == 0
    out = capsys.readouterr().out
    assert "Table row 'K/s' (k = 1)" in out and "sigma error_deg" in out
    assert main(["montecarlo", str(SMALL), "--pilot", "ocm", "--pilot", "structural", "--replicas", "8",
                 "--chunks", "1", "--run-in", "10", "--window", "10"]) == 1  # the switch's u: NO (reference.EXIT)
    out = capsys.readouterr().out
    assert "pilot structural" in out and "side by side" in out
    table = out.split("side by side")[1].splitlines()
    assert "ocm" in table[1] and "structural" in table[1] and table[2].split()[0] == "error_deg"
    log = tmp_path / "s.mcap"
    assert main(["run", str(SMALL), "--pilot", "structural", "--duration", "8", "--log", str(log)]) == 0
    (axis,) = json.loads(read_log(log).metadata["pilot_parameters"]).values()
    assert axis["k"] == 1 and axis["K_e"] == pytest.approx(22.2 / 2, rel=2e-3)  # Table K_e over K = 2


def test_critical_gains_see_a_root_crossing_at_the_origin():
    """1 + K e^{-0.34 s} / (s - 1): the real root 1 - K crosses s = 0 at K = 1 (the Nyquist curve meets the
    real axis at omega = 0, not at a sign change of its imaginary part); the delay ends stability where
    omega tau = atan(omega), at K = sqrt(omega^2 + 1)."""
    from scipy.optimize import brentq

    (lo, hi), = critical_gains(np.array([1.0]), np.array([1.0, -1.0]), 0.34)
    w = brentq(lambda w: w * 0.34 - np.arctan(w), 0.1, 10.0)
    assert lo == pytest.approx(1.0, rel=1e-9) and hi == pytest.approx(np.hypot(w, 1.0), rel=1e-4)


@pytest.mark.parametrize("N, D, tau", [
    ([1.0], [1.0, 0.4, 1.0, 0.0], 0.2),              # K / (s (s^2 + 0.4 s + 1)) behind a delay: one range
    ([1.0, 0.2, 4.0], [1.0, 0.02, 1.0, 0.0], 0.1),   # lightly damped zeros above a pole pair: two ranges
    ([1.0, 2.0, 1.0], [1.0, 0.0, 0.0, 0.0], 0.05),    # K (s + 1)^2 / s^3: stable from a least gain
    ([2.0], [1.0, -1.0], 0.34),                       # an unstable pole the loop stabilises, then the delay ends it
])
def test_critical_gains_carry_the_count_as_the_argument_principle_counts_every_interval(N, D, tau):
    """The D-decomposition's ranges against the argument principle run on every interval between the crossing
    gains (the count carried across each crossing by its direction must be the count itself)."""
    from simpilot.pilots.structural.model import _RightHalfPlaneZeros

    N, D = np.array(N), np.array(D)
    ranges = critical_gains(N, D, tau)
    zeros = _RightHalfPlaneZeros(N, D, tau)
    gains = np.concatenate([np.logspace(-3, 3, 241), [np.sqrt(lo * hi) for lo, hi in ranges if 0 < lo and hi < np.inf]])
    inside = np.array([any(lo < K < hi for lo, hi in ranges) for K in gains])
    counted = np.array([zeros(K) == 0 for K in gains])
    near_an_edge = np.array([any(abs(np.log(K / e)) < 1e-3 for r in ranges for e in r if 0 < e < np.inf)
                             for K in gains])
    assert ranges and np.array_equal(inside[~near_an_edge], counted[~near_an_edge])
