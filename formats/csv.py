"""CSV of positions: one row per frame, ``time`` then ``<name>_x,<name>_y,<name>_z``.

::

    time,LASI_x,LASI_y,LASI_z,RASI_x,RASI_y,RASI_z
    0.000000,617.247620,1055.275020,170.781980,,,
    0.016667,...

An empty cell is a position not known in that frame (NaN). The header row is
written with Python's ``csv`` quoting, so marker names may hold commas; the
numbers are parsed in bulk (``np.loadtxt``). CSV declares no units and no frame
rate: ``read`` infers the rate from the time column (``rate=`` overrides
it) and returns ``units=None`` unless ``units=`` is given.

CSV holds marker positions (``MarkerTake``); a Motion is turned into joint
positions by forward kinematics before it is written (the convert command does).
"""

from __future__ import annotations

import csv as _csv
import io
import re

import numpy as np

from formats._source import ROWS, ChunkWriter, marker_table, open_target, read_bytes, source_name, target_name
from formats._text import AUTO, TimeColumn, figure_size, locate_bad_cell, printed_decimals, ranked, step_rate, \
    uneven_note, writer_precision
from formats.errors import FormatError
from formats.model import MarkerTake
from formats.reader import ScannedFormat

# What np.loadtxt reads as a number (nan: an unseen marker; inf is refused later).
_EMPTY_CELL = re.compile(r"(^|,)[ ]*(?=,|$)", re.M)
_AXES = ("_x", "_y", "_z")


def read(source, name: str | None = None, rate: float | None = None,
         units: str | None = None) -> MarkerTake:
    """Read a positions CSV into a MarkerTake; FormatError (file:line) on bad input.

    ``rate``: frames per second (default: from the time column); ``units``: what the
    numbers are in (CSV does not say)."""
    path = source_name(source, name)
    data = read_bytes(source)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise FormatError("not UTF-8 text", path, 1) from None
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    head, _, body = text.partition("\n")
    names = _head(head, path)
    table, numbers, rows = _table(body, 2, 1 + 3 * len(names), path)
    time = table[:, 0]
    times = TimeColumn()
    times.add(time, lambda i: numbers[i])
    metadata = {"start_time": float(time[0])} if len(time) else {}
    frame_rate, uneven = _rate(rate, times, _decimals(rows), path, lambda: [time], metadata)
    positions = table[:, 1:].reshape(len(table), len(names), 3)
    return MarkerTake(positions=positions, frame_rate=float(frame_rate), names=names,
                      units=units, metadata=metadata, times=time.copy() if uneven else None)


def _head(head: str, path: str) -> list[str]:
    """The marker names of the header row ``head``; FormatError (line 1) if it is no header."""
    try:
        cells = next(_csv.reader([head]))
    except (StopIteration, _csv.Error):
        raise FormatError("no header row", path, 1) from None
    cells = [c.strip() for c in cells]
    while cells and not cells[-1]:
        cells.pop()
    if not cells or cells[0].lower() != "time":
        raise FormatError("the header row must start with 'time'", path, 1)
    coords = cells[1:]
    if len(coords) % 3:
        raise FormatError(f"{len(coords)} position columns is not a multiple of 3", path, 1)
    names = []
    for i in range(0, len(coords), 3):
        triple = coords[i:i + 3]
        base = triple[0][:-2]
        if any(not c.lower().endswith(a) or c[:-2] != base for c, a in zip(triple, _AXES)) or not base:
            raise FormatError(f"columns {', '.join(triple)} are not <name>_x,<name>_y,<name>_z",
                              path, 1)
        names.append(base)
    return names


def _table(body: str, first_line: int, columns: int, path: str):
    """``(table, numbers, rows)`` of the rows in ``body`` (whole lines, the first file line
    ``first_line``): the ``(rows, columns)`` numbers, empty cells NaN, the file line of each
    row and its text; FormatError naming the line at fault (:func:`formats._text.ranked`:
    which kind of fault a whole read reports first)."""
    lines = body.split("\n")
    numbers = [i + first_line for i, ln in enumerate(lines) if ln.strip()]
    rows = []
    if numbers:
        rows_text = "\n".join(lines[n - first_line].rstrip(" ") for n in numbers)
        rows_text = _EMPTY_CELL.sub(r"\1nan", rows_text)
        rows = rows_text.split("\n")
        counts = np.fromiter((r.count(",") + 1 for r in rows), dtype=np.int64, count=len(rows))
        bad = np.flatnonzero(counts != columns)
        if len(bad):
            i = int(bad[0])
            raise ranked(FormatError(f"{counts[i]} cells, but the header names {columns}", path, numbers[i]), 0)
        try:
            table = np.loadtxt(io.StringIO(rows_text), delimiter=",", dtype=np.float64, ndmin=2,
                               comments=None)
        except ValueError:
            raise ranked(locate_bad_cell(rows, numbers, path, ","), 1) from None
    else:
        table = np.empty((0, columns))
    if np.isinf(table).any():
        i = int(np.argmax(np.isinf(table).any(axis=1)))
        raise ranked(FormatError("numbers must be finite (an empty cell is a position not known)", path,
                                 numbers[i]), 2)
    time = table[:, 0]
    if not np.all(np.isfinite(time)):
        i = int(np.argmax(~np.isfinite(time)))
        raise ranked(FormatError("time must be a number", path, numbers[i]), 3)
    return table, numbers, rows


def _decimals(rows) -> int | None:
    """How many decimals the time column prints, from its first rows' texts."""
    return printed_decimals(r.partition(",")[0] for r in rows[:TIME_SAMPLE])


TIME_SAMPLE = 200  # rows whose time cells say how many decimals the column prints


def _rate(rate: float | None, times: TimeColumn, decimals: int | None, path: str, again,
          metadata: dict) -> tuple[float, bool]:
    """``(frame rate, uneven)``: ``rate`` if given, else the time column's (``times``, read;
    ``again()`` its times once more, in blocks): evenly spaced to the digits printed, that
    rate exactly (60, not 59.9988); else, a column that steps unevenly, the rate of its
    typical step (:func:`formats._text.step_rate`) and ``uneven`` true: the frames keep their
    times as read (a note in ``metadata`` says so). FormatError where it does not increase."""
    if rate is not None:
        return rate, False
    times.check("time must increase from row to row", path)
    if times.n < 2:
        return 0.0, False
    found = times.even_rate(decimals, again)
    if found is not None:
        return found, False
    column = np.concatenate(list(again()))  # 8 bytes a frame
    typical = step_rate(column, decimals)
    metadata.setdefault("notes", []).append(uneven_note(column, typical, column="the time column"))
    return typical, True


def scan(source, name: str | None = None, rate: float | None = None, units: str | None = None):
    """A first pass over a CSV file (a path), a block of lines at a time (bounded memory):
    every row checked as ``read`` checks it (the same error for bad input), the frames
    counted, the rate found from the time column unless ``rate`` is given (another pass over
    it; the median step of an uneven column holds the column, 8 bytes a frame). A
    :class:`formats._source.Scan` for :func:`read_chunks`."""
    from formats._source import drain

    with open(source, "rb") as fp:
        return drain(_pass(fp, source_name(source, name), rate, units))


def read_once(source, size: int = 4096, name: str | None = None, rate: float | None = None,
              units: str | None = None):
    """:func:`read_chunks` and :func:`scan` in one read of the file: the chunks (the rate
    ``rate`` gives, else 0 until the time column is read; each row's time), then
    :func:`scan`'s :class:`formats._source.Scan` as the generator's return value
    (``Scan.settle`` makes a chunk what :func:`read_chunks` gives). An error ``read`` raises
    comes once the rows before it were given; the time column is held (8 bytes a frame)
    instead of read again."""
    with open(source, "rb") as fp:
        return (yield from _pass(fp, source_name(source, name), rate, units, size))


def _pass(fp, path: str, rate: float | None, units: str | None, size: int | None = None):
    """:func:`scan`'s pass over ``fp``, yielding the chunks of ``size`` frames on the way
    (None: none, and the time column read again where it must be); returns the Scan."""
    from formats._source import Scan, rows_in_chunks
    from formats._text import FirstError

    errors = FirstError()
    times = TimeColumn()
    sample: list[str] = []
    held: list = []  # the time column, when the chunks are given (read_once)
    seen = {"names": None, "frames": 0, "start": None}
    parts = _blocks(fp, path)  # a block that is no UTF-8 raises at once: read() checks that first

    def tables():
        for body, line in parts:
            if seen["names"] is None:
                try:
                    seen["names"] = _head(body, path)
                except FormatError as e:
                    seen["names"] = e
                continue
            names = seen["names"]
            if isinstance(names, FormatError) or errors.settled:
                continue
            try:
                table, numbers, rows = _table(body, line, 1 + 3 * len(names), path)
            except FormatError as e:
                errors.add(e)
                continue
            if errors.error is not None:
                continue
            if seen["start"] is None and len(table):
                seen["start"] = float(table[0, 0])
            sample.extend(rows[:TIME_SAMPLE - len(sample)])
            times.add(table[:, 0], lambda i, n=numbers: n[i])
            seen["frames"] += len(table)
            if size is not None:
                held.append(table[:, 0].copy())
                yield table

    given = False
    if size is None:
        for _ in tables():
            pass
    else:
        for table in rows_in_chunks(tables(), size, None):
            if table is not None:
                given = True
                yield _chunk(table, seen["names"], seen["start"], rate, units)
    names = seen["names"] if seen["names"] is not None else _head("", path)
    if isinstance(names, FormatError):
        raise names
    errors.check()
    if size is not None and not given:
        yield _chunk(np.empty((0, 1 + 3 * len(names))), names, None, rate, units)

    def again():
        if size is not None:
            return iter(held)
        fp.seek(0)
        rest = _blocks(fp, path)
        next(rest)
        return (_table(b, n, 1 + 3 * len(names), path)[0][:, 0] for b, n in rest)

    metadata = {"start_time": seen["start"]} if seen["start"] is not None else {}
    frame_rate, uneven = _rate(rate, times, _decimals(sample), path, again, metadata)
    take = MarkerTake(positions=np.empty((0, len(names), 3)), frame_rate=float(frame_rate), names=names,
                      units=units, metadata=metadata)
    return Scan(seen["frames"], take, uneven=uneven)


def _chunk(table, names: list, start: float | None, rate: float | None, units: str | None) -> MarkerTake:
    """A chunk :func:`read_once` gives: the rows ``table``, each with its time."""
    return MarkerTake(positions=table[:, 1:].reshape(len(table), len(names), 3), frame_rate=float(rate or 0.0),
                      names=list(names), units=units, times=table[:, 0].copy(),
                      metadata={"start_time": start} if start is not None else {})


def read_chunks(source, size: int = 4096, name: str | None = None, rate: float | None = None,
                units: str | None = None, scanned=None):
    """The take of a CSV file (a path) as MarkerTakes of up to ``size`` frames, in order, read
    a block of lines at a time (bounded memory): after :func:`scan`'s pass (``scanned``: one
    made already), so every error ``read`` raises comes before the first chunk. Together
    they are the take ``read`` gives, each with its metadata."""
    from formats._source import rows_in_chunks

    scanned = scanned if scanned is not None else scan(source, name, rate, units)
    like = scanned.take
    path = source_name(source, name)
    columns = 1 + 3 * like.marker_count
    with open(source, "rb") as fp:
        parts = _blocks(fp, path)
        next(parts, None)
        tables = (_table(b, n, columns, path)[0] for b, n in parts)
        first = True
        for table in rows_in_chunks(tables, size, np.empty((0, columns))):
            meta = dict(like.metadata)
            if not first:
                meta.pop("notes", None)
            first = False
            yield MarkerTake(positions=table[:, 1:].reshape(len(table), like.marker_count, 3),
                             frame_rate=like.frame_rate, names=list(like.names), units=like.units,
                             metadata=meta, times=table[:, 0].copy() if scanned.extra.get("uneven") else None)


def _blocks(fp, path: str):
    """The CSV file ``fp`` (at its start) as text: its header row, then its other lines a
    block at a time, each with the file line it starts at (newlines normalised, as ``read``
    does); FormatError (line 1) for a block that is no UTF-8, as ``read`` checks first."""
    from formats._source import line_blocks

    line = 1
    first = True
    for block in line_blocks(fp, crlf=True):
        try:
            text = block.decode("utf-8-sig" if first else "utf-8")
        except UnicodeDecodeError:
            raise FormatError("not UTF-8 text", path, 1) from None
        if first:
            first = False
            head, newline, text = text.partition("\n")
            yield head, 1
            line = 2
            if not newline:
                continue
        yield text, line
        line += text.count("\n")


def write(take: MarkerTake, target, precision: int | str | None = AUTO) -> None:
    """Write ``take`` as CSV (path or binary file object); NaN becomes an empty cell.

    ``precision``: decimals per position (default ``AUTO``: as many as keep a round trip
    within 1e-9 of the figure's size; None: each number's shortest exact text).

    Times are ``metadata["start_time"]`` (default 0) plus frame / rate, or ``take.times``
    where the take has them (its frames are not evenly spaced), written exactly (their
    shortest exact text), so the rate and the times read back as they were.
    """
    with open_target(target) as fp:
        w = Writer(fp, take, take.frame_count, precision, target_name(target))
        w.write(take)
        w.finish()


class Writer(ChunkWriter):
    """CSV rows a chunk at a time (:class:`formats._source.ChunkWriter`; CSV holds no count);
    ``size``: the whole take's ``formats._text.figure_size`` (None: ``take``'s)."""

    def __init__(self, fp, take: MarkerTake, frames: int | None = None, precision: int | str | None = AUTO,
                 name: str | None = None, size: float | None = None):
        super().__init__(fp, frames, name)
        _, names = marker_table(take, name)
        self.markers = len(names)
        self.rate = float(take.frame_rate)
        self.start = float((take.metadata or {}).get("start_time", 0.0))
        decimals = writer_precision(precision, figure_size(take.positions) if size is None else size)
        cell = "%s" if decimals is None else f"%.{decimals}f"  # %s of a float64: its repr
        self.fmt = ",".join(["%s"] + [cell] * (3 * self.markers))
        header = io.StringIO()
        _csv.writer(header, lineterminator="\n").writerow(
            ["time"] + [f"{n}{a}" for n in names for a in _AXES])
        self.text(header.getvalue())

    def finish(self) -> None:
        pass  # no count to patch

    def write(self, take: MarkerTake) -> None:
        pos = self.positions(take, "a CSV")
        frames = pos.shape[0]
        if not frames:
            return
        table = np.empty((frames, 1 + 3 * self.markers))
        if take.times is not None:
            table[:, 0] = take.times
        else:
            table[:, 0] = self.start + (np.arange(self.done, self.done + frames) / self.rate if self.rate > 0 else 0.0)
        table[:, 1:] = pos.reshape(frames, -1)
        for lo in range(0, frames, ROWS):  # a few hundred rows at a time (see formats.trc)
            buf = io.StringIO()
            np.savetxt(buf, table[lo:lo + ROWS], fmt=self.fmt, newline="\n")
            self.text(buf.getvalue().replace("nan", ""))
        self.done += frames


class Csv(ScannedFormat):
    """A positions CSV as ``formats.File`` reads it: ``read()`` (:func:`read`), ``first_pass()``
    (:func:`scan`: its rows counted and checked, the rate its time column shows),
    ``header()`` (that pass's), ``chunks(size)`` (:func:`read_chunks`, after it)."""

    def read(self) -> MarkerTake:
        return read(self.source, self.name, **self.options)

    scan = staticmethod(scan)
    read_chunks = staticmethod(read_chunks)
    read_once = staticmethod(read_once)

    write = staticmethod(write)
    Writer = Writer
