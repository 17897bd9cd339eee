"""Realtime pacing: a slow consumer makes the device skip frames (counted), never queue them.

With ``realtime``, frame i is due at ``t0 + i / rate`` (``hal.pacing.Pacer``,
tested first with a fake clock). When the consumer
holds the capture up by more than a frame period, the frames whose time
has passed are dropped and counted (``Device.frames_dropped``, ``dropped``
in the end record), so the stream stays on the clock instead of blocking
and then bursting. How close to the clock it stays over a minute is
measured by tests/bench/bench_realtime.py, not here (no timed assertions).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time

import orjson
import pytest

import hal
from hal.pacing import Pacer
from tests.support.cli import main_cli, mocapctl_argv
from tests.support.paths import ROOT


class FakeClock:
    """A clock whose sleeps overshoot, like a busy machine's."""

    def __init__(self, overshoot=0.004):
        self.now = 1000.0
        self.overshoot = overshoot
        self.sleeps = []

    def __call__(self):
        return self.now

    def sleep(self, seconds):
        self.sleeps.append(seconds)
        self.now += seconds + self.overshoot
        return False


def test_pacer_schedule_is_absolute_so_lateness_does_not_accumulate():
    clock = FakeClock(overshoot=0.004)  # every wake-up 4 ms late
    pacer = Pacer(100.0, clock=clock)
    late = [pacer.wait(i, clock.sleep) for i in range(10_000)]
    # After 100 s of frames the schedule has not drifted: frame i is still due at t0 + i/100
    assert pacer.due(9_999) == pytest.approx(1000.0 + 99.99)
    assert max(late) == pytest.approx(0.004, abs=1e-9)
    assert clock.now - pacer.due(9_999) == pytest.approx(0.004, abs=1e-6)


def test_pacer_does_not_sleep_when_the_reader_is_behind():
    clock = FakeClock(overshoot=0.0)
    pacer = Pacer(10.0, clock=clock)
    pacer.wait(0, clock.sleep)
    clock.now += 1.0  # the consumer took a second over frame 0
    assert pacer.wait(5, clock.sleep) == pytest.approx(0.5)
    assert clock.sleeps == []  # frames 1..5 are overdue: delivered at once, not rescheduled
    assert pacer.wait(11, clock.sleep) == 0.0 and clock.sleeps[-1] == pytest.approx(0.1)


def test_pacer_stops_when_sleep_says_so():
    pacer = Pacer(1.0, clock=FakeClock())
    pacer.wait(0, lambda s: True)
    assert pacer.wait(1, lambda s: True) is None


def test_a_frame_is_overdue_once_its_time_passed_by_more_than_a_period():
    clock = FakeClock(overshoot=0.0)
    pacer = Pacer(10.0, clock=clock)
    assert not pacer.overdue(0) and pacer.t0 == 1000.0  # the first question fixes the schedule
    clock.now += 0.25  # frame 2 was due 0.05 s ago, frame 1 0.15 s ago: more than one 0.1 s period
    assert [pacer.overdue(i) for i in range(5)] == [True, True, False, False, False]
    assert pacer.behind(1) == pytest.approx(0.15) and pacer.behind(3) == pytest.approx(-0.05)


def test_a_consumer_that_stalls_makes_the_device_drop_frames_and_count_them():
    rate, limit = 100.0, 40
    with hal.open("synth:walk", realtime=True, loop=True, limit=limit, rate=rate) as dev:
        got = []
        for frame in dev.frames():
            got.append(frame)
            if frame.index == 3:
                time.sleep(0.1)  # ten frame periods
        assert dev.end_reason == "stopped"
    indices = [f.index for f in got]
    dropped = dev.frames_dropped
    assert dropped >= 9  # at least the frames due while we slept, past one period of slack
    assert len(got) + dropped == limit == dev.frames_delivered + dropped
    assert indices[:4] == [0, 1, 2, 3] and indices[4] >= 4 + 9
    assert all(f.time == f.index / rate for f in got)  # times stay those of the schedule


def test_without_realtime_nothing_is_dropped():
    with hal.open("synth:walk", loop=True, limit=50) as dev:
        for frame in dev.frames():
            if frame.index == 3:
                time.sleep(0.05)
    assert dev.frames_dropped == 0 and dev.frames_delivered == 50


CONSUMER = r"""
import sys, time
inp = sys.stdin.buffer
sys.stdout.buffer.write(inp.readline()); sys.stdout.flush()
time.sleep(1.0)   # stalls: capture fills the pipe, then blocks
sys.stdout.buffer.write(inp.read())
"""


def test_a_slow_reader_of_capture_gets_a_gapless_stream_on_the_clock_and_the_count_of_drops():
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    cap = subprocess.Popen(mocapctl_argv("capture", "-d", "synth:walk?rate=200", "--realtime", "--loop",
                                         "-n", "400"), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           env=env)
    consumer = subprocess.run([sys.executable, "-c", CONSUMER], stdin=cap.stdout, capture_output=True,
                              timeout=120)
    cap.stdout.close()
    cap.wait(120)
    assert cap.returncode == 0, cap.stderr.read()
    recs = [orjson.loads(line) for line in consumer.stdout.splitlines()]
    frames = [r for r in recs if r["type"] == "frame"]
    end = recs[-1]
    assert end["type"] == "end" and end["frames"] == len(frames)
    assert end["dropped"] > 0 and len(frames) + end["dropped"] == 400  # every frame accounted for
    assert [f["index"] for f in frames] == list(range(len(frames)))  # the stream index has no gaps
    steps = [round((b["time"] - a["time"]) * 200) for a, b in zip(frames, frames[1:])]
    assert min(steps) >= 1 and max(steps) > 1  # times on the 200 Hz grid, a jump where frames went


def test_capture_stats_reports_lateness_drift_and_drops_on_stderr():
    r = main_cli("capture", "-d", "synth:walk?frames=30&rate=500", "--realtime", "--stats")
    assert r.returncode == 0
    assert re.fullmatch(r"capture: 30 frames, 0 dropped, [0-9.]+ s; lateness after write: "
                        r"mean [0-9.]+ ms, p99 [0-9.]+ ms, max [0-9.]+ ms; "
                        r"last frame \(drift\) [0-9.]+ ms after its scheduled time\n", r.stderr.decode()) \
        or re.search(r"capture: \d+ frames, [1-9]\d* dropped", r.stderr.decode()), r.stderr
    end = orjson.loads(r.stdout.splitlines()[-1])
    assert end["frames"] + end["dropped"] == 30


def test_capture_stats_without_realtime_says_it_was_not_paced():
    r = main_cli("capture", "-d", "synth:walk?frames=30", "--stats")
    assert r.returncode == 0
    assert re.fullmatch(r"capture: 30 frames, 0 dropped, [0-9.]+ s \(\d+ frames/s; not paced: "
                        r"--realtime measures lateness\)\n", r.stderr.decode()), r.stderr
    assert "dropped" not in orjson.loads(r.stdout.splitlines()[-1])  # only realtime streams say
