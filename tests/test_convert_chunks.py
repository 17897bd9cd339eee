"""convert a chunk of frames at a time: the same bytes as the whole take, whatever the
chunk size; a frame count the input does not declare is patched into the header."""

from __future__ import annotations

import numpy as np
import pytest

import formats
import mocapctl.convert as conv
from tests.support.paths import DATA


def _convert(src, dst, chunk, monkeypatch, **opts) -> bytes:
    monkeypatch.setattr(conv, "CHUNK", chunk)
    conv.convert(src, dst, conv.Options(**opts))
    return dst.read_bytes()


@pytest.mark.parametrize("ext", ["trc", "aoa", "c3d", "csv", "bvh"])
def test_chunk_boundaries_do_not_change_a_byte(tmp_path, monkeypatch, ext):
    src = DATA / "walk.bvh"  # 180 frames: 7 does not divide it, so the last chunk is short
    small = _convert(src, tmp_path / f"a.{ext}", 7, monkeypatch, from_units="cm")
    whole = _convert(src, tmp_path / f"b.{ext}", 1_000_000, monkeypatch, from_units="cm")
    assert small == whole
    assert conv.chunked(formats.open(src), formats.open(tmp_path / f"c.{ext}", writing=True), conv.Options())


def test_c3d_chunks_carry_an_unseen_points_last_coordinates_as_the_library_did(tmp_path, monkeypatch):
    from formats.model import MarkerTake

    rng = np.random.default_rng(1)
    pos = rng.normal(size=(50, 4, 3)) * 100
    pos[rng.random((50, 4)) < 0.3] = np.nan
    src = tmp_path / "holes.trc"
    formats.open(src, writing=True).write(MarkerTake(pos, 100.0, ["a", "b", "c", "d"], "mm"), precision=None)
    assert _convert(src, tmp_path / "a.c3d", 3, monkeypatch) == _convert(src, tmp_path / "b.c3d", 10**6, monkeypatch)


def test_a_stream_without_a_frame_count_gets_it_patched_in(tmp_path, monkeypatch):
    from formats.stream import StreamWriter, frames_of

    take = formats.open(DATA / "walk.aoa").read()
    src = tmp_path / "walk.ndjson"
    with open(src, "wb") as fp:
        w = StreamWriter(fp, take.header().replace(frame_count=None))
        for batch in frames_of(take):
            w.write_all(batch)
        w.end("complete")
    for ext, count in (("trc", "NumFrames"), ("aoa", "frames"), ("bvh", None)):
        if ext == "bvh":
            continue  # markers solve into motion over the whole take
        out = tmp_path / f"out.{ext}"
        _convert(src, out, 16, monkeypatch, precision=6, from_units="cm")  # AUTO decimals would read the stream whole
        back = formats.open(out).read()
        assert back.frame_count == 180 and np.allclose(back.positions, take.positions, atol=1e-3, equal_nan=True)
        assert formats.open(out).read_header().frame_count == 180
    c3d = tmp_path / "out.c3d"  # the count goes first into C3D's parameters: read whole, then written
    _convert(src, c3d, 16, monkeypatch, from_units="cm")
    assert formats.open(c3d).read().frame_count == 180


def test_what_needs_the_whole_take_is_not_chunked(tmp_path):
    bvh, aoa = formats.open(DATA / "walk.bvh"), formats.open(DATA / "walk.aoa")
    trc = formats.open(tmp_path / "x.trc", writing=True)
    assert not conv.chunked(aoa, formats.open(tmp_path / "x.bvh", writing=True), conv.Options())  # IK
    assert not conv.chunked(bvh, trc, conv.Options(fps=30))
    assert not conv.chunked(bvh, trc, conv.Options(rotation_order="XYZ"))
    assert not conv.chunked(bvh, formats.open(tmp_path / "x.ndjson", writing=True), conv.Options())
