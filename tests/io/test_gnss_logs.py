"""GNSS receiver logs: real NMEA and RTKLIB files, and every kind of damaged input."""

from __future__ import annotations

import calendar
import math
from datetime import date

import numpy as np
import pymap3d
import pynmea2
import pytest

from vinenav.errors import InputError
from vinenav.io.gnss_fixes import gps_minus_utc_s
from vinenav.io.gnss_logs import read_gnss_log, read_nmea
from vinenav.io.rtklib_pos import read_rtklib_pos


def checksum(body: str) -> str:
    value = 0
    for ch in body.encode():
        value ^= ch
    return f"${body}*{value:02X}"


GGA = "GPGGA,120000.00,3800.0000000,N,02354.0000000,E,4,12,0.8,100.000,M,35.000,M,1.0,0001"
RMC = "GPRMC,120000.00,A,3800.0000000,N,02354.0000000,E,0.1,90.0,150721,,,D"
GST = "GPGST,120000.00,0.5,0.030,0.010,30.0,0.020,0.025,0.050"


def write(tmp_path, *lines, name="log.nmea", binary=b""):
    path = tmp_path / name
    path.write_bytes(b"\r\n".join(line.encode() for line in lines) + b"\r\n" + binary)
    return path


def test_every_gga_of_the_trimble_rtk_log_is_parsed_with_its_quality(test_data):
    path = test_data / "gnss" / "nmea-rtk.log"
    log = read_gnss_log(path)
    oracle = [
        pynmea2.parse(line)
        for line in path.read_text().splitlines()
        if line.startswith("$") and line[3:6] == "GGA"
    ]
    assert len(log.fixes) == len(oracle) == 122
    for fix, msg in zip(log.fixes, oracle, strict=True):
        assert fix.latitude_deg == pytest.approx(msg.latitude, abs=1e-12)
        assert fix.longitude_deg == pytest.approx(msg.longitude, abs=1e-12)
        assert fix.altitude_m == pytest.approx(msg.altitude + float(msg.geo_sep), abs=1e-9)
        assert fix.fix_quality == msg.gps_qual
        seconds = msg.timestamp.hour * 3600 + msg.timestamp.minute * 60 + msg.timestamp.second
        day = calendar.timegm((2020, 3, 18, 0, 0, 0))
        assert fix.stamp_s == pytest.approx(day + seconds + msg.timestamp.microsecond * 1e-6)
    qualities = [f.fix_quality for f in log.fixes]
    assert qualities == [2] * 104 + [4] * 18  # DGPS, then RTK fixed for good
    assert [f.status for f in log.fixes[102:106]] == [1, 1, 2, 2]
    assert log.stats.sentences == {"GGA": 122, "RMC": 122}
    assert log.stats.not_nmea == 9 and log.stats.bad_checksum == 0  # the '#' header lines
    # RTK fixed gets a centimetre-level covariance from HDOP x quality, DGPS a decimetre one.
    assert (
        math.sqrt(log.fixes[-1].position_cov[0, 0])
        < 0.05
        < math.sqrt(log.fixes[0].position_cov[0, 0])
    )


def test_trimble_track_extent_in_enu(test_data):
    log = read_gnss_log(test_data / "gnss" / "nmea-rtk.log")
    lat = np.array([f.latitude_deg for f in log.fixes])
    lon = np.array([f.longitude_deg for f in log.fixes])
    alt = np.array([f.altitude_m for f in log.fixes])
    e, n, u = pymap3d.geodetic2enu(lat, lon, alt, lat[0], lon[0], alt[0])
    assert (e.min(), e.max()) == pytest.approx((-2.161, 1.613), abs=2e-3)
    assert (n.min(), n.max()) == pytest.approx((-1.375, 7.126), abs=2e-3)
    assert (u.min(), u.max()) == pytest.approx((-0.166, 2.672), abs=2e-3)
    assert log.fixes[-1].stamp_s - log.fixes[0].stamp_s == pytest.approx(641.9)  # ~11 min


def test_pixel6_walk_length_agrees_with_an_independent_haversine(test_data):
    path = test_data / "gnss" / "pixel6.nmea"
    log = read_gnss_log(path)
    assert len(log.fixes) == 48 and {f.fix_quality for f in log.fixes} == {1}
    lat = np.radians([f.latitude_deg for f in log.fixes])
    lon = np.radians([f.longitude_deg for f in log.fixes])
    e, n, _ = pymap3d.geodetic2enu(
        np.degrees(lat), np.degrees(lon), 0.0, np.degrees(lat[0]), np.degrees(lon[0]), 0.0
    )
    length = float(np.sum(np.hypot(np.diff(e), np.diff(n))))
    h = (np.sin(np.diff(lat) / 2) ** 2
         + np.cos(lat[:-1]) * np.cos(lat[1:]) * np.sin(np.diff(lon) / 2) ** 2)  # fmt: skip
    haversine = float(np.sum(2 * 6371008.8 * np.arcsin(np.sqrt(h))))
    assert length == pytest.approx(613.97, abs=0.05)
    assert haversine == pytest.approx(length, rel=3e-3)
    assert float(np.max(np.hypot(e, n))) == pytest.approx(222.75, abs=0.05)  # the ≈200 m walk
    # the RMC speeds over ground (knots) tell the same mean speed
    speeds = [
        float(line.split(",")[8]) * 1852 / 3600
        for line in path.read_text().splitlines()
        if "RMC" in line
    ]
    duration = log.fixes[-1].stamp_s - log.fixes[0].stamp_s
    assert length / duration == pytest.approx(np.mean(speeds), rel=0.15)


def test_rtklib_solution_counts_and_baselines(test_data):
    path = test_data / "gnss" / "rtklib_demo1_out.pos"
    log = read_rtklib_pos(path)
    assert log.kind == "rtklib-enu"
    qualities = [f.fix_quality for f in log.fixes]
    assert (qualities.count(4), qualities.count(5), len(qualities)) == (3063, 1167, 4230)
    ref = (40.086179918, -105.206044414, 1575.6355)
    rows = [line.split() for line in path.read_text().splitlines() if not line.startswith("%")]
    enu = np.array([[float(v) for v in row[2:5]] for row in rows])
    lat = np.array([f.latitude_deg for f in log.fixes])
    lon = np.array([f.longitude_deg for f in log.fixes])
    alt = np.array([f.altitude_m for f in log.fixes])
    back = np.column_stack(pymap3d.geodetic2enu(lat, lon, alt, *ref))
    assert np.abs(back - enu).max() < 1e-3
    first = log.fixes[0]
    # 2015/12/14 17:24:57 GPST is 17:24:40 UTC (GPS − UTC = 17 s then)
    assert first.stamp_s == calendar.timegm((2015, 12, 14, 17, 24, 40))
    sde, sdn, sdu, sden = 1.3662, 1.5742, 3.4640, -0.5676
    np.testing.assert_allclose(np.diag(first.position_cov), [sde**2, sdn**2, sdu**2])
    assert first.position_cov[0, 1] == pytest.approx(-(sden**2))
    assert first.cov_type == 3


def test_rtklib_llh_dms_and_ecef_variants_with_week_seconds(tmp_path):
    head = ["% ref pos   : 40.086179918-105.206044414 1575.6355", "%"]
    llh = tmp_path / "llh.pos"
    llh.write_text("\n".join([*head,
        "%  GPST          latitude(deg) longitude(deg)  height(m)   Q  ns   sdn(m)   sde(m)   "
        "sdu(m)  sdne(m)  sdeu(m)  sdun(m) age(s)  ratio",
        "1875 149097.000   40.086179918 -105.206044414  1575.6355   5   8   1.0000   2.0000   "
        "3.0000   0.5000  -0.1000   0.2000   0.00    0.0",
        "1875 149098.000   40.0861 -105.2060  1575.6   0   8   1.0 2.0 3.0 0.5 -0.1 0.2 0.0 0.0",
        "garbage line",
    ]))  # fmt: skip
    log = read_gnss_log(llh)
    (fix,) = log.fixes
    assert (fix.latitude_deg, fix.longitude_deg, fix.fix_quality) == (
        40.086179918,
        -105.206044414,
        1,
    )
    np.testing.assert_allclose(np.diag(fix.position_cov), [4.0, 1.0, 9.0])
    assert fix.position_cov[0, 1] == pytest.approx(0.25)  # ne
    assert fix.position_cov[0, 2] == pytest.approx(-0.01)  # eu
    assert fix.position_cov[1, 2] == pytest.approx(0.04)  # un
    gps_s = calendar.timegm((1980, 1, 6, 0, 0, 0)) + 1875 * 604800 + 149097
    assert fix.stamp_s == gps_s - 17
    assert log.stats.malformed == 1 and log.stats.no_fix == 1
    dms = tmp_path / "dms.pos"
    dms.write_text("\n".join([
        "%  UTC                   latitude(d'\")   longitude(d'\")  height(m)   Q  ns   sdn(m)  "
        " sde(m)   sdu(m)  sdne(m)  sdeu(m)  sdun(m) age(s)  ratio",
        "2015/12/14 17:24:57.000   40 05 10.2477048 -105 12 21.7598904  1575.6355   1  14   0.01 "
        "0.01 0.02 0.0 0.0 0.0 0.0 0.0",
    ]))  # fmt: skip
    (fix,) = read_gnss_log(dms).fixes
    assert fix.latitude_deg == pytest.approx(40.086179918, abs=1e-9)
    assert fix.longitude_deg == pytest.approx(-105.206044414, abs=1e-9)
    assert fix.stamp_s == calendar.timegm((2015, 12, 14, 17, 24, 57))  # UTC: no leap shift
    x, y, z = pymap3d.geodetic2ecef(40.086179918, -105.206044414, 1575.6355)
    xyz = tmp_path / "xyz.pos"
    xyz.write_text("\n".join([
        "%  GPST                      x-ecef(m)      y-ecef(m)      z-ecef(m)   Q  ns   sdx(m)  "
        " sdy(m)   sdz(m)  sdxy(m)  sdyz(m)  sdzx(m) age(s)  ratio",
        f"2015/12/14 17:24:57.000 {x:.4f} {y:.4f} {z:.4f}   2  14   0.1000   0.1000   0.1000  "
        " 0.0000   0.0000   0.0000   0.00    0.0",
    ]))  # fmt: skip
    (fix,) = read_gnss_log(xyz).fixes
    assert fix.altitude_m == pytest.approx(1575.6355, abs=1e-3)
    np.testing.assert_allclose(fix.position_cov, np.eye(3) * 0.01, atol=1e-12)  # isotropic


def test_gst_covariance_rmc_date_and_talker_ids(tmp_path):
    gn_gga = checksum(GGA.replace("GPGGA", "GNGGA").replace("120000.00", "120001.00"))
    path = write(tmp_path, checksum(GGA), checksum(GST), checksum(RMC), gn_gga)
    log = read_nmea(path)
    first, second = log.fixes
    assert first.stamp_s == calendar.timegm((2021, 7, 15, 12, 0, 0))
    assert second.stamp_s == first.stamp_s + 1.0
    assert first.latitude_deg == 38.0 and first.longitude_deg == pytest.approx(23.9)
    assert first.altitude_m == pytest.approx(135.0)
    assert first.cov_type == 3  # the GST ellipse: 3 cm along bearing 30°, 1 cm across
    major = np.array([math.sin(math.radians(30)), math.cos(math.radians(30)), 0.0])
    assert major @ first.position_cov @ major == pytest.approx(0.03**2)
    assert first.position_cov[2, 2] == pytest.approx(0.05**2)
    assert second.cov_type == 1  # no GST for that epoch: HDOP x RTK sigma
    assert second.position_cov[0, 0] == pytest.approx((0.8 * 0.02) ** 2)
    bare = checksum(GGA.replace("GPGGA", "GGA"))  # no talker ID
    proprietary = checksum("PUBX,00,120000.00,3800.0000,N,02354.0000,E,100.0,G3")
    (fix,) = read_nmea(write(tmp_path, bare, proprietary, name="bare.nmea")).fixes
    assert fix.latitude_deg == 38.0 and fix.fix_quality == 4


def test_midnight_rollover_and_missing_rmc(tmp_path):
    late = checksum(RMC.replace("120000.00", "235959.00"))
    after = checksum(GGA.replace("120000.00", "000000.50"))
    log = read_nmea(write(tmp_path, late, after))
    assert log.fixes[0].stamp_s == calendar.timegm((2021, 7, 16, 0, 0, 0)) + 0.5
    # a malformed RMC date is skipped: the GGA after it takes the last good RMC's date
    bad_date = checksum(RMC.replace("150721", "15x721").replace("120000.00", "120000.50"))
    next_gga = checksum(GGA.replace("120000.00", "120001.00"))
    log = read_nmea(write(tmp_path, checksum(RMC), checksum(GGA), bad_date, next_gga, name="d"))
    assert [f.stamp_s for f in log.fixes] == [
        calendar.timegm((2021, 7, 15, 12, 0, s)) for s in (0, 1)
    ]
    assert log.stats.malformed == 1
    only_gga = read_nmea(write(tmp_path, checksum(GGA), name="g.nmea"), day=date(2021, 7, 15))
    assert only_gga.fixes[0].stamp_s == calendar.timegm((2021, 7, 15, 12, 0, 0))
    assert "no RMC" in only_gga.stats.notes[0]


def test_damaged_lines_are_counted_and_skipped_never_fatal(tmp_path):
    good = checksum(GGA)
    bad_sum = good[:-2] + ("00" if good[-2:] != "00" else "01")
    truncated = good[: len(good) // 2]
    no_star = "$" + GGA
    out_of_range = checksum(GGA.replace("3800.0000000,N", "9100.0000000,N"))
    bad_minutes = checksum(GGA.replace("02354.0000000", "02374.0000000"))
    bad_hemisphere = checksum(GGA.replace(",N,", ",Q,"))
    short = checksum("GPGGA,120002.00,3800.0,N")
    no_fix = checksum(GGA.replace(",4,12,", ",0,00,").replace("120000.00", "120003.00"))
    empty_fix = checksum("GPGGA,120004.00,,,,,0,00,99.9,,,,,,")
    # UBX frames (binary, with '$', '*' and newlines inside) and a checksummed non-ASCII body
    ubx = bytes([0xB5, 0x62, 0x01, 0x07, 0x5C, 0x00]) + bytes(range(256)) + b"$GP\xff\xfe*1\n"
    body = b"GPGGA,\xb5\x62"
    value = 0
    for byte in body:
        value ^= byte
    ubx += b"$" + body + f"*{value:02X}".encode() + b"\n"
    lines = (good, bad_sum, truncated, no_star, out_of_range, bad_minutes, bad_hemisphere, short)
    path = write(tmp_path, *lines, no_fix, empty_fix, "", "random text", binary=ubx)
    path.write_bytes(path.read_bytes() + ubx + (good + "\r\n").encode())
    log = read_nmea(path)
    assert len(log.fixes) == 2
    s = log.stats
    # truncated: half a line, no '*', a short GGA, and one '$…*' run inside each UBX block
    assert (s.bad_checksum, s.truncated, s.out_of_range, s.no_fix) == (1, 5, 3, 2)
    assert s.not_nmea == 5  # 'random text', two UBX headers, two non-ASCII bodies
    assert s.sentences["GGA"] == 8


def test_a_log_without_any_fix_is_a_clear_error(tmp_path):
    no_fix = write(tmp_path, checksum("GPGGA,120004.00,,,,,0,00,99.9,,,,,,"), checksum(RMC))
    with pytest.raises(InputError, match="no position fix") as info:
        read_gnss_log(no_fix)
    assert str(no_fix) in str(info.value)
    garbage = tmp_path / "garbage.nmea"
    garbage.write_bytes(bytes(range(256)) * 10)
    with pytest.raises(InputError, match="no position fix"):
        read_gnss_log(garbage)
    with pytest.raises(InputError, match="no such file"):
        read_gnss_log(tmp_path / "missing.nmea")
    not_pos = tmp_path / "x.pos"
    not_pos.write_text("% nothing here\n1 2 3\n")
    with pytest.raises(InputError, match="not an RTKLIB"):
        read_gnss_log(not_pos)


def test_leap_seconds():
    assert gps_minus_utc_s(calendar.timegm((1980, 1, 6, 0, 0, 0))) == 0
    assert gps_minus_utc_s(calendar.timegm((2015, 12, 14, 0, 0, 0))) == 17
    assert gps_minus_utc_s(calendar.timegm((2024, 1, 1, 0, 0, 0))) == 18


def test_ubx_mixed_into_nmea_lines_every_sentence_is_found(test_data, tmp_path):
    """A u-blox style log: binary UBX frames between sentences, often with no line break, the
    frames holding '$' and '*' bytes; a few sentences corrupted on purpose."""
    rng = np.random.default_rng(3)
    sentences = [
        line.encode()
        for line in (test_data / "gnss" / "nmea-rtk.log").read_text().splitlines()
        if line.startswith("$")
    ]
    corrupt = set(rng.choice(len(sentences), size=7, replace=False).tolist())
    binary = np.r_[0:32, 128:256].astype(np.uint8)  # no printable byte but the two below
    chunks = []
    for k, sentence in enumerate(sentences):
        if k in corrupt:  # flip one body byte: the checksum no longer holds
            sentence = sentence[:10] + bytes([sentence[10] ^ 0x01]) + sentence[11:]
        frame = rng.choice(binary, size=int(rng.integers(8, 60))).tobytes()
        frame = frame.replace(b"\n", b"\x00") + b"$*" + bytes([0xB5, 0x62])
        chunks.append(frame + sentence + (b"\r\n" if rng.random() < 0.3 else b""))
    path = tmp_path / "ubx_mixed.nmea"
    path.write_bytes(b"".join(chunks))
    # The count made while writing: every sentence not corrupted, by its type.
    counts: dict[str, int] = {}
    for k, sentence in enumerate(sentences):
        if k not in corrupt:
            kind = sentence[3:6].decode()
            counts[kind] = counts.get(kind, 0) + 1
    assert set(counts) == {"GGA", "RMC"} and sum(counts.values()) == len(sentences) - 7
    log = read_nmea(path)
    assert dict(log.stats.sentences) == counts
    assert log.stats.bad_checksum == 7
    assert log.stats.truncated == 0
    assert len(log.fixes) == counts["GGA"]
