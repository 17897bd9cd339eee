"""Resample a stream to another frame rate, any ratio (``mocapctl resample``).

Output frame k is at time ``k / fps``, i.e. at input position
``u = k * rate_in / fps`` (input frame i is at ``i / rate_in``; a frame's own
``time`` is not used, so jittery live timestamps do not bend the grid).
Between input frames ``i = floor(u)`` and ``i + 1``:

* position channels and world positions are interpolated linearly (a marker
  missing in either neighbour is missing in the output);
* a joint's three rotation channels are turned into quaternions and
  interpolated by slerp, then written back as Euler angles in the joint's own
  channel order, on the branch nearest the nearer input frame, and shifted
  by whole turns to be continuous with the previous output frame;
* where ``u`` falls on an input frame the input values are copied exactly.

Only the last input frame is kept between batches: memory is bounded and the
latency is one input frame. The stream ends at the last output time that
does not pass the last input frame.
"""

from __future__ import annotations

import math

import numpy as np

from formats.model import MarkerTake, Motion
from formats.rotations import euler_to_quat, nearest_euler, slerp, unwrap_degrees
from formats.stream.arrays import frame_arrays
from mocapctl.filters.driver import Filter, FilterError
from mocapctl.filters.layout import ChannelLayout

_SNAP = 1e-9  # input positions this close to a whole frame are that frame
MAX_RATIO = 1000  # output frames per input frame, at most (a batch's output is held in memory)


def input_position(k: np.ndarray, rate_in: float, fps: float) -> np.ndarray:
    """Input-frame positions of output frames ``k`` (snapped to whole frames)."""
    u = np.asarray(k, dtype=np.float64) * rate_in / fps
    r = np.round(u)
    return np.where(np.abs(u - r) < _SNAP * np.maximum(1.0, r), r, u)


def output_count(frames_in: int, rate_in: float, fps: float) -> int:
    """How many output frames ``frames_in`` input frames give."""
    if frames_in <= 0:
        return 0
    guess = int(math.floor((frames_in - 1) * fps / rate_in))
    ks = np.arange(max(0, guess - 2), guess + 3)
    return int(ks[input_position(ks, rate_in, fps) <= frames_in - 1].max()) + 1


def check_fps(fps: float) -> float:
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise ValueError(f"frame rate must be a positive number, got {fps!r}")
    return float(fps)


class ArrayResampler:
    """The interpolation on arrays, carried across batches (one frame of state)."""

    def __init__(self, skeleton, rate_in: float, fps: float):
        self.rate_in, self.fps = float(rate_in), check_fps(fps)
        if self.fps > MAX_RATIO * self.rate_in:
            raise ValueError(f"{self.fps:g} fps is more than {MAX_RATIO} times the input's {self.rate_in:g} fps")
        self.layout = ChannelLayout.of(skeleton) if skeleton is not None else None
        self.k = 0  # next output frame
        self.base = 0  # take index of the first row of the next block (the kept frame)
        self.prev_ch = self.prev_pos = None  # the last input frame, kept
        self.prev_out = None  # last output rotation angles, per group (continuity)
        self.prev_other = None

    def push(self, ch: np.ndarray | None, pos: np.ndarray | None):
        """Input rows -> (output frame numbers, channels or None, positions or None)."""
        if self.prev_ch is not None and ch is not None:
            ch = np.concatenate([self.prev_ch, ch])
        if self.prev_pos is not None and pos is not None:
            pos = np.concatenate([self.prev_pos, pos])
        n = (ch if ch is not None else pos).shape[0]
        last = self.base + n - 1
        guess = int(math.floor(last * self.fps / self.rate_in)) + 2
        ks = np.arange(self.k, max(self.k, guess + 1))
        u = input_position(ks, self.rate_in, self.fps)
        keep = u <= last
        ks, u = ks[keep], u[keep]
        fl = np.floor(u)
        f = u - fl
        i = fl.astype(np.int64) - self.base
        j = np.minimum(i + 1, n - 1)
        exact = f == 0.0
        out_ch = None if ch is None else self._channels(ch, i, j, f, exact)
        out_pos = None if pos is None else _lerp(pos, i, j, f, exact)
        if len(ks):
            self.k = int(ks[-1]) + 1
        self.base = last
        self.prev_ch = None if ch is None else ch[-1:].copy()
        self.prev_pos = None if pos is None else pos[-1:].copy()
        return ks, out_ch, out_pos

    def _channels(self, ch, i, j, f, exact):
        lay = self.layout
        out = _lerp(ch, i, j, f, exact)
        if self.prev_out is None:
            self.prev_out = [None] * len(lay.rot_groups)
        for g, (order, cols) in enumerate(lay.rot_groups):
            e_i, e_j = ch[i][:, cols], ch[j][:, cols]  # (K, G, 3)
            used = np.unique(np.concatenate([i, j]))  # each input frame converted once
            q_all = np.empty((len(ch), len(cols), 4))
            q_all[used] = euler_to_quat(ch[used][:, cols], order)
            q = slerp(q_all[i], q_all[j], f[:, None])
            ref = np.where((f < 0.5)[:, None, None], e_i, e_j)
            ang = np.where(exact[:, None, None], e_i, nearest_euler(q, order, ref))
            ang = unwrap_degrees(ang, self.prev_out[g])
            if len(ang):
                self.prev_out[g] = ang[-1]
            out[:, cols] = ang
        if len(lay.other_rot_cols):
            a, b = ch[i][:, lay.other_rot_cols], ch[j][:, lay.other_rot_cols]
            d = (b - a + 180.0) % 360.0 - 180.0
            ang = np.where(exact[:, None], a, a + f[:, None] * d)
            ang = unwrap_degrees(ang, self.prev_other)
            if len(ang):
                self.prev_other = ang[-1]
            out[:, lay.other_rot_cols] = ang
        return out


def _lerp(x, i, j, f, exact):
    a, b = x[i], x[j]
    ff = f.reshape((-1,) + (1,) * (x.ndim - 1))
    return np.where(exact.reshape(ff.shape), a, a + ff * (b - a))


class Resample(Filter):
    """``mocapctl resample``: the stream at ``fps`` frames per second."""

    latency = 1

    def __init__(self, header, fps: float):
        super().__init__(header)
        fps = check_fps(fps)
        if header.skeleton is None and header.markers is None:
            raise FilterError("resample needs a skeleton or marker names in the header", header.source or "<stream>")
        self.core = ArrayResampler(header.skeleton, header.frame_rate, fps)
        count = header.frame_count
        self.out_header = header.replace(
            frame_rate=fps, frame_count=None if count is None else output_count(count, header.frame_rate, fps))

    def push(self, frames):
        if not frames:
            return []
        ch, pos = frame_arrays(self.in_header, frames)
        ks, out_ch, out_pos = self.core.push(ch, pos)
        out = []
        fps = self.core.fps
        for n, k in enumerate(ks):
            rec = {"time": float(k) / fps}
            if out_ch is not None:
                rec["channels"] = out_ch[n]
            if out_pos is not None:
                rec["positions"] = out_pos[n]
            out.append(rec)
        return out


def resample_motion(motion: Motion, fps: float, core: ArrayResampler | None = None) -> Motion:
    """The whole motion at ``fps`` frames per second (the same maths as the stream filter).
    ``core``: the :class:`ArrayResampler` of a take given in consecutive blocks (``motion``
    one of them), carried from block to block: the blocks give what the whole take gives."""
    core = core or ArrayResampler(motion.skeleton, motion.frame_rate, fps)
    if motion.frame_count == 0:
        return Motion(motion.skeleton, motion.channels.copy(), 1.0 / core.fps, motion.units, dict(motion.metadata))
    ch = np.concatenate([core.push(block, None)[1] for block in _blocks(motion.channels)])
    return Motion(motion.skeleton, ch, 1.0 / core.fps, motion.units, dict(motion.metadata))


def _blocks(x, size: int = 4096):
    """Row blocks of ``x``: the same interpolation, smaller temporaries (faster than one go)."""
    x = np.asarray(x, dtype=np.float64)
    return [x[s:s + size] for s in range(0, len(x), size)]


def resample_markers(take: MarkerTake, fps: float, core: ArrayResampler | None = None) -> MarkerTake:
    """The whole marker take at ``fps`` frames per second (linear; gaps stay gaps); ``core``:
    as :func:`resample_motion`'s."""
    core = core or ArrayResampler(None, take.frame_rate, fps)
    pos = np.asarray(take.positions, dtype=np.float64)
    if take.frame_count:
        pos = np.concatenate([core.push(None, block)[2] for block in _blocks(pos)])
    return MarkerTake(pos, core.fps, take.names, take.units, dict(take.metadata))
