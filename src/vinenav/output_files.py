"""The one rule and the one way every command writes its outputs, so no user file is ever lost.

The rule, checked by :func:`check_outputs` before a command does any work:

* an output path that exists is refused unless the user asked for ``--overwrite``;
* an output that is one of the command's inputs, holds one, or lies inside an input folder (a
  bag, a TUM RGB-D folder) is refused even with ``--overwrite``; so is the current folder;
* a folder output never replaces a plain file and a file output never replaces a folder; a folder
  is only replaced when the same kind of vinenav output wrote it (its :data:`MARKER` file says
  which);
* two outputs of one command may not share a path, nor lie one inside the other;
* the folder an output goes into must accept the output's temporary name (probed by creating and
  removing it: that also catches names too long for the file system).

The writing: every output is built under a hidden sibling (``.NAME.<hex>.tmp``) and moved onto its
path only when complete, with the permissions a new file or folder gets (0o666 / 0o777 less the
umask). Without ``replace`` the move never replaces anything that appeared meanwhile (Linux
``renameat2(RENAME_NOREPLACE)``). On failure the sibling is removed and whatever was at the path
stays as it was. Streams (``/dev/stdout``, a pipe) are written directly.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import json
import os
import secrets
import shutil
import stat
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vinenav.errors import InputError

MARKER = ".vinenav-output.json"
"""Written into every folder output: ``{"written_by": KIND}``; ``--overwrite`` checks it."""
_STREAM_ROOTS = ("/dev/", "/proc/")


@dataclass(frozen=True)
class Output:
    """One output of a command.

    Attributes:
        flag: the option that names it (``--tum``), used in messages.
        path: where it goes; ``None`` when the user did not ask for it.
        kind: for a folder output, the kind of vinenav output it is (``vinenav gnss bag``,
            ``vinenav evaluate report``): an existing folder is replaced only if the same kind
            wrote it. ``None`` for a file output.
        within: the flag of a folder output this file may lie in (``evaluate --json`` inside its
            ``--out`` report: the command writes it after the folder is in place).
    """

    flag: str
    path: Path | None
    kind: str | None = None
    within: str | None = None

    @property
    def folder(self) -> bool:
        """Whether the output is a folder (a bag, a report)."""
        return self.kind is not None


def _error(out: Output, message: str) -> InputError:
    return InputError(message, path=out.path, field=out.flag)


def _absolute(path: Path, out: Output | None = None) -> Path:
    """``path`` resolved (links followed); a loop or an unreadable link is one clear line."""
    try:
        return path.resolve()
    except (RuntimeError, OSError) as exc:
        reason = "a loop of symbolic links" if isinstance(exc, RuntimeError) else str(exc)
        raise InputError(
            f"cannot follow the path ({reason})", path=path, field=None if out is None else out.flag
        ) from None


def _lexists(path: Path) -> bool:
    try:
        return path.exists() or path.is_symlink()
    except OSError:
        return False


def _is_stream(path: Path) -> bool:
    """A character device, pipe or socket, or a name under /dev or /proc (``/dev/stdout``)."""
    try:
        mode = path.stat().st_mode
    except OSError:
        return False
    if stat.S_ISCHR(mode) or stat.S_ISFIFO(mode) or stat.S_ISSOCK(mode):
        return True
    return str(path.absolute()).startswith(_STREAM_ROOTS) and not stat.S_ISBLK(mode)


def _probe_writable(path: Path, out: Output) -> None:
    """Create and remove ``path``'s temporary sibling: only a real attempt tells whether a folder
    takes a new name (root ignores permission bits; names have a length limit)."""
    parent = path.parent
    while not _lexists(parent) and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        what = "a link to nothing" if parent.is_symlink() else "not a folder"
        raise _error(out, f"cannot write into {parent}: it is {what}")
    probe = parent / temp_sibling(path).name if parent != path.parent else temp_sibling(path)
    try:
        if out.folder:
            probe.mkdir()
            probe.rmdir()
        else:
            fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            os.close(fd)
            probe.unlink()
    except OSError as exc:
        raise _error(out, f"cannot write into {parent} ({exc.strerror or exc})") from None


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
    sources = [_absolute(Path(p)) for p in inputs if p is not None]
    cwd = Path.cwd().resolve()
    seen: list[tuple[Path, Output]] = []
    for out in outputs:
        if out.path is None:
            continue
        if _is_stream(out.path):
            if out.folder:
                raise _error(out, f"is a device or stream; {out.flag} writes a folder")
            continue
        target = _absolute(out.path, out)
        for other_target, other in seen:
            if target == other_target:
                raise _error(out, f"{out.flag} and {other.flag} name the same path")
            allowed = (out.within == other.flag and target.is_relative_to(other_target)) or (
                other.within == out.flag and other_target.is_relative_to(target)
            )
            if not allowed and (
                target.is_relative_to(other_target) or other_target.is_relative_to(target)
            ):
                raise _error(out, f"{out.flag} and {other.flag} lie one inside the other")
        seen.append((target, out))
        for source in sources:
            if source == target or source.is_relative_to(target):
                what = "is" if source == target else "holds"
                raise _error(out, f"{what} an input of this command ({source}); refusing to "
                             "write over it, even with --overwrite")  # fmt: skip
            if source.is_dir() and target.is_relative_to(source):
                raise _error(out, f"lies inside an input folder of this command ({source}); "
                             "write outputs beside it, not into it")  # fmt: skip
        if cwd.is_relative_to(target):
            raise _error(out, "is the current folder or holds it; choose a new path")
        if _lexists(out.path):
            _check_replaceable(out, out.path, overwrite)
        _probe_writable(out.path, out)


def _check_replaceable(out: Output, path: Path, overwrite: bool) -> None:
    if not overwrite:
        what = "is a link to nothing" if not path.exists() else "already exists"
        raise _error(out, f"{what}; pass --overwrite to replace it")
    if path.exists() and stat.S_ISBLK(path.stat().st_mode):
        raise _error(out, "is a block device; not written")
    if out.folder and not path.is_dir():
        raise _error(out, f"exists and is not a folder; {out.flag} writes a folder (not replaced)")
    if not out.folder and path.is_dir():
        raise _error(out, f"is a folder; {out.flag} writes a file (not replaced)")
    if out.folder:
        written_by = _written_by(path)
        if written_by != out.kind:
            who = f"by {written_by}" if written_by else "by no vinenav command"
            raise _error(
                out,
                f"is a folder written {who}, not a {out.kind}; not replaced, even with --overwrite",
            )


def _written_by(folder: Path) -> str | None:
    try:
        data = json.loads((folder / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    kind = data.get("written_by") if isinstance(data, dict) else None
    return kind if isinstance(kind, str) else None


def temp_sibling(path: Path) -> Path:
    """A new hidden name beside ``path`` (``.NAME.<hex>.tmp``), not yet created."""
    path = path.absolute()
    return path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")


def _renameat2() -> Any:
    try:
        return ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return None


_RENAMEAT2 = _renameat2()
_AT_FDCWD = -100
_RENAME_NOREPLACE = 1


def _move_no_replace(source: Path, target: Path) -> None:
    """Rename ``source`` to ``target``; ``FileExistsError`` if anything is at ``target``."""
    if _RENAMEAT2 is not None:
        done = _RENAMEAT2(
            _AT_FDCWD, os.fsencode(source), _AT_FDCWD, os.fsencode(target), _RENAME_NOREPLACE
        )
        if done == 0:
            return
        err = ctypes.get_errno()
        if err not in (errno.ENOSYS, errno.EINVAL):
            raise OSError(err, os.strerror(err), str(target))
    if source.is_dir():  # no atomic way left: check, then move
        if _lexists(target):
            raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), str(target))
        source.rename(target)
    else:
        os.link(source, target)  # fails if target exists
        source.unlink()


def replace_path(source: Path, target: Path, *, replace: bool = True) -> None:
    """Move ``source`` onto ``target``.

    With ``replace``, an existing ``target`` (file or folder) is removed only once the new one is
    in place (what cannot be removed of it stays hidden beside it). Without, anything that
    appeared at ``target`` is kept and :class:`InputError` raised.
    """
    if not replace or not _lexists(target):
        try:
            _move_no_replace(source, target)
        except FileExistsError:
            raise InputError(
                "appeared while this command ran; it was kept, and this output not written "
                "(pass --overwrite to replace it)",
                path=target,
            ) from None
        return
    backup = temp_sibling(target)
    target.rename(backup)
    try:
        source.rename(target)
    except BaseException:
        backup.rename(target)
        raise
    if backup.is_dir() and not backup.is_symlink():
        shutil.rmtree(backup, ignore_errors=True)
    else:
        with contextlib.suppress(OSError):
            backup.unlink()


def write_bytes(path: Path, data: bytes, *, replace: bool = True) -> Path:
    """Write ``data`` to ``path`` through a hidden sibling, ``fsync`` and a rename.

    Missing parent folders are created. A stream (``/dev/stdout``) is written directly. Without
    ``replace`` nothing that is at ``path`` by then is replaced.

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
        tmp.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        replace_path(tmp, path.absolute(), replace=replace)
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


def write_text(path: Path, text: str, *, replace: bool = True) -> Path:
    """:func:`write_bytes` of ``text`` in UTF-8 (newlines as given)."""
    return write_bytes(path, text.encode("utf-8"), replace=replace)


def json_text(data: Any) -> str:
    """``data`` as indented strict JSON.

    Raises:
        InputError: a value is NaN or infinite (statistics of data out of range).
    """
    try:
        return json.dumps(data, indent=1, allow_nan=False) + "\n"
    except ValueError:
        raise InputError(
            "the results hold NaN or infinite values (inputs with values out of range?); "
            "nothing was written"
        ) from None


def write_json(path: Path, data: Any, *, replace: bool = True) -> Path:
    """:func:`write_text` of ``data`` as indented strict JSON (see :func:`json_text`)."""
    return write_text(path, json_text(data), replace=replace)


def bag_kind(command: str) -> str:
    """The kind of the bags ``vinenav COMMAND`` writes (see :class:`Output`)."""
    return f"vinenav {command} bag"


def report_kind(command: str) -> str:
    """The kind of the report folders ``vinenav COMMAND`` writes (see :class:`Output`)."""
    return f"vinenav {command} report"


def mark_folder(folder: Path, kind: str) -> None:
    """Say in ``folder`` which kind of vinenav output it is (:data:`MARKER`)."""
    write_text(folder / MARKER, json.dumps({"written_by": kind}) + "\n")


def new_folder_mode() -> int:
    """The permissions a new folder gets here (0o777 less the umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o777 & ~mask


@contextmanager
def staged_folder(path: Path, *, kind: str | None = None, replace: bool = True) -> Iterator[Path]:
    """Build a folder output in a hidden sibling that is moved onto ``path`` when the block ends.

    Yields the sibling (created, empty). With ``kind`` the folder is marked as that kind of
    output (:func:`mark_folder`). On any exception, ``KeyboardInterrupt`` included, the sibling
    is removed and ``path`` stays as it was: the output appears complete or not at all. Without
    ``replace``, a folder that appeared at ``path`` meanwhile is kept (:class:`InputError`).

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
        if kind is not None:
            mark_folder(work, kind)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    try:
        replace_path(work, path.absolute(), replace=replace)
    except OSError as exc:
        shutil.rmtree(work, ignore_errors=True)
        raise InputError(f"cannot write the folder: {exc.strerror or exc}", path=path) from exc
    except InputError:
        shutil.rmtree(work, ignore_errors=True)
        raise
