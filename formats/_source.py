"""Opening what a reader is given (a path or a binary file object) and naming it in errors."""

from __future__ import annotations

import contextlib
import io
import math
import os


def source_name(source, name: str | None = None) -> str:
    """What error messages call ``source``: ``name`` if given, else its path or ``<input>``."""
    if name:
        return name
    if isinstance(source, (str, os.PathLike)):
        return os.fspath(source)
    return str(getattr(source, "name", None) or "<input>")


def read_bytes(source) -> bytes:
    """All bytes of a path or of a binary file object (read from its current position)."""
    if isinstance(source, (str, os.PathLike)):
        with open(source, "rb") as fp:
            return fp.read()
    data = source.read()
    if isinstance(data, str):
        data = data.encode("utf-8")
    return bytes(data)


def open_binary(source):
    """``(binary file object, close_it)`` for a path or a (binary or text) file object."""
    if isinstance(source, (str, os.PathLike)):
        return open(source, "rb"), True
    if isinstance(source, io.TextIOBase):
        return io.BytesIO(source.read().encode("utf-8")), True
    return source, False


def target_name(target) -> str:
    """What a writer's error messages call ``target``."""
    return source_name(target)


@contextlib.contextmanager
def open_target(target):
    """A binary file to write to: ``target`` itself if it is a file object, else the opened path."""
    if isinstance(target, (str, os.PathLike)):
        with open(target, "wb") as fp:
            yield fp
    else:
        yield target


def marker_table(take, target) -> tuple:
    """``(positions (F, M, 3) float64, names)`` of a MarkerTake about to be written.

    Names default to ``M1``, ``M2``, …; a wrong shape or name count is a
    FormatError naming ``target``.
    """
    import numpy as np

    from formats.errors import FormatError

    pos = np.asarray(take.positions, dtype=np.float64)
    if pos.ndim != 3 or pos.shape[2] != 3:
        raise FormatError(f"positions must be (frames, markers, 3), not {pos.shape}", target_name(target))
    markers = pos.shape[1]
    names = list(take.names) if take.names else [f"M{i + 1}" for i in range(markers)]
    if len(names) != markers:
        raise FormatError(f"{len(names)} names for {markers} markers", target_name(target))
    return pos, names


def writable_rate(rate, target, field: str) -> float:
    """``rate`` (a take's frame rate) as a float for a header's ``field``; a FormatError
    naming ``target`` unless it is positive and finite, so that no writer writes a file its
    reader refuses (a one-row CSV has no time step, so no rate: ``?rate=`` gives one)."""
    from formats.errors import FormatError

    value = float(rate)
    if not math.isfinite(value) or value <= 0:
        raise FormatError(f"cannot write {field} {value!r}: the take's frame rate must be positive "
                          "(a one-row CSV has none: give it, e.g. 'take.csv?rate=120')", target_name(target))
    return value


COUNT = "\x00frames\x00"  # where a header being written holds the frame count
COUNT_WIDTH = 12  # a placeholder's width: room for any count
ROWS = 256  # rows of text formatted at a time by writers that build them as one string


class ChunkWriter:
    """What a format's ``Writer`` builds on: a header holding the frame count, then the
    frames, a chunk (a take of a few frames) at a time, in bounded memory.

    ``frames``: the count if known (the input's header said it), written as it is; None:
    a placeholder of spaces, patched in place by :meth:`finish` (the file must be
    seekable: a file, as the temporary one of an atomic output). ``write(take)`` writes
    the next frames; ``finish()`` after the last. A format's whole-take ``write`` is one
    ``write`` and ``finish``, so both paths write the same bytes.
    """

    def __init__(self, fp, frames: int | None, name: str):
        self.fp = fp
        self.frames = frames
        self.name = name
        self.done = 0  # frames written
        self._fields: list[int] = []
        self._width = 0

    markers = 0  # a marker format's: how many each frame holds

    def text(self, s: str) -> None:
        self.fp.write(s.encode("utf-8"))

    def positions(self, take, what: str):
        """A chunk's ``(n, M, 3)`` positions (:func:`marker_table`), M checked against the header's."""
        from formats.errors import FormatError

        pos, _ = marker_table(take, self.name)
        if pos.shape[1] != self.markers:
            raise FormatError(f"{pos.shape[1]} markers in {what} of {self.markers}", self.name)
        return pos

    def write_header(self, text: str) -> None:
        """``text`` (UTF-8) with every :data:`COUNT` replaced by the count or a placeholder."""
        field = str(self.frames) if self.frames is not None else " " * COUNT_WIDTH
        self._width = len(field)
        start = self.fp.tell() if self.frames is None else 0
        parts = text.split(COUNT)
        out = bytearray()
        for i, part in enumerate(parts):
            out += part.encode("utf-8")
            if i < len(parts) - 1:
                self._fields.append(start + len(out))
                out += field.encode("ascii")
        self.fp.write(bytes(out))

    def finish(self) -> None:
        from formats.errors import FormatError

        if self.frames is not None:
            if self.done != self.frames:
                raise FormatError(f"the input declared {self.frames} frames but {self.done} came", self.name)
            return
        digits = str(self.done)
        if len(digits) > self._width:
            raise FormatError(f"{self.done} frames do not fit the header's count", self.name)
        end = self.fp.tell()
        for at in self._fields:
            self.fp.seek(at)
            self.fp.write(digits.ljust(self._width).encode("ascii"))
        self.fp.seek(end)


class TextSink:
    """``write(str)`` onto a binary file (for ``formats._text.write_rows``)."""

    def __init__(self, fp):
        self.fp = fp

    def write(self, s: str) -> None:
        self.fp.write(s.encode("utf-8"))


@contextlib.contextmanager
def binary_target(target):
    """``(binary file, name)`` to write to: a path, a binary file object, or a text one
    (written to memory, then to it as text: for ``dumps`` and callers that pass StringIO)."""
    if isinstance(target, io.TextIOBase):
        buf = io.BytesIO()
        yield buf, target_name(target)
        target.write(buf.getvalue().decode("utf-8"))
    else:
        with open_target(target) as fp:
            yield fp, target_name(target)


#: bytes a chunked text reader reads at a time (whole lines of them are parsed at once)
TEXT_BLOCK = 1 << 22


def line_blocks(fp, crlf: bool = False, block: int | None = None):
    """The rest of the binary file ``fp`` as ``bytes`` of whole lines, a block of about
    ``block`` bytes (:data:`TEXT_BLOCK`) at a time, in order (the last may lack its newline;
    a line longer than a block comes whole). ``crlf``: CRLF and a lone CR become ``\\n``,
    as a reader that normalises the whole file first sees them (a CR at a block's end waits
    for the next block, which may start with its LF)."""
    block = block or TEXT_BLOCK
    rest = b""
    while True:
        data = fp.read(block)
        if not data:
            break
        data = rest + data
        if crlf:
            held = data.endswith(b"\r")
            if held:
                data = data[:-1]
            if b"\r" in data:
                data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
            if held:
                data += b"\r"
        cut = data.rfind(b"\n") + 1
        if not cut:
            rest = data
            continue
        rest = data[cut:]
        yield data[:cut]
    if crlf and rest.endswith(b"\r"):
        rest = rest[:-1] + b"\n"
    if rest:
        yield rest


def rows_in_chunks(tables, rows: int, empty):
    """Arrays of exactly ``rows`` rows (the last fewer; ``empty``, a 0-row array, when there
    are none at all) cut from the consecutive arrays ``tables`` (joined along the first
    axis), holding no more than a chunk and a table at a time."""
    import numpy as np

    pending: list = []
    held = 0
    given = False
    for t in tables:
        pending.append(t)
        held += len(t)
        while held >= rows:
            joined = pending[0] if len(pending) == 1 else np.concatenate(pending)
            yield joined[:rows]
            given = True
            pending, held = [joined[rows:]], held - rows
    if held:
        yield np.concatenate(pending)
    elif not given:
        yield empty


def drain(parts):
    """What the generator ``parts`` returns, once run to its end (what it yields dropped)."""
    while True:
        try:
            next(parts)
        except StopIteration as end:
            return end.value


class Scan:
    """What a first pass over a text table found, that the take's first chunk must say
    though only the whole file tells (the rate a Time column shows, counts): ``frames``,
    ``take`` (no frames: the rate, names, units and metadata ``read`` gives) and
    ``extra`` (the reader's own, for its chunks)."""

    def __init__(self, frames: int, take, **extra):
        self.frames = frames
        self.take = take
        self.extra = extra

    def header(self):
        return self.take.header().replace(frame_count=self.frames)

    def settle(self, chunk, first: bool):
        """``chunk``, as a format's ``read_once`` gave it before its pass was over (the rate,
        up axis and metadata its header declares), as ``read_chunks`` gives it after the
        pass: the rate, axes and metadata the whole file says (the notes on the ``first``
        chunk only), its times where they are uneven."""
        from dataclasses import replace

        meta = dict(self.take.metadata)
        if not first:
            meta.pop("notes", None)
        if "source" in chunk.metadata:
            meta["source"] = chunk.metadata["source"]
        return replace(chunk, frame_rate=self.take.frame_rate, up=self.take.up, forward=self.take.forward,
                       metadata=meta, times=chunk.times if self.extra.get("uneven") else None)
