"""RGB-D frames for the odometry: colour + registered depth, checked, converted and counted.

A frame is a grey image (uint8) and a depth image in metres (float32, 0 = no data) of the same
size, registered to the colour camera. Colour may be ``rgb8``, ``bgr8`` or ``mono8``; depth
``16UC1`` (millimetres) or ``32FC1`` (metres). What cannot make a frame is counted, never silently
dropped:

- ``duplicate_stamp``: a colour image whose stamp is not later than the last frame's (checked
  first);
- ``missing_depth``: a colour image without a depth image within the pairing tolerance;
- ``size_mismatch``: colour and depth of different sizes;
- ``empty_depth``: a frame whose depth holds no valid pixel (kept: the tracker reports it lost).
"""

from __future__ import annotations

from collections import Counter, deque
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from vinenav.errors import InputError
from vinenav.types import ImageSample

COLOUR_ENCODINGS = ("rgb8", "bgr8", "mono8")
MM_PER_M = 1000.0


@dataclass(frozen=True, eq=False)
class RgbdFrame:
    """One registered colour + depth pair.

    Attributes:
        stamp_s: the colour image's stamp, seconds.
        gray: (H, W) uint8 intensity.
        depth_m: (H, W) float32 depth along the optical axis, metres; 0 or non-finite = no data.
    """

    stamp_s: float
    gray: NDArray[np.uint8]
    depth_m: NDArray[np.float32]


def gray_from_image(image: ImageSample, topic: str = "") -> NDArray[np.uint8]:
    """The uint8 intensity of a colour image (``rgb8``, ``bgr8`` or ``mono8``)."""
    data = np.asarray(image.data)
    if image.encoding == "mono8":
        return np.ascontiguousarray(data, dtype=np.uint8)
    if image.encoding in ("rgb8", "bgr8") and data.ndim == 3 and data.shape[2] == 3:
        code = cv2.COLOR_RGB2GRAY if image.encoding == "rgb8" else cv2.COLOR_BGR2GRAY
        return np.asarray(cv2.cvtColor(np.ascontiguousarray(data, dtype=np.uint8), code))
    raise InputError(
        f"colour encoding '{image.encoding}' with shape {data.shape} is not supported "
        f"(expected one of {', '.join(COLOUR_ENCODINGS)})",
        path=topic or None,
        field="encoding",
    )


def depth_m_from_image(
    image: ImageSample, topic: str = "", mm_per_unit: float = 1.0
) -> NDArray[np.float32]:
    """Depth in metres (float32) of a ``16UC1``/``mono16`` image (``mm_per_unit`` millimetres per
    count, 1 for ROS) or a ``32FC1`` image in metres; invalid values become 0."""
    data = np.asarray(image.data)
    if image.encoding in ("16UC1", "mono16") and data.dtype == np.uint16:
        return (data.astype(np.float32) * np.float32(mm_per_unit / MM_PER_M)).astype(np.float32)
    if image.encoding == "32FC1" and data.dtype == np.float32:
        return np.where(np.isfinite(data) & (data > 0.0), data, 0.0).astype(np.float32)
    raise InputError(
        f"depth encoding '{image.encoding}' ({data.dtype}) is not supported "
        f"(expected 16UC1 millimetres or 32FC1 metres)",
        path=topic or None,
        field="encoding",
    )


class FrameChecker:
    """Turns colour/depth pairs into :class:`RgbdFrame` s and counts what it rejects."""

    def __init__(self) -> None:
        self.counts: Counter[str] = Counter()
        self._last_stamp = -np.inf
        self.size: tuple[int, int] | None = None

    def frame(
        self, stamp_s: float, gray: NDArray[np.uint8], depth_m: NDArray[np.float32] | None
    ) -> RgbdFrame | None:
        """The checked frame, or ``None`` (counted) when it cannot be used."""
        self.counts["colour_images"] += 1
        if not stamp_s > self._last_stamp:
            self.counts["duplicate_stamp"] += 1
            return None
        if depth_m is None:
            self.counts["missing_depth"] += 1
            return None
        if gray.shape[:2] != depth_m.shape[:2]:
            self.counts["size_mismatch"] += 1
            return None
        self._last_stamp = stamp_s
        if not np.any(depth_m > 0.0):
            self.counts["empty_depth"] += 1
        self.counts["frames"] += 1
        if self.size is None:
            self.size = (int(gray.shape[1]), int(gray.shape[0]))
        return RgbdFrame(stamp_s, gray, depth_m)


class StampPairer:
    """Pairs colour images with the depth image nearest in stamp, from one interleaved stream.

    Push images in record order; :meth:`push_colour`, :meth:`push_depth` and :meth:`finish`
    return the colour images that are decided, each with its depth image or ``None`` when no
    depth image lies within ``max_diff_s``. Each depth image is used at most once. The oldest
    colour image is decided when a depth image later than its stamp + ``max_diff_s`` arrives, or
    at once when a depth image of its very stamp is queued (live, a camera stamping both images
    alike then costs no frame of delay).
    """

    def __init__(self, max_diff_s: float) -> None:
        self.max_diff_s = max_diff_s
        self._colour: deque[ImageSample] = deque()
        self._depth: deque[ImageSample] = deque()

    def push_colour(self, image: ImageSample) -> list[tuple[ImageSample, ImageSample | None]]:
        """Queue a colour image; return the pairs now decided."""
        self._colour.append(image)
        return self._resolve(final=False)

    def push_depth(self, image: ImageSample) -> list[tuple[ImageSample, ImageSample | None]]:
        """Queue a depth image; return the pairs now decided."""
        self._depth.append(image)
        return self._resolve(final=False)

    def finish(self) -> list[tuple[ImageSample, ImageSample | None]]:
        """Decide every queued colour image (the stream has ended)."""
        return self._resolve(final=True)

    def _resolve(self, final: bool) -> list[tuple[ImageSample, ImageSample | None]]:
        out: list[tuple[ImageSample, ImageSample | None]] = []
        tol = self.max_diff_s
        while self._colour:
            colour = self._colour[0]
            waiting = not self._depth or self._depth[-1].stamp_s <= colour.stamp_s + tol
            # (a depth image of the very stamp is the nearest any later one could be: decided now,
            # with the same pair as after waiting, so that a live frame goes out without delay)
            exact = any(d.stamp_s == colour.stamp_s for d in self._depth)
            if not final and waiting and not exact:
                break
            self._colour.popleft()
            while self._depth and self._depth[0].stamp_s < colour.stamp_s - tol:
                self._depth.popleft()
            best: int | None = None
            for i, depth in enumerate(self._depth):
                if depth.stamp_s > colour.stamp_s + tol:
                    break
                gap = abs(depth.stamp_s - colour.stamp_s)
                if best is None or gap < abs(self._depth[best].stamp_s - colour.stamp_s):
                    best = i
            if best is None:
                out.append((colour, None))
                continue
            match = self._depth[best]
            del self._depth[best]
            out.append((colour, match))
        return out
