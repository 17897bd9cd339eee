"""How well a realtime capture kept time: what ``mocapctl capture --stats`` prints.

For every frame written, its *lateness* is how long after its scheduled time
(``t0 + index / rate``, the HAL's absolute schedule, ``hal.pacing.Pacer``) it
had been written and flushed, i.e. when it left. Reported: frames, frames
dropped (skipped by the device to stay on the clock), the mean, 99th
percentile and maximum lateness, and the lateness of the last frame (the
drift: a schedule that accumulated error would show it there).

Memory stays bounded however long the capture: lateness goes into a
histogram of 10 µs bins up to 1 s (the percentile is read from it; larger
values count in the last bin), with exact mean and maximum.
"""

from __future__ import annotations

import time

BIN = 1e-5  # seconds per histogram bin
BINS = 100_000  # up to 1 s


class PacingStats:
    """Frames written from ``device`` (a ``hal.device.Device``) and how late each left.

    Lateness is read against ``device.pacer`` (the ``hal.pacing.Pacer`` the
    device made for this capture, on the same ``clock``); a capture without
    ``realtime`` has none, and only frames and drops are counted.
    """

    def __init__(self, device, clock=time.monotonic):
        self.device = device
        self.clock = clock
        self.frames = 0
        self.total = 0.0
        self.max = 0.0
        self.last: float | None = None
        self.hist = None
        self.started = clock()

    def add(self, frame) -> None:
        """Call just after ``frame`` was written (and flushed)."""
        self.frames += 1
        pacer = self.device.pacer
        if pacer is None:
            return
        late = max(0.0, self.clock() - pacer.due(frame.index))
        if self.hist is None:
            from array import array

            self.hist = array("q", bytes(8 * BINS))
        self.hist[min(int(late / BIN), BINS - 1)] += 1
        self.total += late
        self.max = max(self.max, late)
        self.last = late

    def percentile(self, q: float) -> float:
        """Upper edge of the bin holding the ``q`` quantile (0..1) of the lateness."""
        if not self.hist:
            return 0.0
        want = q * sum(self.hist)
        seen = 0
        for i, n in enumerate(self.hist):
            seen += n
            if n and seen >= want:
                return min((i + 1) * BIN, self.max)
        return self.max

    def as_dict(self) -> dict:
        paced = self.device.pacer is not None and self.last is not None
        out = {"frames": self.frames, "dropped": self.device.frames_dropped,
               "seconds": self.clock() - self.started}
        if paced:
            out.update(mean=self.total / self.frames, p99=self.percentile(0.99), max=self.max,
                       drift=self.last)
        return out

    def report(self) -> str:
        d = self.as_dict()
        head = f"capture: {d['frames']} frames, {d['dropped']} dropped, {d['seconds']:.2f} s"
        if "mean" not in d:
            rate = d["frames"] / d["seconds"] if d["seconds"] > 0 else 0.0
            return f"{head} ({rate:.0f} frames/s; not paced: --realtime measures lateness)"
        ms = 1000.0
        return (f"{head}; lateness after write: mean {d['mean'] * ms:.3f} ms, "
                f"p99 {d['p99'] * ms:.3f} ms, max {d['max'] * ms:.3f} ms; "
                f"last frame (drift) {d['drift'] * ms:.3f} ms after its scheduled time")
