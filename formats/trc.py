"""TRC: the tab-separated marker table of Motion Analysis and OpenSim.

Layout (docs/formats.md#trc)::

    PathFileType  4  (X/Y/Z)  walk.trc
    DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  OrigNumFrames
    60.00     60.00       10         41          mm     60.00         1                   10
    Frame#  Time      R.ASIS               L.ASIS ...
                      X1     Y1     Z1     X2 ...
    <optional blank line>
    1       0.000000  617.2  1055.3  170.8  ...

An empty cell is a marker not seen in that frame (NaN). Lines may end in CRLF
and trailing tabs; NumFrames may be padded with spaces. The data block is
parsed in bulk by numpy (``np.loadtxt``'s C parser), not number by number.

``read`` returns a :class:`formats.model.MarkerTake`; ``write`` writes one.
"""

from __future__ import annotations

import io
import itertools
import re
from dataclasses import dataclass

import numpy as np

from formats._source import COUNT, ROWS, ChunkWriter, marker_table, writable_rate, open_target, read_bytes, source_name
from formats._source import target_name as _target_name
from formats._text import AUTO, TimeColumn, figure_size, locate_bad_cell, printed_decimals, rate_tolerance, \
    ranked, step_rate, uneven_note, writer_precision
from formats.errors import FormatError
from formats.model import MarkerTake
from formats.reader import ScannedFormat
from formats.units import normalise

_TRAILING_BLANKS = re.compile(r"[ \t]+$", re.M)
# An empty (or all-blank) cell: at a line's start or after a tab, up to the next tab or the line's end.
# What np.loadtxt reads as a number (nan: an unseen marker; inf is refused later).
_EMPTY_CELL = re.compile(r"(^|\t)[ ]*(?=\t|$)", re.M)
_BLANK_LINE = re.compile(r"\n[ \t]*(\n|$)")


def _decode(data: bytes) -> str:
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    return text.replace("\r\n", "\n").replace("\r", "\n")


def _number(cell: str, what: str, path: str, line: int) -> float:
    try:
        value = float(cell)
    except ValueError:
        raise FormatError(f"{what} {cell.strip()!r} is not a number", path, line) from None
    if not np.isfinite(value):
        raise FormatError(f"{what} {cell.strip()!r} is not a finite number", path, line)
    return value


#: what ``zeros=`` does with a ``0 0 0`` triple: the placeholder many exporters write for a
#: marker not seen, so read as missing ("missing"), or a marker at the origin ("keep")
ZEROS = ("missing", "keep")
TIME_SAMPLE = 200  # rows whose Time cells say how many decimals the column prints


def read(source, name: str | None = None, zeros: str = "missing") -> MarkerTake:
    """Read a TRC file (path or binary file object) into a MarkerTake; FormatError on bad input.

    ``zeros``: ``"missing"`` (a ``0 0 0`` triple is a marker not seen) or ``"keep"``
    (:data:`ZEROS`); ``metadata["zero_triples"]`` counts them either way (and
    ``metadata["zeros"]`` says which). The frame
    rate is DataRate unless the Time column disagrees (then the Time column's, with a
    note in ``metadata["notes"]``; a column that steps unevenly: the rate of its typical
    step, and each frame's time as read in ``times``); a Time column that does not
    increase is an error."""
    _check_zeros(zeros)
    path = source_name(source, name)
    raw = read_bytes(source)
    if b"\r" in raw:
        raw = raw.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    head = _head(raw, path)
    offset, first_line = head.offset, head.first_line
    while offset < len(raw):  # blank lines before the data
        nl = raw.find(b"\n", offset)
        end = len(raw) if nl < 0 else nl
        if raw[offset:end].strip():
            break
        offset, first_line = end + 1, first_line + 1
    tab = _ends_in_tab(raw, offset)
    table = _table(raw, offset, first_line, head.columns, path, tab)
    times = TimeColumn(head.rate)
    times.add(table[:, 1], lambda i: _row_line(raw, offset, first_line, i))
    metadata = {"trc_header": head.header}
    rate, uneven = _column_rate(times, head, _decimals(raw[offset:].split(b"\n", TIME_SAMPLE)[:TIME_SAMPLE]), path,
                                metadata, lambda: [table[:, 1]])
    positions = table[:, 2:].reshape(-1, head.n_markers, 3)
    zero = np.all(positions == 0.0, axis=-1)
    count = int(zero.sum())
    if count and zeros == "missing":
        positions[zero] = np.nan
    _finish_metadata(metadata, head, count, zeros, table[:1])
    return MarkerTake(positions=positions, frame_rate=rate, names=head.names, units=head.units,
                      metadata=metadata, times=table[:, 1].copy() if uneven else None)


def _check_zeros(zeros: str) -> None:
    if zeros not in ZEROS:
        raise ValueError(f"zeros must be one of {ZEROS}, not {zeros!r}")


def _finish_metadata(metadata: dict, head, zero_triples: int, zeros: str, first_row) -> None:
    """What ``read`` says of the take besides the Time column's remarks (``first_row``: the
    table's first row, or none)."""
    metadata["zero_triples"] = zero_triples
    metadata["zeros"] = zeros
    if len(head.first) > 3 and head.first[3].strip():
        metadata["trc_filename"] = head.first[3].strip()
    if head.declared_frames is not None:
        metadata["num_frames_declared"] = head.declared_frames
    if head.declared_units and head.units is None:
        metadata["units_declared"] = head.declared_units
    if len(first_row):
        metadata["first_frame"] = int(first_row[0, 0]) if np.isfinite(first_row[0, 0]) else 1
        metadata["start_time"] = float(first_row[0, 1]) if np.isfinite(first_row[0, 1]) else 0.0


@dataclass
class _Head:
    """What the five header lines say, and where the data starts (``offset`` in the
    normalised bytes, file line ``first_line``; blank lines after it not yet skipped)."""

    first: list
    header: dict
    rate_key: str
    rate: float
    n_markers: int
    declared_frames: int | None
    units: str | None
    declared_units: str | None
    names: list
    offset: int
    first_line: int

    @property
    def columns(self) -> int:
        return 2 + 3 * self.n_markers


def _head(raw: bytes, path: str) -> _Head:
    """The header of a TRC file from its first bytes (``raw``, newlines normalised: five
    lines of it at least, or the whole file); FormatError naming the line at fault."""
    # The five header lines as text; the data block stays bytes for the fast parse.
    cuts = []
    while len(cuts) < 5:
        nl = raw.find(b"\n", cuts[-1] + 1 if cuts else 0)
        if nl < 0:
            break
        cuts.append(nl)
    lines = _decode(raw[:cuts[-1] if len(cuts) == 5 else len(raw)]).split("\n")
    if len(lines) < 3 or not lines[0].startswith("PathFileType"):
        raise FormatError("not a TRC file: the first line must start with 'PathFileType'", path, 1)
    first = lines[0].rstrip(" \t").split("\t")

    keys = [k.strip() for k in lines[1].rstrip(" \t").split("\t")]
    values = [v.strip() for v in lines[2].rstrip(" \t").split("\t")]
    if len(values) < len(keys):
        raise FormatError(f"{len(keys)} header names on line 2 but {len(values)} values here", path, 3)
    header = dict(zip(keys, values))
    if "NumMarkers" not in header:
        raise FormatError("header line 2 has no NumMarkers", path, 2)
    rate_key, rate = _rate(header, path)
    n_markers = _count(header, "NumMarkers", path)
    declared_frames = _count(header, "NumFrames", path) if header.get("NumFrames") else None
    declared_units = header.get("Units") or None
    units = _units(declared_units) if declared_units else None
    names = _marker_names(lines, n_markers, path)

    offset, first_line = _data_start(raw, lines, cuts)
    return _Head(first, header, rate_key, rate, n_markers, declared_frames, units, declared_units, names,
                 offset, first_line)


def _rate(header: dict, path: str) -> tuple[str, float]:
    """``(key, rate)``: the header's DataRate, else its CameraRate; FormatError unless positive."""
    rate_key = "DataRate" if "DataRate" in header else "CameraRate"
    if rate_key not in header:
        raise FormatError("header line 2 has neither DataRate nor CameraRate", path, 2)
    rate = _number(header[rate_key], rate_key, path, 3)
    if rate <= 0:
        raise FormatError(f"{rate_key} must be positive, not {header[rate_key]}", path, 3)
    return rate_key, rate


def _count(header: dict, key: str, path: str) -> int:
    """The header's value of ``key`` (NumMarkers, NumFrames) as a count; FormatError on line 3."""
    value = _number(header[key], key, path, 3)
    if value != int(value) or value < 0:
        raise FormatError(f"{key} {header[key]!r} is not a count", path, 3)
    return int(value)


def _units(declared: str) -> str | None:
    """The header's Units as one of ours, None if we do not know them."""
    try:
        return normalise(declared)
    except ValueError:
        return None


def _marker_names(lines, n_markers: int, path: str) -> list:
    """The marker names of line 4 (``Frame#<tab>Time<tab>name...``), as many as NumMarkers says."""
    if len(lines) < 4:
        raise FormatError("no marker names line (Frame# Time name ...)", path, 4)
    name_cells = lines[3].rstrip(" \t").split("\t")
    if len(name_cells) < 2 or name_cells[0].strip() not in ("Frame#", "Frame"):
        raise FormatError("the marker names line must start with 'Frame#<tab>Time'", path, 4)
    names = [c.strip() for c in name_cells[2:] if c.strip()]
    if len(names) != n_markers:
        raise FormatError(f"NumMarkers is {n_markers} but this line names {len(names)} markers",
                          path, 4)
    return names


def _data_start(raw: bytes, lines, cuts) -> tuple[int, int]:
    """``(offset, first_line)`` of the data in ``raw``, after the header ``lines`` (ending at
    the newlines ``cuts``): line 5 (X1 Y1 Z1 ...) is optional in some writers; data starts
    after it (and any blank lines, not skipped here)."""
    if len(lines) < 5:
        return len(raw), 5
    if _looks_like_data(lines[4]):
        return cuts[3] + 1, 5
    return (cuts[4] + 1 if len(cuts) == 5 else len(raw)), 6


def _ends_in_tab(raw: bytes, offset: int) -> bool:
    """Whether the first data row (at ``offset``) ends in a tab (OpenSim): then a tab before a
    newline ends every row rather than opening an empty cell."""
    nl = raw.find(b"\n", offset)
    end = len(raw) if nl < 0 else nl
    return raw[end - 1:end] == b"\t" if end > offset else False


def _table(raw: bytes, offset: int, first_line: int, columns: int, path: str, trailing_tab: bool) -> np.ndarray:
    """The data rows in ``raw[offset:]`` (whole lines, the first file line ``first_line``) as a
    ``(rows, columns)`` table, empty cells NaN; FormatError naming the line at fault."""
    table = _fast_table(raw, offset, columns, trailing_tab)
    if table is None and offset < len(raw):
        # Empty cells (markers not seen)? Fill them with 'nan' in the bytes, try numpy again.
        block = _fill_empty_cells(raw, offset, trailing_tab)
        if block is not None:
            table = _fast_table(block, 0, columns, trailing_tab)
    if table is None or not _table_ok(table):
        # Empty cells, ragged rows, a bad cell: parse again on the general path, which
        # knows every row's line number (np.loadtxt skips blank lines silently).
        table = _parse_table(_decode(raw[offset:]), first_line, columns, path)
    return table


def _decimals(lines) -> int | None:
    """How many decimals the Time column prints, from its first data lines (bytes)."""
    return printed_decimals(c.split(b"\t")[1].decode("latin-1") for c in lines if c.count(b"\t"))


def _column_rate(times: TimeColumn, head: _Head, decimals: int | None, path: str, metadata: dict,
                 again) -> tuple[float, bool]:
    """``(frame rate, uneven)``: the header's rate if the Time column (``times``, read) agrees
    with it to the ``decimals`` it prints; else the column's own, evenly spaced at another
    rate (a note says so); else, a column that steps unevenly, the rate of its typical step
    (:func:`formats._text.step_rate`) and ``uneven`` true: the frames keep their times as
    read (a note says so). ``again()``: the column's times once more, in blocks (for the
    rates the header's did not fit). FormatError naming the line where the column does not
    increase."""
    rate = head.rate
    if times.n < 2:
        return rate, False
    times.check("Time goes from {0:g} to {1:g} s: the Time column must increase", path)
    tol = rate_tolerance(decimals, times.first, times.last)
    if times.deviation[0] <= tol:
        return rate, False
    found = times.even_rate(decimals, again)
    if found is None:
        column = np.concatenate(list(again()))  # 8 bytes a frame
        typical = step_rate(column, decimals, rate)
        metadata.setdefault("notes", []).append(uneven_note(column, typical, rate, head.rate_key))
        if typical != rate:
            metadata["rate_declared"] = rate
        return typical, True
    metadata.setdefault("notes", []).append(
        f"the Time column steps by {1 / found:.6g} s ({found:.6g} Hz), not the {rate:g} Hz of "
        f"{head.rate_key}: using the Time column ({(times.n - 1) / found:.6g} s long)")
    metadata["rate_declared"] = rate
    return found, False



def _row_line(raw: bytes, offset: int, first_line: int, row: int) -> int:
    """The file line of data row ``row`` (from 0; blank lines are not rows)."""
    seen = -1
    for k, line in enumerate(raw[offset:].split(b"\n")):
        if line.strip():
            seen += 1
            if seen == row:
                return first_line + k
    return first_line


def _looks_like_data(line: str) -> bool:
    cells = line.strip().split("\t")
    try:
        float(cells[0])
    except ValueError:
        return False
    return True


def _parse_table(body: str, first_line: int, columns: int, path: str) -> np.ndarray:
    """``(rows, columns)`` float64 from the data block, empty cells NaN, in bulk."""
    # Cut leading blank lines and trailing newlines by index: one copy of the block at most.
    begin = 0
    while True:
        nl = body.find("\n", begin)
        if nl < 0 or body[begin:nl].strip():
            break
        begin = nl + 1
        first_line += 1
    end = len(body)
    while end > begin and body[end - 1] == "\n":
        end -= 1
    if end - begin > 1 and body[end - 1] == "\t" and body[end - 2] != "\t":
        end -= 1  # a single trailing tab: what the trailing-tab pass below would remove
    if begin or end < len(body):
        body = body[begin:end]
    if _BLANK_LINE.search(body) or not body.rpartition("\n")[2].strip():
        # Blank lines among the rows (or after them): drop them, keep the line numbers.
        lines = body.split("\n")
        numbers = [first_line + i for i, ln in enumerate(lines) if ln.strip()]
        body = "\n".join(lines[n - first_line] for n in numbers)
    else:
        numbers = range(first_line, first_line + body.count("\n") + 1)
    if not numbers:
        return np.empty((0, columns))
    if " " in body:  # blank-padded cells: the general (regex) path
        body = _TRAILING_BLANKS.sub("", body)
        body = _EMPTY_CELL.sub(r"\1nan", body)
    else:  # the common case, with plain str.replace, each pass only when needed
        if "\t\t" in body:  # a run of empty cells needs two passes
            body = body.replace("\t\t", "\tnan\t").replace("\t\t", "\tnan\t")
        if body.startswith("\t") or "\n\t" in body:
            body = ("\n" + body).replace("\n\t", "\nnan\t")[1:]
        if "\t\n" in body or body.endswith("\t"):  # now at most one trailing tab per line
            body = body.replace("\t\n", "\n").removesuffix("\t")
    table = _loadtxt(body)
    if table is None or table.shape[1] != columns:
        # Rows of different lengths: trailing markers not seen, their tabs left out
        # (pad them), or too many cells (an error). Counted only on this path.
        rows = body.split("\n")
        counts = np.fromiter((r.count("\t") + 1 for r in rows), dtype=np.int64, count=len(rows))
        if np.any(counts > columns):
            i = int(np.argmax(counts > columns))
            raise ranked(FormatError(f"{counts[i]} cells, but NumMarkers allows {columns} "
                                     f"(Frame#, Time and 3 per marker)", path, numbers[i]), 0)
        for i in np.flatnonzero(counts < columns):
            rows[i] += "\tnan" * int(columns - counts[i])
        table = _loadtxt("\n".join(rows))
        if table is None:
            raise ranked(locate_bad_cell(rows, numbers, path, "\t"), 1)
    _check_table(table, numbers, path)
    return table


def _table_ok(table: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(table[:, :2])) and not np.isinf(table).any())


def _check_table(table: np.ndarray, numbers, path: str) -> None:
    if not np.all(np.isfinite(table[:, :2])):
        i = int(np.argmax(~np.all(np.isfinite(table[:, :2]), axis=1)))
        raise ranked(FormatError("Frame# and Time must be numbers", path, numbers[i]), 2)
    if np.isinf(table).any():
        i = int(np.argmax(np.isinf(table).any(axis=1)))
        raise ranked(FormatError("positions must be finite (an empty cell is a marker not seen)", path,
                                 numbers[i]), 3)


def _empty(cell: str) -> float:
    if cell.strip():
        raise ValueError(f"cell {cell!r} after the last marker")
    return 0.0


def _fill_empty_cells(raw: bytes, offset: int, trailing_tab: bool) -> bytes | None:
    """The data block with ``nan`` in every empty cell, found and inserted by numpy.

    An empty cell starts after a tab or at a line start and ends at the next tab or
    newline. When the first row ends in a tab (OpenSim's trailing tab), a tab right
    before a newline ends the row instead of opening a cell. None if nothing is empty.
    """
    b = np.frombuffer(raw, dtype=np.uint8, offset=offset)
    tab = b == 9
    sep = tab | (b == 10)
    opens = tab[:-1] | (b[:-1] == 10)  # a cell starts after a tab or a newline
    at = np.flatnonzero(opens & sep[1:]) + 1
    if trailing_tab:
        at = at[b[at] != 10]  # tab-newline: the row's end, not an empty cell
    elif len(b) and b[-1] == 9:
        at = np.append(at, len(b))  # an empty last cell of the last row
    if len(b) and b[0] == 9:
        at = np.concatenate([[0], at])
    if not len(at):
        return None
    filled = np.insert(b, np.repeat(at, 3), np.tile(np.frombuffer(b"nan", np.uint8), len(at)))
    return filled.tobytes()


def _fast_table(raw: bytes, offset: int, columns: int, trailing_tab: bool) -> np.ndarray | None:
    """The whole data block by one ``np.loadtxt`` over the bytes, or None.

    numpy refuses empty cells and ragged rows itself (ValueError), so nothing is
    scanned beforehand: on None the general path parses the block and names the
    line of any error. Whether rows end with a tab (OpenSim) is seen on the first.
    """
    if offset >= len(raw):
        return None
    fp = io.BytesIO(raw)
    fp.seek(offset)
    try:
        # With a tab ending every row (OpenSim), the empty cell after it must be empty.
        table = np.loadtxt(fp, delimiter="\t", dtype=np.float64, ndmin=2, comments=None,
                           converters={columns: _empty} if trailing_tab else None)
    except ValueError:
        return None
    if table.shape[1] != columns + trailing_tab:
        return None
    return table[:, :columns] if trailing_tab else table


def _loadtxt(body: str) -> np.ndarray | None:
    """numpy's C parser over the whole block; None if it refuses (bad cell, ragged rows)."""
    try:
        # numpy's C parser reads a byte stream faster than a text one; cells are ASCII
        # (anything else is no number and fails here, then is located by formats._text.locate_bad_cell).
        return np.loadtxt(io.BytesIO(body.encode("utf-8", "replace")), delimiter="\t",
                          dtype=np.float64, ndmin=2, comments=None, encoding="latin-1")
    except ValueError:
        return None





def write(take: MarkerTake, target, precision: int | str | None = AUTO,
          filename: str | None = None) -> None:
    """Write ``take`` as TRC to a path or binary file object; NaN becomes an empty cell.

    TRC states its units: a take whose units are not known is refused (FormatError:
    give them, ``--from-units``), never labelled with a guess. ``precision`` is
    the number of decimals written for positions (default ``AUTO``: as many as keep a
    round trip within 1e-9 of the figure's size; None: each number's shortest exact
    text, ``repr``); times are written exactly (``repr``). Frame numbers
    start at ``take.metadata["first_frame"]`` (default 1) and times at
    ``take.metadata["start_time"]`` (default 0), a frame every 1 / rate, or are
    ``take.times`` where the take has them (its frames are not evenly spaced).
    """
    with open_target(target) as fp:
        w = Writer(fp, take, take.frame_count, precision, filename, _target_name(target))
        w.write(take)
        w.finish()


class Writer(ChunkWriter):
    """TRC frames a chunk at a time (:class:`formats._source.ChunkWriter`): ``take`` gives
    the names, rate, units and metadata of the header; ``frames`` the count (None: patched);
    ``size`` the whole take's ``formats._text.figure_size`` (None: ``take``'s)."""

    def __init__(self, fp, take: MarkerTake, frames: int | None = None, precision: int | str | None = AUTO,
                 filename: str | None = None, name: str | None = None, size: float | None = None):
        name = name or _target_name(fp)
        super().__init__(fp, frames, name)
        pos, names = marker_table(take, name)
        markers = pos.shape[1]
        for n in names:
            if "\t" in n or "\n" in n or not n.strip():
                raise FormatError(f"marker name {n!r} cannot be written to TRC", name)
        rate = self.rate = writable_rate(take.frame_rate, name, "DataRate")
        meta = take.metadata or {}
        self.first_frame = int(meta.get("first_frame", 1))
        self.start_time = float(meta.get("start_time", 0.0))
        self.markers = markers
        if take.units is None:
            raise FormatError("TRC files state their units and this take does not say its own: "
                              "give them with --from-units UNIT (mm, cm, m, in)", name)
        units = take.units
        fname = filename or meta.get("trc_filename") or "mocapctl.trc"
        rate_s = f"{rate:.2f}"
        if float(rate_s) != rate:
            rate_s = repr(rate)  # the shortest text that reads back as the same float
        decimals = writer_precision(precision, figure_size(pos) if size is None else size)
        cell = "%s" if decimals is None else f"%.{decimals}f"  # %s of a float64: its repr
        self.fmt = "%d\t%s" + f"\t{cell}" * (3 * markers)
        self.write_header(
            f"PathFileType\t4\t(X/Y/Z)\t{fname}\n"
            "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
            "OrigDataStartFrame\tOrigNumFrames\n"
            f"{rate_s}\t{rate_s}\t{COUNT}\t{markers}\t{units}\t{rate_s}\t{self.first_frame}\t{COUNT}\n"
            "Frame#\tTime\t" + "\t".join(f"{n}\t\t" for n in names) + "\n"
            "\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, markers + 1)) + "\n\n")

    def write(self, take: MarkerTake) -> None:
        pos = self.positions(take, "a TRC")
        frames = pos.shape[0]
        if not frames:
            return
        index = np.arange(self.done, self.done + frames)
        table = np.empty((frames, 2 + 3 * self.markers))
        table[:, 0] = self.first_frame + index
        table[:, 1] = self.start_time + index / self.rate if take.times is None else take.times
        table[:, 2:] = pos.reshape(frames, -1)
        # A few hundred rows of text at a time: strings of megabytes, made and freed chunk
        # after chunk, fragment the C heap until it grows with the take (measured: +200 MB
        # over a million frames); these do not.
        for lo in range(0, frames, ROWS):
            buf = io.StringIO()
            # A tab ends every row, as OpenSim writes them: an unseen last marker's empty
            # cells then still count (the reader strips one trailing tab per row).
            np.savetxt(buf, table[lo:lo + ROWS], fmt=self.fmt, delimiter="\t", newline="\t\n")
            # '%f' prints NaN as 'nan'; no number contains those letters, so blank them out.
            self.text(buf.getvalue().replace("nan", ""))
        self.done += frames


def scan(source, name: str | None = None, zeros: str = "missing"):
    """A first pass over a TRC file (a path), a block of lines at a time (bounded memory):
    every row checked as ``read`` checks it (the same error for bad input), the frames
    counted, the ``0 0 0`` triples too, the Time column against DataRate (a second pass over
    it when they disagree). A :class:`formats._source.Scan` for :func:`read_chunks`."""
    from formats._source import drain

    _check_zeros(zeros)
    with open(source, "rb") as fp:
        return drain(_pass(fp, source_name(source, name), zeros))


def read_once(source, size: int = 4096, name: str | None = None, zeros: str = "missing"):
    """:func:`read_chunks` and :func:`scan` in one read of the file: the chunks (the rate
    DataRate declares, the header's metadata, each row's time), then :func:`scan`'s
    :class:`formats._source.Scan` as the generator's return value (``Scan.settle`` makes a
    chunk what :func:`read_chunks` gives). An error ``read`` raises comes once the rows
    before it were given; the Time column is held (8 bytes a frame) instead of read again."""
    _check_zeros(zeros)
    with open(source, "rb") as fp:
        return (yield from _pass(fp, source_name(source, name), zeros, size))


def _pass(fp, path: str, zeros: str, size: int | None = None):
    """:func:`scan`'s pass over ``fp``, yielding the chunks of ``size`` frames on the way
    (None: none, and the Time column read again where it must be); returns the Scan."""
    from formats._source import Scan, rows_in_chunks
    from formats._text import FirstError

    head, blocks = _data(fp, path)
    times = TimeColumn(head.rate)
    errors = FirstError()
    sample: list[bytes] = []
    held: list = []  # the Time column, when the chunks are given (read_once)
    seen = {"frames": 0, "zeros": 0, "tab": None, "first": np.empty((0, head.columns))}

    def tables():
        for block, line in blocks:
            if seen["tab"] is None:
                seen["tab"] = _ends_in_tab(block, 0)
            if len(sample) < TIME_SAMPLE:  # the first lines of the data, as read() takes them
                lines = block.split(b"\n", TIME_SAMPLE)
                sample.extend(lines[:-1] if block.endswith(b"\n") and len(lines) <= TIME_SAMPLE else lines)
                del sample[TIME_SAMPLE:]
            try:
                table = _block_table(block, line, head, path, seen["tab"])
            except FormatError as e:
                errors.add(e)
                if errors.settled:
                    break
                continue
            if errors.error is not None:
                continue  # only an error of an earlier kind can still matter
            if not seen["frames"]:
                seen["first"] = table[:1].copy()
            times.add(table[:, 1], lambda i, b=block, n=line: _row_line(b, 0, n, i))
            seen["zeros"] += int(np.all(table[:, 2:].reshape(-1, head.n_markers, 3) == 0.0, axis=-1).sum())
            seen["frames"] += len(table)
            if size is not None:
                held.append(table[:, 1].copy())
                yield table

    if size is None:
        for _ in tables():
            pass
    else:
        like = MarkerTake(np.empty((0, head.n_markers, 3)), head.rate, names=head.names, units=head.units,
                          metadata={"trc_header": head.header})
        for table in rows_in_chunks(tables(), size, np.empty((0, head.columns))):
            yield _chunk(table, head, zeros, like, True, True)
    errors.check()

    def again():
        if size is not None:
            return iter(held)
        fp.seek(0)
        h, rest = _data(fp, path)
        return (_block_table(b, n, h, path, seen["tab"])[:, 1] for b, n in rest)

    metadata = {"trc_header": head.header}
    rate, uneven = _column_rate(times, head, _decimals(sample), path, metadata, again)
    _finish_metadata(metadata, head, seen["zeros"], zeros, seen["first"])
    take = MarkerTake(np.empty((0, head.n_markers, 3)), rate, names=head.names, units=head.units,
                      metadata=metadata)
    return Scan(seen["frames"], take, head=head, tab=bool(seen["tab"]), uneven=uneven)


def _chunk(table, head: _Head, zeros: str, like, first: bool, timed: bool) -> MarkerTake:
    """The MarkerTake of rows ``table``: ``like``'s rate, names, units and metadata (its
    notes on the ``first`` chunk only), each row's time if ``timed``."""
    positions = table[:, 2:].reshape(-1, head.n_markers, 3)
    if zeros == "missing":
        positions[np.all(positions == 0.0, axis=-1)] = np.nan
    meta = dict(like.metadata)
    if not first:
        meta.pop("notes", None)
    return MarkerTake(positions=positions, frame_rate=like.frame_rate, names=list(like.names),
                      units=like.units, metadata=meta, times=table[:, 1].copy() if timed else None)


def read_chunks(source, size: int = 4096, name: str | None = None, zeros: str = "missing", scanned=None):
    """The take of a TRC file (a path) as MarkerTakes of up to ``size`` frames, in order, read
    a block of lines at a time (bounded memory): after :func:`scan`'s pass (``scanned``: one
    made already), so every error ``read`` raises comes before the first chunk. Together
    they are the take ``read`` gives, each with its metadata (its notes on the first only)."""
    from formats._source import rows_in_chunks

    scanned = scanned if scanned is not None else scan(source, name, zeros)
    path = source_name(source, name)
    like = scanned.take
    head, tab = scanned.extra["head"], scanned.extra["tab"]
    with open(source, "rb") as fp:
        _, blocks = _data(fp, path)
        tables = (_block_table(b, n, head, path, tab) for b, n in blocks)
        for i, table in enumerate(rows_in_chunks(tables, size, np.empty((0, head.columns)))):
            yield _chunk(table, head, zeros, like, not i, scanned.extra.get("uneven"))


def _block_table(block: bytes, line: int, head: _Head, path: str, tab: bool) -> np.ndarray:
    """:func:`_table` of a block of lines (from file line ``line``); one of blank lines only
    holds no rows (numpy would warn of a text without data)."""
    if block.isspace():
        return np.empty((0, head.columns))
    return _table(block, 0, line, head.columns, path, tab)


def declared_frames(source, name: str | None = None) -> int | None:
    """The frame count the header of the TRC file ``source`` (a path) declares (NumFrames,
    None when it is blank), its five header lines read (:data:`HEADER_BLOCK` bytes at a time),
    not its rows: what a reader sizes its one pass with before the pass counts them."""
    with open(source, "rb") as fp:
        return _data(fp, source_name(source, name), HEADER_BLOCK)[0].declared_frames


HEADER_BLOCK = 1 << 12  # bytes read at a time for the header alone (a page)


def _data(fp, path: str, block: int | None = None):
    """``(head, blocks)`` of the TRC file ``fp`` (at its start): its header, and its data
    rows as ``(bytes of whole lines, the file line of the first)``, newlines normalised,
    the blank lines before the first row left out (as ``read`` skips them); ``block``: bytes
    read at a time (``formats._source.line_blocks``)."""
    from formats._source import line_blocks

    parts = line_blocks(fp, crlf=True, block=block)
    prefix = b""
    for block in parts:
        prefix += block
        if prefix.count(b"\n") >= 5:
            break
    head = _head(prefix, path)

    def blocks():
        line = head.first_line
        started = False
        for block in itertools.chain((prefix[head.offset:],), parts):
            if not started:  # blank lines before the data
                at = 0
                while at < len(block):
                    nl = block.find(b"\n", at)
                    end = len(block) if nl < 0 else nl
                    if block[at:end].strip():
                        started = True
                        break
                    at, line = end + 1, line + 1
                block = block[at:]
                if not block:
                    continue
            yield block, line
            line += block.count(b"\n")

    return head, blocks()


class Trc(ScannedFormat):
    """A TRC file as ``formats.File`` reads it: ``read()`` (:func:`read`), ``first_pass()``
    (:func:`scan`: its rows counted and checked, the rate its Time column shows),
    ``header()`` (that pass's), ``chunks(size)`` (:func:`read_chunks`, after it)."""

    def read(self) -> MarkerTake:
        return read(self.source, self.name, **self.options)

    scan = staticmethod(scan)
    read_chunks = staticmethod(read_chunks)
    read_once = staticmethod(read_once)

    def declared_frames(self) -> int | None:
        return declared_frames(self.source, self.name)

    write = staticmethod(write)
    Writer = Writer
