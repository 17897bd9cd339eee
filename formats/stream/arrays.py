"""Frames and arrays: turning a batch of frame records into numpy arrays and back.

A batch of frames (dicts, as :class:`formats.stream.codec.StreamReader` yields
them) becomes ``channels (F, C)`` and ``positions (F, M, 3)`` float64 arrays,
NaN for ``null``; a value that is not a number (or a position that is not
``null`` or three numbers) is a :class:`StreamError` naming the frame and its
line. :func:`put_frame_arrays` writes rows back into the frames (the writer
turns NaN rows into ``null``); :func:`frame_record` makes one record,
:func:`frame_records` and :func:`frames_of` the records of whole arrays or a take.
"""

from __future__ import annotations

from typing import Iterator

import numpy as np

from formats.model import Header, MarkerTake, Motion
from formats.stream.codec import StreamError


def _bad_value(frame: dict, name: str, what: str) -> StreamError:
    """A frame value the arrays cannot hold; the line is where a gapless stream has that frame."""
    index = frame.get("index")
    line = index + 2 if isinstance(index, int) and not isinstance(index, bool) else None
    return StreamError(f"frame {index}: {what}", name, line)


def positions_array(frames: list[dict], count: int, name: str = "<stream>"):
    """``(len(frames), count, 3)`` float64 from the frames' ``positions``; NaN for null.

    A position that is not null or three numbers raises :class:`StreamError`
    naming the frame (``name`` is the stream's, for the message).
    """
    out = np.full((len(frames), count, 3), np.nan)
    for i, f in enumerate(frames):
        pos = f.get("positions")
        if pos is None:
            continue
        try:
            out[i] = pos
        except (ValueError, TypeError):  # some markers are null (or the frame is malformed)
            if not isinstance(pos, list) or len(pos) != count:
                raise _bad_value(f, name, f"'positions' must be a list of {count} entries") from None
            for m, p in enumerate(pos):
                if p is None:
                    continue
                try:
                    out[i, m] = p
                except (ValueError, TypeError):
                    raise _bad_value(f, name, f"position {m} must be [x, y, z] numbers or null, "
                                              f"got {str(p)[:40]}") from None
    return out


def channels_array(frames: list[dict], count: int, name: str = "<stream>"):
    """``(len(frames), count)`` float64 from the frames' ``channels``; NaN for null.

    A channel value that is not a number or null raises :class:`StreamError`
    naming the frame (``name`` is the stream's, for the message).
    """
    try:
        return np.array([f["channels"] for f in frames], dtype=np.float64).reshape(len(frames), count)
    except (ValueError, TypeError, KeyError):
        out = np.full((len(frames), count), np.nan)
        for i, f in enumerate(frames):
            ch = f.get("channels") or ()
            if not isinstance(ch, (list, tuple)) or len(ch) > count:
                raise _bad_value(f, name, f"'channels' must be a list of {count} values") from None
            for c, v in enumerate(ch):
                if v is None:
                    continue
                try:
                    out[i, c] = v
                except (ValueError, TypeError):
                    raise _bad_value(f, name, f"channel {c} must be a number or null, "
                                              f"got {str(v)[:40]}") from None
        return out


def frame_arrays(header: Header, frames: list[dict], name: str = "<stream>"):
    """``(channels (F, C) or None, positions (F, M, 3) or None)`` of a batch (as its
    first frame has them)."""
    ch = pos = None
    if frames and frames[0].get("channels") is not None and header.skeleton is not None:
        ch = channels_array(frames, header.channel_count, name)
    if frames and frames[0].get("positions") is not None:
        pos = positions_array(frames, header.position_count or len(frames[0]["positions"]), name)
    return ch, pos


def put_frame_arrays(frames: list[dict], channels, positions) -> list[dict]:
    """The inverse of :func:`frame_arrays`: row n of each array (None: leave the key)
    into frame n; returns ``frames``."""
    for n, f in enumerate(frames):
        if channels is not None:
            f["channels"] = channels[n]
        if positions is not None:
            f["positions"] = positions[n]
    return frames


def frame_record(time: float, channels=None, positions=None, **extra) -> dict:
    """One frame record for :class:`~formats.stream.codec.StreamWriter`: ``time``, and
    ``channels``, ``positions`` and each ``extra`` key (``wall``, ``latency``) that is
    not None. Arrays as they are: the writer turns a NaN position row into ``null``."""
    record = {"time": time}
    if channels is not None:
        record["channels"] = channels
    if positions is not None:
        record["positions"] = positions
    for key, value in extra.items():  # a loop, not update(generator): this runs for every frame captured
        if value is not None:
            record[key] = value
    return record


def frame_records(rate: float, channels=None, positions=None, size: int = 256,
                  start: int = 0, times=None) -> Iterator[list[dict]]:
    """Records of whole arrays (``channels (F, C)`` and/or ``positions (F, M, 3)``), ``size``
    at a time, from frame ``start``; ``time`` is index / ``rate``, or ``times[i] - times[0]``
    (``times``: each frame's time as read, :attr:`formats.model.MarkerTake.times`)."""
    frames = len(channels) if channels is not None else len(positions)
    for lo in range(start, frames, max(1, size)):
        hi = min(frames, lo + size)
        yield [frame_record(i / rate if times is None else float(times[i] - times[0]),
                            None if channels is None else channels[i],
                            None if positions is None else positions[i]) for i in range(lo, hi)]


def frames_of(take: Motion | MarkerTake, size: int = 256, start: int = 0) -> Iterator[list[dict]]:
    """A whole take's frames as records (:func:`frame_records`): a Motion's ``channels``
    (and ``positions`` when it carries them), a MarkerTake's ``positions``."""
    channels = take.channels if isinstance(take, Motion) else None
    times = None if isinstance(take, Motion) or not len(take.positions) else take.times
    return frame_records(take.frame_rate, channels, take.positions, size, start, times)
