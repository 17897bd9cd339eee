"""TRC, AOA and CSV read a block of lines at a time (their format's ``chunks``) give the take ``read``
gives, cut into chunks: the same positions bit for bit, the same rate, names, units and
metadata (notes on the first chunk only), and the same error, naming the same line, for bad
input, wherever the chunks and the blocks of bytes fall."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import formats
from formats import _source, aoa, trc
from formats import csv as fcsv
from formats.errors import FormatError
from formats.model import MarkerTake
from tests.support.cli import main_cli
from tests.support.paths import CORPUS, DATA

MODULES = {"trc": trc, "aoa": aoa, "csv": fcsv}
READERS = {trc: trc.Trc, aoa: aoa.Aoa, fcsv: fcsv.Csv}  # each module's formats.reader.Format


def _chunks(module, path, size, **options):
    return list(READERS[module](str(path), **options).chunks(size))


def assert_same(whole, parts, size):
    assert [p.frame_count for p in parts] == ([min(size, whole.frame_count - lo)
                                               for lo in range(0, whole.frame_count, size)] or [0])
    got = np.concatenate([p.positions for p in parts])
    assert got.shape == whole.positions.shape
    assert np.array_equal(got.view(np.uint64), whole.positions.view(np.uint64))  # bit for bit, NaNs too
    assert parts[0].metadata == whole.metadata
    if whole.times is None:  # evenly spaced: no chunk carries times
        assert all(p.times is None for p in parts)
    else:  # the times as read, bit for bit
        assert np.array_equal(np.concatenate([p.times for p in parts]), whole.times)
    for p in parts:
        assert (p.frame_rate, p.names, p.units) == (whole.frame_rate, whole.names, whole.units)
        assert {k: v for k, v in p.metadata.items() if k != "notes"} == \
            {k: v for k, v in whole.metadata.items() if k != "notes"}
        assert p is parts[0] or "notes" not in p.metadata


@st.composite
def takes(draw):
    frames = draw(st.integers(0, 40))
    markers = draw(st.integers(1, 4))
    rng = np.random.default_rng(draw(st.integers(0, 2**31)))
    pos = np.round(rng.normal(size=(frames, markers, 3)) * 500, draw(st.integers(0, 6)))
    pos[rng.random((frames, markers)) < draw(st.sampled_from([0, 0.2]))] = np.nan
    pos[rng.random((frames, markers)) < draw(st.sampled_from([0, 0.1]))] = 0.0
    rate = draw(st.sampled_from([60.0, 119.88, 100.0, 30.0]))
    return MarkerTake(pos, rate, [f"m{i}" for i in range(markers)], "mm")


def _written(tmp_path, ext, take, precision, crlf, blank):
    path = tmp_path / f"t.{ext}"
    formats.open(path, writing=True).write(take, precision=precision)
    data = path.read_bytes()
    if blank and ext != "csv":  # a blank line among the rows (CSV reads them too)
        lines = data.split(b"\n")
        lines.insert(len(lines) - len(lines) // 3, b"")
        data = b"\n".join(lines)
    if blank and ext == "csv":
        data = data.replace(b"\n", b"\n\n", 3)
    if crlf:
        data = data.replace(b"\n", b"\r\n")
    path.write_bytes(data)
    return path


@pytest.mark.parametrize("ext", sorted(MODULES))
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(take=takes(), size=st.integers(1, 13), block=st.integers(1, 300), precision=st.sampled_from([None, 3, 6]),
       crlf=st.booleans(), blank=st.booleans())
def test_chunks_are_the_whole_take_cut(tmp_path, monkeypatch, ext, take, size, block, precision, crlf, blank):
    path = _written(tmp_path, ext, take, precision, crlf, blank)
    module = MODULES[ext]
    try:
        whole = module.read(str(path))
    except FormatError as e:  # e.g. a blank line that makes an AOA one marker line short
        monkeypatch.setattr(_source, "TEXT_BLOCK", block)
        with pytest.raises(FormatError) as got:
            _chunks(module, path, size)
        assert str(got.value) == str(e)
        return
    monkeypatch.setattr(_source, "TEXT_BLOCK", block)
    assert_same(whole, _chunks(module, path, size), size)


@pytest.mark.parametrize("path", sorted(CORPUS.glob("*.trc")) + [DATA / "walk.aoa"], ids=lambda p: p.name)
@pytest.mark.parametrize("block", [7, 100, 1 << 22])
def test_corpus_files_in_chunks(path, block, monkeypatch):
    module = MODULES[path.suffix[1:]]
    whole = module.read(str(path))
    monkeypatch.setattr(_source, "TEXT_BLOCK", block)
    for size in (1, 3, 64):
        assert_same(whole, _chunks(module, path, size), size)


def _trc(tmp_path, times, rate=60.0, markers=2):
    rows = "".join(f"{i + 1}\t{t}" + "\t1.5\t2\t3" * markers + "\n" for i, t in enumerate(times))
    names = "".join(f"\tm{i}\t\t" for i in range(markers))
    text = ("PathFileType\t4\t(X/Y/Z)\tx.trc\n"
            "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
            f"{rate}\t{rate}\t{len(times)}\t{markers}\tmm\t{rate}\t1\t{len(times)}\n"
            f"Frame#\tTime{names}\n\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, markers + 1)) + "\n\n"
            + rows)
    path = tmp_path / "x.trc"
    path.write_text(text)
    return path


@pytest.mark.parametrize("times", [
    [i / 100 for i in range(500)],  # 100 Hz, not the header's 60: the Time column's rate, with a note
    [round(i * 0.0123 + (i % 3) * 0.001, 4) for i in range(500)],  # uneven: the typical step's, times kept
])
def test_a_time_column_that_disagrees_with_data_rate(tmp_path, monkeypatch, times):
    path = _trc(tmp_path, times)
    whole = trc.read(str(path))
    assert whole.metadata["notes"] and whole.frame_rate != 60.0
    monkeypatch.setattr(_source, "TEXT_BLOCK", 333)
    assert_same(whole, _chunks(trc, path, 17), 17)


def _deep(lines, at, bad):
    lines = list(lines)
    lines[at] = bad
    return lines


def _aoa_text(frames=3000, markers=2):
    body = [f"{i}.5\t1\t2" for i in range(frames * markers)]
    return [f"frames = {frames}\tnummarkers = {markers}\thz = 60"] + body


def _csv_text(frames=3000):
    return ["time,a_x,a_y,a_z"] + [f"{i / 60!r},1,2,3" for i in range(frames)]


def _trc_lines(tmp_path, frames=3000):
    return _trc(tmp_path, [i / 60 for i in range(frames)]).read_text().split("\n")


@pytest.mark.parametrize("case", [
    "aoa bad number", "aoa too few", "aoa too many", "aoa wrong count",
    "trc bad cell", "trc too many cells", "trc time goes back", "trc inf", "trc late count after early cell",
    "csv bad cell", "csv time goes back", "csv cell count", "csv not utf8", "csv late count after early cell",
])
def test_an_error_deep_in_a_file_is_the_whole_reads_naming_its_line(tmp_path, monkeypatch, case):
    ext = case[:3]
    if ext == "aoa":
        lines = _aoa_text()
        lines = {"aoa bad number": lambda: _deep(lines, 5000, "1\t2\tx"),
                 "aoa too few": lambda: lines[:-3],
                 "aoa too many": lambda: lines + ["1 2 3"],
                 "aoa wrong count": lambda: _deep(lines, 4321, "1 2")}[case]()
    elif ext == "trc":
        lines = _trc_lines(tmp_path)
        lines = {"trc bad cell": lambda: _deep(lines, 2900, lines[2900].replace("1.5", "1.5z")),
                 "trc too many cells": lambda: _deep(lines, 2900, lines[2900] + "\t1\t2\t3\t4"),
                 "trc time goes back": lambda: _deep(lines, 2900, lines[2900].replace(f"\t{2894 / 60}\t", "\t0.5\t")),
                 "trc inf": lambda: _deep(lines, 2900, lines[2900].replace("1.5", "inf", 1)),
                 "trc late count after early cell": lambda: _deep(_deep(lines, 100, lines[100].replace("2", "q", 1)),
                                                                  2950, lines[2950] + "\t9\t9\t9\t9")}[case]()
    else:
        lines = _csv_text()
        lines = {"csv bad cell": lambda: _deep(lines, 2500, lines[2500] + "x"),
                 "csv time goes back": lambda: _deep(lines, 2500, "0.25,1,2,3"),
                 "csv cell count": lambda: _deep(lines, 2500, lines[2500] + ",4"),
                 "csv not utf8": lambda: _deep(lines, 2999, "1e9,1,2,\xff"),
                 "csv late count after early cell": lambda: _deep(_deep(lines, 10, "0.1,1,x,3"),
                                                                  2990, "49.8,1,2,3,4")}[case]()
    path = tmp_path / f"bad.{ext}"
    data = "\n".join(lines).encode("utf-8")
    if case == "csv not utf8":
        data = data.replace("\xff".encode("utf-8"), b"\xff")
    path.write_bytes(data)
    with pytest.raises(FormatError) as whole:
        MODULES[ext].read(str(path))
    monkeypatch.setattr(_source, "TEXT_BLOCK", 4096)  # many blocks: the fault is far from the first
    with pytest.raises(FormatError) as chunked:
        _chunks(MODULES[ext], path, 256)
    assert str(chunked.value) == str(whole.value)
    assert whole.value.line is not None and whole.value.line > 10 or case == "csv not utf8"


@pytest.mark.parametrize("to", ["c3d", "trc", "aoa"])
def test_convert_of_a_file_bad_deep_inside_names_the_line_and_leaves_no_output(tmp_path, monkeypatch, to):
    lines = _trc_lines(tmp_path, 9000)
    lines[8500] = lines[8500].replace("1.5", "1.5.5", 1)
    src = tmp_path / "big.trc"
    src.write_text("\n".join(lines))
    monkeypatch.setattr(_source, "TEXT_BLOCK", 8192)
    out = tmp_path / "out" / f"big.{to}"
    out.parent.mkdir()
    res = main_cli("convert", str(src), str(out))
    assert res.returncode == 2
    assert f"big.trc:{8501}:" in res.stderr.decode() and "1.5.5" in res.stderr.decode()
    assert list(out.parent.iterdir()) == []


def test_reader_options_go_through_the_chunks(tmp_path):
    path = _trc(tmp_path, [i / 60 for i in range(50)])
    path.write_text(path.read_text().replace("\t1.5\t2\t3\n", "\t0\t0\t0\n"))  # the last marker at 0 0 0
    for zeros in ("missing", "keep"):
        f = formats.open(f"{path}?zeros={zeros}")
        whole = formats.open(f"{path}?zeros={zeros}").read()
        assert whole.metadata["zero_triples"] == 50
        assert_same(whole, list(f.chunks(7)), 7)
    csv_path = tmp_path / "x.csv"
    csv_path.write_text("\n".join(_csv_text(50)) + "\n")
    f = formats.open(f"{csv_path}?rate=25&units=cm")
    parts = list(f.chunks(9))
    assert_same(formats.open(f"{csv_path}?rate=25&units=cm").read(), parts, 9)
    assert parts[0].frame_rate == 25.0 and parts[0].units == "cm" and f.frame_count() == 50


def test_partial_reads_the_file_whole(tmp_path):
    """``?partial=yes``: what a cut file holds is known only at its end, so it is read whole."""
    src = tmp_path / "cut.aoa"
    src.write_bytes((DATA / "walk.aoa").read_bytes()[:-500])
    f = formats.open(f"{src}?partial=yes")
    parts = list(f.chunks(10))
    whole = formats.open(f"{src}?partial=yes").read()
    assert_same(whole, parts, 10)
    assert f.frame_count() == whole.frame_count < 180


@pytest.mark.parametrize("ext", ["trc", "aoa", "c3d"])
def test_file_devices_play_a_block_at_a_time(tmp_path, monkeypatch, ext):
    """The devices never read a marker file whole: its reader's ``read`` is not called."""
    src = tmp_path / f"walk.{ext}"
    assert main_cli("convert", str(DATA / "walk.aoa"), str(src), "--from-units", "cm").returncode == 0
    before = main_cli("capture", "--device", f"{ext}:{src}")
    reader = formats.registry.FORMATS[ext].load()  # the format's formats.reader.Format

    def whole(*a, **k):
        raise AssertionError("read whole")

    monkeypatch.setattr(reader, "read", whole)
    f = formats.open(src)
    assert f.read_header().frame_count == 180
    after = main_cli("capture", "--device", f"{ext}:{src}")
    assert after.returncode == 0, after.stderr
    monkeypatch.undo()
    assert after.stdout == before.stdout


@pytest.mark.parametrize("ext", ["trc", "aoa", "c3d"])
def test_capture_of_many_blocks_is_the_capture_of_the_file_read_whole(tmp_path, monkeypatch, ext):
    """Chunks (256 frames) across many blocks of lines stream the bytes the whole read did."""
    from formats.reader import Format

    walk = formats.open(DATA / "walk.aoa").read()
    take = MarkerTake(np.concatenate([walk.positions] * 4), walk.frame_rate, None, "cm")  # 720 frames
    src = tmp_path / f"long.{ext}"
    formats.open(src, writing=True).write(take)
    monkeypatch.setattr(_source, "TEXT_BLOCK", 5000)
    chunked = main_cli("capture", "--device", f"{ext}:{src}")
    monkeypatch.setattr(formats.registry.FORMATS[ext].load(), "chunks", Format.chunks)  # read whole, then cut
    whole = main_cli("capture", "--device", f"{ext}:{src}")
    assert chunked.returncode == whole.returncode == 0
    assert chunked.stdout == whole.stdout and chunked.stdout.count(b'"type":"frame"') == 720
