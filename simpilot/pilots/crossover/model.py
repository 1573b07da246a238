"""McRuer's crossover-model pilot (seed 002), one channel per axis: the mathematics.

Y_p(s) = K (T_L s + 1) / (T_I s + 1) e^{-tau s} from a displayed error to a control, chosen so that
Y_p Y_c ~ omega_c e^{-tau_e s} / s near crossover. State space of the lead-lag:
x' = (e - x) / T_I,  u = K [(1 - T_L/T_I) x + (T_L/T_I) e]; a pure gain when T_I = T_L = 0.

Sampled as the loop runs it (display held over each tick, then delayed by tau exactly, integer and
fractional ticks, `linear.statespace.zoh`): with d = ceil(tau/dt), eps = d dt - tau,
x[k+1] = phi x[k] + g_late e[k-d] + g_early e[k-d+1],  u[k] = c x[k] + d_K e[k-d].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import ConfigError
from ...linear.discrete import DiscreteSystem
from ...linear.statespace import zoh


@dataclass(frozen=True)
class CrossoverAxis:
    display: str
    control: str
    gain: float
    lead_s: float
    lag_s: float
    delay_s: float

    def __post_init__(self) -> None:
        if self.lead_s > 0 and self.lag_s == 0:
            raise ConfigError(
                f"crossover axis {self.display}->{self.control}: a lead without a lag is improper; "
                "give lag_s > 0"
            )

    def frequency_response(self, omega_rad_s: np.ndarray) -> np.ndarray:
        """Y_p(j omega) = K (j omega T_L + 1) / (j omega T_I + 1) e^{-j omega tau}."""
        s = 1j * np.asarray(omega_rad_s, float)
        return self.gain * (self.lead_s * s + 1) / (self.lag_s * s + 1) * np.exp(-self.delay_s * s)

    def state_space(self) -> tuple[float, float, float, float]:
        """(a, b, c, d) of x' = a x + b e, u = c x + d e."""
        if self.lag_s == 0:
            return -1.0, 0.0, 0.0, self.gain  # pure gain: a decoupled, unused state
        ratio = self.lead_s / self.lag_s
        return -1.0 / self.lag_s, 1.0 / self.lag_s, self.gain * (1 - ratio), self.gain * ratio

    def sampled(self, dt: float) -> tuple[int, float, float, float, float, float]:
        """(d, phi, g_late, g_early, c, d_K) of the sampled channel (module docstring)."""
        a, b, c, d_K = self.state_space()
        disc = zoh(np.array([[a]]), np.array([[b]]), dt, self.delay_s)
        return (int(disc.delay_ticks[0]), float(disc.Phi[0, 0]), float(disc.G_late[0, 0]),
                float(disc.G_early[0, 0]), c, d_K)

    def discrete_system(self, dt: float) -> DiscreteSystem:
        """The sampled channel e[k] -> u[k], state [x, e[k-1], ..., e[k-d]]."""
        d, phi, g_late, g_early, c, d_K = self.sampled(dt)
        n = 1 + d
        Phi, G, C, D = np.zeros((n, n)), np.zeros((n, 1)), np.zeros((1, n)), np.zeros((1, 1))
        Phi[0, 0], C[0, 0] = phi, c
        if d == 0:
            G[0, 0], D[0, 0] = g_late, d_K
        else:
            Phi[0, d] = g_late  # e[k-d]
            if d == 1:
                G[0, 0] = g_early  # e[k-d+1] = e[k]
            else:
                Phi[0, d - 1] = g_early
            C[0, d] = d_K
            G[1, 0] = 1.0
            for i in range(2, n):
                Phi[i, i - 1] = 1.0
        return DiscreteSystem(Phi, G, C, D)
