"""Fuzz targets shared by the hypothesis tests (tests/test_fuzz.py) and the
coverage-guided atheris fuzzer (tests/fuzz/fuzz_readers.py, run by tests/fuzz/run_fuzz.py).

Each target takes arbitrary bytes and feeds them to one reader. The
contract it checks: the reader returns, or raises its own typed error
(``FormatError`` for a file format, ``StreamError`` for the stream); any
other exception is a bug. ``TARGETS`` maps a name to ``(run, allowed,
seeds)``: ``run(data)`` does the reading, ``allowed`` the exception types
that are fine, ``seeds`` small valid inputs to mutate. ``TOKENS`` are what
both mutators insert whole (run_fuzz.py hands them to libFuzzer as its dictionary).
"""

from __future__ import annotations

import io

from tests.support.paths import DATA
from tests.support.samples import AMC, ASF

#: Tokens that mean something to one of the formats, to insert whole.
TOKENS = [b"HIERARCHY", b"ROOT", b"JOINT", b"End Site", b"{", b"}", b"OFFSET", b"CHANNELS",
          b"CHANNELS 7", b"CHANNELS -1", b"Xrotation", b"MOTION", b"Frames:", b"Frames: 99999999999999",
          b"Frame Time: 0", b"Frame Time: -1", b"nan", b"inf", b"1e999", b"-", b".", b"e5",
          b"\r", b"\r\n", b"\t", b"\n", b"\x00", b"\xff\xfe", b"\xef\xbb\xbf", b"frames = ",
          b"nummarkers = 0", b"hz = 0", b"frames = 100000000000000", b"null", b"[]", b"{}",
          b'"type"', b'"frame"', b'"end"', b'"header"', b'"index": -1', b'"time": "x"',
          b'"positions": [[1, "x", 2]]', b'"channels": [null, "a", {}]', b'"frame_rate": 0',
          b'"skeleton": {"joints": [{"name": "a", "parent": 5, "offset": [0,0,0]}]}',
          b'"frames": 1e300', b"[[[[[[[[", b"1" * 400, b"-0", b"1e-400", b"true",
          b'"count": 99999999', b'"byteOffset": -4', b'"children": [0]', b'"skins": []', b"glTF", b"JSON", b"BIN\0"]


# ------------------------------------------------------------------ seeds

def small_bvh(frames: int = 3) -> bytes:
    """data/walk.bvh with only its first ``frames`` frames."""
    text = (DATA / "walk.bvh").read_bytes()
    head, _, body = text.partition(b"MOTION\n")
    lines = body.split(b"\n")
    rows = [ln for ln in lines[2:] if ln.strip()][:frames]
    return head + b"MOTION\nFrames: %d\n" % frames + lines[1] + b"\n" + b"\n".join(rows) + b"\n"


def small_aoa(frames: int = 2) -> bytes:
    lines = (DATA / "walk.aoa").read_bytes().split(b"\n")
    comment, header = lines[0], lines[1]
    markers = int(header.split(b"numarkers")[1].split(b"=")[1].split()[0])
    header = b"frames = %d\tnumarkers = %d\thz = 60" % (frames, markers)
    return b"\n".join([comment, header, *lines[2:2 + frames * markers]]) + b"\n"


def small_streams() -> list[bytes]:
    """A mechanical stream (with positions, as after fk) and an optical one, a few frames each."""
    import numpy as np

    from formats import aoa, bvh
    from hal.kinematics import forward
    from formats.stream import Header, StreamWriter

    out = []
    motion = bvh.loads(small_bvh(2), "walk.bvh")
    pos = forward(motion.skeleton, motion.channels)
    buf = io.BytesIO()
    w = StreamWriter(buf, Header(kind="mechanical", frame_rate=120.0, source="bvh:walk.bvh",
                                 frame_count=2, units="cm", skeleton=motion.skeleton))
    for i, row in enumerate(motion.channels):
        w.write({"time": i / 120, "channels": row, "positions": pos[i]})
    w.end()
    out.append(buf.getvalue())
    take = aoa.loads(small_aoa(2), "walk.aoa")
    positions = take.positions.copy()
    positions[1, 0] = np.nan  # a marker not seen: null
    buf = io.BytesIO()
    w = StreamWriter(buf, Header(kind="optical", frame_rate=60.0, source="aoa:walk.aoa",
                                 frame_count=None, markers=[f"M{i}" for i in range(take.marker_count)]))
    for i, p in enumerate(positions):
        w.write({"time": i / 60, "positions": p})
    w.end("interrupted")
    out.append(buf.getvalue())
    return out


def _small_take():
    from formats import aoa

    take = aoa.loads(small_aoa(3), "walk.aoa")
    take.positions = take.positions[:, :4].copy()
    take.positions[1, 2] = float("nan")  # a gap
    take.names = ["LASI", "RASI", "LPSI", "RPSI"]
    take.units = "mm"
    return take


def _written(module, take, **kw) -> bytes:
    buf = io.BytesIO()
    module.write(take, buf, **kw)
    return buf.getvalue()


def small_trc() -> bytes:
    from formats import trc

    return _written(trc, _small_take())


def small_c3d() -> bytes:
    from formats import c3d

    return _written(c3d, _small_take())


def small_csv() -> bytes:
    from formats import csv

    return _written(csv, _small_take())


ASF_AMC_SPLIT = b"\n%%AMC%%\n"
SMALL_ASF, SMALL_AMC = ASF.encode(), AMC.encode()  # the two-bone leg of tests/support/samples.py


# ------------------------------------------------------------------ targets

def run_bvh(data: bytes) -> None:
    from formats import bvh

    bvh.loads(data, "fuzz.bvh")
    # the chunked reader (the bvh: device's path) must agree on what is an error
    for _ in bvh.Bvh(io.BytesIO(data), name="fuzz.bvh").chunks(2):
        pass


def run_aoa(data: bytes) -> None:
    from formats import aoa

    aoa.loads(data, "fuzz.aoa")


def run_trc(data: bytes) -> None:
    from formats import trc

    trc.read(io.BytesIO(data), "fuzz.trc")


def run_c3d(data: bytes) -> None:
    from formats import c3d

    c3d.read(io.BytesIO(data), "fuzz.c3d")


def run_csv(data: bytes) -> None:
    from formats import csv

    csv.read(io.BytesIO(data), "fuzz.csv", rate=60.0)


def run_asf_amc(data: bytes) -> None:
    """An ASF, then (after ``ASF_AMC_SPLIT``, if present) an AMC motion for it."""
    from formats import asf_amc

    asf_part, _, amc_part = data.partition(ASF_AMC_SPLIT)
    asf = asf_amc.read_asf(io.BytesIO(asf_part), "fuzz.asf")
    asf_amc.skeleton(asf)
    if amc_part:
        asf_amc.read_amc(io.BytesIO(amc_part), asf, "fuzz.amc")


def small_gltf() -> list[bytes]:
    """The sample's first two frames as glTF JSON and as GLB (in metres, as if it said so)."""
    import dataclasses

    from formats import bvh, gltf

    motion = dataclasses.replace(bvh.loads(small_bvh(2), "walk.bvh"), units="cm")
    return [gltf.to_bytes(motion, binary=False), gltf.to_bytes(motion, binary=True)]


def run_gltf(data: bytes) -> None:
    from formats import gltf

    gltf.read(io.BytesIO(data), "fuzz.gltf")


def run_stream(data: bytes) -> None:
    from formats.stream import LineSource, StreamReader

    reader = StreamReader(io.BytesIO(data), "fuzz.ndjson")
    for _ in reader.chunks(2):
        pass
    # the same through a LineSource (what fk reads through), from a pipe-like fd
    import os

    r, w = os.pipe()
    try:
        if len(data) < 60000:  # fits the pipe buffer: write all, then read
            os.write(w, data)
            os.close(w)
            w = -1
            reader = StreamReader(LineSource(r), "fuzz.ndjson")
            for _ in reader.batches(2):
                pass
    finally:
        os.close(r)
        if w >= 0:
            os.close(w)


def run_stream_consumers(data: bytes) -> None:
    """What ``info -`` and ``fk`` do with a stream: summarise it, add positions to it."""
    from formats.stream import StreamReader
    from mocapctl import summary
    from mocapctl.filters.driver import run
    from mocapctl.filters.fk import ForwardKinematics

    summary.summarize_stream(StreamReader(io.BytesIO(data), "fuzz.ndjson"))
    reader = StreamReader(io.BytesIO(data), "fuzz.ndjson")
    run(ForwardKinematics(reader.header, name="fuzz.ndjson"), reader, io.BytesIO())


def _format_error():
    from formats.errors import FormatError

    return (FormatError,)


def _stream_error():
    from formats.stream import StreamError

    return (StreamError,)


def _stream_or_kinematics_error():
    from hal.errors import KinematicsError
    from formats.stream import StreamError

    return (StreamError, KinematicsError)


def targets() -> dict:
    """name -> (run, allowed exception types, seeds)."""
    streams = small_streams()
    return {
        "bvh": (run_bvh, _format_error(), [small_bvh(3), small_bvh(0)]),
        "aoa": (run_aoa, _format_error(), [small_aoa(2)]),
        "trc": (run_trc, _format_error(), [small_trc()]),
        "c3d": (run_c3d, _format_error(), [small_c3d()]),
        "csv": (run_csv, _format_error(), [small_csv()]),
        "gltf": (run_gltf, _format_error(), small_gltf()),
        "asf-amc": (run_asf_amc, _format_error(), [SMALL_ASF + ASF_AMC_SPLIT + SMALL_AMC, SMALL_ASF]),
        "stream": (run_stream, _stream_error(), streams),
        "stream-consumers": (run_stream_consumers, _stream_or_kinematics_error(), streams),
    }


def check(run, allowed, data: bytes) -> None:
    """Run one input; re-raise anything that is not an allowed error."""
    try:
        run(data)
    except allowed:
        pass
