"""The mocapctl frame stream (``docs/stream.md``): the one reader and the one writer.

Every command, filter and driver that reads or writes a stream goes through
this module, so framing, validation and error messages live in one place
(like cligj's ``features.py``). Callers only iterate records::

    reader = StreamReader(sys.stdin.buffer, "<stdin>")
    writer = StreamWriter(sys.stdout.buffer, reader.header)
    for frame in reader:             # dicts, as parsed, unknown keys kept
        writer.write(frame)
    writer.end(reader.end_reason)

Frames are plain dicts (``index``, ``time``, ``channels``, ``positions`` …).
The writer takes numpy arrays for ``channels`` and ``positions`` and is the
only place where a NaN row (a marker not seen) becomes ``null``. Floats are
written as the shortest repr that reads back bit for bit, so a value that
passes through unchanged stays exact. The header is a
:class:`formats.model.Header`.
"""

from __future__ import annotations

import math
import os
import re
import select
from typing import IO, Iterator

import numpy as np
import orjson

from formats.conventions import AXES
from formats.model import Header, Joint, Skeleton

#: what the writer writes: version 1, the number (``shared/spec/stream-v1.md``). Version 1
#: grows only by optional keys, so a stream with ``up``, ``t_wall`` ... is still version 1;
#: the reader also takes the string ``"1.1"`` (written 2026-12-15 to 12-22) and every ``"1.x"``
VERSION = 1
_VERSION = re.compile(r"1(\.[0-9]+)?")
MAX_LINE_BYTES = 64 * 1024 * 1024  # a line longer than this is refused before parsing
MAX_JSON_DEPTH = 1024  # orjson's own limit on nested arrays/objects: deeper is refused, not recursed
MAX_LINE_ENV = "MOCAPCTL_MAX_LINE_BYTES"  # overrides MAX_LINE_BYTES for every reader of a process
END_REASONS = ("complete", "stopped", "interrupted")
#: frame rates a stream may declare: a frame a fortnight to a billion a second (1e308 Hz made
#: numba fail to type a filter, 5e-324 Hz made a C3D "point rate 0.0")
MIN_FRAME_RATE, MAX_FRAME_RATE = 1e-6, 1e9
#: the largest $MOCAPCTL_MAX_LINE_BYTES (1 TiB; more overflowed a read size)
MAX_LINE_LIMIT = 1 << 40
_HEADER_KEYS = ("type", "version", "source", "kind", "frame_rate", "frame_count",
                "units", "skeleton", "markers", "up", "forward")


class StreamError(ValueError):
    """A stream record is malformed: ``name:line: message`` (bad input data: exit 2)."""

    exit_code = 2

    def __init__(self, message: str, name: str = "<stream>", line: int | None = None):
        self.message, self.name, self.line = message, name, line
        where = name if line is None else f"{name}:{line}"
        super().__init__(f"{where}: {message}")


class TruncatedStreamError(StreamError):
    """The stream ended without its ``end`` record; ``frames`` arrived before the cut (exit 1)."""

    exit_code = 1

    def __init__(self, name: str, line: int, frames: int, detail: str = "no end record"):
        self.frames = frames
        self.detail = detail  # how it was cut: what a message that wraps this one quotes
        super().__init__(f"stream truncated after {frames} frames ({detail})", name, line)


# --------------------------------------------------------------------------- header

def skeleton_to_record(skeleton) -> dict:
    joints = []
    for j in skeleton.joints:
        rec = {"name": j.name, "parent": j.parent, "offset": [float(v) for v in j.offset],
               "channels": list(j.channels)}
        if j.end_site:
            rec["end_site"] = True
        joints.append(rec)
    return {"joints": joints}


def skeleton_from_record(obj, name: str = "<stream>", line: int | None = 1):
    if not isinstance(obj, dict) or not isinstance(obj.get("joints"), list):
        raise StreamError("header 'skeleton' must be null or an object with a 'joints' list", name, line)
    joints = []
    for i, j in enumerate(obj["joints"]):
        try:
            offset = tuple(float(v) for v in j["offset"])
            if len(offset) != 3 or not all(math.isfinite(v) for v in offset):
                raise ValueError("offset must be 3 finite numbers")
            joints.append(Joint(name=str(j["name"]), parent=int(j["parent"]), offset=offset,
                                channels=tuple(j.get("channels") or ()),
                                end_site=bool(j.get("end_site", False))))
        except (KeyError, TypeError, ValueError) as e:
            raise StreamError(f"skeleton joint {i}: {e}", name, line) from None
    try:
        return Skeleton(tuple(joints))
    except ValueError as e:
        raise StreamError(f"skeleton: {e}", name, line) from None


def header_to_record(header: Header) -> dict:
    """The header as the stream's first record (version :data:`VERSION`)."""
    rec = {"type": "header", "version": VERSION, "source": header.source,
           "kind": header.kind, "frame_rate": float(header.frame_rate),
           "frame_count": header.frame_count, "units": header.units,
           "skeleton": None if header.skeleton is None else skeleton_to_record(header.skeleton),
           "markers": None if header.markers is None else list(header.markers)}
    if header.up is not None:
        rec["up"] = header.up
    if header.forward is not None:
        rec["forward"] = header.forward
    for k, v in header.extra.items():
        rec.setdefault(k, v)
    return rec


def _axis(rec: dict, key: str, name: str, line: int) -> str | None:
    value = rec.get(key)
    if value is None:
        return None
    if not isinstance(value, str) or value.lower() not in AXES:
        raise StreamError(f"header {key!r} must be null or one of {', '.join(AXES)}, got "
                          f"{str(value)[:40]!r}", name, line)
    return value.lower()


def header_from_record(rec: dict, name: str = "<stream>", line: int = 1) -> Header:
    """The :class:`Header` a first record describes; :class:`StreamError` if it is not one."""
    if not isinstance(rec, dict) or rec.get("type") != "header":
        raise StreamError("expected a header record first ({\"type\": \"header\", ...})", name, line)
    version = rec.get("version")
    if not (version == 1 and not isinstance(version, bool)) and not (
            isinstance(version, str) and _VERSION.fullmatch(version)):
        raise StreamError(f"stream version {repr(version)[:20]} is not supported (this reads "
                          f"version 1 and 1.x)", name, line)
    kind = rec.get("kind")
    if not isinstance(kind, str) or not kind:
        raise StreamError("header 'kind' must be a non-empty string", name, line)
    rate = rec.get("frame_rate")
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not rate > 0 or not math.isfinite(rate):
        raise StreamError(f"header 'frame_rate' must be a positive number, got {_brief(rate)}", name, line)
    if not MIN_FRAME_RATE <= rate <= MAX_FRAME_RATE:
        raise StreamError(f"header 'frame_rate' {rate!r} is out of range ({MIN_FRAME_RATE:g} to "
                          f"{MAX_FRAME_RATE:g} Hz)", name, line)
    count = rec.get("frame_count")
    if count is not None and (isinstance(count, bool) or not isinstance(count, int) or count < 0):
        raise StreamError(f"header 'frame_count' must be null or a count, got {count!r}", name, line)
    skel = rec.get("skeleton")
    skeleton = None if skel is None else skeleton_from_record(skel, name, line)
    markers = rec.get("markers")
    if markers is not None and (not isinstance(markers, list)
                                or not all(isinstance(m, str) for m in markers)):
        raise StreamError("header 'markers' must be null or a list of names", name, line)
    if markers is not None and skeleton is not None and len(markers) != len(skeleton):
        raise StreamError(f"header has {len(markers)} markers but a skeleton of {len(skeleton)} joints",
                          name, line)
    units = rec.get("units")
    return Header(kind=kind, frame_rate=float(rate), source=str(rec.get("source") or ""),
                  frame_count=count, units=units if isinstance(units, str) else None,
                  skeleton=skeleton, markers=markers, up=_axis(rec, "up", name, line),
                  forward=_axis(rec, "forward", name, line),
                  extra={k: v for k, v in rec.items() if k not in _HEADER_KEYS})


# --------------------------------------------------------------------------- reader

def max_line_bytes() -> int:
    """The longest line a reader accepts: $MOCAPCTL_MAX_LINE_BYTES, else MAX_LINE_BYTES.

    A reader never holds more than this (plus one read block) of a line in
    memory: a producer that sends an endless line gets a StreamError, not an
    out-of-memory kill.
    """
    value = os.environ.get(MAX_LINE_ENV)
    if not value:
        return MAX_LINE_BYTES
    try:
        limit = int(value)
    except ValueError:
        limit = 0
    if not 1 <= limit <= MAX_LINE_LIMIT:
        raise StreamError(f"${MAX_LINE_ENV} must be a positive number of bytes, at most {MAX_LINE_LIMIT}, "
                          f"got {value[:40]!r}", "<environment>")
    return limit


class StreamReader:
    """Reads a stream from a binary file: the header at once, then frames as you iterate.

    Iteration yields frame dicts, checked (``type``, gapless ``index``, list
    lengths against the header), and stops at the ``end`` record, whose dict is
    then in ``self.end``. A stream that stops without one raises
    :class:`TruncatedStreamError` *after* every frame before the cut was yielded.
    """

    def __init__(self, fp: IO[bytes], name: str = "<stdin>", max_line: int | None = None):
        self._fp = fp
        self.name = name
        self.max_line = max_line_bytes() if max_line is None else max_line
        self.line = 0
        self.frames_read = 0
        self.end: dict | None = None
        self._last_time = -math.inf
        first = self._next_record()
        if first is None:
            raise StreamError("empty stream: expected a header record", name, 1)
        self.header = header_from_record(first, name, self.line)
        self._channels = self.header.channel_count if self.header.skeleton is not None else None
        self._positions = self.header.position_count if (
            self.header.skeleton is not None or self.header.markers is not None) else None

    @property
    def end_reason(self) -> str:
        return (self.end or {}).get("reason", "complete")

    def _next_record(self):
        raw = self._fp.readline(self.max_line + 1)
        if not raw:
            return None
        self.line += 1
        if len(raw) > self.max_line:
            raise StreamError(f"line longer than {self.max_line} bytes (the limit; set "
                              f"${MAX_LINE_ENV} to raise it)", self.name, self.line)
        if not raw.endswith(b"\n"):
            raise TruncatedStreamError(self.name, self.line, self.frames_read, "cut in the middle of a line")
        try:
            return orjson.loads(raw)
        except orjson.JSONDecodeError as e:
            if "depth limit" in str(e) or "recursion" in str(e).lower():
                # orjson stops at 1024 levels before building anything: a bounded, clear refusal
                raise StreamError(f"a record nested more than {MAX_JSON_DEPTH} levels deep "
                                  f"({e})", self.name, self.line) from None
            raise StreamError(f"not a JSON record: {e}", self.name, self.line) from None

    def _bad(self, message: str):
        raise StreamError(message, self.name, self.line)

    def __iter__(self) -> Iterator[dict]:
        while True:
            rec = self._next_record()
            if rec is None:
                raise TruncatedStreamError(self.name, self.line, self.frames_read)
            if not isinstance(rec, dict):
                self._bad("a record must be a JSON object")
            kind = rec.get("type")
            if kind == "frame":
                self._check_frame(rec)
                self.frames_read += 1
                yield rec
            elif kind == "end":
                frames = rec.get("frames")
                if frames != self.frames_read:
                    self._bad(f"end record says {frames!r} frames, but {self.frames_read} arrived")
                reason = rec.get("reason", "complete")
                if reason not in END_REASONS:
                    self._bad(f"end record reason {str(reason)[:40]!r} is not one of {', '.join(END_REASONS)}")
                self.end = rec
                self._check_nothing_after_end()
                return
            elif kind == "header":
                self._bad("a second header record (streams cannot be concatenated)")
            else:
                self._bad(f"unknown record type {kind!r} (expected 'frame' or 'end')")

    def _check_nothing_after_end(self) -> None:
        """The end record is the last line: anything after it (a second stream, garbage) would
        be lost silently, so it is an error naming its line. Reads one line at most."""
        raw = self._fp.readline(self.max_line + 1)
        if not raw:
            return
        self.line += 1
        try:
            rec = orjson.loads(raw)
        except orjson.JSONDecodeError:
            rec = None
        if isinstance(rec, dict) and rec.get("type") == "header":
            self._bad("data after the end record: a second stream begins (streams cannot be "
                      "concatenated)")
        text = raw[:160].decode("utf-8", "replace").rstrip("\n")
        self._bad(f"data after the end record: {text[:40]!r}")

    def _check_frame(self, rec: dict) -> None:
        index = rec.get("index")
        if index != self.frames_read or type(index) is not int:
            self._bad(f"frame index {_brief(index)}, expected {self.frames_read}")
        t = rec.get("time")
        if isinstance(t, bool) or not isinstance(t, (int, float)):
            self._bad(f"frame 'time' must be a number, got {_brief(t)}")
        if t < self._last_time:
            self._bad(f"frame time {t!r} is before the previous frame's ({self._last_time!r})")
        self._last_time = t
        ch = rec.get("channels")
        if ch is not None:
            if not isinstance(ch, list):
                self._bad("frame 'channels' must be a list")
            if bool in set(map(type, ch)):
                c = next(i for i, v in enumerate(ch) if type(v) is bool)
                self._bad(f"channel {c} must be a number or null, got {_brief(ch[c])}")
            if self._channels is not None and len(ch) != self._channels:
                self._bad(f"frame has {len(ch)} channels, the skeleton has {self._channels}")
        pos = rec.get("positions")
        if pos is not None:
            if not isinstance(pos, list):
                self._bad("frame 'positions' must be a list")
            if self._positions is not None and len(pos) != self._positions:
                self._bad(f"frame has {len(pos)} positions, the header declares {self._positions}")
            bad = first_bad_position(pos)
            if bad is not None:
                self._bad(f"position {bad} must be null or [x, y, z] numbers, got {_brief(pos[bad])}")
        if ch is None and pos is None:
            self._bad("frame has neither 'channels' nor 'positions'")
        if pos is None and self._channels is None:  # channels mean nothing without a skeleton
            self._bad("frame has 'channels' but no 'positions', and the header has no skeleton")

    def batches(self, size: int) -> Iterator[list[dict]]:
        """Frames in lists of 1 to ``size``: each list ends when ``size`` is reached or
        when the next frame has not arrived yet, so a slow (realtime) source is passed
        on frame by frame while a file or a fast pipe is batched.

        Knowing "not arrived yet" needs a :class:`LineSource` as the file (any other
        file behaves like :meth:`chunks`). On truncation the frames before the cut
        are yielded first, then :class:`TruncatedStreamError` is raised.
        """
        return self._batches(size, getattr(self._fp, "has_line", None))

    def _batches(self, size: int, ready) -> Iterator[list[dict]]:
        batch: list[dict] = []
        try:
            for frame in self:
                batch.append(frame)
                if len(batch) >= size or (ready is not None and not ready()):
                    yield batch
                    batch = []
        except TruncatedStreamError:
            if batch:
                yield batch
            raise
        if batch:
            yield batch

    def chunks(self, size: int) -> Iterator[list[dict]]:
        """Frames in lists of exactly ``size`` (a short last list before the end), whatever
        has arrived; like :meth:`batches` otherwise, truncation included."""
        return self._batches(size, None)


def _brief(value, limit: int = 40) -> str:
    """A parsed JSON value quoted as JSON, cut to ``limit`` characters, for a message."""
    try:
        text = orjson.dumps(value).decode()
    except orjson.JSONEncodeError:  # nested deeper than orjson writes (255): say so briefly
        text = str(value)
    return text[:limit]


def first_bad_position(positions: list) -> int | None:
    """The index of the first entry of a frame's ``positions`` that is neither ``null``
    nor ``[x, y, z]`` numbers (``[null, 1, 2]``, ``[1, 2]``, ``true``…), else None.

    Every frame with positions passes here, so :func:`_all_positions_valid` runs
    first (about 1.7 µs for 40 markers, against 4 µs to parse the line); the
    entry is looked for only when something is wrong.
    """
    if _all_positions_valid(positions):
        return None
    return next(i for i, p in enumerate(positions) if p is not None and not _valid_position(p))


def _all_positions_valid(positions, F=float, I=int, L=list) -> bool:  # noqa: E741
    # the classes are locals, the triple is unpacked (a wrong length raises): JSON numbers
    # parse to float or int, never bool; a str or dict of three unpacks, then fails the class test
    try:
        for p in positions:
            if p is not None:
                x, y, z = p
                if not (p.__class__ is L and (x.__class__ is F or x.__class__ is I) and
                        (y.__class__ is F or y.__class__ is I) and (z.__class__ is F or z.__class__ is I)):
                    return False
    except (TypeError, ValueError):
        return False
    return True


def _valid_position(p) -> bool:
    return (p.__class__ is list and len(p) == 3
            and all(v.__class__ is float or v.__class__ is int for v in p))


def wait_readable(fd: int, timeout: float) -> bool:
    """Whether ``fd`` has something to read (data, or its end) within ``timeout`` seconds.
    ``poll``, where there is one: ``select`` cannot watch a descriptor from 1024 on (a
    ValueError; a process serving a thousand clients opens its device's socket past that)."""
    if hasattr(select, "poll"):
        poller = select.poll()
        poller.register(fd, select.POLLIN)
        return bool(poller.poll(max(0.0, timeout) * 1000.0))
    return bool(select.select([fd], [], [], timeout)[0])


class LineSource:
    """Lines from a file descriptor, able to tell whether a whole line is there already.

    ``readline`` blocks like a file's; ``has_line()`` never blocks: True when a
    complete line (or the end of the file) can be read at once, or when more than
    ``max_line`` bytes (the reader's limit, :func:`max_line_bytes`) of a line are
    held, so that a line without end costs at most the limit and one read block,
    and is refused as soon as it passes the limit. Wrap a pipe in it and hand it
    to :class:`StreamReader` to use :meth:`StreamReader.batches`.
    """

    def __init__(self, fd: int, read_size: int = 1 << 16, max_line: int | None = None):
        self._fd = fd
        self._buf = bytearray()
        self._pos = 0
        self._scan = 0  # no newline in _buf[_pos:_scan]: the next search starts at _scan
        self._eof = False
        self._read_size = read_size
        self._max_line = max_line_bytes() if max_line is None else max_line

    @classmethod
    def wrap(cls, fp):
        """A LineSource over ``fp``'s descriptor, or ``fp`` itself when it has none
        (``io.BytesIO``). Only before anything was read from ``fp``, and read the
        descriptor only through the LineSource from then on."""
        try:
            return cls(fp.fileno())
        except (AttributeError, OSError, ValueError):
            return fp

    def _fill(self) -> None:
        chunk = os.read(self._fd, self._read_size)
        if not chunk:
            self._eof = True
            return
        if self._pos:  # drop what was consumed; what is left is part of one line
            del self._buf[:self._pos]
            self._scan = max(0, self._scan - self._pos)
            self._pos = 0
        self._buf += chunk

    def _newline(self) -> int:
        """Where the next newline is, or -1; a byte is searched once however often this is
        asked while a long line arrives (linear, not quadratic, in the line's length)."""
        nl = self._buf.find(b"\n", max(self._scan, self._pos))
        self._scan = len(self._buf) if nl < 0 else nl
        return nl

    def readline(self, size: int = -1) -> bytes:
        while True:
            nl = self._newline()
            if nl >= 0:
                end = nl + 1
                break
            have = len(self._buf) - self._pos
            if self._eof or 0 <= size <= have:
                end = len(self._buf)
                break
            self._fill()
        if 0 <= size < end - self._pos:
            end = self._pos + size
        line = bytes(self._buf[self._pos:end])
        self._pos = end
        return line

    def _whole(self) -> bool:
        """A line, the end of the file, or more than the longest line a reader takes (which
        ``readline(max_line + 1)`` returns at once for the reader to refuse) is held."""
        return self._eof or self._newline() >= 0 or len(self._buf) - self._pos > self._max_line

    @property
    def held(self) -> int:
        """Bytes read and not yet returned: when ``has_line()`` is False, the start of a
        line whose rest has not come (0: nothing is held between lines)."""
        return len(self._buf) - self._pos

    def has_line(self) -> bool:
        if self._whole():
            return True
        try:
            readable = wait_readable(self._fd, 0)
        except (OSError, ValueError):  # cannot poll this descriptor: behave like a file
            return True
        if not readable:
            return False
        self._fill()
        return self._whole()


# --------------------------------------------------------------------------- writer

_DUMPS_OPTS = orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_APPEND_NEWLINE


def encode(record: dict) -> bytes:
    """One record as a line of bytes (``\\n`` included)."""
    return orjson.dumps(record, option=_DUMPS_OPTS)


class StreamWriter:
    """Writes the header at once, then frames, then :meth:`end`.

    ``flush_each=True`` flushes after every frame (a realtime source in a
    pipeline); otherwise the file's own buffering applies.
    """

    def __init__(self, fp: IO[bytes], header: Header, flush_each: bool = False):
        self._fp = fp
        self.header = header
        self.flush_each = flush_each
        self.frames_written = 0
        self.closed = False
        rate = header.frame_rate
        if not (isinstance(rate, (int, float)) and MIN_FRAME_RATE <= rate <= MAX_FRAME_RATE):
            # BVH's Frame Time 1e-320 made a rate of inf, written as null, refused by every reader
            raise StreamError(f"a frame rate of {rate!r} Hz cannot be written to a stream (from "
                              f"{MIN_FRAME_RATE:g} to {MAX_FRAME_RATE:g} Hz)", header.source or "<output>")
        line = encode(header_to_record(header))
        header_from_record(orjson.loads(line), header.source or "<output>", None)  # what a reader takes
        fp.write(line)
        if flush_each:
            fp.flush()

    def write(self, frame: dict) -> None:
        """Write one frame; ``index`` is set to the running count.

        ``type`` and ``index`` lead the record, as in the spec's examples,
        whatever order the frame's own keys are in. ``positions`` may be an
        ``(M, 3)`` array: a row with a NaN (a marker not seen) is written
        ``null``. ``channels`` may be an array: NaN is written ``null``.
        """
        pos = frame.get("positions")
        if pos is not None and pos.__class__ is not list:
            frame["positions"] = positions_for_record(pos)
        if "type" not in frame:  # a frame built by a driver or filter: put the keys first
            frame = {"type": "frame", "index": None, **frame}
        else:
            frame["type"] = "frame"
        frame["index"] = self.frames_written  # the stream's, whatever index the frame had
        self._fp.write(encode(frame))
        self.frames_written += 1
        if self.flush_each:
            self._fp.flush()

    def write_all(self, frames) -> None:
        for f in frames:
            self.write(f)

    def end(self, reason: str = "complete", **extra) -> None:
        if reason not in END_REASONS:
            raise ValueError(f"end reason must be one of {END_REASONS}")
        if self.closed:
            return
        rec = {"type": "end", "frames": self.frames_written, "reason": reason}
        rec.update(extra)
        self._fp.write(encode(rec))
        self._fp.flush()
        self.closed = True


_isfinite = np.isfinite


def positions_for_record(positions):
    """An ``(M, 3)`` array as the stream writes it: the array itself when every value
    is finite, else a list with ``None`` (``null``) for each row with a NaN (a marker
    not seen) or an infinity (JSON has none; orjson would write it ``null`` too)."""
    if _isfinite(positions).all():  # the common case in one C loop, no copy
        return positions
    pos = np.asarray(positions, dtype=np.float64)
    unseen = ~np.isfinite(pos).all(axis=-1)
    return [None if gone else row for row, gone in zip(pos.tolist(), unseen.tolist())]
