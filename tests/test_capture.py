"""``mocapctl capture``: devices to streams, in-process and in real pipelines."""

import io
import os
import signal
import subprocess
import time

import orjson
import pytest

from mocapctl.cli import cli
from formats.stream import StreamReader
from tests.support.cli import main_cli, mocapctl_argv
from tests.support.paths import ROOT


def read_stream(data: bytes):
    reader = StreamReader(io.BytesIO(data), "<capture>")
    frames = list(reader)
    return reader.header, frames, reader.end


def test_capture_synth_writes_header_frames_and_end(runner):
    res = runner.invoke(cli, ["capture", "--device", "synth:walk?frames=12&rate=30"])
    assert res.exit_code == 0, res.output
    header, frames, end = read_stream(res.stdout_bytes)
    assert header.source == "synth:walk?frames=12&rate=30"
    assert (header.kind, header.frame_rate, header.frame_count, header.units) == ("mechanical", 30.0, 12, "in")
    assert len(header.skeleton) == 23 and header.markers is None
    assert [f["index"] for f in frames] == list(range(12))
    assert frames[3]["time"] == 3 / 30 and len(frames[3]["channels"]) == 57
    assert "wall" not in frames[0]  # only realtime frames carry wall-clock times
    assert end == {"type": "end", "frames": 12, "reason": "complete"}


def test_frames_limit_ends_with_stopped_and_the_header_says_how_many(runner):
    res = runner.invoke(cli, ["capture", "--device", "synth:walk", "--frames", "5"])
    header, frames, end = read_stream(res.stdout_bytes)
    assert header.frame_count == 5 and len(frames) == 5 and end["reason"] == "stopped"


def test_loop_makes_frame_count_null(runner):
    res = runner.invoke(cli, ["capture", "--device", "synth:walk?frames=4", "--loop", "--frames", "10"])
    header, frames, end = read_stream(res.stdout_bytes)
    assert header.frame_count == 10 and len(frames) == 10
    res = runner.invoke(cli, ["capture", "--device", "synth:walk?frames=4&loop=1&limit=9"])
    header, frames, end = read_stream(res.stdout_bytes)
    assert header.frame_count == 9 and end["reason"] == "stopped"


def test_output_file_is_written_and_not_overwritten_without_force(runner, tmp_path):
    out = tmp_path / "take.ndjson"
    assert runner.invoke(cli, ["capture", "-d", "synth:walk?frames=3", "-o", str(out)]).exit_code == 0
    assert read_stream(out.read_bytes())[2]["frames"] == 3
    res = runner.invoke(cli, ["capture", "-d", "synth:walk?frames=4", "-o", str(out)])
    assert res.exit_code == 1 and read_stream(out.read_bytes())[2]["frames"] == 3
    assert runner.invoke(cli, ["capture", "-d", "synth:walk?frames=4", "-o", str(out), "-f"]).exit_code == 0
    assert read_stream(out.read_bytes())[2]["frames"] == 4


@pytest.mark.parametrize("uri, message", [
    ("nope:x", "unknown device scheme 'nope'"),
    ("bvh:missing.bvh", "missing.bvh: no such file"),
    ("synth:walk?speed=2", "unknown option 'speed'"),
])
def test_device_errors_are_one_line_and_exit_2(uri, message):
    res = main_cli("capture", "--device", uri)
    assert res.returncode == 2 and res.stdout == b""
    err = res.stderr.decode()
    assert err.count("\n") == 1 and message in err and "Traceback" not in err


def test_realtime_frames_are_flushed_one_by_one(tmp_path):
    """A reader of a realtime capture sees the first frame long before the take ends."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(mocapctl_argv("capture", "-d", "synth:walk?frames=400&rate=20", "--realtime"),
                            stdout=subprocess.PIPE, env=env)
    try:
        header = orjson.loads(proc.stdout.readline())
        first = orjson.loads(proc.stdout.readline())
        assert header["type"] == "header" and first["index"] == 0
        assert proc.poll() is None  # 400 frames at 20 Hz: 20 s to go, and we already have frame 0
        assert first["wall"] > 0 and first["latency"] >= 0
    finally:
        proc.kill()
        proc.wait()


def test_capture_into_head_exits_quietly(shell):
    res = shell("mocapctl capture --device synth:walk?frames=5000 | head -n 3")
    assert res.returncode == 0, res.stderr
    assert res.stderr == b""
    assert len(res.stdout.splitlines()) == 3


def test_pipeline_capture_into_info(shell):
    res = shell("mocapctl capture --device synth:walk?frames=90 | mocapctl info --json -")
    assert res.returncode == 0, res.stderr
    summary = orjson.loads(res.stdout)
    assert summary["frames"] == 90 and summary["joints"] == 23 and summary["end_reason"] == "complete"


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_device_and_still_ends_the_stream(tmp_path, sig, code):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = tmp_path / "take.ndjson"
    proc = subprocess.Popen(mocapctl_argv("capture", "-d", "synth:walk", "--loop", "--realtime",
                                          "-o", str(out)), env=env, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        # wait until frames are flowing (the output file appears once the capture has started)
        while time.monotonic() < deadline:
            parts = [p for p in os.listdir(tmp_path) if p.endswith(".part")]
            if parts and os.path.getsize(tmp_path / parts[0]) > 20_000:
                break
            time.sleep(0.05)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, err
    header, frames, end = read_stream(out.read_bytes())
    assert header.frame_count is None and frames
    assert end["reason"] == "interrupted" and end["frames"] == len(frames)


def test_ctrl_c_on_a_realtime_capture_into_a_pipe_ends_the_stream():
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(mocapctl_argv("capture", "-d", "synth:walk?rate=30", "--realtime", "--loop"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    try:
        lines = [proc.stdout.readline() for _ in range(6)]  # the header and 5 frames, as they come
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)  # only the end record follows: it fits in the pipe
        # read through the file objects, not communicate(): it reads the raw pipe and would
        # skip whatever readline() had already buffered
        rest, err = proc.stdout.read(), proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    header, frames, end = read_stream(b"".join(lines) + rest)
    assert len(frames) >= 5 and end == {"type": "end", "frames": len(frames), "reason": "interrupted",
                                        "dropped": end["dropped"]}  # realtime: frames skipped, counted
    assert err == b""
