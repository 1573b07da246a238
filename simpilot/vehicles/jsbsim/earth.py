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


def _elementary_columns() -> np.ndarray:
    """Where the entries of `body_from_ecef`'s five elementary rotations are found among its 22 columns
    [0, 1, cos a, sin a, -cos a, -sin a], each of the last four over a = (lat, lon, roll, pitch, yaw); (45,).
    R_k(a), about axis k: R_k[k, k] = 1, R_k[i, i] = R_k[j, j] = cos a, R_k[i, j] = -R_k[j, i] = sin a with
    (i, j) = (k + 1, k + 2) mod 3; R_2(-lat - pi/2) has cos -> -sin lat, sin -> -cos lat."""
    cos, sin, minus_cos, minus_sin = 2, 7, 12, 17
    columns = []
    for k, angle, turned in ((0, 2, False), (1, 3, False), (2, 4, False), (1, 0, True), (2, 1, False)):
        c, s, minus_s = ((minus_sin + angle, minus_cos + angle, cos + angle) if turned
                         else (cos + angle, sin + angle, minus_sin + angle))
        i, j = (k + 1) % 3, (k + 2) % 3
        m = np.zeros((3, 3), dtype=int)
        m[k, k], m[i, i], m[j, j], m[i, j], m[j, i] = 1, c, c, s, minus_s
        columns.append(m.ravel())
    return np.concatenate(columns)


_ELEMENTARY = _elementary_columns()


def body_from_ecef(angles_rad: np.ndarray) -> np.ndarray:
    """body_from_ned(roll, pitch, yaw) @ ned_from_ecef(lat, lon) for rows (lat, lon, roll, pitch, yaw) of
    `angles_rad` (n, 5), as the product of elementary rotations (one sine and one cosine per angle)

        C_be = R_1(roll) R_2(pitch) R_3(yaw) R_2(-lat - pi/2) R_3(lon);   (n, 3, 3)."""
    n = angles_rad.shape[0]
    values = np.zeros((n, 22))
    values[:, 1] = 1.0
    np.cos(angles_rad, out=values[:, 2:7])
    np.sin(angles_rad, out=values[:, 7:12])
    np.negative(values[:, 2:12], out=values[:, 12:22])
    r = values.take(_ELEMENTARY, axis=1).reshape(n, 5, 3, 3)
    return r[:, 0] @ r[:, 1] @ r[:, 2] @ r[:, 3] @ r[:, 4]
