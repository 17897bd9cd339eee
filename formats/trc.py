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
import re

import numpy as np

from formats._source import COUNT, ROWS, ChunkWriter, marker_table, writable_rate, open_target, read_bytes, source_name
from formats._source import target_name as _target_name
from formats._text import AUTO, even_rate, figure_size, fits_rate, locate_bad_cell, printed_decimals, \
    writer_precision
from formats.errors import FormatError
from formats.model import MarkerTake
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
    note in ``metadata["notes"]``); a Time column that does not increase is an error."""
    if zeros not in ZEROS:
        raise ValueError(f"zeros must be one of {ZEROS}, not {zeros!r}")
    path = source_name(source, name)
    raw = read_bytes(source)
    if b"\r" in raw:
        raw = raw.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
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
    for key in ("NumMarkers",):
        if key not in header:
            raise FormatError(f"header line 2 has no {key}", path, 2)
    rate_key = "DataRate" if "DataRate" in header else "CameraRate"
    if rate_key not in header:
        raise FormatError("header line 2 has neither DataRate nor CameraRate", path, 2)
    rate = _number(header[rate_key], rate_key, path, 3)
    if rate <= 0:
        raise FormatError(f"{rate_key} must be positive, not {header[rate_key]}", path, 3)
    n_markers = _number(header["NumMarkers"], "NumMarkers", path, 3)
    if n_markers != int(n_markers) or n_markers < 0:
        raise FormatError(f"NumMarkers {header['NumMarkers']!r} is not a count", path, 3)
    n_markers = int(n_markers)
    declared_frames = None
    if header.get("NumFrames"):
        declared_frames = _number(header["NumFrames"], "NumFrames", path, 3)
        if declared_frames != int(declared_frames) or declared_frames < 0:
            raise FormatError(f"NumFrames {header['NumFrames']!r} is not a count", path, 3)
        declared_frames = int(declared_frames)

    units = None
    declared_units = header.get("Units") or None
    if declared_units:
        try:
            units = normalise(declared_units)
        except ValueError:
            units = None

    if len(lines) < 4:
        raise FormatError("no marker names line (Frame# Time name ...)", path, 4)
    name_cells = lines[3].rstrip(" \t").split("\t")
    if len(name_cells) < 2 or name_cells[0].strip() not in ("Frame#", "Frame"):
        raise FormatError("the marker names line must start with 'Frame#<tab>Time'", path, 4)
    names = [c.strip() for c in name_cells[2:] if c.strip()]
    if len(names) != n_markers:
        raise FormatError(f"NumMarkers is {n_markers} but this line names {len(names)} markers",
                          path, 4)

    # Line 5 (X1 Y1 Z1 ...) is optional in some writers; data starts after it and any blank lines.
    columns = 2 + 3 * n_markers
    if len(lines) < 5:
        offset, first_line = len(raw), 5
    elif _looks_like_data(lines[4]):
        offset, first_line = cuts[3] + 1, 5
    else:
        offset, first_line = (cuts[4] + 1 if len(cuts) == 5 else len(raw)), 6
    while offset < len(raw):  # blank lines before the data
        nl = raw.find(b"\n", offset)
        end = len(raw) if nl < 0 else nl
        if raw[offset:end].strip():
            break
        offset, first_line = end + 1, first_line + 1
    table = _fast_table(raw, offset, columns)
    if table is None and offset < len(raw):
        # Empty cells (markers not seen)? Fill them with 'nan' in the bytes, try numpy again.
        block = _fill_empty_cells(raw, offset)
        if block is not None:
            table = _fast_table(block, 0, columns)
    if table is None or not _table_ok(table):
        # Empty cells, ragged rows, a bad cell: parse again on the general path, which
        # knows every row's line number (np.loadtxt skips blank lines silently).
        table = _parse_table(_decode(raw[offset:]), first_line, columns, path)

    positions = table[:, 2:].reshape(-1, n_markers, 3)
    metadata = {"trc_header": header}
    rate = _time_column(table[:, 1], rate, rate_key, raw, offset, first_line, path, metadata)
    zero = np.all(positions == 0.0, axis=-1)
    metadata["zero_triples"] = count = int(zero.sum())
    metadata["zeros"] = zeros
    if count and zeros == "missing":
        positions[zero] = np.nan
    if len(first) > 3 and first[3].strip():
        metadata["trc_filename"] = first[3].strip()
    if declared_frames is not None:
        metadata["num_frames_declared"] = declared_frames
    if declared_units and units is None:
        metadata["units_declared"] = declared_units
    if len(table):
        metadata["first_frame"] = int(table[0, 0]) if np.isfinite(table[0, 0]) else 1
        metadata["start_time"] = float(table[0, 1]) if np.isfinite(table[0, 1]) else 0.0
    return MarkerTake(positions=positions, frame_rate=rate, names=names, units=units,
                      metadata=metadata)


def _time_column(times, rate: float, rate_key: str, raw: bytes, offset: int, first_line: int,
                 path: str, metadata: dict) -> float:
    """The frame rate: ``rate`` (the header's) if the Time column agrees with it to the
    decimals it prints, else the column's own (a note says so). FormatError naming the
    line where the column does not increase."""
    if len(times) < 2:
        return rate
    steps = np.diff(times)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0)) + 1
        raise FormatError(f"Time goes from {times[i - 1]:g} to {times[i]:g} s: the Time column must "
                          "increase", path, _row_line(raw, offset, first_line, i))
    cells = raw[offset:].split(b"\n", TIME_SAMPLE)[:TIME_SAMPLE]
    decimals = printed_decimals(c.split(b"	")[1].decode("latin-1") for c in cells if c.count(b"	"))
    if fits_rate(times, rate, decimals):
        return rate
    found = even_rate(times, decimals)
    column = found if found is not None else (len(times) - 1) / float(times[-1] - times[0])
    how = "steps by" if found is not None else "steps unevenly, on average by"
    metadata.setdefault("notes", []).append(
        f"the Time column {how} {1 / column:.6g} s ({column:.6g} Hz), not the {rate:g} Hz of "
        f"{rate_key}: using the Time column ({(len(times) - 1) / column:.6g} s long)")
    metadata["rate_declared"] = rate
    return column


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
            raise FormatError(f"{counts[i]} cells, but NumMarkers allows {columns} "
                              f"(Frame#, Time and 3 per marker)", path, numbers[i])
        for i in np.flatnonzero(counts < columns):
            rows[i] += "\tnan" * int(columns - counts[i])
        table = _loadtxt("\n".join(rows))
        if table is None:
            raise locate_bad_cell(rows, numbers, path, "\t")
    _check_table(table, numbers, path)
    return table


def _table_ok(table: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(table[:, :2])) and not np.isinf(table).any())


def _check_table(table: np.ndarray, numbers, path: str) -> None:
    if not np.all(np.isfinite(table[:, :2])):
        i = int(np.argmax(~np.all(np.isfinite(table[:, :2]), axis=1)))
        raise FormatError("Frame# and Time must be numbers", path, numbers[i])
    if np.isinf(table).any():
        i = int(np.argmax(np.isinf(table).any(axis=1)))
        raise FormatError("positions must be finite (an empty cell is a marker not seen)", path,
                          numbers[i])


def _empty(cell: str) -> float:
    if cell.strip():
        raise ValueError(f"cell {cell!r} after the last marker")
    return 0.0


def _fill_empty_cells(raw: bytes, offset: int) -> bytes | None:
    """The data block with ``nan`` in every empty cell, found and inserted by numpy.

    An empty cell starts after a tab or at a line start and ends at the next tab or
    newline. When the first row ends in a tab (OpenSim's trailing tab), a tab right
    before a newline ends the row instead of opening a cell. None if nothing is empty.
    """
    b = np.frombuffer(raw, dtype=np.uint8, offset=offset)
    tab = b == 9
    sep = tab | (b == 10)
    nl = raw.find(b"\n", offset)
    trailing_tab = raw[(nl if nl >= 0 else len(raw)) - 1:(nl if nl >= 0 else len(raw))] == b"\t"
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


def _fast_table(raw: bytes, offset: int, columns: int) -> np.ndarray | None:
    """The whole data block by one ``np.loadtxt`` over the bytes, or None.

    numpy refuses empty cells and ragged rows itself (ValueError), so nothing is
    scanned beforehand: on None the general path parses the block and names the
    line of any error. Whether rows end with a tab (OpenSim) is seen on the first.
    """
    if offset >= len(raw):
        return None
    nl = raw.find(b"\n", offset)
    first_row_end = len(raw) if nl < 0 else nl
    trailing_tab = raw[first_row_end - 1:first_row_end] == b"\t"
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
    ``take.metadata["start_time"]`` (default 0).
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
        table[:, 1] = self.start_time + index / self.rate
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
