"""Pixels of ``sensor_msgs/Image`` messages: the encodings vinenav reads and writes.

Rows are ``step`` bytes apart (padding allowed when reading, none written); multi-byte pixels are
in the byte order ``is_bigendian`` says when reading and in the machine's order when writing.
Depth is ``16UC1`` (millimetres by convention) or ``32FC1`` (metres).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from vinenav.errors import InputError
from vinenav.types import ImageSample

IMAGE_ENCODINGS: dict[str, tuple[type[np.generic], int]] = {
    "rgb8": (np.uint8, 3),
    "bgr8": (np.uint8, 3),
    "mono8": (np.uint8, 1),
    "16UC1": (np.uint16, 1),
    "32FC1": (np.float32, 1),
}
"""Image encoding -> (pixel dtype, channels)."""


def pixel_format(encoding: str) -> tuple[np.dtype[Any], int]:
    """Native pixel dtype and channel count of an image ``encoding``, or InputError."""
    if encoding not in IMAGE_ENCODINGS:
        raise InputError(
            f"unsupported image encoding {encoding!r}; supported: {', '.join(IMAGE_ENCODINGS)}",
            field="encoding",
        )
    base, channels = IMAGE_ENCODINGS[encoding]
    return np.dtype(base), channels


def image_rows(sample: ImageSample) -> tuple[int, int, int, NDArray[np.uint8]]:
    """``(height, width, step, data)`` of ``sample`` for a ``sensor_msgs/Image``, native order.

    Raises:
        InputError: unsupported encoding (field ``encoding``), or pixels whose dtype or shape do
            not fit the encoding (field ``data``).
    """
    dtype, channels = pixel_format(sample.encoding)
    pixels = np.asarray(sample.data)
    ndim = 3 if channels > 1 else 2
    native = pixels.dtype.newbyteorder("=")
    if native != dtype or pixels.ndim != ndim or (ndim == 3 and pixels.shape[2] != 3):
        expected = "(H, W, 3)" if channels > 1 else "(H, W)"
        raise InputError(
            f"{sample.encoding} needs {expected} {dtype.name}, got {pixels.shape} {pixels.dtype}",
            field="data",
        )
    height, width = pixels.shape[:2]
    data = np.ascontiguousarray(pixels, dtype=dtype).reshape(-1).view(np.uint8)
    return height, width, width * channels * dtype.itemsize, data


def pixels_from_image(msg: Any) -> NDArray[np.generic]:
    """The pixels of a ``sensor_msgs/Image`` (a bag's or a live ROS 1 one) as a new native-order
    array (one copy of the data).

    Rows are read ``step`` bytes apart (padding skipped), in the byte order ``is_bigendian`` says.

    Raises:
        InputError: unsupported encoding (field ``encoding``), or ``step``/``data`` too short for
            ``height`` × ``width`` (field ``data``).
    """
    encoding = msg.encoding
    base, channels = pixel_format(encoding)
    dtype = base.newbyteorder(">" if msg.is_bigendian else "<")
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    row_bytes = width * channels * dtype.itemsize
    raw = msg.data
    # (rosbags gives a uint8 array, genpy — a live ROS 1 message — bytes)
    data = (
        np.frombuffer(raw, np.uint8)
        if isinstance(raw, bytes | bytearray)
        else np.asarray(raw, dtype=np.uint8)
    )
    needed = step * (height - 1) + row_bytes if height else 0
    if step < row_bytes or data.size < needed:
        raise InputError(
            f"{encoding} image {width}x{height} needs step >= {row_bytes} and {needed} bytes, "
            f"got step {step} and {data.size} bytes",
            field="data",
        )
    shape: tuple[int, ...] = (height, width, channels) if channels > 1 else (height, width)
    strides = (step, channels * dtype.itemsize, dtype.itemsize)[: len(shape)]
    view = np.ndarray(shape, dtype=dtype, buffer=data, strides=strides)
    return view.astype(dtype.newbyteorder("="), order="C", copy=True)
