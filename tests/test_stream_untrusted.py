"""The stream reader against untrusted producers: bad end records, long lines, deep nesting.

Crashes the fuzzers found are pinned here (and in tests/test_fuzz.py).
"""

from __future__ import annotations

import io

import pytest
from tests.support.cli import main_cli

from formats.stream import StreamError, StreamReader

HEADER = b'{"type":"header","version":1,"kind":"optical","frame_rate":60,"markers":["a"]}\n'
FRAME = b'{"type":"frame","index":0,"time":0,"positions":[[1,2,3]]}\n'


def test_an_end_record_with_an_unknown_reason_is_a_stream_error():
    # was: fk passed the reason on to StreamWriter.end -> ValueError (an internal error)
    data = HEADER + FRAME + b'{"type":"end","frames":1,"reason":"exploded"}\n'
    with pytest.raises(StreamError, match=r"s:3: end record reason 'exploded' is not one of"):
        list(StreamReader(io.BytesIO(data), "s"))
    r = main_cli("fk", input=data)
    assert r.returncode == 2
    assert r.stderr.decode().startswith("mocapctl: error: <stdin>:3: end record reason")


# ------------------------------------------------------------------ long lines

def _endless_line_into(fd: int, total: int, sent: list) -> None:
    """Write ``total`` bytes of one line (no newline) to ``fd``, counting what went."""
    import os

    block = b"x" * 65536
    try:
        while sent[0] < total:
            sent[0] += os.write(fd, block)
    except (BrokenPipeError, OSError):
        pass
    finally:
        os.close(fd)


def test_an_endless_line_is_refused_after_the_limit_without_reading_the_rest():
    import os
    import threading

    from formats.stream import LineSource

    r, w = os.pipe()
    os.write(w, HEADER)
    sent = [0]
    producer = threading.Thread(target=_endless_line_into, args=(w, 1 << 30, sent))  # a 1 GB line
    producer.start()
    try:
        reader = StreamReader(LineSource(r), "pipe", max_line=1 << 20)
        with pytest.raises(StreamError, match=r"pipe:2: line longer than 1048576 bytes"):
            list(reader)
    finally:
        os.close(r)  # the producer's next write fails: it stops
        producer.join(60)
    assert not producer.is_alive()
    assert sent[0] < 4 << 20  # read about 1 MB of the 1 GB line, not all of it


def test_the_line_limit_can_be_set_for_a_pipeline_by_environment(run_cli, monkeypatch):
    import subprocess
    import sys

    monkeypatch.setenv("MOCAPCTL_MAX_LINE_BYTES", "100000")
    producer = subprocess.Popen(
        [sys.executable, "-c", "import sys; sys.stdout.buffer.write(sys.argv[1].encode());"
         "[sys.stdout.buffer.write(b'x' * 65536) for _ in range(16384)]", HEADER.decode()],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)  # a 1 GB line after the header
    try:
        r = run_cli("info", "-", stdin=producer.stdout)
    finally:
        producer.stdout.close()
        producer.wait(60)
    assert r.returncode == 2
    assert r.stderr.decode() == ("mocapctl: error: <stdin>:2: line longer than 100000 bytes (the limit; "
                                 "set $MOCAPCTL_MAX_LINE_BYTES to raise it)\n")
    monkeypatch.setenv("MOCAPCTL_MAX_LINE_BYTES", "lots")
    bad = main_cli("info", "-", input=HEADER)
    assert bad.returncode == 2 and b"MOCAPCTL_MAX_LINE_BYTES must be a positive number" in bad.stderr


def test_a_1_mb_line_passes_through_fk_unchanged():
    note = "n" * (1 << 20)
    frame = b'{"type":"frame","index":0,"time":0,"positions":[[1,2,3]],"note":"%s"}\n' % note.encode()
    data = HEADER + frame + b'{"type":"end","frames":1,"reason":"complete"}\n'
    r = main_cli("fk", input=data)
    assert r.returncode == 0, r.stderr
    import orjson

    assert orjson.loads(r.stdout.split(b"\n")[1])["note"] == note


# ------------------------------------------------------------------ nesting

def test_json_nested_deeper_than_1024_levels_is_a_clear_error_without_recursion():
    deep = b"[" * 1_000_000 + b"]" * 1_000_000
    data = HEADER + b'{"type":"frame","index":0,"time":0,"positions":[[1,2,3]],"x":' + deep + b"}\n"
    with pytest.raises(StreamError, match=r"s:2: a record nested more than 1024 levels deep"):
        list(StreamReader(io.BytesIO(data), "s"))


def test_1024_levels_of_nesting_in_an_unknown_key_are_still_read():
    ok = b"[" * 1000 + b"]" * 1000
    data = (HEADER + b'{"type":"frame","index":0,"time":0,"positions":[[1,2,3]],"x":' + ok + b"}\n"
            + b'{"type":"end","frames":1}\n')
    assert len(list(StreamReader(io.BytesIO(data), "s"))) == 1


# ------------------------------------------------------------------ issue 12: strictness

END = b'{"type":"end","frames":1,"reason":"complete"}\n'
STREAM = HEADER + FRAME + END


@pytest.mark.parametrize("tail, says", [
    (STREAM, "a second stream begins"),
    (b"garbage\n", "'garbage'"),
    (b'{"type":"frame","index":1,"time":1,"positions":[[1,2,3]]}\n', "data after the end record"),
    (b"\n", "data after the end record"),
    (b"x", "data after the end record"),  # even without a newline
])
def test_data_after_the_end_record_is_an_error_naming_its_line(tail, says):
    with pytest.raises(StreamError, match=r"s:4: data after the end record") as caught:
        list(StreamReader(io.BytesIO(STREAM + tail), "s"))
    assert says in str(caught.value)


@pytest.mark.parametrize("command", [["info", "-"], ["convert", "-", "-"], ["fk"],
                                     ["smooth", "--cutoff", "6"]])
def test_two_streams_concatenated_are_refused_by_every_reader(command):
    r = main_cli(*command, input=STREAM + STREAM)
    assert r.returncode == 2, r.stderr
    assert r.stderr.decode().strip().splitlines()[-1] == (
        "mocapctl: error: <stdin>:4: data after the end record: a second stream begins "
        "(streams cannot be concatenated)")


def test_garbage_after_the_end_makes_info_exit_2():
    r = main_cli("info", "-", input=STREAM + b"garbage\n")
    assert r.returncode == 2 and b"<stdin>:4: data after the end record" in r.stderr


@pytest.mark.parametrize("frame, says", [
    (b'{"type":"frame","index":false,"time":0,"positions":[[1,2,3]]}\n', "frame index false"),
    (b'{"type":"frame","index":0.0,"time":0,"positions":[[1,2,3]]}\n', "frame index 0.0"),
    (b'{"type":"frame","index":0,"time":true,"positions":[[1,2,3]]}\n', "'time' must be a number"),
])
def test_a_frame_index_or_time_of_the_wrong_type_is_refused(frame, says):
    with pytest.raises(StreamError, match="s:2: ") as caught:
        list(StreamReader(io.BytesIO(HEADER + frame + END), "s"))
    assert says in str(caught.value)


def test_a_header_version_true_is_refused():
    with pytest.raises(StreamError, match="s:1: stream version True is not supported"):
        StreamReader(io.BytesIO(HEADER.replace(b'"version":1', b'"version":true') + FRAME + END), "s")


def test_a_boolean_channel_value_is_refused_naming_the_line():
    header = (b'{"type":"header","version":1,"kind":"mechanical","frame_rate":60,"skeleton":'
              b'{"joints":[{"name":"r","parent":-1,"offset":[0,0,0],"channels":["Xposition",'
              b'"Yposition","Zposition"]}]}}\n')
    frame = b'{"type":"frame","index":0,"time":0,"channels":[0,true,0]}\n'
    with pytest.raises(StreamError, match=r"s:2: channel 1 must be a number or null, got true"):
        list(StreamReader(io.BytesIO(header + frame + END), "s"))


def test_times_that_go_backwards_are_refused_equal_ones_are_not():
    frames = [b'{"type":"frame","index":%d,"time":%s,"positions":[[1,2,3]]}\n' % (i, t)
              for i, t in enumerate([b"0", b"0.5", b"0.5", b"0.25"])]
    end = b'{"type":"end","frames":4,"reason":"complete"}\n'
    with pytest.raises(StreamError, match=r"s:5: frame time 0.25 is before the previous frame's \(0.5\)"):
        list(StreamReader(io.BytesIO(HEADER + b"".join(frames) + end), "s"))
    ok = HEADER + b"".join(frames[:3]) + end.replace(b"4", b"3")
    assert len(list(StreamReader(io.BytesIO(ok), "s"))) == 3


def test_unknown_extra_fields_are_still_accepted():
    """The spec lets producers add keys (devices add ``wall``, ``latency``, ``dropped``...)."""
    frame = FRAME.replace(b'"time":0', b'"time":0,"t_wall":1.5,"source_index":3')
    end = END.replace(b'"complete"', b'"complete","dropped":0')
    assert len(list(StreamReader(io.BytesIO(HEADER + frame + end), "s"))) == 1
