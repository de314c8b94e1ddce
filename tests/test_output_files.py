"""The output rule and writers of :mod:`vinenav.output_files`, function by function."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from vinenav.errors import InputError
from vinenav.output_files import (
    BAG_MARKERS,
    Output,
    check_outputs,
    replace_path,
    staged_folder,
    write_bytes,
    write_json,
)


def names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_write_bytes_replaces_the_whole_file_with_umask_permissions(tmp_path: Path) -> None:
    target = tmp_path / "x.txt"
    old = os.umask(0o022)
    try:
        write_bytes(target, b"first version, longer")
        write_bytes(target, b"second")
    finally:
        os.umask(old)
    assert target.read_bytes() == b"second"
    assert stat.S_IMODE(target.stat().st_mode) == 0o644  # not mkstemp's 0600
    assert names(tmp_path) == ["x.txt"]


def test_failed_replace_leaves_the_file_and_no_temporary(tmp_path: Path, monkeypatch) -> None:
    target = tmp_path / "data.csv"
    target.write_bytes(b"old")

    def broken(self: Path, other: Path) -> Path:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Path, "replace", broken)
    with pytest.raises(InputError, match="No space left"):
        write_bytes(target, b"new")
    assert target.read_bytes() == b"old"
    assert names(tmp_path) == ["data.csv"]


def test_interrupt_while_writing_leaves_the_old_file(tmp_path: Path, monkeypatch) -> None:
    target = tmp_path / "s.json"
    target.write_text("{}")

    def interrupted(self: Path, other: Path) -> Path:
        raise KeyboardInterrupt

    monkeypatch.setattr(Path, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_json(target, {"a": 1})
    assert target.read_text() == "{}" and names(tmp_path) == ["s.json"]


def test_json_refuses_nan(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="JSON"):
        write_json(tmp_path / "a.json", {"x": float("nan")})
    assert names(tmp_path) == []


def test_staged_folder_appears_complete_or_not_at_all(tmp_path: Path) -> None:
    out = tmp_path / "report"
    with pytest.raises(RuntimeError), staged_folder(out) as work:
        (work / "index.html").write_text("half")
        raise RuntimeError("figure failed")
    assert names(tmp_path) == []
    with staged_folder(out) as work:
        (work / "index.html").write_text("whole")
    assert names(out) == ["index.html"] and names(tmp_path) == ["report"]
    with staged_folder(out) as work:  # replacing: the old content goes whole
        (work / "summary.json").write_text("{}")
    assert names(out) == ["summary.json"] and names(tmp_path) == ["report"]


def test_replace_path_puts_the_old_back_when_the_move_fails(tmp_path: Path, monkeypatch) -> None:
    old, new = tmp_path / "bag", tmp_path / "new"
    old.mkdir()
    (old / "metadata.yaml").write_text("old")
    new.mkdir()
    real_rename = Path.rename

    def flaky(self: Path, target: Path) -> Path:
        if self == new:
            raise OSError(5, "Input/output error")
        return real_rename(self, target)

    monkeypatch.setattr(Path, "rename", flaky)
    with pytest.raises(OSError):
        replace_path(new, old)
    assert (old / "metadata.yaml").read_text() == "old"


class TestCheckOutputs:
    def test_existing_file_needs_overwrite(self, tmp_path: Path) -> None:
        path = tmp_path / "a.tum"
        path.write_text("keep")
        with pytest.raises(
            InputError, match=r"a\.tum: field '--tum': already exists; pass --overw"
        ):
            check_outputs([Output("--tum", path)], [], overwrite=False)
        check_outputs([Output("--tum", path)], [], overwrite=True)
        assert path.read_text() == "keep"  # checking never writes

    def test_an_input_is_refused_even_with_overwrite(self, tmp_path: Path) -> None:
        bag = tmp_path / "run"
        bag.mkdir()
        (bag / "metadata.yaml").write_text("x")
        for out in (bag, tmp_path):  # the input itself, or a folder holding it
            with pytest.raises(InputError, match="input of this command"):
                check_outputs(
                    [Output("--out-bag", out, folder=True)], [bag / "run.mcap"], overwrite=True
                )
        with pytest.raises(InputError, match="is an input"):
            check_outputs([Output("--tum", tmp_path / "log")], [tmp_path / "log"], overwrite=True)

    def test_kinds_and_markers_protect_unrelated_folders(self, tmp_path: Path) -> None:
        photos = tmp_path / "photos"
        photos.mkdir()
        (photos / "a.jpg").write_text("x")
        bag = Output("--out-bag", photos, folder=True, markers=BAG_MARKERS)
        with pytest.raises(InputError, match="did not write"):
            check_outputs([bag], [], overwrite=True)
        with pytest.raises(InputError, match="is a folder"):
            check_outputs([Output("--tum", photos)], [], overwrite=True)
        plain = tmp_path / "file"
        plain.write_text("x")
        with pytest.raises(InputError, match="not a folder"):
            check_outputs([Output("--out", plain, folder=True)], [], overwrite=True)

    def test_two_outputs_on_one_path(self, tmp_path: Path) -> None:
        path = tmp_path / "x"
        with pytest.raises(InputError, match="same path"):
            check_outputs([Output("--tum", path), Output("--json", path)], [], overwrite=False)

    def test_missing_parents_are_fine_a_file_as_parent_is_not(self, tmp_path: Path) -> None:
        check_outputs([Output("--tum", tmp_path / "a" / "b" / "c.tum")], [], overwrite=False)
        assert names(tmp_path) == []
        (tmp_path / "f").write_text("x")
        with pytest.raises(InputError, match="is not a folder"):
            check_outputs([Output("--tum", tmp_path / "f" / "c.tum")], [], overwrite=False)

    def test_streams_are_written_not_refused(self) -> None:
        check_outputs([Output("--json", Path("/dev/null"))], [], overwrite=False)
