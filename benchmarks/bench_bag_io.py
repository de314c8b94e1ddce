"""Throughput of raw-sensor bag I/O: vinenav samples to rosbag2 MCAP and back, messages per second.

Cases: 640x480 ``rgb8`` images (900 KiB each, what the simulated RGB-D camera records) and 1081-beam
LaserScans with intensities (an LMS111 at 0.25°). For each: ``BagWriter.write`` of samples, and
``read_samples`` back to samples; the baseline, in the same run, is rosbags alone on the same
messages (``serialize_cdr`` + ``Writer.write`` of prebuilt message objects; ``messages`` +
``deserialize_cdr``), i.e. the cost vinenav's conversions and checks add. Median of several runs,
bags in a temporary folder (the page cache, not the disk, is measured for reading).

Last line: ``bag_image_write_per_s <median messages/s> msg/s``.
"""

from __future__ import annotations

import shutil
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer

from vinenav.io.rosbag.convert import message_from_sample
from vinenav.io.rosbag.msgtypes import Sample
from vinenav.io.rosbag.open import humble_typestore
from vinenav.io.rosbag.read import read_samples
from vinenav.io.rosbag.time import nanoseconds_from_seconds
from vinenav.io.rosbag.write import BagWriter
from vinenav.types import ImageSample, LaserScanSample

REPEATS = 5
N_IMAGES = 150
N_SCANS = 5000


def images(n: int) -> list[Sample]:
    rng = np.random.default_rng(0)
    frame = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
    return [ImageSample(100.0 + k / 30, "camera", "rgb8", np.roll(frame, k, 1)) for k in range(n)]


def scans(n: int) -> list[Sample]:
    rng = np.random.default_rng(1)
    beams = 1081
    return [
        LaserScanSample(
            100.0 + k / 50,
            "laser",
            -2.35619449,
            0.00436332313,
            0.05,
            20.0,
            rng.uniform(0.05, 20.0, beams),
            rng.uniform(0, 3000, beams),
            1 / 50 / beams,
            0.02,
        )
        for k in range(n)
    ]


def vinenav_write(path: Path, topic: str, samples: list[Sample]) -> None:
    with BagWriter(path) as bag:
        for sample in samples:
            bag.write(topic, sample)


def vinenav_read(path: Path) -> int:
    return sum(1 for _ in read_samples(path))


def rosbags_write(path: Path, topic: str, messages: list[tuple[int, str, object]]) -> None:
    store = humble_typestore()
    with Writer(path, version=8, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(topic, messages[0][1], typestore=store)
        for ns, msgtype, msg in messages:
            writer.write(conn, ns, store.serialize_cdr(msg, msgtype))


def rosbags_read(path: Path) -> int:
    count = 0
    with AnyReader([path], default_typestore=humble_typestore()) as reader:
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            count += 1
    return count


def rate(run: Callable[[Path], object], bag: Path, n: int, fresh: bool) -> float:
    """Messages/s of one ``run(bag)``; ``fresh`` removes the bag first (writing)."""
    if fresh and bag.exists():
        shutil.rmtree(bag)
    start = time.perf_counter()
    run(bag)
    return n / (time.perf_counter() - start)


def case(name: str, topic: str, samples: list[Sample], folder: Path) -> float:
    """Print the median rates of one case (runs interleaved with the baseline's, so a busy
    machine slows both alike); return vinenav's write rate."""
    n = len(samples)
    prebuilt = [(nanoseconds_from_seconds(s.stamp_s), *message_from_sample(s)) for s in samples]
    base_bag, our_bag = folder / f"{name}_base", folder / f"{name}_ours"
    runs: dict[str, list[float]] = {"base_w": [], "ours_w": [], "base_r": [], "ours_r": []}
    for _ in range(REPEATS):
        runs["base_w"].append(rate(lambda p: rosbags_write(p, topic, prebuilt), base_bag, n, True))
        runs["ours_w"].append(rate(lambda p: vinenav_write(p, topic, samples), our_bag, n, True))
        runs["base_r"].append(rate(rosbags_read, base_bag, n, False))
        runs["ours_r"].append(rate(vinenav_read, our_bag, n, False))
    if vinenav_read(our_bag) != n:
        raise RuntimeError(f"{name}: the bag does not hold the {n} messages written")
    med = {key: statistics.median(values) for key, values in runs.items()}
    print(
        f"{name}: rosbags baseline write {med['base_w']:.1f} msg/s, read {med['base_r']:.1f} msg/s"
    )
    print(f"{name}: vinenav write {med['ours_w']:.1f} msg/s, read {med['ours_r']:.1f} msg/s")
    print(f"bag_{name}_read_per_s {med['ours_r']:.1f} msg/s")
    return med["ours_w"]


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        scan_write = case("scan", "/scan", scans(N_SCANS), folder)
        print(f"bag_scan_write_per_s {scan_write:.1f} msg/s")
        image_write = case("image", "/camera/color/image_raw", images(N_IMAGES), folder)
        print(f"bag_image_write_per_s {image_write:.1f} msg/s")


if __name__ == "__main__":
    main()
