"""The one way vinenav opens ROS bags, and the one error it raises for a bag it cannot read.

Bags are ROS 1 ``.bag`` files or rosbag2 recordings (a directory with ``metadata.yaml`` and
sqlite3 ``.db3`` or ``.mcap`` storage, or a single storage file), opened with
``rosbags.highlevel.AnyReader``. Several bags open together are read as one recording, merged by
record time. Message types are named the ROS 2 way (``nav_msgs/msg/Odometry``); rosbags
normalises ROS 1 names. Bags without embedded message definitions are decoded with the ROS 2
Humble types (:func:`humble_typestore`, also the types vinenav writes).

Every failure of a bag becomes an :class:`~vinenav.errors.InputError` whose ``path`` is the bag:
a missing path, a damaged or truncated file, an unknown message type, a message that cannot be
decoded (then ``field`` is the topic and the message says the 0-based index of the message in
its topic).
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from functools import cache
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from vinenav.errors import InputError

PathLike = str | os.PathLike[str]
BagPaths = PathLike | Sequence[PathLike]
"""One bag, or several read together as one recording."""


@cache
def humble_typestore() -> Typestore:
    """ROS 2 Humble types: those vinenav writes, and those of bags without definitions."""
    return get_typestore(Stores.ROS2_HUMBLE)


def bag_paths(paths: BagPaths) -> list[Path]:
    """``paths`` as a list of paths, each checked to exist.

    Raises:
        InputError: no path given, or a path that does not exist (named).
    """
    bags = [Path(paths)] if isinstance(paths, (str, os.PathLike)) else [Path(p) for p in paths]
    if not bags:
        raise InputError("no bag given")
    for bag in bags:
        if not bag.exists():
            raise InputError("no such bag file or directory", path=bag)
    return bags


@contextmanager
def reading(path: Path, topic: str | None = None, index: int | None = None) -> Iterator[None]:
    """Turn any failure of rosbags inside the block into an :class:`InputError` on ``path``.

    rosbags reports damaged files with its own errors but also with builtin ones (a truncated
    record can surface as ``OverflowError``, random bytes as ``UnicodeDecodeError``), so every
    ``Exception`` raised inside this block is taken to describe the bag; keep the block to
    rosbags calls. An :class:`InputError` passes through unchanged.

    Args:
        path: the bag.
        topic: the topic being read, if known (the error's ``field``).
        index: the 0-based index, within ``topic``, of the message being read, if known.
    """
    try:
        yield
    except InputError:
        raise
    except Exception as exc:
        where = "" if index is None else f" at message {index} (0-based) of the topic"
        raise InputError(
            f"not a readable ROS bag{where} ({type(exc).__name__}: {exc})", path=path, field=topic
        ) from exc


def _opened(bags: list[Path]) -> AnyReader:
    """An open reader of ``bags``; raise naming the bag that cannot be opened."""
    try:
        reader = AnyReader(bags, default_typestore=humble_typestore())
        reader.open()
    except Exception:
        if len(bags) > 1:  # find the culprit: open each alone, so the error names it
            for bag in bags:
                with open_bags(bag):
                    pass
        with reading(bags[0]):
            raise
    return reader


@contextmanager
def open_bags(paths: BagPaths) -> Iterator[AnyReader]:
    """The bag(s) at ``paths`` opened for reading (closed when the block ends).

    Raises:
        InputError: no path, a missing path, or a bag that cannot be opened (damaged,
            truncated, not a bag, unknown message definitions); ``path`` names the bag.
    """
    reader = _opened(bag_paths(paths))
    try:
        yield reader
    finally:
        reader.close()


def bag_of(reader: AnyReader, connection: Connection | None = None) -> Path:
    """The bag file or directory that holds ``connection`` (the first bag if not given)."""
    owner = getattr(connection, "owner", None)
    path = getattr(owner, "path", None)
    return Path(str(path if path is not None else reader.paths[0]))
