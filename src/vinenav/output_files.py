"""The one rule and the one way every command writes its outputs, so no user file is ever lost.

The rule, checked by :func:`check_outputs` before a command does any work:

* an output path that exists is refused unless the user asked for ``--overwrite``;
* an output that is one of the command's inputs, or a folder holding one, is refused even with
  ``--overwrite``;
* a folder output never replaces a plain file and a file output never replaces a folder; a folder
  is only replaced when it looks like an earlier output of the same kind (``markers``);
* two outputs of one command may not share a path;
* the folder an output goes into must accept a new file (probed by creating and removing one).

The writing: every output is built under a hidden sibling (``.NAME.<hex>.tmp``) and renamed onto
its path only when complete, with the permissions a new file or folder gets (0o666 / 0o777 less
the umask). On failure the sibling is removed and whatever was at the path stays as it was.
Streams that exist but are neither files nor folders (``/dev/stdout``, a pipe) are written
directly.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import shutil
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vinenav.errors import InputError


@dataclass(frozen=True)
class Output:
    """One output of a command.

    Attributes:
        flag: the option that names it (``--tum``), used in messages.
        path: where it goes; ``None`` when the user did not ask for it.
        folder: whether the output is a folder (a bag, a report) rather than a file.
        markers: for a folder: names of which at least one must exist in an existing folder
            for ``--overwrite`` to replace it (``metadata.yaml`` for a bag), so that a mistyped
            path never replaces an unrelated folder tree. Empty: any folder may be replaced.
    """

    flag: str
    path: Path | None
    folder: bool = False
    markers: tuple[str, ...] = ()


BAG_MARKERS = ("metadata.yaml",)
"""A rosbag2 folder holds ``metadata.yaml``."""
REPORT_MARKERS = ("index.html", "summary.json", "sweep.json")
"""A vinenav report folder holds one of these."""


def _is_stream(path: Path) -> bool:
    return path.exists() and not path.is_file() and not path.is_dir()


def _nearest_existing(path: Path) -> Path:
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    return parent


def _probe_writable(folder: Path, out: Output) -> None:
    """Create and remove a hidden file in ``folder``: the only test that also holds for root."""
    if not folder.is_dir():
        raise InputError(
            f"cannot write {out.flag}: {folder} is not a folder", path=out.path, field=out.flag
        )
    probe = folder / f".vinenav-probe-{secrets.token_hex(6)}"
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        os.close(fd)
        probe.unlink()
    except OSError as exc:
        raise InputError(
            f"cannot write {out.flag} into {folder} ({exc.strerror or exc})",
            path=out.path,
            field=out.flag,
        ) from None


def check_outputs(
    outputs: Sequence[Output], inputs: Iterable[Path | None], *, overwrite: bool
) -> None:
    """Refuse, before any work, every output that would lose a user's file or cannot be written.

    Args:
        outputs: the command's outputs (those with ``path=None`` are skipped).
        inputs: every file or folder the command reads.
        overwrite: the user passed ``--overwrite``.

    Raises:
        InputError: naming the output's path and flag and what is wrong.
    """
    sources = [Path(p).resolve() for p in inputs if p is not None]
    seen: dict[Path, str] = {}
    for out in outputs:
        if out.path is None:
            continue
        target = out.path.resolve()
        if target in seen:
            raise InputError(
                f"{out.flag} and {seen[target]} name the same path", path=out.path, field=out.flag
            )
        seen[target] = out.flag
        for source in sources:
            if source == target or source.is_relative_to(target):
                what = "is" if source == target else "holds"
                raise InputError(
                    f"{what} an input of this command ({source}); refusing to write over it, "
                    "even with --overwrite",
                    path=out.path,
                    field=out.flag,
                )
        if _is_stream(out.path):
            continue
        if out.path.exists() or out.path.is_symlink():
            _check_replaceable(out, out.path, overwrite)
        _probe_writable(_nearest_existing(out.path), out)


def _check_replaceable(out: Output, path: Path, overwrite: bool) -> None:
    if not overwrite:
        raise InputError(
            "already exists; pass --overwrite to replace it", path=path, field=out.flag
        )
    if out.folder and not path.is_dir():
        raise InputError(
            f"exists and is not a folder; {out.flag} writes a folder (not replaced)",
            path=path,
            field=out.flag,
        )
    if not out.folder and path.is_dir():
        raise InputError(
            f"is a folder; {out.flag} writes a file (not replaced)", path=path, field=out.flag
        )
    if out.folder and out.markers and not any((path / m).exists() for m in out.markers):
        raise InputError(
            f"is a folder that {out.flag} did not write (it holds none of "
            f"{', '.join(out.markers)}); not replaced, even with --overwrite",
            path=path,
            field=out.flag,
        )


def temp_sibling(path: Path) -> Path:
    """A new hidden name beside ``path`` (``.NAME.<hex>.tmp``), not yet created."""
    return path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")


def replace_path(source: Path, target: Path) -> None:
    """Move ``source`` onto ``target``; an existing ``target`` (file or folder) is removed only
    after the new one is in place."""
    if not (target.exists() or target.is_symlink()):
        source.rename(target)
        return
    backup = temp_sibling(target)
    target.rename(backup)
    try:
        source.rename(target)
    except BaseException:
        backup.rename(target)
        raise
    if backup.is_dir() and not backup.is_symlink():
        shutil.rmtree(backup)
    else:
        backup.unlink()


def write_bytes(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a hidden sibling, ``fsync`` and a rename.

    Missing parent folders are created. A stream (``/dev/stdout``) is written directly.

    Returns:
        ``path``.

    Raises:
        InputError: the file cannot be written (the sibling is removed, ``path`` untouched).
    """
    if _is_stream(path):
        with path.open("wb") as stream:
            stream.write(data)
        return path
    tmp = temp_sibling(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        tmp.replace(path)
    except OSError as exc:
        _remove_quietly(tmp)
        raise InputError(f"cannot write: {exc.strerror or exc}", path=path) from exc
    except BaseException:
        _remove_quietly(tmp)
        raise
    return path


def _remove_quietly(path: Path) -> None:
    """Remove a temporary file if it was made (its folder may not even exist)."""
    with contextlib.suppress(OSError):
        path.unlink()


def write_text(path: Path, text: str) -> Path:
    """:func:`write_bytes` of ``text`` in UTF-8 (newlines as given)."""
    return write_bytes(path, text.encode("utf-8"))


def write_json(path: Path, data: Any) -> Path:
    """:func:`write_text` of ``data`` as indented JSON (NaN and inf refused: strict JSON)."""
    return write_text(path, json.dumps(data, indent=1, allow_nan=False) + "\n")


@contextmanager
def staged_folder(path: Path) -> Iterator[Path]:
    """Build a folder output in a hidden sibling that replaces ``path`` when the block ends.

    Yields the sibling (created, empty). On any exception, ``KeyboardInterrupt`` included, the
    sibling is removed and ``path`` stays as it was: the output appears complete or not at all.

    Raises:
        InputError: the folder cannot be created or moved into place.
    """
    work = temp_sibling(path)
    try:
        work.parent.mkdir(parents=True, exist_ok=True)
        work.mkdir()
    except OSError as exc:
        raise InputError(f"cannot create the folder: {exc.strerror or exc}", path=path) from exc
    try:
        yield work
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    try:
        replace_path(work, path)
    except OSError as exc:
        shutil.rmtree(work, ignore_errors=True)
        raise InputError(f"cannot write the folder: {exc.strerror or exc}", path=path) from exc
