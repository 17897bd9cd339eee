"""Filling gaps in marker trajectories: the one interpolation ``hal.ik`` and
``mocapctl gapfill`` share.

A gap is a run of frames in which a marker is missing (any coordinate NaN).
Between two seen frames it is filled by

* ``linear``: the straight line between the seen frames either side;
* ``cubic``: the cubic through the two seen frames before and the two after
  (exact for any polynomial motion up to degree 3, so for straight lines and
  constant acceleration); linear where a side has only one seen frame.

A gap at the take's first or last frame has seen frames on one side only.
``edges="hold"`` fills it with the nearest seen position (IK: every joint is
posed in every frame); ``edges="leave"`` leaves it missing (``gapfill``:
nothing is made up beyond what was seen). A marker never seen stays missing
either way, and so does a gap longer than ``max_gap`` frames.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

METHODS = ("cubic", "linear")
EDGES = ("hold", "leave")


@dataclass
class GapCounts:
    """What :func:`fill_gaps` did, in gaps (runs of missing frames of one marker)."""

    filled: int = 0  # gaps filled
    filled_frames: int = 0  # (frame, marker) positions filled
    too_long: int = 0  # gaps longer than max_gap (wherever they are), left missing
    at_edges: int = 0  # other gaps at the take's first or last frame left missing ("leave", or never seen)

    @property
    def left(self) -> int:
        return self.too_long + self.at_edges

    def add(self, other: "GapCounts") -> None:
        """Add ``other``'s counts to these."""
        for f in fields(GapCounts):
            setattr(self, f.name, getattr(self, f.name) + getattr(other, f.name))


def fill_gap(p: np.ndarray, miss: np.ndarray, s: int, e: int, method: str = "linear") -> np.ndarray:
    """Values ``(e - s, 3)`` for the missing frames ``s .. e-1`` of one marker's track
    ``p (N, 3)`` (``miss (N,)``: its missing frames), from the seen frames around them.

    A gap at the track's start (``s == 0``) or end (``e == N``) holds the one
    neighbour it has; the track must have a seen frame.
    """
    n = len(p)
    if s == 0 or e == n:
        return np.repeat(p[e if s == 0 else s - 1][None], e - s, axis=0)
    t = np.arange(s, e, dtype=np.float64)
    if method == "cubic" and s >= 2 and e + 1 < n and not miss[s - 2] and not miss[e + 1]:
        knots = np.array([s - 2, s - 1, e, e + 1], dtype=np.float64)
        vals = p[[s - 2, s - 1, e, e + 1]]
        out = np.zeros((len(t), 3))
        for a in range(4):  # Lagrange form of the cubic through the four knots
            w = np.ones_like(t)
            for b in range(4):
                if b != a:
                    w *= (t - knots[b]) / (knots[a] - knots[b])
            out += w[:, None] * vals[a]
        return out
    return line(p[s - 1], p[e], s, e, t)


def line(before: np.ndarray, after: np.ndarray, s: int, e: int, t: np.ndarray) -> np.ndarray:
    """Values ``(len(t), 3)`` at frames ``t`` of the gap ``s .. e-1`` on the straight line from
    ``before`` (frame ``s - 1``) to ``after`` (frame ``e``): take frame numbers, so that a part
    of the gap gives the values the whole gap gives there."""
    f = ((t - (s - 1)) / (e - (s - 1)))[:, None]
    return before + f * (after - before)


def fill_gaps(positions: np.ndarray, method: str = "linear", max_gap: int | None = None,
              edges: str = "hold", *, first: bool = True, last: bool = True,
              lo: int = 0, hi: int | None = None) -> tuple[np.ndarray, GapCounts]:
    """Fill the gaps of every marker of ``positions (F, M, 3)``: ``(filled copy, GapCounts)``.

    ``method``: ``"linear"`` or ``"cubic"``; ``max_gap``: longer gaps are left,
    counted too long, at the edges too (None: any length); ``edges``: ``"hold"``
    or ``"leave"`` the other gaps at the first and last frame.

    On a window of a longer take (``mocapctl.filters.driver.Windowed.process``):
    ``first``/``last`` tell whether the array starts at the take's first frame /
    ends at its last; where it does not, a gap reaching the array's end is cut by
    the window and left as too long. Only frames ``lo .. hi-1`` are returned, and
    only the gaps starting among them are counted. With more than ``max_gap + 2``
    frames of the take either side of ``lo .. hi`` (where the take has them), the
    windows give what the whole take gives, counts included.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}")
    if edges not in EDGES:
        raise ValueError(f"edges must be one of {EDGES}")
    p = np.asarray(positions, dtype=np.float64)
    n = len(p)
    hi = n if hi is None else hi
    out = p[lo:hi].copy()
    counts = GapCounts()
    miss = ~np.isfinite(p).all(axis=-1)  # (F, M)
    for m in np.flatnonzero(miss[lo:hi].any(axis=0)):
        col = miss[:, m]
        bounds = np.flatnonzero(np.diff(np.concatenate([[0], col.astype(np.int8), [0]])))
        for s, e in zip(bounds[::2], bounds[1::2]):  # the gaps: frames s .. e-1
            if e <= lo or s >= hi:
                continue
            counted = int(lo <= s < hi)
            cut = (s == 0 and not first) or (e == n and not last)
            if cut or (max_gap is not None and e - s > max_gap):
                counts.too_long += counted
                continue
            if (s == 0 or e == n) and (edges == "leave" or (s == 0 and e == n)):
                counts.at_edges += counted
                continue
            vals = fill_gap(p[:, m], col, s, e, method)
            a, b = max(s, lo), min(e, hi)
            out[a - lo:b - lo, m] = vals[a - s:b - s]
            counts.filled += counted
            counts.filled_frames += counted * int(e - s)
    return out, counts


# --------------------------------------------------------------------------- a take in blocks

class Sightings:
    """A first pass over a take read in consecutive blocks (``add`` each ``(n, M, 3)``): which
    markers are seen at all, and where each is first seen in each block. That is what
    :class:`BlockFill` needs to fill, block by block, a gap of any length crossing a
    block's end: the next sighting after it. Memory: a few numbers per marker and block."""

    def __init__(self):
        self.frames = 0
        self.seen = None  # (M,) bool
        self._first = []  # per block: ((M,) first frame seen, take numbering, -1: none; (M, 3) there)
        self._next = None

    def add(self, positions: np.ndarray) -> None:
        if not len(positions):
            return
        ok = np.isfinite(positions).all(axis=-1)  # (n, M)
        has = ok.any(axis=0)
        at = np.argmax(ok, axis=0)
        vals = positions[at, np.arange(positions.shape[1])]
        self._first.append((np.where(has, at + self.frames, -1), np.asarray(vals, dtype=np.float64)))
        self.seen = has if self.seen is None else self.seen | has
        self.frames += len(positions)

    def after(self, block: int) -> tuple[np.ndarray, np.ndarray]:
        """``((M,) frame, (M, 3) position)`` of each marker's first sighting after block
        ``block`` (frame ``self.frames``, position NaN: none)."""
        if self._next is None:  # worked out once, from the last block back
            m = len(self.seen)
            frame, vals = np.full(m, self.frames), np.full((m, 3), np.nan)
            self._next = [None] * len(self._first)
            for k in range(len(self._first) - 1, -1, -1):
                self._next[k] = (frame, vals)
                at, v = self._first[k]
                here = at >= 0
                frame, vals = np.where(here, at, frame), np.where(here[:, None], v, vals)
        return self._next[block]


class BlockFill:
    """:func:`fill_gaps` with ``linear`` and ``hold`` (what ``hal.ik`` fills with), on a take
    given in the consecutive blocks :class:`Sightings` saw (call once per block, in
    order): each block filled as the whole take would be, bit for bit, however long its
    gaps; ``counts`` as the whole take's once the last block is done."""

    def __init__(self, sightings: Sightings):
        self.sightings = sightings
        self.counts = GapCounts()
        self._block = 0
        self._base = 0  # take frame of the block's first row
        m = len(sightings.seen)
        self._last = np.full(m, -1)  # each marker's last sighting so far (-1: none)
        self._last_pos = np.full((m, 3), np.nan)

    def __call__(self, positions: np.ndarray) -> np.ndarray:
        p = np.asarray(positions, dtype=np.float64)
        n, total, base = len(p), self.sightings.frames, self._base
        if not n:
            return p.copy()
        out = p.copy()
        miss = ~np.isfinite(p).all(axis=-1)
        nxt, nxt_pos = self.sightings.after(self._block)
        for m in np.flatnonzero(miss.any(axis=0)):
            col = miss[:, m]
            bounds = np.flatnonzero(np.diff(np.concatenate([[0], col.astype(np.int8), [0]])))
            for s, e in zip(bounds[::2], bounds[1::2]):  # frames s .. e-1 of the block
                start = base + int(s) if s > 0 else int(self._last[m]) + 1  # the gap's, in the take
                end = base + int(e) if e < n else int(nxt[m])
                before = p[s - 1, m] if s > 0 else self._last_pos[m]
                after = p[e, m] if e < n else nxt_pos[m]
                counted = int(start >= base)
                if start == 0 and end == total:  # never seen
                    self.counts.at_edges += counted
                    continue
                if start == 0 or end == total:
                    out[s:e, m] = after if start == 0 else before
                else:
                    out[s:e, m] = line(before, after, start, end, np.arange(base + s, base + e, dtype=np.float64))
                self.counts.filled += counted
                self.counts.filled_frames += counted * (end - start)
        ok = ~miss
        has = ok.any(axis=0)
        last = n - 1 - np.argmax(ok[::-1], axis=0)
        self._last = np.where(has, base + last, self._last)
        self._last_pos = np.where(has[:, None], p[last, np.arange(p.shape[1])], self._last_pos)
        self._block += 1
        self._base += n
        return out
