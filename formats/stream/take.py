"""A whole take in and out of the frame stream, and any take read as a stream of frames.

``read(fp)`` reads a stream to its end into the one take model: a
:class:`~formats.model.Motion` when its frames carry joint channels (with the
world positions they also carry, if any), else a
:class:`~formats.model.MarkerTake`. ``write(take, fp)`` writes one.
:class:`TakeReader` is the other direction: a take already in memory (any file
``formats.open`` reads) offered with the interface of
:class:`~formats.stream.codec.StreamReader`, for what works on records: the
filters (``mocapctl.filters``) and ``serve``, which take a file as readily as a
stream. What works on arrays (``render``, ``view``) reads a file's chunks as
arrays (``File.chunks``) and makes no records of them.
"""

from __future__ import annotations

import gc
import itertools
from contextlib import contextmanager
from typing import Iterator

import numpy as np

from formats.model import Header, MarkerTake, Motion
from formats.reader import Format
from formats.stream.arrays import channels_array, frame_record, frames_of, positions_array
from formats.stream.codec import StreamError, StreamReader, StreamWriter, TruncatedStreamError

CHUNK = 4096  # frames turned into arrays at a time


@contextmanager
def _no_cyclic_gc():
    """Parsed records are trees of dicts and lists, freed by reference counting; without this,
    holding a batch of thousands alive makes the cyclic collector re-scan them over and over
    (measured: the stream parse 4x slower)."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def take_of(header: Header, channels: np.ndarray | None, positions: np.ndarray | None,
            name: str = "<stream>") -> Motion | MarkerTake:
    """The take a header and its frames' arrays make (a Motion if there are channels)."""
    meta = {"source": header.source} if header.source else {}
    if channels is None and positions is None:  # no frames: an empty take of the header's kind
        if header.skeleton is not None and header.markers is None:
            channels = np.zeros((0, header.channel_count))
        elif header.position_count:
            positions = np.zeros((0, header.position_count, 3))
        else:
            raise StreamError("the stream has neither joint channels nor positions", name)
    if positions is not None and channels is not None and len(positions) != len(channels):
        positions = None  # some frames had no positions: keep the channels
    if channels is not None and header.skeleton is not None:
        return Motion(header.skeleton, channels, 1.0 / header.frame_rate, header.units, meta,
                      positions=positions, up=header.up, forward=header.forward)
    if positions is None:
        raise StreamError("the stream's frames carry no positions and its header no skeleton", name)
    names = header.names or None
    skeleton = header.skeleton if header.skeleton is not None and len(header.skeleton) == positions.shape[1] else None
    return MarkerTake(positions, header.frame_rate, names, header.units, meta, skeleton=skeleton,
                      up=header.up, forward=header.forward)


def read_frames(reader) -> Motion | MarkerTake:
    """Every frame of ``reader`` (a StreamReader or TakeReader) as one take.

    A truncated stream raises :class:`TruncatedStreamError` after reading what
    arrived, with that take in its ``partial`` attribute.
    """
    with _no_cyclic_gc():
        return _read_frames(reader)


def _read_frames(reader):
    h, name = reader.header, reader.name
    chan_parts, pos_parts = [], []
    has_channels = has_positions = False
    count = h.position_count or None

    def done():
        return take_of(h, np.concatenate(chan_parts) if chan_parts else None,
                       np.concatenate(pos_parts) if pos_parts else None, name)

    try:
        for batch in reader.chunks(CHUNK):
            has_channels = has_channels or batch[0].get("channels") is not None
            has_positions = has_positions or batch[0].get("positions") is not None
            if h.skeleton is not None and has_channels:
                chan_parts.append(channels_array(batch, h.channel_count, name))
            if has_positions:
                if count is None:
                    count = len(batch[0]["positions"])
                pos_parts.append(positions_array(batch, count, name))
    except TruncatedStreamError as e:  # what arrived, for --partial
        e.partial = done()
        raise
    return done()


def read(source, name: str | None = None) -> Motion | MarkerTake:
    """A stream (binary file object or path) read whole into a Motion or MarkerTake."""
    from formats._source import open_binary, source_name

    fp, close = open_binary(source)
    try:
        return read_frames(StreamReader(fp, source_name(source, name)))
    finally:
        if close:
            fp.close()


def read_header(source, name: str | None = None) -> Header:
    """The header record of a stream (path or binary file object); no frame is read."""
    from formats._source import open_binary, source_name

    fp, close = open_binary(source)
    try:
        return StreamReader(fp, source_name(source, name)).header
    finally:
        if close:
            fp.close()


def write(take: Motion | MarkerTake, target, source: str | None = None) -> None:
    """Write a take as a complete stream to a binary file object or a path (exactly: a
    stream has no ``precision``; every float is written bit for bit). ``source`` (default
    the take's ``metadata["source"]``) goes into the header."""
    from formats._source import open_target

    with open_target(target) as fp:
        writer = StreamWriter(fp, take.header(source))
        for batch in frames_of(take):
            writer.write_all(batch)
        writer.end("complete")


class TakeReader:
    """A take in memory read as a stream: what :class:`StreamReader` offers, from arrays.

    For the record-based consumers only (the filters, ``serve``): inside a process, stages
    that work on arrays take ``File.chunks(n)`` and never come through here.

    ``header``, ``name``, iteration over frame dicts (``channels`` and
    ``positions`` as numpy rows, NaN for unseen markers), ``batches(n)`` and
    ``chunks(n)``, ``end``/``end_reason`` once the frames ran out, ``frames_read``.
    """

    def __init__(self, take: Motion | MarkerTake, name: str, source: str | None = None, rest=(),
                 header: Header | None = None):
        self.take = take
        self.name = name
        self.header = take.header(source) if header is None else header
        self.rest = rest  # more takes, the frames after ``take``'s (a file read a chunk at a time)
        self.frames_read = 0
        self.end: dict | None = None
        self.line = None

    @property
    def end_reason(self) -> str:
        return (self.end or {}).get("reason", "complete")

    def chunks(self, size: int) -> Iterator[list[dict]]:
        done = 0  # frames before the current take
        zero = None  # the first frame's time as read, for takes that carry their times
        for take in itertools.chain((self.take,), self.rest):
            channels = take.channels if isinstance(take, Motion) else None
            positions, rate = take.positions, take.frame_rate
            times = None if isinstance(take, Motion) else take.times
            if times is not None and zero is None and len(times):
                zero = times[0]
            for lo in range(max(0, self.frames_read - done), take.frame_count, max(1, size)):
                hi = min(take.frame_count, lo + size)
                n = self.frames_read
                # "type" and "index" first, as a parsed stream frame has them (and the writer keeps);
                # time is the index in the whole take over the rate, as frame_records gives (or
                # the time as read, from the first frame's, where the take carries its times)
                batch = [{"type": "frame", "index": n + k,
                          **frame_record((done + i) / rate if times is None else float(times[i] - zero),
                                         None if channels is None else channels[i],
                                         None if positions is None else positions[i])}
                         for k, i in enumerate(range(lo, hi))]
                self.frames_read += len(batch)
                yield batch
            done += take.frame_count
        self.end = {"type": "end", "frames": self.frames_read, "reason": "complete"}

    batches = chunks

    def __iter__(self) -> Iterator[dict]:
        for batch in self.chunks(256):
            yield from batch


class Stream(Format):
    """A stream (a path, or a binary file object: stdin) as ``formats.File`` reads it:
    ``read()`` (:func:`read`), ``header()`` its header record (the one :meth:`chunks` read,
    once it started), ``chunks(size)`` its frames as takes, as they arrive."""

    def read(self) -> Motion | MarkerTake:
        return read(self.source, self.name)

    def read_header(self) -> Header:
        if self.kept is not None:
            return self.kept.header()
        return read_header(self.source, self.name)

    def chunks(self, size: int):
        from formats._source import open_binary

        fp, close = open_binary(self.source)
        try:
            reader = StreamReader(fp, self.name)
            h = reader.header
            self._heard(h)
            count = h.position_count or None
            empty = True
            for batch in reader.chunks(size):
                empty = False
                channels = (channels_array(batch, h.channel_count, self.name)
                            if h.skeleton is not None and batch[0].get("channels") is not None else None)
                positions = None
                if batch[0].get("positions") is not None:
                    count = count or len(batch[0]["positions"])
                    positions = positions_array(batch, count, self.name)
                yield take_of(h, channels, positions, self.name)
            if empty:
                yield take_of(h, None, None, self.name)
        finally:
            if close:
                fp.close()

    write = staticmethod(write)
