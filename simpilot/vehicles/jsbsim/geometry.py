"""The line of sight from the pursuer to the target (seed 000 Appendix A), from the nonlinear states.

With the target at d = (X_T, Y_T, Z_T) in the pursuer's body axes (the pursuer at the origin):

    D = X_T,   mu = (Z - Z_T) / D = -Z_T / D,   lambda = (Y_T - Y) / D = Y_T / D,

positive when the target is above (Z down) or right of the body x-axis. Their rates are the exact time
derivatives, with d' = V_T - V - omega x d (V_T the target's velocity and V the pursuer's, both relative
to the earth in body axes; omega = (P, Q, R)):

    mu' = -(Z_T' + mu X_T') / D,   lambda' = (Y_T' - lambda X_T') / D.

Expanded, mu' = mu (U - U_T)/D + (W - W_T)/D - Q + P lambda + mu (-Q mu - R lambda), and lambda' likewise:
Appendix A's rate equations are these without the last (second-order) terms.

All five are affine in the sight's nine features (`sight_features`): the target's position and rate over its
range, [1, Y_T, Z_T, X_T', Y_T', Z_T'] / X_T, the range X_T, and (Y_T / X_T)(X_T' / X_T), (Z_T / X_T)(X_T' / X_T),
so that a vehicle forms all its outputs from them by one product (`LOS_OF_FEATURES`).
"""

from __future__ import annotations

import numpy as np

#: omega x d = (omega[W] d[D])[:3] - (omega[W] d[D])[3:]: component i is omega_(i+1) d_(i+2) - omega_(i+2) d_(i+1)
_W, _D = np.array([1, 2, 0, 2, 0, 1]), np.array([2, 0, 1, 1, 2, 0])
#: the number of `sight_features`
N_FEATURES = 9
#: (mu, lambda, D, mu', lambda') = features @ LOS_OF_FEATURES: mu = -Z/X, lambda = Y/X, D = X,
#: mu' = -(Z'/X - (Z/X)(X'/X)), lambda' = Y'/X - (Y/X)(X'/X)
LOS_OF_FEATURES = np.array([
    # mu  lambda  D   mu'  lambda'
    [0.0, 0.0, 0.0, 0.0, 0.0],    # 1
    [0.0, 1.0, 0.0, 0.0, 0.0],    # Y/X
    [-1.0, 0.0, 0.0, 0.0, 0.0],   # Z/X
    [0.0, 0.0, 0.0, 0.0, 0.0],    # X'/X
    [0.0, 0.0, 0.0, 0.0, 1.0],    # Y'/X
    [0.0, 0.0, 0.0, -1.0, 0.0],   # Z'/X
    [0.0, 0.0, 1.0, 0.0, 0.0],    # X
    [0.0, 0.0, 0.0, 0.0, -1.0],   # (Y/X)(X'/X)
    [0.0, 0.0, 0.0, 1.0, 0.0],    # (Z/X)(X'/X)
])


def sight_features(relative_body: np.ndarray, omega: np.ndarray, out: np.ndarray) -> None:
    """The sight's features (module docstring) into out (n, N_FEATURES) from the target's position d (ft) and
    velocity relative to the pursuer V_T - V (ft/s) in body axes, relative_body (n, 2, 3), which is left holding
    [d; d'], and the body rates omega (n, 3) (rad/s)."""
    n = relative_body.shape[0]
    d, rate = relative_body[:, 0], relative_body[:, 1]
    products = omega.take(_W, axis=1) * d.take(_D, axis=1)
    rate -= products[:, :3]
    rate += products[:, 3:]
    np.divide(relative_body.reshape(n, 6), d[:, :1], out=out[:, :6])
    out[:, 6] = d[:, 0]
    np.multiply(out[:, 1:3], out[:, 3:4], out=out[:, 7:9])


def line_of_sight(d_body: np.ndarray, v_relative_body: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """(mu, lambda, D, mu', lambda') in rad, ft, rad/s from the target's position d (ft) and velocity relative
    to the pursuer V_T - V (ft/s) in body axes and the body rates (rad/s); arrays (..., 3) -> (..., 5)."""
    shape = np.shape(d_body)[:-1]
    relative = np.stack(np.broadcast_arrays(d_body, v_relative_body), axis=-2).astype(float).reshape(-1, 2, 3)
    features = np.empty((relative.shape[0], N_FEATURES))
    sight_features(relative, np.broadcast_to(omega, np.shape(d_body)).reshape(-1, 3), features)
    return (features @ LOS_OF_FEATURES).reshape(*shape, 5)
