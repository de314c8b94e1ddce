"""Content-addressed caching of pipeline stage outputs.

A stage's key hashes its name, its parameters, the keys of its inputs and the digest of vinenav's
own source, so a re-run recomputes exactly the stages whose inputs or code changed. Each stage
writes into a fresh temporary folder that is renamed to ``<cache>/<stage>-<key>`` only when the
stage succeeded: an interrupted or failed stage leaves nothing that a later run could mistake for
a result.

The cache is bounded: after a stage stores a new result, the results used longest ago are removed
until the cache is within ``$VINENAV_CACHE_MAX_GB`` (default 20 GB; ``inf``: no limit). A use is a
store or a hit (a hit touches the folder's mtime). Results used in the last hour are never
removed (a running experiment or sweep may still read them), nor anything in the cache folder
that is not a stage result (``<stage>-<16 hex digits>``), such as the robot_localization build
the tests keep there. A removed result is renamed away first, so it vanishes at once.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import vinenav
from vinenav.errors import InputError
from vinenav.output_files import staged_folder, temp_sibling

CACHE_ENV = "VINENAV_CACHE"
MAX_GB_ENV = "VINENAV_CACHE_MAX_GB"
DEFAULT_MAX_GB = 20.0
"""Default bound of the cache: about 40 recordings of the shipped 30 s experiments with camera."""
RECENT_USE_S = 3600.0
"""Results used this recently (seconds) are never removed."""
_ENTRY = re.compile(r"[A-Za-z0-9_]+-[0-9a-f]{16}")


def default_cache_dir() -> Path:
    """``$VINENAV_CACHE``, else ``$XDG_CACHE_HOME/vinenav`` (``~/.cache/vinenav``)."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "vinenav"


def cache_budget_bytes() -> float:
    """``$VINENAV_CACHE_MAX_GB`` in bytes (default :data:`DEFAULT_MAX_GB`; ``inf``: no limit).

    Raises:
        InputError: a value that is not a number of GB >= 0 (names the variable).
    """
    raw = os.environ.get(MAX_GB_ENV, "").strip()
    if not raw:
        return DEFAULT_MAX_GB * 1e9
    try:
        gb = float(raw)
    except ValueError:
        gb = math.nan
    if not gb >= 0:
        raise InputError(
            f"expected a cache size in GB >= 0 (e.g. 20, or inf for no limit), got {raw!r}",
            field=f"${MAX_GB_ENV}",
        )
    return gb * 1e9


def _folder_bytes(folder: Path) -> int:
    total = 0
    for parent, _dirs, files in os.walk(folder):
        for name in files:
            try:
                total += (Path(parent) / name).lstat().st_size
            except OSError:
                continue
    return total


@lru_cache(maxsize=1)
def code_digest() -> str:
    """SHA-256 over vinenav's Python sources and shipped data (changes when the code does)."""
    root = Path(vinenav.__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*")):
        if path.is_file() and path.suffix in {".py", ".j2", ".yaml"}:
            digest.update(str(path.relative_to(root)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def file_fingerprint(path: Path) -> str:
    """Identity of a user's input file or bag folder: resolved path, sizes and mtimes."""
    paths = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    parts = [str(path.resolve())]
    for item in paths:
        stat = item.stat()
        parts.append(f"{item.name}:{stat.st_size}:{stat.st_mtime_ns}")
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()


def stage_key(stage: str, params: dict[str, Any], inputs: list[str]) -> str:
    """The cache key of one stage run (hex, 16 characters)."""
    payload = json.dumps(
        {"stage": stage, "params": params, "inputs": inputs, "code": code_digest()},
        sort_keys=True,
        default=str,
    )
    return hashlib.sha256(payload.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class StageResult:
    """Where a stage's outputs are, its key, and whether they came from the cache."""

    folder: Path
    key: str
    cached: bool


@dataclass
class Pruned:
    """What the cache removed to stay within its bound (this process, so far)."""

    results: int = 0
    bytes: int = 0
    budget_bytes: float = math.inf
    names: list[str] = field(default_factory=list)

    def summary(self) -> str | None:
        """One line for the user, or None when nothing was removed."""
        if not self.results:
            return None
        return (
            f"removed {self.results} cached stage result(s) used longest ago "
            f"({self.bytes / 1e9:.1f} GB) to keep the cache within {self.budget_bytes / 1e9:g} GB "
            f"(${MAX_GB_ENV})"
        )


class StageCache:
    """Runs stages at most once per key, keeping their outputs under ``root`` (bounded by
    ``budget_bytes``, default :func:`cache_budget_bytes`)."""

    def __init__(self, root: Path, budget_bytes: float | None = None) -> None:
        self.root = root
        self.budget_bytes = cache_budget_bytes() if budget_bytes is None else budget_bytes
        self.pruned = Pruned(budget_bytes=self.budget_bytes)

    def run(
        self,
        stage: str,
        params: dict[str, Any],
        inputs: list[str],
        produce: Callable[[Path], None],
    ) -> StageResult:
        """The outputs of ``stage``: from the cache, or made by ``produce(folder)`` now.

        ``produce`` writes its files into the folder it is given; the folder becomes the cached
        result only if ``produce`` returns normally.
        """
        key = stage_key(stage, params, inputs)
        final = self.root / f"{stage}-{key}"
        if final.is_dir():
            _touch(final)
            return StageResult(final, key, cached=True)
        self.root.mkdir(parents=True, exist_ok=True)
        try:
            with staged_folder(final, replace=False) as work:
                produce(work)
        except InputError:
            # Another process (a sweep worker) finished the same stage first: use its result.
            if not final.is_dir():
                raise
            _touch(final)
            return StageResult(final, key, cached=True)
        _touch(final)
        self.prune(keep=final)
        return StageResult(final, key, cached=False)

    def prune(self, keep: Path | None = None, now: float | None = None) -> None:
        """Remove the stage results used longest ago until the cache fits its budget; never
        ``keep``, a result used in the last :data:`RECENT_USE_S`, or anything not a result."""
        if math.isinf(self.budget_bytes):
            return
        now = time.time() if now is None else now
        entries: list[tuple[float, int, Path]] = []
        for path in self.root.iterdir():
            if not _ENTRY.fullmatch(path.name) or path.is_symlink() or not path.is_dir():
                continue
            try:
                used = path.stat().st_mtime
            except OSError:
                continue
            entries.append((used, _folder_bytes(path), path))
        total = sum(size for _, size, _ in entries)
        for used, size, path in sorted(entries):
            if total <= self.budget_bytes:
                return
            if path == keep or now - used < RECENT_USE_S:
                continue
            trash = temp_sibling(path)
            try:
                path.rename(trash)
            except OSError:
                continue  # another process removed or is removing it
            shutil.rmtree(trash, ignore_errors=True)
            total -= size
            self.pruned.results += 1
            self.pruned.bytes += size
            self.pruned.names.append(path.name)


def _touch(folder: Path) -> None:
    """Mark a result as used now (its folder's mtime)."""
    with contextlib.suppress(OSError):  # a read-only cache still serves its results
        os.utime(folder)
