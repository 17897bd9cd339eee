"""``mocapctl fk``: positions added to every frame, the rest of the stream kept."""

from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import orjson
import pytest

from formats.model import Joint, Skeleton
from hal.kinematics import reference
from formats.stream import Header, LineSource, StreamReader, StreamWriter
from tests.support.cli import main_cli
from tests.support.paths import ROOT

POS = ("Xposition", "Yposition", "Zposition")
ZXY = ("Zrotation", "Xrotation", "Yrotation")
SKEL = Skeleton((
    Joint("Hips", -1, (0.0, 0.0, 0.0), POS + ("Xrotation", "Yrotation", "Zrotation")),
    Joint("LeftHip", 0, (5.0, 0.0, 0.0), ZXY),
    Joint("LeftKnee", 1, (0.0, -17.5, 0.0), ZXY),
    Joint("LeftAnkle", 2, (0.0, -15.5, 0.0), ZXY),
    Joint("LeftAnkle_End", 3, (0.0, -3.5, -1.5), (), end_site=True),
))


def channels(frames: int, seed: int = 0) -> np.ndarray:
    ch = np.random.default_rng(seed).uniform(-90, 90, (frames, SKEL.channel_count))
    ch[:, :3] = [1.0, 36.5, 2.0]
    return ch


def mechanical(ch: np.ndarray, reason: str | None = "complete", extra=None) -> bytes:
    buf = io.BytesIO()
    w = StreamWriter(buf, Header(kind="mechanical", frame_rate=120.0, source="test", units="cm",
                                 frame_count=len(ch), skeleton=SKEL, extra=extra or {}))
    for i, row in enumerate(ch):
        w.write({"time": i / 120.0, "channels": row.tolist(), "wall": 1000.0 + i})
    if reason:
        w.end(reason)
    return buf.getvalue()


def optical(frames: int = 3) -> bytes:
    buf = io.BytesIO()
    w = StreamWriter(buf, Header(kind="optical", frame_rate=30.0, markers=["a", "b"]))
    for i in range(frames):
        w.write({"time": i / 30.0, "positions": [[i, 1.5, -0.0], None]})
    w.end()
    return buf.getvalue()


def parse(data: bytes):
    r = StreamReader(io.BytesIO(data), "<out>")
    return r.header, list(r), r.end


# --------------------------------------------------------------------------- CliRunner

def test_fk_adds_positions_and_keeps_everything_else(runner):
    from mocapctl.cli import cli

    ch = channels(5)
    data = mechanical(ch, extra={"x-note": "kept"})
    result = runner.invoke(cli, ["fk"], input=data)
    assert result.exit_code == 0, result.output
    head, frames, end = parse(result.stdout_bytes)
    assert head == StreamReader(io.BytesIO(data)).header  # header passed on as it was
    assert end["reason"] == "complete" and end["frames"] == 5
    expected = reference.forward(SKEL, ch)
    for i, f in enumerate(frames):
        assert f["channels"] == ch[i].tolist()  # bit for bit
        assert f["wall"] == 1000.0 + i and f["time"] == i / 120.0
        np.testing.assert_allclose(f["positions"], expected[i], rtol=1e-9, atol=1e-9)


def test_zero_pose_gives_the_papers_absolute_coordinates(runner):
    from mocapctl.cli import cli

    result = runner.invoke(cli, ["fk", "--drop-channels"],
                           input=mechanical(np.zeros((1, SKEL.channel_count))))
    assert result.exit_code == 0, result.output
    _, [frame], _ = parse(result.stdout_bytes)
    assert "channels" not in frame
    assert frame["positions"] == [[0, 0, 0], [5, 0, 0], [5, -17.5, 0], [5, -33, 0], [5, -36.5, -1.5]]


def test_position_channels_add_mode(runner):
    from mocapctl.cli import cli

    ch = channels(3)
    result = runner.invoke(cli, ["fk", "--position-channels", "add"], input=mechanical(ch))
    assert result.exit_code == 0
    _, frames, _ = parse(result.stdout_bytes)
    np.testing.assert_allclose([f["positions"] for f in frames], reference.forward(SKEL, ch, "add"))


def test_optical_stream_passes_through_unchanged(runner):
    from mocapctl.cli import cli

    data = optical()
    result = runner.invoke(cli, ["fk"], input=data)
    assert result.exit_code == 0
    assert result.stdout_bytes == data


def test_reads_a_stream_file_and_writes_an_output_file(runner, tmp_path):
    from mocapctl.cli import cli

    src, dst = tmp_path / "in.jsonl", tmp_path / "out.jsonl"
    src.write_bytes(mechanical(channels(4)))
    assert runner.invoke(cli, ["fk", str(src), "-o", str(dst)]).exit_code == 0
    assert len(parse(dst.read_bytes())[1]) == 4
    again = main_cli("fk", str(src), "-o", str(dst))  # no --force
    assert again.returncode == 1 and b"output exists" in again.stderr
    assert runner.invoke(cli, ["fk", str(src), "-o", str(dst), "--force"]).exit_code == 0
    same = main_cli("fk", str(src), "-o", str(src), "--force")
    assert same.returncode == 1 and b"refusing to overwrite an input" in same.stderr


def test_more_frames_than_one_batch(runner):
    from mocapctl.cli import cli

    ch = channels(700, seed=3)
    result = runner.invoke(cli, ["fk"], input=mechanical(ch))
    _, frames, end = parse(result.stdout_bytes)
    assert [f["index"] for f in frames] == list(range(700)) and end["frames"] == 700
    np.testing.assert_allclose([f["positions"] for f in frames], reference.forward(SKEL, ch),
                               rtol=1e-9, atol=1e-9)


def test_bad_channel_count_is_a_one_line_error():
    data = mechanical(channels(2)).splitlines(keepends=True)
    rec = orjson.loads(data[2])
    rec["channels"] = rec["channels"][:-1]
    data[2] = orjson.dumps(rec) + b"\n"
    done = main_cli("fk", input=b"".join(data))
    assert done.returncode == 2
    assert done.stderr.decode().strip() == "mocapctl: error: <stdin>:3: frame has 14 channels, the skeleton has 15"


# --------------------------------------------------------------------------- subprocesses

def test_truncated_input_passes_on_its_frames_then_exits_1():
    done = main_cli("fk", input=mechanical(channels(3), reason=None))
    assert done.returncode == 1
    assert b"truncated after 3 frames" in done.stderr
    lines = done.stdout.splitlines()
    assert len(lines) == 4 and b"positions" in lines[-1]  # header + 3 frames, no end record


def test_pipeline_fk_twice_and_drop_channels(shell, tmp_path):
    src = tmp_path / "walk.jsonl"
    ch = channels(50)
    src.write_bytes(mechanical(ch))
    done = shell(f"mocapctl fk < '{src}' | mocapctl fk --drop-channels - | mocapctl fk")
    assert done.returncode == 0, done.stderr.decode()
    head, frames, end = parse(done.stdout)
    assert head.kind == "mechanical" and head.skeleton == SKEL and end["frames"] == 50
    assert all("channels" not in f for f in frames)
    np.testing.assert_allclose([f["positions"] for f in frames], reference.forward(SKEL, ch),
                               rtol=1e-9, atol=1e-9)


LOCKSTEP_SOURCE = r"""
import sys
lines = sys.argv[1].encode().splitlines(keepends=True)  # the stream, from the test
out = sys.stdout.buffer
out.write(lines[0]); out.flush()
for line in lines[1:]:
    sys.stdin.readline()  # the test says when to write the next record
    out.write(line); out.flush()
"""


def test_each_frame_of_a_slow_source_goes_out_before_the_next_arrives():
    """A realtime source that writes the next frame only once fk has passed on the last:
    fk must not wait to fill a batch (it would wait forever; the test gives up after 60 s)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    src = subprocess.Popen([sys.executable, "-c", LOCKSTEP_SOURCE, mechanical(np.zeros((5, 15))).decode()],
                           stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env)
    fk = subprocess.Popen([sys.executable, "-m", "mocapctl", "fk"], stdin=src.stdout,
                          stdout=subprocess.PIPE, env=env)
    src.stdout.close()
    out = LineSource(fk.stdout.fileno())

    def next_record(timeout=60.0):
        deadline = time.monotonic() + timeout
        while not out.has_line():
            assert time.monotonic() < deadline, "fk held the frame back"
            time.sleep(0.005)
        return orjson.loads(out.readline())

    try:
        assert next_record()["type"] == "header"
        for i in range(5):
            src.stdin.write(b"go\n")
            src.stdin.flush()
            rec = next_record()
            assert rec["type"] == "frame" and rec["index"] == i and len(rec["positions"]) == 5
        src.stdin.write(b"go\n")
        src.stdin.flush()
        assert next_record() == {"type": "end", "frames": 5, "reason": "complete"}
        src.stdin.close()
        assert fk.wait(60) == 0 and src.wait(60) == 0
    finally:
        fk.kill()
        src.kill()


def _wait_until_reading_a_pipe(pid: int, timeout: float = 60.0) -> None:
    """Until process ``pid`` blocks reading a pipe (its stdin: Linux's /proc wchan tells)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            wchan = Path(f"/proc/{pid}/wchan").read_text()
        except OSError:
            pytest.skip("/proc/PID/wchan is not readable here")
        if "pipe_read" in wchan or wchan == "pipe_wait":
            return
        time.sleep(0.02)
    pytest.skip(f"cannot tell that fk waits for its input (wchan {wchan!r})")


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)],
                         ids=["SIGINT", "SIGTERM"])
def test_a_signal_before_the_header_came_writes_nothing(sig, code):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    fk = subprocess.Popen([sys.executable, "-m", "mocapctl", "fk"], stdin=subprocess.PIPE,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    try:
        _wait_until_reading_a_pipe(fk.pid)
        fk.send_signal(sig)
        out, err = fk.communicate(timeout=60)
    finally:
        fk.kill()
        fk.wait()
    assert fk.returncode == code, err.decode()
    assert out == b"" and err == b""


# --------------------------------------------------------------------------- StreamReader.batches

def test_batches_from_a_pipe_end_when_nothing_more_has_arrived():
    read_fd, write_fd = os.pipe()
    lines = mechanical(channels(6)).splitlines(keepends=True)
    try:
        os.write(write_fd, b"".join(lines[:4]))  # header + 3 frames
        reader = StreamReader(LineSource(read_fd), "<pipe>")
        batches = reader.batches(100)
        assert [f["index"] for f in next(batches)] == [0, 1, 2]  # did not wait for more
        os.write(write_fd, lines[4] + lines[5][:10])  # one frame and half of the next
        assert [f["index"] for f in next(batches)] == [3]
        os.write(write_fd, lines[5][10:] + b"".join(lines[6:]))
        os.close(write_fd)
        write_fd = None
        assert [f["index"] for f in next(batches)] == [4, 5]
        assert next(batches, None) is None and reader.end["frames"] == 6
    finally:
        os.close(read_fd)
        if write_fd is not None:
            os.close(write_fd)


def test_batches_of_a_file_are_full_and_truncation_yields_first():
    reader = StreamReader(io.BytesIO(mechanical(channels(7), reason=None)), "<t>")
    got = []
    with pytest.raises(Exception, match="truncated after 7 frames"):
        for batch in reader.batches(3):
            got.append(len(batch))
    assert got == [3, 3, 1]


def test_line_source_reads_long_and_unterminated_lines(tmp_path):
    path = tmp_path / "lines"
    path.write_bytes(b"a" * 100_000 + b"\nshort\ntail")
    with open(path, "rb") as fp:
        src = LineSource(fp.fileno(), read_size=4096)
        assert src.readline(10) == b"a" * 10
        assert src.readline() == b"a" * 99_990 + b"\n"
        assert src.has_line()
        assert src.readline() == b"short\n"
        assert src.readline() == b"tail" and src.readline() == b""


def test_capture_a_corpus_file_into_fk(shell, corpus):
    """``capture --device bvh:FILE | fk``: the positions are forward kinematics of the file."""
    from formats import bvh
    from hal.kinematics import forward

    path = corpus / "cmu_01_01_cgspeed_mb.bvh"
    done = shell(f"mocapctl capture --device 'bvh:{path}' --frames 40 | mocapctl fk --drop-channels")
    assert done.returncode == 0, done.stderr.decode()
    head, frames, end = parse(done.stdout)
    assert end == {"type": "end", "frames": 40, "reason": "stopped"}
    motion = bvh.read(path)
    assert head.skeleton == motion.skeleton
    np.testing.assert_allclose([f["positions"] for f in frames],
                               forward(motion.skeleton, motion.channels[:40]), rtol=1e-9, atol=1e-9)


def test_realtime_capture_into_fk(shell, tmp_path):
    captured = tmp_path / "captured.ndjson"
    done = shell(f"mocapctl capture --device 'synth:walk?frames=12' --realtime | tee '{captured}' | mocapctl fk")
    assert done.returncode == 0, done.stderr.decode()
    head, frames, end = parse(done.stdout)
    # a realtime device skips a frame it is late for and counts it as "dropped" (a loaded
    # machine makes it happen): fk gives a frame for every frame captured
    _, got, capture_end = parse(captured.read_bytes())
    assert len(got) + capture_end["dropped"] == 12
    assert len(frames) == end["frames"] == len(got) > 0
    assert all(len(f["positions"]) == len(head.skeleton) for f in frames)


def test_a_null_channel_makes_the_joints_it_moves_null(runner):
    from mocapctl.cli import cli

    lines = mechanical(channels(2)).splitlines(keepends=True)
    rec = orjson.loads(lines[1])
    rec["channels"][6 + 3 + 1] = None  # LeftKnee's Xrotation unknown in frame 0
    lines[1] = orjson.dumps(rec) + b"\n"
    result = runner.invoke(cli, ["fk"], input=b"".join(lines))
    assert result.exit_code == 0, result.output
    _, frames, _ = parse(result.stdout_bytes)
    first = frames[0]["positions"]
    assert all(p is not None for p in first[:3])  # hips, hip, knee: not moved by the knee's angle
    assert first[3] is None and first[4] is None  # ankle and foot: unknown
    assert all(p is not None for p in frames[1]["positions"])
