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

#: omega x d = (omega[W] d[D])[:3] - (omega[W] d[D])[3:]: component i is omega_(i+1) d_(i+2) - omega_(i+2) d_(i+1)
_W, _D = np.array([1, 2, 0, 2, 0, 1]), np.array([2, 0, 1, 1, 2, 0])
#: (-mu, lambda, D, -mu', lambda') -> (mu, lambda, D, mu', lambda')
_SIGNS = np.array([-1.0, 1.0, 1.0, -1.0, 1.0])


def line_of_sight(d_body: np.ndarray, v_relative_body: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """(mu, lambda, D, mu', lambda') in rad, ft, rad/s from the target's position d (ft) and velocity relative
    to the pursuer V_T - V (ft/s) in body axes and the body rates (rad/s); arrays (..., 3) -> (..., 5). Formed
    as (lambda, -mu) = (Y_T, Z_T) / D and (lambda', -mu') = ((Y_T', Z_T') - (lambda, -mu) X_T') / D."""
    products = omega.take(_W, axis=-1) * d_body.take(_D, axis=-1)
    d_rate = v_relative_body - (products[..., :3] - products[..., 3:])
    x = d_body[..., :1]
    side = d_body[..., 1:] / x
    side_rate = (d_rate[..., 1:] - side * d_rate[..., :1]) / x
    return np.concatenate([side[..., ::-1], x, side_rate[..., ::-1]], axis=-1) * _SIGNS
