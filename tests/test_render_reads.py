"""What render reads: a file in at most two passes (the survey and the drawing, plus a
C3D, TRC or CSV reader's own first pass), as arrays from ``File.chunks`` (no frame records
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
    """data/walk.aoa's frames over and over: an AOA and a TRC of 3600 frames (a few MB),
    neither saying its up axis."""
    walk = formats.open(DATA / "walk.aoa").read()
    times = 3600 // walk.frame_count + 1
    take = dataclasses.replace(walk, positions=np.concatenate([walk.positions] * times)[:3600], units="cm")
    paths = {}
    for ext in ("aoa", "trc"):
        paths[ext] = str(tmp_path / f"long.{ext}")
        formats.open(paths[ext], writing=True).write(take)
    return paths


@pytest.mark.skipif(not os.path.exists(PROC_IO), reason="counts reads through /proc/self/io (Linux)")
@pytest.mark.parametrize("ext, passes", [("aoa", 2), ("trc", 3)])  # a TRC: its reader's scan first
def test_render_reads_a_file_in_two_passes_the_survey_and_the_drawing(long_walk, tmp_path, ext, passes):
    path = long_walk[ext]
    opts = job.Options(width=64, height=36, note=lambda line: None)
    job.render(path, str(tmp_path / "warm.png"), opts)  # imports and compiled kernels loaded
    before = _bytes_read()
    job.render(path, str(tmp_path / "still.png"), opts)
    ratio = (_bytes_read() - before) / os.path.getsize(path)
    assert passes <= ratio < passes + 0.15, ratio  # the up axis guessed in the survey's pass, not one more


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
