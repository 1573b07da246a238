"""The exact discrete loop's statistics (`linear.discrete.discrete_lyapunov`, `closed_loop.discrete_loop`): the sum's
sparse start is its dense doubling to rounding and scipy's solution on a well-conditioned loop, the spectral radius
read from its last power is LAPACK's, and the states a loop keeps (reached by its noises, seen by a signal) carry the
whole loop's statistics."""

import numpy as np
import pytest
import scipy.linalg

import simpilot.linear.discrete as discrete
from simpilot.errors import NumericalError
from simpilot.closed_loop import DiscreteLoop, discrete_loop, loop_plant
from simpilot.linear.discrete import discrete_lyapunov, feedback, stationary_covariance
from simpilot.task import load_task
from tests.conftest import ROOT, designed

HOVER = ROOT / "tasks" / "ah1_hover.toml"


@pytest.fixture(scope="module")
def lab_loop(small):
    pilot = designed(small, "ocm")
    return discrete_loop(small.plant, pilot.displays, pilot.discrete_system(), pilot.dt)


def test_the_sparse_start_is_the_dense_doubling_and_scipy_s_solution(lab_loop, monkeypatch):
    """The lab OCM's loop (its delay lines: M mostly zeros) summed sparse while M^(2^k) is, and dense throughout."""
    M, Q = lab_loop.M, lab_loop.N @ lab_loop.N.T
    assert np.count_nonzero(M) <= discrete.SPARSE_DENSITY * M.size
    P = discrete_lyapunov(M, Q)
    monkeypatch.setattr(discrete, "SPARSE_DENSITY", 0.0)
    dense = discrete_lyapunov(M, Q)
    assert np.max(np.abs(P - dense)) <= 1e-12 * np.max(np.abs(dense))
    reference = scipy.linalg.solve_discrete_lyapunov(M, Q)
    assert np.max(np.abs(P - reference)) <= 1e-8 * np.max(np.abs(reference))
    np.testing.assert_allclose(M @ P @ M.T + Q, P, rtol=0, atol=1e-12 * np.max(np.abs(P)))


def _radius(M):
    return np.max(np.abs(np.linalg.eigvals(M)))


def test_the_radius_read_from_the_sums_last_power_is_the_eigenvalues(lab_loop, monkeypatch):
    """The lab OCM's loop (a slow real mode), a slow complex pair among fast modes in a non-normal basis, and a
    spectrum of 60 modes of one modulus (more than the directions sampled: the eigenvalues are computed); each
    stationary_covariance gives LAPACK's radius to rounding and the dense doubling's P."""
    rng = np.random.default_rng(3)
    r, theta = 0.9995, 0.7
    slow = r * np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    T = np.eye(30) + 0.3 * rng.standard_normal((30, 30))
    pair = T @ scipy.linalg.block_diag(slow, np.diag(rng.uniform(-0.9, 0.9, 28))) @ np.linalg.inv(T)
    ring = 0.999 * scipy.linalg.qr(rng.standard_normal((60, 60)))[0]
    for M, Q in ((lab_loop.M, lab_loop.N @ lab_loop.N.T), (pair, np.eye(30)), (ring, np.eye(60))):
        P, rho = stationary_covariance(M, Q)
        assert rho == pytest.approx(_radius(M), rel=1e-13) and rho < 1
        np.testing.assert_allclose(M @ P @ M.T + Q, P, rtol=0, atol=1e-11 * np.max(np.abs(P)))
    calls = []
    monkeypatch.setattr(discrete, "spectral_radius", lambda M: calls.append(M) or _radius(M))
    stationary_covariance(pair, np.eye(30))
    assert not calls  # read from the power, not from the eigenvalues
    stationary_covariance(ring, np.eye(60))
    assert len(calls) == 1


def _slow_among_fast(radius: float, n: int = 300) -> tuple[np.ndarray, np.ndarray]:
    """(M, N): a slow complex pair of `radius`, a slow real mode and n - 3 fast ones, in a non-normal basis T; N
    reaches the slow modes 1e-4 as strongly as the fast ones (their variance a small share of the whole)."""
    rng = np.random.default_rng(5)
    theta = 0.05
    slow = radius * np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    T = np.eye(n) + 0.3 * rng.standard_normal((n, n)) / np.sqrt(n)
    M = T @ scipy.linalg.block_diag(slow, [[0.998]], np.diag(rng.uniform(-0.9, 0.9, n - 3))) @ np.linalg.inv(T)
    N = rng.standard_normal((n, 5))
    N[:3] *= 1e-4
    return M, T @ N


def test_the_low_rank_tail_is_the_doubling_to_rounding(monkeypatch):
    """Once M^(2^k) has only its slow modes left and the sum's steps add little, the rest of the sum is a small
    Lyapunov equation on A's range: the same P (to 1e-13 of its largest entry) and radius (to 1e-12) as doubling
    to the end, and the equation's residual at rounding."""
    M, N = _slow_among_fast(0.9995)
    taken, low_rank_tail = [], discrete._low_rank_tail

    def counted(A, P, power):
        tail = low_rank_tail(A, P, power)
        if tail is not None:
            taken.append(power)
        return tail

    monkeypatch.setattr(discrete, "_low_rank_tail", counted)
    P, rho = stationary_covariance(M, N @ N.T)
    assert len(taken) == 1 and taken[0] < 2**12  # well before the slow pair decays (2^15 ticks)
    monkeypatch.setattr(discrete, "LOW_RANK_MIN_STATES", M.shape[0] + 1)
    doubled, rho_doubled = stationary_covariance(M, N @ N.T)
    assert np.max(np.abs(P - doubled)) <= 1e-13 * np.max(np.abs(doubled))
    assert rho == pytest.approx(rho_doubled, rel=1e-12) and rho == pytest.approx(_radius(M), rel=1e-12)
    np.testing.assert_allclose(M @ P @ M.T + N @ N.T, P, rtol=0, atol=1e-14 * np.max(np.abs(P)))


def test_an_unstable_loop_is_refused_with_its_radius():
    with pytest.raises(NumericalError, match=r"the discrete loop is unstable \(spectral radius 1.000200\)"):
        stationary_covariance(_slow_among_fast(1.0002)[0], np.eye(300))


def test_the_loop_keeps_what_the_noises_reach_and_a_signal_sees():
    """The hover's condition 8 (g-seat): its motion cues are perceived sooner than its visual displays, so the
    perceived line is longer than the motion cues' delays: their tails feed nothing and are left out, and the kept
    loop's mean squares and slowest mode are the whole loop's to rounding."""
    task = load_task(HOVER, "filtered_noise", "c08_moving_gseat")
    pilot = task.make_pilot("ocm")
    plant, ny = loop_plant(task.plant, pilot.displays, pilot.dt), len(pilot.displays)
    closed = feedback(plant, pilot.discrete_system(), n_fed=len(task.plant.controls), n_seen=ny)
    signals = slice(ny, plant.C.shape[0])
    whole = DiscreteLoop(pilot.dt, task.plant.discrete(pilot.dt).names, closed.Phi, closed.G, closed.G[:, :0],
                         closed.C[signals], closed.D[signals], closed.D[signals, :0])
    kept = discrete_loop(task.plant, pilot.displays, pilot.discrete_system(), pilot.dt)
    assert kept.M.shape[0] < whole.M.shape[0]
    want, got = whole.mean_squares(), kept.mean_squares()
    assert got.keys() == want.keys()
    for name, value in want.items():
        assert got[name] == pytest.approx(value, rel=1e-11, abs=1e-300)
    assert kept.spectral_radius() == pytest.approx(whole.spectral_radius(), rel=1e-12)
    assert kept.slowest_decay_per_s() == pytest.approx(-np.log(whole.spectral_radius()) / pilot.dt, rel=1e-9)
