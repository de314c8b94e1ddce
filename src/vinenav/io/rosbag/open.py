"""The one way vinenav opens ROS bags, and the one error it raises for a bag it cannot read.

Bags are ROS 1 ``.bag`` files or rosbag2 recordings (a directory with ``metadata.yaml`` and
sqlite3 ``.db3`` or ``.mcap`` storage, or a single storage file), opened with
``rosbags.highlevel.AnyReader`` (one per kind, merged by :class:`BagSet`). Several bags open
together are read as one recording, merged by record time; ROS 1 and ROS 2 bags may be mixed.
Message types are named the ROS 2 way (``nav_msgs/msg/Odometry``); rosbags normalises ROS 1
names. Bags without embedded message definitions are decoded with the ROS 2
Humble types (:func:`humble_typestore`, also the types vinenav writes).

Every failure of a bag becomes an :class:`~vinenav.errors.InputError` whose ``path`` is the bag:
a missing path, a damaged or truncated file, an unknown message type, a message that cannot be
decoded (then ``field`` is the topic and the message says the 0-based index of the message in
its topic).
"""

from __future__ import annotations

import heapq
import os
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from functools import cache
from pathlib import Path
from typing import Any

from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection, TopicInfo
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


def reindex_hint(path: Path) -> str:
    """What the user can try on a bag that does not open: rebuild its index (cut-short
    recordings and truncated copies lose it)."""
    tool = "rosbag reindex" if path.suffix == ".bag" else "ros2 bag reindex"
    return (
        f"; if the recording was cut short or copied incompletely, `{tool} {path}` may "
        "rebuild its index"
    )


@contextmanager
def reading(
    path: Path, topic: str | None = None, index: int | None = None, hint: str = ""
) -> Iterator[None]:
    """Turn any failure of rosbags inside the block into an :class:`InputError` on ``path``.

    rosbags reports damaged files with its own errors but also with builtin ones (a truncated
    record can surface as ``OverflowError``, random bytes as ``UnicodeDecodeError``), so every
    ``Exception`` raised inside this block is taken to describe the bag; keep the block to
    rosbags calls. An :class:`InputError` passes through unchanged.

    Args:
        path: the bag.
        topic: the topic being read, if known (the error's ``field``).
        index: the 0-based index, within ``topic``, of the message being read, if known.
        hint: appended to the message (what the user can do).
    """
    try:
        yield
    except InputError:
        raise
    except Exception as exc:
        where = "" if index is None else f" at message {index} (0-based) of the topic"
        raise InputError(
            f"not a readable ROS bag{where} ({type(exc).__name__}: {exc}){hint}",
            path=path,
            field=topic,
        ) from exc


class BagSet:
    """Bags read together as one recording: ROS 1 ``.bag`` files and rosbag2 recordings may be
    mixed (a user's ROS 1 recording beside the rosbag2 bags vinenav's stages write).

    rosbags opens one kind at a time, so each kind has its own ``AnyReader``; this set merges
    them. Messages come by log time; messages logged at the same time come in the order of the
    bags as given, then in each bag's own order (rosbags' own merge breaks such ties by object
    address, which changes from run to run).
    """

    def __init__(self, bags: list[Path], readers: list[AnyReader]) -> None:
        self.paths = bags
        self.readers = readers
        self._reader_of = {Path(str(path)): r for r in readers for path in r.paths}

    @property
    def connections(self) -> list[Connection]:
        """Every connection of every bag, bag by bag."""
        return [c for path in self.paths for c in self._reader_of[path].connections
                if bag_of(self, c) == path]  # fmt: skip

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Topic -> its message type (``None`` if several), message count and connections."""
        merged: dict[str, TopicInfo] = {}
        for reader in self.readers:
            for name, info in reader.topics.items():
                old = merged.get(name)
                if old is None:
                    merged[name] = info
                    continue
                msgtype = old.msgtype if old.msgtype == info.msgtype else None
                merged[name] = TopicInfo(msgtype, old.msgdef, old.msgcount + info.msgcount,
                                         [*old.connections, *info.connections])  # fmt: skip
        return dict(sorted(merged.items()))

    @property
    def start_time(self) -> int:
        """First log time of all bags, nanoseconds."""
        return min(r.start_time for r in self.readers)

    @property
    def end_time(self) -> int:
        """Last log time of all bags, nanoseconds."""
        return max(r.end_time for r in self.readers)

    def messages(
        self, connections: Sequence[Connection]
    ) -> Iterator[tuple[Connection, int, bytes]]:
        """``(connection, log_ns, raw)`` of ``connections`` by log time (ties: bag order)."""
        by_bag: dict[int, list[Connection]] = {}
        rank = {path: k for k, path in enumerate(self.paths)}
        for connection in connections:
            by_bag.setdefault(rank.get(bag_of(self, connection), 0), []).append(connection)
        streams = [
            self._reader_of[self.paths[k]].messages(connections=by_bag[k]) for k in sorted(by_bag)
        ]
        return streams[0] if len(streams) == 1 else heapq.merge(*streams, key=lambda r: r[1])

    def deserialize(self, raw: bytes, connection: Connection) -> Any:
        """The message of one record of ``connection`` (ROS 1 or ROS 2 serialisation)."""
        return self._reader_of[bag_of(self, connection)].deserialize(raw, connection.msgtype)

    def close(self) -> None:
        """Close every reader."""
        for reader in self.readers:
            reader.close()


def _opened(bags: list[Path]) -> BagSet:
    """The bags opened, one reader per kind; raise naming the bag that cannot be opened."""
    kinds = [[b for b in bags if b.suffix == ".bag"], [b for b in bags if b.suffix != ".bag"]]
    readers: list[AnyReader] = []
    try:
        for group in (g for g in kinds if g):
            reader = AnyReader(group, default_typestore=humble_typestore())
            readers.append(reader)
            reader.open()
    except Exception:
        for reader in readers[:-1]:
            reader.close()
        if len(bags) > 1:  # find the culprit: open each alone, so the error names it
            for bag in bags:
                with open_bags(bag):
                    pass
        with reading(bags[0], hint=reindex_hint(bags[0])):
            raise
    return BagSet(bags, readers)


@contextmanager
def open_bags(paths: BagPaths) -> Iterator[BagSet]:
    """The bag(s) at ``paths`` opened for reading (closed when the block ends).

    Raises:
        InputError: no path, a missing path, or a bag that cannot be opened (damaged,
            truncated, not a bag, unknown message definitions); ``path`` names the bag.
    """
    bags = _opened(bag_paths(paths))
    try:
        yield bags
    finally:
        bags.close()


def bag_of(bags: BagSet, connection: Connection | None = None) -> Path:
    """The bag file or directory that holds ``connection`` (the first bag if not given)."""
    owner = getattr(connection, "owner", None)
    path = getattr(owner, "path", None)
    return Path(str(path if path is not None else bags.paths[0]))
