"""The line of sight from the pursuer to the target (seed 000 Appendix A), from the nonlinear states.

With the target at d = (X_T, Y_T, Z_T) in the pursuer's body axes (the pursuer at the origin):

    D = X_T,   mu = (Z - Z_T) / D = -Z_T / D,   lambda = (Y_T - Y) / D = Y_T / D,

positive when the target is above (Z down) or right of the body x-axis. Their rates are the exact time
derivatives, with d' = V_T - V - omega x d (V_T the target's velocity and V the pursuer's, both relative
to the earth in body axes; omega = (P, Q, R)):

    mu' = -(Z_T' + mu X_T') / D,   lambda' = (Y_T' - lambda X_T') / D.

Expanded, mu' = mu (U - U_T)/D + (W - W_T)/D - Q + P lambda + mu (-Q mu - R lambda), and lambda' likewise:
Appendix A's rate equations are these without the last (second-order) terms.
"""

from __future__ import annotations

import numpy as np


def line_of_sight(d_body: np.ndarray, v_relative_body: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, ...]:
    """(mu, lambda, D, mu', lambda') in rad, ft, rad/s from the target's position d (ft) and velocity relative
    to the pursuer V_T - V (ft/s) in body axes and the body rates (rad/s); arrays (..., 3) -> (...)."""
    x, y, z = d_body[..., 0], d_body[..., 1], d_body[..., 2]
    p, q, r = omega[..., 0], omega[..., 1], omega[..., 2]
    xd = v_relative_body[..., 0] - (q * z - r * y)
    yd = v_relative_body[..., 1] - (r * x - p * z)
    zd = v_relative_body[..., 2] - (p * y - q * x)
    mu, lam = -z / x, y / x
    return mu, lam, x, -(zd + mu * xd) / x, (yd - lam * xd) / x
