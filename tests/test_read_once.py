"""``info`` and ``convert`` read their input once (issue 24, "read once").

What a first pass used to learn (a C3D's up vote, a TRC's or CSV's frame count and Time
column, a text output's figure size for its decimals, a BVH's or AOA's declared count) is
learnt on the way: every input is opened once and its bytes read once (a C3D's header and
parameters aside, which the ``c3d`` library reads through the same open file), measured
in-process by ``tests.support.reads``; a FIFO, which can be read only once, works. The
exceptions the issue allows stay: IK's first pass, a C3D output's up axis voted first.
"""

from __future__ import annotations

import json
import os
import shutil
import threading

import numpy as np
import pytest

import formats
from formats.model import MarkerTake
from mocapctl import summary
from mocapctl.convert import Options, convert
from tests.support.cli import run_mocapctl
from tests.support.paths import DATA
from tests.support.reads import counting
from tests.support.samples import AMC, ASF
from tests.support.trc_files import opensim_trc

SLACK = 0  # bytes a reader may read twice


@pytest.fixture(scope="module")
def takes(tmp_path_factory):
    """The walk as every format info and convert read, and the odd cases of a first pass:
    a TRC whose Time column steps unevenly, a C3D whose markers overrule its Y_SCREEN."""
    folder = tmp_path_factory.mktemp("takes")
    paths = {"bvh": str(folder / "walk.bvh"), "aoa": str(folder / "walk.aoa")}
    shutil.copy(DATA / "walk.bvh", paths["bvh"])
    shutil.copy(DATA / "walk.aoa", paths["aoa"])
    for ext in ("c3d", "trc", "csv", "gltf"):
        paths[ext] = str(folder / f"take.{ext}")
        convert(paths["bvh"], paths[ext], Options(from_units="in"))
    (folder / "subject.asf").write_text(ASF)
    (folder / "take.amc").write_text(AMC)
    paths["asf"] = str(folder / "subject.asf")
    paths["amc"] = str(folder / "take.amc")
    paths["uneven.trc"] = str(folder / "uneven.trc")
    opensim_trc(paths["uneven.trc"])
    below = np.random.default_rng(1).uniform(-900.0, -10.0, (50, 4, 3))  # every marker under the floor
    paths["below.c3d"] = str(folder / "below.c3d")
    formats.open(paths["below.c3d"], writing=True).write(MarkerTake(below, 100.0, names=list("abcd"),
                                                                    units="mm", up="y"))
    return paths


def _read_once(tally, *paths) -> None:
    for p in paths:
        assert tally.opens(p) == 1, f"{p} opened {tally.opens(p)} times"
        assert tally.read(p) <= os.path.getsize(p) + SLACK, f"{p}: {tally.ratio(p):.2f} x its size read"


@pytest.mark.parametrize("fmt", ["bvh", "aoa", "c3d", "trc", "csv", "gltf", "uneven.trc", "below.c3d"])
def test_info_reads_its_input_once(takes, monkeypatch, fmt):
    with counting(monkeypatch, takes[fmt]) as tally:
        summary.summarize(takes[fmt])
    _read_once(tally, takes[fmt])


def test_info_reads_an_asf_and_its_amc_once(takes, monkeypatch):
    with counting(monkeypatch, takes["asf"], takes["amc"]) as tally:
        summary.summarize(f"{takes['asf']}?motion={takes['amc']}")
    _read_once(tally, takes["asf"], takes["amc"])


def _whole_take_summary(path) -> dict:
    """What info says of ``path`` from its first pass and chunks, the way before (``File.chunks``
    after ``File.scanned``), to compare with the one pass."""
    with formats.open(path) as f:
        parts = f.chunks(summary.FILE_CHUNK)
        return summary.summarize_take(next(parts), path, f.properties.name, parts)


@pytest.mark.parametrize("fmt", ["c3d", "trc", "csv", "uneven.trc", "below.c3d"])
def test_info_in_one_pass_says_what_the_first_pass_found(takes, fmt):
    one = summary.summarize(takes[fmt])
    assert one == _whole_take_summary(takes[fmt])
    if fmt == "below.c3d":
        assert one["up"] == "-y" and any("Y_SCREEN" in n for n in one["notes"])
    if fmt == "uneven.trc":
        assert one["notes"], "the uneven Time column's note"


@pytest.mark.parametrize("fmt", ["c3d", "trc", "csv", "uneven.trc", "below.c3d"])
def test_chunks_read_in_one_pass_settle_into_those_after_a_first_pass(takes, fmt):
    with formats.open(takes[fmt]) as f:
        once = list(f.chunks(7, first_pass=False))
        scanned = f.learnt()
    assert scanned is not None
    once = [scanned.settle(c, first=not i) for i, c in enumerate(once)]
    with formats.open(takes[fmt]) as f:
        after = list(f.chunks(7))
        assert f.scanned().frames == scanned.frames
    assert len(once) == len(after)
    for a, b in zip(once, after):
        assert a.header() == b.header()
        assert a.metadata == b.metadata
        np.testing.assert_array_equal(a.positions, b.positions)
        assert (a.times is None) == (b.times is None)
        if a.times is not None:
            np.testing.assert_array_equal(a.times, b.times)


CONVERSIONS = [("bvh", "trc", None), ("aoa", "trc", None), ("c3d", "trc", None), ("trc", "csv", None),
               ("csv", "aoa", None), ("gltf", "bvh", None), ("bvh", "c3d", None), ("uneven.trc", "trc", None),
               ("below.c3d", "aoa", None), ("trc", "csv", 3), ("c3d", "aoa", 2), ("trc", "c3d", None),
               ("c3d", "c3d", None), ("below.c3d", "c3d", None)]


@pytest.mark.parametrize("fmt,to,precision", CONVERSIONS)
def test_convert_reads_its_input_once(takes, tmp_path, monkeypatch, fmt, to, precision):
    out = str(tmp_path / f"out.{to}")
    with counting(monkeypatch, takes[fmt]) as tally:
        convert(takes[fmt], out, Options(from_units="in", precision=precision))
    _read_once(tally, takes[fmt])


@pytest.mark.parametrize("fmt,to,precision", CONVERSIONS)
def test_convert_in_one_read_writes_what_the_whole_take_gives(takes, tmp_path, fmt, to, precision):
    """The chunks of one read give the bytes and notes of the take read whole (--partial)."""
    once, whole = tmp_path / f"once.{to}", tmp_path / f"whole.{to}"
    a = convert(takes[fmt], str(once), Options(from_units="in", precision=precision))
    b = convert(takes[fmt], str(whole), Options(from_units="in", precision=precision, partial=True))
    assert once.read_bytes() == whole.read_bytes()
    assert a.notes == b.notes


@pytest.mark.parametrize("fmt", ["aoa", "trc", "c3d"])
def test_inverse_kinematics_reads_its_input_twice(takes, tmp_path, monkeypatch, fmt):
    """The exception the issue allows: IK's first pass finds which markers are ever seen (and
    makes a TRC's, CSV's or C3D's first pass on the way); then it solves."""
    with counting(monkeypatch, takes[fmt]) as tally:
        convert(takes[fmt], str(tmp_path / "out.bvh"), Options(hierarchy=takes["bvh"], from_units="in"))
    assert tally.opens(takes[fmt]) == 2 and tally.read(takes[fmt]) <= 2 * os.path.getsize(takes[fmt])


def _through_fifo(tmp_path, data: bytes, *args, timeout: float = 30):
    """``mocapctl *args`` with ``{fifo}`` in them a FIFO that ``data`` is written into once."""
    fifo = str(tmp_path / "input.fifo")
    os.mkfifo(fifo)

    def feed():
        try:
            with open(fifo, "wb") as fp:  # blocks until mocapctl opens it
                fp.write(data)
        except OSError:
            pass  # the reader went away

    writer = threading.Thread(target=feed, daemon=True)
    writer.start()
    try:
        return run_mocapctl(*(a.format(fifo=fifo) for a in args), timeout=timeout)
    finally:
        if writer.is_alive():  # mocapctl never opened it: let the writer's open return
            fd = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
            writer.join(5)
            os.close(fd)
        writer.join(5)


@pytest.mark.parametrize("fmt,to", [("bvh", "trc"), ("bvh", "aoa"), ("aoa", "trc"), ("gltf", "bvh"), ("trc", "aoa"),
                                    ("csv", "trc")])
def test_convert_reads_a_fifo(takes, tmp_path, fmt, to):
    data = open(takes[fmt], "rb").read()
    out, ref = tmp_path / f"out.{to}", tmp_path / f"ref.{to}"
    result = _through_fifo(tmp_path, data, "convert", "--from", fmt, "{fifo}", str(out), "--from-units", "in")
    assert result.returncode == 0, result.stderr
    convert(takes[fmt], str(ref), Options(from_units="in"))
    assert out.read_bytes() == ref.read_bytes()


@pytest.mark.parametrize("fmt", ["bvh", "aoa", "trc", "csv"])
def test_info_reads_a_fifo(takes, tmp_path, fmt):
    result = _through_fifo(tmp_path, open(takes[fmt], "rb").read(), "info", "--json", "{fifo}?format=" + fmt)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["frames"] == 180


def test_a_gltf_retarget_target_is_parsed_once(takes, monkeypatch):
    """Its skeleton and the files it names (File.paths: what no output may replace) come
    from one read of the document."""
    from mocapctl.retarget import load_target

    with counting(monkeypatch, takes["gltf"]) as tally:
        target = load_target(takes["gltf"])
    assert target.paths == [takes["gltf"]] and len(target.skeleton)
    _read_once(tally, takes["gltf"])


@pytest.mark.parametrize("fmt", ["aoa", "trc", "c3d"])
def test_inverse_kinematics_in_two_reads_writes_what_the_whole_take_gives(takes, tmp_path, fmt):
    once, whole = tmp_path / "once.bvh", tmp_path / "whole.bvh"
    a = convert(takes[fmt], str(once), Options(hierarchy=takes["bvh"], from_units="in"))
    b = convert(takes[fmt], str(whole), Options(hierarchy=takes["bvh"], from_units="in", partial=True))
    assert once.read_bytes() == whole.read_bytes()
    assert a.notes == b.notes


@pytest.mark.parametrize("fmt", ["c3d", "trc", "csv", "uneven.trc", "below.c3d"])
def test_declared_frames_is_the_count_the_header_says_its_rows_not_read(takes, monkeypatch, fmt):
    f = formats.open(takes[fmt])
    with counting(monkeypatch, takes[fmt]) as tally:
        declared = f.declared_frames()
    assert f.scans() and tally.read(takes[fmt]) <= 4096, "more than the header was read"
    assert declared == (None if fmt == "csv" else f.frame_count())  # a CSV declares no count


def test_declared_frames_of_a_trc_is_its_numframes_whatever_its_rows(tmp_path):
    path = tmp_path / "wrong.trc"
    formats.open(path, writing=True).write(MarkerTake(np.zeros((5, 1, 3)) + 1.0, 50.0, names=["a"], units="mm"))
    lines = path.read_bytes().split(b"\n")
    fields = lines[2].split(b"\t")
    fields[2] = b"7"  # NumFrames
    lines[2] = b"\t".join(fields)
    path.write_bytes(b"\n".join(lines))
    f = formats.open(path)
    assert f.declared_frames() == 7 and f.frame_count() == 5
