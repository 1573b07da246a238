"""Linear time-invariant models and their exact discretisation.

A `StateSpace` is x' = A x + B u + E w, y = C x + D u, with a name and unit for
every state, input, noise and output. `zoh` discretises it exactly for a
zero-order-held input with an optional pure input delay; `noise_covariance`
gives the exact discrete covariance of continuous white noise (Van Loan 1978).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..errors import ConfigError, NumericalError
from ..signals import Signal, refuse_repeats


@dataclass(frozen=True)
class StateSpace:
    """x' = A x + B u + E w,  y = C x + D u  (w: white noise inputs)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    E: np.ndarray
    states: tuple[Signal, ...]
    inputs: tuple[Signal, ...]
    outputs: tuple[Signal, ...]
    noises: tuple[Signal, ...]

    def __post_init__(self) -> None:
        n, m, p, q = len(self.states), len(self.inputs), len(self.outputs), len(self.noises)
        for label, mat, shape in (
            ("A", self.A, (n, n)),
            ("B", self.B, (n, m)),
            ("C", self.C, (p, n)),
            ("D", self.D, (p, m)),
            ("E", self.E, (n, q)),
        ):
            if mat.shape != shape:
                raise ConfigError(f"matrix {label} has shape {mat.shape}, expected {shape}")
            if not np.all(np.isfinite(mat)):
                raise ConfigError(f"matrix {label} has non-finite entries")
        for label, group in (
            ("state", self.states),
            ("input", self.inputs),
            ("output", self.outputs),
            ("noise", self.noises),
        ):
            refuse_repeats([s.name for s in group], f"{label} name")

    @property
    def state_names(self) -> list[str]:
        return [s.name for s in self.states]

    @property
    def input_names(self) -> list[str]:
        return [s.name for s in self.inputs]

    @property
    def output_names(self) -> list[str]:
        return [s.name for s in self.outputs]

    def eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvals(self.A)

    def output_index(self, names: list[str], what: str = "output") -> list[int]:
        """Indices of the named outputs; an unknown name is a ConfigError listing the known ones."""
        return _indices(self.output_names, names, what)

    def state_index(self, names: list[str], what: str = "state") -> list[int]:
        return _indices(self.state_names, names, what)

    def input_index(self, names: list[str], what: str = "input") -> list[int]:
        return _indices(self.input_names, names, what)

    def frequency_response(self, omega_rad_s: np.ndarray, output: str, input_: str) -> np.ndarray:
        """SISO frequency response y/u at s = j omega (other inputs zero)."""
        i = self.output_index([output])[0]
        j = self.input_index([input_])[0]
        n = self.A.shape[0]
        eye = np.eye(n)
        return np.array(
            [
                self.C[i] @ np.linalg.solve(1j * w * eye - self.A, self.B[:, j]) + self.D[i, j]
                for w in np.atleast_1d(omega_rad_s)
            ]
        )


def realise(num, den) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of num(s) / den(s) in controller canonical form, as `scipy.signal.tf2ss` gives it (the tests
    check that), without importing scipy.signal (0.7 s at start-up): with den = s^n + a_1 s^(n-1) + ... + a_n and
    num = b_0 s^n + ... + b_n (both divided by den's leading coefficient, num padded),
    A = [[-a_1 ... -a_n], [I_(n-1), 0]], B = e_1, C = [b_1 - b_0 a_1, ..., b_n - b_0 a_n], D = b_0."""
    den = np.trim_zeros(np.atleast_1d(np.asarray(den, float)), "f")
    num = np.atleast_1d(np.asarray(num, float))
    if den.size == 0 or num.ndim != 1:
        raise ValueError("realise takes a SISO transfer function with a nonzero denominator")
    num, den = num / den[0], den / den[0]
    nonzero = np.flatnonzero(np.abs(num) > 1e-14)
    num = num[nonzero[0]:] if nonzero.size else num[-1:]
    n = den.size - 1
    if num.size > n + 1:
        raise ValueError("Improper transfer function. `num` is longer than `den`.")
    num = np.concatenate([np.zeros(n + 1 - num.size), num])
    if n == 0:
        return np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), num.reshape(1, 1)
    A = np.vstack([-den[1:], np.eye(n - 1, n)])
    return A, np.eye(n, 1), (num[1:] - num[0] * den[1:])[None, :], np.array([[num[0]]])


def _indices(known: list[str], names: list[str], what: str) -> list[int]:
    lookup = {name: i for i, name in enumerate(known)}
    missing = [n for n in names if n not in lookup]
    if missing:
        raise ConfigError(
            f"unknown {what} {', '.join(repr(m) for m in missing)}; known: {', '.join(known)}"
        )
    return [lookup[n] for n in names]


def _held_input_integral(A: np.ndarray, B: np.ndarray, t: float) -> np.ndarray:
    """int_0^t e^{A s} ds B, from the exponential of [[A, B], [0, 0]]."""
    n, m = B.shape
    if t == 0.0:
        return np.zeros((n, m))
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    return scipy.linalg.expm(M * t)[:n, n:]


@dataclass(frozen=True)
class DiscreteZOH:
    """Exact sampled system for a held input delayed by tau_j = d_j dt - eps_j (0 <= eps_j < dt):

    x[k+1] = Phi x[k] + sum_j (G_late[:, j] u_j[k - d_j] + G_early[:, j] u_j[k - d_j + 1]),
    and at the sampling instant u_j(t_k - tau_j) = u_j[k - d_j].
    """

    Phi: np.ndarray
    G_late: np.ndarray
    G_early: np.ndarray
    delay_ticks: np.ndarray


def zoh(A: np.ndarray, B: np.ndarray, dt: float, input_delay_s=0.0) -> DiscreteZOH:
    """Zero-order-hold discretisation, exact for any delay (integer or fractional ticks).

    Over [k dt, (k+1) dt) the delayed held input equals u[k-d] for the first dt - eps
    and u[k-d+1] for the last eps, so G_late = e^{A eps} F(dt - eps), G_early = F(eps),
    F(t) = int_0^t e^{As} ds B.
    """
    if not dt > 0:
        raise ConfigError(f"time step dt must be > 0, got {dt}")
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    n, m = B.shape
    delays = np.broadcast_to(np.asarray(input_delay_s, float), (m,))
    if np.any(delays < 0) or not np.all(np.isfinite(delays)):
        raise ConfigError(f"input delays must be finite and >= 0, got {delays}")
    # ceil with a tolerance so that 0.32 s at 0.01 s is exactly 32 ticks
    ticks = np.ceil(delays / dt - 1e-9).astype(int)
    eps = np.clip(ticks * dt - delays, 0.0, None)
    Phi = scipy.linalg.expm(A * dt)
    G_late = np.zeros((n, m))
    G_early = np.zeros((n, m))
    for j in range(m):
        b = B[:, [j]]
        if eps[j] < 1e-12:
            G_late[:, j] = _held_input_integral(A, b, dt)[:, 0]
        else:
            G_late[:, j] = (scipy.linalg.expm(A * eps[j]) @ _held_input_integral(A, b, dt - eps[j]))[:, 0]
            G_early[:, j] = _held_input_integral(A, b, eps[j])[:, 0]
    return DiscreteZOH(Phi, G_late, G_early, ticks)


def whole_ticks(t_s: float, dt: float, what: str, minimum: int = 0) -> int:
    """t_s as a whole number of ticks of dt (an exact delay buffer needs one), else ConfigError."""
    n = t_s / dt
    if abs(n - round(n)) > 1e-9 or round(n) < minimum:
        raise ConfigError(f"{what} {t_s} s must be a whole number (>= {minimum}) of ticks of {dt} s")
    return int(round(n))


#: the largest |Re lambda| h of one Van Loan step in `noise_covariance` (e^5 = 148: three digits at most)
FAST_MODE_STEP = 5.0


def noise_covariance(A: np.ndarray, E: np.ndarray, W: np.ndarray, dt: float) -> np.ndarray:
    """Q = int_0^dt e^{As} E W E' e^{A's} ds: covariance of the state increment over one step
    driven by continuous white noise of intensity W (Van Loan's method). Van Loan's exponential holds
    e^{-A dt}, whose growth e^{|Re lambda| dt} over a fast mode eats the digits of the result (a fast Pade
    section over the OCM's delay): the step is then halved k times until |Re lambda| h <= FAST_MODE_STEP
    and doubled back exactly, Q(2h) = Q(h) + e^{Ah} Q(h) e^{A'h}."""
    n = A.shape[0]
    G = E @ np.atleast_2d(W) @ E.T
    fast = float(np.max(np.abs(np.linalg.eigvals(A).real), initial=0.0)) * dt / FAST_MODE_STEP
    k = int(np.ceil(np.log2(fast))) if fast > 1 else 0
    h = dt / 2**k
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = G
    M[n:, n:] = A.T
    F = scipy.linalg.expm(M * h)
    Q = F[n:, n:].T @ F[:n, n:]
    Phi = F[n:, n:].T  # e^{A h}
    for _ in range(k):
        Q = Q + Phi @ Q @ Phi.T
        Phi = Phi @ Phi
    return 0.5 * (Q + Q.T)


def stationary_covariance(A: np.ndarray, E: np.ndarray, W: np.ndarray) -> np.ndarray:
    """X solving A X + X A' + E W E' = 0 (A must be Hurwitz)."""
    if np.max(np.linalg.eigvals(A).real) >= 0:
        raise NumericalError("stationary covariance needs a stable system")
    X = scipy.linalg.solve_continuous_lyapunov(A, -E @ np.atleast_2d(W) @ E.T)
    return 0.5 * (X + X.T)
