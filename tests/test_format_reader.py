"""``formats.reader.Format``: every format is one class with one small interface, and
``formats.File`` derives everything else from it (no capability flags, no ``hasattr``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import formats
from formats.errors import FormatError
from formats.reader import Format, cut
from formats.registry import FORMATS, FileFormat
from tests.support.paths import DATA
from tests.support.toy_format import TOY, TOY_WITH_HEADER, ToyWithHeader, write_toy


def test_every_format_is_a_format_class_and_describes_nothing_else():
    for fmt in FORMATS.values():
        assert issubclass(fmt.load(), Format), fmt.name
    fields = {f.name for f in dataclasses.fields(FileFormat)}
    assert fields == {"name", "extensions", "reader", "holds", "precision", "description", "options",
                      "library", "extra"}  # no header_only, blocks, chunks, writer, can_write...


def test_a_new_format_is_one_class_and_one_registry_line(monkeypatch, tmp_path):
    """A format that can only read its file whole: the header, the chunks, the reader and the
    frame count all come from ``read``, the take read once."""
    monkeypatch.setitem(FORMATS, "toy", TOY)
    path = tmp_path / "walk.toy"
    write_toy(path, 25)
    f = formats.open(path)
    header = f.read_header()
    assert (header.frame_count, header.frame_rate, header.markers, header.source) == (25, 10.0, ["M"], f"toy:{path}")
    parts = list(f.chunks(10))
    assert [p.frame_count for p in parts] == [10, 10, 5]
    assert np.array_equal(np.concatenate([p.positions for p in parts]), f.read().positions)
    assert f.read() is f.read() and f.frame_count() == 25 and f.scanned() is None and f.paths == [str(path)]
    with f:
        reader = f.reader()
        frames = list(reader)
    assert len(frames) == 25 and frames[24]["positions"][0].tolist() == [24.0, 24.5, -24.0]
    assert reader.header.frame_count == 25
    with pytest.raises(FormatError, match="mocapctl cannot write toy files"):
        formats.open(tmp_path / "out.toy", writing=True)


def test_a_format_that_reads_its_header_alone_is_not_read_whole_for_it(monkeypatch, tmp_path):
    monkeypatch.setitem(FORMATS, "toyh", TOY_WITH_HEADER)
    monkeypatch.setattr(ToyWithHeader, "whole_reads", 0)
    path = tmp_path / "walk.toyh"
    write_toy(path, 7)
    f = formats.open(path)
    assert f.read_header().frame_count == f.frame_count() == 7 and ToyWithHeader.whole_reads == 0
    assert sum(p.frame_count for p in f.chunks(3)) == 7 and f.read().frame_count == 7
    assert ToyWithHeader.whole_reads == 1  # the chunks cut the take read whole, kept for read()


@pytest.mark.parametrize("ext", ["aoa", "bvh"])
def test_aoa_and_bvh_headers_are_read_without_their_frames(ext, monkeypatch):
    """The AOA's header line, the BVH's HIERARCHY: no frame is read for the header (the
    registry said AOA had no header of its own, and read a first chunk for it)."""
    reader = FORMATS[ext].load()

    def no(*a, **k):
        raise AssertionError("frames read for the header")

    monkeypatch.setattr(reader, "read", no)
    monkeypatch.setattr(reader, "chunks", no)
    header = formats.open(DATA / f"walk.{ext}").read_header()
    assert header.frame_count == 180 and header.frame_rate == 60.0


@pytest.mark.parametrize("ext", ["trc", "csv", "c3d"])
def test_the_first_pass_is_made_once_for_the_header_the_count_and_the_chunks(ext, tmp_path, monkeypatch):
    take = formats.open(DATA / "walk.aoa").read()
    take.units = "cm"
    path = tmp_path / f"walk.{ext}"
    formats.open(path, writing=True).write(take)
    reader = FORMATS[ext].load()
    passes = []
    first_pass = reader.first_pass
    monkeypatch.setattr(reader, "first_pass", lambda self: passes.append(1) or first_pass(self))
    f = formats.open(path)
    assert f.read_header().frame_count == f.frame_count() == 180
    assert sum(p.frame_count for p in f.chunks(50)) == 180 and f.scanned().frames == 180
    assert len(passes) == 1


def test_a_file_read_partial_is_read_whole_and_cut(tmp_path):
    """``partial=yes``: what a cut file holds is known at its end: the header is the whole
    take's (the frames it holds), the chunks cut it."""
    cut_aoa = tmp_path / "cut.aoa"
    cut_aoa.write_bytes((DATA / "walk.aoa").read_bytes()[:-500])
    lines = (DATA / "walk.bvh").read_bytes().split(b"\n")
    cut_bvh = tmp_path / "cut.bvh"
    cut_bvh.write_bytes(b"\n".join(lines[:-60]) + b"\n")
    for path in (cut_aoa, cut_bvh):
        f = formats.open(f"{path}?partial=yes")
        whole = f.read()
        assert 0 < f.frame_count() == whole.frame_count < 180
        assert sum(p.frame_count for p in f.chunks(16)) == whole.frame_count
        assert "read with --partial" in whole.metadata["notes"][0]


def test_cut_gives_the_notes_to_the_first_chunk_only():
    take = formats.open(DATA / "walk.aoa").read()
    take.metadata["notes"] = ["a note"]
    parts = list(cut(take, 100))
    assert [p.frame_count for p in parts] == [100, 80]
    assert parts[0].metadata["notes"] == ["a note"] and "notes" not in parts[1].metadata
    empty = dataclasses.replace(take, positions=take.positions[:0])
    assert [p.frame_count for p in cut(empty, 100)] == [0]  # one chunk without frames


def test_a_format_without_a_chunk_writer_says_it_is_written_whole(tmp_path):
    with pytest.raises(FormatError, match="glb files are written whole, not a chunk at a time"):
        formats.open(tmp_path / "x.glb", writing=True).writer(formats.open(DATA / "walk.bvh").read(), 180)
    assert formats.open(tmp_path / "x.bvh", writing=True).format.Writer is formats.bvh.Writer
