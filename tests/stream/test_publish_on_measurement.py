"""``publish_on_measurement``: a state at each message's arrival, the filter's math unchanged.

A robot's three sensors (wheel odometry 50 Hz, IMU 100 Hz, GNSS position 5 Hz) with a silence
(no message for 0.5 s, then only GNSS for 1 s: the sensor_timeout predictions run), arriving in
stamp order 0-2 ms after their stamps (the GNSS-only fixes 25 ms after theirs: longer than the
sensor timeout, so an event's state is older than a timeout when the next cycle comes). Every
state the periodic (robot_localization) mode publishes must be published by the event mode too,
bit for bit, and the event mode's other states must be those at the messages' stamps.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import yaml

from vinenav.filter_params import FilterParams, SensorParams
from vinenav.fusion.localizer import FilteredState
from vinenav.geometry import quat_from_rpy
from vinenav.io.rl_params import read_rl_params
from vinenav.io.rosbag.read import read_sensor_messages
from vinenav.io.rosbag.write import BagWriter
from vinenav.pipeline.fuse import FuseRequest, run_fuse
from vinenav.pipeline.node import NodeRequest, prepare_node
from vinenav.stream.core import StreamCore
from vinenav.types import ImuSample, OdometrySample, PoseSample

F, T = False, True
ODOM_CONFIG = (F,) * 6 + (T, T, F, F, F, T) + (F,) * 3
IMU_CONFIG = (F,) * 5 + (T,) + (F,) * 5 + (T, T, F, F)
POSE_CONFIG = (T, T) + (F,) * 13
SENSORS = (
    SensorParams("odom0", "odom", "/wheel/odom", ODOM_CONFIG),
    SensorParams("imu0", "imu", "/imu/data", IMU_CONFIG),
    SensorParams("pose0", "pose", "/gnss/pose", POSE_CONFIG),
)
SPEED_M_S, YAW_RATE_RAD_S = 0.4, 0.1
Message = tuple[str, object, float]  # topic, sample, arrival (s)


def robot_stream(seed: int = 0, duration_s: float = 6.0) -> list[Message]:
    """The three sensors' messages in arrival order (= stamp order: the stamps of two messages
    are at least 3 ms apart, and each arrives 0-2 ms after its stamp; alone, GNSS 25 ms)."""
    rng = np.random.default_rng(seed)
    out: list[tuple[float, str, object]] = []

    def silent(t: float, topic: str) -> bool:
        return 3.0 <= t < 3.5 or (3.5 <= t < 4.5 and topic != "/gnss/pose")

    for k in range(int(duration_s * 100)):
        t = k * 0.01
        if not silent(t, "/imu/data"):
            yaw = YAW_RATE_RAD_S * t + rng.normal(0, 0.01)
            out.append((t, "/imu/data", ImuSample(
                t, "base_link", quat_from_rpy(0.0, 0.0, yaw), np.eye(3) * 1e-4,
                np.array([0.0, 0.0, YAW_RATE_RAD_S + rng.normal(0, 0.01)]), np.eye(3) * 1e-4,
                np.array([rng.normal(0, 0.05), 0.0, 9.81]), np.eye(3) * 0.01,
            )))  # fmt: skip
        t_odom = 0.02 * (k // 2) + 0.003
        if k % 2 == 0 and not silent(t_odom, "/wheel/odom"):
            out.append((t_odom, "/wheel/odom", OdometrySample(
                t_odom, "odom", "base_link", np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]),
                np.eye(6), np.array([SPEED_M_S + rng.normal(0, 0.01), 0.0, 0.0]),
                np.array([0.0, 0.0, YAW_RATE_RAD_S + rng.normal(0, 0.01)]), np.eye(6) * 1e-3,
            )))  # fmt: skip
        t_gnss = 0.2 * (k // 20) + 0.007
        if k % 20 == 0 and not silent(t_gnss, "/gnss/pose"):
            xy = SPEED_M_S * t_gnss + rng.normal(0, 0.02, 2)
            out.append((t_gnss, "/gnss/pose", PoseSample(
                t_gnss, "odom", np.array([xy[0], xy[1], 0.0]), np.array([0.0, 0.0, 0.0, 1.0]),
                np.eye(6) * 4e-4,
            )))  # fmt: skip
    out.sort(key=lambda item: item[0])
    return [
        (topic, sample, t + (0.025 if silent(t, "") else float(rng.uniform(0.0, 0.002))))
        for t, topic, sample in out
    ]


def filter_params(**changes) -> FilterParams:
    return replace(FilterParams(sensors=SENSORS, frequency=50.0, two_d_mode=True), **changes)


def replay(config: FilterParams, messages: list[Message]) -> tuple[list[FilteredState], StreamCore]:
    """As ``vinenav fuse`` runs a recording: messages at their arrival, then the end."""
    outputs: list[FilteredState] = []
    core = StreamCore(config, on_output=lambda out: outputs.append(out.state))
    for topic, sample, arrival in messages:
        core.feed(topic, sample, arrival)
    core.finish()
    return outputs, core


def live(
    config: FilterParams, messages: list[Message], period_s: float = 0.02, seed: int = 1
) -> tuple[list[tuple[FilteredState, float, str]], StreamCore]:
    """As the node runs: timer events every ``period_s`` (0-3 ms of jitter) between the
    arrivals; each output with the time of the call that published it and which call it was
    (``timer`` or ``feed``)."""
    rng = np.random.default_rng(seed)
    end = messages[-1][2] + 0.1
    events = [k * period_s + float(rng.uniform(0.0, 0.003)) for k in range(int(end / period_s))]
    calls = sorted([(t, "timer", None) for t in events] + [(m[2], "feed", m) for m in messages],
                   key=lambda call: call[0])  # fmt: skip
    outputs: list[tuple[FilteredState, float, str]] = []
    now: list = [0.0, ""]
    core = StreamCore(
        config,
        on_output=lambda out: outputs.append((out.state, now[0], now[1])),
        timer_period_s=period_s,
    )
    for t, what, message in calls:
        now[:] = t, what
        if message is None:
            core.on_timer(t)
        else:
            core.feed(message[0], message[1], t)
    return outputs, core


def by_stamp(states: list[FilteredState]) -> dict[float, FilteredState]:
    stamps = [s.stamp_s for s in states]
    assert len(set(stamps)) == len(stamps)  # (no stamp is published twice)
    return {s.stamp_s: s for s in states}


def check_same_math(
    periodic: list[FilteredState], event: list[FilteredState], messages, atol: float = 0.0
) -> None:
    """Every periodic state is an event state, bit for bit (to ``atol``); the event mode's other
    states are at message stamps; the periodic mode published predictions the event mode has
    too."""
    timer_states, event_states = by_stamp(periodic), by_stamp(event)
    message_stamps = {float(m[1].stamp_s) for m in messages}
    assert set(timer_states) <= set(event_states)
    for stamp, state in timer_states.items():
        want = event_states[stamp]
        np.testing.assert_allclose(state.state, want.state, rtol=0, atol=atol, err_msg=str(stamp))
        np.testing.assert_allclose(state.covariance, want.covariance, rtol=0, atol=atol)
    assert set(event_states) - set(timer_states) <= message_stamps
    predictions = set(timer_states) - message_stamps  # (sensor_timeout: during the silence)
    assert len(predictions) >= 10, len(predictions)
    assert len(event_states) > 2 * len(timer_states)  # 150 messages/s against 50 cycles/s


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"predict_to_current_time": True},
        {"filter_type": "ukf"},
        {"smooth_lagged_data": True, "history_length": 1.0},
    ],
    ids=str,
)
def test_a_replay_publishes_the_periodic_states_and_one_per_message(changes):
    messages = robot_stream()
    periodic, timer_core = replay(filter_params(**changes), messages)
    event, event_core = replay(filter_params(publish_on_measurement=True, **changes), messages)
    check_same_math(periodic, event, messages)
    assert event_core.localizer.counts() == timer_core.localizer.counts()
    if not changes:  # (no prediction to a cycle time: every message is fused in time but the
        # GNSS fixes of the silence and the first message after it: they arrive after a timeout
        # prediction past their stamps)
        stamps = {float(m[1].stamp_s) for m in messages if not 3.0 <= m[1].stamp_s <= 4.5}
        assert {s.stamp_s for s in event} >= stamps


@pytest.mark.parametrize("changes", [{}, {"predict_to_current_time": True}], ids=str)
def test_live_the_event_mode_runs_the_same_filter_and_publishes_at_each_arrival(changes):
    """The timer's events as the node's (jittered): the same states bit for bit, and each
    message's state is published by the call that fed the message, not by a later event."""
    messages = robot_stream(seed=2)
    periodic, _ = live(filter_params(**changes), messages)
    event, _ = live(filter_params(publish_on_measurement=True, **changes), messages)
    check_same_math([s for s, *_ in periodic], [s for s, *_ in event], messages)
    arrival_of = {float(m[1].stamp_s): m[2] for m in messages}
    at_message = [(s, at, call) for s, at, call in event if s.stamp_s in arrival_of]
    # each message newer than every state published before it arrived has its own state
    # (the timer's predictions make a message stamped before the event and arriving after it
    # late: in the silence, and with predict_to_current_time)
    in_time = {
        stamp
        for stamp, arrival in arrival_of.items()
        if stamp > max((s.stamp_s for s, at, _ in event if at < arrival), default=-1.0)
    }
    assert {s.stamp_s for s, _, _ in at_message} == in_time
    assert len(in_time) > 0.5 * len(messages)
    assert all(call == "feed" and at == arrival_of[s.stamp_s] for s, at, call in at_message)
    assert {call for _, _, call in periodic} == {"timer"}  # (it waits for the next event)
    # each message's first publication: at its arrival, against the next event's
    first = {"periodic": [], "event": []}
    for mode, outputs in (("periodic", periodic), ("event", event)):
        published = np.array([at for _, at, _ in outputs])
        stamps = np.array([s.stamp_s for s, _, _ in outputs])
        for stamp, arrival in arrival_of.items():
            first[mode].append(published[np.argmax(stamps >= stamp)] - arrival)
    assert max(first["event"]) == 0.0
    assert np.median(first["periodic"]) > 0.0


def test_an_output_is_published_inside_feed_and_a_timer_event_adds_none():
    config = filter_params(publish_on_measurement=True)
    outputs: list[FilteredState] = []
    core = StreamCore(config, on_output=lambda out: outputs.append(out.state), timer_period_s=0.02)
    (topic, sample, arrival), *rest = robot_stream()
    core.on_timer(arrival - 0.001)
    core.feed(topic, sample, arrival)  # initialises the filter: published at once
    assert [s.stamp_s for s in outputs] == [sample.stamp_s]
    core.on_timer(arrival + 0.005)  # nothing new: the event publishes nothing
    assert len(outputs) == 1
    topic, sample, arrival = rest[0]
    core.feed(topic, sample, arrival)
    assert [s.stamp_s for s in outputs][1:] == [sample.stamp_s]


def swapped_stream() -> tuple[list[Message], Message, Message]:
    """The robot's stream with one odometry message arriving just after the next IMU one."""
    messages = robot_stream()
    i = next(
        i
        for i, m in enumerate(messages)
        if m[2] > 1.0 and (m[0], messages[i + 1][0]) == ("/wheel/odom", "/imu/data")
    )
    odom, imu = messages[i], messages[i + 1]  # odometry at +3 ms, then the IMU at +10 ms
    messages[i : i + 2] = [(imu[0], imu[1], imu[2]), (odom[0], odom[1], imu[2] + 0.0001)]
    return messages, odom, imu


def test_a_message_arriving_after_a_newer_one_is_fused_late_in_event_mode_only():
    """The one difference: the periodic cycle sorts the two messages of one period by stamp,
    the event mode has fused the newer one already (robot_localization's rule for a late
    measurement: fused without prediction, no new state published for it)."""
    messages, odom, _ = swapped_stream()
    counts = {}
    for mode in (False, True):
        outputs, core = live(filter_params(publish_on_measurement=mode), messages)
        counts[mode] = core.localizer.counts()["odom0"]["late"]
        if mode:
            assert odom[1].stamp_s not in {s.stamp_s for s, *_ in outputs}
    assert counts == {False: 0, True: 1}


def test_with_smooth_lagged_data_the_event_mode_rewinds_to_the_periodic_states():
    """``smooth_lagged_data``: the late message makes the event mode rewind and fuse both in
    stamp order, so the states after the newer message's stamp are the periodic mode's again
    (to the last bit: 6e-17 found, from the rewind's restored state)."""
    messages, _, imu = swapped_stream()
    changes = {"smooth_lagged_data": True, "history_length": 1.0}
    periodic, _ = live(filter_params(**changes), messages)
    event, core = live(filter_params(publish_on_measurement=True, **changes), messages)
    assert core.localizer.counts()["imu0"]["replayed"] >= 1
    after = [[s for s, *_ in out if s.stamp_s > imu[1].stamp_s] for out in (periodic, event)]
    check_same_math(after[0], after[1], messages, atol=1e-12)


def test_vinenav_fuse_replays_the_yaml_key_as_the_core_does(tmp_path):
    """``vinenav fuse`` on a recording of the stream, the YAML with and without the key."""
    messages = robot_stream()
    with BagWriter(tmp_path / "run") as writer:  # (record time = stamp)
        for topic, sample, _ in messages:
            writer.write(topic, sample)
    base = {
        "frequency": 50.0, "two_d_mode": True,
        "odom0": "/wheel/odom", "odom0_config": list(ODOM_CONFIG),
        "imu0": "/imu/data", "imu0_config": list(IMU_CONFIG),
        "pose0": "/gnss/pose", "pose0_config": list(POSE_CONFIG),
    }  # fmt: skip
    states = {}
    for mode in (False, True):
        params = tmp_path / f"p{mode}.yaml"
        params.write_text(yaml.safe_dump({**base, "publish_on_measurement": mode}))
        assert read_rl_params(params, strict=True).publish_on_measurement is mode
        out = tmp_path / f"out{mode}"
        run_fuse(FuseRequest(bag_paths=[tmp_path / "run"], params_path=params, out_bag=out))
        states[mode] = {
            m.sample.stamp_s: m.sample for m in read_sensor_messages([out], ["/odometry/filtered"])
        }
    assert set(states[False]) <= set(states[True])
    assert len(states[True]) > 2 * len(states[False])
    for stamp, periodic in states[False].items():
        event = states[True][stamp]
        for name in ("position_xyz", "quat_xyzw", "pose_cov", "linear_velocity", "twist_cov"):
            np.testing.assert_array_equal(getattr(periodic, name), getattr(event, name))


def test_the_node_flag_sets_the_key_on_every_filter(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump({"odom0": "/odom", "odom0_config": list(ODOM_CONFIG)}))
    (default,) = prepare_node(NodeRequest(path)).filters
    (flagged,) = prepare_node(NodeRequest(path, publish_on_measurement=True)).filters
    assert (default.publish_on_measurement, flagged.publish_on_measurement) == (False, True)
