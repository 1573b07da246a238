"""The target's motion: the same for every replica, given in ECEF so the pursuit geometry is exact.

`PrescribedTarget` is seed 000 Appendix B's target: "the target flies a constant circular path", at the
nominal rotation rate of both aircraft, its orientation differing from the nominal pursuer's "only in
(earth-based) heading". Here it flies the pursuer's trimmed turn itself, `lead_rad` ahead on the same
path, so that its range is `range_ft` (chord = 2 R sin(lead / 2), R = V_h / |Omega|) and an undisturbed
pursuer holding trim keeps it fixed in its sight. The path is the trimmed turn's own kinematics on the
ellipsoid: ground speed V_h, track chi' = Omega relative to local north, height h0,

    lat' = V_h cos(chi) / (R_M(lat) + h0),   lon' = V_h sin(chi) / ((R_N(lat) + h0) cos(lat)),

integrated by RK4 at `STEP_S`; the target starts lead / |Omega| along it (straight flight: range / V_h).
The path depends on the tick alone: it is integrated ahead `BLOCK_S` at a time, state after state, each
block's earth transforms on arrays, and the path from the start is kept across resets (72 bytes a tick).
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
#: the path is integrated ahead in blocks of about this much flight (s)
BLOCK_S = 1.0


class Target(Protocol):
    name: str

    def reset(self) -> None: ...

    def advance(self, dt_s: float) -> None: ...

    def ecef(self) -> np.ndarray:
        """Position (ft) and velocity relative to the earth (ft/s) in ECEF, now: (6,)."""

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
        self._start = self._integrate((s.latitude_rad, s.longitude_rad, chi0), lead_s)
        self._from_start = False  # the path held is the one from the start
        self.reset()

    def _rate(self, lat: float, chi: float) -> tuple[float, float, float]:
        r_m, r_n = earth.radii_ft(lat)
        return (self._speed * math.cos(chi) / (r_m + self.h0),
                self._speed * math.sin(chi) / ((r_n + self.h0) * math.cos(lat)), self.omega)

    def _integrate(self, y, t_s: float) -> tuple[float, float, float]:
        """(lat, lon, chi) after t_s along the path from y, by RK4 steps of at most STEP_S (scalar arithmetic:
        one state after another)."""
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
        return lat, lon, chi

    def _new_path(self, y, step_s: float | None) -> None:
        """The path from state y (lat, lon, chi) at ticks of step_s (None: y alone, before a first step)."""
        self._step_s, self._k = step_s, 0
        self._block_ticks = 1 if step_s is None else max(1, round(BLOCK_S / step_s))
        self._blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._add_block(y)

    def _add_block(self, y) -> None:
        """The path's next block of ticks from state y: (lat, lon, chi), and the ECEF position (ft) and velocity
        V_h (cos(chi) north + sin(chi) east) (ft/s) side by side, north and east the local frame's axes in ECEF."""
        states = [tuple(y)]
        while len(states) < self._block_ticks:
            states.append(self._integrate(states[-1], self._step_s))
        states = np.array(states)
        lat, lon, chi = states.T
        ned = earth.ned_from_ecef(lat, lon)
        velocity = self._speed * (np.cos(chi)[:, None] * ned[:, 0] + np.sin(chi)[:, None] * ned[:, 1])
        self._blocks.append((states, np.hstack([earth.ecef_ft(lat, lon, self.h0), velocity])))

    def _at(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(lat, lon, chi) and the ECEF position and velocity at tick k of the path (its next block added when k
        needs it)."""
        b, i = divmod(k, self._block_ticks)
        if b == len(self._blocks):
            self._add_block(self._integrate(self._blocks[-1][0][-1], self._step_s))
        states, ecef = self._blocks[b]
        return states[i], ecef[i]

    def reset(self) -> None:
        """Back to the start, on the path from the start when one is kept (it is the same every run)."""
        self.t_s = 0.0
        if self._from_start:
            self._k = 0
        else:
            self._new_path(self._start, None)
            self._from_start = True
        self._now = self._at(0)

    def advance(self, dt_s: float) -> None:
        self.t_s += dt_s
        if dt_s != self._step_s:  # a path at this step from here: the first step, or a change of step
            from_start = self._from_start and self._k == 0
            self._new_path(self._now[0], dt_s)
            self._from_start = from_start
        self._k += 1
        self._now = self._at(self._k)

    def ecef(self) -> np.ndarray:
        return self._now[1]

    def euler_rad(self) -> np.ndarray:
        return np.array([*self._attitude, self._now[0][2] + self._crab])

    def parameters(self) -> dict:
        return {"kind": self.name, "range_ft": self.range_ft, "lead_rad": self.lead_rad,
                "turn_radius_ft": self.radius_ft, "turn_rate_rad_s": self.omega}

    def close(self) -> None:
        """Nothing to release."""
