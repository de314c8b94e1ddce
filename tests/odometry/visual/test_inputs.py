"""RGB-D frame assembly: pairing by stamp, conversions, and what is rejected and counted."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from vinenav.errors import InputError
from vinenav.io import tum_rgbd
from vinenav.odometry.visual.inputs import (
    FrameChecker,
    StampPairer,
    depth_m_from_image,
    gray_from_image,
)
from vinenav.types import ImageSample


def _img(stamp: float, encoding: str = "16UC1", shape: tuple[int, int] = (4, 6)) -> ImageSample:
    if encoding == "16UC1":
        data = np.full(shape, 1500, np.uint16)
    elif encoding == "32FC1":
        data = np.full(shape, 1.5, np.float32)
    else:
        data = np.zeros((*shape, 3), np.uint8)
    return ImageSample(stamp, "cam", encoding, data)


def test_pairer_takes_nearest_depth_once_and_reports_missing():
    pairer = StampPairer(0.02)
    out = []
    stream = [
        ("c", 1.000), ("d", 1.001), ("c", 1.033), ("d", 1.034), ("d", 1.050),
        ("c", 1.100), ("c", 1.133), ("d", 1.140), ("d", 1.300),
    ]  # fmt: skip
    for kind, stamp in stream:
        img = _img(stamp, "rgb8" if kind == "c" else "16UC1")
        out += pairer.push_colour(img) if kind == "c" else pairer.push_depth(img)
    out += pairer.finish()
    got = [(c.stamp_s, None if d is None else d.stamp_s) for c, d in out]
    assert got == [(1.0, 1.001), (1.033, 1.034), (1.1, None), (1.133, 1.14)]


def test_depth_conversions_and_bad_encodings():
    np.testing.assert_allclose(depth_m_from_image(_img(0.0, "16UC1")), 1.5)
    np.testing.assert_allclose(depth_m_from_image(_img(0.0, "32FC1")), 1.5)
    nan = ImageSample(0.0, "cam", "32FC1", np.array([[np.nan, -1.0, 2.0]], np.float32))
    assert depth_m_from_image(nan).tolist() == [[0.0, 0.0, 2.0]]
    with pytest.raises(InputError, match="depth encoding 'rgb8'"):
        depth_m_from_image(_img(0.0, "rgb8"), "/depth")
    bgr = ImageSample(
        0.0, "cam", "bgr8", np.dstack([np.full((2, 2), v, np.uint8) for v in (255, 0, 0)])
    )
    assert gray_from_image(bgr).tolist() == [[29, 29], [29, 29]]  # 0.114 · 255 (blue)
    with pytest.raises(InputError, match="colour encoding"):
        gray_from_image(ImageSample(0.0, "cam", "yuv422", np.zeros((2, 2), np.uint8)))


def test_checker_counts_every_rejection():
    checker = FrameChecker()
    gray = np.zeros((4, 6), np.uint8)
    depth = np.ones((4, 6), np.float32)
    assert checker.frame(1.0, gray, depth) is not None
    assert checker.frame(1.0, gray, depth) is None  # duplicate stamp
    assert checker.frame(0.9, gray, depth) is None  # going back in time
    assert checker.frame(1.1, gray, None) is None  # no depth
    assert checker.frame(1.2, gray, np.ones((3, 6), np.float32)) is None  # size mismatch
    assert checker.frame(1.3, gray, np.zeros((4, 6), np.float32)) is not None  # kept, flagged
    assert dict(checker.counts) == {
        "colour_images": 6, "frames": 2, "duplicate_stamp": 2, "missing_depth": 1,
        "size_mismatch": 1, "empty_depth": 1,
    }  # fmt: skip


def test_tum_folder_association_file_and_lists_agree(shared_data, tmp_path):
    folder = shared_data / "tum_fr1_rpy_head"
    from_file = tum_rgbd.read_folder(folder)
    assert len(from_file) == 60
    for name in ("rgb.txt", "depth.txt"):
        shutil.copy(folder / name, tmp_path / name)
    from_lists = tum_rgbd.read_folder(tmp_path)
    assert [(e.rgb_stamp_s, e.depth_stamp_s) for e in from_lists[:60]] == [
        (e.rgb_stamp_s, e.depth_stamp_s) for e in from_file
    ]
    depth = tum_rgbd.read_depth(from_file[0])
    assert depth is not None and depth.encoding == "32FC1"
    assert 0.5 < float(np.median(depth.data[depth.data > 0])) < 3.0  # metres (factor 5000)
    rgb = tum_rgbd.read_rgb(from_file[0])
    assert rgb.data.shape == (480, 640, 3) and rgb.encoding == "rgb8"


def test_tum_lists_without_depth_and_malformed_lines(tmp_path):
    (tmp_path / "rgb.txt").write_text("# colour\n1.0 rgb/1.png\n2.0 rgb/2.png\n")
    (tmp_path / "depth.txt").write_text("1.005 depth/1.png\n")
    entries = tum_rgbd.read_folder(tmp_path)
    assert [e.depth_stamp_s for e in entries] == [1.005, None]
    (tmp_path / "rgb.txt").write_text("1.0 rgb/1.png\nnot-a-stamp rgb/2.png\n")
    with pytest.raises(InputError, match=r"rgb.txt:2"):
        tum_rgbd.read_folder(tmp_path)
    with pytest.raises(InputError, match="not a TUM RGB-D folder"):
        tum_rgbd.read_folder(tmp_path / "nothing")


def test_pairer_decides_an_exact_stamp_at_once_with_the_pair_it_would_wait_for():
    stream = [("c", 1.0), ("d", 1.0), ("d", 1.033), ("c", 1.033), ("c", 1.066), ("d", 1.07),
              ("d", 1.1), ("c", 1.1), ("c", 1.2)]  # fmt: skip
    pairer = StampPairer(0.02)
    decided_at = []
    out = []
    for i, (kind, stamp) in enumerate(stream):
        img = _img(stamp, "rgb8" if kind == "c" else "16UC1")
        new = pairer.push_colour(img) if kind == "c" else pairer.push_depth(img)
        decided_at += [i] * len(new)
        out += new
    out += pairer.finish()
    got = [(c.stamp_s, None if d is None else d.stamp_s) for c, d in out]
    assert got == [(1.0, 1.0), (1.033, 1.033), (1.066, 1.07), (1.1, 1.1), (1.2, None)]
    # exact stamps at the second image of each pair; 1.066 waits for a depth past 1.086
    assert decided_at == [1, 3, 6, 7]
