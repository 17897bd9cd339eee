"""A stream cut off (mid-line, or without its end record) is never mistaken for a whole one.

Every reader passes on the frames that arrived, then reports the cut with
their count and exits 1. ``convert`` writes nothing from such a stream
unless ``--partial`` asks for the frames that arrived.
"""

from __future__ import annotations

import orjson
import pytest
from tests.support.cli import main_cli

FRAMES = 10


@pytest.fixture(scope="module")
def whole():
    from tests.support.paths import DATA

    r = main_cli("capture", "-d", f"bvh:{DATA / 'walk.bvh'}", "-n", str(FRAMES))
    assert r.returncode == 0, r.stderr
    return r.stdout


def cut_mid_line(stream: bytes, frames_kept: int) -> bytes:
    lines = stream.split(b"\n")
    return b"\n".join(lines[:1 + frames_kept]) + b"\n" + lines[1 + frames_kept][:20]


def no_end(stream: bytes) -> bytes:
    return b"\n".join(stream.split(b"\n")[:-2]) + b"\n"


@pytest.mark.parametrize("cut, frames, detail", [
    (lambda s: cut_mid_line(s, 4), 4, "cut in the middle of a line"),
    (no_end, FRAMES, "no end record"),
])
def test_info_reports_a_cut_stream_with_the_frames_that_arrived(whole, cut, frames, detail):
    r = main_cli("info", "--json", "-", input=cut(whole))
    assert r.returncode == 1
    assert orjson.loads(r.stdout)["frames"] == frames
    assert orjson.loads(r.stdout)["end_reason"] == "truncated"
    assert r.stderr.decode().endswith(f"stream truncated after {frames} frames ({detail})\n")


def test_fk_passes_on_what_arrived_then_reports_the_cut(whole):
    r = main_cli("fk", input=cut_mid_line(whole, 4))
    assert r.returncode == 1
    lines = r.stdout.splitlines()
    assert [orjson.loads(x)["type"] for x in lines] == ["header"] + ["frame"] * 4  # and no end record
    assert b"stream truncated after 4 frames" in r.stderr


def test_convert_from_a_cut_stream_writes_nothing(whole, tmp_path):
    out = tmp_path / "take.bvh"
    r = main_cli("convert", "-", str(out), input=no_end(whole))
    assert r.returncode == 1
    assert r.stderr.decode().startswith("mocapctl: error: <stdin>:")
    assert b"stream truncated after 10 frames" in r.stderr
    assert list(tmp_path.iterdir()) == []  # no output, no temporary file left
    r = main_cli("convert", "-", "-", input=no_end(whole))
    assert r.returncode == 1 and r.stdout == b""


def test_convert_partial_writes_the_frames_that_arrived(whole, tmp_path):
    from formats import bvh

    out = tmp_path / "take.bvh"
    r = main_cli("convert", "--partial", "-", str(out), input=cut_mid_line(whole, 4))
    assert r.returncode == 0, r.stderr
    assert b"stream truncated after 4 frames" in r.stderr and b"--partial" in r.stderr
    assert bvh.read(out).frame_count == 4
    assert [p.name for p in tmp_path.iterdir()] == ["take.bvh"]


def test_a_filter_passes_on_what_arrived_then_reports_the_cut(whole):
    r = main_cli("trim", "--start", "1", input=no_end(whole))
    assert r.returncode == 1
    assert b"stream truncated after 10 frames" in r.stderr
    types = [orjson.loads(x)["type"] for x in r.stdout.splitlines()]
    assert types[0] == "header" and "end" not in types


def test_a_stream_cut_inside_its_header_is_truncated_after_0_frames(whole):
    r = main_cli("info", "-", input=whole[:50])
    assert r.returncode == 1
    assert r.stderr.decode() == ("mocapctl: error: <stdin>:1: stream truncated after 0 frames "
                                 "(cut in the middle of a line)\n")
