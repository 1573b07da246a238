"""Trim of a steady level turn (or straight flight): JSBSim's own trim, polished or replaced by least squares.

A steady coordinated level turn at bank phi = s acos(1/n) (s = -1 left, +1 right) and true airspeed V
turns at Omega = g tan(phi) / V about the local vertical. JSBSim's body rates are relative to the earth
(ECEF), and the local level frame turns relative to it at the transport rate
omega_en = (V_E / (R_N + h), -V_N / (R_M + h), -V_E tan(lat) / (R_N + h)) as the aircraft moves, so
(p, q, r) = C_bn (Omega z + omega_en). Its trim zeroes the six body accelerations and the climb rate
over (alpha, beta, theta, elevator, aileron, rudder, throttle).

JSBSim's FGTrim (mode 5, TURN; mode 1, FULL, when n = 1) is tried first; its result is polished by
scipy's least_squares on the same FDM evaluations, to 1e-12 where FGTrim stops at 1e-3 ft/s^2, so that
the linearisation's x = 0 is an equilibrium to that precision. Where FGTrim refuses the turn (it does
for JSBSim's f15, f16, f22 and F4N here), the least squares start from a straight-flight guess: the
documented fallback. Either way the solution must zero the residuals to `TOLERANCE` with every command
inside its range, or the trim fails with one message saying which limit stopped it. What no trim holds:
the rotating earth's Coriolis force turns with the heading (+-0.08 ft/s^2 vertical at the turn rate
for the A-4 at 37 deg N).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ...errors import SimulationError
from . import earth
from .fdm import LOG, FlightState, accelerations, set_state, start_engines, throttles

#: largest residual of a trim: ft/s^2, ARM_FT x rad/s^2 and ft/s (climb rate), all read as ft/s^2
TOLERANCE = 1e-7
#: angular accelerations weighted as translational ones at this arm (ft)
ARM_FT = 100.0


@dataclass(frozen=True)
class Condition:
    """The flight condition to trim at."""

    altitude_ft: float
    calibrated_airspeed_kt: float
    load_factor: float        # n = 1 / cos(phi); 1 is straight and level
    direction: int            # -1 left turn, +1 right
    heading_deg: float = 0.0
    latitude_deg: float = 37.0
    longitude_deg: float = -76.0

    @property
    def bank_rad(self) -> float:
        return self.direction * math.acos(1.0 / self.load_factor)


@dataclass(frozen=True)
class Trim:
    """A trimmed steady turn: the state, the commands holding it, the turn rate about the local down axis."""

    state: FlightState
    commands: dict[str, float]   # property -> normalised command
    true_airspeed_ft_s: float
    turn_rate_rad_s: float
    method: str                  # how it was found
    residual: float              # largest scaled acceleration left
    nz_g: float                  # body normal load factor at trim
    alpha_deg: float
    beta_deg: float


def turn_rates(omega: float, phi: float, theta: float, psi: float, velocity_body, lat_rad: float,
               h_ft: float) -> np.ndarray:
    """(p, q, r) relative to the earth of a turn at Omega about the local vertical: C_bn (Omega z + omega_en)."""
    c_bn = earth.body_from_ned(phi, theta, psi)
    vn, ve, _ = c_bn.T @ np.asarray(velocity_body, float)
    r_m, r_n = earth.radii_ft(lat_rad)
    transport = np.array([ve / (r_n + h_ft), -vn / (r_m + h_ft), -ve * math.tan(lat_rad) / (r_n + h_ft)])
    return c_bn @ (np.array([0.0, 0.0, omega]) + transport)


def trim(fdm, condition: Condition, surfaces: tuple[str, str, str]) -> Trim:
    """The FDM trimmed at `condition`; `surfaces` are the elevator, aileron and rudder command properties."""
    fdm["ic/h-sl-ft"] = condition.altitude_ft
    fdm["ic/lat-geod-deg"] = condition.latitude_deg
    fdm["ic/long-gc-deg"] = condition.longitude_deg
    fdm["ic/vc-kts"] = condition.calibrated_airspeed_kt
    fdm["ic/gamma-deg"] = 0.0
    fdm["ic/psi-true-deg"] = condition.heading_deg
    fdm["ic/phi-rad"] = condition.bank_rad
    fdm.run_ic()
    start_engines(fdm)
    vt = fdm["velocities/vt-fps"]
    g = fdm["accelerations/gravity-ft_sec2"]
    phi = condition.bank_rad
    omega = g * math.tan(phi) / vt
    engines = throttles(fdm)
    controls = (*surfaces, *engines)
    LOG.lines.clear()
    try:
        if condition.load_factor != 1.0:
            fdm["ic/targetNlf"] = condition.load_factor
        fdm["simulation/do_simple_trim"] = 5 if condition.load_factor != 1.0 else 1
        method = "JSBSim FGTrim ({}), polished by least squares".format("TURN" if condition.load_factor != 1.0 else "FULL")
        x0 = [fdm["aero/alpha-rad"], fdm["aero/beta-rad"], fdm["attitude/theta-rad"],
              *(fdm[c] for c in surfaces), fdm[engines[0]]]
        held = {"fcs/pitch-trim-cmd-norm": fdm["fcs/pitch-trim-cmd-norm"]}
    except Exception as exc:  # jsbsim.TrimFailureError
        if type(exc).__name__ != "TrimFailureError":
            raise
        report = " ".join(line for line in LOG.lines if "Failed" in line)[:300]
        method = f"least squares from a straight-flight guess (JSBSim FGTrim refused: {report or exc})"
        x0 = [0.05, 0.0, 0.05, 0.0, 0.0, 0.0, 0.7]
        held = {"fcs/pitch-trim-cmd-norm": 0.0, "fcs/roll-trim-cmd-norm": 0.0, "fcs/yaw-trim-cmd-norm": 0.0}
    lat, lon = math.radians(condition.latitude_deg), math.radians(condition.longitude_deg)
    psi = math.radians(condition.heading_deg)

    def state_of(z) -> FlightState:
        alpha, beta, theta = z[:3]
        velocity = (vt * math.cos(alpha) * math.cos(beta), vt * math.sin(beta), vt * math.sin(alpha) * math.cos(beta))
        p, q, r = turn_rates(omega, phi, theta, psi, velocity, lat, condition.altitude_ft)
        return FlightState(*velocity, p, q, r, phi, theta, psi, condition.altitude_ft, lat, lon)

    def commands_of(z) -> dict[str, float]:
        return {**held, **dict(zip(controls, map(float, [*z[3:6], *([z[6]] * len(engines))])))}

    def residual(z) -> np.ndarray:
        set_state(fdm, state_of(z), commands_of(z))
        a = accelerations(fdm)
        return np.array([*a[:3], *(ARM_FT * a[3:]), fdm["velocities/h-dot-fps"]])

    fdm.set_trim_status(True)  # actuators pass their commands through while trimming (as FGTrim)
    try:
        lower = [-0.5, -0.5, -1.0, -1.0, -1.0, -1.0, 0.0]
        upper = [0.6, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0]
        x0 = np.clip(x0, lower, upper)
        sol = least_squares(residual, x0, bounds=(lower, upper), xtol=1e-15, ftol=1e-15, gtol=1e-15,
                            diff_step=1e-7, max_nfev=400)
        worst = float(np.max(np.abs(residual(sol.x))))
    finally:
        fdm.set_trim_status(False)
    names = ["alpha", "beta", "theta", "elevator", "aileron", "rudder", "throttle"]
    if worst > TOLERANCE:
        at = [n for n, x, lo, hi in zip(names, sol.x, lower, upper) if min(x - lo, hi - x) < 1e-3 * (hi - lo)]
        why = f"; {', '.join(at)} at the end of its range" if at else ""
        raise SimulationError(
            f"trim failed: {fdm.get_model_name()} cannot hold a {condition.load_factor:g} g level turn at "
            f"{condition.altitude_ft:g} ft, {condition.calibrated_airspeed_kt:g} KCAS (acceleration "
            f"{worst:.3g} ft/s^2 left at alpha {math.degrees(sol.x[0]):.1f} deg, throttle {sol.x[6]:.3f}{why})")
    state = state_of(sol.x)
    set_state(fdm, state, commands_of(sol.x))
    return Trim(state, commands_of(sol.x), vt, omega, method, worst, fdm["accelerations/Nz"],
                fdm["aero/alpha-deg"], fdm["aero/beta-deg"])
