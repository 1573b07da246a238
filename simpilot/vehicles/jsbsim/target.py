"""The target's motion: the same for every replica, given in ECEF so the pursuit geometry is exact.

`PrescribedTarget` is seed 000 Appendix B's target: "the target flies a constant circular path", at the
nominal rotation rate of both aircraft, its orientation differing from the nominal pursuer's "only in
(earth-based) heading". Here it flies the pursuer's trimmed turn itself, `lead_rad` ahead on the same
path, so that its range is `range_ft` (chord = 2 R sin(lead / 2), R = V_h / |Omega|) and an undisturbed
pursuer holding trim keeps it fixed in its sight. The path is the trimmed turn's own kinematics on the
ellipsoid: ground speed V_h, track chi' = Omega relative to local north, height h0,

    lat' = V_h cos(chi) / (R_M(lat) + h0),   lon' = V_h sin(chi) / ((R_N(lat) + h0) cos(lat)),

integrated by RK4 at `STEP_S`; the target starts lead / |Omega| along it (straight flight: range / V_h).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from ...errors import ConfigError
from . import earth
from .trim import Trim

#: the integration step of the target's path (s): RK4 at 0.01 s on a 5,000 ft circle
STEP_S = 0.01


class Target(Protocol):
    name: str

    def reset(self) -> None: ...

    def advance(self, dt_s: float) -> None: ...

    def ecef(self) -> tuple[np.ndarray, np.ndarray]:
        """Position (ft) and velocity relative to the earth (ft/s) in ECEF, now: two (3,) arrays."""

    def euler_rad(self) -> np.ndarray:
        """(roll, pitch, yaw) to its local north-east-down frame, now."""

    def parameters(self) -> dict: ...

    def close(self) -> None: ...


def track_minus_heading_rad(state) -> float:
    """The angle from a trimmed state's heading to its ground track (~alpha sin(phi) in a steep turn, plus
    sideslip)."""
    v_ned = earth.body_from_ned(state.phi, state.theta, state.psi).T @ np.array([state.u, state.v, state.w])
    return math.remainder(math.atan2(v_ned[1], v_ned[0]) - state.psi, 2 * math.pi)


class PrescribedTarget:
    """The pursuer's trimmed path flown `lead_rad` ahead (Appendix B: a steady rotation at the nominal turn
    rate), its attitude the trimmed pursuer's with the heading following the track."""

    name = "prescribed"

    def __init__(self, trim: Trim, range_ft: float):
        s = trim.state
        self.omega = trim.turn_rate_rad_s
        # the trimmed velocity's north-east components, and the circle's centre from the start point (flat:
        # what the design model uses)
        v_ned = earth.body_from_ned(s.phi, s.theta, s.psi).T @ np.array([s.u, s.v, s.w])
        speed = math.hypot(v_ned[0], v_ned[1])
        self.range_ft = range_ft
        self.sign = math.copysign(1.0, self.omega)
        if self.omega == 0.0:  # straight flight: the target range_ft ahead on the same track
            self.radius_ft, self.lead_rad = math.inf, 0.0
            self.track = (v_ned[0] / speed, v_ned[1] / speed, speed)  # north, east direction cosines, ground speed
            lead_s = range_ft / speed
        else:
            self.radius_ft = speed / abs(self.omega)
            if range_ft >= 2 * self.radius_ft:
                raise ConfigError(f"a range of {range_ft:g} ft does not fit on a turn of radius {self.radius_ft:.0f} ft")
            self.lead_rad = 2 * math.asin(range_ft / (2 * self.radius_ft))
            self.centre_ne = np.array([-v_ned[1], v_ned[0]]) / self.omega
            lead_s = self.lead_rad / abs(self.omega)
        self.h0 = s.altitude_ft
        self._speed = speed
        self._crab = -track_minus_heading_rad(s)  # heading minus track, held
        chi0 = s.psi - self._crab
        self._attitude = (s.phi, s.theta)
        self._start = self._integrate(np.array([s.latitude_rad, s.longitude_rad, chi0]), lead_s)
        self.reset()

    def _rate(self, lat: float, chi: float) -> tuple[float, float, float]:
        r_m, r_n = earth.radii_ft(lat)
        return (self._speed * math.cos(chi) / (r_m + self.h0),
                self._speed * math.sin(chi) / ((r_n + self.h0) * math.cos(lat)), self.omega)

    def _integrate(self, y: np.ndarray, t_s: float) -> np.ndarray:
        """(lat, lon, chi) after t_s along the path, by RK4 steps of at most STEP_S (scalar arithmetic: one
        target, every tick)."""
        n = max(1, math.ceil(t_s / STEP_S))
        h = t_s / n
        lat, lon, chi = (float(v) for v in y)
        for _ in range(n):
            a1, b1, c1 = self._rate(lat, chi)
            a2, b2, c2 = self._rate(lat + h / 2 * a1, chi + h / 2 * c1)
            a3, b3, c3 = self._rate(lat + h / 2 * a2, chi + h / 2 * c2)
            a4, b4, c4 = self._rate(lat + h * a3, chi + h * c3)
            lat, lon, chi = (lat + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4), lon + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4),
                             chi + h / 6 * (c1 + 2 * c2 + 2 * c3 + c4))
        return np.array([lat, lon, chi])

    def reset(self) -> None:
        self.t_s = 0.0
        self._y = self._start
        self._now = self._ecef()

    def advance(self, dt_s: float) -> None:
        self.t_s += dt_s
        self._y = self._integrate(self._y, dt_s)
        self._now = self._ecef()

    def ecef(self) -> tuple[np.ndarray, np.ndarray]:
        return self._now

    def _ecef(self) -> tuple[np.ndarray, np.ndarray]:
        lat, lon, chi = self._y
        north, east, _ = earth.ned_from_ecef(lat, lon)
        velocity = self._speed * (math.cos(chi) * north + math.sin(chi) * east)
        return earth.ecef_ft(lat, lon, self.h0), velocity

    def euler_rad(self) -> np.ndarray:
        return np.array([*self._attitude, self._y[2] + self._crab])

    def parameters(self) -> dict:
        return {"kind": self.name, "range_ft": self.range_ft, "lead_rad": self.lead_rad,
                "turn_radius_ft": self.radius_ft, "turn_rate_rad_s": self.omega}

    def close(self) -> None:
        """Nothing to release."""
