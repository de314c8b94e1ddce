"""The smooth pacer of ``vinenav simulate --live --rate auto``: a clock that follows a bursty,
slow run without jumping, and the producer/consumer hand-over around it."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from vinenav.stream.pacing import PaceClock, SmoothPacer

STAMP_STEP_S = 0.01
"""The run's messages: one every 10 ms of simulated time (the IMU's rate)."""
WALL_STEP_S = 0.001


def run_bursty(
    clock: PaceClock, frame_s: float, render_wall_s: float, duration_s: float, max_lead_s: float
) -> tuple[np.ndarray, np.ndarray, list[float]]:
    """A run that, like the camera's, makes the ``frame_s`` of messages behind a frame at once,
    one frame every ``render_wall_s`` wall seconds, held back ``max_lead_s`` ahead of the clock.

    Returns:
        wall times (s) and clock values (s) every wall millisecond, and each message's release
        lag behind the clock (clock minus stamp when taken: never negative).
    """
    stamps = np.arange(0.0, duration_s + 1e-9, STAMP_STEP_S)
    made = taken = 0
    next_frame = 0.0
    walls, sims, lags = [], [], []
    now = 0.0
    while taken < len(stamps):
        sim_s = clock.sim_s
        if (
            made < len(stamps)
            and now >= next_frame
            and (sim_s is None or stamps[made] - sim_s <= max_lead_s)
        ):
            chunk_end = stamps[made] + frame_s
            while made < len(stamps) and stamps[made] < chunk_end - 1e-9:
                clock.made(now, float(stamps[made]))
                made += 1
            next_frame = now + render_wall_s
            if made == len(stamps):
                clock.finish(now)
        sim_s = clock.update(now)
        if sim_s is not None:
            walls.append(now)
            sims.append(sim_s)
            while taken < made and stamps[taken] <= sim_s:
                lags.append(sim_s - float(stamps[taken]))
                taken += 1
        now += WALL_STEP_S
    return np.array(walls), np.array(sims), lags


def test_the_clock_follows_a_slow_bursty_run_evenly():
    # 15 frames a simulated second, each rendered in 0.25 wall s: 0.27x real time, in bursts
    frame_s, render_wall_s = 1.0 / 15.0, 0.25
    throughput = frame_s / render_wall_s
    walls, sims, lags = run_bursty(PaceClock(1.0), frame_s, render_wall_s, 40.0, 3.0)
    assert min(lags) >= 0.0  # nothing goes out before the clock reaches it
    assert np.all(np.diff(sims) >= 0.0)
    # after the first throughput window, the rate over every 50 wall ms stays within 25 % of the
    # run's pace: a frame's burst does not show (it would be 0.067 s in one step, then nothing)
    steady = walls >= walls[0] + 10.0
    w, s = walls[steady], sims[steady]
    per_50ms = np.diff(s[::50]) / np.diff(w[::50])
    print(f"rate over 50 ms: {per_50ms.min():.3f}-{per_50ms.max():.3f} (pace {throughput:.3f})")
    assert np.all(np.abs(per_50ms - throughput) <= 0.25 * throughput)
    assert np.max(np.diff(s)) <= 2.0 * throughput * WALL_STEP_S
    # and it keeps up with the run: the whole run out within a few seconds of its making
    assert walls[-1] <= 40.0 / throughput + 10.0


def test_a_run_faster_than_max_rate_goes_out_at_max_rate():
    clock = PaceClock(1.0)
    walls, sims, _ = run_bursty(clock, 0.1, 0.01, 20.0, 3.0)  # (10x real time, held back)
    steady = (walls >= walls[0] + 6.0) & (walls <= walls[-1] - 4.0)
    rate = np.diff(sims[steady]) / np.diff(walls[steady])
    assert rate == pytest.approx(np.ones_like(rate), abs=1e-6)


def test_a_run_that_stops_stops_the_clock_at_its_last_message():
    clock = PaceClock(1.0, lead_s=0.5)
    for k in range(101):  # 1 s of messages in 2 wall seconds, then nothing more
        clock.made(0.02 * k, 0.01 * k)
        clock.update(0.02 * k)
    assert clock.sim_s is not None and clock.sim_s < 1.0
    values = [clock.update(2.0 + 0.1 * k) for k in range(200)]
    assert max(v for v in values if v is not None) <= 1.0
    assert values[-1] == pytest.approx(1.0, abs=0.05)  # it slowed down on the way, to a stop
    assert clock.rate < 0.01


def test_the_pacer_hands_every_message_over_in_order_and_cancel_ends_it():
    pacer: SmoothPacer[int] = SmoothPacer(50.0, lead_s=0.1, max_lead_s=0.3, window_s=0.2)
    got: list[tuple[float, int]] = []

    def consume() -> None:
        while (item := pacer.take()) is not None:
            got.append(item)

    consumer = threading.Thread(target=consume)
    consumer.start()
    for k in range(500):
        pacer.hold(0.01 * k)
        pacer.put(0.01 * k, k)
    pacer.finish()
    consumer.join(30.0)
    assert not consumer.is_alive()
    assert [k for _, k in got] == list(range(500))
    stats = pacer.stats()
    assert stats.released == 500 and stats.sim_s == pytest.approx(4.99)

    cut: SmoothPacer[int] = SmoothPacer(1.0, lead_s=0.1, max_lead_s=0.3)
    for k in range(100):
        cut.put(0.01 * k, k)
    cut.cancel()
    assert cut.take() is None
    cut.hold(100.0)  # (returns at once)
