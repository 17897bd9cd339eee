"""What render reads: a file in two passes (the survey, which makes a C3D or TRC reader's
own first pass on its way, and the drawing; a CSV, which declares no frame count to size
the survey with, in three), as arrays from ``File.chunks`` (no frame records
between the reader and the drawing), and what it is asked with left as it was given."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

import formats
from formats.stream import TakeReader
from mocapctl.raster import job
from tests.support.paths import DATA

PROC_IO = "/proc/self/io"


def _bytes_read() -> int:
    """Bytes this process has read through read(2) and friends (Linux: ``rchar``)."""
    with open(PROC_IO) as f:
        return next(int(line.split()[1]) for line in f if line.startswith("rchar:"))


@pytest.fixture
def long_walk(tmp_path):
    """data/walk.aoa's frames over and over: an AOA, a TRC, a CSV and a C3D of 3600 frames
    (a few MB), none saying its up axis, and a C3D that says it (its markers vote for it)."""
    walk = formats.open(DATA / "walk.aoa").read()
    times = 3600 // walk.frame_count + 1
    take = dataclasses.replace(walk, positions=np.concatenate([walk.positions] * times)[:3600], units="cm")
    paths = {}
    for ext in ("aoa", "trc", "csv", "c3d"):
        paths[ext] = str(tmp_path / f"long.{ext}")
        formats.open(paths[ext], writing=True).write(take)
    paths["c3d, up declared"] = str(tmp_path / "long-up.c3d")
    formats.open(paths["c3d, up declared"], writing=True).write(dataclasses.replace(take, up="y", forward="z"))
    return paths


@pytest.mark.skipif(not os.path.exists(PROC_IO), reason="counts reads through /proc/self/io (Linux)")
@pytest.mark.parametrize("kind, passes", [("aoa", 2), ("trc", 2), ("c3d", 2), ("c3d, up declared", 2),
                                          ("csv", 3)])  # a CSV: no count to size the survey with
def test_render_reads_a_file_in_two_passes_the_survey_and_the_drawing(long_walk, tmp_path, kind, passes):
    path = long_walk[kind]
    if kind == "c3d, up declared":
        assert formats.open(path).read_header().up == "y"
    opts = job.Options(width=64, height=36, note=lambda line: None)
    job.render(path, str(tmp_path / "warm.png"), opts)  # imports and compiled kernels loaded
    before = _bytes_read()
    job.render(path, str(tmp_path / "still.png"), opts)
    ratio = (_bytes_read() - before) / os.path.getsize(path)
    assert passes <= ratio < passes + 0.15, ratio  # the up axis guessed in the survey's pass, not one more


@pytest.mark.skipif(not os.path.exists(PROC_IO), reason="counts reads through /proc/self/io (Linux)")
def test_a_trc_whose_numframes_is_wrong_is_surveyed_again_and_drawn_as_one_that_is_right(long_walk, tmp_path):
    path = tmp_path / "wrong.trc"
    lines = open(long_walk["trc"], "rb").read().split(b"\n")
    fields = lines[2].split(b"\t")
    fields[2] = b"3000"  # NumFrames, of 3600 rows: the survey sized with it samples other frames
    lines[2] = b"\t".join(fields)
    path.write_bytes(b"\n".join(lines))
    opts = job.Options(width=64, height=36, note=lambda line: None)
    job.render(long_walk["trc"], str(tmp_path / "right.png"), opts)
    before = _bytes_read()
    job.render(str(path), str(tmp_path / "wrong.png"), opts)
    ratio = (_bytes_read() - before) / os.path.getsize(path)
    assert 3 <= ratio < 3.15, ratio
    assert (tmp_path / "wrong.png").read_bytes() == (tmp_path / "right.png").read_bytes()


@pytest.mark.parametrize("file", ["walk.bvh", "walk.aoa"])
def test_render_and_the_viewer_read_a_file_as_arrays_with_no_frame_records(tmp_path, monkeypatch, file):
    from mocapctl.view.sources import FileSource

    def no_records(self, size):
        raise AssertionError("a file's take made frame records on its way to the drawing")

    monkeypatch.setattr(TakeReader, "chunks", no_records)
    path = str(DATA / file)
    job.render(path, str(tmp_path / "still.png"), job.Options(width=64, height=36, note=lambda line: None))
    assert FileSource(formats.open(path), note=lambda line: None).frame_count == 180


def test_render_leaves_its_options_as_it_was_given_them(tmp_path):
    opts = job.Options(width=64, height=36)  # --camera auto: a walk is followed
    given = dataclasses.replace(opts)
    job.render(str(DATA / "walk.bvh"), str(tmp_path / "walk.gif"), opts)
    assert opts == given


def test_one_option_says_how_the_camera_moves(runner, tmp_path):
    from mocapctl.cli import cli

    help_text = runner.invoke(cli, ["render", "--help"]).output
    assert "--camera [auto|fixed|follow]" in help_text and "--follow" not in help_text
    res = runner.invoke(cli, ["render", str(DATA / "walk.bvh"), "-o", str(tmp_path / "w.png"), "--follow"])
    assert res.exit_code == 2 and "No such option '--follow'" in res.output
