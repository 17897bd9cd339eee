"""What render looks at before it draws: a take's frames seen once, a chunk at a time.

Automatic framing, the thin links between rigid markers and a GIF's one palette
each look at the whole take (or at a stream's first second), not just at the
frame being drawn. A :class:`Survey` is fed the take's positions chunk by chunk
(as read; :meth:`Survey.turned` then turns what it found Y up, as drawn) and
keeps only what those three need: the bounds of every point, the frames
:func:`~formats._text.figure_size` samples, the frames
:func:`~mocapctl.raster.scene.rigid_links` samples and the frames a palette is
made of. So a file read a block at a time (BVH, C3D, TRC, AOA, CSV) is surveyed in a first
pass in flat memory, and gives the numbers a take held whole gives, bit for
bit (``tests/test_render_survey.py``).

:class:`UpGuess` does the same for :func:`~mocapctl.raster.takes.guess_up`
(a take that does not say its up axis), on the positions as read: in the same
pass, so the up axis costs no pass of its own.
"""

from __future__ import annotations

import copy
import warnings

import numpy as np

from mocapctl.raster.errors import RenderError

FIGURE_SAMPLE = 64  # frames figure_size looks at (formats._text.figure_size's default)
LINK_SAMPLE = 240  # frames rigid_links looks at, evenly spaced over the take
PALETTE_SAMPLES = 24  # frames a GIF's palette is made from, evenly spread
#: the farthest a point may be from the origin to be drawn (a billion km in mm): past it the
#: camera's arithmetic overflows, and it is a corrupt value, not a figure
MAX_COORDINATE = 1e15


def palette_picks(frames: int, count: int = PALETTE_SAMPLES) -> np.ndarray:
    """The indices of the frames a palette is made from: up to ``count``, evenly spread."""
    if frames < 1:
        return np.zeros(0, dtype=np.int64)
    return np.unique(np.linspace(0, frames - 1, min(count, frames)).round().astype(np.int64))


class Survey:
    """The whole-take numbers of ``frames`` frames fed in order by :meth:`add`.

    After the last chunk: :meth:`framing` (a :class:`~mocapctl.raster.renderer.Framing`),
    ``link_frames`` (the frames rigid links are found from), ``palette_frames``.
    """

    def __init__(self, frames: int, name: str = "the take"):
        self.frames = int(frames)
        self.name = name  # what messages call the take (its file)
        self.seen = 0
        self.lo = self.hi = None
        self.biggest = 0.0  # the largest |coordinate|: a single point's size
        self._size_step = max(1, self.frames // FIGURE_SAMPLE)
        self._link_step = max(1, self.frames // LINK_SAMPLE)
        self._picks = palette_picks(self.frames).tolist()  # in order
        self.size_frames: list[np.ndarray] = []
        self._links: list[np.ndarray] = []
        self._palette: list[np.ndarray] = []

    @classmethod
    def of(cls, chunks, frames: int, name: str = "the take") -> "Survey":
        survey = cls(frames, name)
        for c in chunks:
            survey.add(c)
        return survey

    def add(self, chunk) -> None:
        p = np.asarray(chunk, dtype=np.float64)
        if not len(p):
            return
        finite = np.isfinite(p).all(axis=2)
        pts = p[finite]
        if len(pts):
            a, b = pts.min(axis=0), pts.max(axis=0)
            self.lo = a if self.lo is None else np.minimum(self.lo, a)
            self.hi = b if self.hi is None else np.maximum(self.hi, b)
            self.biggest = max(self.biggest, float(np.abs(pts).max()))
        at = self.seen
        self.size_frames.extend(p[k].copy() for k in range(-at % self._size_step, len(p), self._size_step))
        self._links.extend(p[k].copy() for k in range(-at % self._link_step, len(p), self._link_step))
        self._palette.extend(p[k - at].copy() for k in self._picks if at <= k < at + len(p))
        self.seen += len(p)

    def turned(self, basis) -> "Survey":
        """The survey of the same frames turned by ``basis`` (a change of basis between axes:
        a signed permutation, ``takes.y_up_basis``; None: this one), the numbers a survey of
        the turned frames gives, bit for bit: so a first pass that finds the up axis surveys
        the frames as read. Bounds trade axes (a negated axis: lo and hi), samples turn."""
        if basis is None:
            return self
        out = copy.copy(self)
        if self.lo is not None:
            a, b = self.lo @ basis.T, self.hi @ basis.T
            out.lo, out.hi = np.minimum(a, b), np.maximum(a, b)
        out.size_frames = [f @ basis.T for f in self.size_frames]
        out._links = [f @ basis.T for f in self._links]
        out._palette = [f @ basis.T for f in self._palette]
        return out

    @property
    def link_frames(self) -> np.ndarray:
        return np.stack(self._links) if self._links else np.zeros((0, 0, 3))

    @property
    def palette_frames(self) -> list[np.ndarray]:
        return list(self._palette)

    def size(self) -> float:
        """:func:`formats._text.figure_size` of the take (of the very frames it samples)."""
        from formats._text import figure_size

        return figure_size(np.stack(self.size_frames), len(self.size_frames)) if self.size_frames else 0.0

    def height(self) -> float:
        """The figure's typical height: the median over the frames :meth:`size` looks at of
        each frame's extent along Y (up, as drawn); 0 when nothing is seen."""
        heights = [float(np.ptp(f[np.isfinite(f).all(axis=1), 1])) for f in self.size_frames
                   if np.isfinite(f).all(axis=1).any()]
        return float(np.median(heights)) if heights else 0.0

    def framing(self):
        from mocapctl.raster.renderer import Framing

        if self.lo is None:
            raise RenderError(f"{self.name}: the take has no finite positions to frame")
        if self.biggest > MAX_COORDINATE:
            raise RenderError(f"{self.name}: a point of the take lies {self.biggest:.3g} from the origin, "
                              f"beyond {MAX_COORDINATE:.0e}: too far to frame (a corrupt offset or value?)")
        scale = self.size()
        if not scale > 0:  # a single point: any size will do
            scale = max(self.biggest, 1.0)
        return Framing.of_bounds(self.lo, self.hi, scale, self.height())


class UpGuess:
    """What :func:`~mocapctl.raster.takes.guess_up` needs of a take, fed chunk by chunk:
    each frame's extent along x, y and z, and per axis the points above and below 0
    and the sums over the markers ``names`` call high (head, C7 ...) and low (heel, toe ...)."""

    def __init__(self, names=None, high_words=(), low_words=()):
        low = [n.lower() for n in names] if names else []
        self.high = [i for i, n in enumerate(low) if any(w in n for w in high_words)]
        self.low = [i for i, n in enumerate(low) if any(w in n for w in low_words)]
        self.extents: list[np.ndarray] = []
        self.below = np.zeros(3, dtype=np.int64)
        self.seen = np.zeros(3, dtype=np.int64)
        self.sums = np.zeros((2, 3))  # high, low
        self.counts = np.zeros((2, 3), dtype=np.int64)

    def add(self, chunk) -> None:
        p = np.asarray(chunk, dtype=np.float64)
        if not len(p):
            return
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # frames with every marker missing
            self.extents.append(np.nanmax(p, axis=1) - np.nanmin(p, axis=1))
        ok = np.isfinite(p)
        self.seen += ok.sum(axis=(0, 1))
        with np.errstate(invalid="ignore"):
            self.below += (ok & (p < 0)).sum(axis=(0, 1))
        for row, idx in enumerate((self.high, self.low)):
            if idx:
                q = p[:, idx]
                self.sums[row] += np.nansum(q, axis=(0, 1))
                self.counts[row] += np.isfinite(q).sum(axis=(0, 1))

    def axis(self) -> str:
        if not self.extents:
            return "y"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            extent = np.nanmedian(np.concatenate(self.extents), axis=0)
        if not np.isfinite(extent).any():
            return "y"
        k = int(np.nanargmax(extent))
        sign = None
        if self.high and self.low and self.counts[0, k] and self.counts[1, k]:
            a, b = self.sums[0, k] / self.counts[0, k], self.sums[1, k] / self.counts[1, k]
            if np.isfinite(a) and np.isfinite(b) and a != b:
                sign = 1.0 if a > b else -1.0
        if sign is None:  # the side of 0 more than half the points are on (labs put the floor at 0)
            sign = -1.0 if 2 * int(self.below[k]) > int(self.seen[k]) else 1.0
        return "xyz"[k] if sign > 0 else "-" + "xyz"[k]
