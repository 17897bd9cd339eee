"""Every reader, fed mutated valid inputs, raises only its own typed error.

Seeds are small valid files (tests/support/fuzz_targets.py); hypothesis truncates
them, deletes spans, inserts bytes and format tokens, flips bytes and
duplicates or drops lines. Whatever comes out, the BVH and AOA readers return or
raise ``FormatError`` (TRC, C3D, CSV and ASF/AMC too); the stream reader returns or raises ``StreamError``
(and what ``info -`` and ``fk`` do with a stream raises nothing else, or a
``KinematicsError`` for a skeleton FK cannot use). Through the CLI, such an
error is one line on stderr and exit 2 (1 for a truncated stream).

The coverage-guided version of the same targets is tests/fuzz/fuzz_readers.py.
"""

from __future__ import annotations

import re
from pathlib import Path

import orjson
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.support.cli import main_cli
from tests.support.fuzz_targets import ASF_AMC_SPLIT, TOKENS, check, targets

TARGETS = targets()


@st.composite
def mutated(draw, seeds):
    data = bytearray(draw(st.sampled_from(seeds)))
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["truncate", "delete", "insert", "token", "flip",
                                   "dup_line", "drop_line", "replace_word", "json_value"]))
        n = len(data)
        at = draw(st.integers(0, n))
        if op == "truncate":
            del data[at:]
        elif op == "delete":
            del data[at:at + draw(st.integers(1, 64))]
        elif op == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=16))
        elif op == "token":
            data[at:at] = draw(st.sampled_from(TOKENS))
        elif op == "flip" and n:
            i = min(at, n - 1)
            data[i] = draw(st.integers(0, 255))
        elif op in ("dup_line", "drop_line"):
            lines = bytes(data).split(b"\n")
            k = draw(st.integers(0, len(lines) - 1))
            if op == "dup_line":
                lines.insert(k, lines[k])
            else:
                del lines[k]
            data = bytearray(b"\n".join(lines))
        elif op == "replace_word":
            words = re.split(rb"([ \t\n]+)", bytes(data))
            k = draw(st.integers(0, len(words) - 1))
            words[k] = draw(st.sampled_from(TOKENS))
            data = bytearray(b"".join(words))
        elif op == "json_value":
            data = bytearray(_replace_json_value(draw, bytes(data)))
    return bytes(data)


JSON = st.recursive(st.none() | st.booleans() | st.integers(-2, 10**13) | st.floats(allow_nan=False)
                    | st.text(max_size=4),
                    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=3), kids,
                                                                               max_size=3),
                    max_leaves=8)


def _replace_json_value(draw, data: bytes) -> bytes:
    """Parse one line as JSON and put a random JSON value somewhere inside it."""
    lines = data.split(b"\n")
    k = draw(st.integers(0, len(lines) - 1))
    try:
        rec = orjson.loads(lines[k])
    except orjson.JSONDecodeError:
        return data
    holder, key = None, None
    node = rec
    for _ in range(draw(st.integers(1, 4))):  # walk down a few levels at random
        if isinstance(node, dict) and node:
            key = draw(st.sampled_from(sorted(node)))
        elif isinstance(node, list) and node:
            key = draw(st.integers(0, len(node) - 1))
        else:
            break
        holder, node = node, node[key]
    if holder is None:
        return data
    holder[key] = draw(JSON)
    lines[k] = orjson.dumps(rec)
    return b"\n".join(lines)


FUZZ = settings(max_examples=120, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def _fuzz(name):
    run, allowed, seeds = TARGETS[name]

    @FUZZ
    @given(data=mutated(seeds))
    def test(data):
        check(run, allowed, data)

    return test


test_bvh_reader_raises_only_format_error = _fuzz("bvh")
test_aoa_reader_raises_only_format_error = _fuzz("aoa")
test_trc_reader_raises_only_format_error = _fuzz("trc")
test_c3d_reader_raises_only_format_error = _fuzz("c3d")
test_csv_reader_raises_only_format_error = _fuzz("csv")
test_gltf_reader_raises_only_format_error = _fuzz("gltf")
test_asf_amc_reader_raises_only_format_error = _fuzz("asf-amc")
test_stream_reader_raises_only_stream_error = _fuzz("stream")
test_info_and_fk_on_a_mutated_stream_raise_only_typed_errors = _fuzz("stream-consumers")


@pytest.mark.parametrize("name", sorted(TARGETS))
def test_every_seed_is_valid(name):
    run, _, seeds = TARGETS[name]
    for s in seeds:
        run(s)  # no exception at all: the mutations start from valid input


# ------------------------------------------------------------------ crashes the fuzzers found

def _stream(*frames, end=b'{"type":"end","frames":1}'):
    header = (b'{"type":"header","version":1,"kind":"mechanical","frame_rate":100,'
              b'"skeleton":{"joints":[{"name":"a","parent":-1,"offset":[0,0,0],'
              b'"channels":["Xposition","Yposition","Zposition"]}]}}')
    return b"\n".join([header, *frames, end]) + b"\n"


@pytest.mark.parametrize("command, frame, message", [
    ("fk", b'{"type":"frame","index":0,"time":0,"channels":[1,"x",3]}', "frame 0: channel 1 must be a number"),
    ("fk", b'{"type":"frame","index":0,"time":0,"channels":[1,{},3]}', "frame 0: channel 1 must be a number"),
    # positions: the reader itself refuses them (every command alike), by line
    ("info", b'{"type":"frame","index":0,"time":0,"channels":[1,2,3],"positions":[[1,2]]}',
     "position 0 must be null or [x, y, z] numbers"),
    ("info", b'{"type":"frame","index":0,"time":0,"channels":[1,2,3],"positions":[[1,2,"z"]]}',
     "position 0 must be null or [x, y, z] numbers"),
])
def test_a_frame_value_that_is_not_a_number_is_a_stream_error_naming_the_line(command, frame, message):
    # was: ValueError "could not convert string to float" from fk / info (an internal error)
    r = main_cli(command, "-", input=_stream(frame))
    err = r.stderr.decode()
    assert r.returncode == 2, err
    assert err.startswith(f"mocapctl: error: <stdin>:2: {message}"), err
    assert err.count("\n") == 1


def test_positions_of_the_wrong_count_without_a_declared_count_are_a_stream_error():
    # was: IndexError / ValueError from positions_array when the header declares no markers
    from mocapctl import summary
    from formats.stream import StreamError, StreamReader
    import io

    data = (b'{"type":"header","version":1,"kind":"optical","frame_rate":60}\n'
            b'{"type":"frame","index":0,"time":0,"positions":[[1,2,3]]}\n'
            b'{"type":"frame","index":1,"time":0,"positions":[[1,2,3],[4,5,6]]}\n'
            b'{"type":"end","frames":2}\n')
    with pytest.raises(StreamError, match=r"x:3: frame 1: 'positions' must be a list of 1"):
        summary.summarize_stream(StreamReader(io.BytesIO(data), "x"))


# ------------------------------------------------------------------ through the CLI

_FILES = {"bvh": "take.bvh", "aoa": "take.aoa", "trc": "take.trc", "c3d": "take.c3d",
          "csv": "take.csv", "asf-amc": "take.asf"}


@pytest.mark.parametrize("name", sorted(_FILES))
def test_a_damaged_file_is_one_line_and_its_exit_code_through_the_cli(run_cli, tmp_path, name):
    """The first seed cut to 60% of its length: each format notices, says where, and exits
    1 where the file declares its frame count (BVH, AOA, C3D: a file cut short, a truncated
    input, as the README says), 2 where the cut shows as bad data (the CLI edge in this
    process; a real process for BVH)."""
    run = run_cli if name == "bvh" else main_cli
    seed = TARGETS[name][2][0]
    if name == "asf-amc":
        seed = seed.partition(ASF_AMC_SPLIT)[0]
    path = tmp_path / _FILES[name]
    path.write_bytes(seed[:len(seed) * 6 // 10])
    if name == "trc":  # TRC's NumFrames is not enforced (docs/formats.md): info tells the difference
        r = run("info", str(path))
        # (how many rows survive the cut depends on how many decimals the writer chose)
        assert r.returncode == 0 and re.search(rb"frames       [12] \(header declared 3\)", r.stdout), r.stdout
        path.write_bytes(seed[:seed.index(b"Frame#") + 12])  # cut inside the marker names
    for args in (["info", str(path)], ["convert", str(path), str(tmp_path / "out.ndjson")]):
        r = run(*args)
        err = r.stderr.decode()
        assert r.returncode == (1 if name in ("bvh", "aoa", "c3d") else 2), (args, err)
        assert err.startswith(f"mocapctl: error: {path}") and err.count("\n") == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]  # convert wrote nothing


# ------------------------------------------------------------------ inputs the atheris fuzzer crashed

REGRESSIONS = sorted((Path(__file__).parent / "fuzz" / "regressions").glob("*.input"))


@pytest.mark.parametrize("path", REGRESSIONS, ids=[p.stem for p in REGRESSIONS])
def test_inputs_that_once_crashed_a_reader_raise_only_typed_errors(path):
    """``tests/fuzz/regressions/TARGET-HASH.input``: saved by tests/fuzz/run_fuzz.py when a
    reader raised something else (positions of the wrong length in positions_array, an
    unknown end reason passed on by fk); each must now fail cleanly."""
    target = path.stem.rsplit("-", 1)[0]
    run, allowed, _ = TARGETS[target]
    with pytest.raises(allowed):
        run(path.read_bytes())
