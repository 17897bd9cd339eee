"""The frame stream codec (docs/stream.md: version 1, grown by optional keys; "1.1" still reads)."""

import io

import numpy as np
import orjson
import pytest
from hypothesis import given, strategies as st

from formats.model import Joint, Skeleton
from formats.stream import (Header, StreamError, StreamReader, StreamWriter,
                             TruncatedStreamError, positions_array)

SKEL = Skeleton((
    Joint("Hips", -1, (0.0, 0.0, 0.0), ("Xposition", "Yposition", "Zposition",
                                        "Zrotation", "Xrotation", "Yrotation")),
    Joint("LeftHip", 0, (5.0, 0.0, 0.0), ("Zrotation", "Xrotation", "Yrotation")),
    Joint("LeftHip_End", 1, (0.0, -3.5, -1.5), (), end_site=True),
))


def header(**kw):
    base = dict(kind="mechanical", frame_rate=120.0, source="bvh:walk.bvh",
                frame_count=2, units="cm", skeleton=SKEL)
    base.update(kw)
    return Header(**base)


def write(frames, head=None, reason="complete"):
    buf = io.BytesIO()
    w = StreamWriter(buf, head or header())
    for f in frames:
        w.write(f)
    if reason:
        w.end(reason)
    return buf.getvalue()


def test_round_trip_keeps_header_frames_and_unknown_keys():
    data = write([{"time": 0.0, "channels": [0.0] * 9, "wall": 1.5},
                  {"time": 1 / 120, "channels": [0.1 + 0.2] * 9}],
                 header(extra={"x-note": "kept"}))
    r = StreamReader(io.BytesIO(data), "<t>")
    assert r.header.skeleton == SKEL and r.header.extra == {"x-note": "kept"}
    frames = list(r)
    assert [f["index"] for f in frames] == [0, 1]
    assert frames[0]["wall"] == 1.5
    assert frames[1]["channels"][0] == 0.1 + 0.2
    assert r.end == {"type": "end", "frames": 2, "reason": "complete"}


def test_header_matches_the_spec_example_keys():
    line = write([], reason=None).splitlines()[0]
    rec = orjson.loads(line)
    assert list(rec) == ["type", "version", "source", "kind", "frame_rate", "frame_count",
                         "units", "skeleton", "markers"]
    assert rec["version"] == 1 and type(rec["version"]) is int  # the spec's number, not "1.1"
    assert rec["skeleton"]["joints"][2] == {"name": "LeftHip_End", "parent": 1,
                                            "offset": [0.0, -3.5, -1.5], "channels": [],
                                            "end_site": True}


@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=9, max_size=9))
def test_floats_survive_bit_for_bit(values):
    r = StreamReader(io.BytesIO(write([{"time": 0.0, "channels": values}])))
    assert list(r)[0]["channels"] == values


def test_nan_positions_are_written_as_null_and_read_back_as_nan():
    pos = np.array([[0.0, 1.0, 2.0], [np.nan] * 3, [5.0, np.nan, -0.2]])
    data = write([{"time": 0.0, "positions": pos}])
    record = orjson.loads(data.splitlines()[1])
    # a row with any NaN is one null: never [null, null, null], never a half-seen marker
    assert record["positions"] == [[0.0, 1.0, 2.0], None, None]
    assert b"[null" not in data
    r = StreamReader(io.BytesIO(data))
    arr = positions_array(list(r), 3)
    assert np.isnan(arr[0, 1:]).all() and arr[0, 0].tolist() == [0.0, 1.0, 2.0]


def test_a_row_with_an_infinity_is_null_too_never_a_row_of_nulls():
    pos = np.array([[np.inf, 1.0, 2.0], [1.0, 2.0, 3.0], [-np.inf, np.inf, 0.0]])
    record = orjson.loads(write([{"time": 0.0, "positions": pos}]).splitlines()[1])
    assert record["positions"] == [None, [1.0, 2.0, 3.0], None]


def test_a_fully_seen_frame_is_written_exactly():
    pos = np.array([[0.1 + 0.2, 1e-300, -2.5]])
    record = orjson.loads(write([{"time": 0.0, "positions": pos}]).splitlines()[1])
    assert record["positions"] == [[0.1 + 0.2, 1e-300, -2.5]]


@pytest.mark.parametrize("position, index", [
    ("[null, 1, 2]", 1), ("[1, 2]", 1), ("[1, 2, 3, 4]", 1), ("true", 1), ('"x"', 1),
    ("{}", 1), ("[true, 1, 2]", 1), ('[1, "2", 3]', 1), ("[[1, 2, 3], 4, 5]", 1),
])
def test_a_position_that_is_not_null_or_three_numbers_is_refused_naming_the_line(position, index):
    head = header(skeleton=None, markers=["a", "b"], kind="optical")
    frame = b'{"type": "frame", "index": 0, "time": 0.0, "positions": [[0, 0, 0], ' + position.encode() + b']}\n'
    data = write([], head, reason=None) + frame
    with pytest.raises(StreamError, match=rf"<t>:2: position {index} must be null or \[x, y, z\] numbers"):
        list(StreamReader(io.BytesIO(data), "<t>"))


_JSON = st.recursive(st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False)
                     | st.text(max_size=3), lambda kids: st.lists(kids, max_size=4)
                     | st.dictionaries(st.text(max_size=2), kids, max_size=3), max_leaves=8)
_POSITION = st.none() | st.lists(st.floats(allow_nan=False) | st.integers(), min_size=3, max_size=3) | _JSON


@given(st.lists(_POSITION, max_size=12))
def test_the_position_check_agrees_with_its_definition(positions):
    """The fast check against the plain reading of the spec: null, or a list of three
    JSON numbers (bool is not a number), the first failing entry named."""
    from formats.stream.codec import first_bad_position

    def ok(p):
        return p is None or (type(p) is list and len(p) == 3
                             and all(type(v) in (int, float) for v in p))

    want = next((i for i, p in enumerate(positions) if not ok(p)), None)
    assert first_bad_position(positions) == want


def test_version_1_streams_still_read_and_1x_too():
    for version in (b"1", b'"1"', b'"1.1"', b'"1.7"'):
        first = b'{"type": "header", "version": ' + version + b', "kind": "x", "frame_rate": 1}\n'
        r = StreamReader(io.BytesIO(first + b'{"type": "end", "frames": 0}\n'), "<t>")
        assert r.header.kind == "x" and list(r) == []


def spec_reader_version(line: bytes) -> int:
    """What a reader written to shared/spec/stream-v1.md alone does with a header: it takes
    ``"version": 1`` (the number) and refuses anything else, as mocapctl's reader of
    2026-12-08 did ("stream version '1.1' is not supported")."""
    version = orjson.loads(line)["version"]
    if type(version) is not int or version != 1:
        raise ValueError(f"stream version {version!r} is not supported")
    return version


def test_a_header_with_every_optional_key_is_still_version_1():
    """up, forward and the keys a device adds are optional keys of version 1: a reader
    written to the spec takes the stream."""
    data = write([{"time": 0.0, "channels": [0.0] * 9, "wall": 1.5, "latency": 0.01,
                   "t_wall": 2.5, "source_index": 7}], header(up="z", forward="-y"))
    lines = data.splitlines()
    assert spec_reader_version(lines[0]) == 1
    assert lines[0].startswith(b'{"type":"header","version":1,')
    assert orjson.loads(lines[1])["source_index"] == 7


def test_up_and_forward_are_typed_header_fields():
    data = write([], header(up="z", forward="-y"), reason=None)
    rec = orjson.loads(data.splitlines()[0])
    assert (rec["up"], rec["forward"]) == ("z", "-y")
    h = StreamReader(io.BytesIO(data), "<t>").header
    assert (h.up, h.forward, h.extra) == ("z", "-y", {})
    assert "up" not in orjson.loads(write([], reason=None).splitlines()[0])  # absent: the HAL's Y up


def test_missing_end_is_truncation_after_every_frame_was_passed_on():
    data = write([{"time": 0.0, "channels": [0.0] * 9}], reason=None)
    r = StreamReader(io.BytesIO(data), "<stdin>")
    got = []
    with pytest.raises(TruncatedStreamError, match=r"<stdin>:2: stream truncated after 1 frames"):
        for f in r:
            got.append(f)
    assert len(got) == 1


def test_line_cut_in_the_middle_is_truncation():
    data = write([{"time": 0.0, "channels": [0.0] * 9}])
    with pytest.raises(TruncatedStreamError, match="middle of a line"):
        list(StreamReader(io.BytesIO(data[:-5])))


@pytest.mark.parametrize("line, message", [
    (b'{"type": "frame", "index": 5, "time": 0.0, "channels": [0,0,0,0,0,0,0,0,0]}', "index 5, expected 0"),
    (b'{"type": "frame", "index": 0, "time": 0.0, "channels": [0]}', "1 channels, the skeleton has 9"),
    (b'{"type": "frame", "index": 0, "time": "x", "channels": []}', "'time' must be a number"),
    (b'{"type": "bogus"}', "unknown record type 'bogus'"),
    (b'[1, 2]', "must be a JSON object"),
    (b'{"type": "frame", "index": 0, "time": NaN}', "not a JSON record"),
    (b'{"type": "end", "frames": 7, "reason": "complete"}', "end record says 7 frames"),
])
def test_bad_records_name_the_line(line, message):
    data = write([], reason=None) + line + b"\n"
    with pytest.raises(StreamError, match=f"<t>:2: .*{message}"):
        list(StreamReader(io.BytesIO(data), "<t>"))


@pytest.mark.parametrize("first, message", [
    (b"", "empty stream"),
    (b'{"type": "frame"}\n', "expected a header"),
    (b'{"type": "header", "version": 2, "kind": "x", "frame_rate": 1}\n', "version 2"),
    (b'{"type": "header", "version": "2.0", "kind": "x", "frame_rate": 1}\n', "version '2.0'"),
    (b'{"type": "header", "version": true, "kind": "x", "frame_rate": 1}\n', "version True"),
    (b'{"type": "header", "version": 1, "kind": "x", "frame_rate": 1, "up": "w"}\n', "'up' must be"),
    (b'{"type": "header", "version": 1, "kind": "x", "frame_rate": 0}\n', "frame_rate"),
])
def test_bad_headers(first, message):
    with pytest.raises(StreamError, match=message):
        StreamReader(io.BytesIO(first), "<t>")


def test_overlong_line_is_refused_before_parsing():
    data = write([], reason=None) + b" " * 200 + b"\n"
    with pytest.raises(StreamError, match="longer than 100 bytes"):
        list(StreamReader(io.BytesIO(data), max_line=100))


def test_chunks_pass_on_the_partial_batch_before_a_truncation():
    data = write([{"time": i / 120, "channels": [0.0] * 9} for i in range(5)], reason=None)
    r = StreamReader(io.BytesIO(data))
    got = []
    with pytest.raises(TruncatedStreamError, match="after 5 frames"):
        for batch in r.chunks(2):
            got.append(len(batch))
    assert got == [2, 2, 1]


def test_type_and_index_lead_every_frame_record():
    lines = write([{"time": 0.0, "channels": [0.0] * 9}]).splitlines()
    assert lines[1].startswith(b'{"type":"frame","index":0,"time":0.0,')
