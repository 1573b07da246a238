"""Discrete-time linear systems and their feedback loops (the exact maps the realisations run).

A `DiscreteSystem` is x[k+1] = Phi x[k] + G u[k], y[k] = C x[k] + D u[k]; its last `noise_inputs`
inputs are unit white noises n[k] ~ N(0, I). Series (`then`), side-by-side (`beside`) and routed
(`route`) connections build a pilot's map from its parts; `feedback` closes a loop and `growth_rate`
reads its stability.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.linalg
import scipy.sparse

from ..errors import NumericalError


@dataclass(frozen=True)
class DiscreteSystem:
    """x[k+1] = Phi x[k] + G u[k],  y[k] = C x[k] + D u[k]; the last `noise_inputs` inputs are unit
    white noises."""

    Phi: np.ndarray
    G: np.ndarray
    C: np.ndarray
    D: np.ndarray
    noise_inputs: int = 0

    @property
    def n_states(self) -> int:
        return self.Phi.shape[0]

    @staticmethod
    def gain(K: np.ndarray | float) -> "DiscreteSystem":
        K = np.atleast_2d(np.asarray(K, float))
        return DiscreteSystem(np.zeros((0, 0)), np.zeros((0, K.shape[1])), np.zeros((K.shape[0], 0)), K)

    @staticmethod
    def delay(n_ticks: int) -> "DiscreteSystem":
        """y[k] = u[k - n] (SISO shift register)."""
        if n_ticks == 0:
            return DiscreteSystem.gain(1.0)
        Phi = np.eye(n_ticks, k=-1)
        G, C = np.zeros((n_ticks, 1)), np.zeros((1, n_ticks))
        G[0, 0], C[0, -1] = 1.0, 1.0
        return DiscreteSystem(Phi, G, C, np.zeros((1, 1)))

    def _noiseless(self, other: "DiscreteSystem") -> None:
        if self.noise_inputs or other.noise_inputs:
            raise ValueError("series and side-by-side connections take systems without noise inputs")

    def then(self, other: "DiscreteSystem") -> "DiscreteSystem":
        """Series connection: self's output drives other's input."""
        self._noiseless(other)
        n1, n2 = self.Phi.shape[0], other.Phi.shape[0]
        Phi = np.block([[self.Phi, np.zeros((n1, n2))], [other.G @ self.C, other.Phi]])
        G = np.vstack([self.G, other.G @ self.D])
        C = np.hstack([other.D @ self.C, other.C])
        return DiscreteSystem(Phi, G, C, other.D @ self.D)

    def beside(self, other: "DiscreteSystem") -> "DiscreteSystem":
        """Block-diagonal union: inputs and outputs stacked, no interaction."""
        self._noiseless(other)
        return DiscreteSystem(scipy.linalg.block_diag(self.Phi, other.Phi), scipy.linalg.block_diag(self.G, other.G),
                              scipy.linalg.block_diag(self.C, other.C), scipy.linalg.block_diag(self.D, other.D))


def route(channels: Sequence[DiscreteSystem], inputs: Sequence[int], outputs: Sequence[int],
          n_inputs: int, n_outputs: int) -> DiscreteSystem:
    """SISO channels side by side, channel i reading input inputs[i] and driving output outputs[i]
    (of n_inputs and n_outputs)."""
    together = channels[0]
    for c in channels[1:]:
        together = together.beside(c)
    into = np.zeros((len(channels), n_inputs))
    into[np.arange(len(channels)), list(inputs)] = 1.0
    out = np.zeros((n_outputs, len(channels)))
    out[list(outputs), np.arange(len(channels))] = 1.0
    return DiscreteSystem.gain(into).then(together).then(DiscreteSystem.gain(out))


def feedback(plant: DiscreteSystem, controller: DiscreteSystem, n_fed: int | None = None,
             n_seen: int | None = None) -> DiscreteSystem:
    """The loop u = controller([y; n]), [y; z] = plant([u; e]) (positive feedback): the plant's first
    `n_fed` inputs u are the controller's outputs, the controller's first `n_seen` inputs y the plant's
    first outputs (default: all of both). Returns the closed loop over [x_p; x_c] with inputs [e; n]
    and outputs [y; z; u]; its noise inputs are the plant's, then the controller's.

    With F = (I - D_cy D_py,u)^-1:  u = F (D_cy C_py x_p + C_c x_c + D_cy D_py,e e + D_cn n)."""
    n_fed = plant.G.shape[1] - plant.noise_inputs if n_fed is None else n_fed
    n_seen = plant.C.shape[0] if n_seen is None else n_seen
    n_p, n_c = plant.n_states, controller.n_states
    G_u, G_e = plant.G[:, :n_fed], plant.G[:, n_fed:]
    D_u, D_e = plant.D[:, :n_fed], plant.D[:, n_fed:]
    C_y, D_yu, D_ye = plant.C[:n_seen], D_u[:n_seen], D_e[:n_seen]
    G_y, G_n = controller.G[:, :n_seen], controller.G[:, n_seen:]
    D_y, D_n = controller.D[:, :n_seen], controller.D[:, n_seen:]
    I_DD = np.eye(n_fed) - D_y @ D_yu
    if abs(np.linalg.det(I_DD)) < 1e-12:
        raise NumericalError("the feedback loop is not well posed (I - D_c D_p is singular)")
    F = np.linalg.inv(I_DD)
    U_x = F @ np.hstack([D_y @ C_y, controller.C])           # u over [x_p; x_c]
    U_e, U_n = F @ D_y @ D_ye, F @ D_n                        # u over e and n
    Y_x = np.hstack([C_y, np.zeros((n_seen, n_c))]) + D_yu @ U_x
    Y_e, Y_n = D_ye + D_yu @ U_e, D_yu @ U_n
    Phi = scipy.linalg.block_diag(plant.Phi, controller.Phi) + np.vstack([G_u @ U_x, G_y @ Y_x])
    G = np.block([[G_e + G_u @ U_e, G_u @ U_n], [G_y @ Y_e, G_n + G_y @ Y_n]])
    C = np.vstack([np.hstack([plant.C, np.zeros((plant.C.shape[0], n_c))]) + D_u @ U_x, U_x])
    D = np.vstack([np.hstack([D_e + D_u @ U_e, D_u @ U_n]), np.hstack([U_e, U_n])])
    return DiscreteSystem(Phi, G.reshape(n_p + n_c, -1), C, D.reshape(C.shape[0], -1),
                          noise_inputs=plant.noise_inputs + controller.noise_inputs)


#: the largest entry of M^(2^k) at which the Lyapunov sum takes M's modes as decayed (`discrete_lyapunov`)
DECAYED = 1e-6
#: M^(2^k) is multiplied as a sparse matrix while at most this fraction of its entries are nonzero: a loop's delay lines
#: are shift registers (the hover OCM's 914-state loop: 1 %, 2 %, 4 %, 9 %, then 21 % for k = 0..4), and below it a
#: sparse product is the faster (measured here: the hover's Lyapunov sums 10-30 % faster than dense throughout)
SPARSE_DENSITY = 0.1


def growth_rate(M: np.ndarray, dt: float, slowest_rad_s: float = 0.0) -> np.ndarray:
    """max Re s (1/s) over the poles s = ln(z) / dt of the discrete state matrix M (or a stack of them)
    with |s| >= slowest_rad_s: < 0 when every mode at least that fast decays. A positive
    slowest_rad_s leaves out modes too slow to matter over a run (and the pole at s = 0 of an
    integrator whose rate alone is fed back). Poles at z = 0 (delay registers) decay at once."""
    z = np.linalg.eigvals(M)
    with np.errstate(divide="ignore"):
        s = np.log(z.astype(complex)) / dt
    s = np.where((np.abs(z) > 1e-300) & (np.abs(s) >= slowest_rad_s), s.real, -np.inf)
    return np.max(s, axis=-1)


def discrete_lyapunov(M: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """P = M P M' + Q (M stable): the first of `stationary_covariance`."""
    return stationary_covariance(M, Q)[0]


def stationary_covariance(M: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, float]:
    """(P, rho): P = M P M' + Q (M stable) and M's spectral radius. P = sum_k M^k Q M'^k by doubling,
    P <- P + A P A', A <- A^2, which sums positive semi-definite terms only and so stays accurate however close
    the spectral radius is to 1 (scipy's bilinear solver loses the F-14 OCM's 486-state motion-cue loop, radius
    0.99996). The sum settling with A = M^(2^k) decayed shows M stable without its eigenvalues (which cost as much
    as the sum), and rho is then read from A (`_radius_from_power`); only a sum that does not settle, or settles
    with A not decayed (a mode Q does not reach), has its eigenvalues computed, to tell instability from a slow
    mode. A is sparse while it has few entries (`SPARSE_DENSITY`: A P A' = A (A P)' for P symmetric). Once a step
    adds at most LOW_RANK_TAIL of P, a dense A of a large M is tried for a low rank, its slow modes alone left
    (`_low_rank_tail`: the rest of the sum as a small equation)."""
    P, A = 0.5 * (Q + Q.T), _sparse_while_few(scipy.sparse.csr_array(M))
    share = np.inf  # of the last step in P (largest entries)
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(64):  # rho^(2^64) is negligible for any rho < 1 a double can hold
            if share <= LOW_RANK_TAIL and not scipy.sparse.issparse(A) and A.shape[0] >= LOW_RANK_MIN_STATES:
                tail = _low_rank_tail(A, P, 2**k)
                if tail is not None:
                    return tail
            step = A @ (A @ P).T if scipy.sparse.issparse(A) else A @ P @ A.T
            P = P + step
            if not np.all(np.isfinite(P)):
                break
            share = np.max(np.abs(step)) / np.max(np.abs(P)) if np.any(step) else 0.0
            if share <= 1e-17:
                A = _sparse_while_few(A @ A)
                decayed = (abs(A).max() if A.shape[0] else 0.0) <= DECAYED
                rho = _radius_from_power(M, A) if decayed else None
                if rho is None:
                    rho = spectral_radius(M)
                if decayed or rho < 1:
                    return 0.5 * (P + P.T), rho
                break
            A = _sparse_while_few(A @ A)
    rho = spectral_radius(M)
    if rho >= 1:
        raise NumericalError(f"the discrete loop is unstable (spectral radius {rho:.6f})")
    raise NumericalError(f"the discrete Lyapunov sum did not converge (spectral radius {rho:.12f})")


#: `_low_rank_tail`: the smallest M it is tried on (below, a dense doubling step costs little), the most directions of
#: A's range it samples, the pivots of their QR it keeps (relative to the first: all but rounding's), and the residual
#: |A - Q Q' A| it accepts (relative to |A|)
LOW_RANK_MIN_STATES, LOW_RANK_DIRECTIONS, LOW_RANK_PIVOT, LOW_RANK_EPS = 200, 128, 1e-15, 1e-13
#: below this spectral radius of the tail's B = M^(2^k) on its range, the modes left have decayed, and M's radius
#: (B's to the power 2^-k) would be read from rounding: the doubling goes on
LOW_RANK_RESOLVED = 1e-3
#: the largest share of P (largest entries) the low-rank tail may carry: the small equation is solved to about 1e-10 of
#: itself where the slow modes are far from normal (the hover's OCM loop against an 80-bit doubling: 1e-10 at power
#: 128, its tail all of a position's variance; 4e-13 at 2048, share 2e-5; the doubling to the end 8e-14)
LOW_RANK_TAIL = 5e-5


def _low_rank_tail(A: np.ndarray, P: np.ndarray, power: int) -> tuple[np.ndarray, float] | None:
    """(P_inf, rho) from P = sum_{i < power} M^i Q M'^i and A = M^power when A has a low numerical rank (its fast
    modes decayed): with Q_r an orthonormal basis of A's range (A = Q_r C to LOW_RANK_EPS, C = Q_r' A) the rest of
    the sum is sum_{m >= 1} A^m P A'^m = Q_r X Q_r', X = B X B' + C P C' with B = C Q_r (r x r: `stationary_covariance`
    again), and rho(M) = rho(B)^(1 / power). The hover's 863-state OCM loop: rank 48 at power 4096, its last five dense
    doubling steps (each three 863^3 products) replaced. None when A's sampled range takes all LOW_RANK_DIRECTIONS, the
    residual is larger, B is not stable, its radius is below LOW_RANK_RESOLVED or the tail's share above LOW_RANK_TAIL."""
    p = min(LOW_RANK_DIRECTIONS, A.shape[0] // 4)
    basis, r = _sampled_range(A, p, LOW_RANK_PIVOT)
    if r == 0 or r == p:
        return None
    basis = basis[:, :r]
    C = basis.T @ A
    W = C @ P @ C.T  # the tail's first term is basis W basis': its diagonal bounds the tail's from below
    if np.max(np.einsum("ij,jk,ik->i", basis, W, basis)) > LOW_RANK_TAIL * np.max(np.abs(P)):
        return None
    if np.max(np.abs(A - basis @ C)) > LOW_RANK_EPS * np.max(np.abs(A)):
        return None
    B = C @ basis
    try:
        X, rho_B = stationary_covariance(B, W)
    except NumericalError:
        return None
    tail = basis @ X @ basis.T
    if rho_B < LOW_RANK_RESOLVED or np.max(np.abs(tail)) > LOW_RANK_TAIL * np.max(np.abs(P + tail)):
        return None
    P = P + tail
    return 0.5 * (P + P.T), float(rho_B ** (1.0 / power))


#: `_radius_from_power`: the most directions of A's range it samples, the pivots of their QR it keeps (relative to
#: the first), and the residual of invariance it accepts (relative to M's norm)
RITZ_DIRECTIONS, RANGE_EPS, INVARIANT_EPS = 40, 1e-10, 1e-9


def _radius_from_power(M: np.ndarray, A) -> float | None:
    """M's spectral radius from A = M^(2^k), k large, by Rayleigh-Ritz on A's range: A v = lambda^(2^k) v for an
    eigenvector v, so the range is (to rounding) the invariant subspace of M's slowest modes, the faster ones decayed
    out of it, and the largest eigenvalue of Q' M Q (Q an orthonormal basis of it) is M's. Q from the pivoted QR of A
    times RITZ_DIRECTIONS fixed random vectors (seed 0); None (compute the eigenvalues) when the range takes all
    of them, is empty, or Q is not invariant to INVARIANT_EPS. The hover's 863-state OCM loop: 2 directions, 8 ms
    against 0.46 s for its eigenvalues, the same radius to 2e-14."""
    A = A.toarray() if scipy.sparse.issparse(A) else A
    n = A.shape[0]
    p = min(n, RITZ_DIRECTIONS)
    if not p:
        return None
    Q, rank = _sampled_range(A, p, RANGE_EPS)
    if rank == 0 or (rank == p < n):
        return None
    Q = Q[:, :rank]
    MQ = M @ Q
    B = Q.T @ MQ
    if np.linalg.norm(MQ - Q @ B) > INVARIANT_EPS * np.linalg.norm(M):
        return None
    return float(np.max(np.abs(np.linalg.eigvals(B))))


def _sampled_range(A: np.ndarray, directions: int, eps: float) -> tuple[np.ndarray, int]:
    """(Q, r): the pivoted QR of A times `directions` fixed random vectors (seed 0), the first r columns of Q an
    orthonormal basis of A's range, r the pivots above eps of the first (0 when A is zero)."""
    Y = A @ np.random.default_rng(0).standard_normal((A.shape[0], directions))
    Q, R, _ = scipy.linalg.qr(Y, mode="economic", pivoting=True)
    pivots = np.abs(np.diag(R))
    return Q, int(np.sum(pivots > eps * pivots[0])) if pivots[0] > 0 else 0


def _sparse_while_few(A):
    """A (sparse or dense) as a sparse array while at most SPARSE_DENSITY of its entries are nonzero, else dense."""
    if scipy.sparse.issparse(A) and A.nnz > SPARSE_DENSITY * A.shape[0] * A.shape[1]:
        return A.toarray()
    return A


def spectral_radius(M: np.ndarray) -> float:
    """max |eig M| (LAPACK's eigenvalues; 0 for an empty M)."""
    return float(np.max(np.abs(np.linalg.eigvals(M)), initial=0.0))


def loop_growth_rate(plant: DiscreteSystem, controller: DiscreteSystem, dt: float,
                     slowest_rad_s: float = 0.0) -> float:
    """`growth_rate` of the loop u = controller(y), y = plant(u)."""
    return float(growth_rate(feedback(plant, controller).Phi, dt, slowest_rad_s))
