"""``vinenav node``'s visual odometry: RGB-D topics in, ``odometry/vo`` out, the tracker in a
worker process so that neither the callbacks nor the filters ever wait for a frame.

:class:`VoFrontend` does what ``vinenav vo`` does over a bag (:mod:`vinenav.pipeline.vo`), with
the same objects, in arrival order: colour and depth images paired by stamp
(:class:`~vinenav.odometry.visual.inputs.StampPairer`), converted and checked
(:class:`~vinenav.odometry.visual.inputs.FrameChecker`), tracked by the same
:class:`~vinenav.odometry.visual.tracker.FrameToMapTracker` (in a
:class:`~vinenav.odometry.visual.worker.TrackerWorker`), and turned into base_link odometry by
:class:`~vinenav.odometry.visual.body_odometry.BodyOdometry` with the mount from the static
transforms (:func:`~vinenav.pipeline.vo.camera_mount`). The camera is the first usable
CameraInfo (or the configured intrinsics); the mount is fixed at the first result.

Bad input is counted (:meth:`VoFrontend.counts`, in ``/diagnostics``) and described once per
kind in :attr:`VoFrontend.warnings`: ``bad_camera_info`` (intrinsics that are missing or zero),
``before_camera_info`` (frames before a usable CameraInfo), ``missing_depth``, ``size_mismatch``
(colour and depth of different sizes), ``duplicate_stamp``, ``empty_depth``, ``bad_image`` (an
encoding or layout that cannot be read), ``dropped`` (the worker fell behind: the oldest waiting
frame went), ``worker_errors``.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Any

import numpy as np

from vinenav.errors import VinenavError
from vinenav.odometry.visual.body_odometry import BodyOdometry
from vinenav.odometry.visual.camera import PinholeCamera
from vinenav.odometry.visual.inputs import (
    FrameChecker,
    StampPairer,
    depth_m_from_image,
    gray_from_image,
)
from vinenav.odometry.visual.options import LiveVoConfig
from vinenav.odometry.visual.tracker import TrackResult, TrackStatus
from vinenav.odometry.visual.worker import TrackerWorker
from vinenav.pipeline.vo import camera_mount
from vinenav.recording import FRAMES, VO_ODOM_TOPIC, normalise_frame
from vinenav.types import CameraInfoSample, ImageSample, OdometrySample, StaticTransform

BAD_INPUT = {
    "bad_camera_info": "a CameraInfo is not usable ({detail}): waiting for a usable one",
    "before_camera_info": "no usable CameraInfo yet: frames are not tracked until one arrives",
    "missing_depth": "a colour image has no depth image within {tol:g} s: no frame",
    "size_mismatch": "colour and depth images differ in size: no frame",
    "duplicate_stamp": "a colour image is not newer than the last frame: no frame",
    "empty_depth": "a depth image holds no valid pixel: the frame is tracked as lost",
    "bad_image": "an image cannot be read ({detail}): no frame",
    "dropped": "the worker fell behind: the oldest waiting frame was dropped",
    "worker_errors": "the worker failed on a frame: {detail}",
}
"""Kinds of bad input, each described once (in :attr:`VoFrontend.warnings`) and counted."""
CHECKER_KINDS = ("missing_depth", "size_mismatch", "duplicate_stamp", "empty_depth",
                 "before_camera_info")  # fmt: skip


class VoFrontend:
    """RGB-D visual odometry as a front-end of the node (module docstring).

    Call :meth:`start` before the first :meth:`feed`; :meth:`wait` (one thread) and
    :meth:`outputs_of` bring the results back; :meth:`close` stops the worker.

    Args:
        config: topics, frames and tracker settings.
        transforms: static transforms known at start (``T_parent_child``).
    """

    def __init__(self, config: LiveVoConfig, transforms: tuple[StaticTransform, ...] = ()) -> None:
        self.label = "visual odometry"
        self.config = config
        self.inputs = {config.rgb_topic: "image", config.depth_topic: "image",
                       config.camera_info_topic: "camera_info"}  # fmt: skip
        self.output_topic = VO_ODOM_TOPIC.lstrip("/")
        self.warnings: list[str] = []
        self.transforms = list(transforms)
        self.pairer = StampPairer(config.max_pair_diff_s)
        self.checker = FrameChecker()
        self.bad: Counter[str] = Counter()
        self.published = 0
        self.lost = 0
        self.tracking_ms: list[float] = []
        self.camera: PinholeCamera | None = None
        if config.camera:
            fx, fy, cx, cy = config.camera
            self.camera = PinholeCamera(fx, fy, cx, cy, distortion=config.distortion)
        self.camera_frame = normalise_frame(config.camera_frame)
        self.body: BodyOdometry | None = None
        self.worker: TrackerWorker | None = None
        self._said: set[str] = set()
        self._errors_seen = 0

    # --- lifecycle -----------------------------------------------------------------------------
    def start(self, timeout_s: float = 60.0) -> None:
        """Spawn the worker and wait until it is ready.

        Raises:
            WorkerError: it did not start within ``timeout_s``.
        """
        self.worker = TrackerWorker(self.config.options, self.config.max_pending, timeout_s)
        if self.camera is not None:
            self.worker.set_camera(self.camera)

    def close(self) -> None:
        """Stop the worker."""
        if self.worker is not None:
            self.worker.close()

    # --- input (the node's callbacks, under its lock) ------------------------------------------
    def add_transform(self, tf: StaticTransform) -> None:
        """A static transform (the camera's mount comes from them)."""
        self.transforms.append(tf)

    def feed(self, topic: str, sample: object) -> OdometrySample | None:
        """One colour image, depth image or CameraInfo; frames go to the worker (``None``: the
        odometry comes back through :meth:`wait` and :meth:`outputs_of`)."""
        config = self.config
        if isinstance(sample, CameraInfoSample) and topic == config.camera_info_topic:
            self._camera_info(sample)
        elif isinstance(sample, ImageSample) and topic == config.rgb_topic:
            self.camera_frame = self.camera_frame or normalise_frame(sample.frame_id)
            self._frames(self.pairer.push_colour(sample))
        elif isinstance(sample, ImageSample) and topic == config.depth_topic:
            self._frames(self.pairer.push_depth(sample))
        return None

    def reject(self, topic: str, reason: str) -> None:
        """A message of ``topic`` that could not be converted (e.g. an unknown encoding)."""
        self._bad("bad_image", detail=f"{topic}: {reason}")

    # --- output --------------------------------------------------------------------------------
    def wait(self, timeout_s: float) -> list[Any]:
        """The worker's results since the last call, waiting up to ``timeout_s`` (one thread).

        Raises:
            WorkerError: the worker process has died.
        """
        return [] if self.worker is None else list(self.worker.results(timeout_s))

    def outputs_of(self, results: list[Any]) -> list[OdometrySample]:
        """The odometry of results from :meth:`wait` (under the node's lock)."""
        out: list[OdometrySample] = []
        for result in results:
            if not isinstance(result, TrackResult):
                continue
            if self.body is None:
                mount_notes: list[str] = []
                frame = self.camera_frame or FRAMES.camera_optical
                T_base_cam = camera_mount(
                    self.transforms, self.config.base_frame, frame, mount_notes
                )
                self.warnings += mount_notes
                self.body = BodyOdometry(T_base_cam, self.config.odom_frame,
                                         self.config.base_frame,
                                         self.config.options.lost_variance)  # fmt: skip
            out.append(self.body.convert(result))
            self.lost += result.status is TrackStatus.LOST
            self.tracking_ms.append(float(result.timings_ms.get("total", math.nan)))
        self.published += len(out)
        if self.worker is not None and len(self.worker.errors) > self._errors_seen:
            self.bad["worker_errors"] += len(self.worker.errors) - self._errors_seen
            self._say("worker_errors", detail=self.worker.errors[-1].strip().splitlines()[-1])
            self._errors_seen = len(self.worker.errors)
        return out

    def counts(self) -> dict[str, int | float]:
        """``published`` and the frames by outcome: ``sent`` to the worker, ``dropped``,
        ``pending``, ``tracked`` (results back), ``lost``; the bad input by kind (module
        docstring); ``worker_ms_median`` / ``worker_ms_max``, the tracker's time per frame."""
        worker = self.worker
        dropped = 0 if worker is None else worker.dropped
        timing = np.asarray(self.tracking_ms[-1000:])
        counts: dict[str, int | float] = {
            "published": self.published,
            "colour_images": self.checker.counts["colour_images"],
            "sent": 0 if worker is None else worker.submitted,
            "dropped": dropped,
            "pending": 0 if worker is None else worker.pending,
            "tracked": 0 if worker is None else worker.tracked,
            "lost": self.lost,
        }
        for kind in BAD_INPUT:
            if kind != "dropped":
                counts[kind] = self.bad[kind] + self.checker.counts[kind]
        counts["worker_ms_median"] = round(float(np.median(timing)), 1) if timing.size else 0.0
        counts["worker_ms_max"] = round(float(timing.max()), 1) if timing.size else 0.0
        return counts

    # --- helpers -------------------------------------------------------------------------------
    def _camera_info(self, info: CameraInfoSample) -> None:
        if self.camera is not None:
            return
        try:
            camera = PinholeCamera.from_camera_info(info)
        except (VinenavError, ValueError, IndexError) as exc:
            self._bad("bad_camera_info", detail=str(getattr(exc, "reason", exc)))
            return
        self.camera = camera
        if self.worker is not None:
            self.worker.set_camera(camera)

    def _frames(self, pairs: list[tuple[ImageSample, ImageSample | None]]) -> None:
        config = self.config
        for colour, depth in pairs:
            try:
                gray = gray_from_image(colour, config.rgb_topic)
                depth_m = None if depth is None else depth_m_from_image(depth, config.depth_topic)
            except VinenavError as exc:
                self._bad("bad_image", detail=str(exc))
                continue
            before = Counter(self.checker.counts)
            if self.camera is None:
                self.checker.counts["before_camera_info"] += 1
                frame = None
            else:
                frame = self.checker.frame(colour.stamp_s, gray, depth_m)
            for kind in CHECKER_KINDS:
                if self.checker.counts[kind] > before[kind]:
                    self._say(kind)
            if frame is not None and self.worker is not None and self.worker.submit(frame):
                self._say("dropped")

    def _bad(self, kind: str, **detail: str) -> None:
        self.bad[kind] += 1
        self._say(kind, **detail)

    def _say(self, kind: str, detail: str = "") -> None:
        if kind in self._said:
            return
        self._said.add(kind)
        text = BAD_INPUT[kind].format(detail=detail, tol=self.config.max_pair_diff_s)
        self.warnings.append(f"{text} (said once; counted in the diagnostics as {kind})")
