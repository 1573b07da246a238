"""The line of sight from the pursuer to the target (seed 000 Appendix A), from the nonlinear states.

With the target at d = (X_T, Y_T, Z_T) in the pursuer's body axes (the pursuer at the origin):

    D = X_T,   mu = (Z - Z_T) / D = -Z_T / D,   lambda = (Y_T - Y) / D = Y_T / D,

positive when the target is above (Z down) or right of the body x-axis. Their rates are the exact time
derivatives, with d' = V_T - V - omega x d (V_T the target's velocity and V the pursuer's, both relative
to the earth in body axes; omega = (P, Q, R)):

    mu' = -(Z_T' + mu X_T') / D,   lambda' = (Y_T' - lambda X_T') / D.

Expanded, mu' = mu (U - U_T)/D + (W - W_T)/D - Q + P lambda + mu (-Q mu - R lambda), and lambda' likewise:
Appendix A's rate equations are these without the last (second-order) terms.

All five are affine in the sight's features (`sight_features`): with g = V_T - V, and y, z, g_x, g_y, g_z the
target's position and velocity components over its range X_T,

    mu = -z,   lambda = y,   D = X_T,
    lambda' = g_y - R + P z - y g_x + Q y z - R y^2,   mu' = -(g_z - P y + Q - z g_x + Q z^2 - R y z),

so that a vehicle forms all its outputs from them by one product (`LOS_OF_FEATURES`).
"""

from __future__ import annotations

import numpy as np

#: the sight's features: [1, y, z, g_x, g_y, g_z] (the target's position and velocity over its range X_T), X_T,
#: the body rates (P, Q, R), then the products of `_PRODUCTS`
N_FEATURES = 18
#: the products, each of three features: P z, y g_x, Q y z, R y^2, P y, z g_x, Q z^2, R y z
_PRODUCTS = tuple(np.array([(7, 2, 0), (1, 3, 0), (8, 1, 2), (9, 1, 1), (7, 1, 0), (2, 3, 0), (8, 2, 2), (9, 1, 2)]).T)
#: (mu, lambda, D, mu', lambda') = features @ LOS_OF_FEATURES (module docstring)
LOS_OF_FEATURES = np.zeros((N_FEATURES, 5))
LOS_OF_FEATURES[[2, 1, 6], [0, 1, 2]] = -1.0, 1.0, 1.0
LOS_OF_FEATURES[[5, 8, 14, 15, 16, 17], 3] = -1.0, -1.0, 1.0, 1.0, -1.0, 1.0   # mu'
LOS_OF_FEATURES[[4, 9, 10, 11, 12, 13], 4] = 1.0, -1.0, 1.0, -1.0, 1.0, -1.0   # lambda'


def sight_features(relative_body: np.ndarray, omega: np.ndarray, out: np.ndarray) -> None:
    """The sight's features into out[:, :N_FEATURES] (n, >= N_FEATURES) from the target's position d (ft) and
    velocity relative to the pursuer V_T - V (ft/s) in body axes, relative_body (n, 2, 3), and the body rates
    omega (n, 3) (rad/s)."""
    n = relative_body.shape[0]
    np.divide(relative_body.reshape(n, 6), relative_body[:, 0, :1], out=out[:, :6])
    out[:, 6] = relative_body[:, 0, 0]
    out[:, 7:10] = omega
    first, second, third = _PRODUCTS
    products = out.take(first, axis=1) * out.take(second, axis=1)
    products *= out.take(third, axis=1)
    out[:, 10:18] = products


def line_of_sight(d_body: np.ndarray, v_relative_body: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """(mu, lambda, D, mu', lambda') in rad, ft, rad/s from the target's position d (ft) and velocity relative
    to the pursuer V_T - V (ft/s) in body axes and the body rates (rad/s); arrays (..., 3) -> (..., 5)."""
    shape = np.shape(d_body)[:-1]
    relative = np.stack(np.broadcast_arrays(d_body, v_relative_body), axis=-2).astype(float).reshape(-1, 2, 3)
    features = np.empty((relative.shape[0], N_FEATURES))
    sight_features(relative, np.broadcast_to(omega, np.shape(d_body)).reshape(-1, 3), features)
    return (features @ LOS_OF_FEATURES).reshape(*shape, 5)
