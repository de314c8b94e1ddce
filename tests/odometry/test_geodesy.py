"""Geodesy: ENU round trips anywhere on Earth, and UTM against published and computed truths."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from vinenav.odometry.geodesy import (
    UTM_K0,
    WGS84_A_M,
    WGS84_F,
    LocalTangentFrame,
    UtmZone,
    ecef_from_geodetic,
    enu_from_geodetic,
    geodetic_from_enu,
    geodetic_from_utm,
    utm_from_geodetic,
    utm_zone_of,
)

latitudes = st.floats(-89.99, 89.99)
longitudes = st.floats(-180.0, 180.0)
heights = st.floats(-500.0, 9000.0)
offsets = st.floats(-20000.0, 20000.0)


@settings(max_examples=300, deadline=None)
@given(latitudes, longitudes, heights, offsets, offsets, st.floats(-300.0, 300.0))
def test_enu_round_trip_is_below_a_millimetre_anywhere(lat0, lon0, h0, east, north, up):
    origin = (lat0, lon0, h0)
    lat, lon, h = geodetic_from_enu(east, north, up, origin)
    back = np.array(enu_from_geodetic(lat, lon, h, origin), dtype=float)
    assert np.linalg.norm(back - [east, north, up]) < 1e-3
    # and the geodetic point survives the other way round (distance measured in ECEF)
    e, n, u = enu_from_geodetic(lat, lon, h, origin)
    again = geodetic_from_enu(e, n, u, origin)
    gap = ecef_from_geodetic(*again) - ecef_from_geodetic(lat, lon, h)
    assert np.linalg.norm(gap) < 1e-3


@settings(max_examples=200, deadline=None)
@given(latitudes, longitudes, heights, offsets, offsets, st.floats(-300.0, 300.0))
def test_fast_local_frame_agrees_with_pymap3d(lat0, lon0, h0, east, north, up):
    origin = (lat0, lon0, h0)
    lat, lon, h = geodetic_from_enu(east, north, up, origin)
    fast = LocalTangentFrame(origin).enu_of(float(lat), float(lon), float(h))
    assert np.linalg.norm(fast - np.array(enu_from_geodetic(lat, lon, h, origin))) < 1e-6


def test_cn_tower_is_at_its_published_utm_coordinates():
    # Wikipedia's UTM example: 43°38′33.24″N 79°23′13.7″W is zone 17, 630084 m E, 4833438 m N.
    lat, lon = 43 + 38 / 60 + 33.24 / 3600, -(79 + 23 / 60 + 13.7 / 3600)
    zone = utm_zone_of(lat, lon)
    assert (zone.number, zone.north) == (17, True)
    e, n, _ = utm_from_geodetic(lat, lon, zone)
    assert float(e) == pytest.approx(630084, abs=0.5)
    assert float(n) == pytest.approx(4833438, abs=1.0)


@pytest.mark.parametrize("lat", [-79.5, -45.0, -10.0, 0.0, 1.0, 37.9, 60.0, 83.5])
def test_central_meridian_northing_is_the_scaled_meridian_arc(lat):
    e2 = WGS84_F * (2 - WGS84_F)
    arc = quad(
        lambda p: WGS84_A_M * (1 - e2) / (1 - e2 * math.sin(p) ** 2) ** 1.5,
        0.0,
        math.radians(lat),
        epsabs=1e-9,
        limit=200,
    )[0]
    zone = UtmZone(31, lat >= 0)
    e, n, gamma = utm_from_geodetic(lat, zone.central_meridian_deg, zone)
    false_northing = 0.0 if zone.north else 1e7
    assert float(e) == pytest.approx(500000.0, abs=1e-9)
    assert float(n) - false_northing == pytest.approx(UTM_K0 * arc, abs=1e-6)
    assert float(gamma) == pytest.approx(0.0, abs=1e-15)


@settings(max_examples=300, deadline=None)
@given(st.floats(-80.0, 84.0), st.floats(-3.5, 3.5), st.integers(1, 60))
def test_utm_inverse_recovers_the_point(lat, dlon, number):
    zone = UtmZone(number, lat >= 0)
    lon = zone.central_meridian_deg + dlon
    e, n, _ = utm_from_geodetic(lat, lon, zone)
    lat2, lon2 = geodetic_from_utm(e, n, zone)
    gap = ecef_from_geodetic(float(lat2), float(lon2), 0.0) - ecef_from_geodetic(lat, lon, 0.0)
    assert np.linalg.norm(gap) < 1e-6


def test_vectorised_calls_match_scalar_ones():
    lats, lons = np.array([10.0, 40.0, -33.0]), np.array([2.0, 4.5, 1.0])
    zone = UtmZone(31, True)
    e, n, g = utm_from_geodetic(lats, lons, zone)
    assert e.shape == n.shape == g.shape == (3,)
    for i in range(3):
        assert utm_from_geodetic(lats[i], lons[i], zone)[0] == pytest.approx(e[i], abs=1e-9)


@pytest.mark.parametrize(("lat", "lon"), [(43.6, -78.0), (38.0, 23.9), (-33.9, 151.2)])
def test_meridian_convergence_turns_true_north_into_grid_north(lat, lon):
    zone = utm_zone_of(lat, lon)
    e0, n0, gamma = utm_from_geodetic(lat, lon, zone)
    la, lo, _ = geodetic_from_enu(0.0, 1.0, 0.0, (lat, lon, 0.0))  # one metre true north
    e1, n1, _ = utm_from_geodetic(la, lo, zone)
    grid_yaw_of_north = math.atan2(float(n1 - n0), float(e1 - e0))
    assert grid_yaw_of_north == pytest.approx(math.pi / 2 + float(gamma), abs=1e-6)


def test_zone_exceptions_and_limits():
    assert utm_zone_of(60.39, 5.32).number == 32  # Bergen (Norway exception)
    assert utm_zone_of(78.2, 15.6).number == 33  # Longyearbyen (Svalbard exception)
    assert utm_zone_of(38.0, 23.9) == UtmZone(34, True)
    assert utm_zone_of(-33.9, 151.2) == UtmZone(56, False)
    assert utm_zone_of(0.0, 180.0).number == 1
    with pytest.raises(ValueError, match="UTM band"):
        utm_zone_of(85.0, 0.0)
    with pytest.raises(ValueError, match="non-finite"):
        utm_zone_of(math.nan, 0.0)
