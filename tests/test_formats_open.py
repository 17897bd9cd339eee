"""``formats.open``: one interface for every format, the frame stream included."""

from __future__ import annotations

import io

import numpy as np
import pytest

import formats
from formats.errors import FormatError, MissingLibraryError
from formats.model import Header, MarkerTake, Motion
from formats.registry import FORMATS, FileFormat, sniff
from tests.support.paths import DATA


def test_the_format_comes_from_the_extension_and_the_file_reads_as_a_take():
    f = formats.open(DATA / "walk.bvh")
    assert f.properties.name == "bvh" and f.properties.holds == "motion"
    motion = f.read()
    assert isinstance(motion, Motion) and motion.frame_count == 180
    assert motion.metadata["source"] == f"bvh:{DATA / 'walk.bvh'}"


def test_read_header_is_a_dataclass_of_the_take_for_every_format(tmp_path):
    take = formats.open(DATA / "walk.aoa").read()
    take.units = "cm"  # TRC and C3D state units: never invented
    for ext in ("aoa", "trc", "csv", "c3d", "ndjson"):
        path = tmp_path / f"walk.{ext}"
        formats.open(path, writing=True).write(take)
        h = formats.open(path).read_header()
        assert isinstance(h, Header) and h.kind == "optical", ext
        assert h.frame_count == take.frame_count and h.position_count == take.marker_count, ext
    bvh = formats.open(DATA / "walk.bvh").read_header()
    assert (bvh.kind, bvh.frame_count, bvh.frame_rate, bvh.units) == ("mechanical", 180, 60.0, None)


def test_an_explicit_name_beats_the_extension_and_a_query_names_one_too(tmp_path):
    path = tmp_path / "walk.txt"
    path.write_bytes((DATA / "walk.bvh").read_bytes())
    assert formats.open(path, format="bvh").properties.name == "bvh"
    assert formats.open(f"{path}?format=bvh").read().frame_count == 180


@pytest.mark.parametrize("name, head", [
    ("bvh", b"HIERARCHY\nROOT Hips\n"),
    ("bvh", b"\xef\xbb\xbf  HIERARCHY\r\n"),
    ("stream", b'{"type": "header"}\n'),
    ("trc", b"PathFileType\t4\t(X/Y/Z)\tx.trc\n"),
    ("csv", b"time,a_x,a_y,a_z\n"),
    ("aoa", b"AOA File\nframes = 2\tnumarkers = 1\thz = 30\n"),
    ("asf", b"# comment\n:version 1.10\n:name VICON\n:root\n"),
    ("amc", b":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\n"),
])
def test_the_content_tells_the_format_when_the_extension_cannot(name, head):
    assert sniff(head).name == name


def test_a_file_sniffed_by_its_content_reads(tmp_path):
    path = tmp_path / "take.dat"
    path.write_bytes((DATA / "walk.bvh").read_bytes())
    assert formats.open(path).read().frame_count == 180
    odd = tmp_path / "take.xyz"
    odd.write_text("hello\n")
    with pytest.raises(FormatError, match="cannot tell the format"):
        formats.open(odd)


def test_dash_is_the_stream_and_other_formats_are_refused_there():
    assert formats.open("-").is_stream and formats.open("-", writing=True).name == "<stdout>"
    with pytest.raises(FormatError, match="bvh files cannot be read from stdin"):
        formats.open("-", format="bvh")
    with pytest.raises(FormatError, match="cannot write asf files"):
        formats.open("x.asf", writing=True)


def test_options_are_checked_against_the_format(tmp_path):
    with pytest.raises(FormatError, match=r"bvh files take no option 'motion' \(options: partial\)"):
        formats.open(f"{DATA / 'walk.bvh'}?motion=x.amc")
    with pytest.raises(FormatError, match="option 'units' is one of"):
        formats.open("subject.asf?units=furlong")
    with pytest.raises(FormatError, match="option 'rate' expects a number"):
        formats.open("take.csv?rate=fast")


def test_a_file_to_read_that_is_not_there_is_bad_input_naming_it(tmp_path):
    for name in ("nope.bvh", "nope.ndjson", "nope", "nope.c3d?partial=yes"):
        with pytest.raises(FormatError, match="nope[.a-z0-9]*: no such file$") as e:
            formats.open(tmp_path / name)
        assert e.value.exit_code == 2
    formats.open(tmp_path / "new.bvh", writing=True)  # an output need not exist


def test_precision_is_for_formats_that_take_one(tmp_path):
    take = formats.open(DATA / "walk.aoa").read()
    formats.open(tmp_path / "w.aoa", writing=True).write(take, precision=2)
    assert "\t" in (tmp_path / "w.aoa").read_text().splitlines()[2]
    with pytest.raises(FormatError, match="c3d files take none"):
        formats.open(tmp_path / "w.c3d", writing=True).write(take, precision=2)
    with pytest.raises(FormatError, match="a stream is written exactly"):
        formats.open(tmp_path / "w.ndjson", writing=True).write(take, precision=2)


def test_a_stream_round_trips_a_take_through_the_same_interface(tmp_path):
    take = formats.open(DATA / "walk.aoa").read()
    take.positions[3, 2] = np.nan
    out = tmp_path / "w.ndjson"
    formats.open(out, writing=True).write(take)
    back = formats.open(out).read()
    assert isinstance(back, MarkerTake)
    np.testing.assert_array_equal(back.positions, take.positions)
    assert back.names == take.header().markers


def test_read_hierarchy_takes_any_file_or_stream_with_a_skeleton(tmp_path):
    skel = formats.read_hierarchy(DATA / "walk.bvh")
    stream = tmp_path / "walk.ndjson"
    formats.open(stream, writing=True).write(formats.open(DATA / "walk.bvh").read())
    assert formats.read_hierarchy(stream) == skel
    with pytest.raises(FormatError, match="a hierarchy must have a skeleton, and this aoa file has none"):
        formats.read_hierarchy(DATA / "walk.aoa")


def test_a_missing_library_is_told_apart_from_a_bad_file(monkeypatch, tmp_path):
    fmt = FileFormat("fancy", (".fancy",), "no_such_module_for_mocapctl", "markers",
                     library="no_such_module_for_mocapctl")
    monkeypatch.setitem(FORMATS, "fancy", fmt)
    (tmp_path / "x.fancy").write_bytes(b"")  # a file to read: a missing one is "no such file"
    with pytest.raises(MissingLibraryError, match="pip install no_such_module_for_mocapctl") as e:
        formats.open(tmp_path / "x.fancy").read()
    assert e.value.exit_code == 1 and FormatError("x").exit_code == 2


def test_a_take_reader_offers_a_file_like_a_stream():
    with formats.open(DATA / "walk.aoa") as f:
        reader = f.reader()
        batches = list(reader.batches(64))
    assert [len(b) for b in batches] == [64, 64, 52]
    assert batches[1][0]["index"] == 64 and batches[1][0]["time"] == 64 / 60.0
    assert reader.end_reason == "complete" and reader.frames_read == 180
    assert reader.header.markers[:2] == ["M1", "M2"]


def test_stdin_is_read_as_a_stream(monkeypatch):
    data = io.BytesIO()
    formats.stream.write(formats.open(DATA / "walk.bvh").read(), data)
    monkeypatch.setattr("sys.stdin", io.TextIOWrapper(io.BytesIO(data.getvalue())))
    assert formats.open("-").read().frame_count == 180
