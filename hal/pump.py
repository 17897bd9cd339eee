"""The one path from a device to a stream: :func:`pump` and :func:`record`.

``pump(device, sink, stop)`` captures in the caller's thread: each frame the
device delivers becomes a stream record (:func:`record`) given to
``sink.write``; when the take ends (or ``stop`` says so) ``sink.end`` gets the
end reason and what the stream's end record says with it. A
:class:`formats.stream.StreamWriter` is such a sink (``mocapctl capture``);
``mocapctl serve`` publishes to its clients through one, ``mocapctl view``
draws the latest frame through another.

It lives in ``hal``: a :class:`~hal.device.Frame` is the HAL's, a record the
frame stream's (``formats.stream``), and ``hal`` is the lowest layer that
knows both, so every command of ``mocapctl`` and any driver that forwards a
device (a network one) can share it.

What it keeps of the capture (``docs/hal.md``):

* ``stop()`` is asked before the first frame and after every frame: None
  goes on, a reason (``"interrupted"`` for a signal, ``"stopped"``) ends the
  capture at once with that reason. A signal handler should also call
  ``device.stop(reason)``, which a realtime device's sleep sees;
* otherwise the reason is the device's (``complete``, ``stopped`` at a frame
  limit, or what its source said, with ``detail``);
* the end carries ``dropped`` (frames a realtime device skipped to stay on
  the clock, or a live device's source or the device itself dropped) for a
  realtime or live device, and ``detail`` when the device has one;
* an error is raised as it is, and the sink gets no end (a stream cut short
  says so by having none).

Pacing, the frame limit and looping are the device's own (``hal.device``),
flushing the sink's (``StreamWriter(flush_each=True)``).
"""

from __future__ import annotations

from typing import Callable, Protocol

from formats.stream.arrays import frame_record


class Sink(Protocol):
    """Where :func:`pump` puts records: :class:`formats.stream.StreamWriter`'s two methods."""

    def write(self, record: dict) -> None: ...

    def end(self, reason: str, **extra) -> None: ...


def _never() -> None:
    return None


def record(frame) -> dict:
    """The stream record of a :class:`hal.device.Frame`: ``time``, then ``channels`` and
    ``positions`` (arrays as they are: the writer turns a NaN row into ``null``), ``wall``,
    ``latency`` and ``source_index`` when the device knows them, and ``index``, the
    device's (a gap: frames a realtime device skipped). A stream writer numbers frames
    itself, so ``index`` there is the stream's, gapless."""
    rec = frame_record(frame.time, frame.channels, frame.positions, wall=frame.wall,
                       latency=frame.latency, source_index=frame.source_index)
    rec["index"] = frame.index
    return rec


def ending(device) -> dict:
    """What the end record says besides the reason, from ``device`` once its capture ended:
    ``dropped`` for a realtime or live device, ``detail`` when it has one."""
    extra = {}
    if device.settings["realtime"] or not device.realtime_capable:
        extra["dropped"] = device.frames_dropped
    if device.end_detail:
        extra["detail"] = device.end_detail
    return extra


def pump(device, sink: Sink, stop: Callable[[], str | None] = _never) -> str:
    """Capture ``device`` (open: ``hal.open``) into ``sink`` until its take ends or ``stop()``
    gives a reason (see the module doc); the end reason, which ``sink.end`` got too."""
    reason = stop()
    if reason is None:
        frames, write = device.frames(), sink.write
        try:
            for frame in frames:
                write(record(frame))
                reason = stop()
                if reason is not None:
                    break
        finally:
            frames.close()
    if reason is None:
        reason = device.end_reason or "complete"
    sink.end(reason, **ending(device))
    return reason
