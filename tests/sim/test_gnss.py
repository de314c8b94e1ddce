"""GNSS receiver: the fix/float/single/no-fix machine, its errors, the canopy blocking the sky."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pymap3d
import pytest

from vinenav.io.rosbag.read import read_samples
from vinenav.odometry.gnss import fix_quality_of
from vinenav.recording import SIM_TOPICS
from vinenav.sim.runner import run_scenario
from vinenav.sim.scenario import Datum, Gnss
from vinenav.sim.scenario_files import scenario_from_dict
from vinenav.sim.sensors.gnss import GnssReceiver, Solution


def _run(receiver: GnssReceiver, visible: list[int], t0: float = 0.0) -> list:
    out = []
    for k, n in enumerate(visible):
        out.append(receiver.sample(t0 + k * receiver.dt, np.array([10.0, 20.0, 1.0]), n))
    return out


def test_state_machine_follows_the_visible_satellites():
    spec = Gnss()
    receiver = GnssReceiver(spec, Datum(), np.random.default_rng(0))
    per_s = int(spec.rate_hz)
    visible = [24] * (10 * per_s) + [0] * (5 * per_s) + [5] * (5 * per_s) + [4] * per_s
    visible += [24] * (10 * per_s)
    q = np.array([s.fix_quality for s in _run(receiver, visible)])
    # fix only after fix_reacquire_s (5 s) of >= 7 satellites; float before
    assert set(q[: 5 * per_s]) == {Solution.RTK_FLOAT}
    assert set(q[5 * per_s + 1 : 10 * per_s]) == {Solution.RTK_FIX}
    assert set(q[10 * per_s : 15 * per_s]) == {Solution.NO_FIX}
    assert set(q[15 * per_s : 20 * per_s]) == {Solution.RTK_FLOAT}
    assert set(q[20 * per_s : 21 * per_s]) == {Solution.SINGLE}
    assert set(q[21 * per_s : 26 * per_s]) == {Solution.RTK_FLOAT}
    assert set(q[26 * per_s + 1 :]) == {Solution.RTK_FIX}


def _enu_errors(samples: list, datum: Datum) -> np.ndarray:
    lat = np.array([s.latitude_deg for s in samples])
    lon = np.array([s.longitude_deg for s in samples])
    alt = np.array([s.altitude_m for s in samples])
    e, n, u = pymap3d.geodetic2enu(lat, lon, alt, datum.lat_deg, datum.lon_deg, datum.alt_m)
    return np.column_stack([e, n, u]) - (10.0, 20.0, 1.0)


def test_errors_and_covariances_per_state():
    spec, datum = Gnss(fix_reacquire_s=0.0), Datum()
    receiver = GnssReceiver(spec, datum, np.random.default_rng(1))
    fixed = _run(receiver, [24] * 3000)
    err = _enu_errors(fixed, datum)
    sigma_fix = 0.007 + 1e-6 * 1.0 * 1000.0  # 7 mm + 1 ppm of a 1 km baseline
    np.testing.assert_allclose(np.std(err, axis=0), [sigma_fix, sigma_fix, 2 * sigma_fix], rtol=0.1)
    np.testing.assert_allclose(
        fixed[0].position_cov, np.diag([sigma_fix**2] * 2 + [(2 * sigma_fix) ** 2])
    )
    assert {s.status for s in fixed} == {2} and {s.cov_type for s in fixed} == {2}

    single = _run(receiver, [4] * 8000, t0=1000.0)  # 1600 s, >> the 30 s correlation time
    err = _enu_errors(single, datum)
    np.testing.assert_allclose(np.std(err[:, :2], axis=0), 2.5, rtol=0.25)
    assert {s.status for s in single} == {0}
    floats = _run(receiver, [5] * 50 + [6] * 50, t0=5000.0)
    sig = np.sqrt([s.position_cov[0, 0] for s in floats])
    assert sig[0] == pytest.approx(1.0) and sig[-1] == pytest.approx(0.6)
    lost = _run(receiver, [2], t0=6000.0)[0]
    assert lost.status == -1 and np.isnan(lost.latitude_deg)


def test_fix_drops_under_the_canopy_and_returns_in_the_headland(tmp_path: Path):
    scenario = scenario_from_dict({
        "vineyard": {"rows": {"length_m": 20.0},
                     "canopy_cover": [{"gap": 0, "x_start_m": 8.0, "x_end_m": 14.0}]},
        "plan": {"kind": "straight", "start_x_m": -4.0, "distance_m": 29.0, "speed_m_s": 1.0},
        "sensors": {"camera": {"enabled": False}, "lidar": {"enabled": False},
                    "imu": {"enabled": False}, "wheels": {"enabled": False},
                    "ground_truth": {"rate_hz": 5.0}},
        "duration_s": 32.0,
    })  # fmt: skip
    run_scenario(scenario, tmp_path / "run")
    fixes, xs = [], []
    for message in read_samples(tmp_path / "run", [SIM_TOPICS.gnss, SIM_TOPICS.ground_truth]):
        topic, sample = message.topic, message.sample
        if topic == SIM_TOPICS.gnss:
            fixes.append(fix_quality_of(sample))
        else:
            xs.append(sample.position_xyz[0])
    q, x = np.array(fixes), np.array(xs)
    t = np.arange(x.size) / 5.0
    open_alley = (x > 1.5) & (x < 3.5) & (t > 5.0)
    under = (x > 9.5) & (x < 12.5)
    headland = x > 23.5
    assert open_alley.any() and under.any() and headland.any()
    assert set(q[open_alley]) == {4}
    assert set(q[under]) == {0}
    assert set(q[headland]) == {4}
