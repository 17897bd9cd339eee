"""The device interface: the paper's ``IMoCapDevice`` (Fig. 2) as a Python ABC.

This module has what a driver writer needs (``from hal.device import Device,
Header, Option``): :class:`Device` and its capture loop, :class:`Header` (what a
driver's ``_open`` returns: ``formats.model.Header``, the one description of a
take, re-exported), :class:`DeviceCaps`, :class:`Frame`, and :class:`Option`,
re-exported from ``hal.options`` where it lives with the common options and
their parsing. The capture buffer is ``hal.buffer``, the
realtime schedule ``hal.pacing``.

Convention (once, for every driver; after VRPN's ``vrpn_Tracker.h``)
-------------------------------------------------------------------
Every driver translates its native data into this form, and nothing
downstream converts again:

* coordinates are right-handed, with the up and forward axes the source
  declares in ``caps().up`` / ``caps().forward`` (BVH and the synthetic
  devices: Y up, +Z forward; a C3D file: its ``POINT:Y_SCREEN``, Z up in most
  labs; ``None``: the source does not say). Nothing is turned silently:
  ``mocapctl normalise`` turns a take, ``render`` turns what it draws;
* lengths (offsets, position channels, marker positions) are in the unit the
  device declares in ``caps().units`` (``None``: the source does not say).
  There is no silent conversion: a device in millimetres streams millimetres;
* angles are in **degrees**; each joint's rotation channels compose in the
  order of its channel list (``Zrotation Xrotation Yrotation`` -> Rz·Rx·Ry,
  column vectors, see ``formats.rotations``);
* a frame's ``channels`` are every channel value of the skeleton,
  concatenated in joint order (a BVH MOTION line); its ``positions`` are
  world coordinates ``(M, 3)``, NaN for a marker not seen in that frame;
* ``time`` is seconds from the first frame, ``index / frame_rate``; a live
  driver (``realtime_capable`` False) may yield ``(channels, positions, meta)``
  with the source's own ``time`` (and ``wall``, ``latency``, ``source_index``,
  ``sent``) in the dict ``meta``.

The interface (``docs/hal.md`` maps it to the paper)
----------------------------------------------------
``caps()`` (GetDeviceCaps), ``init()`` (InitSystem), ``set_hierarchy()``
(SetSensingHierarchy), ``on_frame()`` (SetUserDrawingCallback), ``start()``
(StartCapturingRec), ``stop()`` (StopRec), ``create_buffer()`` /
``get_buffer()`` (CreateBuffer / GetBuffer, a ``hal.buffer.CaptureBuffer``
standing for the paper's MoCapClass), plus ``frames()``, a pull iterator, and
use as a context manager.

The callback and the iterator are two faces of one mechanism (as in
python-sounddevice): one capture loop (``_loop``) produces each frame, records
it in the buffer (if one was created), hands it to the callback (if one was set)
and yields it. ``frames()`` runs the loop in the caller's thread, as fast as the
caller reads; ``start()`` runs it in a background thread until the take ends
or ``stop()`` is called (``hal.pump.pump`` turns ``frames()`` into a stream).
Optional operations raise :class:`NotSupportedError`.

:class:`Device` holds the shared machinery (options, pacing, looping, the
frame limit, stopping), so a driver only opens its source (``_open``) and
yields raw frames (``_frames``).
"""

from __future__ import annotations

import abc
import os
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Iterator

from formats.model import Header
from hal.buffer import CaptureBuffer
from hal.errors import DeviceError, NotSupportedError
from hal.options import COMMON_OPTIONS, Option, parse_options
from hal.pacing import Pacer

# Header (formats.model) and Option (hal.options): the driver API, re-exported where a driver looks
__all__ = ["Device", "DeviceCaps", "Frame", "Header", "Option"]

# ------------------------------------------------------------------ records

@dataclass(frozen=True)
class DeviceCaps:
    """What a device offers (GetDeviceCaps). Frozen: a snapshot taken at ``init()``.

    The take is described once, by ``header`` (a ``formats.model.Header``: the
    driver's, with the URI as ``source`` and the ``frame_count`` a capture yields
    with ``loop`` and ``limit``); the counts and names below derive from it. What
    no header says is the device's own: ``scheme``, ``realtime_capable`` (False: a
    live device, paced by its source) and ``description``.
    """

    header: Header
    scheme: str
    realtime_capable: bool  # can pace its frames by the wall clock (False: a live device, paced by itself)
    description: str = ""

    @property
    def kind(self) -> str:
        """"mechanical" (joint angles), "optical" (marker positions) or another word."""
        return self.header.kind

    @property
    def frame_rate(self) -> float:
        return self.header.frame_rate

    @property
    def frame_count(self) -> int | None:
        """Frames a capture will yield; None if unknown or endless."""
        return self.header.frame_count

    @property
    def units(self) -> str | None:
        """The unit of every length; None: the source does not say."""
        return self.header.units

    @property
    def up(self) -> str | None:
        """The up axis the source declares (``formats.conventions.AXES``); None: not known."""
        return self.header.up

    @property
    def forward(self) -> str | None:
        return self.header.forward

    @property
    def joint_count(self) -> int:
        """Joints of the hierarchy, End Sites included; 0 without one."""
        return 0 if self.header.skeleton is None else len(self.header.skeleton)

    @property
    def marker_count(self) -> int:
        """Named positions per frame; 0 for a device that streams none."""
        return 0 if self.header.markers is None else len(self.header.markers)

    @property
    def channels(self) -> tuple[str, ...]:
        """"Joint.Channel" for each channel value a frame carries: the skeleton's, unless the
        device is optical (its hierarchy, if any, only links its markers)."""
        skeleton = self.header.skeleton
        if skeleton is None or self.header.kind == "optical":
            return ()
        return tuple(skeleton.channel_names)

    @property
    def channel_count(self) -> int:
        return len(self.channels)


@dataclass(slots=True)
class Frame:
    """One frame as a device delivers it.

    Arrays, not records: ``hal.pump.record`` makes its stream record, and
    ``formats.stream.StreamWriter`` writes an unseen marker ``null``.
    """

    index: int
    time: float  # seconds from the first frame (index / frame_rate)
    channels: Any = None  # (C,) float64 ndarray or None
    positions: Any = None  # (M, 3) float64 ndarray with NaN for unseen markers, or None
    wall: float | None = None  # Unix time when the frame was delivered (realtime) or received (live)
    latency: float | None = None  # seconds behind its schedule (realtime); receive - send time (live)
    source_index: int | None = None  # a live device: the frame's index at its source
    sent: float | None = None  # a live device: Unix time the source sent it, when the source says


# ------------------------------------------------------------------ the device

_SLEEP_SLICE = 0.02  # seconds: how soon a realtime device notices stop()


class Device(abc.ABC):
    """A motion-capture device (IMoCapDevice). Drivers subclass it.

    A driver sets the class attributes and implements ``_open`` and
    ``_frames`` (and ``_close``, ``_set_hierarchy`` when it has something to
    do there); the base class does the rest. ``hal.open(uri)`` is the usual
    way to get one; ``Driver(path, **options)`` works too.
    """

    scheme: ClassVar[str] = ""
    kind: ClassVar[str] = "mechanical"
    description: ClassVar[str] = ""
    path_help: ClassVar[str] = "a file"
    realtime_capable: ClassVar[bool] = True
    options: ClassVar[tuple[Option, ...]] = ()  # the driver's own, besides COMMON_OPTIONS

    # ---- what a driver implements
    @abc.abstractmethod
    def _open(self) -> Header:
        """Open the source (InitSystem): check it, read its hierarchy and rate, not its frames.

        The :class:`Header` of one pass of the take (``frame_count`` None if endless;
        ``kind``, usually the driver's; its ``source`` and ``extra`` are not used: a
        capture's source is the URI). A driver may describe this source in
        ``self.description``, over the class's."""

    @abc.abstractmethod
    def _frames(self, start: int) -> Iterator[tuple[Any, Any]]:
        """One pass over the take: ``(channels or None, positions or None)`` per frame.

        ``start`` is the index the first frame of this pass will get (0, or
        the running count when looping), for drivers that compute frames
        from time. Called again for each loop; closed when capture ends.
        """

    def _close(self) -> None:
        """Release what ``_open`` acquired."""

    def _end_source(self, reason: str, detail: str | None = None) -> None:
        """For a driver whose source says how it ended (a served stream's end record): call it
        before ``_frames`` returns; the capture then ends with ``reason`` and ``end_detail``."""
        self._source_end = (reason, detail)

    def dropped_note(self) -> str | None:
        """What ``frames_dropped`` counted, in a few words, for a live device whose drops are
        its own (``vmc://`` refuses malformed packets); None for the rest: a network device's
        are frames its server dropped for a slow reader, a realtime one's frames it skipped."""
        return None

    def _set_hierarchy(self, skeleton) -> Header:
        """Link a hierarchy to the device; the new Header. Optional."""
        raise NotSupportedError(f"{self.scheme}: this device's hierarchy is fixed by its source "
                                "(set_hierarchy is not supported)")

    # ---- construction
    @classmethod
    def all_options(cls) -> tuple[Option, ...]:
        return COMMON_OPTIONS + tuple(cls.options)

    def __init__(self, path: str = "", **options):
        self.path = path
        self.uri = f"{self.scheme}:{path}"
        self.settings = parse_options(self.all_options(), options, self.scheme)
        self._caps: DeviceCaps | None = None
        self._callback: Callable[[Frame], Any] | None = None
        self._buffer: CaptureBuffer | None = None
        self._stop_request: str | None = None  # a plain attribute: safe to set from a signal handler
        self._running = False
        self._thread: threading.Thread | None = None
        self._thread_error: BaseException | None = None
        self.end_reason: str | None = None  # "complete", "stopped" or "interrupted" once ended
        self.end_detail: str | None = None  # why, when the source said more than the reason
        self._source_end: tuple[str, str | None] | None = None
        self.frames_delivered = 0
        self.frames_dropped = 0  # realtime only: frames skipped to stay on the clock
        self.pacer: Pacer | None = None  # the realtime schedule of the current capture

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.uri!r}>"

    # ---- IMoCapDevice
    def init(self) -> None:
        """Open the device (InitSystem). Idempotent; ``hal.open`` calls it."""
        if self._caps is None:
            self._apply(self._open())

    def caps(self) -> DeviceCaps:
        """The device's capabilities (GetDeviceCaps)."""
        self.init()
        return self._caps

    @property
    def skeleton(self):
        """The hierarchy (``formats.model.Skeleton``) or None."""
        self.init()
        return self._caps.header.skeleton

    @property
    def markers(self) -> list[str] | None:
        """Names of the positions in each frame, or None."""
        self.init()
        return self._caps.header.markers

    def set_hierarchy(self, skeleton) -> None:
        """Set the sensing hierarchy (SetSensingHierarchy); before capture starts."""
        self.init()
        if self._running:
            raise DeviceError(f"{self.scheme}: cannot change the hierarchy while capturing")
        self._apply(self._set_hierarchy(skeleton))

    def on_frame(self, callback: Callable[[Frame], Any] | None) -> None:
        """Call ``callback(frame)`` for every frame delivered (SetUserDrawingCallback); None removes it."""
        if callback is not None and not callable(callback):
            raise DeviceError(f"{self.scheme}: the frame callback must be callable")
        self._callback = callback

    def create_buffer(self, capacity: int | None = None) -> CaptureBuffer:
        """Record every frame delivered from now on into a new buffer (CreateBuffer)."""
        if capacity is not None and capacity < 1:
            raise DeviceError(f"{self.scheme}: buffer capacity must be at least 1")
        self._buffer = CaptureBuffer(self.caps(), self.skeleton, self.markers, capacity)
        return self._buffer

    def get_buffer(self) -> CaptureBuffer:
        """The buffer made by ``create_buffer`` (GetBuffer)."""
        if self._buffer is None:
            raise DeviceError(f"{self.scheme}: no capture buffer (call create_buffer() first)")
        return self._buffer

    def start(self) -> None:
        """Capture in a background thread (StartCapturingRec): frames go to the callback and buffer."""
        self.init()
        if self._running:
            raise DeviceError(f"{self.scheme}: already capturing")
        self._begin()
        self._running = True  # claimed now, so frames() or a second start() is refused
        capture = self._loop()

        def run():
            try:
                for _ in capture:
                    pass
            except BaseException as e:  # noqa: BLE001 - handed to the caller in wait()/stop()
                self._thread_error = e

        self._thread = threading.Thread(target=run, name=f"mocapctl-{self.scheme}", daemon=True)
        self._thread.start()

    def stop(self, reason: str = "stopped") -> None:
        """Stop capturing (StopRec): the frame being delivered is the last one.

        Safe to call from a callback, a signal handler or another thread.
        ``reason`` becomes ``end_reason`` (``"interrupted"`` for a signal).
        """
        if reason not in ("stopped", "interrupted"):
            raise ValueError("reason must be 'stopped' or 'interrupted'")
        if self._running and self._stop_request is None:
            self._stop_request = reason
        if self._thread is not None and self._thread is not threading.current_thread():
            self.wait()

    def wait(self, timeout: float | None = None) -> bool:
        """Wait for a ``start()``-ed capture to end; True if it has. Re-raises its error."""
        thread = self._thread
        if thread is not None:
            thread.join(timeout)
            if thread.is_alive():
                return False
            self._thread = None
        if self._thread_error is not None:
            err, self._thread_error = self._thread_error, None
            raise err
        return True

    @property
    def running(self) -> bool:
        return self._running

    def frames(self) -> Iterator[Frame]:
        """Capture in this thread: yield frames as they come (the pull face of ``start``)."""
        self.init()
        if self._running:
            raise DeviceError(f"{self.scheme}: already capturing")
        self._begin()
        return self._loop()

    __iter__ = frames

    def header(self, source: str | None = None) -> Header:
        """The stream header of what this device captures (``caps().header``; ``source``:
        default its URI)."""
        header = self.caps().header
        return header if source is None else header.replace(source=source)

    def input_files(self) -> list[str]:
        """The files this device reads, which an output must never replace: its path and
        every option value that names a file (a driver that knows better overrides it)."""
        found = [self.path] + [v for v in self.settings.values() if isinstance(v, str)]
        return [p for p in found if p and os.path.isfile(p)]

    def close(self) -> None:
        """Stop and release the device."""
        self.stop()
        if self._caps is not None:
            self._close()

    def __enter__(self):
        self.init()
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    # ---- machinery
    def _apply(self, header: Header) -> None:
        """Take the driver's header of one pass: the capture's is its rate (positive), the
        frame count with ``loop`` and ``limit``, and the URI as its source."""
        count = header.frame_count
        limit = self.settings["limit"]
        if self.settings["loop"] and count != 0:
            count = None
        if limit is not None:
            count = limit if count is None else min(count, limit)
        rate = float(header.frame_rate)
        if not rate > 0:
            raise DeviceError(f"{self.uri}: frame rate must be positive, got {header.frame_rate!r}")
        self._caps = DeviceCaps(header.replace(frame_rate=rate, frame_count=count, source=self.uri, extra={}),
                                scheme=self.scheme, realtime_capable=self.realtime_capable,
                                description=self.description)

    def _sleep(self, seconds: float) -> bool:
        """Sleep ``seconds`` in short slices; True as soon as a stop is requested.

        Slices, not ``threading.Event.wait``: ``stop()`` may run in a signal
        handler, where taking the event's lock could deadlock the thread
        that holds it.
        """
        end = time.monotonic() + seconds
        while self._stop_request is None:
            left = end - time.monotonic()
            if left <= 0:
                return False
            time.sleep(min(left, _SLEEP_SLICE))
        return True

    def _begin(self) -> None:
        self._stop_request = None
        self._thread_error = None
        self.end_reason = None
        self.end_detail = None
        self._source_end = None
        self.frames_delivered = 0
        self.frames_dropped = 0

    def _loop(self) -> Iterator[Frame]:
        """The one capture loop behind ``frames()`` and ``start()``."""
        self._running = True
        rate = self._caps.frame_rate
        limit = self.settings["limit"]
        loop = self.settings["loop"]
        # a live device (realtime_capable False) delivers at its own pace already
        pacer = Pacer(rate) if self.settings["realtime"] and self.realtime_capable else None
        self.pacer = pacer
        index = 0
        reason = "stopped"  # if the consumer abandons the iterator
        try:
            if limit == 0:
                return
            while True:
                passed = 0
                raw = self._frames(index)
                try:
                    for item in raw:
                        channels, positions = item[0], item[1]
                        if self._stop_request is not None:
                            reason = self._stop_request
                            return
                        wall = latency = None
                        if pacer is not None:
                            if index and pacer.overdue(index):
                                # The consumer held us up by more than a frame period:
                                # skip this frame (counted) so the stream stays on the clock.
                                index += 1
                                passed += 1
                                self.frames_dropped += 1
                                if limit is not None and index >= limit:
                                    return  # reason "stopped"
                                continue
                            latency = pacer.wait(index, self._sleep)
                            if latency is None:
                                reason = self._stop_request or "stopped"
                                return
                            wall = time.time()
                        if len(item) == 2:
                            frame = Frame(index, index / rate, channels, positions, wall, latency)
                        else:  # a live driver's (channels, positions, {time, wall, latency, ...})
                            meta = item[2]
                            frame = Frame(index, meta.get("time", index / rate), channels, positions,
                                          meta.get("wall", wall), meta.get("latency", latency),
                                          meta.get("source_index"), meta.get("sent"))
                        if self._buffer is not None:
                            self._buffer.append(frame)
                        if self._callback is not None:
                            self._callback(frame)
                        index += 1
                        passed += 1
                        self.frames_delivered += 1
                        yield frame
                        if self._stop_request is not None:
                            reason = self._stop_request
                            return
                        if limit is not None and index >= limit:
                            return  # reason "stopped"
                finally:
                    close = getattr(raw, "close", None)
                    if close is not None:
                        close()
                if self._stop_request is not None:
                    reason = self._stop_request
                    return
                if self._source_end is not None:
                    reason, self.end_detail = self._source_end
                    return
                if not loop or passed == 0:
                    reason = "complete"
                    return
        finally:
            self.end_reason = reason
            self._running = False
