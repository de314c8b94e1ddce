"""Content-addressed caching of pipeline stage outputs.

A stage's key hashes its name, its parameters, the keys of its inputs and the digest of vinenav's
own source, so a re-run recomputes exactly the stages whose inputs or code changed. Each stage
writes into a fresh temporary folder that is renamed to ``<cache>/<stage>-<key>`` only when the
stage succeeded: an interrupted or failed stage leaves nothing that a later run could mistake for
a result.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import vinenav
from vinenav.errors import InputError
from vinenav.output_files import staged_folder

CACHE_ENV = "VINENAV_CACHE"


def default_cache_dir() -> Path:
    """``$VINENAV_CACHE``, else ``$XDG_CACHE_HOME/vinenav`` (``~/.cache/vinenav``)."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "vinenav"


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


class StageCache:
    """Runs stages at most once per key, keeping their outputs under ``root``."""

    def __init__(self, root: Path) -> None:
        self.root = root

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
            return StageResult(final, key, cached=True)
        self.root.mkdir(parents=True, exist_ok=True)
        try:
            with staged_folder(final, replace=False) as work:
                produce(work)
        except InputError:
            # Another process (a sweep worker) finished the same stage first: use its result.
            if not final.is_dir():
                raise
            return StageResult(final, key, cached=True)
        return StageResult(final, key, cached=False)
