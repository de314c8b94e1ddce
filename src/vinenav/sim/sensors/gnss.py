"""RTK GNSS rover whose solution degrades with the sky its antenna sees through the canopy.

A fixed synthetic constellation (azimuths uniform, ``sin(elevation)`` uniform above the mask) is
ray-cast from the antenna each epoch; the number of satellites in line of sight drives the state
machine:

- RTK **fix** (GGA quality 4) once at least ``fix_min_satellites`` have been visible for
  ``fix_reacquire_s`` without a break (ambiguity resolution); error white, σ = fix_sigma_m +
  fix_sigma_ppm · baseline;
- RTK **float** (quality 5) with at least ``float_min_satellites``; σ from ``float_sigma_max_m``
  (at the minimum) down to ``float_sigma_min_m`` (at the fix threshold);
- **single** (quality 1) with at least ``single_min_satellites``; σ = ``single_sigma_m``;
- **no fix** (quality 0, status -1) otherwise: latitude, longitude, altitude are NaN.

Float and single errors are first-order Gauss–Markov (time constant ``error_time_constant_s``),
restarting from zero at each new fix. Vertical σ = ``vertical_factor`` × horizontal. Reported
covariances (ENU, m², diagonal known) are the σ² of the current state.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np
import pymap3d
from numpy.typing import NDArray

from vinenav.recording import FRAMES
from vinenav.sim.bullet import pybullet
from vinenav.sim.scenario import Datum, Gnss
from vinenav.types import NavSatFixSample

Array = NDArray[np.float64]
RAY_LENGTH_M = 200.0
COV_TYPE_DIAGONAL_KNOWN = 2
STATUS_NO_FIX, STATUS_FIX, STATUS_GBAS_FIX = -1, 0, 2


class Solution(IntEnum):
    """GGA fix quality of each receiver state."""

    NO_FIX = 0
    SINGLE = 1
    RTK_FIX = 4
    RTK_FLOAT = 5


def constellation(spec: Gnss, rng: np.random.Generator) -> Array:
    """Unit ENU directions (K, 3) towards the satellites above the elevation mask."""
    azimuth = rng.uniform(0.0, 2.0 * math.pi, spec.satellites)
    sin_el = rng.uniform(math.sin(spec.elevation_mask_rad), 1.0, spec.satellites)
    cos_el = np.sqrt(1.0 - sin_el**2)
    return np.column_stack([cos_el * np.sin(azimuth), cos_el * np.cos(azimuth), sin_el])


def visible_satellites(client: int, antenna_xyz: Array, directions: Array) -> int:
    """How many of ``directions`` (K, 3) are in line of sight from ``antenna_xyz`` (map, m)."""
    starts = antenna_xyz + 0.01 * directions
    ends = antenna_xyz + RAY_LENGTH_M * directions
    hits = pybullet.rayTestBatch(starts.tolist(), ends.tolist(), physicsClientId=client)
    return sum(1 for hit in hits if hit[0] < 0)


class GnssReceiver:
    """The rover's state machine and errors; :meth:`sample` makes one NavSatFix epoch."""

    def __init__(self, spec: Gnss, datum: Datum, rng: np.random.Generator) -> None:
        self.spec = spec
        self.datum = datum
        self.rng = rng
        self.dt = 1.0 / spec.rate_hz
        self.good_since_s: float | None = None
        self.error_enu = np.zeros(3)

    def _sigma_h(self, solution: Solution, n_visible: int) -> float:
        spec = self.spec
        if solution is Solution.RTK_FIX:
            return spec.fix_sigma_m + 1e-6 * spec.fix_sigma_ppm * spec.baseline_m
        if solution is Solution.RTK_FLOAT:
            span = max(spec.fix_min_satellites - spec.float_min_satellites, 1)
            share = min(max((n_visible - spec.float_min_satellites) / span, 0.0), 1.0)
            return spec.float_sigma_max_m + share * (
                spec.float_sigma_min_m - spec.float_sigma_max_m
            )
        return spec.single_sigma_m

    def _solution(self, stamp_s: float, n_visible: int) -> Solution:
        spec = self.spec
        if n_visible >= spec.fix_min_satellites:
            if self.good_since_s is None:
                self.good_since_s = stamp_s
            if stamp_s - self.good_since_s >= spec.fix_reacquire_s - 1e-9:
                return Solution.RTK_FIX
        else:
            self.good_since_s = None
        if n_visible >= spec.float_min_satellites:
            return Solution.RTK_FLOAT
        if n_visible >= spec.single_min_satellites:
            return Solution.SINGLE
        return Solution.NO_FIX

    def sample(self, stamp_s: float, antenna_xyz: Array, n_visible: int) -> NavSatFixSample:
        """The epoch at ``stamp_s`` for the true antenna position (map/ENU, m)."""
        spec = self.spec
        solution = self._solution(stamp_s, n_visible)
        sigma_h = self._sigma_h(solution, n_visible)
        sigma = np.array([sigma_h, sigma_h, spec.vertical_factor * sigma_h])
        if solution is Solution.RTK_FIX:
            self.error_enu = np.zeros(3)
            offset = sigma * self.rng.standard_normal(3)
        else:
            decay = math.exp(-self.dt / spec.error_time_constant_s)
            kick = math.sqrt(1.0 - decay**2) * sigma * self.rng.standard_normal(3)
            self.error_enu = decay * self.error_enu + kick
            offset = self.error_enu
        if solution is Solution.NO_FIX:
            return NavSatFixSample(
                stamp_s, FRAMES.gnss, math.nan, math.nan, math.nan, STATUS_NO_FIX,
                np.zeros((3, 3)), 0, int(Solution.NO_FIX),
            )  # fmt: skip
        e, n, u = antenna_xyz + offset
        d = self.datum
        lat, lon, alt = pymap3d.enu2geodetic(e, n, u, d.lat_deg, d.lon_deg, d.alt_m)
        status = STATUS_FIX if solution is Solution.SINGLE else STATUS_GBAS_FIX
        return NavSatFixSample(
            stamp_s, FRAMES.gnss, float(lat), float(lon), float(alt), status,
            np.diag(sigma**2), COV_TYPE_DIAGONAL_KNOWN, int(solution),
        )  # fmt: skip
