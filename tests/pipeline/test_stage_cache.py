"""The stage cache: one run per key, and a bound on its size that never costs a user's files."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from vinenav.errors import InputError
from vinenav.pipeline.stage_cache import (
    MAX_GB_ENV,
    RECENT_USE_S,
    StageCache,
    cache_budget_bytes,
)


def _writer(nbytes: int):
    def produce(folder: Path) -> None:
        (folder / "out.bin").write_bytes(b"x" * nbytes)

    return produce


def _age(folder: Path, seconds: float) -> None:
    then = time.time() - seconds
    os.utime(folder, (then, then))


def test_a_stage_runs_once_per_key_and_a_hit_marks_it_used(tmp_path: Path) -> None:
    cache = StageCache(tmp_path, budget_bytes=float("inf"))
    first = cache.run("wheel", {"a": 1}, [], _writer(10))
    _age(first.folder, 7200)
    again = cache.run("wheel", {"a": 1}, [], _writer(99))
    assert (first.cached, again.cached) == (False, True)
    assert again.folder == first.folder and (again.folder / "out.bin").stat().st_size == 10
    assert time.time() - again.folder.stat().st_mtime < 60  # the hit touched it
    assert cache.run("wheel", {"a": 2}, [], _writer(10)).folder != first.folder


def test_the_results_used_longest_ago_go_first_and_only_down_to_the_budget(
    tmp_path: Path,
) -> None:
    unbounded = StageCache(tmp_path, budget_bytes=float("inf"))
    old = [unbounded.run("simulate", {"seed": i}, [], _writer(1000)).folder for i in range(4)]
    for i, folder in enumerate(old):  # used 5, 4, 3, 2 hours ago
        _age(folder, (5 - i) * 3600)
    mine = tmp_path / "rl-oracle"  # not a stage result: never touched
    mine.mkdir()
    (mine / "big.bin").write_bytes(b"y" * 10_000)
    lookalike = tmp_path / "notes-0123456789abcdef.txt"
    lookalike.write_text("a file, not a result")
    _age(mine, 10 * 3600)

    cache = StageCache(tmp_path, budget_bytes=3500)
    new = cache.run("simulate", {"seed": 9}, [], _writer(1000))
    # 5000 bytes of results against 3500: the two used longest ago go, the rest stay.
    assert [f.exists() for f in old] == [False, False, True, True]
    assert new.folder.is_dir() and mine.is_dir() and (mine / "big.bin").exists()
    assert lookalike.read_text() == "a file, not a result"
    assert cache.pruned.results == 2 and cache.pruned.bytes == 2000
    summary = cache.pruned.summary()
    assert summary is not None and "removed 2 cached stage result(s)" in summary
    assert MAX_GB_ENV in summary
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no trash left


def test_results_used_in_the_last_hour_stay_even_over_budget(tmp_path: Path) -> None:
    unbounded = StageCache(tmp_path, budget_bytes=float("inf"))
    recent = unbounded.run("vo", {}, [], _writer(5000)).folder
    _age(recent, RECENT_USE_S - 120)
    stale = unbounded.run("wheel", {}, [], _writer(5000)).folder
    _age(stale, RECENT_USE_S + 120)
    cache = StageCache(tmp_path, budget_bytes=0)
    new = cache.run("gnss", {}, [], _writer(5000)).folder
    assert recent.is_dir() and new.is_dir() and not stale.exists()
    assert cache.pruned.results == 1


def test_nothing_is_removed_within_budget_or_without_a_limit(tmp_path: Path) -> None:
    unbounded = StageCache(tmp_path, budget_bytes=float("inf"))
    folder = unbounded.run("wheel", {}, [], _writer(1000)).folder
    _age(folder, 10 * 3600)
    unbounded.run("gnss", {}, [], _writer(1000))
    assert folder.is_dir() and unbounded.pruned.summary() is None
    roomy = StageCache(tmp_path, budget_bytes=1e6)
    roomy.run("vo", {}, [], _writer(1000))
    assert folder.is_dir() and roomy.pruned.results == 0


@pytest.mark.parametrize(("value", "expected"), [("", 20e9), ("2.5", 2.5e9), ("inf", float("inf"))])
def test_the_budget_comes_from_the_environment(monkeypatch, value: str, expected: float) -> None:
    monkeypatch.setenv(MAX_GB_ENV, value)
    assert cache_budget_bytes() == expected


@pytest.mark.parametrize("value", ["-1", "lots", "nan"])
def test_a_bad_budget_is_one_clear_error(monkeypatch, value: str) -> None:
    monkeypatch.setenv(MAX_GB_ENV, value)
    with pytest.raises(InputError, match=rf"\${MAX_GB_ENV}.*expected a cache size in GB"):
        cache_budget_bytes()
