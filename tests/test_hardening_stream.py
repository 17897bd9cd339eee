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
