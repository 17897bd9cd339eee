"""The stream reader against untrusted producers: bad end records, long lines, deep nesting.

Crashes the fuzzers found are pinned here (and in tests/test_fuzz.py).
"""

from __future__ import annotations

import io

import pytest

from mocapctl.stream import StreamError, StreamReader

HEADER = b'{"type":"header","version":1,"kind":"optical","frame_rate":60,"markers":["a"]}\n'
FRAME = b'{"type":"frame","index":0,"time":0,"positions":[[1,2,3]]}\n'


def test_an_end_record_with_an_unknown_reason_is_a_stream_error(run_cli):
    # was: fk passed the reason on to StreamWriter.end -> ValueError (an internal error)
    data = HEADER + FRAME + b'{"type":"end","frames":1,"reason":"exploded"}\n'
    with pytest.raises(StreamError, match=r"s:3: end record reason 'exploded' is not one of"):
        list(StreamReader(io.BytesIO(data), "s"))
    r = run_cli("fk", input=data)
    assert r.returncode == 2
    assert r.stderr.decode().startswith("mocapctl: error: <stdin>:3: end record reason")
