"""WGS-84 geodesy for the GNSS front-end: local ENU (via pymap3d) and UTM (Krüger series).

Geodetic coordinates are latitude/longitude in degrees and height above the ellipsoid in metres.
Local ENU is the tangent frame at an origin (x east, y north, z up, metres). UTM is the Transverse
Mercator projection on 6° zones (scale 0.9996 on the central meridian, false easting 500 km,
false northing 10 000 km south of the equator), computed with the 6th-order Krüger series as
given by Karney (2011, "Transverse Mercator with an accuracy of a few nanometers", eqs. 7-36),
accurate to well below a millimetre within a zone. All functions accept scalars or arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymap3d
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563
UTM_K0 = 0.9996
UTM_FALSE_EASTING_M = 500000.0
UTM_FALSE_NORTHING_SOUTH_M = 10000000.0

_E2 = WGS84_F * (2.0 - WGS84_F)
_E = math.sqrt(_E2)
_N = WGS84_F / (2.0 - WGS84_F)
_RECTIFYING_A_M = WGS84_A_M / (1.0 + _N) * (1.0 + _N**2 / 4.0 + _N**4 / 64.0 + _N**6 / 256.0)
_ALPHA = np.array(
    [
        _N / 2 - 2 * _N**2 / 3 + 5 * _N**3 / 16 + 41 * _N**4 / 180 - 127 * _N**5 / 288
        + 7891 * _N**6 / 37800,
        13 * _N**2 / 48 - 3 * _N**3 / 5 + 557 * _N**4 / 1440 + 281 * _N**5 / 630
        - 1983433 * _N**6 / 1935360,
        61 * _N**3 / 240 - 103 * _N**4 / 140 + 15061 * _N**5 / 26880 + 167603 * _N**6 / 181440,
        49561 * _N**4 / 161280 - 179 * _N**5 / 168 + 6601661 * _N**6 / 7257600,
        34729 * _N**5 / 80640 - 3418889 * _N**6 / 1995840,
        212378941 * _N**6 / 319334400,
    ]
)  # fmt: skip
_BETA = np.array(
    [
        _N / 2 - 2 * _N**2 / 3 + 37 * _N**3 / 96 - _N**4 / 360 - 81 * _N**5 / 512
        + 96199 * _N**6 / 604800,
        _N**2 / 48 + _N**3 / 15 - 437 * _N**4 / 1440 + 46 * _N**5 / 105
        - 1118711 * _N**6 / 3870720,
        17 * _N**3 / 480 - 37 * _N**4 / 840 - 209 * _N**5 / 4480 + 5569 * _N**6 / 90720,
        4397 * _N**4 / 161280 - 11 * _N**5 / 504 - 830251 * _N**6 / 7257600,
        4583 * _N**5 / 161280 - 108847 * _N**6 / 3991680,
        20648693 * _N**6 / 638668800,
    ]
)  # fmt: skip
_J2 = 2.0 * np.arange(1, 7, dtype=np.float64)


@dataclass(frozen=True)
class UtmZone:
    """A UTM zone: number 1-60 and hemisphere (``north`` true for northings from the equator)."""

    number: int
    north: bool

    @property
    def central_meridian_deg(self) -> float:
        """Longitude of the zone's central meridian, degrees."""
        return 6.0 * self.number - 183.0

    def __str__(self) -> str:
        return f"{self.number}{'N' if self.north else 'S'}"


def utm_zone_of(latitude_deg: float, longitude_deg: float) -> UtmZone:
    """The standard UTM zone of a point, with the Norway (32V) and Svalbard (31X-37X) exceptions.

    Raises:
        ValueError: latitude outside the UTM band [-80°, 84°] or a non-finite input.
    """
    if not (np.isfinite(latitude_deg) and np.isfinite(longitude_deg)):
        raise ValueError(f"non-finite position ({latitude_deg}, {longitude_deg})")
    if not -80.0 <= latitude_deg <= 84.0:
        raise ValueError(f"latitude {latitude_deg}° is outside the UTM band [-80°, 84°]")
    lon = (longitude_deg + 180.0) % 360.0 - 180.0
    number = int((lon + 180.0) // 6.0) % 60 + 1
    if 56.0 <= latitude_deg < 64.0 and 3.0 <= lon < 12.0:
        number = 32
    if latitude_deg >= 72.0 and 0.0 <= lon < 42.0:
        number = 31 if lon < 9.0 else 33 if lon < 21.0 else 35 if lon < 33.0 else 37
    return UtmZone(number, latitude_deg >= 0.0)


def _conformal_tau(tau: Array) -> Array:
    sigma = np.sinh(_E * np.arctanh(_E * tau / np.hypot(1.0, tau)))
    return np.asarray(tau * np.hypot(1.0, sigma) - sigma * np.hypot(1.0, tau))


def utm_from_geodetic(
    latitude_deg: ArrayLike, longitude_deg: ArrayLike, zone: UtmZone
) -> tuple[Array, Array, Array]:
    """Easting, northing (m) in ``zone`` and meridian convergence (rad) of geodetic points.

    The convergence ``γ`` is the angle by which true north is turned counter-clockwise from grid
    north (positive east of the central meridian in the northern hemisphere): an ENU yaw (from
    true east, counter-clockwise) becomes a UTM grid yaw by adding ``γ``.
    """
    phi = np.radians(np.asarray(latitude_deg, dtype=np.float64))
    lam = np.radians(np.asarray(longitude_deg, dtype=np.float64) - zone.central_meridian_deg)
    lam = (lam + np.pi) % (2.0 * np.pi) - np.pi
    tau_p = _conformal_tau(np.tan(phi))
    xi_p = np.arctan2(tau_p, np.cos(lam))
    eta_p = np.arcsinh(np.sin(lam) / np.hypot(tau_p, np.cos(lam)))
    arg_xi = _J2[:, None] * np.atleast_1d(xi_p)[None, :]
    arg_eta = _J2[:, None] * np.atleast_1d(eta_p)[None, :]
    a = _ALPHA[:, None]
    xi = np.atleast_1d(xi_p) + np.sum(a * np.sin(arg_xi) * np.cosh(arg_eta), axis=0)
    eta = np.atleast_1d(eta_p) + np.sum(a * np.cos(arg_xi) * np.sinh(arg_eta), axis=0)
    p = 1.0 + np.sum(_J2[:, None] * a * np.cos(arg_xi) * np.cosh(arg_eta), axis=0)
    q = np.sum(_J2[:, None] * a * np.sin(arg_xi) * np.sinh(arg_eta), axis=0)
    gamma = np.arctan(np.atleast_1d(tau_p) / np.hypot(1.0, tau_p) * np.tan(lam)) + np.arctan2(q, p)
    easting = UTM_FALSE_EASTING_M + UTM_K0 * _RECTIFYING_A_M * eta
    northing = UTM_K0 * _RECTIFYING_A_M * xi
    if not zone.north:
        northing = northing + UTM_FALSE_NORTHING_SOUTH_M
    shape = np.shape(phi)
    return easting.reshape(shape), northing.reshape(shape), gamma.reshape(shape)


def geodetic_from_utm(
    easting_m: ArrayLike, northing_m: ArrayLike, zone: UtmZone
) -> tuple[Array, Array]:
    """Latitude and longitude (degrees) of UTM coordinates in ``zone``."""
    east = np.atleast_1d(np.asarray(easting_m, dtype=np.float64))
    north = np.atleast_1d(np.asarray(northing_m, dtype=np.float64))
    if not zone.north:
        north = north - UTM_FALSE_NORTHING_SOUTH_M
    xi = north / (UTM_K0 * _RECTIFYING_A_M)
    eta = (east - UTM_FALSE_EASTING_M) / (UTM_K0 * _RECTIFYING_A_M)
    arg_xi = _J2[:, None] * xi[None, :]
    arg_eta = _J2[:, None] * eta[None, :]
    b = _BETA[:, None]
    xi_p = xi - np.sum(b * np.sin(arg_xi) * np.cosh(arg_eta), axis=0)
    eta_p = eta - np.sum(b * np.cos(arg_xi) * np.sinh(arg_eta), axis=0)
    tau_p = np.sin(xi_p) / np.hypot(np.sinh(eta_p), np.cos(xi_p))
    lam = np.arctan2(np.sinh(eta_p), np.cos(xi_p))
    # Newton's method for tau = tan(phi) from the conformal tau' (Karney 2011, eqs. 19-21).
    tau = tau_p.copy()
    for _ in range(5):
        tau_i = _conformal_tau(tau)
        tau = tau + (tau_p - tau_i) / np.hypot(1.0, tau_i) * (1.0 + (1.0 - _E2) * tau**2) / (
            (1.0 - _E2) * np.hypot(1.0, tau)
        )
    lat = np.degrees(np.arctan(tau))
    lon = np.degrees(lam) + zone.central_meridian_deg
    lon = (lon + 180.0) % 360.0 - 180.0
    shape = np.shape(np.asarray(easting_m))
    return lat.reshape(shape), lon.reshape(shape)


def enu_from_geodetic(
    latitude_deg: ArrayLike,
    longitude_deg: ArrayLike,
    altitude_m: ArrayLike,
    origin: tuple[float, float, float],
) -> tuple[Array, Array, Array]:
    """East, north, up (m) in the local tangent frame at ``origin`` (lat°, lon°, h m)."""
    e, n, u = pymap3d.geodetic2enu(
        np.asarray(latitude_deg, dtype=np.float64),
        np.asarray(longitude_deg, dtype=np.float64),
        np.asarray(altitude_m, dtype=np.float64),
        *origin,
    )
    return np.asarray(e, np.float64), np.asarray(n, np.float64), np.asarray(u, np.float64)


def geodetic_from_enu(
    east_m: ArrayLike, north_m: ArrayLike, up_m: ArrayLike, origin: tuple[float, float, float]
) -> tuple[Array, Array, Array]:
    """Latitude (°), longitude (°) and height (m) of local ENU points of the frame at ``origin``."""
    lat, lon, alt = pymap3d.enu2geodetic(
        np.asarray(east_m, dtype=np.float64),
        np.asarray(north_m, dtype=np.float64),
        np.asarray(up_m, dtype=np.float64),
        *origin,
    )
    return np.asarray(lat, np.float64), np.asarray(lon, np.float64), np.asarray(alt, np.float64)


class LocalTangentFrame:
    """The ENU frame at one origin, for fast conversions of single points (hot loops).

    The forward map (geodetic → ECEF, closed form → rotation into ENU) is exact and agrees with
    :func:`enu_from_geodetic` to nanometres; it exists because a scalar pymap3d call costs ~20 µs.
    """

    def __init__(self, origin: tuple[float, float, float]) -> None:
        self.origin = origin
        lat, lon = math.radians(origin[0]), math.radians(origin[1])
        sp, cp, sl, cl = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
        self.R_enu_ecef = np.array(
            [[-sl, cl, 0.0], [-sp * cl, -sp * sl, cp], [cp * cl, cp * sl, sp]]
        )
        self.origin_ecef = _ecef(*origin)

    def enu_of(self, latitude_deg: float, longitude_deg: float, altitude_m: float) -> Array:
        """(3,) east, north, up of one point, metres."""
        return np.asarray(
            self.R_enu_ecef @ (_ecef(latitude_deg, longitude_deg, altitude_m) - self.origin_ecef),
            dtype=np.float64,
        )


def _ecef(latitude_deg: float, longitude_deg: float, altitude_m: float) -> Array:
    lat, lon = math.radians(latitude_deg), math.radians(longitude_deg)
    sp, cp = math.sin(lat), math.cos(lat)
    n = WGS84_A_M / math.sqrt(1.0 - _E2 * sp * sp)
    return np.array(
        [
            (n + altitude_m) * cp * math.cos(lon),
            (n + altitude_m) * cp * math.sin(lon),
            (n * (1.0 - _E2) + altitude_m) * sp,
        ]
    )


def ecef_from_geodetic(
    latitude_deg: ArrayLike, longitude_deg: ArrayLike, altitude_m: ArrayLike
) -> Array:
    """Earth-centred, Earth-fixed coordinates (…, 3), metres."""
    x, y, z = pymap3d.geodetic2ecef(
        np.asarray(latitude_deg, dtype=np.float64),
        np.asarray(longitude_deg, dtype=np.float64),
        np.asarray(altitude_m, dtype=np.float64),
    )
    return np.stack([np.asarray(x), np.asarray(y), np.asarray(z)], axis=-1).astype(np.float64)
