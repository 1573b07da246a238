"""The target's motion: the same for every replica, given in ECEF so the pursuit geometry is exact.

`PrescribedTarget` is seed 000 Appendix B's target: "the target flies a constant circular path", at the
nominal rotation rate of both aircraft, its orientation differing from the nominal pursuer's "only in
(earth-based) heading". Here it flies the pursuer's trimmed turn itself, `lead_rad` ahead on the same
circle, so that its range is `range_ft` (chord = 2 R sin(lead / 2), R = V / |Omega|) and an undisturbed
pursuer holding trim keeps it fixed in its sight.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from ...errors import ConfigError
from . import earth
from .trim import Trim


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


class PrescribedTarget:
    """The pursuer's trimmed circle flown `lead_rad` ahead (Appendix B: a steady rotation at the nominal
    turn rate): in the tangent plane at the pursuer's start, north-east position
    c + Rz(Omega t + s lead) (0 - c), c the circle's centre, s the turn's sign, at the trim altitude;
    north-east offsets map to latitude and longitude by the ellipsoid's radii at that altitude."""

    name = "prescribed"

    def __init__(self, trim: Trim, range_ft: float):
        s = trim.state
        self.omega = trim.turn_rate_rad_s
        # the trimmed velocity's north-east components, and the circle's centre from the start point
        v_ned = earth.body_from_ned(s.phi, s.theta, s.psi).T @ np.array([s.u, s.v, s.w])
        speed = math.hypot(v_ned[0], v_ned[1])
        self.range_ft = range_ft
        self.sign = math.copysign(1.0, self.omega)
        if self.omega == 0.0:  # straight flight: the target range_ft ahead on the same track
            self.radius_ft, self.lead_rad = math.inf, 0.0
            self._track = (v_ned[0] / speed, v_ned[1] / speed, speed)
        else:
            self.radius_ft = speed / abs(self.omega)
            if range_ft >= 2 * self.radius_ft:
                raise ConfigError(f"a range of {range_ft:g} ft does not fit on a turn of radius {self.radius_ft:.0f} ft")
            self.lead_rad = 2 * math.asin(range_ft / (2 * self.radius_ft))
            self.centre_ne = np.array([-v_ned[1], v_ned[0]]) / self.omega
        self.lat0, self.lon0, self.h0 = s.latitude_rad, s.longitude_rad, s.altitude_ft
        r_m, r_n = earth.radii_ft(self.lat0)
        self._per_ft = (1.0 / (r_m + self.h0), 1.0 / ((r_n + self.h0) * math.cos(self.lat0)))
        self._attitude = (s.phi, s.theta, s.psi + self.sign * self.lead_rad)
        self.reset()

    def reset(self) -> None:
        self.t_s = 0.0
        self._now = self._ecef()

    def advance(self, dt_s: float) -> None:
        self.t_s += dt_s
        self._now = self._ecef()

    def ecef(self) -> tuple[np.ndarray, np.ndarray]:
        return self._now

    def _ecef(self) -> tuple[np.ndarray, np.ndarray]:
        """The circle's point and velocity now (scalar arithmetic: one target, every tick)."""
        if self.omega == 0.0:
            dn, de, speed = self._track
            along = self.range_ft + speed * self.t_s
            north, east, north_rate, east_rate = dn * along, de * along, dn * speed, de * speed
        else:
            a = self.omega * self.t_s + self.sign * self.lead_rad
            ca, sa = math.cos(a), math.sin(a)
            cn, ce = self.centre_ne
            on, oe = -(ca * cn - sa * ce), -(sa * cn + ca * ce)  # Rz(a) (0 - c): the offset from the centre
            north, east, north_rate, east_rate = cn + on, ce + oe, -self.omega * oe, self.omega * on
        lat = self.lat0 + north * self._per_ft[0]
        lon = self.lon0 + east * self._per_ft[1]
        lat_rate, lon_rate = north_rate * self._per_ft[0], east_rate * self._per_ft[1]
        sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
        w = math.sqrt(1.0 - earth.E2 * sl * sl)
        r_n = earth.A_FT / w
        r_m = r_n * (1.0 - earth.E2) / (w * w)
        h = self.h0
        position = np.array([(r_n + h) * cl * co, (r_n + h) * cl * so, (r_n * (1.0 - earth.E2) + h) * sl])
        vn, ve = (r_m + h) * lat_rate, (r_n + h) * cl * lon_rate  # north and east speeds
        velocity = np.array([-sl * co * vn - so * ve, -sl * so * vn + co * ve, cl * vn])
        return position, velocity

    def euler_rad(self) -> np.ndarray:
        roll, pitch, yaw = self._attitude
        return np.array([roll, pitch, yaw + self.omega * self.t_s])

    def parameters(self) -> dict:
        return {"kind": self.name, "range_ft": self.range_ft, "lead_rad": self.lead_rad,
                "turn_radius_ft": self.radius_ft, "turn_rate_rad_s": self.omega}

    def close(self) -> None:
        """Nothing to release."""
