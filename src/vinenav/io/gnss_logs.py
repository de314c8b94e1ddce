"""GNSS receiver logs as ``sensor_msgs/NavSatFix`` streams: NMEA 0183 here, RTKLIB ``.pos`` in
:mod:`vinenav.io.rtklib_pos`, either through :func:`read_gnss_log`.

NMEA: GGA gives the fixes (position, quality, HDOP; height above the ellipsoid = MSL altitude +
geoid separation), RMC the date, GST the position error (1-σ ellipse and latitude / longitude /
altitude errors → ENU covariance, type known). Without GST the covariance is approximated from
HDOP and the fix quality (``HDOP · σ_quality``, vertical twice that). Talker IDs (GP, GN, GL…)
are ignored, and so are prefixes before ``$`` and suffixes after the checksum (Android GnssLogger
writes ``NMEA,$GPGGA…*63,<ms>``). Sentences with a bad checksum, truncated sentences, fields out
of range and bytes that are not NMEA (binary UBX interleaved in the log, even on the same line as
sentences) are counted and skipped.
The hot path is a hand-written field splitter with a vectorised checksum: ``pynmea2.parse``
costs ~9 µs a sentence (about 115,000 lines/s), below the 200,000 lines/s this reader must reach;
the tests check every GGA field against pynmea2.

Stamps are UNIX seconds (UTC).
"""

from __future__ import annotations

import calendar
import math
import re
from collections.abc import Sequence
from datetime import date
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from vinenav.errors import InputError
from vinenav.io.gnss_fixes import (
    COV_APPROXIMATED,
    COV_DIAGONAL_KNOWN,
    COV_KNOWN,
    GnssLog,
    LogStats,
    status_of_quality,
)
from vinenav.io.rtklib_pos import read_rtklib_pos
from vinenav.types import Array, NavSatFixSample

# Horizontal 1-σ (m) at HDOP 1 by GGA quality, for fixes that come without an error estimate.
SIGMA_AT_UNIT_HDOP_M = {1: 2.5, 2: 0.7, 3: 2.5, 4: 0.02, 5: 0.3, 6: 10.0, 9: 1.0}


def _approximate_cov(quality: int, hdop_field: str) -> Array:
    """HDOP x σ(quality) horizontally, twice that vertically (HDOP 1 when absent); read-only."""
    sigma = SIGMA_AT_UNIT_HDOP_M.get(quality, SIGMA_AT_UNIT_HDOP_M[1])
    try:
        hdop = float(hdop_field)
    except ValueError:
        hdop = 1.0
    h = (hdop if math.isfinite(hdop) and hdop > 0.0 else 1.0) * sigma
    cov = np.diag([h * h, h * h, 4.0 * h * h])
    cov.flags.writeable = False
    return cov


def _gst_cov(f: list[str]) -> tuple[Array, int] | None:
    """ENU covariance from a GST: the error ellipse if given, else lat/lon/alt σ (diagonal)."""
    try:
        s_lat, s_lon, s_alt = float(f[6]), float(f[7]), float(f[8])
    except (ValueError, IndexError):
        return None
    try:
        major, minor, bearing = float(f[3]), float(f[4]), math.radians(float(f[5]))
    except ValueError:
        return np.diag([s_lon**2, s_lat**2, s_alt**2]), COV_DIAGONAL_KNOWN
    u = np.array([math.sin(bearing), math.cos(bearing)])  # major axis, east/north
    v = np.array([u[1], -u[0]])
    cov = np.zeros((3, 3))
    cov[:2, :2] = major**2 * np.outer(u, u) + minor**2 * np.outer(v, v)
    cov[2, 2] = s_alt**2
    return cov, COV_KNOWN


_HEX = np.full(256, -1, dtype=np.int64)
for _i, _c in enumerate(b"0123456789ABCDEF"):
    _HEX[_c] = _i
for _i, _c in enumerate(b"abcdef", start=10):
    _HEX[_c] = _i


_SENTENCE = re.compile(rb"\$([\x20-\x23\x25-\x29\x2b-\x7e]*)\*([0-9A-Fa-f]{2})")
"""A sentence: ``$``, a body of printable ASCII without ``$`` or ``*``, ``*`` and two hex digits."""
_START = re.compile(rb"\$[A-Z][A-Z0-9]{3,5},")
"""The start of a sentence: ``$`` and its address field (``GPGGA``, ``PUBX``…) before a comma."""


def _sentence_bodies(data: bytes, stats: LogStats) -> list[str]:
    """The bodies (between ``$`` and ``*``) of every sentence of the log whose checksum is right.

    Every ``$…*hh`` anywhere in the data is a sentence (several on one line, or between binary
    UBX frames without line breaks, as u-blox receivers log them); its checksum is the XOR of the
    body, computed for all bodies at once with ``bitwise_xor.reduceat``. A sentence start
    (``$`` and an address field) that does not begin a whole sentence counts as truncated; a
    non-blank line holding neither counts as not NMEA. Other ``$`` and ``*`` bytes are binary
    data and count as nothing.
    """
    spans = [m.span(1) for m in _SENTENCE.finditer(data)]
    sentence_dollars = np.asarray([a for a, _ in spans], dtype=np.intp) - 1
    starts = np.asarray([m.start() for m in _START.finditer(data)], dtype=np.intp)
    stats.truncated += int(np.count_nonzero(~np.isin(starts, sentence_dollars)))
    _count_lines(data, np.concatenate((sentence_dollars, starts)), stats)
    if not spans:
        return []
    arr = np.frombuffer(data, dtype=np.uint8)
    bounds = np.asarray(spans, dtype=np.intp).reshape(-1)
    ends = bounds[1::2]
    claimed = 16 * _HEX[arr[ends + 1]] + _HEX[arr[ends + 2]]
    # reduceat of an empty body gives the byte at its start ('*'); such a body has XOR 0.
    xor = np.where(ends > bounds[0::2], np.bitwise_xor.reduceat(arr, bounds)[::2], 0)
    good = xor == claimed
    stats.bad_checksum += int(np.count_nonzero(~good))
    text = data.decode("latin-1")  # one character per byte: offsets stay valid
    return [text[a:b] for (a, b), ok in zip(spans, good.tolist(), strict=True) if ok]


def _count_lines(data: bytes, dollars: NDArray[np.intp], stats: LogStats) -> None:
    """Non-blank lines in ``stats.lines``; those without a sentence or a start in ``not_nmea``."""
    arr = np.frombuffer(data, dtype=np.uint8)
    newlines = np.flatnonzero(arr == 10)
    line_starts = np.concatenate(([0], newlines + 1))
    line_ends = np.concatenate((newlines, [arr.size]))
    nmea = np.zeros(line_starts.size, dtype=bool)
    nmea[np.searchsorted(line_starts, dollars, side="right") - 1] = True
    stats.lines += int(np.count_nonzero(nmea))
    others = np.flatnonzero(~nmea)
    for a, b in zip(line_starts[others].tolist(), line_ends[others].tolist(), strict=True):
        if data[a:b].strip():
            stats.lines += 1
            stats.not_nmea += 1


def read_nmea(path: Path, frame_id: str = "gps_link", day: date | None = None) -> GnssLog:
    """Fixes of the GGA sentences of an NMEA log (see the module doc).

    Args:
        path: the log (any line ending; binary noise allowed).
        frame_id: antenna frame of the fixes.
        day: UTC date to use when the log has no RMC (else stamps count from 1970-01-01).

    Raises:
        InputError: unreadable file, or no fix (GGA of quality > 0) at all.
    """
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read ({exc.strerror})", path=path) from None
    stats = LogStats()
    gga_bodies: list[str] = []
    last_rmc: list[int] = []  # per GGA: index of the RMC before it (-1: none yet)
    rmc_bodies: list[str] = []
    gsts: dict[str, list[str]] = {}  # by time-of-day field
    sentences: dict[str, int] = {}
    for body in _sentence_bodies(data, stats):
        comma = body.find(",")
        kind = body[max(comma - 3, 0) : comma] if comma >= 0 else body[-3:]
        sentences[kind] = sentences.get(kind, 0) + 1
        if kind == "GGA":
            if body.count(",") >= 11:
                gga_bodies.append(body)
                last_rmc.append(len(rmc_bodies) - 1)
            else:
                stats.truncated += 1
        elif kind == "RMC":
            if body.count(",") >= 9:
                rmc_bodies.append(body)
            else:
                stats.truncated += 1
        elif kind == "GST":
            f = body.split(",")
            if len(f) >= 9:
                gsts[f[1]] = f
            else:
                stats.truncated += 1
    stats.sentences.update(sentences)
    # Every body kept has enough commas, so each line of the joined text matches exactly once.
    ggas = _GGA_FIELDS.findall("\n".join(gga_bodies))
    rmc_tods, rmc_midnights = _rmc_dates(_RMC_FIELDS.findall("\n".join(rmc_bodies)), stats)
    if not np.isfinite(rmc_midnights).any() and ggas:
        stats.notes.append("no RMC: the date is " + ("1970-01-01" if day is None else str(day)))
    fallback = 0 if day is None else calendar.timegm((day.year, day.month, day.day, 0, 0, 0))
    fixes = _fixes_from_gga(ggas, last_rmc, (rmc_tods, rmc_midnights, fallback), gsts, frame_id,
                            stats)  # fmt: skip
    if not fixes:
        raise InputError(f"no position fix in the log ({_summary(stats)})", path=path)
    return GnssLog(fixes, stats, "nmea")


_GGA_FIELDS = re.compile(r"^[^,\n]*" + r",([^,\n]*)" * 11, re.MULTILINE)  # time … geoid sep.
_RMC_FIELDS = re.compile(r"^[^,\n]*,([^,\n]*)(?:,[^,\n]*){7},([^,\n]*)", re.MULTILINE)


def _seconds_of_day(hhmmss: Array) -> Array:
    """hhmmss.ss numbers → seconds since midnight (NaN stays NaN)."""
    hours = np.floor(hhmmss / 10000.0)
    minutes = np.floor(hhmmss / 100.0) - 100.0 * hours
    return np.asarray(
        3600.0 * hours + 60.0 * minutes + (hhmmss - 10000.0 * hours - 100.0 * minutes)
    )


def _rmc_dates(rows: list[tuple[str, str]], stats: LogStats) -> tuple[Array, Array]:
    """Per RMC: time of day and UNIX midnight of the date of the last valid RMC up to it.

    Before the first valid RMC the first valid one is used; NaN everywhere if none is valid.
    """
    midnights: dict[str, float] = {}
    for _, d in rows:
        if d not in midnights:
            try:
                ymd = (2000 + int(d[4:6]), int(d[2:4]), int(d[0:2]))
                midnights[d] = float(calendar.timegm((*ymd, 0, 0, 0))) if len(d) == 6 else math.nan
            except ValueError:
                midnights[d] = math.nan
    tods = _seconds_of_day(_column(rows, 0))
    days = np.array([midnights[d] for _, d in rows], dtype=np.float64)
    valid = np.isfinite(tods) & np.isfinite(days)
    stats.malformed += int(np.count_nonzero(~valid))
    if not valid.any():
        return np.full(len(rows) or 1, np.nan), np.full(len(rows) or 1, np.nan)
    index = np.maximum.accumulate(np.where(valid, np.arange(len(rows)), -1))
    index[index < 0] = int(np.flatnonzero(valid)[0])
    return tods[index], days[index]


def _column(rows: Sequence[Sequence[str]], k: int) -> Array:
    """Field ``k`` of every row as floats (NaN where empty or not a number)."""
    values = [f[k] for f in rows]
    try:
        return np.fromiter(map(float, values), np.float64, len(values))
    except ValueError:
        return np.array([_float_or_nan(v) for v in values], dtype=np.float64)


def _float_or_nan(value: str) -> float:
    try:
        return float(value)
    except ValueError:
        return math.nan


def _degrees_column(rows: Sequence[Sequence[str]], k: int, max_deg: float) -> Array:
    """(d)ddmm.mmmm + hemisphere fields → signed degrees; NaN when out of range or malformed."""
    raw = _column(rows, k)
    deg = np.floor(raw / 100.0)
    minutes = raw - 100.0 * deg
    out = deg + minutes / 60.0
    hemisphere = np.array([f[k + 1] for f in rows])
    positive = np.isin(hemisphere, ("N", "E"))
    negative = np.isin(hemisphere, ("S", "W"))
    bad = (minutes >= 60.0) | (out > max_deg) | ~(positive | negative) | (raw < 0.0)
    return np.where(bad, np.nan, np.where(negative, -out, out))


def _fixes_from_gga(
    rows: list[tuple[str, ...]],
    last_rmc: list[int],
    dates: tuple[Array, Array, int],
    gsts: dict[str, list[str]],
    frame_id: str,
    stats: LogStats,
) -> list[NavSatFixSample]:
    """NavSatFix samples of GGA fields (time … geoid separation), column by column."""
    if not rows:
        return []
    tod = _seconds_of_day(_column(rows, 0))
    rmc_tods, rmc_midnights, fallback = dates
    index = np.maximum(np.array(last_rmc), 0)
    if np.isfinite(rmc_midnights).any():
        ref_tod, midnight = rmc_tods[index], rmc_midnights[index]
    else:
        ref_tod, midnight = tod, np.full(tod.shape, float(fallback))
    midnight = midnight + 86400.0 * ((tod < ref_tod - 43200.0).astype(float)
                                     - (tod > ref_tod + 43200.0).astype(float))  # fmt: skip
    stamps = midnight + tod
    quality = _column(rows, 5)
    lat, lon = _degrees_column(rows, 1, 90.0), _degrees_column(rows, 3, 180.0)
    alt = _column(rows, 8) + np.nan_to_num(_column(rows, 10))
    no_fix = ~(quality > 0) | np.array([not f[1] or not f[3] for f in rows])
    malformed = ~no_fix & (~np.isfinite(alt) | ~np.isfinite(stamps))
    out_of_range = ~no_fix & ~malformed & ~(np.isfinite(lat) & np.isfinite(lon))
    stats.no_fix += int(np.count_nonzero(no_fix))
    stats.malformed += int(np.count_nonzero(malformed))
    stats.out_of_range += int(np.count_nonzero(out_of_range))
    keep = np.flatnonzero(~(no_fix | malformed | out_of_range)).tolist()
    approximated: dict[tuple[int, str], Array] = {}  # shared between fixes, read-only
    fixes = []
    columns = (stamps.tolist(), lat.tolist(), lon.tolist(), alt.tolist(), quality.tolist())
    for i in keep:
        f = rows[i]
        q = int(columns[4][i])
        gst = gsts.get(f[0]) if gsts else None
        found = _gst_cov(gst) if gst is not None else None
        if found is None:
            cov = approximated.get((q, f[7]))
            if cov is None:
                cov = approximated[(q, f[7])] = _approximate_cov(q, f[7])
            found = cov, COV_APPROXIMATED
        fixes.append(NavSatFixSample(columns[0][i], frame_id, columns[1][i], columns[2][i],
                                     columns[3][i], status_of_quality(q), found[0],
                                     found[1], q))  # fmt: skip
    return fixes


def _summary(stats: LogStats) -> str:
    found = ", ".join(f"{n} {k}" for k, n in sorted(stats.sentences.items())) or "no sentences"
    return (f"{found}; {stats.no_fix} without fix, {stats.bad_checksum} bad checksums, "
            f"{stats.truncated} truncated, {stats.not_nmea} non-NMEA lines")  # fmt: skip


def read_gnss_log(path: Path, frame_id: str = "gps_link", day: date | None = None) -> GnssLog:
    """An NMEA log or an RTKLIB ``.pos`` file (told apart by a ``%`` header or the suffix)."""
    path = Path(path)
    if not path.is_file():
        raise InputError("no such file", path=path)
    with path.open("rb") as handle:
        head = handle.read(1)
    if path.suffix.lower() == ".pos" or head == b"%":
        return read_rtklib_pos(path, frame_id)
    return read_nmea(path, frame_id, day)
