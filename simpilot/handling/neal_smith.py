"""Neal & Smith's (1970) closed-loop criterion with its own pilot (seed 002: "definition of Gamma,
delta-phi: crossover pilot model + additional rules").

The pilot Y_p = K e^{-tau s} (T_1 s + 1) / (T_2 s + 1) (tau = 0.3 s, Neal & Smith) closes the loop on the
attitude response Y_c and adjusts K, T_1, T_2 so that

* the closed loop T = Y_p Y_c / (1 + Y_p Y_c) reaches -90 deg at the required bandwidth omega_BW,
* its droop below omega_BW is no deeper than -3 dB,
* its resonant peak Gamma = max |T| is least.

The compensation is one parameter, its phase phi at omega_BW (NASA Dryden's NealSmith.m, the procedure
as Neal & Smith's users apply it): a pure lead for phi >= 0 (T_2 = 0, T_1 = tan(phi) / omega_BW), a
lead-lag centred on omega_BW for phi < 0 (T_1 T_2 = 1 / omega_BW^2). For each phi the bandwidth fixes
K in closed form: arg T = -90 deg <=> Re(1/T) = 0 <=> Re(1 / (Y_p Y_c)) = -1, so K = -Re(1 / G) with
G = e^{-tau s} (T_1 s + 1) / (T_2 s + 1) Y_c at omega_BW. phi is scanned from -80 to 80 deg and refined
(bounded Brent) to the least peak among the pilots whose droop is within the limit. The result is the
pilot compensation delta-phi = phi (deg, lead positive) and Gamma (dB).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .criteria import CriterionUndefined, closed_loop

#: Neal & Smith's pilot delay (s)
NEAL_SMITH_DELAY_S = 0.3
#: the deepest droop the pilot accepts below the bandwidth (dB)
DROOP_LIMIT_DB = -3.0


@dataclass(frozen=True)
class NealSmithPilot:
    gain: float
    lead_s: float       # T_1
    lag_s: float        # T_2
    delay_s: float
    bandwidth_rad_s: float
    compensation_deg: float  # delta-phi at the bandwidth, lead positive
    resonant_peak_db: float
    droop_db: float

    def frequency_response(self, omega: np.ndarray) -> np.ndarray:
        s = 1j * np.asarray(omega, float)
        return self.gain * (self.lead_s * s + 1) / (self.lag_s * s + 1) * np.exp(-self.delay_s * s)


def lead_lag(compensation_deg: float, omega: float) -> tuple[float, float]:
    """(T_1, T_2) of the compensation with phase `compensation_deg` at omega (module docstring)."""
    phi = np.radians(compensation_deg)
    if phi >= 0:
        return float(np.tan(phi) / omega), 0.0
    a = np.tan((np.pi / 2 - phi) / 2)  # omega T_2; omega T_1 = 1 / a
    return float(1 / (a * omega)), float(a / omega)


#: the compensation searched (deg)
COMPENSATION_RANGE_DEG = (-80.0, 80.0)


def neal_smith(omega: np.ndarray, Y_c: Callable[[np.ndarray], np.ndarray], bandwidth_rad_s: float,
               delay_s: float = NEAL_SMITH_DELAY_S, droop_limit_db: float = DROOP_LIMIT_DB) -> NealSmithPilot:
    """The Neal-Smith pilot of `Y_c` (a function of omega) at the required bandwidth; raises
    CriterionUndefined when no compensation in the range meets the bandwidth and droop."""
    omega = np.asarray(omega, float)
    Yc_grid, Yc_bw = Y_c(omega), complex(Y_c(np.array([bandwidth_rad_s]))[0])
    s_bw, s = 1j * bandwidth_rad_s, 1j * omega

    def design(phi_deg: float):
        T1, T2 = lead_lag(phi_deg, bandwidth_rad_s)
        G = np.exp(-delay_s * s_bw) * (T1 * s_bw + 1) / (T2 * s_bw + 1) * Yc_bw
        K = -np.real(1 / G)
        if K <= 0 or np.imag(1 / (K * G)) <= 0:
            return None
        L = K * np.exp(-delay_s * s) * (T1 * s + 1) / (T2 * s + 1) * Yc_grid
        try:
            cl = closed_loop(omega, L / (1 + L))
        except CriterionUndefined:
            return None
        if abs(np.log(cl.bandwidth_rad_s / bandwidth_rad_s)) > 1e-3:  # an earlier -90 deg crossing
            return None
        return K, T1, T2, cl

    def cost(phi_deg: float) -> float:
        d = design(phi_deg)
        if d is None:
            return 1e6
        return d[3].resonant_peak_db + 100.0 * max(0.0, droop_limit_db - d[3].droop_db)

    from scipy import optimize  # here: `handling.axis` (on every run's path) imports this module

    grid = np.arange(COMPENSATION_RANGE_DEG[0], COMPENSATION_RANGE_DEG[1] + 0.5, 1.0)
    costs = np.array([cost(p) for p in grid])
    i = int(np.argmin(costs))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    phi = float(optimize.minimize_scalar(cost, bounds=(lo, hi), method="bounded",
                                         options={"xatol": 1e-3}).x) if hi > lo else float(grid[i])
    if cost(phi) > costs[i]:
        phi = float(grid[i])
    d = design(phi)
    if d is None or d[3].droop_db < droop_limit_db - 0.05:
        raise CriterionUndefined(f"Neal-Smith: no pilot compensation between {COMPENSATION_RANGE_DEG[0]:g} and "
                                 f"{COMPENSATION_RANGE_DEG[1]:g} deg reaches the {bandwidth_rad_s:g} rad/s bandwidth "
                                 f"with a droop above {droop_limit_db:g} dB")
    K, T1, T2, cl = d
    return NealSmithPilot(float(K), T1, T2, delay_s, bandwidth_rad_s, phi, cl.resonant_peak_db, cl.droop_db)
