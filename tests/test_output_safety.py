"""Every output of every command, against every way of losing a user's file.

The table :data:`OUTPUTS` names each command's output flags; the first test reads the command line
itself, so a new path option that is neither listed here as an output nor as an input fails the
suite. For each output the tests prove: an existing file is kept, an existing
folder is kept, an input is never written over (even with ``--overwrite``), ``--overwrite``
replaces an earlier output whole, nothing is left behind, and a read-only folder gives one line
and exit 2 before any work.
"""

from __future__ import annotations

import hashlib
import inspect
import os
import shutil
import subprocess
import typing
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml
from typer.models import OptionInfo, ParameterInfo
from typer.testing import CliRunner

from tests.conftest import REPO_ROOT
from vinenav.cli import app
from vinenav.pipeline.simulate import SimulateRequest, run_simulate
from vinenav.sim.presets import preset

CONFIGS = REPO_ROOT / "configs"
EXAMPLES = REPO_ROOT / "examples" / "tum_freiburg1_xyz"


@dataclass(frozen=True)
class Inputs:
    """Small real and simulated inputs, one per kind of command."""

    sim_bag: Path
    scenario: Path
    experiment: Path
    gt: Path
    est: Path
    jackal_bag: Path
    jackal_params: Path
    nmea: Path
    tum_rgbd: Path
    tune_params: Path


TUNE_PARAMS = """frequency: 30
two_d_mode: true
odom0: /ground_truth/odom
odom0_config: [true, true, false, false, false, true, false, false, false,
               false, false, false, false, false, false]
imu0: /imu/data
imu0_config: [false, false, false, false, false, true, false, false, false,
              false, false, true, false, false, false]
"""
"""A small filter on the short simulated run, so that tuning it takes a second."""


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory, shared_data: Path, test_data: Path) -> Inputs:
    root = tmp_path_factory.mktemp("inputs")
    run_simulate(
        SimulateRequest(out=root / "sim", preset="thesis_straight", duration_s=3.0, camera=False)
    )
    data = preset("thesis_straight").model_dump(mode="json")
    data["duration_s"] = 1.0
    data["sensors"]["camera"]["enabled"] = False
    (root / "scenario.yaml").write_text(yaml.safe_dump(data))
    experiment = {
        "name": "safety",
        "scenario": {"preset": "thesis_straight"},
        "duration_s": 2.0,
        "camera": False,
        "filters": {"ekf_gps": str(CONFIGS / "thesis_ekf_gps.yaml")},
        "gnss_params": str(CONFIGS / "navsat_rtk.yaml"),
        "groundtruth_methods": ["lsq"],
    }
    (root / "experiment.yaml").write_text(yaml.safe_dump(experiment))
    for name in ("freiburg1_xyz-groundtruth.txt", "freiburg1_xyz-rgbdslam.txt"):
        shutil.copy(EXAMPLES / name, root / name)
    rl = test_data / "robot_localization"
    shutil.copy(rl / "test2.bag", root / "test2.bag")
    shutil.copy(rl / "test_ekf_localization_node_bag2.yaml", root / "ekf.yaml")
    shutil.copy(test_data / "gnss" / "nmea-rtk.log", root / "rtk.nmea")
    (root / "tune.yaml").write_text(TUNE_PARAMS)
    return Inputs(
        sim_bag=root / "sim",
        scenario=root / "scenario.yaml",
        experiment=root / "experiment.yaml",
        gt=root / "freiburg1_xyz-groundtruth.txt",
        est=root / "freiburg1_xyz-rgbdslam.txt",
        jackal_bag=root / "test2.bag",
        jackal_params=root / "ekf.yaml",
        nmea=root / "rtk.nmea",
        tum_rgbd=shared_data / "tum_fr1_rpy_head",
        tune_params=root / "tune.yaml",
    )


@pytest.fixture(autouse=True)
def private_cache(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setenv("VINENAV_CACHE", str(tmp_path_factory.getbasetemp() / "safety_cache"))


@pytest.fixture(autouse=True)
def in_tmp_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Outputs a command writes by default (tune's report beside its YAML) land here."""
    monkeypatch.chdir(tmp_path)


DEFAULT_OUTPUTS = {("tune", "--out"): ["out.report.json"], ("tune", "--report"): ["tuned.yaml"]}
"""The other outputs a command writes when only the flag under test is given."""


@dataclass(frozen=True)
class Case:
    """How to run one command with one output, and which input to try to write over."""

    argv: Callable[[Inputs], list[str]]
    folder: bool
    an_input: Callable[[Inputs], Path]


def _p(*parts: object) -> list[str]:
    return [str(p) for p in parts]


COMMANDS: dict[str, Case] = {
    "evaluate": Case(lambda i: _p("evaluate", i.gt, i.est, "--no-re"), False, lambda i: i.est),
    "fuse": Case(
        lambda i: _p("fuse", i.jackal_bag, "--params", i.jackal_params),
        False,
        lambda i: i.jackal_bag,
    ),
    "wheel-odom": Case(lambda i: _p("wheel-odom", i.sim_bag), False, lambda i: i.sim_bag),
    "gnss": Case(lambda i: _p("gnss", i.nmea), False, lambda i: i.nmea),
    "vo": Case(lambda i: _p("vo", i.tum_rgbd, "--max-frames", 3), False, lambda i: i.tum_rgbd),
    "groundtruth": Case(lambda i: _p("groundtruth", i.sim_bag), False, lambda i: i.sim_bag),
    "simulate": Case(lambda i: _p("simulate", i.scenario), True, lambda i: i.scenario),
    "experiment": Case(lambda i: _p("experiment", i.experiment), True, lambda i: i.experiment),
    "tune": Case(
        lambda i: _p(
            "tune",
            i.jackal_bag,
            "--params",
            i.jackal_params,
            "--rounds",
            1,
            "--workers",
            0,
            "--no-process-noise",
        ),
        False,
        lambda i: i.jackal_bag,
    ),
    "sweep": Case(
        lambda i: _p("sweep", i.experiment, "--seeds", "0", "--workers", 1),
        True,
        lambda i: i.experiment,
    ),
}
OUTPUTS: dict[tuple[str, str], bool] = {
    ("evaluate", "--out"): True,
    ("evaluate", "--json"): False,
    ("fuse", "--tum"): False,
    ("fuse", "--out-bag"): True,
    ("wheel-odom", "--tum"): False,
    ("wheel-odom", "--out-bag"): True,
    ("gnss", "--tum"): False,
    ("gnss", "--out-bag"): True,
    ("vo", "--tum"): False,
    ("vo", "--out-bag"): True,
    ("groundtruth", "--tum"): False,
    ("groundtruth", "--out-bag"): True,
    ("simulate", "--out"): True,
    ("experiment", "--out"): True,
    ("sweep", "--out"): True,
    ("tune", "--out"): False,
    ("tune", "--report"): False,
}
"""(command, output flag) -> whether the output is a folder."""
INPUT_OPTIONS = {
    ("evaluate", "ref"), ("evaluate", "est"), ("fuse", "--params"), ("wheel-odom", "bag"),
    ("wheel-odom", "--config"), ("gnss", "source"), ("gnss", "--params"), ("gnss", "--filtered"),
    ("vo", "input_path"), ("vo", "--association"), ("groundtruth", "bag"),
    ("groundtruth", "--landmarks"), ("simulate", "scenario"),
    ("experiment", "--bag"), ("experiment", "--robot"), ("experiment", "--reference"),
    ("sweep", "experiment"), ("tune", "bags"), ("tune", "--params"),
    ("node", "--params"), ("node", "--wheel-params"), ("node", "--navsat-params"),
    ("node", "--vo-params"),
}  # fmt: skip
"""Path parameters that are read, never written (arguments by name, options by flag)."""
CASES = sorted(OUTPUTS)


def _mentions_path(annotation: object) -> bool:
    if annotation is Path:
        return True
    return any(_mentions_path(arg) for arg in typing.get_args(annotation))


def _path_parameters() -> set[tuple[str, str]]:
    """(command, label) of every parameter typed ``Path``: options by flag, arguments by name."""
    found = set()
    for info in app.registered_commands:
        callback = info.callback
        assert callback is not None
        name = info.name or callback.__name__
        hints = typing.get_type_hints(callback, include_extras=True)
        for param in inspect.signature(callback).parameters:
            hint = hints[param]
            if not _mentions_path(hint):
                continue
            meta = [m for m in getattr(hint, "__metadata__", ()) if isinstance(m, ParameterInfo)]
            # In Annotated form typer reads ``typer.Option("--json")``'s first word as the flag.
            decls = [
                d
                for m in meta
                if isinstance(m, OptionInfo)
                for d in (m.default, *(m.param_decls or ()))
                if isinstance(d, str) and d.startswith("-")
            ]
            is_option = any(isinstance(m, OptionInfo) for m in meta)
            label = (decls[0] if decls else "--" + param.replace("_", "-")) if is_option else param
            found.add((name, label))
    return found


def test_every_path_option_is_in_the_table():
    found = _path_parameters()
    unknown = found - set(OUTPUTS) - INPUT_OPTIONS
    assert not unknown, f"path options neither output nor input in this test: {sorted(unknown)}"
    assert set(OUTPUTS) <= found and found >= INPUT_OPTIONS
    commands = {name for name, _ in found}
    assert commands >= set(COMMANDS), "a command writing files has no case here"


def run(argv: list[str]) -> tuple[int, str, str]:
    result = CliRunner().invoke(app, argv)
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result.exit_code, result.stdout, result.stderr


def argv_with(inputs: Inputs, command: str, flag: str, path: Path, *extra: str) -> list[str]:
    return [*COMMANDS[command].argv(inputs), flag, str(path), *extra]


def tree_digest(path: Path) -> str:
    """A digest of a file, or of a folder's names and contents."""
    digest = hashlib.sha256()
    items = [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file())
    for item in items:
        digest.update(str(item.relative_to(path.parent)).encode())
        digest.update(item.read_bytes())
    return digest.hexdigest()


def leftovers(folder: Path) -> list[str]:
    """Hidden temporary siblings left in ``folder`` (there must be none)."""
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".") and ".tmp" in p.name)


def one_error_line(code: int, stderr: str, *fragments: str) -> None:
    assert code == 2, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("vinenav: error: "), stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


@pytest.mark.parametrize(("command", "flag"), CASES)
def test_an_existing_file_is_kept(inputs: Inputs, tmp_path: Path, command: str, flag: str):
    target = tmp_path / "mine"
    target.write_text("a file of the user's")
    code, _, err = run(argv_with(inputs, command, flag, target))
    one_error_line(code, err, str(target), flag, "already exists", "--overwrite")
    assert target.read_text() == "a file of the user's"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine"]
    if OUTPUTS[(command, flag)]:  # a folder output never replaces a plain file
        code, _, err = run(argv_with(inputs, command, flag, target, "--overwrite"))
        one_error_line(code, err, "not a folder")
        assert target.read_text() == "a file of the user's"


@pytest.mark.parametrize(("command", "flag"), CASES)
def test_an_existing_folder_is_kept(inputs: Inputs, tmp_path: Path, command: str, flag: str):
    folder = tmp_path / "photos"
    folder.mkdir()
    (folder / "a.jpg").write_bytes(b"\xff\xd8 holiday")
    before = tree_digest(folder)
    code, _, err = run(argv_with(inputs, command, flag, folder))
    one_error_line(code, err, "already exists")
    code, _, err = run(argv_with(inputs, command, flag, folder, "--overwrite"))
    expected = "written by no vinenav command" if OUTPUTS[(command, flag)] else "is a folder"
    one_error_line(code, err, expected)
    assert tree_digest(folder) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["photos"]


@pytest.mark.parametrize(("command", "flag"), CASES)
def test_an_input_is_never_written_over(inputs: Inputs, command: str, flag: str):
    source = COMMANDS[command].an_input(inputs)
    before = tree_digest(source)
    for extra in ((), ("--overwrite",)):
        code, _, err = run(argv_with(inputs, command, flag, source, *extra))
        one_error_line(code, err, "an input of this command")
    assert tree_digest(source) == before


@pytest.mark.parametrize(("command", "flag"), CASES)
def test_overwrite_replaces_an_earlier_output_whole(
    inputs: Inputs, tmp_path: Path, command: str, flag: str
):
    target = tmp_path / "out"
    code, _, err = run(argv_with(inputs, command, flag, target))
    assert code == 0, err
    assert target.exists()
    folder = OUTPUTS[(command, flag)]
    stale = target / "stale.txt" if folder else target
    if folder:
        stale.write_text("from before")
    else:
        stale.write_text(target.read_text() + "\nnot from vinenav")
    code, _, err = run(argv_with(inputs, command, flag, target, "--overwrite"))
    assert code == 0, err
    if folder:
        assert target.is_dir() and not stale.exists()  # replaced whole, never mixed
    else:
        assert "not from vinenav" not in target.read_text()
    assert leftovers(tmp_path) == []
    expected = sorted(["out", *DEFAULT_OUTPUTS.get((command, flag), [])])
    assert sorted(p.name for p in tmp_path.iterdir()) == expected


@pytest.fixture
def read_only_folder(tmp_path: Path) -> Iterator[Path]:
    """A folder nobody may write into, root included (``chattr +i``; ``chmod`` for others)."""
    folder = tmp_path / "locked"
    folder.mkdir()
    if os.geteuid() != 0:
        folder.chmod(0o555)
        yield folder
        folder.chmod(0o755)
        return
    chattr = shutil.which("chattr")
    done = chattr and subprocess.run([chattr, "+i", str(folder)], check=False).returncode == 0
    if not done:
        if os.environ.get("CI"):
            pytest.fail("cannot make a read-only folder as root (chattr +i failed)")
        pytest.skip("cannot make a read-only folder as root here (chattr +i failed)")
    yield folder
    subprocess.run([str(chattr), "-i", str(folder)], check=True)


@pytest.mark.parametrize(("command", "flag"), CASES)
def test_a_read_only_folder_is_one_line_before_any_work(
    inputs: Inputs, read_only_folder: Path, command: str, flag: str
):
    target = read_only_folder / "out"
    code, _, err = run(argv_with(inputs, command, flag, target))
    one_error_line(code, err, f"field '{flag}': cannot write into {read_only_folder}")
    assert list(read_only_folder.iterdir()) == []


FOLDER_INPUTS = {
    "wheel-odom": (lambda i: i.sim_bag, "metadata.yaml"),
    "groundtruth": (lambda i: i.sim_bag, "landmarks.csv"),
    "vo": (lambda i: i.tum_rgbd, "rgbd_assoc.txt"),
}
"""Commands that read a folder, and a file of it a careless output could replace."""


@pytest.mark.parametrize("command", sorted(FOLDER_INPUTS))
def test_nothing_is_written_into_an_input_folder(inputs: Inputs, command: str):
    folder_of, name = FOLDER_INPUTS[command]
    folder = folder_of(inputs)
    before = tree_digest(folder)
    for target in (folder / name, folder / "new.tum"):
        code, _, err = run(argv_with(inputs, command, "--tum", target, "--overwrite"))
        one_error_line(code, err, "inside an input folder")
    assert tree_digest(folder) == before


def test_overwrite_replaces_only_a_bag_of_the_same_kind(inputs: Inputs, tmp_path: Path):
    gnss_bag = tmp_path / "gnss_bag"
    assert run(argv_with(inputs, "gnss", "--out-bag", gnss_bag))[0] == 0
    before = tree_digest(gnss_bag)
    code, _, err = run(argv_with(inputs, "wheel-odom", "--out-bag", gnss_bag, "--overwrite"))
    one_error_line(code, err, "written by vinenav gnss bag, not a vinenav wheel-odom bag")
    assert tree_digest(gnss_bag) == before


def test_two_outputs_one_inside_the_other(inputs: Inputs, tmp_path: Path):
    argv = [*COMMANDS["fuse"].argv(inputs), "--out-bag", str(tmp_path / "nb"),
            "--tum", str(tmp_path / "nb" / "f.tum")]  # fmt: skip
    one_error_line(*run(argv)[::2], "lie one inside the other")
    assert list(tmp_path.iterdir()) == []
