"""Realtime pacing: the absolute schedule a ``realtime=true`` device keeps.

Frame ``i`` is due at ``t0 + i / rate``, ``t0`` being when frame 0 was asked
for. ``Device`` makes a :class:`Pacer` for each realtime capture (and keeps it
as ``device.pacer``, so ``mocapctl.capture.CaptureStats`` can measure each
frame's lateness against the same schedule). Before delivering frame ``i``
the capture loop asks ``overdue(i)``: a frame due more than one period ago
(the consumer held the capture up) is skipped and counted, not queued, so the
stream stays on the clock. Otherwise it ``wait``s until the frame is due.
"""

from __future__ import annotations

import time
from typing import Callable


class Pacer:
    """Frame ``i`` is due at ``t0 + i / rate`` on ``clock`` (an absolute schedule).

    Each due time is computed from the index, never by adding periods, so
    the lateness of one frame (a slow reader, a late wake-up) does not shift
    the frames after it and a long take does not drift.
    """

    def __init__(self, rate: float, clock: Callable[[], float] = time.monotonic):
        self.rate = float(rate)
        self.clock = clock
        self.t0: float | None = None

    def due(self, index: int) -> float:
        """When frame ``index`` is due on ``clock``; the first call fixes ``t0`` (now)."""
        if self.t0 is None:
            self.t0 = self.clock()
        return self.t0 + index / self.rate

    def wait(self, index: int, sleep: Callable[[float], bool]) -> float | None:
        """Sleep until frame ``index`` is due; its lateness in seconds, None if ``sleep`` says stop.

        ``sleep(seconds)`` returns True to stop early (as ``threading.Event.wait`` does).
        """
        due = self.due(index)
        delay = due - self.clock()
        if delay > 0 and sleep(delay):
            return None
        return max(0.0, self.clock() - due)

    def behind(self, index: int) -> float:
        """Seconds since frame ``index`` was due (negative: not yet due)."""
        due = self.due(index)
        return self.clock() - due

    def overdue(self, index: int) -> bool:
        """True when frame ``index`` was due more than one period ago: skip it, do not queue it."""
        return self.behind(index) > 1.0 / self.rate
