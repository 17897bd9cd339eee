"""What the viewer shows: a whole take (a file) or the latest frame of a live stream.

Both give the page the same things: a header message (names, each point's
side for the colours, the bones, the frame rate) and world positions, Y up
(``mocapctl.raster.takes``: the frames' own positions, or forward kinematics
when they carry only joint angles; a take declaring other axes is turned).

* :class:`FileSource`: any file ``formats.open`` reads, as render reads it
  (``raster.takes.from_file``: its arrays, surveyed), every frame then held; the
  page gets every frame and plays them itself (looping, a slider).
* :class:`LiveSource`: a stream (``-``) read in a thread as fast as it comes, or a
  device's frames, through the one pump (``hal.pump``) in that thread. Only the latest frame is kept (``latest``): a slow page
  or a page not there at all never holds the source back; frames it did not
  draw show as gaps in the index (the page counts them as dropped).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from formats.conventions import resolve_axes, sides_of
from mocapctl.raster.errors import RenderError

#: frames per binary chunk message of a file's take (at most ~CHUNK * points * 12 bytes)
CHUNK = 512


def _palette() -> list[str]:
    """render's side colours (``mocapctl.raster.scene.SIDE_RGB``) as CSS ``#rrggbb``, by side."""
    from mocapctl.raster.scene import SIDE_RGB

    return ["#" + "".join(f"{round(float(c) * 255):02x}" for c in rgb) for rgb in SIDE_RGB]


def _bones(hierarchy, count: int) -> list[list[int]]:
    """(parent, child) point pairs: a bone for every joint with a parent and a length."""
    if hierarchy is None:
        return []
    out = []
    for i, joint in enumerate(hierarchy.joints):
        if joint.parent >= 0 and i < count and joint.parent < count and any(joint.offset):
            out.append([joint.parent, i])
    return out


def header_message(*, mode: str, name: str, header, hierarchy, names: list[str], count: int,
                   markers: bool) -> dict:
    """The first message to a page: what the points are and how to draw them (unnamed
    markers take the names of their hierarchy's joints, as in render). The figure's
    sizes and links (:func:`figure_message`) come with it for a file, after the first
    second of frames for a live stream."""
    if not names and hierarchy is not None:
        names = hierarchy.names
    names = list(names) if names else [str(i) for i in range(count)]
    return {"type": "header", "mode": mode, "name": name, "kind": header.kind,
            "frame_rate": header.frame_rate, "frame_count": header.frame_count, "units": header.units,
            "count": count, "names": names, "sides": sides_of(names),
            "palette": _palette(), "bones": _bones(hierarchy, count), "markers": markers,
            "links": [], "link_sides": [], "scale": None, "radius": None, "bone_radius": None,
            "follow": False, "follow_radius": None}


def figure_message(survey, markers: bool, hierarchy, sides) -> dict:
    """How big render draws the figure and which markers it links (``mocapctl.raster.scene``:
    ``RADII``, ``links_of``), from a :class:`~mocapctl.raster.survey.Survey` of the take (a
    file's every frame, a live stream's first second, as render surveys them): the figure's
    size, the dots' and bones' radii in the take's units, the links and their sides, and
    whether render's default camera would follow the figure (and the sphere it frames)."""
    from mocapctl.raster.job import following
    from mocapctl.raster.scene import RADII, figure_kind, link_sides, links_of

    framing = survey.framing()
    scale = framing.scale
    links = links_of(markers, hierarchy, survey.link_frames, scale)
    joint, bone = RADII[figure_kind(markers, hierarchy)]
    return {"type": "figure", "scale": scale, "radius": joint * scale, "bone_radius": bone * scale,
            "links": links.tolist(), "link_sides": link_sides(sides, links),
            # render's --camera auto at 1280x720: follow the figure (a sphere this big) or frame the take
            "follow": following(framing, "auto", 1280, 720), "follow_radius": framing.around(framing.center).radius}


def chunk_message(first_index: int, positions: np.ndarray, time_s: float = 0.0, wall: float = 0.0) -> bytes:
    """Frames ``first_index ...`` as one binary message: four little-endian float64
    (first index, frame count, the first frame's time in s, its wall clock in Unix s,
    0 when unknown), then the positions as float32 (frames x points x 3, NaN: not seen)."""
    p = np.ascontiguousarray(positions, dtype="<f4")
    head = np.array([first_index, len(p), time_s, wall], dtype="<f8")
    return head.tobytes() + p.tobytes()


class FileSource:
    """A whole take from a file (``formats.open``), its frames sent to each page in chunks."""

    mode = "file"

    def __init__(self, f, hierarchy=None, up: str | None = None, note=None):
        from mocapctl.raster.takes import from_file

        take = from_file(f, hierarchy, up, note)
        self.name = take.source
        self.header = take.header  # as from_file read it: no second look at the file
        self.positions = np.concatenate(list(take.chunks()))
        self.frame_count = len(self.positions)
        self.message = header_message(mode="file", name=self.name, header=self.header,
                                      hierarchy=take.hierarchy, names=take.names, count=take.count,
                                      markers=take.markers)
        self.message["frame_count"] = self.frame_count
        figure = figure_message(take.survey, take.markers, take.hierarchy, self.message["sides"])
        self.message.update({k: v for k, v in figure.items() if k != "type"})

    def chunks(self):
        for start in range(0, self.frame_count, CHUNK):
            yield chunk_message(start, self.positions[start:start + CHUNK])


@dataclass
class Latest:
    """The newest frame of a live source: its sequence number counts frames published."""

    seq: int
    index: int
    time: float
    wall: float
    positions: np.ndarray


class LiveSource:
    """The latest frame of a stream read in a thread (see the module doc).

    ``header``: the stream's :class:`formats.model.Header`; ``batches``: lists of
    frame records as they arrive (``StreamReader.batches``); ``name``: what
    messages call it; ``end_reason()``: the input's end reason once ``batches``
    is exhausted (a stream's ``end`` record); ``hierarchy``: bones between markers;
    ``up``: the stream's up axis over what its header says. ``on_frame()`` is called (in the reading thread) after each
    frame published; ``on_end()`` once when the input ends or fails.

    ``device`` (an open ``hal`` device, ``batches`` None): its frames instead, which
    ``hal.pump.pump`` gives this source (a sink: :meth:`write`, :meth:`end`) one
    record at a time; the end reason is the pump's.
    """

    mode = "live"

    def __init__(self, header, batches, name: str, end_reason=lambda: "complete", hierarchy=None,
                 up: str | None = None, device=None):
        from mocapctl.raster.takes import check_drawable, y_up_basis

        check_drawable(header, hierarchy, name)
        self.header = header
        self.name = name
        self.count = header.position_count
        self._batches = batches
        self._device = device
        self._end_reason = end_reason
        skeleton = header.skeleton
        #: what forward kinematics computes a frame's positions from, when it carries none
        self._skeleton = skeleton if header.markers is None and skeleton is not None and skeleton.channel_count else None
        if self._skeleton is not None:  # load the compiled kernel now, not with the first frame
            from hal.kinematics import forward

            forward(self._skeleton, np.zeros((1, skeleton.channel_count)))
        # ``up`` (view --up) over the header's axes, as render turns them; a stream that says
        # nothing is Y up (the HAL's convention: no guess from one frame)
        self._basis = y_up_basis(*resolve_axes(up, None, header.up, header.forward))
        self.message = header_message(mode="live", name=name, header=header,
                                      hierarchy=header.skeleton if hierarchy is None else hierarchy,
                                      names=header.names, count=self.count,
                                      markers=header.markers is not None)
        self.latest: Latest | None = None
        #: the figure_message of the first second's frames, once they are in (or the input ended)
        self.figure: dict | None = None
        self._hierarchy = header.skeleton if hierarchy is None else hierarchy
        self._first: list[np.ndarray] = []  # the first second's positions, for the figure
        self._second = max(1, int(round(header.frame_rate or 1)))
        self.frames_read = 0
        self.ended: str | None = None  # the end reason, once the input ended
        self.error: BaseException | None = None
        self.on_frame = lambda: None
        self.on_end = lambda: None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="mocapctl-view-input", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout: float = 0) -> None:
        """Stop publishing and wait up to ``timeout`` s for the reading thread to end (it may
        stay blocked in a read: it is a daemon thread, which does not hold up the exit)."""
        self._stop.set()
        if timeout and self._thread.is_alive():
            self._thread.join(timeout)

    def _positions(self, frames: list[dict]) -> np.ndarray:
        """``(n, count, 3)`` positions of a chunk of frames, Y up: theirs, or forward kinematics
        of their joint angles (``hal.kinematics.frame_positions``, as render does)."""
        from formats.stream import positions_array
        from hal.kinematics import frame_positions

        if self._skeleton is not None:
            p = frame_positions(self._skeleton, frames, self.name)
        else:
            lacking = [f for f in frames if f.get("positions") is None]
            if lacking:
                raise RenderError(f"{self.name}: frame {lacking[0]['index']} has no positions and the stream "
                                  "has no joint angles to compute them from")
            p = positions_array(frames, self.count, self.name)
        return p @ self._basis.T if self._basis is not None else p

    def _take(self, batch: list[dict]) -> None:
        """Publish the latest frame of ``batch`` (and survey the first second's)."""
        self.frames_read += len(batch)
        if self.figure is None:
            self._survey(batch)
        frame = batch[-1]  # the latest wins: the others are never drawn
        wall = frame.get("wall")
        self.latest = Latest(self.frames_read, int(frame["index"]), float(frame["time"]),
                             float(wall) if isinstance(wall, (int, float)) else time.time(),
                             self._positions([frame])[0])
        self.on_frame()

    # ---- the sink hal.pump.pump writes a device's records into
    def write(self, record: dict) -> None:
        self._take([record])

    def end(self, reason: str, **extra) -> None:
        """The device's capture ended (the reason is what ``pump`` returns to :meth:`_run`)."""

    def _stopped(self) -> str | None:
        return "stopped" if self._stop.is_set() else None

    def _run(self) -> None:
        reason = "complete"
        try:
            if self._device is not None:
                from hal.pump import pump

                reason = pump(self._device, self, self._stopped)
            else:
                for batch in self._batches:
                    if self._stop.is_set():
                        reason = "stopped"
                        break
                    self._take(batch)
                else:
                    reason = self._end_reason()
        except BaseException as e:  # noqa: BLE001 - handed to the main thread, which raises it
            self.error = e
            reason = "failed"
        if self.figure is None and self._first:
            self._survey([])
        self.ended = reason
        self.on_end()

    def _survey(self, batch: list[dict]) -> None:
        """Keep the positions of the first second's frames; with the last, make ``figure``."""
        from mocapctl.raster.survey import Survey

        chunk = batch[:self._second - len(self._first)]
        if chunk:
            self._first.extend(self._positions(chunk))
        if len(self._first) >= self._second or not batch:
            first = np.stack(self._first)
            if np.isfinite(first).all(axis=2).any():
                self.figure = figure_message(Survey.of([first], len(first), self.name),
                                             self.message["markers"], self._hierarchy, self.message["sides"])
            else:
                self.figure = {"type": "figure"}

    def end_message(self) -> dict:
        return {"type": "end", "reason": self.ended, "frames": self.frames_read,
                "error": None if self.error is None else str(self.error).split("\n")[0]}

    def frame_message(self, latest: Latest) -> bytes:
        return chunk_message(latest.index, latest.positions[None], latest.time, latest.wall)

