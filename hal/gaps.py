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
    f = ((t - (s - 1)) / (e - (s - 1)))[:, None]
    return p[s - 1] + f * (p[e] - p[s - 1])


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
