"""RTKLIB ``.pos`` solution files as ``sensor_msgs/NavSatFix`` streams.

The llh (degrees or d m s), e/n/u-baseline (relative to the header's ``ref pos``) and
x/y/z-ECEF variants, with GPST (calendar or week/seconds) or UTC times; ``Q`` (1 fix, 2 float,
3 SBAS, 4 DGPS, 5 single, 6 PPP) becomes the GGA quality and the standard deviations (``sdn sde
sdu`` and the signed square roots of the covariances) the ENU covariance. Stamps are UNIX
seconds (UTC); GPS time is shifted by the GPS − UTC leap seconds.
"""

from __future__ import annotations

import calendar
import math
import re
from pathlib import Path

import numpy as np
import pymap3d

from vinenav.errors import InputError
from vinenav.io.gnss_fixes import COV_KNOWN, GnssLog, LogStats, gps_minus_utc_s, status_of_quality
from vinenav.types import Array, NavSatFixSample

RTKLIB_Q_TO_QUALITY = {1: 4, 2: 5, 3: 2, 4: 2, 5: 1, 6: 1}
_GPS_EPOCH_S = calendar.timegm((1980, 1, 6, 0, 0, 0))
_FLOAT = re.compile(r"[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")


Geodetic = tuple[float, float, float]


def _pos_layout(header: list[str], path: Path) -> tuple[str, str, Geodetic | None]:
    """(position variant, time system, reference position) from the ``%`` header lines."""
    columns = header[-1] if header else ""
    if "e-baseline" in columns:
        variant = "enu"
    elif "x-ecef" in columns:
        variant = "xyz"
    elif "latitude(d'\")" in columns:
        variant = "dms"
    elif "latitude(deg)" in columns:
        variant = "llh"
    else:
        raise InputError("not an RTKLIB .pos file (no column header line)", path=path)
    time_system = "UTC" if re.search(r"\bUTC\b", columns) else "GPST"
    ref = None
    for line in header:
        if line.lstrip("% ").startswith("ref pos"):
            values = [float(v) for v in _FLOAT.findall(line.split(":", 1)[1])]
            if len(values) == 3:
                lat, lon, h = values
                if abs(lat) > 90.0:  # written as ECEF
                    lat, lon, h = pymap3d.ecef2geodetic(lat, lon, h)
                ref = (float(lat), float(lon), float(h))
    if variant == "enu" and ref is None:
        raise InputError("e/n/u-baseline solution without a 'ref pos' header line", path=path)
    return variant, time_system, ref


def read_rtklib_pos(path: Path, frame_id: str = "gps_link") -> GnssLog:
    """Fixes of an RTKLIB solution file (see the module doc).

    Raises:
        InputError: unreadable file, unknown layout, or no solution epoch at all.
    """
    try:
        text = Path(path).read_text(encoding="ascii", errors="replace")
    except OSError as exc:
        raise InputError(f"cannot read ({exc.strerror})", path=path) from None
    lines = text.splitlines()
    header = [ln for ln in lines if ln.startswith("%")]
    variant, time_system, ref = _pos_layout(header, path)
    origin = ref if ref is not None else (0.0, 0.0, 0.0)  # _pos_layout demands it for "enu"
    stats = LogStats()
    width = 3 if variant == "dms" else 1
    rows: list[tuple[float, ...]] = []
    for line in lines:
        if line.startswith("%") or not line.strip():
            continue
        stats.lines += 1
        tokens = line.split()
        try:
            if "/" in tokens[0]:
                y, mo, d = (int(v) for v in tokens[0].split("/"))
                h, mi, sec = tokens[1].split(":")
                stamp = calendar.timegm((y, mo, d, int(h), int(mi), 0)) + float(sec)
            else:
                stamp = _GPS_EPOCH_S + int(tokens[0]) * 604800.0 + float(tokens[1])
            if time_system == "GPST":
                stamp -= gps_minus_utc_s(stamp)
            rest = tokens[2:]
            if variant == "dms":
                lat, lon = (math.copysign(abs(float(a)) + float(b) / 60 + float(c) / 3600, float(a))
                            for a, b, c in (rest[0:3], rest[3:6]))  # fmt: skip
                pos = [lat, lon, float(rest[6])]
            else:
                pos = [float(v) for v in rest[0:3]]
            q = int(rest[2 * width + 1])
            sd = [float(v) for v in rest[2 * width + 3 : 2 * width + 9]]
            if len(sd) != 6 or len(pos) != 3:
                raise IndexError
        except (ValueError, IndexError):
            stats.malformed += 1
            continue
        stats.sentences[f"Q{q}"] += 1
        quality = RTKLIB_Q_TO_QUALITY.get(q, 0)
        if quality == 0:
            stats.no_fix += 1
            continue
        rows.append((stamp, quality, *pos, *sd))
    if not rows:
        raise InputError(f"no solution epoch in the file ({stats.malformed} malformed)", path=path)
    table = np.array(rows, dtype=np.float64)
    geodetic, cov = _geodetic_and_enu_cov(variant, table[:, 2:5], table[:, 5:11], origin)
    ok = (np.abs(geodetic[:, 0]) <= 90.0) & (np.abs(geodetic[:, 1]) <= 180.0)
    ok &= np.all(np.isfinite(geodetic), axis=1)
    stats.out_of_range += int(np.count_nonzero(~ok))
    fixes = []
    for i in np.flatnonzero(ok):
        lat, lon, alt = (float(v) for v in geodetic[i])
        quality = int(table[i, 1])
        status = status_of_quality(quality)
        fixes.append(NavSatFixSample(float(table[i, 0]), frame_id, lat, lon, alt,
                                     status, cov[i], COV_KNOWN, quality))  # fmt: skip
    if not fixes:
        raise InputError("no solution epoch with a valid position in the file", path=path)
    return GnssLog(fixes, stats, f"rtklib-{variant}")


def _geodetic_and_enu_cov(
    variant: str, pos: Array, sd: Array, origin: Geodetic
) -> tuple[Array, Array]:
    """(N, 3) latitude/longitude/height and (N, 3, 3) ENU covariances of RTKLIB rows.

    ``sd`` holds the six standard-deviation columns in the file's order; the last three are
    signed square roots of covariances.
    """
    var = sd[:, :3] ** 2
    c1, c2, c3 = (np.copysign(sd[:, k] ** 2, sd[:, k]) for k in (3, 4, 5))
    if variant == "llh" or variant == "dms":  # sdn sde sdu sdne sdeu sdun
        rows = ((var[:, 1], c1, c2), (c1, var[:, 0], c3), (c2, c3, var[:, 2]))
    else:  # enu: sde sdn sdu sden sdnu sdue; xyz: sdx sdy sdz sdxy sdyz sdzx
        rows = ((var[:, 0], c1, c3), (c1, var[:, 1], c2), (c3, c2, var[:, 2]))
    cov = np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)
    if variant == "enu":
        lat, lon, alt = pymap3d.enu2geodetic(pos[:, 0], pos[:, 1], pos[:, 2], *origin)
    elif variant == "xyz":
        lat, lon, alt = pymap3d.ecef2geodetic(pos[:, 0], pos[:, 1], pos[:, 2])
        phi, lam = np.radians(lat), np.radians(lon)
        sp, cp, sl, cl = np.sin(phi), np.cos(phi), np.sin(lam), np.cos(lam)
        zero = np.zeros_like(sp)
        R = np.stack([np.stack([-sl, cl, zero], -1), np.stack([-sp * cl, -sp * sl, cp], -1),
                      np.stack([cp * cl, cp * sl, sp], -1)], axis=-2)  # fmt: skip
        cov = R @ cov @ np.swapaxes(R, -1, -2)
    else:
        return pos.copy(), cov
    return np.column_stack([lat, lon, alt]).astype(np.float64), cov
