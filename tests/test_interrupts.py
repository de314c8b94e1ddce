"""Ctrl-C, SIGTERM and SIGHUP on real runs: valid shorter outputs, one message, nothing left.

The commands run as separate processes (``vinenav`` beside this interpreter) and get a real
signal while they work.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from vinenav import interrupts
from vinenav.io.rosbag.read import read_samples
from vinenav.io.trajectories import read_tum

VINENAV = str(Path(sys.executable).parent / "vinenav")


def _default_signals() -> None:
    """The child starts with the default handlers, as from an interactive shell: a suite run
    under ``nohup`` would otherwise hand it an ignored SIGHUP, which vinenav keeps ignored."""
    for sig in (signal.SIGHUP, signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_DFL)


def start(*args: object) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [VINENAV, *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a shell job is
        preexec_fn=_default_signals,
    )


def wait_for(condition: object, proc: subprocess.Popen[str], timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():  # type: ignore[operator]
        if proc.poll() is not None:
            pytest.fail(f"the command ended before the signal:\n{proc.communicate()}")
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail("the command never reached the point to interrupt")
        time.sleep(0.05)


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a running process, seconds (from /proc)."""
    fields = _stat_fields(Path(f"/proc/{pid}/stat"))
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _stat_fields(stat: Path) -> list[str]:
    """The fields of a ``/proc/PID/stat`` after the command name (state first)."""
    return stat.read_text().rsplit(")", 1)[1].split()


def group_is_gone(pgid: int, timeout_s: float = 20.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False


def hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_simulate_interrupted_leaves_a_valid_shorter_bag(tmp_path: Path, sig: signal.Signals):
    out = tmp_path / "run"
    proc = start("simulate", "--preset", "row_uturn", "--no-camera", "--out", out)
    wait_for(lambda: hidden(tmp_path), proc)  # the bag is being written
    time.sleep(1.0)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, stderr
    assert f"interrupted by {sig.name}: the bag holds the run until then" in stdout
    assert "Traceback" not in stderr
    stamps = [m.sample.stamp_s for m in read_samples(out) if m.topic == "/wheel/joint_states"]
    assert len(stamps) > 10 and stamps[-1] - stamps[0] < 100.0  # shorter than the planned run
    assert (out / "landmarks.csv").is_file() and (out / "scenario.yaml").is_file()
    assert hidden(tmp_path) == []


def test_simulate_with_render_workers_survives_sigterm_to_its_group(tmp_path: Path):
    out = tmp_path / "run"
    proc = start("simulate", "--preset", "thesis_straight", "--camera", "--jobs", 1, "--out", out)
    wait_for(lambda: hidden(tmp_path), proc, timeout_s=120)
    time.sleep(2.0)
    os.killpg(proc.pid, signal.SIGTERM)  # as `kill -TERM -PGID` or a stopping service does
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, stderr
    assert "interrupted by SIGTERM" in stdout, stderr
    topics = {m.topic for m in read_samples(out)}  # a valid bag (frames may not have come)
    assert {"/scan", "/imu/data", "/wheel/joint_states"} <= topics
    assert group_is_gone(proc.pid), "a render worker outlived the command"
    assert hidden(tmp_path) == []


def test_vo_interrupted_writes_the_frames_tracked(tmp_path: Path, shared_data: Path):
    tum = tmp_path / "vo.tum"
    dev = shared_data / "tum_fr1_rpy_dev"
    proc = start("vo", dev, "--tum", tum)
    # Start-up takes about 1.5 s of CPU, the 300 frames about 6 s more: wait for 3 s of the
    # process' own CPU time (not wall time, which a loaded machine stretches).
    wait_for(lambda: cpu_seconds(proc.pid) > 3.0, proc)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    poses = len(read_tum(tum))
    assert 0 < poses < 300
    assert f"interrupted by SIGINT: the outputs hold the {poses} frames tracked" in stdout
    assert "frames paired by" in stdout and "rgbd_assoc.txt" in stdout
    assert hidden(tmp_path) == []


@pytest.fixture
def installed_handlers() -> Iterator[None]:
    previous = {sig: signal.getsignal(sig) for sig in interrupts.HANDLED}
    interrupts.install()
    yield
    for sig, handler in previous.items():
        signal.signal(sig, handler)


def test_deferred_holds_a_signal_until_the_block_is_done(installed_handlers: None):
    done = []
    with pytest.raises(KeyboardInterrupt), interrupts.deferred():
        os.kill(os.getpid(), signal.SIGTERM)
        with interrupts.deferred():  # nested: still held by the outer block
            os.kill(os.getpid(), signal.SIGHUP)
            done.append("inner")
        done.append("outer")
    assert done == ["inner", "outer"]
    assert interrupts.last_signal() is signal.SIGHUP and interrupts.exit_code() == 129
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(1.0)  # the handler raises here at the latest
    assert interrupts.exit_code() == 143


def _group_size(pgid: int) -> int:
    count = 0
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = _stat_fields(stat)
        except OSError:
            continue
        count += int(fields[2]) == pgid
    return count


@pytest.mark.parametrize(
    ("processes", "settle_s"),
    [(2, 0.0), (4, 3.0)],
    ids=["while-the-cluster-starts", "while-the-workers-score"],
)
def test_ctrl_c_on_tune_is_one_line_and_stops_its_dask_workers(
    tmp_path: Path, shared_data: Path, processes: int, settle_s: float
):
    """Ctrl-C reaches the whole foreground group (the command and its local Dask workers): the
    command says one line, no worker prints its cancelled work, nothing is left running; also
    when it comes as the first worker process starts."""
    folder = shared_data / "robot_localization"
    out = tmp_path / "tuned.yaml"
    params = folder / "test_ekf_localization_node_bag2.yaml"
    proc = start("tune", folder / "test2.bag", "--params", params, "--out", out, "--workers", 2)
    wait_for(lambda: _group_size(proc.pid) >= processes, proc, timeout_s=120)
    time.sleep(settle_s)
    os.killpg(proc.pid, signal.SIGINT)  # what the terminal does on Ctrl-C
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGINT, stderr
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert lines == [
        "vinenav: interrupted by SIGINT before the command finished; only complete outputs were "
        "kept"
    ], stderr
    assert not out.exists() and hidden(tmp_path) == []
    assert group_is_gone(proc.pid), "a Dask worker outlived the command"


EXEC_PEER = """
import sys
from vinenav.__main__ import _forget_caught_interrupts
try:
    exec("raise KeyboardInterrupt")  # (caught: the program handles it, then exits 143)
except KeyboardInterrupt:
    pass
if sys.argv[1] == "forget":
    _forget_caught_interrupts()
raise SystemExit(143)
"""


@pytest.mark.parametrize(("how", "expected"), [("keep", -signal.SIGINT), ("forget", 143)])
def test_python_m_keeps_the_exit_code_after_an_interrupt_caught_inside_exec(
    tmp_path: Path, how: str, expected: int
):
    # CPython 3.11 under ``python -m`` ends by SIGINT once an interrupt went through exec() of a
    # string, whatever the exit code; vinenav's __main__ clears that mark on the way out.
    if how == "keep" and sys.version_info[:2] != (3, 11):
        pytest.skip("the exit by SIGINT is CPython 3.11's")
    (tmp_path / "exec_peer.py").write_text(EXEC_PEER)
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    proc = subprocess.run(
        [sys.executable, "-m", "exec_peer", how], env=env, timeout=60, check=False
    )
    assert proc.returncode == expected
