"""Sensor bags: written as rosbag2 MCAP (BagWriter) and read back (ROS 1, ROS 2 sqlite3/MCAP,
real data)."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from tests.io.rosbag.test_convert import assert_same_sample, example_samples
from vinenav.errors import InputError
from vinenav.io.rosbag import convert, msgtypes
from vinenav.io.rosbag.msgtypes import Sample
from vinenav.io.rosbag.read import (
    list_topics,
    read_bag_metadata,
    read_samples,
    read_static_transforms,
)
from vinenav.io.rosbag.time import nanoseconds_from_seconds, time_from_seconds
from vinenav.io.rosbag.write import BagWriter
from vinenav.types import ImageSample, ImuSample, LaserScanSample, StaticTransform

T0 = 1_700_000_000.0

TRANSFORMS = [
    StaticTransform("base_link", "imu_link", np.array([0.0, -0.3, 0.52]), np.full(4, 0.5)),
    StaticTransform("base_link", "laser", np.array([0.45, 0.0, 0.61]), np.array([0, 0, 0, 1.0])),
]


def _recording(n: int) -> list[tuple[str, Sample]]:
    """``n`` rounds of one sample of every type, 0.1 s apart, topics interleaved in stamp order."""
    rng = np.random.default_rng(7)
    out: list[tuple[str, Sample]] = []
    for k in range(n):
        for j, (topic, sample) in enumerate(example_samples(T0 + 0.1 * k, rng).items()):
            # distinct stamps per topic so the log-time order is unique
            out.append((topic, _restamp(sample, T0 + 0.1 * k + 0.001 * j)))
    return out


def _pairs(path: Path, topics: list[str] | None = None) -> list[tuple[str, Sample]]:
    """``(topic, sample)`` of every message :func:`read_samples` yields."""
    return [(m.topic, m.sample) for m in read_samples(path, topics)]


def _restamp(sample: Sample, stamp_s: float) -> Sample:
    return dataclasses.replace(sample, stamp_s=stamp_s)


def _write(path: Path, recording: list[tuple[str, Sample]], **kwargs: Any) -> None:
    with BagWriter(path, **kwargs) as bag:
        bag.write_static_transforms(TRANSFORMS)
        for topic, sample in recording:
            bag.write(topic, sample)


@pytest.mark.parametrize("compress", [False, True])
def test_every_type_round_trips_through_mcap_in_log_time_order(tmp_path: Path, compress: bool):
    recording = _recording(4)
    bag = tmp_path / "run"
    _write(bag, recording, metadata={"scenario": "straight_9m", "seed": "3"}, compress=compress)

    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "run.mcap"]
    assert not [p for p in tmp_path.iterdir() if p.name != "run"]  # staging removed
    back = _pairs(bag)
    assert [topic for topic, _ in back] == [topic for topic, _ in recording]
    for (_, got), (_, want) in zip(back, recording, strict=True):
        assert_same_sample(got, want)
    assert read_bag_metadata(bag) == {"scenario": "straight_9m", "seed": "3"}
    statics = read_static_transforms(bag)
    assert len(statics) == 2
    for got, want in zip(statics, TRANSFORMS, strict=True):
        assert_same_sample(got, want)
    types = list_topics(bag)
    assert types["/tf_static"] == "tf2_msgs/msg/TFMessage"
    assert types["/camera/color/image_raw"] == "sensor_msgs/msg/Image"
    assert types["/gps/fix"] == "sensor_msgs/msg/NavSatFix"


def test_metadata_yaml_is_what_ros2_humble_parses(tmp_path: Path):
    bag = tmp_path / "run"
    _write(bag, _recording(2))
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 8
    assert info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["run.mcap"]
    assert info["message_count"] == 2 * 10 + 1
    assert info["starting_time"]["nanoseconds_since_epoch"] == 1_700_000_000 * 10**9
    by_topic = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert by_topic["/scan"]["message_count"] == 2
    static_qos = yaml.safe_load(by_topic["/tf_static"]["topic_metadata"]["offered_qos_profiles"])
    assert static_qos[0]["durability"] == 1  # transient local, as an int (Humble's encoding)
    for topic in by_topic.values():
        assert isinstance(topic["topic_metadata"]["offered_qos_profiles"], str)


def test_selected_topics_only_and_duplicates_ignored(tmp_path: Path):
    bag = tmp_path / "run"
    _write(bag, _recording(3))
    back = _pairs(bag, ["/scan", "/imu/data", "/scan"])
    assert [t for t, _ in back] == ["/imu/data", "/scan"] * 3
    assert isinstance(back[1][1], LaserScanSample)


def test_out_of_order_stamps_are_read_in_log_time_order(tmp_path: Path):
    rng = np.random.default_rng(3)
    scan = example_samples(0.0, rng)["/scan"]
    imu = example_samples(0.0, rng)["/imu/data"]
    stamps = 1.0 + 0.02 * rng.permutation(600)  # ~5 MiB of scans: several 1 MiB MCAP chunks
    with BagWriter(tmp_path / "late") as bag:
        for stamp in stamps:
            bag.write("/scan", _restamp(scan, float(stamp)))
            bag.write("/imu/data", _restamp(imu, float(stamp) + 0.001))
    back = [(topic, s.stamp_s) for topic, s in _pairs(tmp_path / "late")]
    # stamps come back as the float nearest their nanosecond (1.0 + 0.02 * 7 -> 1.14)
    written = [float(t) for t in stamps] + [float(t) + 0.001 for t in stamps]
    to_ns = nanoseconds_from_seconds
    assert [stamp for _, stamp in back] == sorted(to_ns(t) / 1e9 for t in written)
    assert back[14][1] == 1.14 != 1.0 + 0.02 * 7
    assert [topic for topic, _ in back[:2]] == ["/scan", "/imu/data"]


def _write_until(bag: Path, recording: list, stop: BaseException, at: int) -> None:
    with pytest.raises(type(stop)), BagWriter(bag) as writer:
        for n, (topic, sample) in enumerate(recording):
            if n == at:
                raise stop
            writer.write(topic, sample)


def test_interrupted_writer_leaves_a_valid_shorter_bag(tmp_path: Path):
    recording = _recording(5)
    bag = tmp_path / "run"
    _write_until(bag, recording, KeyboardInterrupt(), 17)  # Ctrl-C, SIGTERM or SIGHUP
    back = _pairs(bag)
    assert len(back) == 17
    for (_, got), (_, want) in zip(back, recording[:17], strict=True):
        assert_same_sample(got, want)
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_failed_writer_leaves_no_bag(tmp_path: Path):
    _write_until(tmp_path / "run", _recording(5), RuntimeError("front-end failed"), 17)
    assert list(tmp_path.iterdir()) == []


def test_static_transforms_wait_for_first_stamp_or_use_given_one(tmp_path: Path):
    rng = np.random.default_rng(4)
    imu = example_samples(T0, rng)["/imu/data"]
    with BagWriter(tmp_path / "a") as bag:
        bag.write_static_transforms(TRANSFORMS[:1])
        bag.write("/imu/data", imu)
        bag.write_static_transforms(TRANSFORMS[1:], stamp_s=T0 + 2.0)
    info = yaml.safe_load((tmp_path / "a" / "metadata.yaml").read_text())
    meta = info["rosbag2_bagfile_information"]
    assert meta["starting_time"]["nanoseconds_since_epoch"] == int(T0) * 10**9
    assert meta["duration"]["nanoseconds"] == 2 * 10**9
    assert [tf.child_frame for tf in read_static_transforms(tmp_path / "a")] == [
        "imu_link",
        "laser",
    ]
    odd = T0 + 0.123456789  # header stamp and log time of the deferred message = first stamp
    with BagWriter(tmp_path / "c") as bag:
        bag.write_static_transforms(TRANSFORMS)
        bag.write("/imu/data", _restamp(imu, odd))
    with AnyReader([tmp_path / "c"]) as reader:
        conns = reader.topics["/tf_static"].connections
        [(_, log_ns, raw)] = list(reader.messages(connections=conns))
        stamp = reader.deserialize(raw, msgtypes.TF_MESSAGE).transforms[0].header.stamp
    assert log_ns == nanoseconds_from_seconds(odd)
    assert (stamp.sec, stamp.nanosec) == time_from_seconds(odd)
    with BagWriter(tmp_path / "b") as bag:
        bag.write_static_transforms(TRANSFORMS)
    assert len(read_static_transforms(tmp_path / "b")) == 2
    assert read_static_transforms(tmp_path / "b", "/tf_other") == []


def test_existing_target_is_kept_unless_overwrite(tmp_path: Path):
    rng = np.random.default_rng(5)
    imu = example_samples(T0, rng)["/imu/data"]
    bag = tmp_path / "run"
    _write(bag, _recording(1))
    with pytest.raises(InputError, match="already exists"), BagWriter(bag):
        pass
    with BagWriter(bag, overwrite=True) as writer:
        writer.write("/only", imu)
    assert list_topics(bag) == {"/only": "sensor_msgs/msg/Imu"}
    assert [p.name for p in tmp_path.iterdir()] == ["run"]
    with pytest.raises(InputError, match="writes one bag"), writer:
        pass


def test_compression_shrinks_a_constant_image_stream(tmp_path: Path):
    frames = [
        ImageSample(T0 + k / 30, "cam", "mono8", np.full((480, 640), 7, np.uint8))
        for k in range(20)
    ]
    for compress in (False, True):
        with BagWriter(tmp_path / str(compress), compress=compress) as bag:
            for frame in frames:
                bag.write("/camera/mono", frame)
    plain = (tmp_path / "False" / "False.mcap").stat().st_size
    packed = (tmp_path / "True" / "True.mcap").stat().st_size
    assert plain > 20 * 480 * 640
    assert packed < plain / 100
    back = [s for _, s in _pairs(tmp_path / "True")]
    assert len(back) == 20
    assert_same_sample(back[-1], frames[-1])


def test_writer_errors_name_topic_and_field(tmp_path: Path):
    rng = np.random.default_rng(6)
    samples = example_samples(T0, rng)
    with BagWriter(tmp_path / "run") as bag:
        bag.write("/imu/data", samples["/imu/data"])
        with pytest.raises(InputError, match="topic holds sensor_msgs/msg/Imu") as info:
            bag.write("/imu/data", samples["/scan"])
        assert info.value.field == "/imu/data"
        bad = ImageSample(T0, "cam", "rgb8", np.zeros((4, 4), np.uint8))
        with pytest.raises(InputError, match="field 'data'") as info:
            bag.write("/camera/color/image_raw", bad)
        assert info.value.field == "/camera/color/image_raw"
        with pytest.raises(InputError, match="negative stamp"):
            bag.write("/imu/data", _restamp(samples["/imu/data"], -1.0))
    assert sum(1 for _ in read_samples(tmp_path / "run")) == 1
    with pytest.raises(InputError, match="not open"):
        bag.write("/imu/data", samples["/imu/data"])


def test_missing_topic_and_unsupported_type_are_named(tmp_path: Path):
    bag = tmp_path / "run"
    _write(bag, _recording(1))
    with pytest.raises(InputError, match="topics are: /camera") as info:
        _pairs(bag, ["/gps/fix", "/gnss"])
    assert info.value.path == str(bag)
    assert info.value.field == "/gnss"
    with pytest.raises(
        InputError, match=r"tf2_msgs/msg/TFMessage \(read it with read_static_transforms\)"
    ):
        _pairs(bag, ["/tf_static"])
    assert "/tf_static" not in {t for t, _ in _pairs(bag)}  # skipped when reading all
    with pytest.raises(InputError, match="expected tf2_msgs/msg/TFMessage"):
        read_static_transforms(bag, "/scan")
    with pytest.raises(InputError, match="no such bag"):
        _pairs(tmp_path / "absent")


def test_truncated_mcap_raises_input_error_with_path(tmp_path: Path):
    bag = tmp_path / "run"
    _write(bag, _recording(6))
    storage = bag / "run.mcap"
    data = storage.read_bytes()
    for keep in (len(data) // 2, len(data) - 40, 20):
        broken = tmp_path / f"cut{keep}"
        shutil.copytree(bag, broken)
        (broken / "run.mcap").unlink()
        (broken / f"cut{keep}.mcap").write_bytes(data[:keep])
        text = (broken / "metadata.yaml").read_text().replace("run.mcap", f"cut{keep}.mcap")
        (broken / "metadata.yaml").write_text(text)
        with pytest.raises(InputError) as info:
            _pairs(broken)
        assert info.value.path == str(broken)
        assert "not a readable ROS bag" in str(info.value)
    garbage = tmp_path / "garbage.bag"
    garbage.write_bytes(b"#ROSBAG V2.0\n" + bytes(range(256)) * 8)
    with pytest.raises(InputError, match="not a readable ROS bag") as info:
        _pairs(garbage)
    assert info.value.path == str(garbage)


def test_ros2_sqlite3_bag_is_read(tmp_path: Path):
    store = get_typestore(Stores.ROS2_HUMBLE)
    samples = [s for t, s in _recording(3) if t == "/scan"]
    with Writer2(tmp_path / "db", version=8, storage_plugin=StoragePlugin.SQLITE3) as writer:
        conn = writer.add_connection("/scan", msgtypes.LASER_SCAN, typestore=store)
        for sample in samples:
            _, msg = convert.message_from_sample(sample)
            ns = nanoseconds_from_seconds(sample.stamp_s)
            writer.write(conn, ns, store.serialize_cdr(msg, msgtypes.LASER_SCAN))
    back = _pairs(tmp_path / "db")
    assert len(back) == 3
    for (_, got), want in zip(back, samples, strict=True):
        assert_same_sample(got, want)


def _ros1_message(store: Typestore, msgtype: str, sample: Sample) -> object:
    """The ROS 1 (noetic) message with the fields of the ROS 2 one ``message_from_sample`` built."""
    _, ros2 = convert.message_from_sample(sample)
    types = store.types

    def rebuild(value: object, typename: str) -> object:
        fields = dict(store.fielddefs[typename][1])
        kwargs = {}
        for name, (kind, detail) in fields.items():
            source = name.lower() if msgtype == msgtypes.CAMERA_INFO and len(name) == 1 else name
            if name == "seq":
                kwargs[name] = 0
            elif kind.name == "NAME":
                kwargs[name] = rebuild(getattr(value, source), detail)
            else:
                kwargs[name] = getattr(value, source)
        return types[typename](**kwargs)

    return rebuild(ros2, msgtype)


def test_ros1_bag_is_read_with_its_own_definitions(tmp_path: Path):
    store = get_typestore(Stores.ROS1_NOETIC)
    rng = np.random.default_rng(8)
    topics = [
        "/imu/data",
        "/odom",
        "/gps/fix",
        "/joint_states",
        "/scan",
        "/camera/color/camera_info",
        "/camera/color/image_raw",
    ]
    written = []
    with Writer1(tmp_path / "old.bag") as writer:
        conns = {}
        for k in range(3):
            samples = example_samples(T0 + k, rng)
            for topic in topics:
                msgtype = msgtypes.MSGTYPE_OF_SAMPLE[type(samples[topic])]
                if topic not in conns:
                    conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
                msg = _ros1_message(store, msgtype, samples[topic])
                writer.write(conns[topic], int(T0 + k) * 10**9, store.serialize_ros1(msg, msgtype))
                written.append((topic, samples[topic]))
    back = _pairs(tmp_path / "old.bag")
    assert sorted(t for t, _ in back) == sorted(t for t, _ in written)
    by_topic = {t: [s for tt, s in back if tt == t] for t in topics}
    for topic in topics:
        for got, want in zip(by_topic[topic], [s for t, s in written if t == topic], strict=True):
            assert_same_sample(got, want)
    assert read_bag_metadata(tmp_path / "old.bag") == {}


def test_real_ros1_bag_counts_and_first_imu(test_data: Path):
    bag = test_data / "robot_localization" / "test2.bag"
    counts: dict[str, int] = {}
    previous = -np.inf
    first_imu = None
    for topic, sample in _pairs(bag):
        counts[topic] = counts.get(topic, 0) + 1
        if first_imu is None and isinstance(sample, ImuSample):
            first_imu = sample
        previous = max(previous, sample.stamp_s)
    assert counts == {"/imu/data": 3061, "/jackal_velocity_controller/odom": 3060}
    assert first_imu is not None
    assert first_imu.stamp_s == 47.58
    assert first_imu.frame_id == "base_link"
    assert np.linalg.norm(first_imu.quat_xyzw) == pytest.approx(1.0, abs=1e-6)
    assert first_imu.linear_acceleration[2] == pytest.approx(9.70382752, abs=1e-8)
    assert read_static_transforms(bag) == []


def test_messages_logged_at_the_same_time_come_in_the_order_of_the_bags(tmp_path):
    """rosbags merges bags by log time with ties in memory-address order; a filter fed that way
    is not reproducible, so vinenav breaks ties by the order the bags are given."""
    from vinenav.io.rosbag.read import read_samples
    from vinenav.io.rosbag.write import BagWriter
    from vinenav.types import PoseSample

    def pose(stamp: float) -> PoseSample:
        return PoseSample(stamp, "map", np.zeros(3), np.array([0, 0, 0, 1.0]), np.eye(6))

    names = [f"bag{k}" for k in range(6)]
    for name in names:
        with BagWriter(tmp_path / name) as writer:
            for stamp in (0.0, 0.5, 1.0):
                writer.write(f"/{name}", pose(stamp))
    for order in (names, names[::-1], names[2:] + names[:2]):
        topics = [m.topic for m in read_samples([tmp_path / n for n in order], None)]
        assert topics == [f"/{n}" for n in order] * 3


def test_frame_ids_lose_their_leading_slash_when_read(tmp_path):
    """tf2's rule: '/gps' and 'gps' are one frame (robot_localization's navsat_transform
    publishes all-zero odometry on '/gps' without a word; vinenav reads it as 'gps')."""
    from vinenav.io.rosbag.read import read_samples, read_static_transforms
    from vinenav.io.rosbag.write import BagWriter
    from vinenav.types import OdometrySample, StaticTransform

    odom = OdometrySample(1.0, "/odom", "//base_link", np.zeros(3), np.array([0, 0, 0, 1.0]),
                          np.eye(6), np.zeros(3), np.zeros(3), np.eye(6))  # fmt: skip
    with BagWriter(tmp_path / "slashes") as writer:
        writer.write_static_transforms(
            [StaticTransform("/base_link", "/gps", np.ones(3), np.array([0, 0, 0, 1.0]))]
        )
        writer.write("/odom", odom)
    (sample,) = [m.sample for m in read_samples(tmp_path / "slashes", ["/odom"])]
    assert (sample.frame_id, sample.child_frame_id) == ("odom", "base_link")
    (tf,) = read_static_transforms(tmp_path / "slashes")
    assert (tf.parent_frame, tf.child_frame) == ("base_link", "gps")
