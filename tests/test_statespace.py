"""Exact discretisation against closed forms."""

import numpy as np
import pytest
from scipy import signal

from simpilot.errors import ConfigError, NumericalError
from simpilot.linear.discrete import DiscreteSystem, discrete_lyapunov, feedback, growth_rate
from simpilot.linear.resolvent import Resolvent
from simpilot.linear.statespace import noise_covariance, realise, stationary_covariance, zoh

H = 0.01


def test_zoh_first_order_closed_form():
    a, b = -3.0, 2.0
    d = zoh(np.array([[a]]), np.array([[b]]), H)
    assert d.Phi[0, 0] == pytest.approx(np.exp(a * H), rel=1e-14)
    assert d.G_late[0, 0] == pytest.approx((np.exp(a * H) - 1) / a * b, rel=1e-12)
    assert d.delay_ticks[0] == 0 and d.G_early[0, 0] == 0


def test_zoh_double_integrator_closed_form():
    d = zoh(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), H)
    np.testing.assert_allclose(d.Phi, [[1, H], [0, 1]], atol=1e-15)
    np.testing.assert_allclose(d.G_late[:, 0], [H**2 / 2, H], rtol=1e-12)


@pytest.mark.parametrize("tau", [0.0137, 0.004, 0.2, 0.32])
def test_zoh_with_delay_closed_form(tau):
    """x' = a x + b u(t - tau): with tau = d h - eps, the held input splits each step into
    dt - eps of u[k-d] and eps of u[k-d+1]."""
    a, b = -2.0, 1.5
    d = zoh(np.array([[a]]), np.array([[b]]), H, tau)
    ticks = int(np.ceil(tau / H - 1e-9))
    eps = ticks * H - tau
    assert d.delay_ticks[0] == ticks
    F = lambda t: (np.exp(a * t) - 1) / a * b  # noqa: E731
    assert d.G_late[0, 0] == pytest.approx(np.exp(a * eps) * F(H - eps), rel=1e-10, abs=1e-16)
    assert d.G_early[0, 0] == pytest.approx(F(eps), rel=1e-10, abs=1e-16)


def test_noise_covariance_closed_form():
    a, e, w = -1.5, 0.7, 2.0
    q = noise_covariance(np.array([[a]]), np.array([[e]]), np.array([[w]]), H)
    assert q[0, 0] == pytest.approx(w * e**2 * (np.exp(2 * a * H) - 1) / (2 * a), rel=1e-12)
    x = stationary_covariance(np.array([[a]]), np.array([[e]]), np.array([[w]]))
    assert x[0, 0] == pytest.approx(w * e**2 / (-2 * a), rel=1e-12)


def test_zoh_rejects_bad_steps():
    with pytest.raises(ConfigError, match="time step dt must be > 0, got -0.01"):
        zoh(np.eye(1), np.eye(1), -0.01)
    with pytest.raises(ConfigError, match=r"input delays must be finite and >= 0, got \[-0.1\]"):
        zoh(np.eye(1), np.eye(1), 0.01, -0.1)
    with pytest.raises(NumericalError, match="stationary covariance needs a stable system"):
        stationary_covariance(np.eye(1), np.eye(1), np.eye(1))


def test_discrete_series_and_delay_against_direct_simulation():
    """A first-order lag then a 3-tick delay, composed, equals the two simulated one after the other."""
    lag = DiscreteSystem(np.array([[0.9]]), np.array([[1.0]]), np.array([[0.5]]), np.array([[0.2]]))
    both = lag.then(DiscreteSystem.delay(3))
    u = np.random.default_rng(0).standard_normal(50)
    _, y1, _ = signal.dlsim((lag.Phi, lag.G, lag.C, lag.D, 1.0), u)
    _, y2, _ = signal.dlsim((both.Phi, both.G, both.C, both.D, 1.0), u)
    np.testing.assert_allclose(y2[3:, 0], y1[:-3, 0], atol=1e-12)
    np.testing.assert_allclose(y2[:3, 0], 0.0)


def test_feedback_state_matrix_and_growth_rate():
    """x[k+1] = a x + b u, y = x, u = -K y: the closed-loop pole is a - b K; with a pure-gain plant
    (feedthrough) and a strictly proper controller the loop pole is the controller's shifted one."""
    plant = DiscreteSystem(np.array([[1.0]]), np.array([[0.1]]), np.array([[1.0]]), np.zeros((1, 1)))
    M = feedback(plant, DiscreteSystem.gain(-2.0)).Phi
    np.testing.assert_allclose(M, [[0.8]])
    assert growth_rate(M, 0.1) == pytest.approx(np.log(0.8) / 0.1)
    gain_plant = DiscreteSystem.gain(3.0)
    ctrl = DiscreteSystem(np.array([[0.5]]), np.array([[1.0]]), np.array([[0.1]]), np.zeros((1, 1)))
    np.testing.assert_allclose(feedback(gain_plant, ctrl).Phi, [[0.5 + 0.3]])
    # a pole at z = 1 (an integrator) is left out once slower modes are excluded
    assert growth_rate(np.diag([1.0, 0.5]), 0.01) == 0.0
    assert growth_rate(np.diag([1.0, 0.5]), 0.01, slowest_rad_s=0.01) == pytest.approx(np.log(0.5) / 0.01)
    with pytest.raises(NumericalError, match=r"the feedback loop is not well posed \(I - D_c D_p is singular\)"):
        feedback(DiscreteSystem.gain(1.0), DiscreteSystem.gain(1.0))


def test_feedback_with_exogenous_inputs_and_noises_against_simulation():
    """A plant [u; e] -> [y; z] closed by a controller [y; n] -> u with feedthrough on both sides: the
    closed system, driven by e and n, equals the two simulated together tick by tick."""
    rng = np.random.default_rng(3)
    plant = DiscreteSystem(np.array([[0.9, 0.1], [0.0, 0.8]]), rng.standard_normal((2, 2)), rng.standard_normal((2, 2)),
                           rng.standard_normal((2, 2)) * 0.3)   # inputs [u; e], outputs [y; z]
    ctrl = DiscreteSystem(np.array([[0.5]]), rng.standard_normal((1, 2)), rng.standard_normal((1, 1)),
                          rng.standard_normal((1, 2)) * 0.3, noise_inputs=1)  # inputs [y; n], output u
    loop = feedback(plant, ctrl, n_fed=1, n_seen=1)
    assert loop.noise_inputs == 1 and loop.G.shape == (3, 2) and loop.C.shape == (3, 3)
    e, n = rng.standard_normal(40), rng.standard_normal(40)
    xp, xc, got, want = np.zeros(2), np.zeros(1), [], []
    x = np.zeros(3)
    for k in range(40):
        # the algebraic loop u = Cc xc + Dy y + Dn n, y = Cp0 xp + Du0 u + De0 e, solved for u
        a = plant.D[0, 0] * ctrl.D[0, 0]
        u = (ctrl.C[0] @ xc + ctrl.D[0, 0] * (plant.C[0] @ xp + plant.D[0, 1] * e[k]) + ctrl.D[0, 1] * n[k]) / (1 - a)
        yz = plant.C @ xp + plant.D @ np.array([u, e[k]])
        want.append(np.concatenate([yz, [u]]))
        xp, xc = plant.Phi @ xp + plant.G @ np.array([u, e[k]]), ctrl.Phi @ xc + ctrl.G @ np.array([yz[0], n[k]])
        got.append(loop.C @ x + loop.D @ np.array([e[k], n[k]]))
        x = loop.Phi @ x + loop.G @ np.array([e[k], n[k]])
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_discrete_lyapunov_close_to_the_unit_circle():
    """P = a^2 P + q: q / (1 - a^2), for a pole 1e-6 inside the unit circle; an unstable loop is named."""
    for a in (0.5, -0.9, 1 - 1e-6):
        P = discrete_lyapunov(np.array([[a]]), np.array([[2.0]]))
        assert P[0, 0] == pytest.approx(2.0 / (1 - a * a), rel=1e-9)
    M = np.array([[0.99, 0.5], [0.0, 0.999]])
    Q = np.array([[1.0, 0.2], [0.2, 0.5]])
    P = discrete_lyapunov(M, Q)
    np.testing.assert_allclose(M @ P @ M.T + Q, P, rtol=1e-12)
    with pytest.raises(NumericalError, match=r"the discrete loop is unstable \(spectral radius 1.000000\)"):
        discrete_lyapunov(np.array([[1.0]]), np.array([[1.0]]))
    for M in (np.array([[1.5]]), np.diag([0.5, 1.2])):  # reached by Q, or not: the sum's A has not decayed
        with pytest.raises(NumericalError, match="the discrete loop is unstable"):
            discrete_lyapunov(M, np.diag([1.0] * M.shape[0]) if M.size == 1 else np.diag([1.0, 0.0]))
    slow = discrete_lyapunov(np.diag([0.5, 1 - 1e-7]), np.diag([1.0, 0.0]))  # a slow mode Q does not reach: stable
    np.testing.assert_allclose(slow, np.diag([1 / 0.75, 0.0]), rtol=1e-12)


def test_realise_is_scipys_controller_canonical_form():
    """`realise` gives scipy.signal.tf2ss's matrices, bit for bit, on proper and strictly proper functions, leading
    zeros and a pure gain among them (scipy.signal itself stays out of the start-up)."""
    import warnings

    from scipy.signal import tf2ss

    rng = np.random.default_rng(0)
    cases = [([1.0], [1, 0]), ([1, 2, 1], [1, 0, 0, 0]), ([3.0], [2.0]), ([0, 0, 1.0], [1, 3, 2]), ([2, 3, 4], [5, 6, 7]),
             ([4.0], [0, 2, 1])] + [(rng.standard_normal(m), rng.standard_normal(n + 1))
                                    for n in range(1, 7) for m in range(1, n + 2)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy's warning on the leading zeros it strips
        for num, den in cases:
            for x, y in zip(tf2ss(num, den), realise(num, den)):
                assert x.shape == y.shape and np.array_equal(x, y), (num, den)


def test_the_resolvent_is_the_solve_it_replaces():
    """`Resolvent` (complex Schur form, one back substitution per frequency) gives C (jwI - A)^-1 B as a solve
    does, away from A's eigenvalues; an eigenvalue on the grid is refused as a singular solve is."""
    rng = np.random.default_rng(5)
    w = np.concatenate([np.logspace(-3, 3, 200), [0.0]])
    for n, m in ((1, 1), (6, 3), (14, 6)):
        A = rng.standard_normal((n, n)) - 2.0 * np.eye(n)
        B, C = rng.standard_normal((n, m)), rng.standard_normal((4, n))
        solved = np.linalg.solve(1j * w[:, None, None] * np.eye(n) - A, np.broadcast_to(B, (len(w), n, m)))
        np.testing.assert_allclose(Resolvent(A).apply(w, B), solved, rtol=1e-11, atol=1e-14 * np.abs(solved).max())
        np.testing.assert_allclose(Resolvent(A).apply(w, B, C), C @ solved, rtol=1e-11,
                                   atol=1e-14 * np.abs(C @ solved).max())
    assert Resolvent(np.zeros((0, 0))).apply(w, np.zeros((0, 2)), np.zeros((3, 0))).shape == (len(w), 3, 2)
    with pytest.raises(np.linalg.LinAlgError):
        Resolvent(np.array([[0.0, 1.0], [0.0, -1.0]])).apply(np.array([1.0, 0.0]), np.eye(2))  # an integrator at w = 0
