"""Zero-phase low-pass Butterworth smoothing of a stream (``mocapctl smooth``).

What is filtered:

* world positions (markers, or joints after ``fk``) and position channels,
  coordinate by coordinate;
* a joint's three rotation channels as a unit quaternion: the quaternions of
  consecutive frames are put in the same hemisphere, their four components
  filtered, re-normalised, and written back as Euler angles in the joint's
  own order, on the branch and turn nearest the input frame's angles. So a
  channel that wraps from 179 to -179 degrees is no step to the filter, and
  gimbal-lock flips of the Euler triple are none either;
* one or two rotation channels of a joint: the angles, unwrapped.

Missing values (NaN / null) split a coordinate into segments, each filtered
on its own like a whole take: gaps stay gaps. (Fill them first with
``gapfill`` if the filter should run across.)

Streaming: output frame n needs input up to n + overlap, where the overlap
is the number of samples after which the filter's impulse response has
decayed below 1e-7 of its mass (``butterworth.settle_length``). Frames are
processed in windows of ``step`` output frames with ``overlap`` frames of
context on each side; at a window cut the passes start from the state of a
constant signal, whose error has decayed below the tolerance by the time it
reaches an output frame. At the take's ends and at gaps, an odd reflection
of ``overlap`` frames (fewer for a shorter segment), as
``scipy.signal.sosfiltfilt(sos, x, padlen=overlap)`` does: longer than
scipy's default pad, so the start-up transient dies out inside the padding. Latency: up to ``step + overlap`` frames.
"""

from __future__ import annotations

import numpy as np

from formats.rotations import euler_to_quat, nearest_euler, nearest_turn, unwrap_degrees, unwrap_quat
from mocapctl.filters import butterworth
from formats.stream.arrays import frame_arrays, put_frame_arrays
from mocapctl.filters.driver import FilterError, Windowed
from mocapctl.filters.layout import ChannelLayout

DEFAULT_ORDER = 4
DEFAULT_STEP = 256


def design(cutoff: float, rate: float, order: int = DEFAULT_ORDER):
    """``(sos, overlap)`` for a cutoff in Hz at a frame rate."""
    sos = butterworth.butter_sos(order, cutoff, rate)
    return sos, butterworth.settle_length(sos)


def filtfilt(sos: np.ndarray, x: np.ndarray, padlen: int | None = None,
             left_cut: bool = False, right_cut: bool = False) -> np.ndarray:
    """Zero-phase filter the columns of ``x (N, C)`` (numba kernel), NaN segments apart.

    ``padlen`` defaults to scipy's; the filters use the settle length."""
    from mocapctl.filters.kernels import filtfilt_columns

    x = np.ascontiguousarray(x, dtype=np.float64)
    out = np.empty_like(x)
    if x.size:
        pad = butterworth.default_padlen(sos) if padlen is None else int(padlen)
        filtfilt_columns(sos, butterworth.sos_zi(sos), x, pad, left_cut, right_cut, out)
    return out


class Smooth(Windowed):
    """``mocapctl smooth``: zero-phase Butterworth low-pass over windows with overlap."""

    def __init__(self, header, cutoff: float, order: int = DEFAULT_ORDER, step: int = DEFAULT_STEP):
        super().__init__(header)
        self.sos, overlap = design(cutoff, header.frame_rate, order)
        self.history = self.lookahead = self.padlen = overlap
        self.step = max(1, int(step))
        if header.skeleton is None and header.markers is None:
            raise FilterError("smooth needs a skeleton or marker names in the header", header.source or "<stream>")
        self.layout = ChannelLayout.of(header.skeleton) if header.skeleton is not None else None
        self._prev_q = None  # last quaternions, for hemisphere continuity across batches
        self._prev_other = None
        self._has = None  # (channels?, positions?) of the first frame

    # features: [position channels | quaternions | other rotations (unwrapped) | positions]
    def encode(self, frames):
        ch, pos = frame_arrays(self.in_header, frames)
        if self._has is None:
            self._has = (ch is not None, pos is not None)
        cols = []
        if ch is not None:
            lay = self.layout
            cols.append(ch[:, lay.position_cols])
            if lay.rot_groups:
                q = np.concatenate([euler_to_quat(ch[:, c], o) for o, c in lay.rot_groups], axis=1)
                q = unwrap_quat(q, self._prev_q)
                self._prev_q = q[-1]
                cols.append(q.reshape(len(q), -1))
            if len(lay.other_rot_cols):
                a = unwrap_degrees(ch[:, lay.other_rot_cols], self._prev_other)
                self._prev_other = a[-1]
                cols.append(a)
        if pos is not None:
            cols.append(pos.reshape(len(pos), -1))
        return np.concatenate(cols, axis=1), ch

    def process(self, feat, first, last, lo, hi):
        return filtfilt(self.sos, feat, self.padlen, left_cut=not first, right_cut=not last)[lo:hi]

    def decode(self, frames, rows, ch):
        k = 0
        out_ch = None
        if ch is not None:
            lay = self.layout
            out_ch = ch.copy()
            p = len(lay.position_cols)
            out_ch[:, lay.position_cols] = rows[:, :p]
            k = p
            for order, cols in lay.rot_groups:
                g = len(cols)
                q = rows[:, k:k + 4 * g].reshape(len(rows), g, 4)
                k += 4 * g
                ang = nearest_euler(q, order, ch[:, cols])
                out_ch[:, cols] = np.where(np.isfinite(ang), ang, ch[:, cols])
            o = len(lay.other_rot_cols)
            if o:
                out_ch[:, lay.other_rot_cols] = nearest_turn(rows[:, k:k + o], ch[:, lay.other_rot_cols])
                k += o
        pos = rows[:, k:].reshape(len(rows), -1, 3) if self._has[1] else None
        return put_frame_arrays(frames, out_ch, pos)


def smooth_array(x: np.ndarray, cutoff: float, rate: float, order: int = DEFAULT_ORDER) -> np.ndarray:
    """One-shot zero-phase filter of a whole array ``(N, ...)`` along frames (NaN segments apart)."""
    sos, overlap = design(cutoff, rate, order)
    x = np.asarray(x, dtype=np.float64)
    return filtfilt(sos, x.reshape(len(x), -1), overlap).reshape(x.shape)
