"""Shared helpers for the text formats: numbers and bulk tables of numbers.

(Opening what a reader is given lives in ``formats._source``.)

``parse_table`` reads the body of a BVH MOTION section or of an AOA file:
lines of exactly ``ncols`` whitespace-separated decimal numbers, blank lines
skipped. It runs the numba kernel in ``formats._bvh_kernels`` (one pass over
the bytes) and falls back to ``parse_table_reference`` (one ``float()`` per
token, the definition of the right answer) when the JIT is disabled. Both
return the same values bit for bit and raise the same ``FormatError``.

Numbers are what Python's ``float()`` reads, restricted to plain ASCII
decimal syntax: ``[+-]digits[.digits][e[+-]digits]`` (``1.``, ``.5``,
``-2.73E-01``). No ``nan``/``inf`` (except ``nan`` where a format allows it
for missing data), no ``_`` digit separators, no hexadecimal.
"""

from __future__ import annotations

import math
import re
from decimal import Decimal, InvalidOperation, localcontext

import numpy as np

from formats.errors import FormatError, quote

BOM = b"\xef\xbb\xbf"
NUMBER = re.compile(rb"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
NUMBER_STR = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
NAN_TOKENS = (b"nan", b"+nan", b"-nan")


def number(token: str, path: str, line: int, what: str = "a number") -> float:
    """One finite decimal number from a header line, or FormatError."""
    if not NUMBER_STR.fullmatch(token):
        raise FormatError(f"expected {what}, got {quote(token)}", path, line)
    value = float(token)
    if not math.isfinite(value):
        raise FormatError(f"expected {what}, got {quote(token)} (out of range)", path, line)
    return value


def decode(raw: bytes) -> str:
    """A header line as text: UTF-8, else Latin-1 (never fails)."""
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


# -- rates -------------------------------------------------------------------

def frame_time(token: str) -> float:
    """Seconds per frame as a file prints them: exactly ``1/N`` when the text is ``1/N``
    for a whole N rounded to the digits printed, and for one N only (``0.016667`` and
    ``0.0166667`` -> 1/60, ``.0083333`` -> 1/120, ``0.033333`` -> 1/30); any other value
    as it is (``0.03`` fits 1/32, 1/33 and 1/34: kept). docs/formats.md#rates."""
    value = float(token)
    if not (value > 0 and math.isfinite(value)):
        return value
    try:
        printed = Decimal(token.strip())
    except InvalidOperation:
        return value
    with localcontext() as ctx:
        ctx.prec = 60
        half = Decimal(1).scaleb(printed.as_tuple().exponent) / 2
        if printed - half <= 0:
            return value
        first = math.ceil(Decimal(1) / (printed + half))
        last = math.floor(Decimal(1) / (printed - half))
    return 1.0 / first if first == last and first >= 1 else value


def printed_decimals(cells) -> int | None:
    """The most digits after the point in ``cells`` (texts of numbers), trailing zeros not
    counted (OpenSim pads times rounded to 3 decimals: ``0.017000``); None when one is
    written with an exponent (its digits are not a fixed number of decimals)."""
    most = 0
    for cell in cells:
        c = cell.strip().lower()
        if "e" in c:
            return None
        point = c.find(".")
        if point >= 0:
            most = max(most, len(c[point + 1:].rstrip("0")))
    return most


def even_rate(times, decimals: int | None) -> float | None:
    """The frame rate of ``times`` (seconds, increasing) if they are evenly spaced to within
    the ``decimals`` they were printed with, else None. The rate with the fewest decimals
    that fits wins (``0.016667 0.033333 ...`` is 60 Hz, a repr-printed 119.88 Hz column
    119.88 Hz): what the writer most likely meant."""
    t = np.asarray(times, dtype=np.float64)
    if len(t) < 2:
        return None
    tol = rate_tolerance(decimals, t[0], t[-1])
    for r in rate_candidates(len(t), t[0], t[-1]):
        if rate_deviation(t, t[0], 0, r) <= tol:
            return float(r)
    return None


def rate_candidates(n: int, first, last) -> list:
    """The rates :func:`even_rate` tries, in order, for ``n`` times from ``first`` to ``last``
    (numpy float64, as a table's cells are: ``round`` of one is numpy's): the mean rate
    rounded to 0, 1, ... 9 decimals (the positive ones)."""
    if n < 2 or not last > first:
        return []
    rate = (n - 1) / (last - first)
    return [r for r in (round(rate, k) for k in range(0, 10)) if r > 0]


def rate_tolerance(decimals: int | None, first, last) -> float:
    """How far from ``first + i / rate`` a time may be and still fit (:func:`even_rate`):
    a unit of the last of the ``decimals`` printed, and a few units of round-off."""
    return (0.0 if decimals is None else 10.0 ** -decimals) \
        + 8 * np.finfo(np.float64).eps * max(abs(first), abs(last))


def rate_deviation(times, first, start: int, rate: float) -> float:
    """The largest ``|times[i] - (first + (start + i) / rate)|`` (NaN if a time is NaN, 0 for
    none): times ``start`` on of a column whose first is ``first``, so that chunks of a
    column give, by ``max``, the whole column's figure bit for bit."""
    t = np.asarray(times, dtype=np.float64)
    if not len(t):
        return 0.0
    return float(np.max(np.abs(t - (first + np.arange(start, start + len(t)) / rate))))


def step_rate(times, decimals: int | None, declared: float | None = None) -> float:
    """The frame rate of a time column that steps unevenly (``times``: all of it, increasing;
    ``decimals``: as printed): that of its typical (median) step, to within a unit of the
    last decimal printed: ``declared`` (the header's rate) where it fits, else the rate with
    the fewest decimals that fits (a step of 0.04 s: 25 Hz), else one over the step."""
    t = np.asarray(times, dtype=np.float64)
    step = float(np.median(np.diff(t)))
    tol = rate_tolerance(decimals, t[0], t[-1])
    if declared and abs(1.0 / declared - step) <= tol:
        return float(declared)
    for r in (round(1.0 / step, k) for k in range(10)):
        if r > 0 and abs(1.0 / r - step) <= tol:
            return float(r)
    return 1.0 / step


def uneven_note(times, rate: float, declared: float | None = None, key: str = "",
                column: str = "the Time column") -> str:
    """The one line that says a time column (``times``) steps unevenly, and what a reader
    makes of it: ``rate`` (:func:`step_rate`), each frame's time as read (``declared``:
    the rate the header ``key`` gives, if any)."""
    steps = np.diff(np.asarray(times, dtype=np.float64))
    says = "" if declared is None else (f", as {key} says" if rate == declared else f", not the {declared:g} Hz of {key}")
    return (f"{column} steps unevenly, by {steps.min():.6g} to {steps.max():.6g} s: taking the rate of "
            f"most steps, {rate:g} Hz ({1 / rate:.6g} s{says}), and each frame's time as read where the "
            "output holds times (TRC, CSV, a stream)")


class TimeColumn:
    """A table's time column, a block of rows at a time (:meth:`add`): where it first fails
    to increase, and how far it strays from ``first + i / rate`` for each of ``rates``;
    blocks give the answers of the whole column bit for bit (:func:`rate_deviation`)."""

    def __init__(self, *rates: float):
        self.rates = rates
        self.n = 0
        self.first = self.last = None
        self.deviation = [0.0] * len(rates)
        self.fault = None  # (previous time, time, line) where it first does not increase

    def add(self, times, line_of) -> None:
        """The next rows' times; ``line_of(i)``: the file line of the ``i``-th of them."""
        if not len(times):
            return
        if self.first is None:
            self.first = times[0]
        if self.fault is None:
            ext = times if self.last is None else np.concatenate([[self.last], times])
            steps = np.diff(ext)
            if np.any(steps <= 0):
                k = int(np.argmax(steps <= 0))
                self.fault = (ext[k], ext[k + 1], line_of(k if self.last is not None else k + 1))
        for j, r in enumerate(self.rates):
            self.deviation[j] = max(self.deviation[j], rate_deviation(times, self.first, self.n, r))
        self.n += len(times)
        self.last = times[-1]

    def check(self, message: str, path: str) -> None:
        """FormatError at the line where the column does not increase, if it does not;
        ``message``: its text (``{0}``, ``{1}``: the two times)."""
        if self.fault is not None:
            before, after, line = self.fault
            raise FormatError(message.format(before, after), path, line)

    def even_rate(self, decimals: int | None, again) -> float | None:
        """:func:`even_rate` of the column, by another pass over it (``again()``: its times
        in blocks, as :meth:`add` had them)."""
        if self.n < 2:
            return None
        tol = rate_tolerance(decimals, self.first, self.last)
        candidates = rate_candidates(self.n, self.first, self.last)
        if not candidates:
            return None
        scan = TimeColumn(*candidates)
        for times in again():
            scan.add(times, lambda i: 0)
        return next((float(r) for r, d in zip(candidates, scan.deviation) if d <= tol), None)


# -- precision of what is written ----------------------------------------------

#: how far a writer's rounding may move a length, relative to the figure's size
ROUND_TRIP = 1e-9


def decimals_for(size: float, rel: float = ROUND_TRIP) -> int:
    """Decimals whose rounding (half a unit of the last) stays within ``rel * size``
    (a 1800 mm figure: 6; a 1.8 m one: 9); 6 when the size is not known."""
    if not (size > 0 and math.isfinite(size)):
        return 6
    return min(17, max(0, math.ceil(math.log10(0.5 / (rel * size)))))


def figure_size(positions, sample: int = 64) -> float:
    """The size of what ``(F, N, 3)`` positions show: the largest bounding-box diagonal of
    one frame (NaN ignored; up to ``sample`` frames looked at), 0 when nothing is seen."""
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 3 or not p.size:
        return 0.0
    step = max(1, len(p) // sample)
    size = 0.0
    for f in p[::step]:
        q = f[np.isfinite(f).all(axis=1)]
        if len(q):
            size = max(size, float(np.linalg.norm(q.max(axis=0) - q.min(axis=0))))
    return size


#: a text writer's default ``precision``: decimals chosen from the figure's size (see
#: :func:`writer_precision`); None writes each number's shortest exact text (``repr``)
def figure_size_chunks(chunks, frames: int, sample: int = 64) -> float:
    """:func:`figure_size` of the concatenation of ``chunks`` (``frames`` frames in all), a
    chunk at a time: the same frames looked at, so the same number."""
    step = max(1, frames // sample)
    picked: list[np.ndarray] = []
    seen = 0
    for c in chunks:
        p = np.asarray(c, dtype=np.float64)
        picked.extend(p[k].copy() for k in range(-seen % step, len(p), step))
        seen += len(p)
    return figure_size(np.stack(picked), len(picked)) if picked else 0.0


AUTO = "auto"


def writer_precision(precision, size: float):
    """What a text writer uses for ``precision``: :data:`AUTO` becomes the decimals that keep
    a round trip within ``ROUND_TRIP`` of ``size`` (the figure's, :func:`figure_size`);
    an int (rounding, as asked) and None (exact ``repr``) stay what they are."""
    if precision == AUTO:
        return decimals_for(size)
    return None if precision is None else int(precision)


# -- tables of numbers -------------------------------------------------------

def token_value(tok: bytes, path: str, line: int, allow_nan: bool) -> float:
    """The reference conversion of one data token: Python's float(), checked."""
    if NUMBER.fullmatch(tok):
        value = float(tok)
        if math.isfinite(value):
            return value
        raise FormatError(f"number out of range: {quote(decode(tok[:200]))}", path, line)
    if allow_nan and tok.lower() in NAN_TOKENS:
        return math.nan
    raise FormatError(f"expected a number, got {quote(decode(tok[:200]))}", path, line)


#: a table cell the TRC and CSV readers take for a number (numpy's grammar: nan and inf
#: are spelled out, the readers refuse inf later)
CELL_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?|[+-]?(nan|inf|infinity)", re.I)


def locate_bad_cell(rows, numbers, path, sep: str) -> FormatError:
    """The slow path, only after a bulk parse failed: the first ``sep``-separated cell of
    ``rows`` (file lines ``numbers``) that is no number, as a FormatError naming its line."""
    for row, n in zip(rows, numbers):
        for cell in row.split(sep):
            if not CELL_NUMBER.fullmatch(cell.strip()):
                return FormatError(f"cell {quote(cell.strip())} is not a number", path, n)
    return FormatError("the data block does not parse as numbers", path, numbers[0])


def ranked(err: FormatError, rank: int) -> FormatError:
    """``err`` marked with the place its kind has in the order a table reader checks a whole
    table in (0: first), so that a reader of blocks names the error a whole read would:
    :class:`FirstError`."""
    err.rank = rank
    return err


class FirstError:
    """The error a whole read of a table would raise, from the errors of its blocks: the one
    of the lowest :func:`ranked` rank, the first of those (a whole read checks every row
    for one kind of fault before the next kind)."""

    def __init__(self):
        self.error = None

    def add(self, err: FormatError) -> None:
        """The error of the next block (an unranked one is raised at once)."""
        rank = getattr(err, "rank", None)
        if rank is None:
            raise err
        if self.error is None or rank < self.error.rank:
            self.error = err

    @property
    def settled(self) -> bool:
        """Whether no later block can change it (an error of the first kind was found)."""
        return self.error is not None and self.error.rank == 0

    def check(self) -> None:
        if self.error is not None:
            raise self.error


def cut_in_a_line(data) -> bool:
    """Whether ``data`` (the lines of a file) ends inside a line: its last line has no newline."""
    return bytes(data[-1:]) not in (b"", b"\n")


def whole_lines(data):
    """``data`` up to and with its last newline: a last line cut in the middle dropped."""
    return data[:bytes(data).rfind(b"\n") + 1]


def _check_count(n: int, ncols: int, path: str, line: int, what: str):
    if n != ncols:
        raise FormatError(f"{what} has {n} values, expected {ncols}", path, line)


def line_values(raw: bytes, ncols: int, path: str, line: int, allow_nan: bool, what: str):
    """The values of one data line (reference path), or FormatError naming the line."""
    toks = raw.split()
    _check_count(len(toks), ncols, path, line, what)
    return [token_value(t, path, line, allow_nan) for t in toks]


def parse_table_reference(data, ncols: int, max_rows: int, path: str, first_line: int = 1,
                          allow_nan: bool = False, what: str = "line"):
    """Reference parser: ``(rows (n, ncols) float64, excess_line or None)``.

    ``data`` holds whole lines, the first being file line ``first_line``.
    Reading stops at the first non-blank line beyond ``max_rows`` rows and
    reports its line number as ``excess_line`` (the caller words the error).
    """
    rows = []
    for i, raw in enumerate(bytes(data).split(b"\n")):
        if not raw.strip():
            continue
        if len(rows) >= max_rows:
            return _as_table(rows, ncols), first_line + i
        rows.append(line_values(raw, ncols, path, first_line + i, allow_nan, what))
    return _as_table(rows, ncols), None


def _as_table(rows, ncols):
    return np.array(rows, dtype=np.float64).reshape(len(rows), ncols)


#: Files smaller than this are parsed and written in plain Python (about 10 MB/s):
#: quicker than importing numba and loading the cached kernels (about 0.5 s), so
#: ``mocapctl info walk.bvh`` answers at once. Larger ones go through the kernels.
JIT_MIN_BYTES = 2_000_000


def use_kernel(nbytes: int | None) -> bool:
    """Whether a file of ``nbytes`` (None: not known, e.g. a pipe) is worth the numba kernels."""
    from formats.jit import DISABLED

    return not DISABLED and (nbytes is None or nbytes >= JIT_MIN_BYTES)


def parse_table(data, ncols: int, max_rows: int, path: str, first_line: int = 1,
                allow_nan: bool = False, what: str = "line", kernel=None, jit: bool | None = None):
    """``parse_table_reference``'s result, computed by the numba kernel when it pays.

    ``jit``: use the kernel (None: decide by ``len(data)``, see :func:`use_kernel`;
    a reader of a long file in chunks decides once for the whole file).
    ``kernel`` (tests only) substitutes another ``parse_rows``, e.g. its
    interpreted ``py_func``.
    """
    if jit is None:
        jit = use_kernel(len(data))
    if kernel is None and (not jit or ncols == 0):
        return parse_table_reference(data, ncols, max_rows, path, first_line, allow_nan, what)
    from formats import _bvh_kernels as k

    kernel = kernel or k.parse_rows

    buf = np.frombuffer(data, dtype=np.uint8)
    # Allocate by the data present, never by what a header claims.
    capacity = min(max_rows, buf.size // 2 + 1)  # a row takes >= 2 bytes ("0\n")
    if capacity > 1024:
        capacity = min(capacity, k.count_lines(buf))
    out = np.empty((capacity, ncols), dtype=np.float64)
    row_line = np.empty(capacity, dtype=np.int64)
    row_flag = np.zeros(capacity, dtype=np.uint8)
    nrows, status, err_line, err_start = kernel(buf, ncols, out, row_line, row_flag, allow_nan)
    lines = bytes(data).split(b"\n") if (status == k.BAD_LINE or row_flag[:nrows].any()) else None
    # Tokens outside the fast path (long mantissas, big exponents): float() them,
    # in line order, so the first bad line is the one named, as in the reference.
    for r in np.flatnonzero(row_flag[:nrows]):
        li = int(row_line[r])
        out[r] = line_values(lines[li], ncols, path, first_line + li, allow_nan, what)
    if status == k.BAD_LINE:
        # The reference words the precise message for this line.
        line_values(lines[err_line], ncols, path, first_line + err_line, allow_nan, what)
        raise AssertionError("kernel and reference disagree on line "
                             f"{first_line + err_line}")  # pragma: no cover
    excess = first_line + err_line if status == k.EXCESS_ROW else None
    return out[:nrows], excess


def line_count(data) -> int:
    """Lines in ``data``, a last line without a newline included."""
    data = bytes(data)
    return data.count(b"\n") + (1 if data and not data.endswith(b"\n") else 0)


# -- writing tables ----------------------------------------------------------

def write_rows(fp, table: np.ndarray, precision, sep=" ", batch=4096, kernel=None):
    """``table``'s rows as text lines: ``"%.{precision}f"`` values, or ``repr`` for None.

    NaN is written ``nan``. Fixed precision goes through the numba kernel
    ``format_rows`` (the same digits as ``%`` formatting); a batch of rows
    with values beyond its exact range, or everything with the JIT disabled,
    is formatted by Python.
    """
    n, c = table.shape
    if c == 0:
        return
    if precision is None:
        for start in range(0, n, batch):
            fp.write("".join(sep.join(map(repr, row)) + "\n"
                             for row in table[start:start + batch].tolist()))
        return
    precision = int(precision)
    line = sep.join([f"%.{precision}f"] * c) + "\n"
    fast = (0 <= precision <= 17 and len(sep) == 1 and sep.isascii()
            and (kernel is not None or use_kernel(table.size * (precision + 4))))  # ~ bytes written
    if fast:
        from formats import _bvh_kernels as k

        kernel = kernel or k.format_rows
        step = max(1, min(batch, (1 << 23) // (c * (precision + 20) + 1)))
        buf = np.empty(step * (c * (precision + 20) + 1), dtype=np.uint8)
        for start in range(0, n, step):
            part = np.ascontiguousarray(table[start:start + step], dtype=np.float64)
            size = kernel(part, precision, ord(sep), buf)
            if size >= 0:
                fp.write(buf[:size].tobytes().decode("ascii"))
            else:  # values beyond the kernel's exact range: Python formats this batch
                fp.write((line * len(part)) % tuple(part.ravel().tolist()))
        return
    for start in range(0, n, batch):
        part = table[start:start + batch]
        fp.write((line * len(part)) % tuple(part.ravel().tolist()))
