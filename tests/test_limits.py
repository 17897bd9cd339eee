"""Limits: inputs far outside the usual sizes fail with a clear error, or work.

A 10,000-level hierarchy reads, runs through FK and through a stream; a
1 MB line is read or refused by name; a header that claims 10^12 frames
is a FormatError, never a 10^12-row allocation. (A 5 GB stream through a
real pipeline is measured in tests/bench/bench_limits.py, not here.)
"""

from __future__ import annotations

import io

import numpy as np
import pytest

from formats import aoa, bvh
from formats.errors import FormatError
from formats.stream import (Header, StreamReader, StreamWriter)
from tests.support.samples import chain_bvh

DEPTH = 10_000


@pytest.fixture(scope="module")
def deep_motion():
    return bvh.loads(chain_bvh(DEPTH), "deep.bvh")


# ------------------------------------------------------------------ deep hierarchies

def test_a_10000_level_hierarchy_reads_without_recursion_error(deep_motion):
    skel = deep_motion.skeleton
    assert len(skel) == DEPTH + 1  # the End Site too
    assert skel.joints[-1].name == f"j{DEPTH - 1}_End"
    assert skel.parents[-1] == DEPTH - 1


def test_fk_of_a_10000_level_hierarchy_reaches_the_tip(deep_motion):
    from hal.kinematics import forward

    pos = forward(deep_motion.skeleton, deep_motion.channels)
    assert pos.shape == (2, DEPTH + 1, 3)
    np.testing.assert_allclose(pos[:, -1], [[0.0, DEPTH, 0.0]] * 2)


def test_a_10000_level_hierarchy_survives_a_stream_round_trip(deep_motion):
    buf = io.BytesIO()
    writer = StreamWriter(buf, Header(kind="mechanical", frame_rate=100.0,
                                      skeleton=deep_motion.skeleton))
    for i, row in enumerate(deep_motion.channels):
        writer.write({"time": i / 100, "channels": row})
    writer.end()
    buf.seek(0)
    reader = StreamReader(buf, "deep.ndjson")
    frames = list(reader)
    assert reader.header.skeleton == deep_motion.skeleton
    assert len(frames) == 2 and reader.end_reason == "complete"


def test_a_10000_level_hierarchy_writes_back_to_bvh(deep_motion):
    again = bvh.loads(bvh.dumps(deep_motion), "again.bvh")
    assert again.skeleton == deep_motion.skeleton


# ------------------------------------------------------------------ long lines

def test_a_1_mb_motion_line_reads():
    depth = 1000  # 3003 channels of 333 characters each: a 1 MB MOTION line
    value = "1." + "0" * 330 + "1"
    text = chain_bvh(depth, frames=0).replace(b"Frames: 0", b"Frames: 1")
    line = (" ".join([value] * (6 + 3 * (depth - 1))) + "\n").encode()
    assert len(line) > 1_000_000
    motion = bvh.loads(text + line, "long.bvh")
    assert motion.channels.shape == (1, 3003)
    assert (motion.channels == 1.0).all()


def test_a_1_mb_line_of_the_wrong_width_is_one_short_error():
    text = chain_bvh(10, frames=0).replace(b"Frames: 0", b"Frames: 1")
    line = b"1 " * 600_000 + b"\n"
    with pytest.raises(FormatError) as e:
        bvh.loads(text + line, "wide.bvh")
    line_no = text.count(b"\n") + 1
    assert str(e.value) == f"wide.bvh:{line_no}: frame line has 600000 values, expected 33"


# ------------------------------------------------------------------ headers that lie

def _peak_bytes(fn) -> int:
    """Peak Python + numpy allocation while ``fn`` runs (numpy reports to tracemalloc)."""
    import tracemalloc

    tracemalloc.start()
    try:
        fn()
    except FormatError:
        pass
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return peak


def test_a_bvh_claiming_10_to_the_12_frames_with_2_lines_is_a_clear_error():
    text = chain_bvh(3, frames=2, declared=10**12)
    with pytest.raises(FormatError, match=r"Frames: 1000000000000 but the file has only 2 frame lines"):
        bvh.loads(text, "liar.bvh")
    assert bvh.Bvh(io.BytesIO(text), name="liar.bvh").header().frame_count == 10**12
    with pytest.raises(FormatError, match=r"only 2 frame lines"):
        list(bvh.Bvh(io.BytesIO(text), name="liar.bvh").chunks(4096))
    assert _peak_bytes(lambda: bvh.loads(text, "liar.bvh")) < 10 * 2**20  # no 10^12-row array


def test_an_aoa_claiming_10_to_the_12_frames_with_2_lines_is_a_clear_error():
    text = b"frames = 1000000000000 nummarkers = 1 hz = 60\n1 2 3\n4 5 6\n"
    with pytest.raises(FormatError, match=r"needs 1000000000000 marker lines, the file has 2"):
        aoa.loads(text, "liar.aoa")
    huge = b"frames = 1000000000000 nummarkers = 1000000000000 hz = 60\n1 2 3\n"
    with pytest.raises(FormatError, match=r"the file has 1"):
        aoa.loads(huge, "liar.aoa")
    assert _peak_bytes(lambda: aoa.loads(huge, "liar.aoa")) < 10 * 2**20


def test_a_stream_frame_count_of_10_to_the_12_is_only_metadata():
    from tests.support.cli import main_cli

    header = (b'{"type":"header","version":1,"kind":"optical","frame_rate":60,'
              b'"frame_count":1000000000000,"markers":["a"]}\n')
    frames = b"".join(b'{"type":"frame","index":%d,"time":0,"positions":[[1,2,3]]}\n' % i
                      for i in range(2))
    data = header + frames + b'{"type":"end","frames":2,"reason":"complete"}\n'
    r = main_cli("info", "--json", "-", input=data)
    assert r.returncode == 0, r.stderr
    import orjson

    s = orjson.loads(r.stdout)
    assert (s["frames"], s["declared_frames"]) == (2, 10**12)
    r = main_cli("fk", input=data)
    assert r.returncode == 0 and r.stdout.count(b"\n") == 4


# ------------------------------------------------------------------ unbounded input: the code paths stream

def _output_begins_before_input_ends(*command) -> list[dict]:
    """Feed ``mocapctl COMMAND`` 300 frames and keep its input open; return the records it
    wrote before the input ended. Memory bounded by the input's length is impractical to
    assert in a test (tests/bench/bench_limits.py measures a 5 GB stream); this shows the
    command does not wait for the end of its input, so it cannot be holding all of it."""
    import os
    import subprocess
    import threading

    import orjson

    from tests.support.cli import main_cli, mocapctl_argv
    from tests.support.paths import ROOT

    stream = main_cli("capture", "-d", "synth:walk", "--loop", "-n", "300").stdout.splitlines(keepends=True)
    assert len(stream) == 302
    proc = subprocess.Popen(mocapctl_argv(*command), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    watchdog = threading.Timer(120, proc.stdin.close)  # if it never answers, end its input: the test fails
    watchdog.start()
    # the input is written from a thread while this one reads: the command's output may fill
    # its pipe before the input is all written, and a test that only wrote would wait forever
    seen_enough = threading.Event()

    def feed():
        proc.stdin.write(b"".join(stream[:-1]))  # all frames, no end record yet
        proc.stdin.flush()
        seen_enough.wait(120)
        if not proc.stdin.closed:
            proc.stdin.write(stream[-1])
            proc.stdin.close()

    writer = threading.Thread(target=feed, daemon=True)
    try:
        writer.start()
        seen = [orjson.loads(proc.stdout.readline()) for _ in range(101)]  # header + 100 frames
        ended_early = not proc.stdin.closed
        seen_enough.set()
        rest = proc.stdout.read()
        writer.join(120)
        assert proc.wait(120) == 0
    finally:
        watchdog.cancel()
        if proc.poll() is None:
            proc.kill()
    assert ended_early, "no output until the input ended"
    assert orjson.loads(rest.splitlines()[-1])["type"] == "end"
    return seen


def test_fk_output_begins_before_its_input_ends():
    seen = _output_begins_before_input_ends("fk")
    assert seen[0]["type"] == "header" and all("positions" in r for r in seen[1:])


def test_a_filter_output_begins_before_its_input_ends():
    seen = _output_begins_before_input_ends("trim", "--start", "10")
    assert seen[1]["type"] == "frame" and seen[1]["index"] == 0
