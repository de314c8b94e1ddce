"""robot_localization's toggle and enable switches on the streaming core, without a transport."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import yaml

from tests.stream.test_core import config, odom
from vinenav.io.rl_params import read_rl_params
from vinenav.stream.core import CoreOutput
from vinenav.stream.switch import SwitchableCore
from vinenav.types import PoseSample

RATE_HZ = 50.0
"""Odometry messages per second (the filter runs at 10 Hz)."""


def live(core: SwitchableCore, start_s: float, end_s: float, vx: float = 1.0) -> None:
    """Odometry at ``vx`` m/s from ``start_s`` to ``end_s``, the clock ticking between."""
    n = round((end_s - start_s) * RATE_HZ)
    for i in range(n):
        t = start_s + i / RATE_HZ
        core.feed("/odom", odom(t, vx), t)
        core.tick(t + 0.5 / RATE_HZ)


def recorder() -> tuple[list[CoreOutput], SwitchableCore]:
    outputs: list[CoreOutput] = []
    return outputs, SwitchableCore(config(), on_output=outputs.append)


def test_toggled_off_the_state_holds_and_the_output_goes_on():
    outputs, core = recorder()
    live(core, 0.0, 2.0)
    x_before = outputs[-1].state.state[0]
    assert core.toggle(False) and not core.toggle(False)  # (status: changed, then not)
    n = len(outputs)
    live(core, 2.0, 4.0)  # moving on at 1 m/s
    off = outputs[n:]
    assert len(off) >= 18  # 10 Hz for 2 s
    xs = np.array([o.state.state[0] for o in off])
    np.testing.assert_allclose(xs, x_before, atol=1e-12)
    assert np.all(np.diff([o.state.stamp_s for o in off]) > 0)  # stamps follow the cycles
    assert core.counts()["ignored_while_off"] == 100 and core.counts()["processing"] == 0
    assert core.diagnostics()[0].message == "receiving"  # (not "silent": it kept sending)
    assert core.toggle(True)
    live(core, 4.0, 6.0)
    # fused again from the last cycle, not from before the pause: about 2 m more
    gain = outputs[-1].state.state[0] - x_before
    assert 1.7 < gain < 2.1, gain


def test_disabled_at_startup_nothing_is_published_until_enable():
    outputs: list[CoreOutput] = []
    core = SwitchableCore(replace(config(), disabled_at_startup=True), on_output=outputs.append)
    live(core, 0.0, 2.0)
    assert outputs == [] and core.counts()["enabled"] == 0
    assert core.enable() and not core.enable()
    live(core, 2.0, 2.2)
    # what came while disabled was fused: 1 m/s for 2 s
    assert 1.9 < outputs[0].state.state[0] < 2.2, outputs[0].state.state[0]


def test_set_pose_works_while_off_and_is_counted():
    outputs, core = recorder()
    live(core, 0.0, 1.0)
    core.toggle(False)
    core.set_pose(replace(_pose(), stamp_s=1.0), 1.0)
    live(core, 1.0, 2.0)
    np.testing.assert_allclose(outputs[-1].state.state[0:2], [4.0, -2.0], atol=1e-12)
    assert core.counts()["set_pose_calls"] == 1


def test_disabled_at_startup_is_read_from_the_yaml(tmp_path):
    path = tmp_path / "ekf.yaml"
    doc = {"frequency": 10.0, "odom0": "/odom", "odom0_config": [True] + [False] * 14}
    path.write_text(yaml.safe_dump(doc))
    assert not read_rl_params(path).disabled_at_startup  # (robot_localization's default)
    path.write_text(yaml.safe_dump({**doc, "disabled_at_startup": True}))
    params = read_rl_params(path)
    assert params.disabled_at_startup and not params.warnings


def _pose() -> PoseSample:
    return PoseSample(
        0.0, "odom", np.array([4.0, -2.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0]), np.eye(6) * 0.01
    )
