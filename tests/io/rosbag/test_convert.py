"""Samples <-> ROS messages: exact values, stamps, GNSS fix quality, image decoding."""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from rosbags.typesys import Stores, get_typestore

from vinenav.errors import InputError
from vinenav.io.rosbag import msgtypes
from vinenav.io.rosbag.convert import (
    message_from_sample,
    sample_from_message,
    static_transforms_from_message,
    tf_message_from_static_transforms,
)
from vinenav.io.rosbag.images import IMAGE_ENCODINGS, pixels_from_image
from vinenav.io.rosbag.msgtypes import Sample
from vinenav.io.rosbag.time import (
    nanoseconds_from_seconds,
    seconds_from_time,
    time_from_seconds,
)
from vinenav.odometry.gnss import FixQuality, fix_quality_from_navsat, fix_quality_of
from vinenav.types import (
    CameraInfoSample,
    ImageSample,
    ImuSample,
    JointStateSample,
    LaserScanSample,
    NavSatFixSample,
    OdometrySample,
    PoseSample,
    StaticTransform,
    TwistSample,
)

HUMBLE = get_typestore(Stores.ROS2_HUMBLE)


def _spd(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.normal(size=(n, n))
    return a @ a.T + n * np.eye(n)


def _quat(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def _f32(*values: float) -> tuple[float, ...]:
    return tuple(float(np.float32(v)) for v in values)


def example_samples(stamp_s: float, rng: np.random.Generator) -> dict[str, Sample]:
    """One sample of every type, keyed by the topic a robot would publish it on."""
    imu_cov = _spd(rng, 3)
    imu_cov[0, 1] = np.nan  # NaN survives in a float64 covariance
    ranges = rng.uniform(0.1, 20.0, 541).astype(np.float32).astype(np.float64)
    ranges[[3, 7]] = np.inf
    ranges[11] = np.nan
    return {
        "/imu/data": ImuSample(
            stamp_s,
            "imu_link",
            _quat(rng),
            imu_cov,
            rng.normal(size=3),
            _spd(rng, 3),
            rng.normal(size=3),
            _spd(rng, 3),
        ),
        "/odom": OdometrySample(
            stamp_s,
            "odom",
            "base_link",
            rng.normal(size=3),
            _quat(rng),
            _spd(rng, 6),
            rng.normal(size=3),
            rng.normal(size=3),
            _spd(rng, 6),
        ),
        "/vo/pose": PoseSample(stamp_s, "map", rng.normal(size=3), _quat(rng), _spd(rng, 6)),
        "/vo/twist": TwistSample(
            stamp_s, "base_link", rng.normal(size=3), rng.normal(size=3), _spd(rng, 6)
        ),
        "/gps/fix": NavSatFixSample(
            stamp_s,
            "gps",
            37.9838 + rng.normal() * 1e-5,
            23.7275,
            150.25,
            2,
            np.diag([2e-4, 2e-4, 9e-4]),
            2,
            4,
        ),
        "/joint_states": JointStateSample(
            stamp_s,
            ("front_left_wheel", "front_right_wheel", "rear_left_wheel", "rear_right_wheel"),
            rng.normal(size=4),
            rng.normal(size=4),
        ),
        "/scan": LaserScanSample(
            stamp_s,
            "laser",
            *_f32(-2.35619449, 0.00872664626, 0.05, 20.0),
            ranges,
            np.float32(rng.uniform(0, 3000, 541)).astype(np.float64),
            *_f32(1 / 50 / 1081, 0.02),
        ),  # LaserScan fields are float32: values it holds exactly
        "/camera/color/camera_info": CameraInfoSample(
            stamp_s,
            "camera_color_optical_frame",
            640,
            480,
            np.array([[517.3, 0, 318.6], [0, 516.5, 255.3], [0, 0, 1]]),
            np.array([0.2624, -0.9531, -0.0054, 0.0026, 1.1633]),
        ),
        "/camera/color/image_raw": ImageSample(
            stamp_s,
            "camera_color_optical_frame",
            "rgb8",
            rng.integers(0, 256, (48, 64, 3), dtype=np.uint8),
        ),
        "/camera/depth/image_raw": ImageSample(
            stamp_s,
            "camera_depth_optical_frame",
            "16UC1",
            rng.integers(0, 65536, (48, 64), dtype=np.uint16),
        ),
    }


def assert_same_sample(actual: Any, expected: Any) -> None:
    """Field by field equality (arrays exactly, NaN equal to NaN, same image dtype).

    A NavSatFix read from a bag states no fix quality; its quality is the one its fields imply
    (:func:`~vinenav.odometry.gnss.fix_quality_of`), which must be the one written.
    """
    assert type(actual) is type(expected)
    for field in dataclasses.fields(expected):
        got, want = getattr(actual, field.name), getattr(expected, field.name)
        if field.name == "fix_quality" and got is None:
            got, want = fix_quality_of(actual), fix_quality_of(expected)
        if isinstance(want, np.ndarray):
            got = np.asarray(got)
            assert got.shape == want.shape, field.name
            if isinstance(expected, ImageSample):
                assert got.dtype == want.dtype
            np.testing.assert_array_equal(got, want, err_msg=field.name)
        else:
            assert got == want, field.name


def _round_trip(sample: Sample) -> Sample:
    """Through the CDR bytes a bag stores: sample -> message -> bytes -> message -> sample."""
    msgtype, msg = message_from_sample(sample)
    raw = HUMBLE.serialize_cdr(msg, msgtype)
    return sample_from_message(HUMBLE.deserialize_cdr(raw, msgtype), msgtype)


@pytest.mark.parametrize("topic", sorted(example_samples(0.0, np.random.default_rng(0))))
def test_every_type_survives_cdr_round_trip_exactly(topic: str):
    for seed in range(3):
        sample = example_samples(1_700_000_000.25 + seed, np.random.default_rng(seed))[topic]
        assert_same_sample(_round_trip(sample), sample)


# --- stamps --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("stamp_s", "expected"),
    [
        (0.0, (0, 0)),
        (1 / 1024, (0, 976_563)),  # exactly 976562.5 ns: half away from zero
        (3 / 1024, (0, 2_929_688)),  # exactly 2929687.5 ns
        (-1 / 1024, (-1, 1_000_000_000 - 976_563)),  # -976562.5 ns -> -976563 ns
        (math.nextafter(1.0, 0.0), (1, 0)),  # rounds up across the second
        (1.0, (1, 0)),
        (1e-9, (0, 1)),
        (4.999999999e-10, (0, 0)),
        (1_700_000_000.5, (1_700_000_000, 500_000_000)),
        (2.0**31 - 1, (2**31 - 1, 0)),
    ],
)
def test_time_from_seconds_rounds_exact_value_half_away(stamp_s: float, expected: tuple[int, int]):
    assert time_from_seconds(stamp_s) == expected


@pytest.mark.parametrize("bad", [math.nan, math.inf, 2.0**31, -(2.0**31) - 1])
def test_time_from_seconds_rejects_unrepresentable(bad: float):
    with pytest.raises(InputError, match="stamp"):
        time_from_seconds(bad)


@given(st.floats(min_value=-1e9, max_value=2e9, allow_nan=False))
def test_nanoseconds_are_the_nearest_integer(stamp_s: float):
    exact = Fraction(stamp_s) * 10**9
    ns = nanoseconds_from_seconds(stamp_s)
    assert abs(exact - ns) <= Fraction(1, 2)
    if abs(exact - ns) == Fraction(1, 2):
        assert abs(ns) > abs(exact)


@given(st.integers(min_value=0, max_value=2**22 - 1), st.integers(0, 999_999_999))
def test_time_survives_float_round_trip_below_2_pow_22_s(sec: int, nanosec: int):
    assert time_from_seconds(seconds_from_time(sec, nanosec)) == (sec, nanosec)


@given(st.floats(min_value=2.0**23, max_value=2.0**31 - 1))
def test_float_stamps_from_2_pow_23_s_survive_time_round_trip(stamp_s: float):
    assert seconds_from_time(*time_from_seconds(stamp_s)) == stamp_s


def test_seconds_from_time_is_correctly_rounded():
    sec, nanosec = 1_700_000_000, 123_456_789
    assert seconds_from_time(sec, nanosec) == float(Fraction(sec * 10**9 + nanosec, 10**9))


# --- GNSS quality in NavSatStatus -----------------------------------------------------------------


def _fix(quality: int, std_m: float, cov_type: int = 2) -> NavSatFixSample:
    cov = np.diag([std_m**2, (0.8 * std_m) ** 2, (2 * std_m) ** 2])
    return NavSatFixSample(10.0, "gps", 38.0, 23.8, 120.0, 0, cov, cov_type, quality)


@pytest.mark.parametrize(
    ("quality", "std_m", "status", "read_quality"),
    [
        (4, 0.014, 2, 4),  # RTK fixed, ~1.4 cm (Reach RS2 datasheet class)
        (4, 0.049, 2, 4),
        (5, 0.25, 2, 5),  # RTK float, decimetres
        (5, 0.051, 2, 5),
        (1, 2.5, 0, 1),
        (2, 0.8, 1, 2),
        (0, 10.0, -1, 0),
        (6, 5.0, 0, 1),  # dead reckoning cannot be told from a single fix
    ],
)
def test_fix_quality_maps_to_status_and_back(
    quality: int, std_m: float, status: int, read_quality: int
):
    _, msg = message_from_sample(_fix(quality, std_m))
    assert msg.status.status == status
    back = _round_trip(_fix(quality, std_m))
    assert isinstance(back, NavSatFixSample)
    assert (back.status, back.fix_quality) == (status, None)  # the raw fields only
    assert fix_quality_of(back) == read_quality


def test_rtk_quality_uses_largest_horizontal_axis_and_known_covariance():
    # 1 cm east, 6 cm along the NE diagonal's major axis: the ellipse is too wide for "fixed".
    cov = np.array([[0.0019, 0.0017, 0], [0.0017, 0.0019, 0], [0, 0, 1e-4]])
    assert fix_quality_from_navsat(2, cov, 3) == 5 == FixQuality.RTK_FLOAT
    assert fix_quality_from_navsat(2, np.diag([1e-4, 1e-4, 1e-4]), 0) == 5
    assert fix_quality_from_navsat(2, np.diag([1e-4, 1e-4, 1.0]), 2) == 4 == FixQuality.RTK_FIXED


def test_navsatfix_read_back_keeps_the_raw_fields_and_states_no_quality():
    cov = np.diag([0.49, 0.49, 1.96])
    fix = NavSatFixSample(10.0, "gps", 38.0, 23.8, 120.0, 1, cov, 1, None, 1 | 8)  # GPS+Galileo
    _, msg = message_from_sample(fix)
    assert (msg.status.status, msg.status.service) == (1, 9)  # no stated quality: own status
    back = _round_trip(fix)
    assert isinstance(back, NavSatFixSample)
    assert (back.status, back.service, back.cov_type, back.fix_quality) == (1, 9, 1, None)
    assert fix_quality_of(back) == FixQuality.DGPS


def test_stated_fix_quality_wins_over_the_inferred_one():
    stated_float = _fix(5, 0.01)  # a receiver says float although its covariance is small
    assert fix_quality_from_navsat(2, stated_float.position_cov, 2) == FixQuality.RTK_FIXED
    assert fix_quality_of(stated_float) == 5
    assert fix_quality_of(dataclasses.replace(stated_float, fix_quality=None, status=2)) == 4
    assert fix_quality_from_navsat(-2, stated_float.position_cov, 2) == FixQuality.INVALID


# --- images -------------------------------------------------------------------------------------


@pytest.mark.parametrize("encoding", sorted(IMAGE_ENCODINGS))
def test_images_round_trip_for_every_encoding(encoding: str):
    dtype, channels = IMAGE_ENCODINGS[encoding]
    rng = np.random.default_rng(1)
    shape = (5, 7, 3) if channels == 3 else (5, 7)
    if dtype is np.float32:
        data = rng.uniform(0.3, 10.0, shape).astype(np.float32)
        data[0, 0] = np.nan
    else:
        data = rng.integers(0, np.iinfo(dtype).max, shape, dtype=dtype)
    sample = ImageSample(3.5, "cam", encoding, data)
    back = _round_trip(sample)
    assert_same_sample(back, sample)
    assert isinstance(back, ImageSample)
    assert back.data.flags.c_contiguous and back.data.flags.writeable and back.data.flags.owndata


def _image_message(
    encoding: str, pixels: bytes, height: int, width: int, step: int, big: int
) -> Any:
    T = HUMBLE.types
    header = T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=1, nanosec=0), frame_id="cam"
    )
    return T["sensor_msgs/msg/Image"](
        header=header,
        height=height,
        width=width,
        encoding=encoding,
        is_bigendian=big,
        step=step,
        data=np.frombuffer(pixels, dtype=np.uint8),
    )


def test_image_decoding_honours_step_padding_and_big_endian():
    depth = np.array([[1000, 2000, 3000], [4000, 5000, 65535]], dtype=np.uint16)
    rows = [depth[r].astype(">u2").tobytes() + b"\xaa\xbb" for r in range(2)]  # 2 pad bytes
    msg = _image_message("16UC1", b"".join(rows), 2, 3, 8, 1)
    pixels = pixels_from_image(msg)
    assert pixels.dtype == np.dtype(np.uint16)  # native order
    np.testing.assert_array_equal(pixels, depth)


def test_image_writing_accepts_foreign_byte_order_and_strided_views():
    depth = np.arange(12, dtype=np.uint16).reshape(3, 4) * 1000
    sample = ImageSample(1.0, "cam", "16UC1", depth.astype(">u2"))
    back = _round_trip(sample)
    assert isinstance(back, ImageSample)
    assert back.data.dtype == np.dtype(np.uint16)
    np.testing.assert_array_equal(back.data, depth)
    rgb = np.arange(6 * 8 * 3, dtype=np.uint8).reshape(6, 8, 3)[::2, 1::3]  # not contiguous
    back = _round_trip(ImageSample(1.0, "cam", "bgr8", rgb))
    assert isinstance(back, ImageSample)
    np.testing.assert_array_equal(back.data, rgb)


def test_image_decoding_rejects_short_data_and_unknown_encoding():
    with pytest.raises(InputError, match="needs step >= 9"):
        pixels_from_image(_image_message("rgb8", bytes(18), 2, 3, 8, 0))
    with pytest.raises(InputError, match="bytes"):
        pixels_from_image(_image_message("rgb8", bytes(17), 2, 3, 9, 0))
    with pytest.raises(InputError, match="yuv422") as info:
        pixels_from_image(_image_message("yuv422", bytes(12), 2, 3, 6, 0))
    assert info.value.field == "encoding"


def test_writing_rejects_malformed_fields():
    rng = np.random.default_rng(2)
    imu = example_samples(1.0, rng)["/imu/data"]
    with pytest.raises(InputError) as info:
        message_from_sample(dataclasses.replace(imu, quat_xyzw=np.zeros(3)))
    assert info.value.field == "quat_xyzw"
    with pytest.raises(InputError) as info:
        message_from_sample(ImageSample(1.0, "cam", "rgb8", np.zeros((4, 4), dtype=np.uint8)))
    assert info.value.field == "data"
    with pytest.raises(InputError, match="cannot write a StaticTransform"):
        message_from_sample(StaticTransform("a", "b", np.zeros(3), np.array([0, 0, 0, 1.0])))  # type: ignore[arg-type]


# --- other message fields -------------------------------------------------------------------------


def test_camera_info_fills_projection_and_rectification():
    info = example_samples(2.0, np.random.default_rng(0))["/camera/color/camera_info"]
    assert isinstance(info, CameraInfoSample)
    _, msg = message_from_sample(info)
    np.testing.assert_array_equal(np.reshape(msg.p, (3, 4))[:, :3], info.K)
    np.testing.assert_array_equal(np.reshape(msg.p, (3, 4))[:, 3], 0.0)
    np.testing.assert_array_equal(np.reshape(msg.r, (3, 3)), np.eye(3))


def test_laser_scan_float32_fields_read_back_rounded_to_float32():
    scan = example_samples(2.0, np.random.default_rng(0))["/scan"]
    assert isinstance(scan, LaserScanSample)
    back = _round_trip(dataclasses.replace(scan, angle_increment_rad=0.1, ranges_m=np.full(3, 0.1)))
    assert isinstance(back, LaserScanSample)
    assert back.angle_increment_rad == float(np.float32(0.1)) != 0.1
    np.testing.assert_array_equal(back.ranges_m, np.float32(0.1))


def test_laser_scan_angle_max_is_last_beam():
    scan = example_samples(2.0, np.random.default_rng(0))["/scan"]
    assert isinstance(scan, LaserScanSample)
    _, msg = message_from_sample(scan)
    expected = scan.angle_min_rad + 540 * scan.angle_increment_rad
    assert msg.angle_max == pytest.approx(expected, abs=1e-6)


def test_static_transforms_round_trip():
    transforms = [
        StaticTransform("base_link", "imu_link", np.array([0.0, -0.3, 0.52]), np.full(4, 0.5)),
        StaticTransform("base_link", "laser", np.array([0.4, 0.0, 0.6]), np.array([0, 0, 0, 1.0])),
    ]
    msg = tf_message_from_static_transforms(transforms, 5.25)
    raw = HUMBLE.serialize_cdr(msg, msgtypes.TF_MESSAGE)
    back = static_transforms_from_message(HUMBLE.deserialize_cdr(raw, msgtypes.TF_MESSAGE))
    assert [tf.child_frame for tf in back] == ["imu_link", "laser"]
    assert msg.transforms[0].header.stamp.nanosec == 250_000_000
    for got, want in zip(back, transforms, strict=True):
        assert_same_sample(got, want)


def test_unsupported_message_type_is_named():
    with pytest.raises(InputError, match="sensor_msgs/msg/PointCloud2"):
        sample_from_message(object(), "sensor_msgs/msg/PointCloud2")
