"""The Optimal Control Model: solver properties, frequency-domain consistency, failures, the exact
discrete system of the time-domain pilot, and the pilot against the predictions (Monte Carlo)."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.linalg
from scipy import optimize, signal
from scipy.special import erfc

from simpilot.errors import ConfigError
from simpilot.montecarlo import AGREES, montecarlo
from simpilot.pilots.ocm.block import OcmPilot
from simpilot.pilots.ocm.reading import read_parameters
from simpilot.pilots.ocm.solver import OcmError, optimal_attention, solve
from tests.conftest import SMALL


def params_of(task, variant=None):
    return read_parameters(task.pilots.section("ocm"), task.context, variant)


def solve_task(task, params=None, **kw):
    return solve(task.plant.model, task.plant.noise_intensity, params or params_of(task), **kw)


@pytest.fixture(scope="module")
def small_solution(small):
    return solve_task(small)


@pytest.fixture(scope="module")
def f14_solution(task):
    return solve_task(task)


def test_motor_time_constants_are_met(f14_solution, small_solution):
    np.testing.assert_allclose(np.diag(f14_solution.T_N), [0.1, 0.1], rtol=1e-6)
    np.testing.assert_allclose(np.diag(small_solution.T_N), [0.1], rtol=1e-6)


@pytest.mark.parametrize("convention", ["limit", "control"])
def test_noise_intensities_are_at_their_fixed_point(task, f14_solution, convention):
    """V_y = pi rho0/f sigma^2 / N^2 with N = erfc(a / (sqrt 2 sigma)) from the solution's own
    variances (seed 001 eqs 2.5-2.8); V_u = pi rho_m times limit^2 (the F-14 baseline: Table 4.1's limits 4 and
    3.5 in) or the control's variance (seed 001 eq. 2.13)."""
    p = params_of(task)
    assert p.conventions.motor_noise_variance == "limit"
    s = f14_solution if convention == "limit" else solve_task(
        task, p.replace(conventions=dataclasses.replace(p.conventions, motor_noise_variance=convention)))
    var = np.einsum("ij,jk,ik->i", s.C1, s.X, s.C1)
    for i, d in enumerate(s.params.displays):
        N = max(erfc(d.threshold / np.sqrt(2 * var[i])), 1e-4)
        expected = np.pi * s.params.observation_noise_ratio / d.attention * var[i] / N**2
        assert s.V_y[i, i] == pytest.approx(expected, rel=1e-5)
    var_u = np.array([4.0, 3.5]) ** 2 if convention == "limit" else np.diag(s.X)[-2:]
    np.testing.assert_allclose(np.diag(s.V_u), np.pi * 1e-6 * var_u, rtol=1e-5)


def test_covariance_matches_the_frequency_domain(small, small_solution):
    """sigma_e^2 = (1/pi) int |S|^2 (Phi_dd + |Y_c|^2 Phi_rem) d omega with S = 1/(1 + Y_c Y_p . [1, s]):
    the describing function and remnant reproduce the covariance solution."""
    s = small_solution
    w = np.logspace(-3, 3, 4001)
    Yp = s.describing_function(w)[:, 0, :]  # displays: error, error rate
    rem = s.remnant_spectrum(w)[:, 0, 0].real
    Yc = 2.0 / (1j * w)
    filt = small.shaping_filter
    dist = np.array([filt.spectrum(x) for x in w])
    S = 1.0 / (1.0 + Yc * (Yp[:, 0] + 1j * w * Yp[:, 1]))
    phi_e = np.abs(S) ** 2 * (dist + np.abs(Yc) ** 2 * rem)
    var = np.trapezoid(phi_e * w, np.log(w)) / np.pi
    assert np.sqrt(var) == pytest.approx(s.output_rms()["error_deg"], rel=5e-3)


def test_describing_function_is_crossover_like(small_solution):
    """Y_p Y_c ~ omega_c e^{-j omega tau_e} / (j omega) for a K/s element: near crossover the
    open loop falls at about -20 dB/decade (McRuer's band: -10 to -30; the OCM gives -15 to -16)."""
    w = np.array([1.0, 2.0, 4.0])
    Yp = small_solution.describing_function(w)[:, 0, :]
    L = (2.0 / (1j * w)) * (Yp[:, 0] + 1j * w * Yp[:, 1])
    slope = np.diff(20 * np.log10(np.abs(L))) / np.diff(np.log10(w))
    assert np.all((slope < -10) & (slope > -30)), slope


def test_attention_shifts_errors_and_the_optimum_is_no_worse(task, f14_solution):
    params = params_of(task)
    groups = {"elevation": ["mu_error_deg", "mu_error_rate_deg_s"], "azimuth": ["lambda_deg", "lambda_rate_deg_s"]}
    more_elev = params.replace(displays=tuple(
        dataclasses.replace(d, attention=0.8 if d.name.startswith("mu") else 0.2) for d in params.displays))
    s = solve_task(task, more_elev).output_rms()
    base = f14_solution.output_rms()
    assert s["mu_error_deg"] < base["mu_error_deg"] and s["lambda_deg"] > base["lambda_deg"]
    f, best = optimal_attention(task.plant.model, task.plant.noise_intensity, params, groups)
    assert sum(f.values()) == pytest.approx(1.0)
    assert best.cost() <= f14_solution.cost() * (1 + 1e-9)


def test_solver_failures_are_named(task, small, monkeypatch):
    m = small.plant.model
    dead = dataclasses.replace(m, B=np.zeros_like(m.B), D=np.zeros_like(m.D))
    with pytest.raises(OcmError, match="control Riccati equation has no stabilising solution"):
        solve(dead, small.plant.noise_intensity, params_of(small))
    # 3 iterations are too few: the root finder takes over from the best of them and finds the same fixed point
    np.testing.assert_allclose(np.diag(solve_task(task, max_iter=3).X), np.diag(solve_task(task).X), rtol=1e-5)
    monkeypatch.setattr(optimize, "root", lambda f, x0, **kw: SimpleNamespace(x=x0, nfev=1, success=False))
    with pytest.raises(OcmError, match="noise fixed point did not converge in 3 iterations"):
        solve_task(task, max_iter=3)
    unknown = params_of(small).replace(output_weights={"nonsense": 1.0})
    with pytest.raises(OcmError, match="OCM display or cost variable 'nonsense' is not an output of the design plant"):
        solve_task(small, unknown)


def test_delay_must_be_whole_ticks(small):
    sol = solve_task(small, params_of(small).replace(delay_s=0.205))
    with pytest.raises(ConfigError, match=r"OCM delay \(with the common cue delay\) 0.205 s must be a whole number"):
        OcmPilot(sol, small.dt_s)


def test_discrete_system_is_the_map_step_runs(small):
    """The OCM pilot's discrete system, driven by the displays and the very noises the block draws,
    equals the time-domain pilot tick for tick."""
    pilot = small.make_pilot("ocm")
    pilot.reset(np.random.default_rng(4), 1)
    y = np.random.default_rng(5).standard_normal((300, 2))
    u = np.array([pilot.step(x[None].copy())[0].copy() for x in y])
    noise = np.random.default_rng(4).standard_normal((320, 1, 3))[:300, 0]  # the block's own stream
    d = pilot.discrete_system()
    _, out, _ = signal.dlsim((d.Phi, d.G, d.C, d.D, small.dt_s), np.hstack([y, noise]))
    np.testing.assert_allclose(u, out, atol=1e-12 * np.max(np.abs(u)))
    pilot.close()


def test_monte_carlo_agrees_with_the_predictions(small):
    """250 replicas (enough to narrow every 95 % CI to the 2 % band): every score agrees with the continuous
    prediction, and the exact discrete-loop statistics lie inside the 99 % band of the Monte Carlo."""
    rep = montecarlo(small, "ocm", 250, seed=0)
    assert rep.run_in_s > small.run_in_s  # chosen from the slowest loop mode
    for c in rep.checks:
        assert c.against(c.continuous, 0.02) == AGREES, c
        assert c.discrete == pytest.approx(c.mc, rel=3 * (c.mc_high - c.mc_low) / c.mc / 2), c


def test_discrete_loop_differs_from_continuous_only_by_discretisation(small):
    """Halving dt halves the discrete-continuous gap (first-order effect of the held control
    and held sampled noises)."""
    gaps = []
    for dt in (0.02, 0.01):
        t = dataclasses.replace(small, dt_s=dt)
        pred = t.make_pilot("ocm").predict(t.plant)
        gaps.append(pred.rms("u", "discrete") / pred.rms("u") - 1)
    assert 0 < gaps[1] < gaps[0]
    assert gaps[1] / gaps[0] == pytest.approx(0.5, abs=0.15)


def test_the_motion_cue_loop_has_exact_discrete_statistics(task):
    """The F-14's motion-cue variant: 12 displays, 486 loop states, spectral radius 0.99988. Its exact
    discrete statistics solve P = M P M' + N N' to rounding and stay within the discretisation gap of
    the continuous solution (the baseline's gap in mu error, lambda to 1 %)."""
    from simpilot.closed_loop import discrete_loop

    noisy = dataclasses.replace(task, disturbance=dataclasses.replace(task.disturbance, kind="filtered_noise"))
    pilot = noisy.make_pilot("ocm", "motion")
    loop = discrete_loop(noisy.plant, pilot.displays, pilot.discrete_system(), noisy.dt_s)
    assert loop.M.shape == (486, 486) and loop.spectral_radius() == pytest.approx(0.99988, abs=1e-5)
    pred = pilot.predict(noisy.plant)
    base = noisy.make_pilot("ocm").predict(noisy.plant)
    gap = base.rms("mu_error_deg", "discrete") / base.rms("mu_error_deg") - 1
    assert 0 < gap < 0.02
    assert pred.rms("mu_error_deg", "discrete") / pred.rms("mu_error_deg") - 1 == pytest.approx(gap, abs=5e-4)
    assert pred.rms("lambda_deg", "discrete") == pytest.approx(pred.rms("lambda_deg"), rel=0.01)


def test_undetectable_displays_are_named(small):
    """Seeing only the disturbance leaves the plant's integrator unobservable."""
    params = params_of(small)
    blind = params.replace(displays=(dataclasses.replace(params.displays[0], name="disturbance_deg"),))
    with pytest.raises(OcmError, match="filter Riccati.*not detectable"):
        solve_task(small, blind)


def test_cli_predict_montecarlo_compare(capsys):
    from simpilot.cli import main

    assert main(["predict", str(SMALL), "--all"]) == 0
    out = capsys.readouterr().out
    assert "  motor time constants [0.1] s" in out and "    sigma error_deg        0.573" in out
    assert "    discrete-loop sigma error_deg        0.5776 deg" in out
    assert main(["montecarlo", str(SMALL), "--replicas", "40", "--chunks", "1", "--window", "10"]) == 3
    out = capsys.readouterr().out
    assert "  continuous: OCM covariance solution" in out
    assert "undecided (the 95% interval is wider than the 2% band): ocm error_deg, ocm u" in out
    table = out.split("agrees (<= 2% or in a CI no wider, or via discrete)\n")[1].splitlines()
    assert all("undecided (~" in row and " replicas would decide)" in row for row in table[:2])
    assert [row.split()[0] for row in table[:2]] == ["error_deg", "u"]
    assert [row.split()[1] for row in table[:2]] == ["0.5731", "0.3495"]  # the continuous predictions
    code = main(["predict", str(SMALL), "--variant", "nonsense"])
    assert code == 2 and "lab_ks_tracking.toml: unknown variant 'nonsense'; known: predictor, lead_predictor" in capsys.readouterr().err


def test_parallel_chunks_are_reproducible(small):
    from simpilot.runner import run_scores

    pilot = small.make_pilot("ocm")
    a, _ = run_scores(small, pilot, n_replicas=6, seed=3, duration_s=6.0, chunks=2)
    b, _ = run_scores(small, pilot, n_replicas=6, seed=3, duration_s=6.0, chunks=2)
    c, _ = run_scores(small, pilot, n_replicas=6, seed=3, duration_s=6.0, chunks=1)
    np.testing.assert_array_equal(a["error_deg"], b["error_deg"])
    assert a["error_deg"].shape == (6,) and not np.allclose(a["error_deg"], c["error_deg"])


def test_sum_of_sines_matches_the_exact_discrete_prediction(small):
    """With the sines the loop's statistics are still exact: noises by Lyapunov, each sine by the
    discrete loop's frequency response; the Monte Carlo must fall in its 99 % band."""
    sines = dataclasses.replace(small, disturbance=dataclasses.replace(small.disturbance, kind="sum_of_sines"))
    rep = montecarlo(sines, "ocm", 100, seed=1, window_s=20.48)
    for c in rep.checks:
        assert c.discrete == pytest.approx(c.mc, rel=3 * (c.mc_high - c.mc_low) / c.mc / 2), c
    assert rep.checks[0].discrete != pytest.approx(rep.checks[0].continuous, rel=1e-3)


def test_every_motor_noise_normalisation_is_described():
    from simpilot.pilots.ocm.report import MOTOR_NORMALISATION
    from simpilot.pilots.ocm.solver import MOTOR_VARIANCES

    assert set(MOTOR_NORMALISATION) == set(MOTOR_VARIANCES)


def test_a_riccati_equation_near_a_solved_one_is_solved_by_newton_s_steps(small_solution, monkeypatch):
    """The filter's Riccati equation of the lab OCM, solved from a nearby equation's solution (its observation noise
    10 % higher) by Newton-Kleinman's steps, is scipy's solution to rounding; a start the steps cannot settle from in
    NEWTON_STEPS falls back to scipy's solver."""
    from simpilot.pilots.ocm import solver

    s = small_solution
    a, b, r = s.A1.T, s.C1.T, s.V_y
    q = s.B1 @ s.B1.T + 1e-3 * np.eye(len(a))
    reference = scipy.linalg.solve_continuous_are(a, b, q, r)
    near = scipy.linalg.solve_continuous_are(a, b, q, 1.1 * r)
    P = solver._newton_care(a, b, q, r, near)
    assert P is not None
    np.testing.assert_allclose(P, reference, rtol=0, atol=1e-10 * np.max(np.abs(reference)))
    monkeypatch.setattr(solver, "NEWTON_STEPS", 1)
    assert solver._newton_care(a, b, q, r, near) is None
    np.testing.assert_array_equal(solver._care(a, b, q, r, "filter", near), reference)
