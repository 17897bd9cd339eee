"""How much of the picture a rendered figure fills: measured on the frames render draws.

:func:`fill` renders a take through ``mocapctl.raster.job`` (its camera, its follow
logic, its frames) without shadows, and compares each frame with the ground the
renderer drew behind it: the rows and columns that differ are the figure's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Fill:
    heights: np.ndarray  # per frame drawn: the figure's rows / the frame's height (0: nothing drawn)
    touches: int  # frames whose figure reaches the picture's edge (cut off, perhaps)

    @property
    def median(self) -> float:
        return float(np.median(self.heights))


class _Sink:
    """What render_frames draws into: each frame measured as it is submitted."""

    def __init__(self, renderer, shape, every: int):
        self.renderer, self.shape, self.every = renderer, shape, every
        self.heights: list[float] = []
        self.touches = 0
        self.count = 0

    def buffer(self):
        return np.empty(self.shape, np.uint8)

    def submit(self, buf):
        self.count += 1
        if (self.count - 1) % self.every:
            return
        figure = np.abs(buf.astype(np.int16) - self.renderer.bg_out.astype(np.int16)).max(axis=2) > 0
        rows, cols = np.nonzero(figure.any(axis=1))[0], np.nonzero(figure.any(axis=0))[0]
        if not len(rows):
            self.heights.append(0.0)
            return
        self.heights.append((rows[-1] - rows[0] + 1) / self.shape[0])
        h, w = self.shape[:2]
        self.touches += bool(rows[0] == 0 or rows[-1] == h - 1 or cols[0] == 0 or cols[-1] == w - 1)


def fill(path: str, width: int = 1280, height: int = 720, camera: str = "auto", every: int = 1,
         fps: float | None = None) -> Fill:
    """The figure's share of the frame's height in every ``every``-th frame render draws of
    ``path`` at ``width`` x ``height`` with ``--camera camera`` and ``--fps fps`` (None: the
    take's rate)."""
    import formats
    from mocapctl.raster import job, takes
    from mocapctl.raster.renderer import Style

    opts = job.Options(width=width, height=height, camera=camera, style=Style(shadow_strength=0.0))
    with formats.open(path) as f:
        take = takes.from_file(f)
        renderer = job.renderer_for(take, opts)
        sink = _Sink(renderer, (height, width, 3), every)
        job.render_frames(take, renderer, opts, sink, fps or take.frame_rate)
    return Fill(np.array(sink.heights), sink.touches)
