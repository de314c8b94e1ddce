"""Writing rosbag2 (MCAP) recordings of vinenav samples: :class:`BagWriter`.

A bag is what ``ros2 bag record -o PATH -s mcap`` would write: a directory ``PATH`` holding
``PATH.mcap`` and ``metadata.yaml`` (format version 8, whose QoS block ROS 2 Humble parses),
standard ROS 2 Humble messages (:mod:`vinenav.io.rosbag.convert`) with their definitions
embedded, so the bag opens in ``ros2 bag``, Foxglove and rosbags. The log time of every message
is its header stamp (exact nanoseconds, :func:`~vinenav.io.rosbag.time.nanoseconds_from_seconds`).
"""

from __future__ import annotations

import contextlib
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Literal

from rosbags.interfaces import (
    Connection,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

from vinenav import interrupts
from vinenav.errors import InputError
from vinenav.io.rosbag.convert import message_from_sample, tf_message_from_static_transforms
from vinenav.io.rosbag.msgtypes import TF_MESSAGE, Sample
from vinenav.io.rosbag.open import PathLike, humble_typestore
from vinenav.io.rosbag.time import nanoseconds_from_seconds
from vinenav.output_files import (
    mark_folder,
    new_folder_mode,
    replace_path,
    temp_sibling,
    write_text,
)
from vinenav.recording import TF_STATIC_TOPIC
from vinenav.types import StaticTransform

BAG_VERSION: Literal[8] = 8
"""rosbag2 metadata version written: QoS profiles as a YAML string, as ROS 2 Humble reads them."""

_NO_DURATION = QosTime(sec=0, nsec=0)
_LATCHED_QOS = Qos(
    history=QosHistory.KEEP_LAST,
    depth=1,
    reliability=QosReliability.RELIABLE,
    durability=QosDurability.TRANSIENT_LOCAL,
    deadline=_NO_DURATION,
    lifespan=_NO_DURATION,
    liveliness=QosLiveliness.AUTOMATIC,
    liveliness_lease_duration=_NO_DURATION,
    avoid_ros_namespace_conventions=False,
)
"""What tf2's static broadcaster offers: a late subscriber still gets the transforms."""


class BagWriter:
    """A new rosbag2 MCAP recording of vinenav samples; use it as a context manager.

    The bag is built in a hidden directory beside ``path`` and renamed to ``path`` when the
    ``with`` block ends, also when it ends by ``KeyboardInterrupt`` (re-raised; SIGTERM and SIGHUP
    raise it too, see :mod:`vinenav.interrupts`): what was written until then becomes a valid,
    shorter bag. Any other exception removes the unfinished bag, as does a failure to finish it.

    Args:
        path: the bag directory to create; its storage file is ``path/<name>.mcap``.
        metadata: string key/value pairs stored as ``custom_data`` in ``metadata.yaml``.
        compress: zstd-compress the MCAP chunks (read natively by ``ros2 bag`` and Foxglove).
        overwrite: replace an existing ``path`` (only once the new bag is complete); without
            it, a ``path`` that exists, or appears while the bag is written, is kept.
        kind: which vinenav output the bag is (``vinenav gnss bag``), recorded in the folder so
            that ``--overwrite`` replaces only a bag of the same kind
            (:func:`vinenav.output_files.check_outputs`).

    Side files (:meth:`add_file`) go into the bag folder before it is moved into place, so the
    folder appears complete with them.

    Raises:
        InputError: ``path`` exists (and not ``overwrite``), or ``metadata`` is not str -> str.
    """

    def __init__(
        self,
        path: PathLike,
        *,
        metadata: Mapping[str, str] | None = None,
        compress: bool = False,
        overwrite: bool = False,
        kind: str | None = None,
    ) -> None:
        self.path = Path(path)
        self._kind = kind
        self._side_files: dict[str, str] = {}
        self._metadata = dict(metadata or {})
        for key, value in self._metadata.items():
            if not isinstance(key, str) or not isinstance(value, str):
                raise InputError(
                    f"metadata must map str to str, got {key!r}: {value!r}", path=self.path
                )
        self._compress = compress
        self._overwrite = overwrite
        self._writer: Writer | None = None
        self._staging: Path | None = None
        self._connections: dict[str, Connection] = {}
        self._pending_static: list[tuple[str, list[StaticTransform]]] = []
        self._first_stamp_s: float | None = None
        self.message_count = 0
        """Messages written so far (a ``/tf_static`` message counts once)."""

    def __enter__(self) -> BagWriter:
        if self._staging is not None:
            raise InputError("a BagWriter writes one bag; it was opened before", path=self.path)
        if self.path.exists() and not self._overwrite:
            raise InputError("already exists; pass --overwrite to replace it", path=self.path)
        # The storage file is named after its directory, so stage under a hidden parent.
        self._staging = temp_sibling(self.path)
        try:
            self._staging.mkdir(parents=True)
            writer = Writer(
                self._staging / self.path.name,
                version=BAG_VERSION,
                storage_plugin=StoragePlugin.MCAP,
            )
            if self._compress:
                writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            for key, value in self._metadata.items():
                writer.set_custom_data(key, value)
            writer.open()
        except Exception as exc:
            shutil.rmtree(self._staging, ignore_errors=True)
            raise InputError(
                f"cannot create the bag ({type(exc).__name__}: {exc})", path=self.path
            ) from exc
        self._writer = writer
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        if exc_type is None or issubclass(exc_type, KeyboardInterrupt):
            with interrupts.deferred():  # a second Ctrl-C must not cut the closing short
                self._finish()
        else:
            self._abort()

    def add_file(self, name: str, text: str) -> None:
        """Put the text file ``name`` into the bag folder when it is finished (``landmarks.csv``,
        ``scenario.yaml``); the last text given for a name wins."""
        self._side_files[name] = text

    def _abort(self) -> None:
        """Remove the unfinished bag: an error leaves no output behind."""
        writer, staging = self._writer, self._staging
        self._writer = None
        if writer is not None:
            with contextlib.suppress(Exception):  # the bag is discarded; its error is secondary
                writer.close()
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)

    def write(self, topic: str, sample: Sample) -> None:
        """Append ``sample`` to ``topic`` (its type follows from the sample's class).

        The log time is ``sample.stamp_s`` (nanoseconds, exact); it must not be negative.

        Raises:
            InputError: writer not open, unsupported sample, a malformed field, a negative stamp,
                or ``topic`` already written with another type (``field`` names the topic).
        """
        try:
            msgtype, message = message_from_sample(sample)
            log_ns = nanoseconds_from_seconds(sample.stamp_s)
        except InputError as exc:
            raise InputError(
                f"{type(sample).__name__}: {exc.reason}"
                + (f" (field '{exc.field}')" if exc.field else ""),
                path=self.path,
                field=topic,
            ) from exc
        if log_ns < 0:
            raise InputError(f"negative stamp {sample.stamp_s!r} s", path=self.path, field=topic)
        with interrupts.deferred():  # a message is stored whole or not at all
            if self._first_stamp_s is None:
                self._first_stamp_s = sample.stamp_s
                self._flush_static(sample.stamp_s)
            self._append(topic, msgtype, message, log_ns)

    def write_static_transforms(
        self,
        transforms: Sequence[StaticTransform],
        *,
        stamp_s: float | None = None,
        topic: str = TF_STATIC_TOPIC,
    ) -> None:
        """Record ``transforms`` as one latched ``tf2_msgs/msg/TFMessage`` on ``topic``.

        Args:
            transforms: the fixed transforms ``T_parent_child``.
            stamp_s: header stamp and log time, seconds; by default the first stamp of the bag
                (the message waits for the first :meth:`write`; 0 if the bag gets none).
            topic: the topic, ``/tf_static`` by default (QoS transient local, as tf2 offers).

        Raises:
            InputError: writer not open, a malformed transform, or a negative ``stamp_s``.
        """
        batch = list(transforms)
        when = self._first_stamp_s if stamp_s is None else stamp_s
        if when is None:
            self._require_open()
            self._static_message(topic, batch, 0.0)  # check now, write at the first stamp
            self._pending_static.append((topic, batch))
            return
        self._append(topic, TF_MESSAGE, *self._static_message(topic, batch, when))

    def _require_open(self) -> Writer:
        if self._writer is None:
            raise InputError("bag writer is not open (use it in a with-block)", path=self.path)
        return self._writer

    def _static_message(
        self, topic: str, transforms: list[StaticTransform], stamp_s: float
    ) -> tuple[object, int]:
        """The TFMessage of ``transforms`` stamped ``stamp_s``, and its log time in ns."""
        try:
            message = tf_message_from_static_transforms(transforms, stamp_s)
            log_ns = nanoseconds_from_seconds(stamp_s)
        except InputError as exc:
            raise InputError(
                f"static transform: {exc.reason}", path=self.path, field=topic
            ) from exc
        if log_ns < 0:
            raise InputError(f"negative stamp {stamp_s!r} s", path=self.path, field=topic)
        return message, log_ns

    def _flush_static(self, stamp_s: float) -> None:
        pending, self._pending_static = self._pending_static, []
        for topic, transforms in pending:
            self._append(topic, TF_MESSAGE, *self._static_message(topic, transforms, stamp_s))

    def _append(self, topic: str, msgtype: str, message: object, log_ns: int) -> None:
        writer = self._require_open()
        connection = self._connections.get(topic)
        store = humble_typestore()
        if connection is None:
            qos = [_LATCHED_QOS] if msgtype == TF_MESSAGE else []
            connection = writer.add_connection(
                topic, msgtype, typestore=store, offered_qos_profiles=qos
            )
            self._connections[topic] = connection
        elif connection.msgtype != msgtype:
            raise InputError(
                f"topic holds {connection.msgtype}, cannot add a {msgtype}",
                path=self.path,
                field=topic,
            )
        writer.write(connection, log_ns, store.serialize_cdr(message, msgtype))
        self.message_count += 1

    def _finish(self) -> None:
        """Close the storage and move the bag into place (removing it if that fails)."""
        writer, staging = self._writer, self._staging
        if writer is None or staging is None:
            return
        try:
            self._flush_static(0.0)
            writer.close()
            folder = staging / self.path.name
            folder.chmod(new_folder_mode())
            for name, text in self._side_files.items():
                write_text(folder / name, text)
            if self._kind is not None:
                mark_folder(folder, self._kind)
            replace_path(folder, self.path, replace=self._overwrite)
            staging.rmdir()
        except InputError:
            shutil.rmtree(staging, ignore_errors=True)
            raise
        except Exception as exc:
            shutil.rmtree(staging, ignore_errors=True)
            raise InputError(
                f"cannot finish the bag ({type(exc).__name__}: {exc})", path=self.path
            ) from exc
        finally:
            self._writer = None
