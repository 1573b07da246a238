"""Positions and frames on JSBSim's earth (WGS84): geodetic <-> ECEF, local north-east-down frames.

JSBSim integrates on a round, rotating earth; the pursuit's geometry is formed in ECEF so that two
aircraft 800 ft apart see each other exactly, wherever on the circle they are (over a 5,000 ft turn
radius a flat-earth frame would misplace the target by ~2 ft vertically, 0.15 deg at 800 ft).
"""

from __future__ import annotations

import math

import numpy as np

FT_PER_M = 1.0 / 0.3048
#: WGS84 semi-major axis (ft) and first eccentricity squared
A_FT = 6378137.0 * FT_PER_M
E2 = 6.69437999014e-3


def ecef_ft(lat_rad, lon_rad, h_ft) -> np.ndarray:
    """ECEF position (ft) of geodetic latitude, longitude and height above the ellipsoid; (..., 3)."""
    lat, lon, h = np.asarray(lat_rad, float), np.asarray(lon_rad, float), np.asarray(h_ft, float)
    n = A_FT / np.sqrt(1.0 - E2 * np.sin(lat) ** 2)
    return np.stack([(n + h) * np.cos(lat) * np.cos(lon), (n + h) * np.cos(lat) * np.sin(lon),
                     (n * (1.0 - E2) + h) * np.sin(lat)], axis=-1)


def ned_from_ecef(lat_rad, lon_rad) -> np.ndarray:
    """The rotation taking ECEF components to the local north-east-down frame at (lat, lon); (..., 3, 3)."""
    lat, lon = np.asarray(lat_rad, float), np.asarray(lon_rad, float)
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    m = np.empty(lat.shape + (3, 3))
    m[..., 0, 0], m[..., 0, 1], m[..., 0, 2] = -sl * co, -sl * so, cl
    m[..., 1, 0], m[..., 1, 1], m[..., 1, 2] = -so, co, 0.0
    m[..., 2, 0], m[..., 2, 1], m[..., 2, 2] = -cl * co, -cl * so, -sl
    return m


def geodetic(position_ft: np.ndarray) -> tuple[float, float, float]:
    """(latitude rad, longitude rad, height above the WGS84 ellipsoid ft) of an ECEF position (ft): the
    inverse of `ecef_ft` by fixed-point iteration on the latitude (converges to 1e-15 rad)."""
    x, y, z = (float(c) for c in position_ft)
    lon = math.atan2(y, x)
    rho = math.hypot(x, y)
    lat = math.atan2(z, rho * (1.0 - E2))
    h = 0.0
    for _ in range(20):
        n = A_FT / math.sqrt(1.0 - E2 * math.sin(lat) ** 2)
        h = rho / math.cos(lat) - n
        new = math.atan2(z, rho * (1.0 - E2 * n / (n + h)))
        if abs(new - lat) < 1e-15:
            lat = new
            break
        lat = new
    return lat, lon, h


def radii_ft(lat_rad: float) -> tuple[float, float]:
    """Meridian and prime-vertical radii of curvature (ft) at a latitude: d(north) = R_M d(lat),
    d(east) = R_N cos(lat) d(lon) on the ellipsoid."""
    w2 = 1.0 - E2 * math.sin(lat_rad) ** 2
    r_n = A_FT / math.sqrt(w2)
    return r_n * (1.0 - E2) / w2, r_n


def body_from_ned(roll_rad, pitch_rad, yaw_rad) -> np.ndarray:
    """The 3-2-1 Euler rotation taking NED components to forward-right-down body axes; (..., 3, 3)."""
    f, t, p = (np.asarray(a, float) for a in (roll_rad, pitch_rad, yaw_rad))
    sf, cf, st, ct, sp, cp = np.sin(f), np.cos(f), np.sin(t), np.cos(t), np.sin(p), np.cos(p)
    m = np.empty(f.shape + (3, 3))
    m[..., 0, 0], m[..., 0, 1], m[..., 0, 2] = ct * cp, ct * sp, -st
    m[..., 1, 0], m[..., 1, 1], m[..., 1, 2] = sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct
    m[..., 2, 0], m[..., 2, 1], m[..., 2, 2] = cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct
    return m


def _factor_columns() -> np.ndarray:
    """Where `ecef_from_body`'s factors are found among the columns [0, 1, -1, cos a, sin a] of its table, a = (lat,
    lon, roll, pitch, yaw): the entries of [N' N'] (3 x 6, N = ned_from_ecef(lat, lon)), then those of [B1'; B2']
    (6 x 3), B = B1 + B2 = body_from_ned(roll, pitch, yaw) split into the first and second terms of its entries, each
    entry or term a product of three; (3, 36), factor by factor."""
    one, minus = 1, 2
    zero = (0, 0, 0)
    lat, lon, roll, pitch, yaw = range(5)
    cos, sin = [3 + k for k in range(5)], [8 + k for k in range(5)]
    n = [(minus, sin[lat], cos[lon]), (minus, sin[lat], sin[lon]), (one, one, cos[lat]),
         (minus, one, sin[lon]), (one, one, cos[lon]), zero,
         (minus, cos[lat], cos[lon]), (minus, cos[lat], sin[lon]), (minus, one, sin[lat])]
    b_first = [(one, cos[pitch], cos[yaw]), (one, cos[pitch], sin[yaw]), (minus, one, sin[pitch]),
               (sin[roll], sin[pitch], cos[yaw]), (sin[roll], sin[pitch], sin[yaw]), (one, sin[roll], cos[pitch]),
               (cos[roll], sin[pitch], cos[yaw]), (cos[roll], sin[pitch], sin[yaw]), (one, cos[roll], cos[pitch])]
    b_second = [zero, zero, zero, (minus, cos[roll], sin[yaw]), (one, cos[roll], cos[yaw]), zero,
                (one, sin[roll], sin[yaw]), (minus, sin[roll], cos[yaw]), zero]

    def transposed(m):
        return [m[3 * j + i] for i in range(3) for j in range(3)]
    n_t = transposed(n)
    n_twice = [n_t[3 * i + j] for i in range(3) for _ in range(2) for j in range(3)]
    return np.array(n_twice + transposed(b_first) + transposed(b_second)).T


_FACTORS = _factor_columns().ravel()
#: the table's constant columns (`trig_table`)
_CONSTANTS = np.array([0.0, 1.0, -1.0])


def trig_table(n: int) -> np.ndarray:
    """A table for `ecef_from_body` of n rows of angles: its constant columns set, (n, 13)."""
    table = np.empty((n, 13))
    table[:, :3] = _CONSTANTS
    return table


def ecef_from_body(angles_rad: np.ndarray, table: np.ndarray | None = None) -> np.ndarray:
    """(body_from_ned(roll, pitch, yaw) @ ned_from_ecef(lat, lon))' for rows (lat, lon, roll, pitch, yaw) of
    `angles_rad` (n, 5), so that row vectors of ECEF components times it are body components: both matrices'
    entries formed at once as products of the angles' sines and cosines (one of each per angle), as those
    functions form them, and C' = N' B' = [N' N'] [B1'; B2'] one product; (n, 3, 3). `table` (`trig_table(n)`)
    saves making one."""
    n = angles_rad.shape[0]
    if table is None:
        table = trig_table(n)
    np.cos(angles_rad, out=table[:, 3:8])
    np.sin(angles_rad, out=table[:, 8:13])
    f = table.take(_FACTORS, axis=1).reshape(n, 3, 36)
    p = f[:, 0] * f[:, 1] * f[:, 2]
    return p[:, :18].reshape(n, 3, 6) @ p[:, 18:].reshape(n, 6, 3)
