"""The target as a JSBSim aircraft (the bundled T-38) flown by its own law: seed 000 Sec. 3's T-38 in a 3 g
level turn at 10,000 ft and 350 kt, the option ``target = "jsbsim"`` of the pursuit.

It starts where the prescribed target starts (`PrescribedTarget`, a lead angle ahead on the pursuer's
circle), trimmed by `trim` at the pursuit's condition, and holds that trim with, each FDM step
(subscript 0: the trim; e the error, I its running integral; commands are JSBSim's normalised ones):

    aileron  = a0 + K_phi (phi0 - phi) + K_phi_i I(phi0 - phi) - K_p (p - p0)
    n_cmd    = nz0 + K_h (h0 - h) - K_hdot h'
    elevator = e0 - K_n (n_cmd - nz) - K_n_i I(n_cmd - nz)
    throttle = t0 + K_V (V0 - V) + K_V_i I(V0 - V)          (clipped to [0, 1], every engine)
    rudder   = r0                                            (the T-38's own yaw SAS damps yaw)

phi bank, p roll rate, nz accelerations/Nz, h altitude above sea level, h' climb rate, V true airspeed.

It starts at the prescribed target's position with its velocity (so on the same circle): its heading is
the prescribed one turned by the difference of the two aircraft's nose-to-track angles (~alpha sin phi:
4.8 deg for the A4 pursuer, 9.7 deg for the T-38 at 3 g), so its yaw and pitch differ from the prescribed
target's (an A4's attitude) by ~0.085 and ~0.029 rad. Holding the prescribed heading instead would put it
on a circle ~430 ft off.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ...errors import SimulationError
from . import earth
from .fdm import make_fdm, set_state, start_engines, throttles
from .target import PrescribedTarget, track_minus_heading_rad
from .trim import Condition, trim

#: JSBSim's standard elevator, aileron and rudder command properties
SURFACES = ("fcs/elevator-cmd-norm", "fcs/aileron-cmd-norm", "fcs/rudder-cmd-norm")

#: the law's gains (commands are normalised, -1..1 for surfaces, 0..1 for the throttle)
GAINS = {
    # roll: L_da = 7.3 rad/s^2 per unit aileron, L_p = -1.6 1/s at the turn. K_phi L_da = 7.3 rad/s^2 and
    # K_p L_da = 1.5 1/s place the bank mode near 2.7 rad/s, damping ~0.6 (settles in ~2 s); the rate term
    # damps the dutch roll the turn couples into bank (bank PI alone overshot an aileron pulse by ~50 %).
    # The integral (zero at 0.2 rad/s, 5 s) removes slow roll-moment drift.
    "bank_per_rad": 1.0,
    "bank_integral_per_rad_s": 0.2,
    "roll_rate_per_rad_s": 0.2,
    # pitch: a unit elevator changes Nz by ~-12 g in the short period's steady state (omega_sp ~2.2 rad/s,
    # damping ~0.6, left as it is). The integral gives a loop crossover near 12 x 0.08 = 1 rad/s (Nz settles
    # in ~1.5 s); the small proportional gain adds damping.
    "nz_per_g": 0.02,
    "nz_integral_per_g_s": 0.08,
    # altitude: h'' = g cos(phi) dn = g dn / 3 in the 3 g turn; these make it s^2 + 2 zeta omega s + omega^2
    # with omega = 0.3 rad/s, zeta = 0.7 (~10 s), slower than the Nz loop, so that a level turn at constant
    # Nz (neutrally stable in altitude) holds its height.
    "altitude_g_per_ft": 0.0084,
    "climb_rate_g_per_ft_s": 0.039,
    # speed: a unit throttle changes V' by ~10 ft/s^2, so 0.03 puts the speed loop at ~0.3 rad/s (~3 s);
    # the integral (zero at 0.1 rad/s, 10 s) removes the thrust left by the trim and the fuel burnt.
    "airspeed_per_ft_s": 0.03,
    "airspeed_integral_per_ft": 0.003,
}

#: angle of attack (rad) beyond which the target has stalled: the T-38's CL(alpha) peak at 0.33 rad
STALL_ALPHA_RAD = {"T38": 0.33}
DEFAULT_STALL_ALPHA_RAD = 0.35

#: the properties the law and the target read each step, in this order
_READ = ("attitude/phi-rad", "velocities/p-rad_sec", "accelerations/Nz", "position/h-sl-ft",
         "velocities/h-dot-fps", "velocities/vt-fps", "aero/alpha-rad", "position/h-agl-ft")
_POSE = ("position/ecef-x-ft", "position/ecef-y-ft", "position/ecef-z-ft",
         "velocities/ecef-x-fps", "velocities/ecef-y-fps", "velocities/ecef-z-fps",
         "attitude/phi-rad", "attitude/theta-rad", "attitude/psi-rad")


class FlownTarget:
    """`aircraft` flown by the law of the module docstring from the prescribed target's start, stepping
    JSBSim every `dt_s` seconds, `substeps` times per loop tick."""

    name = "jsbsim"

    def __init__(self, start: PrescribedTarget, condition: Condition, aircraft: str = "T38",
                 dt_s: float = 0.01, substeps: int = 1):
        self.aircraft, self.dt_s, self.substeps = aircraft, float(dt_s), int(substeps)
        if self.substeps < 1 or not self.dt_s > 0:
            raise SimulationError(f"target {aircraft}: needs dt_s > 0 and substeps >= 1, not {dt_s}, {substeps}")
        start.reset()
        position, velocity = start.ecef().reshape(2, 3)
        yaw = float(start.euler_rad()[2])
        lat, lon, _ = earth.geodetic(position)
        north, east, _ = earth.ned_from_ecef(lat, lon) @ velocity
        track = math.atan2(east, north)
        here = replace(condition, heading_deg=math.degrees(yaw), latitude_deg=math.degrees(lat),
                       longitude_deg=math.degrees(lon))
        fdm = make_fdm(aircraft, self.dt_s)
        try:
            t = trim(fdm, here, SURFACES)
            # re-trimmed at the heading whose ground track is the prescribed target's (module docstring)
            heading = yaw + math.remainder(track - yaw - track_minus_heading_rad(t.state), 2 * math.pi)
            self.condition = replace(here, heading_deg=math.degrees(heading))
            self.trim = trim(fdm, self.condition, SURFACES)
        except SimulationError as exc:
            raise SimulationError(f"target {aircraft}: {exc}") from None
        self.engines = throttles(fdm)
        self.gains = dict(GAINS)
        self.stall_alpha_rad = STALL_ALPHA_RAD.get(aircraft, DEFAULT_STALL_ALPHA_RAD)
        c, s = self.trim.commands, self.trim.state
        self._trim_cmd = (c[SURFACES[1]], c[SURFACES[0]], c[self.engines[0]])  # aileron, elevator, throttle
        self._ref = (s.phi, s.p, self.trim.nz_g, s.altitude_ft, self.trim.true_airspeed_ft_s)
        self._fdm = None
        self.reset()

    # ------------------------------------------------------------------ lifecycle
    def reset(self) -> None:
        """Back to the trimmed start with the integrators cleared. The FDM is made afresh (~2 ms): JSBSim keeps
        engine, augmentation and fuel state across run_ic, so a re-used FDM would fly a different second flight."""
        fdm = make_fdm(self.aircraft, self.dt_s)
        start_engines(fdm)
        set_state(fdm, self.trim.state, self.trim.commands)
        pm = fdm.get_property_manager()
        self._fdm = fdm
        self._read = [pm.get_node(p, False) for p in _READ]
        self._pose = [pm.get_node(p, False) for p in _POSE]
        self._out = [pm.get_node(p, False) for p in (SURFACES[1], SURFACES[0], *self.engines)]
        self._integral = np.zeros(3)  # of the bank (rad s), load factor (g s) and airspeed (ft) errors
        self.t_s = 0.0
        # JSBSim's psi is in [0, 2 pi); the yaw reported is continuous from the start heading, as the
        # prescribed target's
        self._yaw_rad = self.trim.state.psi

    def close(self) -> None:
        self._fdm = None

    @property
    def fdm(self):
        """The JSBSim FDM flying now (to inspect; reset() replaces it)."""
        return self._fdm

    # ------------------------------------------------------------------ stepping
    def advance(self, dt_s: float) -> None:
        """Fly one loop tick of `dt_s` = substeps x the FDM's dt, the law applied before each FDM step."""
        if abs(dt_s - self.substeps * self.dt_s) > 1e-9 * max(1.0, dt_s):
            raise SimulationError(f"target {self.aircraft}: a tick of {dt_s:g} s is not {self.substeps} x "
                                  f"{self.dt_s:g} s")
        if self._fdm is None:
            raise SimulationError(f"target {self.aircraft}: advanced after close()")
        g = self.gains
        phi0, p0, nz0, h0, v0 = self._ref
        a0, e0, t0 = self._trim_cmd
        integral = self._integral
        for _ in range(self.substeps):
            phi, p, nz, h, h_dot, v, alpha, agl = (n.get_double_value() for n in self._read)
            self._check(phi, nz, h, v, alpha, agl)
            e_phi = phi0 - phi
            e_n = nz0 + g["altitude_g_per_ft"] * (h0 - h) - g["climb_rate_g_per_ft_s"] * h_dot - nz
            e_v = v0 - v
            integral += (e_phi * self.dt_s, e_n * self.dt_s, e_v * self.dt_s)
            aileron = a0 + g["bank_per_rad"] * e_phi + g["bank_integral_per_rad_s"] * integral[0] \
                - g["roll_rate_per_rad_s"] * (p - p0)
            elevator = e0 - g["nz_per_g"] * e_n - g["nz_integral_per_g_s"] * integral[1]
            throttle = t0 + g["airspeed_per_ft_s"] * e_v + g["airspeed_integral_per_ft"] * integral[2]
            self._out[0].set_double_value(min(1.0, max(-1.0, aileron)))
            self._out[1].set_double_value(min(1.0, max(-1.0, elevator)))
            throttle = min(1.0, max(0.0, throttle))
            for n in self._out[2:]:
                n.set_double_value(throttle)
            self._fdm.run()
            self.t_s += self.dt_s
        self._yaw_rad += math.remainder(self._pose[8].get_double_value() - self._yaw_rad, 2 * math.pi)
        self._check(*(n.get_double_value() for n in (self._read[0], self._read[2], self._read[3],
                                                      self._read[5], self._read[6], self._read[7])))

    def _check(self, phi: float, nz: float, h: float, v: float, alpha: float, agl: float) -> None:
        if all(math.isfinite(x) for x in (phi, nz, h, v, alpha, agl)) and agl > 0.0 and alpha < self.stall_alpha_rad:
            return
        if not all(math.isfinite(x) for x in (phi, nz, h, v, alpha, agl)):
            why = "JSBSim's state is not finite (NaN)"
        elif agl <= 0.0:
            why = f"crashed: {agl:.0f} ft above the ground"
        else:
            why = (f"stalled: angle of attack {math.degrees(alpha):.2f} deg at or beyond its stall angle of "
                   f"{math.degrees(self.stall_alpha_rad):.2f} deg")
        raise SimulationError(f"target {self.aircraft} at t = {self.t_s:.2f} s: {why}")

    # ------------------------------------------------------------------ reading
    def ecef(self) -> np.ndarray:
        """Position (ft) and velocity relative to the earth (ft/s) in ECEF (JSBSim's position/ecef-*-ft and
        velocities/ecef-*-fps), (6,)."""
        return np.array([n.get_double_value() for n in self._pose[:6]])

    def euler_rad(self) -> np.ndarray:
        """(roll, pitch, yaw) to the local north-east-down frame; the yaw is unwrapped (continuous)."""
        return np.array([self._pose[6].get_double_value(), self._pose[7].get_double_value(), self._yaw_rad])

    def parameters(self) -> dict:
        t = self.trim
        return {"kind": self.name, "aircraft": self.aircraft, "dt_s": self.dt_s, "substeps": self.substeps,
                "trim_method": t.method, "trim_commands": dict(t.commands), "trim_residual": t.residual,
                "trim_nz_g": t.nz_g, "trim_alpha_deg": t.alpha_deg, "trim_beta_deg": t.beta_deg,
                "true_airspeed_ft_s": t.true_airspeed_ft_s, "turn_rate_rad_s": t.turn_rate_rad_s,
                "start_latitude_deg": self.condition.latitude_deg, "start_longitude_deg": self.condition.longitude_deg,
                "start_heading_deg": self.condition.heading_deg, "stall_alpha_rad": self.stall_alpha_rad,
                "gains": dict(self.gains)}
