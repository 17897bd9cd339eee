"""Cut a stream to a range of frames (``mocapctl trim``).

``start``/``end`` are frame indices like a Python slice: ``end`` is
exclusive, ``None`` is open, negative counts from the end of the take.
Times (seconds) select the frames with ``from <= index / rate < to``.
The frames kept are renumbered from 0 and their times shifted so the first
is 0. Memory: a non-negative range needs nothing; a negative ``end`` keeps a
delay line of ``-end`` frames (that latency); a negative ``start`` keeps the
last ``-start`` frames and emits them when the stream ends.
"""

from __future__ import annotations

import math
import re
from collections import deque

from mocapctl.filters.driver import Filter

_TIME = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(ms|s|min)?\s*$")
_UNIT = {None: 1.0, "s": 1.0, "ms": 1e-3, "min": 60.0}


def parse_time(text: str) -> float:
    """``"1.5"``, ``"1.5s"``, ``"500ms"``, ``"2min"`` -> seconds (not negative)."""
    m = _TIME.match(str(text))
    if not m:
        raise ValueError(f"{text!r} is not a time (examples: 1.5, 1.5s, 500ms, 2min)")
    seconds = float(m.group(1)) * _UNIT[m.group(2)]
    if not seconds < 1e12:  # inf from 1e309; more than 30,000 years is not a time in a take
        raise ValueError(f"{text!r} is out of range (at most 1e12 s)")
    return seconds


def time_to_frame(seconds: float, rate: float) -> int:
    """The first frame at or after ``seconds``."""
    return int(math.ceil(seconds * rate - 1e-9))


def check_range(start: int | None, end: int | None) -> None:
    if start is not None and end is not None and (start < 0) == (end < 0) and end <= start:
        raise ValueError(f"end {end} must come after start {start}")


def slice_count(count: int | None, start: int | None, end: int | None) -> int | None:
    if count is None:
        return None
    return len(range(count)[slice(start, end)])


class Trim(Filter):
    """Frames ``[start, end)`` of the stream (or of the times ``[t_from, t_to)``)."""

    def __init__(self, header, start: int | None = None, end: int | None = None,
                 t_from: float | None = None, t_to: float | None = None):
        super().__init__(header)
        if t_from is not None:
            start = time_to_frame(t_from, header.frame_rate)
        if t_to is not None:
            end = time_to_frame(t_to, header.frame_rate)
        check_range(start, end)
        self.start, self.end = start, end
        self.out_header = header.replace(frame_count=slice_count(header.frame_count, start, end))
        self.seen = 0
        self.t0 = None
        self.delay = deque()  # negative end: frames that may still turn out to be in the last -end
        self.tail = deque(maxlen=-start if start is not None and start < 0 else None)
        self.latency = -end if end is not None and end < 0 else 0
        self.notes: list[str] = []  # one line each, for stderr (a range past the end)

    def _out(self, frame):
        if self.t0 is None:
            self.t0 = frame["time"]
        frame["time"] = frame["time"] - self.t0
        return frame

    def push(self, frames):
        out = []
        start, end = self.start, self.end
        for frame in frames:
            i = self.seen
            self.seen += 1
            if start is not None and start < 0:
                self.tail.append((i, frame))  # decided when the stream ends
                continue
            if start is not None and i < start:
                continue
            if end is None:
                out.append(self._out(frame))
            elif end >= 0:
                if i < end:
                    out.append(self._out(frame))
            else:
                self.delay.append(frame)
                if len(self.delay) > -end:
                    out.append(self._out(self.delay.popleft()))
        return out

    def finish(self):
        if self.start is None or self.start >= 0:
            if self.start and self.seen <= self.start:
                rate = self.in_header.frame_rate
                self.notes.append(f"the range starts at frame {self.start} ({self.start / rate:g} s), "
                                  f"past the end of the take ({self.seen} frames, {self.seen / rate:g} s): "
                                  "the output has no frames")
            return []  # a negative end: what is still delayed is the part cut off
        total = self.seen
        lo, hi, _ = slice(self.start, self.end).indices(total)
        return [self._out(f) for i, f in self.tail if lo <= i < hi]

    def done(self) -> bool:
        """True when no further input frame can be kept (the reader may stop early)."""
        return self.end is not None and self.end >= 0 and self.seen >= self.end \
            and (self.start is None or self.start >= 0)
