"""Adaptive Optics AOA: unnamed marker positions, one marker per line, frame after frame.

Layout (see docs/formats.md)::

    AOA File written by Seowon Pro Motion          <- optional comment line(s)
    frames = 1227	numarkers = 23	hz = 30         <- header, keys in any order
    -0.004	36.508	-0.087                         <- frame 0, marker 0: x y z
    ...                                            <- frames * markers lines

The marker-count key is ``nummarkers`` (Adaptive Optics), ``markers`` or
``numarkers`` (the 2007 paper's Fig. 9). A marker not seen is NaN in memory
and written as ``nan nan nan``; a line with a ``nan`` in any coordinate
reads back as a missing marker (all three NaN). Markers have no names.

``read(path) -> MarkerTake``, ``loads(text)``, ``write(take, path)``, ``dumps(take)``.
"""

from __future__ import annotations

import contextlib
import io
import os
import re

import numpy as np

from formats._source import COUNT, ChunkWriter, TextSink, binary_target, read_bytes as read_all, source_name, \
    writable_rate
from formats._text import AUTO, BOM, cut_in_a_line, decode, figure_size, line_count, number, parse_table, \
    whole_lines, write_rows, writer_precision
from formats.errors import FormatError, TruncatedFileError
from formats.model import MarkerTake
from formats.reader import Format

__all__ = ["Aoa", "read", "loads", "write", "dumps", "Writer"]

_PAIR = re.compile(r"([A-Za-z_]+)\s*=\s*(\S*)")
_KEYS = {"frames": "frames", "nummarkers": "markers", "numarkers": "markers",
         "markers": "markers", "num_markers": "markers", "hz": "hz"}
_INT = re.compile(r"[0-9]+")
HEADER_SEARCH_LINES = 10  # comment lines allowed before the header line


def read(source, name=None, partial: str = "no") -> MarkerTake:
    """An AOA file (path, or binary/text file object) as a ``MarkerTake``; ``partial="yes"``:
    a file cut short gives the whole frames it holds, with a note in ``metadata["notes"]``."""
    return loads(read_all(source), source_name(source, name), partial == "yes")


def loads(data: bytes | str, name: str = "<string>", partial: bool = False) -> MarkerTake:
    if isinstance(data, str):
        data = data.encode("utf-8")
    if data.startswith(BOM):
        data = data[len(BOM):]
    lines = io.BytesIO(data)
    frames, markers, hz, meta, line = _head(lines.readline, name)
    pos = lines.tell()
    body = memoryview(data)[min(pos, len(data)):]
    notes = []
    if partial and cut_in_a_line(body):
        body = whole_lines(body)  # a last line cut in the middle is no marker
    rows, excess = _marker_lines(body, frames, markers, 0, name, line + 1)
    if partial and markers and len(rows) < frames * markers:
        held = len(rows) // markers
        notes.append(f"{name}: the file holds {held} of the {frames} frames its header promises "
                     "(read with --partial)")
        rows, frames = rows[:held * markers], held
    if excess is not None:
        raise _excess(frames, markers, name, excess)
    if len(rows) < frames * markers:
        raise _short(frames, markers, len(rows), name, line + line_count(body))
    if notes:
        meta["notes"] = notes
    return _take(rows, frames, markers, hz, meta)


def _declared(frames, markers, hz, meta):
    """The Header of an AOA file's header line (the frame count it declares)."""
    return _take(np.empty((0, 3)), 0, markers, hz, meta).header().replace(frame_count=frames)


def _chunks(source, size: int, path: str, heard=None):
    """``heard``: called with the file's Header once its header line is read."""
    from formats._source import line_blocks, rows_in_chunks
    from formats._text import use_kernel

    with _open_past_bom(source) as fp:
        frames, markers, hz, meta, line = _head(fp.readline, path)
        if heard is not None:
            heard(_declared(frames, markers, hz, meta))
        jit = use_kernel(os.fstat(fp.fileno()).st_size)
        need = frames * markers
        state = {"rows": 0, "at": line + 1}  # rows read; the file line the next block starts at

        def tables():
            for block in line_blocks(fp):
                rows, excess = _marker_lines(block, frames, markers, state["rows"], path, state["at"], jit)
                if excess is not None:
                    raise _excess(frames, markers, path, excess)
                state["rows"] += len(rows)
                state["at"] += line_count(block)
                yield rows
            if state["rows"] < need:
                raise _short(frames, markers, state["rows"], path, state["at"] - 1)

        if not markers:  # frames of nothing: the lines are checked (any is one too many), then cut
            for _ in tables():
                pass
            for lo in range(0, max(frames, 1), size):
                yield _take(np.empty((0, 3)), min(size, frames - lo), 0, hz, dict(meta))
            return
        for rows in rows_in_chunks(tables(), size * markers, np.empty((0, 3))):
            yield _take(rows, len(rows) // markers, markers, hz, dict(meta))


def _head(readline, name: str):
    """``(frames, markers, hz, metadata, line)``: the header found among the first lines
    ``readline`` gives (comments before it kept in ``metadata``), ``line`` its number."""
    comments = []
    header = None
    line = 0
    while header is None:
        raw = readline() if line < HEADER_SEARCH_LINES else b""
        if not raw:
            raise FormatError("expected a header line 'frames = N nummarkers = M hz = R'",
                              name, max(line, 1))
        text = decode(raw.rstrip(b"\n")).strip()
        line += 1
        header = _header(text, name, line)
        if header is None and text:
            comments.append(text)
    frames, markers, hz = header
    meta = {"comment": comments[0]} if len(comments) == 1 else (
        {"comment": "\n".join(comments)} if comments else {})
    return frames, markers, hz, meta, line


def _take(rows, frames: int, markers: int, hz: float, meta: dict) -> MarkerTake:
    positions = rows.reshape(frames, markers, 3)
    missing = np.isnan(positions).any(axis=2)
    positions[missing] = np.nan
    return MarkerTake(positions, hz, names=None, units=None, metadata=meta)


def _marker_lines(data, frames: int, markers: int, done: int, name: str, line: int, jit=None):
    """``parse_table`` of the marker lines in ``data`` (``done`` read before it). A last line
    without its newline that does not parse, after fewer whole lines than the header
    promises, is the file cut short in the middle of a line: :func:`_short` (exit 1)."""
    need = frames * markers - done
    try:
        return parse_table(data, 3, need, name, line, allow_nan=True, what="marker line", jit=jit)
    except FormatError:
        if not cut_in_a_line(data):
            raise
        whole = whole_lines(data)  # a bad line before the cut is raised here
        rows, excess = parse_table(whole, 3, need, name, line, allow_nan=True, what="marker line", jit=jit)
        if excess is not None or len(rows) >= need:
            raise
        raise _short(frames, markers, done + len(rows), name, line + line_count(whole)) from None


def _excess(frames: int, markers: int, name: str, line: int) -> FormatError:
    return FormatError(f"more marker lines than frames = {frames} x markers = {markers}", name, line)


def _short(frames: int, markers: int, rows: int, name: str, line: int) -> TruncatedFileError:
    return TruncatedFileError(f"frames = {frames} x markers = {markers} needs {frames * markers} "
                              f"marker lines, the file has {rows}", name, line,
                              held=rows // markers if markers else 0, promised=frames)


@contextlib.contextmanager
def _open_past_bom(source):
    """The file at the path ``source``, opened binary, past a UTF-8 byte order mark (looked
    at without a seek: the file may be a FIFO)."""
    with open(source, "rb") as fp:
        if fp.peek(len(BOM))[:len(BOM)] == BOM:
            fp.read(len(BOM))
        yield fp


def _header(text: str, name: str, line: int):
    """``(frames, markers, hz)`` if ``text`` is the header line, else None."""
    pairs = {}
    for key, value in _PAIR.findall(text):
        k = _KEYS.get(key.lower())
        if k is not None:
            pairs[k] = value
    if not pairs:
        return None
    if len(pairs) < 3:
        if "frames" in pairs or "hz" in pairs:
            missing = [k for k in ("frames", "markers", "hz") if k not in pairs]
            raise FormatError(f"header line lacks {', '.join(missing)} "
                              "(expected frames = N nummarkers = M hz = R)", name, line)
        return None
    for key in ("frames", "markers"):
        if not _INT.fullmatch(pairs[key]):
            raise FormatError(f"expected {key} = <count>, got {pairs[key]!r}", name, line)
    hz = number(pairs["hz"], name, line, "hz = <rate>")
    if hz <= 0:
        raise FormatError(f"hz must be positive, got {pairs['hz']!r}", name, line)
    return int(pairs["frames"]), int(pairs["markers"]), hz



def dumps(take: MarkerTake, precision: int | str | None = AUTO) -> str:
    """AOA text of ``take``: ``precision`` decimals (default ``AUTO``: as many as keep a round
    trip within 1e-9 of the figure's size, ``formats._text.writer_precision``; None: exact
    repr); NaN as ``nan``."""
    buf = io.StringIO()
    write(take, buf, precision)
    return buf.getvalue()


def write(take: MarkerTake, target, precision: int | str | None = AUTO) -> None:
    """Write ``take`` to a path or a text/binary file object."""
    with binary_target(target) as (fp, name):
        w = Writer(fp, take, take.frame_count, precision, name)
        w.write(take)
        w.finish()


def _rate(hz: float) -> str:
    return str(int(hz)) if float(hz).is_integer() else repr(float(hz))


class Writer(ChunkWriter):
    """AOA frames a chunk at a time (:class:`formats._source.ChunkWriter`): ``take`` gives
    the header's marker count, rate and comment; ``frames`` the count (None: patched);
    ``size`` the whole take's ``formats._text.figure_size`` (None: ``take``'s)."""

    def __init__(self, fp, take: MarkerTake, frames: int | None = None, precision: int | str | None = AUTO,
                 name: str | None = None, size: float | None = None):
        super().__init__(fp, frames, name)
        pos = self._positions(take)
        # AUTO: the decimals the figure's size needs (``size``: the whole take's, when ``take`` is its first chunk)
        self.precision = writer_precision(precision, figure_size(pos) if size is None else size)
        writable_rate(take.frame_rate, name, "hz =")
        comment = str(take.metadata.get("comment") or "AOA file written by mocapctl")
        comment = " ".join(comment.split()) or "AOA file written by mocapctl"
        if _PAIR.search(comment):
            comment = comment.replace("=", ":")  # a comment must not look like the header
        self.markers = pos.shape[1]
        self.sink = TextSink(fp)
        self.write_header(f"{comment}\nframes = {COUNT}\tnummarkers = {self.markers}\t"
                          f"hz = {_rate(take.frame_rate)}\n")

    def _positions(self, take) -> np.ndarray:
        pos = np.asarray(take.positions, dtype=np.float64)
        if pos.ndim != 3 or pos.shape[2] != 3:
            raise FormatError(f"positions must be (frames, markers, 3), got {pos.shape}", self.name)
        return pos

    def write(self, take: MarkerTake) -> None:
        pos = self._positions(take)
        if pos.shape[1] != self.markers:
            raise FormatError(f"{pos.shape[1]} markers in an AOA of {self.markers}", self.name)
        if np.isinf(pos).any():
            raise FormatError("cannot write infinite marker positions to AOA", self.name)
        # NaN formats as "nan" (with %f and repr alike): a missing marker is "nan\tnan\tnan".
        write_rows(self.sink, pos.reshape(-1, 3), self.precision, sep="\t")
        self.done += pos.shape[0]


class Aoa(Format):
    """An AOA file as ``formats.File`` reads it: ``read()`` (:func:`read`), ``header()`` from
    its header line, ``chunks(size)`` its marker lines read a block at a time; ``partial=yes``:
    read whole."""

    def read(self) -> MarkerTake:
        return read(self.source, self.name, **self.options)

    def read_header(self):
        """The file's :class:`~formats.model.Header` from its header line (the frame count it
        declares); no marker line read."""
        if self.partial:
            return super().read_header()
        with _open_past_bom(self.source) as fp:
            return _declared(*_head(fp.readline, self.name)[:4])

    def chunks(self, size: int):
        """The take of an AOA file (a path) as MarkerTakes of up to ``size`` frames, in order,
        its marker lines read a block at a time (bounded memory) by the one table parser
        (``formats._text.parse_table``); together they are the take ``read`` gives, and a bad
        line, too many or too few lines are the errors ``read`` gives (raised when reading
        reaches them, after the chunks before)."""
        if self.partial:
            return super().chunks(size)
        return _chunks(self.source, size, self.name, self._heard)

    write = staticmethod(write)
    Writer = Writer
