"""Fill short gaps in marker trajectories (``mocapctl gapfill``).

A gap is a run of frames in which a marker is missing (null). A gap of at
most ``max_gap`` frames with observed frames on both sides is filled:

* ``cubic``: the cubic through the two observed frames before and the two
  after the gap (exact for any polynomial motion up to degree 3, so for
  straight lines and constant acceleration); with only one observed frame
  on a side, linear;
* ``linear``: the straight line between the frames either side.

Gaps longer than ``max_gap`` and gaps at the very start or end of the take
(no frame on one side) are left missing and counted (``report``: a gap longer
than ``max_gap`` counts as too long wherever it is, so the stream, which
cannot see ahead whether a long gap reaches the end, counts as the whole take
does). The interpolation is ``hal.gaps.fill_gaps`` with ``edges="leave"`` (IK
uses it too, holding the edges instead).

Rigid fill (``clusters``): for each group of markers on one rigid body, a
marker missing in a frame where at least three others of its group are seen
is placed by the rigid transform (Kabsch: least-squares rotation and
translation) that takes those markers from the latest earlier frame in which
the whole group was seen to this frame (``formats.rotations.rigid_transform``).
This runs first, on any gap length;
the spline fill then treats rigid-filled positions as observed. Frames
before the group's first complete frame are not rigid-filled.

Automatic rigid fill (``rigid_auto``): no groups given; a missing marker is
placed from the markers whose distance to it has stayed constant so far in
the take (standard deviation below ``rigid_tol`` of the mean, over at least
``rigid_min_frames`` frames in which both were seen), when three or more of
them are seen, by Kabsch from the last frame in which the marker was seen.
Only earlier frames count, so it streams with no look-ahead, and it needs
some frames of the take before it fills anything. Two checks guard against
markers that only looked rigid (a subject standing still at the start): the
seen partners must fit the reference frame's shape (RMS residual at most
``rigid_tol`` of their distance to the marker), and the marker must not lie
far outside them (within 3 times their spread about their centroid).

Streaming: a frame leaves after the next ``max_gap + 3`` frames arrived (in
steps of at least 16 frames);
``max_gap + 3`` frames of history are kept for the spline's context.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formats.rotations import rigid_transform
from formats.stream.arrays import frame_arrays
from hal import gaps
from mocapctl.filters.driver import FilterError, Windowed


#: --rigid auto keeps statistics of every pair of markers (6 values per pair, ~50 MB at
#: 1,000 markers); beyond this it is refused with a clear error instead of asking for terabytes
MAX_AUTO_MARKERS = 1000
#: and works through a batch in blocks of frames whose (frames, m, m) arrays hold at most this many values
AUTO_BLOCK_VALUES = 1 << 21


@dataclass
class GapReport(gaps.GapCounts):
    """The spline/line counts of ``hal.gaps.GapCounts`` (``filled``, ``filled_frames``,
    ``too_long``, ``at_edges``, ``left``) and the marker-frames filled rigidly."""

    rigid_frames: int = 0


class GapFill(Windowed):
    """``mocapctl gapfill``: fill gaps up to ``max_gap`` frames (and rigidly, by cluster)."""

    def __init__(self, header, max_gap: int = 10, method: str = "cubic", clusters=(),
                 rigid_auto: bool = False, rigid_tol: float = 0.01, rigid_min_frames: int = 20):
        super().__init__(header)
        if method not in gaps.METHODS:
            raise ValueError(f"method must be one of {gaps.METHODS}")
        if header.markers is None and header.skeleton is None:
            raise FilterError("gapfill needs marker positions, and the header names no markers",
                              header.source or "<stream>")
        self.out_header = None  # written once the first frame shows there are positions
        self.max_gap, self.method = int(max_gap), method
        self.history = self.lookahead = self.max_gap + 3
        self.step = 16  # frames emitted per window at least: latency max_gap + 3 + 16
        self.count = header.position_count
        names = header.markers or header.skeleton.names
        self.clusters = [self._cluster(c, names) for c in clusters]
        self._ref = [None] * len(self.clusters)  # latest complete positions of each cluster
        self.rigid_auto, self.rigid_tol, self.rigid_min_frames = rigid_auto, float(rigid_tol), int(rigid_min_frames)
        m = self.count
        if rigid_auto:  # every pair of markers: memory grows as m², so m is bounded
            if m > MAX_AUTO_MARKERS:
                raise FilterError(f"--rigid auto compares every pair of markers, so it takes at most "
                                  f"{MAX_AUTO_MARKERS} markers; this take has {m} (name rigid "
                                  "clusters instead)", header.source or "<stream>")
            self._pair_n = np.zeros((m, m))  # frames both seen, and sums of their distance
            self._pair_s1 = np.zeros((m, m))
            self._pair_s2 = np.zeros((m, m))
            self._last_row = np.full((m, m, 3), np.nan)  # the frame in which marker m was last seen
        self.report = GapReport()

    @staticmethod
    def _cluster(spec, names) -> np.ndarray:
        idx = []
        for name in spec:
            if isinstance(name, (int, np.integer)):
                idx.append(int(name))
            elif name in names:
                idx.append(names.index(name))
            else:
                raise ValueError(f"no marker named {name!r} (markers: {', '.join(names[:8])}"
                                 f"{' ...' if len(names) > 8 else ''})")
        if len(set(idx)) < 4:
            raise ValueError("a rigid cluster needs at least four markers (one to fill from three)")
        return np.array(sorted(set(idx)))

    def push(self, frames):
        if frames and self.out_header is None:
            if frames[0].get("positions") is None:
                what = "joint angles" if frames[0].get("channels") is not None else "no data"
                raise FilterError(f"gapfill fills missing positions, and this {self.in_header.kind} take "
                                  f"has {what} but no positions (run `mocapctl fk` first)",
                                  self.in_header.source or "<stream>")
            self.out_header = self.in_header
        return super().push(frames)

    def finish(self):
        self.out_header = self.out_header or self.in_header
        return super().finish()

    def encode(self, frames):
        _, pos = frame_arrays(self.in_header, frames)
        if pos is None:
            raise FilterError("gapfill needs 'positions' in every frame (run `mocapctl fk` first)",
                              self.in_header.source or "<stream>")
        return self.encode_array(pos), None

    def encode_array(self, pos):
        for c, idx in enumerate(self.clusters):
            self._rigid(pos, c, idx)
        if self.rigid_auto:
            self._rigid_auto(pos)
        return pos.reshape(len(pos), -1)

    def _rigid_auto(self, pos):
        """:meth:`_rigid_auto_block` over blocks of frames small enough that its
        (frames, markers, markers) arrays stay under :data:`AUTO_BLOCK_VALUES` values."""
        step = max(1, AUTO_BLOCK_VALUES // max(1, self.count * self.count))
        for s in range(0, len(pos), step):
            self._rigid_auto_block(pos[s:s + step])

    def _rigid_auto_block(self, pos):
        """Fill a marker from the markers whose distance to it has stayed constant
        (std below ``rigid_tol`` of the mean, over at least ``rigid_min_frames``
        frames both were seen in, counting every earlier frame of the take), by
        Kabsch from the last frame it was seen in. Frame by frame in effect
        (cumulative sums), so the result does not depend on the batching."""
        obs = pos.copy()
        seen = np.isfinite(obs).all(axis=-1)  # (F, M)
        f, m = seen.shape
        d = np.linalg.norm(obs[:, :, None] - obs[:, None], axis=-1)  # (F, M, M), NaN unless both seen
        ok = np.isfinite(d)
        d0 = np.where(ok, d, 0.0)
        # statistics of the frames *before* each frame: state + cumulative sums shifted by one
        zero = np.zeros((1, m, m))
        c_n = np.concatenate([zero, np.cumsum(ok, axis=0)[:-1]]) + self._pair_n
        c_1 = np.concatenate([zero, np.cumsum(d0, axis=0)[:-1]]) + self._pair_s1
        c_2 = np.concatenate([zero, np.cumsum(d0 * d0, axis=0)[:-1]]) + self._pair_s2
        idx = np.where(seen, np.arange(f)[:, None], -1)
        last = np.concatenate([np.full((1, m), -1), np.maximum.accumulate(idx, axis=0)[:-1]])  # before n
        todo = np.argwhere(~seen & (seen.sum(axis=1) >= 3)[:, None])
        for n, k in todo:
            cnt = c_n[n, k]
            with np.errstate(invalid="ignore", divide="ignore"):
                mean = c_1[n, k] / cnt
                std = np.sqrt(np.maximum(c_2[n, k] / cnt - mean * mean, 0.0))
            rigid = (cnt >= self.rigid_min_frames) & (std <= self.rigid_tol * mean)
            rigid[k] = False
            ref = obs[last[n, k]] if last[n, k] >= 0 else self._last_row[k]
            part = rigid & seen[n] & np.isfinite(ref).all(axis=-1)
            if part.sum() < 3 or not np.isfinite(ref[k]).all():
                continue
            r, t, sv = rigid_transform(ref[part], obs[n, part])
            if sv[1] < 1e-9 * max(sv[0], 1e-300):
                continue
            # not far outside the partners (a small turn error, a large displacement)
            c = ref[part].mean(axis=0)
            spread = np.sqrt(np.mean(np.sum((ref[part] - c) ** 2, axis=-1)))
            if np.linalg.norm(ref[k] - c) > 3.0 * spread:
                continue
            # the partners must still be in the reference frame's shape (nothing bent since)
            resid = np.sqrt(np.mean(np.sum((ref[part] @ r.T + t - obs[n, part]) ** 2, axis=-1)))
            if resid > self.rigid_tol * np.mean(np.linalg.norm(ref[part] - ref[k], axis=-1)):
                continue
            pos[n, k] = r @ ref[k] + t
            self.report.rigid_frames += 1
        self._pair_n += ok.sum(axis=0)
        self._pair_s1 += d0.sum(axis=0)
        self._pair_s2 += (d0 * d0).sum(axis=0)
        lastseen = idx.max(axis=0)
        for k in np.flatnonzero(lastseen >= 0):
            self._last_row[k] = obs[lastseen[k]]

    def _rigid(self, pos, c, idx):
        sub = pos[:, idx]  # (F, K, 3)
        seen = np.isfinite(sub).all(axis=-1)
        for n in range(len(pos)):
            row = seen[n]
            if row.all():
                self._ref[c] = sub[n].copy()
                continue
            ref = self._ref[c]
            if ref is None or row.sum() < 3:
                continue
            r, t, sv = rigid_transform(ref[row], sub[n, row])
            if sv[1] < 1e-9 * max(sv[0], 1e-300):  # the seen markers are collinear
                continue
            fill = ref[~row] @ r.T + t
            pos[n, idx[~row]] = fill
            self.report.rigid_frames += int((~row).sum())

    def process(self, feat, first, last, lo, hi):
        p = feat.reshape(len(feat), self.count, 3)
        out, counts = gaps.fill_gaps(p, self.method, self.max_gap, edges="leave",
                                     first=first, last=last, lo=lo, hi=hi)
        self.report.add(counts)
        return out

    def decode(self, frames, rows, aux):
        for f, r in zip(frames, rows):
            f["positions"] = r
        return frames


def fill_gaps(positions: np.ndarray, max_gap: int = 10, method: str = "cubic", clusters=(),
              rigid_auto: bool = False, rigid_tol: float = 0.01):
    """Whole-take gap fill of ``(F, M, 3)`` positions: ``(filled copy, GapReport)``."""
    from formats.stream import Header

    pos = np.array(positions, dtype=np.float64)
    m = pos.shape[1]
    head = Header(kind="optical", frame_rate=1.0, markers=[f"m{i}" for i in range(m)])
    filt = GapFill(head, max_gap, method, [[int(i) for i in c] for c in clusters], rigid_auto, rigid_tol)
    if len(pos) == 0:
        return pos, filt.report
    feat = filt.encode_array(pos)
    rows = filt.process(feat, True, True, 0, len(pos))
    return rows.reshape(pos.shape), filt.report
