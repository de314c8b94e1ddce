"""The output rule and writers of :mod:`vinenav.output_files`, function by function."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from vinenav.errors import InputError
from vinenav.output_files import (
    MARKER,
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

    monkeypatch.setattr(Path, "rename", broken)
    with pytest.raises(InputError, match="No space left"):
        write_bytes(target, b"new")
    assert target.read_bytes() == b"old"
    assert names(tmp_path) == ["data.csv"]


def test_interrupt_while_writing_leaves_the_old_file(tmp_path: Path, monkeypatch) -> None:
    target = tmp_path / "s.json"
    target.write_text("{}")

    def interrupted(self: Path, other: Path) -> Path:
        raise KeyboardInterrupt

    monkeypatch.setattr(Path, "rename", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_json(target, {"a": 1})
    assert target.read_text() == "{}" and names(tmp_path) == ["s.json"]


def test_json_refuses_nan(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="NaN or infinite"):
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
                    [Output("--out-bag", out, kind="bag")], [bag / "run.mcap"], overwrite=True
                )
        with pytest.raises(InputError, match="is an input"):
            check_outputs([Output("--tum", tmp_path / "log")], [tmp_path / "log"], overwrite=True)

    def test_kinds_and_markers_protect_unrelated_folders(self, tmp_path: Path) -> None:
        photos = tmp_path / "photos"
        photos.mkdir()
        (photos / "a.jpg").write_text("x")
        bag = Output("--out-bag", photos, kind="vinenav gnss bag")
        with pytest.raises(InputError, match="written by no vinenav command, not a vinenav gnss"):
            check_outputs([bag], [], overwrite=True)
        (photos / MARKER).write_text('{"written_by": "vinenav simulate bag"}')
        with pytest.raises(InputError, match="written by vinenav simulate bag, not a vinenav gnss"):
            check_outputs([bag], [], overwrite=True)
        (photos / MARKER).write_text('{"written_by": "vinenav gnss bag"}')
        check_outputs([bag], [], overwrite=True)  # the same kind of output: may be replaced
        with pytest.raises(InputError, match="is a folder"):
            check_outputs([Output("--tum", photos)], [], overwrite=True)
        plain = tmp_path / "file"
        plain.write_text("x")
        with pytest.raises(InputError, match="not a folder"):
            check_outputs([Output("--out", plain, kind="report")], [], overwrite=True)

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

    def test_inside_an_input_folder_nested_outputs_and_the_current_folder(
        self, tmp_path: Path, monkeypatch
    ) -> None:
        bag = tmp_path / "run"
        bag.mkdir()
        (bag / "metadata.yaml").write_text("x")
        for name in ("metadata.yaml", "new.tum"):  # a file of the recording, or a new one in it
            with pytest.raises(InputError, match="inside an input folder"):
                check_outputs([Output("--tum", bag / name)], [bag], overwrite=True)
        assert (bag / "metadata.yaml").read_text() == "x"
        outs = [
            Output("--tum", tmp_path / "nb" / "f.tum"),
            Output("--out-bag", tmp_path / "nb", kind="b"),
        ]
        with pytest.raises(InputError, match="one inside the other"):
            check_outputs(outs, [], overwrite=True)
        monkeypatch.chdir(bag)
        with pytest.raises(InputError, match="current folder"):
            check_outputs([Output("--out", Path(), kind="r")], [], overwrite=True)

    def test_loops_and_long_names_are_one_line(self, tmp_path: Path) -> None:
        (tmp_path / "a").symlink_to(tmp_path / "b")
        (tmp_path / "b").symlink_to(tmp_path / "a")
        with pytest.raises(InputError, match="loop of symbolic links"):
            check_outputs([Output("--tum", tmp_path / "a")], [], overwrite=False)
        with pytest.raises(InputError, match="loop of symbolic links"):
            check_outputs([Output("--tum", tmp_path / "x.tum")], [tmp_path / "a"], overwrite=False)
        for length in (245, 256):  # the temporary name is longer than the name itself
            with pytest.raises(InputError, match="cannot write into"):
                check_outputs([Output("--tum", tmp_path / ("n" * length))], [], overwrite=False)

    def test_a_dangling_link_as_folder_or_output(self, tmp_path: Path) -> None:
        (tmp_path / "gone").symlink_to(tmp_path / "nowhere")
        with pytest.raises(InputError, match="a link to nothing"):
            check_outputs([Output("--tum", tmp_path / "gone" / "x.tum")], [], overwrite=False)
        with pytest.raises(InputError, match="is a link to nothing; pass --overwrite"):
            check_outputs([Output("--tum", tmp_path / "gone")], [], overwrite=False)


def test_without_replace_nothing_that_appeared_meanwhile_is_replaced(tmp_path: Path) -> None:
    target = tmp_path / "race.tum"
    target.write_text("the user's")
    with pytest.raises(InputError, match="appeared while this command ran"):
        write_bytes(target, b"ours", replace=False)
    assert target.read_text() == "the user's" and names(tmp_path) == ["race.tum"]
    folder = tmp_path / "report"
    with pytest.raises(InputError, match="appeared"), staged_folder(folder, replace=False) as work:
        (work / "index.html").write_text("ours")
        folder.mkdir()
        (folder / "thesis.tex").write_text("precious")
    assert names(folder) == ["thesis.tex"]
    assert names(tmp_path) == ["race.tum", "report"]


def test_a_marked_folder_says_its_kind(tmp_path: Path) -> None:
    with staged_folder(tmp_path / "r", kind="vinenav evaluate report") as work:
        (work / "index.html").write_text("page")
    check_outputs(
        [Output("--out", tmp_path / "r", kind="vinenav evaluate report")], [], overwrite=True
    )


def test_dev_stdout_is_a_stream(capfd) -> None:
    check_outputs([Output("--json", Path("/dev/stdout"))], [], overwrite=False)
    write_bytes(Path("/dev/stdout"), b"{}\n")
    assert capfd.readouterr().out == "{}\n"
