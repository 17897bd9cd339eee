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
from formats._text import AUTO, even_rate, figure_size, locate_bad_cell, printed_decimals, writer_precision
from formats.errors import FormatError
from formats.model import MarkerTake

# What np.loadtxt reads as a number (nan: an unseen marker; inf is refused later).
_EMPTY_CELL = re.compile(r"(^|,)[ ]*(?=,|$)", re.M)
_AXES = ("_x", "_y", "_z")


def read(source, name: str | None = None, rate: float | None = None,
         units: str | None = None) -> MarkerTake:
    """Read a positions CSV into a MarkerTake; FormatError (file:line) on bad input.

    ``rate``: frames per second (default: from the time column); ``units``: what the
    numbers are in (CSV does not say)."""
    frame_rate = rate
    path = source_name(source, name)
    data = read_bytes(source)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise FormatError("not UTF-8 text", path, 1) from None
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    head, _, body = text.partition("\n")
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

    columns = 1 + len(coords)
    lines = body.split("\n")
    numbers = [i + 2 for i, ln in enumerate(lines) if ln.strip()]
    if numbers:
        rows_text = "\n".join(lines[n - 2].rstrip(" ") for n in numbers)
        rows_text = _EMPTY_CELL.sub(r"\1nan", rows_text)
        rows = rows_text.split("\n")
        counts = np.fromiter((r.count(",") + 1 for r in rows), dtype=np.int64, count=len(rows))
        bad = np.flatnonzero(counts != columns)
        if len(bad):
            i = int(bad[0])
            raise FormatError(f"{counts[i]} cells, but the header names {columns}", path, numbers[i])
        try:
            table = np.loadtxt(io.StringIO(rows_text), delimiter=",", dtype=np.float64, ndmin=2,
                               comments=None)
        except ValueError:
            raise locate_bad_cell(rows, numbers, path, ",") from None
    else:
        table = np.empty((0, columns))
    if np.isinf(table).any():
        i = int(np.argmax(np.isinf(table).any(axis=1)))
        raise FormatError("numbers must be finite (an empty cell is a position not known)", path,
                          numbers[i])
    time = table[:, 0]
    if not np.all(np.isfinite(time)):
        i = int(np.argmax(~np.isfinite(time)))
        raise FormatError("time must be a number", path, numbers[i])
    if frame_rate is None:
        steps = np.diff(time)
        if len(steps) and np.any(steps <= 0):
            i = int(np.argmax(steps <= 0)) + 1
            raise FormatError("time must increase from row to row", path, numbers[i])
        found = None
        if len(steps):  # evenly spaced to the digits printed: that rate exactly (60, not 59.9988)
            found = even_rate(time, printed_decimals(r.partition(",")[0] for r in rows[:200]))
        frame_rate = found if found is not None else float(1.0 / np.median(steps)) if len(steps) else 0.0
    metadata = {"start_time": float(time[0])} if len(time) else {}
    positions = table[:, 1:].reshape(len(table), len(names), 3)
    return MarkerTake(positions=positions, frame_rate=float(frame_rate), names=names,
                      units=units, metadata=metadata)





def write(take: MarkerTake, target, precision: int | str | None = AUTO) -> None:
    """Write ``take`` as CSV (path or binary file object); NaN becomes an empty cell.

    ``precision``: decimals per position (default ``AUTO``: as many as keep a round trip
    within 1e-9 of the figure's size; None: each number's shortest exact text).

    Times are ``metadata["start_time"]`` (default 0) plus frame / rate, written exactly
    (their shortest exact text), so the rate reads back as it was.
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
        table[:, 0] = self.start + (np.arange(self.done, self.done + frames) / self.rate if self.rate > 0 else 0.0)
        table[:, 1:] = pos.reshape(frames, -1)
        for lo in range(0, frames, ROWS):  # a few hundred rows at a time (see formats.trc)
            buf = io.StringIO()
            np.savetxt(buf, table[lo:lo + ROWS], fmt=self.fmt, newline="\n")
            self.text(buf.getvalue().replace("nan", ""))
        self.done += frames
