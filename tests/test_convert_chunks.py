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
    bvh = formats.open(DATA / "walk.bvh")
    trc = formats.open(tmp_path / "x.trc", writing=True)
    assert not conv.chunked(bvh, trc, conv.Options(partial=True))  # a cut input's count: see chunked()
    assert not conv.chunked(bvh, formats.open(tmp_path / "x.ndjson", writing=True), conv.Options())


def _whole(src, dst, monkeypatch, **opts) -> tuple[bytes, list[str]]:
    """The whole-take path's bytes and notes."""
    monkeypatch.setattr(conv, "chunked", lambda *a: False)
    o = conv.Options(**opts)
    conv.convert(src, dst, o)
    monkeypatch.undo()
    return dst.read_bytes(), o.notes


def _chunks(src, dst, chunk, monkeypatch, **opts) -> tuple[bytes, list[str]]:
    monkeypatch.setattr(conv, "CHUNK", chunk)
    o = conv.Options(**opts)
    conv.convert(src, dst, o)
    return dst.read_bytes(), o.notes


HIERARCHY = str(DATA / "walk.bvh")
STREAMED = [  # (input, output extension, options): each now a chunk at a time
    ("walk.aoa", "bvh", {"hierarchy": HIERARCHY}),  # inverse kinematics
    ("walk.aoa", "bvh", {"hierarchy": HIERARCHY, "rotation_order": "XYZ", "position_channels": "add"}),
    ("walk.aoa", "bvh", {"hierarchy": HIERARCHY, "fps": 50.0, "scale": 10.0}),
    ("walk.bvh", "bvh", {"rotation_order": "XYZ"}),  # angles unwrapped across chunks
    ("walk.bvh", "bvh", {"rotation_order": "YXZ", "fps": 300.0}),
    ("walk.bvh", "bvh", {"fps": 47.0}),  # resampled across chunks
    ("walk.bvh", "trc", {"fps": 47.0, "from_units": "cm"}),  # resampled, then FK
    ("walk.bvh", "c3d", {"fps": 13.0, "from_units": "cm"}),
    ("walk.aoa", "trc", {"fps": 61.0, "from_units": "cm"}),  # markers resampled
    ("walk.aoa", "aoa", {"fps": 30.0}),
]


@pytest.mark.parametrize("name, ext, opts", STREAMED, ids=[f"{n}->{e} {o}" for n, e, o in STREAMED])
def test_newly_streamed_conversions_give_the_whole_takes_bytes(tmp_path, monkeypatch, name, ext, opts):
    src, dst = formats.open(DATA / name), formats.open(tmp_path / f"c.{ext}", writing=True)
    assert conv.chunked(src, dst, conv.Options(**opts))
    whole, notes = _whole(DATA / name, tmp_path / f"w.{ext}", monkeypatch, **opts)
    for chunk in (7, 1, 1_000_000):  # 180 frames: 7 leaves a short last chunk
        got, got_notes = _chunks(DATA / name, tmp_path / f"{chunk}.{ext}", chunk, monkeypatch, **opts)
        assert got == whole, chunk
        assert got_notes == notes, chunk


def _holey_markers(tmp_path):
    """walk.aoa's markers with gaps longer than a chunk, across chunk ends, at both ends of the
    take, one marker never seen and one seen in the last frame only (AOA keeps NaN)."""
    take = formats.open(DATA / "walk.aoa").read()
    pos = take.positions.copy()
    pos[3:40, 5] = np.nan  # across several chunks
    pos[:17, 9] = np.nan  # at the start: held
    pos[150:, 12] = np.nan  # at the end: held
    pos[60:61, 2] = np.nan
    pos[:, 21:23] = np.nan  # Head and its End Site never seen: unposed
    pos[:-1, 14] = np.nan  # an End Site seen in the last frame only: the first pass must find it
    from dataclasses import replace

    src = tmp_path / "holes.aoa"
    formats.open(src, writing=True).write(replace(take, positions=pos))
    return src


@pytest.mark.parametrize("chunk", [3, 5, 64])
def test_inverse_kinematics_in_chunks_fills_long_gaps_as_the_whole_take(tmp_path, monkeypatch, chunk):
    src = _holey_markers(tmp_path)
    whole, notes = _whole(src, tmp_path / "w.bvh", monkeypatch, hierarchy=HIERARCHY)
    got, got_notes = _chunks(src, tmp_path / "c.bvh", chunk, monkeypatch, hierarchy=HIERARCHY)
    assert any("filled" in n for n in notes) and any("no marker for" in n for n in notes)
    assert got == whole
    assert got_notes == notes


def test_inverse_kinematics_of_a_stream_on_stdin_takes_the_whole_take(tmp_path, monkeypatch):
    """It cannot be read twice, and IK needs a first pass: whole, and the same bytes."""
    import io
    import sys

    from formats.stream import StreamWriter, frames_of

    take = formats.open(DATA / "walk.aoa").read()
    buf = io.BytesIO()
    w = StreamWriter(buf, take.header())
    for batch in frames_of(take):
        w.write_all(batch)
    w.end("complete")
    (tmp_path / "walk.ndjson").write_bytes(buf.getvalue())
    whole, _ = _whole(tmp_path / "walk.ndjson", tmp_path / "w.bvh", monkeypatch, hierarchy=HIERARCHY)
    seen = []
    real = conv.Transform.first_pass
    monkeypatch.setattr(conv.Transform, "first_pass", lambda self, parts: seen.append(1) or real(self, parts))
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(buf.getvalue())))
    got, _ = _chunks("-", tmp_path / "s.bvh", 16, monkeypatch, hierarchy=HIERARCHY)
    assert got == whole and not seen
    got, _ = _chunks(tmp_path / "walk.ndjson", tmp_path / "f.bvh", 16, monkeypatch, hierarchy=HIERARCHY)
    assert got == whole and seen  # a stream in a file is read twice


def test_inverse_kinematics_falls_back_to_the_whole_take_when_chunks_would_differ(tmp_path, monkeypatch):
    """A joint with one target calls a bone shorter than a billionth of its longest one
    direction-less. In chunks the longest is the longest so far: a bone of 2e-9 in a chunk
    whose longest is 1 is kept, one of 10 later makes it too short. The chunks see it and
    the whole take is solved instead: the same bytes."""
    from formats.model import Joint, MarkerTake, Skeleton

    skel = Skeleton((Joint("root", -1, (0.0, 0.0, 0.0), ("Xposition", "Yposition", "Zposition",
                                                          "Zrotation", "Xrotation", "Yrotation")),
                     Joint("tip", 0, (0.0, 1.0, 0.0), (), True)))
    hierarchy = tmp_path / "two.bvh"
    from formats.model import Motion

    formats.open(hierarchy, writing=True).write(Motion(skel, np.zeros((1, 6)), 0.01))
    pos = np.ones((12, 2, 3))  # the root at (1, 1, 1), its End Site:
    pos[:, 1] += [0.6, 0.8, 0.0]  # a bone of 1
    pos[2, 1] = [1.0 + 2e-9, 1.0, 1.0]  # kept in chunks of 4, too short for the whole take
    pos[9, 1] += [0.0, 0.0, 10.0]  # the longest
    src = tmp_path / "two.trc"
    formats.open(src, writing=True).write(MarkerTake(pos, 100.0, ["root", "root_End"], "m"), precision=12)
    whole, _ = _whole(src, tmp_path / "w.bvh", monkeypatch, hierarchy=str(hierarchy), precision=12)
    from hal import ik

    raised = []
    real = ik.Solver.finish

    def finish(self, counts):
        try:
            return real(self, counts)
        except ik.NotStreamable:
            raised.append(1)
            raise

    monkeypatch.setattr(ik.Solver, "finish", finish)
    got, _ = _chunks(src, tmp_path / "c.bvh", 4, monkeypatch, hierarchy=str(hierarchy), precision=12)
    assert raised and got == whole


@pytest.mark.parametrize("name, opts", [
    ("cmu_01_01_cgspeed_mb.bvh", {"rotation_order": "YXZ"}),
    ("cmu_01_01_cgspeed_mb.bvh", {"fps": 50.0}),
    ("mocapbank_crlf_zxy.bvh", {"rotation_order": "XYZ", "fps": 100.0}),
    ("pymo_AV_8Walk_xyz.bvh", {"rotation_order": "ZXY"}),
    ("truebones_elephant_idle1_allpos.bvh", {"rotation_order": "ZYX"}),
])
def test_corpus_motion_in_chunks_is_the_whole_take(corpus, tmp_path, monkeypatch, name, opts):
    whole, _ = _whole(corpus / name, tmp_path / "w.bvh", monkeypatch, **opts)
    assert _chunks(corpus / name, tmp_path / "c.bvh", 333, monkeypatch, **opts)[0] == whole


@pytest.mark.parametrize("name", ["cmu_01_01_cgspeed_mb.bvh", "mixamo_mixamorig_freebvh.bvh",
                                  "fairmotion_sinusoidal_xyz_noendsite.bvh"])
def test_corpus_markers_solved_in_chunks_are_the_whole_take(corpus, tmp_path, monkeypatch, name):
    """FK to C3D (read a block at a time), then IK back against the file's own hierarchy."""
    markers = tmp_path / "m.c3d"
    conv.convert(corpus / name, markers, conv.Options(from_units="cm"))
    whole, notes = _whole(markers, tmp_path / "w.bvh", monkeypatch, hierarchy=str(corpus / name))
    got, got_notes = _chunks(markers, tmp_path / "c.bvh", 333, monkeypatch, hierarchy=str(corpus / name))
    assert got == whole
    assert got_notes == notes
