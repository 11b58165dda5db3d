"""The world frame's ENU metres <-> WGS-84 geodetic, against pymap3d (an independent
implementation) over origins from pole to pole and offsets up to the 10 km a scenario allows."""

import math

import pymap3d
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadcosim.link.ground_station.geodetic import (
    Geodetic,
    ecef_to_geodetic,
    enu_to_geodetic,
    geodetic_to_ecef,
    geodetic_to_enu,
)

M_PER_DEG = 111_320.0
"""Metres of one degree of latitude, roughly: turns a latitude difference into a distance."""
TOLERANCE_M = 1e-6
"""A micrometre: far below the millimetre and 1e-7 degree (1.1 cm) the messages carry, far above
the double-precision rounding of either implementation (~1e-9 m at Earth's radius)."""

origins = st.builds(
    Geodetic,
    st.floats(-89.9, 89.9),
    st.floats(-180.0, 180.0),
    st.floats(-500.0, 9000.0),
)
offsets_m = st.floats(-1e4, 1e4)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(origins, offsets_m, offsets_m, offsets_m)
def test_enu_to_geodetic_matches_pymap3d(origin, east_m, north_m, up_m):
    ours = enu_to_geodetic(east_m, north_m, up_m, origin)
    lat, lon, alt = pymap3d.enu2geodetic(
        east_m, north_m, up_m, origin.lat_deg, origin.lon_deg, origin.alt_m
    )
    assert abs(ours.lat_deg - lat) * M_PER_DEG < TOLERANCE_M
    east_of_lon = abs(math.remainder(ours.lon_deg - lon, 360.0)) * M_PER_DEG
    assert east_of_lon * math.cos(math.radians(lat)) < TOLERANCE_M
    assert abs(ours.alt_m - alt) < TOLERANCE_M
    back = geodetic_to_enu(ours, origin)
    assert max(abs(a - b) for a, b in zip(back, (east_m, north_m, up_m), strict=True)) < TOLERANCE_M


def test_published_vectors():
    """WGS-84's defining values (NIMA TR8350.2): 0 N 0 E on the ellipsoid is (a, 0, 0), the north
    pole (0, 0, b) with b = 6356752.314245 m; and back from pymap3d's ECEF of PX4's home."""
    assert geodetic_to_ecef(Geodetic(0.0, 0.0, 0.0)) == pytest.approx((6378137.0, 0.0, 0.0))
    pole = geodetic_to_ecef(Geodetic(90.0, 0.0, 0.0))
    assert pole == pytest.approx((0.0, 0.0, 6356752.314245), abs=1e-6)
    x, y, z = pymap3d.geodetic2ecef(47.397742, 8.545594, 488.0)
    back = ecef_to_geodetic(x, y, z)
    assert back.lat_deg == pytest.approx(47.397742, abs=1e-11)
    assert back.alt_m == pytest.approx(488.0, abs=1e-6)


def test_a_swapped_axis_is_caught():
    """Negative control: east and north exchanged moves the point by metres, not micrometres."""
    origin = Geodetic(47.397742, 8.545594, 488.0)
    ours = enu_to_geodetic(5.0, 1.0, 0.0, origin)
    lat, _, _ = pymap3d.enu2geodetic(1.0, 5.0, 0.0, 47.397742, 8.545594, 488.0)
    assert abs(ours.lat_deg - lat) * M_PER_DEG > 1.0
