"""The streaming core without a transport: outputs, transforms, bad input, set_pose."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vinenav.filter_params import FilterParams, SensorParams
from vinenav.geometry import quat_from_rpy, rotation_from_quat
from vinenav.stream.core import StampedTransform, StreamConfigError, StreamCore
from vinenav.types import OdometrySample, PoseSample

TWIST = (False,) * 6 + (True, True, False, False, False, True) + (False,) * 3
POSE = (True, True, False, False, False, True) + (False,) * 9


def config(world: str = "odom", sensor_config=TWIST) -> FilterParams:
    return FilterParams(
        sensors=(SensorParams("odom0", "odom", "/odom", sensor_config),),
        frequency=10.0,
        world_frame=world,
    )


def odom(t: float, vx: float = 1.0, frame: str = "odom", x: float = 0.0) -> OdometrySample:
    return OdometrySample(
        t, frame, "base_link", np.array([x, 0.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0]),
        np.eye(6) * 0.01, np.array([vx, 0.0, 0.0]), np.zeros(3), np.eye(6) * 0.01,
    )  # fmt: skip


def drive(core: StreamCore, seconds: float, rate_hz: float = 50.0, t0: float = 0.0) -> None:
    for i in range(int(seconds * rate_hz)):
        t = t0 + i / rate_hz
        core.feed("/odom", odom(t), t)
        core.tick(t)


def test_outputs_carry_the_odom_to_base_link_transform():
    outputs = []
    core = StreamCore(config(), publish_tf=True, on_output=outputs.append)
    drive(core, 2.0)
    last = outputs[-1]
    assert last.transform is not None
    assert (last.transform.parent_frame, last.transform.child_frame) == ("odom", "base_link")
    np.testing.assert_allclose(last.transform.translation_xyz, last.state.state[0:3])
    assert last.transform.stamp_s == last.state.stamp_s
    assert last.state.state[0] == pytest.approx(last.state.stamp_s, abs=0.05)  # 1 m/s from 0


def test_map_world_frame_publishes_map_to_odom_from_the_latest_odom_transform():
    outputs, warnings = [], []
    core = StreamCore(
        config("map", POSE), publish_tf=True, on_output=outputs.append, warn=warnings.append
    )
    core.feed("/odom", odom(0.0, frame="map", x=5.0), 0.0)
    core.tick(0.2)
    assert outputs and outputs[-1].transform is None and len(warnings) == 1
    yaw = 0.3
    odom_base = StampedTransform(
        0.2, "odom", "base_link", np.array([1.0, 2.0, 0.0]), quat_from_rpy(0, 0, yaw)
    )
    core.feed_odom_transform(odom_base)
    core.feed("/odom", odom(0.3, frame="map", x=5.0), 0.3)
    core.tick(0.5)
    tf = outputs[-1].transform
    assert tf is not None and (tf.parent_frame, tf.child_frame) == ("map", "odom")
    # T_map_odom · T_odom_base = T_map_base (x = 5, no rotation)
    c, s = math.cos(yaw), math.sin(yaw)
    R_odom_base = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    R_map_odom = rotation_from_quat(tf.quat_xyzw)
    np.testing.assert_allclose(R_map_odom @ R_odom_base, np.eye(3), atol=1e-9)
    np.testing.assert_allclose(
        R_map_odom @ [1.0, 2.0, 0.0] + tf.translation_xyz, [5, 0, 0], atol=1e-6
    )


@pytest.mark.parametrize(
    ("frames", "world"), [(("map", "map", "base_link"), "map"), (("map", "odom", "base_link"), "x")]
)
def test_frames_robot_localization_refuses_raise(frames, world):
    cfg = FilterParams(
        sensors=config().sensors,
        map_frame=frames[0],
        odom_frame=frames[1],
        base_link_frame=frames[2],
        world_frame=world,
    )
    with pytest.raises(StreamConfigError):
        StreamCore(cfg, publish_tf=True)
    StreamCore(cfg, publish_tf=False)  # offline replays publish no transform


def test_bad_input_is_counted_and_said_once_and_the_output_goes_on():
    outputs, warnings = [], []
    core = StreamCore(config(), on_output=outputs.append, warn=warnings.append, silence_s=0.5)
    drive(core, 1.0)
    bad = odom(1.0)
    bad.twist_cov[0, 0] = math.nan
    core.feed("/odom", bad, 1.0)
    core.feed("/odom", odom(1.01, frame="/odom"), 1.01)
    core.feed("/odom", odom(1.02, frame="/odom"), 1.02)
    core.feed("/odom", odom(0.5), 1.03)  # backwards
    n = len(outputs)
    for t in np.arange(1.05, 3.0, 0.1):  # silence: the timer keeps ticking
        core.tick(float(t))
    assert len(outputs) > n + 10
    (diag,) = core.diagnostics()
    assert diag.level == 1 and "silent" in diag.message
    values = diag.values
    assert values["nan_covariance"] == 1
    assert values["leading_slash_frame"] == 2
    assert values["stamp_backwards"] == 1
    assert values["stopped"] == 1
    assert len(warnings) == 4  # one per kind
    drive(core, 0.2, t0=3.0)
    core.tick(5.0)
    assert core.diagnostics()[0].values["stopped"] == 2


def test_set_pose_restarts_the_filter_at_the_pose():
    outputs = []
    core = StreamCore(config(), on_output=outputs.append)
    drive(core, 1.0)
    pose = PoseSample(
        1.0, "odom", np.array([10.0, -2.0, 0.0]), quat_from_rpy(0, 0, 1.0), np.eye(6) * 0.5
    )
    core.set_pose(pose, 1.0)
    core.feed("/odom", odom(0.99), 1.0)  # older than the pose: dropped
    core.tick(1.15)
    state = outputs[-1].state
    assert state.stamp_s == 1.0
    np.testing.assert_allclose(state.state[[0, 1, 5]], [10.0, -2.0, 1.0], atol=1e-12)
    assert state.covariance[0, 0] == 0.5 and state.covariance[6, 6] == 1e-6
    assert core.localizer.stats["odom0"].stale == 1


@pytest.mark.parametrize("first_jitter_s", [0.0, 0.003])
def test_a_timer_event_publishes_what_arrived_before_it(first_jitter_s):
    """Live, the cycle due at a timer event runs at that event (robot_localization's periodic
    update): every measurement is published by the first event after its arrival, whatever
    the events' jitter. The clock-driven ``tick`` anchors its cycles at the first event and
    runs each once the clock has passed it: one event late whenever an event's jitter is
    below the first one's (the node's extra period of latency before ``on_timer``)."""
    period = 0.01  # a 100 Hz timer and filter; a 100 Hz sensor arriving 1 ms before each event
    for use_timer in (True, False):
        rng = np.random.default_rng(0)
        outputs = []
        cfg = FilterParams(sensors=config().sensors, frequency=100.0, world_frame="odom")
        core = StreamCore(
            cfg, on_output=outputs.append, timer_period_s=period if use_timer else None
        )
        published_at: dict[float, float] = {}
        for k in range(200):
            if k > 0:  # the timer starts before the first message
                stamp = k * period - 0.001
                n = len(outputs)
                core.feed("/odom", odom(stamp), stamp)
                for out in outputs[n:]:  # (cycles a message's arrival ran)
                    published_at.setdefault(out.state.stamp_s, stamp)
            jitter = first_jitter_s if k == 0 else float(rng.uniform(0.0, 0.002))
            event = k * period + jitter
            n = len(outputs)
            core.on_timer(event) if use_timer else core.tick(event)
            for out in outputs[n:]:
                published_at.setdefault(out.state.stamp_s, event)
        waits = np.array([at - stamp for stamp, at in published_at.items()])
        if use_timer:
            assert len(published_at) == 199
            assert np.max(waits) <= 0.001 + 0.002 + 1e-9  # 1 ms plus the event's jitter
        elif first_jitter_s:  # about one period later: the next event, or the next arrival
            assert np.median(waits) >= 0.008, np.median(waits)
        else:
            assert np.max(waits) <= 0.001 + 0.002 + 1e-9
