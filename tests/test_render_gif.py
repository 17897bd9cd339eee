"""GIFs people paste into issues and chats: one palette for the clip, only what changed
stored per frame, and the same look as the PNG frames of the same render."""

from __future__ import annotations

import os

import numpy as np

from tests.support.cli import main_cli
from tests.support.paths import DATA


def _decoded_gif(path) -> np.ndarray:
    """Every frame as shown (composited), decoded by ffmpeg, not by the writer's own code."""
    import imageio_ffmpeg

    gen = imageio_ffmpeg.read_frames(str(path), pix_fmt="rgb24")
    meta = next(gen)
    w, h = meta["size"]
    return np.stack([np.frombuffer(b, np.uint8).reshape(h, w, 3) for b in gen])


def test_the_sample_walk_as_gif_is_small_and_looks_like_its_png_frames(tmp_path):
    import imageio.v3 as iio

    gif, folder = tmp_path / "walk.gif", tmp_path / "frames"
    assert main_cli("render", str(DATA / "walk.bvh"), "-o", str(gif), "-q").returncode == 0  # default size
    # the GIF's rate (25 fps at most) for the PNG frames too: the same frames picked
    assert main_cli("render", str(DATA / "walk.bvh"), "-o", f"{folder}/", "--fps", "25", "-q").returncode == 0
    pngs = np.stack([iio.imread(folder / n) for n in sorted(os.listdir(folder))])
    frames = _decoded_gif(gif)
    assert frames.shape == pngs.shape == (75, 360, 640, 3)
    size = gif.stat().st_size
    error = np.abs(frames.astype(np.int16) - pngs.astype(np.int16)).mean()
    assert size <= 1_200_000, f"{size} bytes (was 4.1 MB with a palette per frame)"
    assert error <= 2.5, f"mean absolute error {error:.2f} of 255 against the PNG frames"
    with open(gif, "rb") as fp:
        head = fp.read(13)
    assert head[:6] == b"GIF89a" and head[10] & 0x80, "one global colour table"
