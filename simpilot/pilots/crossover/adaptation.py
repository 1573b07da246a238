"""McRuer's adjustment rules for the crossover-model pilot (McRuer, Graham, Krendel & Reisener 1965;
McRuer & Krendel 1974; seed 002: "Y_p Y_c = omega_c e^{-j omega tau_e} / (j omega)"):

1. Equalisation: near crossover the pilot makes the open loop L = Y_p Y_c fall at -20 dB/decade. The
   element's own slope there, -20 k dB/dec, picks the form: k near 1 (K/s) a pure gain; k > 1 (K/s^2,
   K/s(s-1), ...) a lead (T_L s + 1) / (T_I s + 1) with T_I = T_L / `lead_ratio`; k < 1 (K) a lag
   1 / (T_I s + 1). T_L (or T_I) is solved so that |L| falls by exactly one decade per decade between
   omega_c / `region` and `region` omega_c (or as near as one lead can bring it).
2. Gain: |L(j omega_c)| = 1.
3. Crossover regression: omega_c is the highest crossover (below `max_crossover_rad_s`) at which the whole
   loop keeps the phase margin `phase_margin_deg` with this crossover its last: the pilot's delay, any
   delay of the vehicle and the element's lags beyond its k all pull it down. For K/s with delay tau
   this gives omega_c = (90 deg - PM) / tau exactly. Where no crossover keeps it (an element that one
   lead cannot bring to -20 dB/dec, an unstable one), the crossover with the largest margin.
4. Sign: the gain's sign makes Re[Y_c (j omega)^k] positive at omega = `max_crossover_rad_s` for the
   element's integer order k there (negative feedback of its high-frequency asymptote).

The phase margin is the rules' one free number: McRuer's measured crossover loops run 20-60 deg; simpilot
takes 35 deg (exposed as `phase_margin_deg` in [pilots.crossover]) and says so.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ...errors import NumericalError

#: frequency grid the rules are checked on (rad/s; 0.002 decade between points)
OMEGA = np.logspace(-3, 3, 3001)


@dataclass(frozen=True)
class Rules:
    phase_margin_deg: float = 35.0
    max_crossover_rad_s: float = 10.0
    min_crossover_rad_s: float = 0.02
    lead_ratio: float = 10.0
    region: float = 2.0


@dataclass(frozen=True)
class Adapted:
    gain: float
    lead_s: float
    lag_s: float
    crossover_rad_s: float
    phase_margin_deg: float
    element_order: float       # k: the element's slope at crossover, in -20 dB/dec
    loop_slope_db_dec: float   # L's slope over the crossover region

    @property
    def form(self) -> str:
        return "lead" if self.lead_s > self.lag_s else "lag" if self.lag_s > self.lead_s else "gain"


def _slope(mag: Callable[[np.ndarray], np.ndarray], w: float, region: float) -> float:
    """d log|H| / d log omega between w / region and region w, from |H| (`mag`)."""
    m = mag(np.array([w / region, w * region]))
    return float(np.log(m[1] / m[0]) / np.log(region**2))


def _lead_lag(T_L: float, T_I: float, w: np.ndarray) -> np.ndarray:
    return (T_L * 1j * w + 1) / (T_I * 1j * w + 1)


def _flattening(err: Callable[[float], float], w_c: float) -> float:
    """The time constant T (log-searched over [0.01, 100] / w_c) at which err(log T) = 0, or where |err| is least."""
    from scipy import optimize  # here: its import costs a run more than its design (`design_cache`)

    lo, hi = np.log(0.01 / w_c), np.log(100 / w_c)
    if err(lo) * err(hi) < 0:
        return float(np.exp(optimize.brentq(err, lo, hi, xtol=1e-10)))
    return float(np.exp(optimize.minimize_scalar(lambda x: abs(err(x)), bounds=(lo, hi), method="bounded").x))


def _equalise(Yc_mag, w_c: float, rules: Rules) -> tuple[float, float, float, float]:
    """(K, T_L, T_I, k) of rules 1-2 at the crossover w_c from the element's |Y_c| (K positive: the sign is the
    caller's)."""
    k = -_slope(Yc_mag, w_c, rules.region)

    def slope_error(T_L: float, T_I: float) -> float:
        return _slope(lambda w: np.abs(_lead_lag(T_L, T_I, w)) * Yc_mag(w), w_c, rules.region) + 1

    if k > 1.25:
        T_L = _flattening(lambda x: slope_error(np.exp(x), np.exp(x) / rules.lead_ratio), w_c)
        T_I = T_L / rules.lead_ratio
    elif k < 0.75:
        T_L, T_I = 0.0, _flattening(lambda x: slope_error(0.0, np.exp(x)), w_c)
    else:
        T_L = T_I = 0.0
    K = 1.0 / float(np.abs(_lead_lag(T_L, T_I, np.array([w_c])))[0] * Yc_mag(np.array([w_c]))[0])
    return K, T_L, T_I, k


def adapt(Y_c: Callable[[np.ndarray], np.ndarray], delay_s: float, rules: Rules = Rules(),
          stable: Callable[[float, float, float], bool] | None = None) -> Adapted:
    """The crossover pilot K (T_L s + 1) / (T_I s + 1) e^{-delay s} that McRuer's rules give for the element
    Y_c (omega -> complex, without its pure delay, which is part of `delay_s`); the phase margin is 180 deg + that phase
    (in (-270, 90] deg) - omega_c delay. `stable(K, T_L, T_I)` checks a candidate's closed loop (the
    search regresses further while it is unstable). Raises NumericalError when no crossover in range
    keeps the phase margin."""
    on_grid = Y_c(OMEGA)  # Y_c once, on the grid; elsewhere log-magnitude and unwrapped phase interpolated in log w
    log_w, log_mag, phase = np.log(OMEGA), np.log(np.abs(on_grid)), np.unwrap(np.angle(on_grid))
    Yc_mag = lambda w: np.exp(np.interp(np.log(w), log_w, log_mag))  # noqa: E731
    Yc_at = lambda w: np.exp(np.interp(np.log(w), log_w, log_mag) + 1j * np.interp(np.log(w), log_w, phase))  # noqa: E731
    w_h = rules.max_crossover_rad_s
    k_h = round(-_slope(Yc_mag, w_h, rules.region))
    sign = 1.0 if np.real(Yc_at(w_h) * (1j * w_h) ** k_h) >= 0 else -1.0

    def loop(w_c: float):
        K, T_L, T_I, k = _equalise(Yc_mag, w_c, rules)
        at = _lead_lag(T_L, T_I, np.array([w_c]))[0] * Yc_at(w_c)
        phase = np.degrees(np.angle(sign * at * 1j)) - 90.0          # in (-270, 90]
        mag = np.abs(_lead_lag(T_L, T_I, OMEGA)) * np.exp(log_mag)
        last = OMEGA[np.flatnonzero(K * mag >= 1)[-1]] if np.any(K * mag >= 1) else 0.0
        pm = 180.0 + phase - np.degrees(w_c * delay_s) if last <= w_c * 1.02 else -np.inf
        shaped = lambda x: np.abs(_lead_lag(T_L, T_I, x)) * Yc_mag(x)  # noqa: E731
        return sign * K, T_L, T_I, k, float(pm), shaped

    margins: dict[float, float] = {}

    def margin(w_c: float) -> float:
        if w_c not in margins:
            margins[w_c] = loop(w_c)[4] - rules.phase_margin_deg
        return margins[w_c]

    from scipy import optimize

    grid = np.geomspace(rules.max_crossover_rad_s, rules.min_crossover_rad_s, 121)
    previous, reached = None, False
    for w in grid:  # from the top down: the first crossover that keeps the margin, regressed onto it
        if margin(w) < 0:
            previous = w
            continue
        reached = True
        if previous is not None:
            w = float(np.exp(optimize.brentq(lambda x: margin(np.exp(x)), np.log(w), np.log(previous), xtol=1e-10)))
            if margin(w) < 0:
                w = float(np.exp(np.log(w) - 1e-9))
        K, T_L, T_I, k, pm, shaped = loop(w)
        if stable is None or stable(K, T_L, T_I):
            return Adapted(K, T_L, T_I, w, pm, k, 20 * _slope(shaped, w, rules.region))
        previous = None
    if not reached:  # the target is out of reach: the crossover with the largest margin
        best = max(grid, key=margin)
        if np.isfinite(margin(best)) and margin(best) + rules.phase_margin_deg > 0:
            K, T_L, T_I, k, pm, shaped = loop(best)
            if stable is None or stable(K, T_L, T_I):
                return Adapted(K, T_L, T_I, float(best), pm, k, 20 * _slope(shaped, best, rules.region))
    raise NumericalError(f"crossover rules: no crossover between {rules.min_crossover_rad_s:g} and "
                         f"{rules.max_crossover_rad_s:g} rad/s keeps a {rules.phase_margin_deg:g} deg phase margin"
                         + (" in a stable loop" if stable is not None else ""))
