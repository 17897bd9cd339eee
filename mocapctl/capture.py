"""``mocapctl capture``: a device's frames as a stream, and how well it kept time (``--stats``).

:func:`capture` opens the device (``hal.open``), writes its stream with the one
pump (``hal.pump.pump``) into ``formats.stream.StreamWriter`` on stdout or a
file (``mocapctl.files``), under the one signal policy (``mocapctl.signals``:
a signal stops the device, the stream ends ``interrupted``, exit 130/143), and
says on stderr what a live device's source dropped.

``--stats`` (:class:`CaptureStats`): for every frame written, its *lateness*
is how long after its scheduled time (``t0 + index / rate``, the HAL's
absolute schedule, ``hal.pacing.Pacer``) it had been written and flushed,
i.e. when it left. Reported: frames, frames dropped (skipped by the device to
stay on the clock), the mean, 99th percentile and maximum lateness, and the
lateness of the last frame (the drift: a schedule that accumulated error would
show it there).

A live device (a network one: ``tcp://``, ``ws://``, ``vmc://``) is paced by
its source, so lateness means nothing there; instead it reports each frame's
*latency*, receive time - send time, where the source says when it sent
(``t_wall`` of a served stream; p50, p99, max), and the *jitter*: the mean
absolute change, from one frame to the next, of the transit time (receive
time - the frame's source time), as RFC 3550 defines it before smoothing.
The source's clock may be any clock (VMC's ``/VMC/Ext/T``): its offset cancels.

Memory stays bounded however long the capture: lateness and latency go into
histograms of 10 µs bins up to 1 s (percentiles are read from them; larger
values count in the last bin), with exact mean and maximum.
"""

from __future__ import annotations

import time

BIN = 1e-5  # seconds per histogram bin
BINS = 100_000  # up to 1 s


class Histogram:
    """Seconds in 10 µs bins up to 1 s, with the exact count, mean and maximum."""

    def __init__(self):
        self.bins = None
        self.count = 0
        self.total = 0.0
        self.max = 0.0
        self.last: float | None = None

    def add(self, value: float) -> None:
        if self.bins is None:
            from array import array

            self.bins = array("q", bytes(8 * BINS))
        # compared before int(): 1e308 / BIN is inf, which int() refuses (OverflowError)
        self.bins[BINS - 1 if not value < BINS * BIN else max(int(value / BIN), 0)] += 1
        self.count += 1
        self.total += value
        self.max = max(self.max, value)
        self.last = value

    @property
    def mean(self) -> float:
        return self.total / self.count if self.count else 0.0

    def percentile(self, q: float) -> float:
        """Upper edge of the bin holding the ``q`` quantile (0..1), at most the maximum."""
        if not self.count:
            return 0.0
        want = q * self.count
        seen = 0
        for i, n in enumerate(self.bins):
            seen += n
            if n and seen >= want:
                return min((i + 1) * BIN, self.max)
        return self.max


class CaptureStats:
    """Frames written from ``device`` (a ``hal.device.Device``) and how late each left.

    Lateness is read against ``device.pacer`` (the ``hal.pacing.Pacer`` the
    device made for this capture, on the same ``clock``); a capture without
    ``realtime`` has none, and only frames and drops are counted.
    """

    def __init__(self, device, clock=time.monotonic):
        self.device = device
        self.clock = clock
        self.frames = 0
        self.late = Histogram()  # realtime: how late each frame left
        self.live = not device.realtime_capable
        self.latency = Histogram()  # live: receive - send
        self.jitter = Histogram()  # live: |change of transit| between consecutive frames
        self._transit: tuple[float, float] | None = None  # (source time, transit) of the last frame
        self.started = clock()

    def add(self, record: dict) -> None:
        """Call just after ``record`` (a frame's, ``hal.pump.record``: its ``index`` the
        device's) was written (and flushed)."""
        self.frames += 1
        if self.live:
            self._add_live(record)
            return
        pacer = self.device.pacer
        if pacer is None:
            return
        self.late.add(max(0.0, self.clock() - pacer.due(record["index"])))

    def _add_live(self, record: dict) -> None:
        latency, wall, t = record.get("latency"), record.get("wall"), record["time"]
        if latency is not None:
            self.latency.add(max(0.0, latency))
        if wall is None:
            return
        transit = wall - t
        last = self._transit
        if last is not None and t > last[0]:  # a source that starts again restarts it
            self.jitter.add(abs(transit - last[1]))
        self._transit = (t, transit)

    def as_dict(self) -> dict:
        out = {"frames": self.frames, "dropped": self.device.frames_dropped,
               "seconds": self.clock() - self.started}
        if self.live:
            if self.latency.count:
                out.update(latency_p50=self.latency.percentile(0.5),
                           latency_p99=self.latency.percentile(0.99), latency_max=self.latency.max)
            if self.jitter.count:
                out["jitter"] = self.jitter.mean
        elif self.device.pacer is not None and self.late.count:
            out.update(mean=self.late.mean, p99=self.late.percentile(0.99), max=self.late.max,
                       drift=self.late.last)
        return out

    def report(self) -> str:
        d = self.as_dict()
        head = f"capture: {d['frames']} frames, {d['dropped']} dropped, {d['seconds']:.2f} s"
        ms = 1000.0
        if self.live:
            parts = [head]
            if "latency_p50" in d:
                parts.append(f"latency (receive - send): p50 {d['latency_p50'] * ms:.3f} ms, "
                             f"p99 {d['latency_p99'] * ms:.3f} ms, max {d['latency_max'] * ms:.3f} ms")
            else:
                parts.append("latency: the source does not say when it sent")
            if "jitter" in d:
                parts.append(f"jitter {d['jitter'] * ms:.3f} ms")
            return "; ".join(parts)
        if "mean" not in d:
            rate = d["frames"] / d["seconds"] if d["seconds"] > 0 else 0.0
            return f"{head} ({rate:.0f} frames/s; not paced: --realtime measures lateness)"
        return (f"{head}; lateness after write: mean {d['mean'] * ms:.3f} ms, "
                f"p99 {d['p99'] * ms:.3f} ms, max {d['max'] * ms:.3f} ms; "
                f"last frame (drift) {d['drift'] * ms:.3f} ms after its scheduled time")


def dropped_line(uri: str, dropped: int, note: str | None = None) -> str:
    """The one line ``capture`` prints when its live device's source dropped frames for it
    (a ``tcp://`` or ``ws://`` server under ``latest``: this reader was slower than the
    source), or the device dropped what it says in ``note`` (``Device.dropped_note``); the end
    record's ``dropped`` has the same count."""
    if note is not None:
        return f"capture: {uri}: {note} ({dropped} in the end record's \"dropped\")"
    return (f"capture: {uri}: the source dropped {dropped} frame{'s' if dropped != 1 else ''} for "
            "this reader, which read slower than it sent (\"dropped\" in the end record)")


class _Metered:
    """A sink that measures each record (:class:`CaptureStats`) once its writer wrote it."""

    def __init__(self, writer, stats: CaptureStats):
        self.writer, self.stats = writer, stats

    def write(self, record: dict) -> None:
        self.writer.write(record)
        self.stats.add(record)

    def end(self, reason: str, **extra) -> None:
        self.writer.end(reason, **extra)


def capture(uri: str, output: str | None = None, force: bool = False, *, realtime: bool = False,
            loop: bool = False, frames: int | None = None, stats: bool = False, log=None) -> None:
    """Write device ``uri``'s frames as a stream to ``output`` (None or ``-``: stdout; an
    existing file only with ``force``), as ``mocapctl capture`` documents: ``realtime``,
    ``loop`` and ``frames`` (a frame limit) are the device's options; ``stats`` logs
    :class:`CaptureStats`' report at the end. ``log(line)``: stderr by default. A signal
    ends the stream ``interrupted``, then exits 128 + its number (``mocapctl.signals``)."""
    import hal
    from formats.stream import StreamWriter
    from hal.pump import pump
    from mocapctl import files, signals

    if log is None:
        import sys

        def log(line):
            print(line, file=sys.stderr, flush=True)

    settings = {}
    if realtime:
        settings["realtime"] = True
    if loop:
        settings["loop"] = True
    if frames is not None:
        settings["limit"] = frames
    with hal.open(uri, **settings) as dev:
        header = dev.header(uri)
        live = not dev.realtime_capable  # a network device: the server paces it, and drops
        meter = CaptureStats(dev) if stats else None
        # a signal stops the device (a flag its realtime sleep sees): the frame being
        # delivered is the last, the stream ends "interrupted", the exit status is 130/143
        with files.output(output, force, dev.input_files()) as fp, \
                signals.deferred(on_signal=lambda _: dev.stop("interrupted")) as stop:
            writer = StreamWriter(fp, header, flush_each=dev.settings["realtime"])
            pump(dev, writer if meter is None else _Metered(writer, meter),
                 lambda: "interrupted" if stop.signum else None)
    note = dev.dropped_note() if live and dev.frames_dropped else None
    if meter is not None:
        log(meter.report())
    if live and dev.frames_dropped and (meter is None or note is not None):
        log(dropped_line(uri, dev.frames_dropped, note))
    stop.exit_if_signalled()
