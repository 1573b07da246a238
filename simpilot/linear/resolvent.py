"""The resolvent (j omega I - A)^-1 over a grid of frequencies, for the frequency responses of a state model.

A is brought to its complex Schur form A = Z T Z^H once; at each frequency (j omega I - T) is upper triangular,
so C (j omega I - A)^-1 B = (C Z) (j omega I - T)^-1 (Z^H B) takes one back substitution, O(n^2) per column,
instead of an LU factorisation, O(n^3), and no (n_omega, n, n) array (Laub, "Efficient multivariable frequency
response computations", IEEE Trans. Automatic Control 26(2), 1981, with the Hessenberg form; a triangular
solve is backward stable, as the factorisation it replaces). Near an eigenvalue of A on or close to the axis the
response itself is ill-conditioned, whichever solve: where a quantity is the closed loop's at such a frequency
(a vehicle's forcing at its undamped mode, `closed_loop.FrequencyLoop.forcing_responses`), the closed loop is
solved there instead.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg


class Resolvent:
    """(j omega I - A)^-1 applied to a B, at every omega of an array, with A's Schur form computed once."""

    def __init__(self, A: np.ndarray) -> None:
        A = np.asarray(A, float)
        self.n = A.shape[0]
        self._T, self._Z = scipy.linalg.schur(A, output="complex") if self.n else (A.astype(complex), A.astype(complex))

    def apply(self, omega_rad_s: np.ndarray, B: np.ndarray, C: np.ndarray | None = None) -> np.ndarray:
        """C (j omega I - A)^-1 B for each omega: (n_omega, rows of C, columns of B); C = I when None. Raises
        numpy's LinAlgError where j omega is an eigenvalue of A, as a solve would."""
        w = np.atleast_1d(np.asarray(omega_rad_s, float))
        B = np.asarray(B)
        n, m = self.n, B.shape[1]
        C = np.eye(n) if C is None else np.asarray(C)
        if n == 0:
            return np.zeros((len(w), C.shape[0], m), complex)
        T = self._T
        pivots = 1j * w[:, None] - np.diag(T)  # (n_omega, n): the triangular system's diagonal
        if not np.all(pivots):
            raise np.linalg.LinAlgError("Singular matrix")
        rhs = self._Z.conj().T @ B
        y = np.empty((n, len(w), m), complex)  # (j omega I - T) y = Z^H B, row n-1 first
        for i in range(n - 1, -1, -1):
            coupled = (T[i, i + 1:] @ y[i + 1:].reshape(n - 1 - i, len(w) * m)).reshape(len(w), m)
            y[i] = (rhs[i] + coupled) / pivots[:, i, None]
        return ((C @ self._Z) @ y.reshape(n, -1)).reshape(C.shape[0], len(w), m).transpose(1, 0, 2)
