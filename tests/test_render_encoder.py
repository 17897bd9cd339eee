"""render trusts no encoder: a failed or short output is an error, never published.

Issue 12, case 1: on a nearly full disk ffmpeg wrote an mp4 without its moov
atom and ``render`` published it with exit 0 (over a good file, with
``--force``); a stand-in ffmpeg that exits 1 gave exit 0 and a 0-byte file.
Now the encoder's exit status is checked and the output is opened and its
frames counted before the rename (``mocapctl.raster.writers.verify_video``);
GIFs the same; PNGs are written with plain writes whose sizes are checked.
"""

from __future__ import annotations

import os
import stat

import numpy as np
import pytest

from mocapctl.raster import writers
from mocapctl.raster.errors import EncoderError
from tests.support import disks
from tests.support.cli import run_mocapctl
from tests.support.paths import ROOT

WALK = str(ROOT / "data" / "walk.bvh")


def leftovers(folder) -> list[str]:
    return [n for n in os.listdir(folder) if n.startswith(".mocapctl-")]


@pytest.fixture
def small_disk(tmp_path):
    """A 120 KiB tmpfs (the issue's reproduction); skips where mounting is not allowed."""
    with disks.small_disk(tmp_path / "disk") as mnt:
        yield mnt


@pytest.mark.parametrize("name", ["v.mp4", "v.gif", "frames/", "still.png"])
def test_a_full_disk_is_an_error_and_nothing_is_published(small_disk, name):
    r = run_mocapctl("render", WALK, "-o", str(small_disk / name), "-q", "--size", "640x360",
                     "--ssaa", "1")
    err = r.stderr.decode()
    if name == "still.png" and r.returncode == 0:  # one PNG may fit in 120 KiB: then it is whole
        assert (small_disk / name).stat().st_size > 0
        return
    assert r.returncode == 1, err
    assert not os.path.exists(small_disk / name.rstrip("/"))
    assert leftovers(small_disk) == []
    last = err.strip().splitlines()[-1]
    assert last.startswith("mocapctl: error: ") and name.rstrip("/") in last, err
    assert ".mocapctl-" not in last and "Traceback" not in err and "Exception ignored" not in err


def test_a_full_disk_keeps_the_good_file_that_force_would_replace(small_disk, tmp_path):
    good = tmp_path / "good.mp4"
    assert run_mocapctl("render", WALK, "-o", str(good), "-q", "--size", "64x64").returncode == 0
    target = small_disk / "v.mp4"
    target.write_bytes(good.read_bytes())
    r = run_mocapctl("render", WALK, "-o", str(target), "-q", "--force")
    assert r.returncode == 1, r.stderr.decode()
    assert target.read_bytes() == good.read_bytes()
    assert "the disk is full" in r.stderr.decode()


@pytest.fixture
def failing_ffmpeg(tmp_path):
    """A stand-in ffmpeg that reads nothing, writes an empty output and exits 1."""
    exe = tmp_path / "ffmpeg"
    exe.write_text('#!/bin/sh\nfor last; do :; done\n: > "$last"\nexit 1\n')
    exe.chmod(exe.stat().st_mode | stat.S_IEXEC)
    return str(exe)


@pytest.mark.parametrize("name", ["v.mp4", "v.gif"])
def test_an_encoder_that_exits_1_is_an_error(tmp_path, failing_ffmpeg, name):
    out = tmp_path / name
    r = run_mocapctl("render", WALK, "-o", str(out), "-q", "--size", "64x64",
                     env_extra={"IMAGEIO_FFMPEG_EXE": failing_ffmpeg})
    err = r.stderr.decode()
    assert r.returncode == 1, err
    assert "encoder (ffmpeg)" in err and "exit status 1" in err, err
    assert not out.exists() and leftovers(tmp_path) == []


def _frames(n, size=(32, 32)):
    return [np.full((size[1], size[0], 3), i * 20, np.uint8) for i in range(n)]


@pytest.mark.parametrize("kind", ["mp4", "gif"])
def test_the_writer_checks_the_frames_that_landed(tmp_path, kind):
    path = str(tmp_path / f"v.{kind}")
    w = (writers.VideoWriter(path, 10.0, size=(32, 32)) if kind == "mp4"
         else writers.GifWriter(path, 10.0, (32, 32), samples=_frames(5)))
    for f in _frames(5):
        w.append(f)
    w.close()  # a good file passes
    writers.verify_video(path, 5)
    with pytest.raises(EncoderError, match="4 frames of 5|does not open"):
        with open(path, "r+b") as fp:  # cut it: a video without its last frames or its index
            fp.truncate(os.path.getsize(path) * 2 // 3)
        writers.verify_video(path, 5)
    open(path, "wb").close()
    with pytest.raises(EncoderError, match="does not open as a video"):
        writers.verify_video(path, 5)


def test_a_png_sequence_missing_a_file_is_an_error(tmp_path):
    w = writers.PngSequenceWriter(str(tmp_path))
    for f in _frames(3):
        w.append(f)
    w.close()
    os.unlink(tmp_path / "frame_000001.png")
    with pytest.raises(EncoderError, match="2 PNG files of 3"):
        w.close()
