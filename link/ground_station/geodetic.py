"""Where the simulated vehicle is on Earth: the world frame's ENU metres <-> WGS-84 geodetic.

The simulation's world frame is local East-North-Up about a geodetic origin (the scenario's
[home], --home). Exact (no flat-Earth approximation): ENU -> ECEF by the origin's rotation, ECEF
-> geodetic by Heikkinen's closed form (J. Zhu, "Conversion of Earth-centered Earth-fixed
coordinates to geodetic coordinates", IEEE Trans. AES 30(3), 1994), sub-millimetre everywhere
a quadrotor flies. Angles in degrees, heights above the WGS-84 ellipsoid in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

WGS84_A_M = 6_378_137.0
"""Semi-major axis [m]."""
WGS84_F = 1.0 / 298.257223563
"""Flattening."""
WGS84_B_M = WGS84_A_M * (1.0 - WGS84_F)
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)
"""First eccentricity squared."""


@dataclass(frozen=True)
class Geodetic:
    """A WGS-84 point: latitude and longitude [deg], height above the ellipsoid [m]."""

    lat_deg: float
    lon_deg: float
    alt_m: float


def geodetic_to_ecef(point: Geodetic) -> tuple[float, float, float]:
    """ECEF x, y, z [m] of a geodetic point."""
    lat, lon = math.radians(point.lat_deg), math.radians(point.lon_deg)
    n = WGS84_A_M / math.sqrt(1.0 - WGS84_E2 * math.sin(lat) ** 2)
    r = (n + point.alt_m) * math.cos(lat)
    return (
        r * math.cos(lon),
        r * math.sin(lon),
        (n * (1.0 - WGS84_E2) + point.alt_m) * math.sin(lat),
    )


def ecef_to_geodetic(x_m: float, y_m: float, z_m: float) -> Geodetic:
    """The geodetic point of ECEF x, y, z [m] (Heikkinen's closed form; not at the centre)."""
    a, b, e2 = WGS84_A_M, WGS84_B_M, WGS84_E2
    ep2 = (a * a - b * b) / (b * b)
    p = math.hypot(x_m, y_m)
    f = 54.0 * b * b * z_m * z_m
    g = p * p + (1.0 - e2) * z_m * z_m - e2 * (a * a - b * b)
    c = e2 * e2 * f * p * p / (g**3)
    s = math.cbrt(1.0 + c + math.sqrt(c * c + 2.0 * c))
    k = s + 1.0 + 1.0 / s
    big_p = f / (3.0 * k * k * g * g)
    q = math.sqrt(1.0 + 2.0 * e2 * e2 * big_p)
    r0 = -big_p * e2 * p / (1.0 + q) + math.sqrt(
        max(
            0.5 * a * a * (1.0 + 1.0 / q)
            - big_p * (1.0 - e2) * z_m * z_m / (q * (1.0 + q))
            - 0.5 * big_p * p * p,
            0.0,
        )
    )
    u = math.hypot(p - e2 * r0, z_m)
    v = math.sqrt((p - e2 * r0) ** 2 + (1.0 - e2) * z_m * z_m)
    z0 = b * b * z_m / (a * v)
    return Geodetic(
        math.degrees(math.atan2(z_m + ep2 * z0, p)),
        math.degrees(math.atan2(y_m, x_m)),
        u * (1.0 - b * b / (a * v)),
    )


def enu_to_geodetic(east_m: float, north_m: float, up_m: float, origin: Geodetic) -> Geodetic:
    """The geodetic point at (east, north, up) [m] of the local frame about `origin`."""
    lat, lon = math.radians(origin.lat_deg), math.radians(origin.lon_deg)
    sin_lat, cos_lat, sin_lon, cos_lon = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    x0, y0, z0 = geodetic_to_ecef(origin)
    t = cos_lat * up_m - sin_lat * north_m
    return ecef_to_geodetic(
        x0 + cos_lon * t - sin_lon * east_m,
        y0 + sin_lon * t + cos_lon * east_m,
        z0 + sin_lat * up_m + cos_lat * north_m,
    )


def geodetic_to_enu(point: Geodetic, origin: Geodetic) -> tuple[float, float, float]:
    """(east, north, up) [m] of `point` in the local frame about `origin`."""
    lat, lon = math.radians(origin.lat_deg), math.radians(origin.lon_deg)
    sin_lat, cos_lat, sin_lon, cos_lon = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    x, y, z = geodetic_to_ecef(point)
    x0, y0, z0 = geodetic_to_ecef(origin)
    dx, dy, dz = x - x0, y - y0, z - z0
    t = cos_lon * dx + sin_lon * dy
    return (
        -sin_lon * dx + cos_lon * dy,
        -sin_lat * t + cos_lat * dz,
        cos_lat * t + sin_lat * dz,
    )
