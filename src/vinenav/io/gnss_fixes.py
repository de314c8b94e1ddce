"""What the GNSS log readers (:mod:`vinenav.io.gnss_logs`, :mod:`vinenav.io.rtklib_pos`) share:
their result and statistics, the covariance types, the NavSatStatus of a fix quality and the
GPS − UTC leap seconds."""

from __future__ import annotations

import calendar
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from vinenav.types import STATUS_OF_FIX_QUALITY, NavSatFixSample

COV_APPROXIMATED, COV_DIAGONAL_KNOWN, COV_KNOWN = 1, 2, 3
# GPS − UTC (s) from each date on (IERS Bulletin C).
_LEAP_SECONDS = ((1981, 7, 1), (1982, 7, 1), (1983, 7, 1), (1985, 7, 1), (1988, 1, 1),
                 (1990, 1, 1), (1991, 1, 1), (1992, 7, 1), (1993, 7, 1), (1994, 7, 1),
                 (1996, 1, 1), (1997, 7, 1), (1999, 1, 1), (2006, 1, 1), (2009, 1, 1),
                 (2012, 7, 1), (2015, 7, 1), (2017, 1, 1))  # fmt: skip
_LEAP_STAMPS = np.array([calendar.timegm((*d, 0, 0, 0)) for d in _LEAP_SECONDS], dtype=float)


@dataclass
class LogStats:
    """What a log held: lines, sentences/epochs by type, and what was skipped and why."""

    lines: int = 0
    sentences: Counter[str] = field(default_factory=Counter)
    bad_checksum: int = 0
    truncated: int = 0
    not_nmea: int = 0
    out_of_range: int = 0
    no_fix: int = 0
    malformed: int = 0
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True, eq=False)
class GnssLog:
    """Fixes read from a log, in file order, with the reader's statistics and the format name."""

    fixes: list[NavSatFixSample]
    stats: LogStats
    kind: str


def gps_minus_utc_s(unix_s: float) -> int:
    """Leap seconds between GPS time and UTC at a UNIX time (0 before 1981-07-01)."""
    return int(np.searchsorted(_LEAP_STAMPS, unix_s, side="right"))


def status_of_quality(quality: int) -> int:
    """The ``sensor_msgs/NavSatStatus`` status of a GGA fix quality (0 = fix, 1 SBAS, 2 GBAS)."""
    return STATUS_OF_FIX_QUALITY.get(quality, 0)
