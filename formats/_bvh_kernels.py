"""numba kernel: lines of whitespace-separated decimal numbers, parsed in one pass.

``parse_rows`` scans the bytes once, counts the values on each line (so the
caller can name a bad line) and converts each token with Clinger's fast path:
a decimal mantissa ``m < 2**53`` times ``10**e`` with ``|e| <= 22`` is exactly
``m * 10.0**e`` or ``m / 10.0**-e`` in one correctly rounded IEEE operation,
which is what ``float()`` returns. Tokens outside that path (more than 17
significant digits, big exponents) mark their row for the caller to convert
with ``float()``. The reference is ``formats._text.parse_table_reference``;
``formats._text.parse_table`` drives this kernel and words the errors.

Self-contained on purpose (numba's cache does not see other modules' changes).
"""

from __future__ import annotations

import math

import numpy as np

from formats.jit import jit

OK = 0
BAD_LINE = 1  # a line with a bad token or the wrong number of values
EXCESS_ROW = 2  # a non-blank line beyond ``out``'s rows

_TWO53 = 9007199254740992
_DIGIT_LIMIT = 100000000000000000  # 1e17: m * 10 + d stays below 2**63
_P10 = tuple(float(10 ** k) for k in range(23))  # 10.0**k, each exact


@jit
def count_lines(buf):
    """Newlines in ``buf`` (uint8), plus one: an upper bound on its rows."""
    n = 1
    for i in range(buf.size):
        if buf[i] == 10:
            n += 1
    return n


@jit(inline="always")
def _is_space(c):
    """Whitespace between the numbers of a line (the newline, 10, ends the line)."""
    return c == 32 or c == 9 or c == 13 or c == 11 or c == 12


@jit(inline="always")
def _ends_number(c):
    """What may follow a number: whitespace or the newline."""
    return _is_space(c) or c == 10


@jit(inline="always")
def _is_digit(c):
    return c >= 48 and c <= 57


@jit(inline="always")
def _mantissa(buf, i, n):
    """The digits at ``buf[i]``, a decimal point among them: ``(i, m, nd, e10, slow, dot)``,
    the position after them, the mantissa ``m`` of their first 17 or so digits, how many
    digits, the power of ten ``m`` is scaled by, whether digits were dropped (then
    ``float()`` converts the number), and whether there was a point."""
    m = 0
    nd = 0
    e10 = 0
    slow = False
    while i < n and _is_digit(buf[i]):
        if m < _DIGIT_LIMIT:
            m = m * 10 + (int(buf[i]) - 48)
        else:
            e10 += 1
            slow = True
        nd += 1
        i += 1
    dot = i < n and buf[i] == 46
    if dot:
        i += 1
        while i < n and _is_digit(buf[i]):
            if m < _DIGIT_LIMIT:
                m = m * 10 + (int(buf[i]) - 48)
                e10 -= 1
            else:
                slow = True
            nd += 1
            i += 1
    return i, m, nd, e10, slow, dot


@jit(inline="always")
def _exponent(buf, i, n, e10):
    """The digits of an exponent at ``buf[i]`` (past its ``e``), a sign first, added to
    ``e10``: ``(i, e10, ok)``; not ``ok`` when there are no digits."""
    eneg = False
    if i < n and (buf[i] == 45 or buf[i] == 43):
        eneg = buf[i] == 45
        i += 1
    ed = 0
    ev = 0
    while i < n and _is_digit(buf[i]):
        if ev < 100000:
            ev = ev * 10 + (int(buf[i]) - 48)
        ed += 1
        i += 1
    if eneg:
        ev = -ev
    return i, e10 + ev, ed > 0


@jit(inline="always")
def _scaled(m, e10, slow, neg):
    """``±m * 10**e10`` by Clinger's fast path: ``(value, slow)``, ``slow`` when the path
    does not apply (the value is then left to ``float()``)."""
    value = 0.0
    if m == 0:
        value = 0.0
    elif slow or m >= _TWO53 or e10 > 22 or e10 < -22:
        slow = True
    elif e10 >= 0:
        value = float(m) * _P10[e10]
    else:
        value = float(m) / _P10[-e10]
    return (-value if neg else value), slow


@jit(inline="always")
def _is_nan(buf, i, n):
    """Whether ``nan`` (any case) is at ``buf[i]``, with a byte after it."""
    return (i + 2 < n and (buf[i] | 32) == 110 and (buf[i + 1] | 32) == 97
            and (buf[i + 2] | 32) == 110)


@jit(inline="always")
def _line(buf, i, n, ncols, out, row, allow_nan):
    """The numbers of the line at ``buf[i]`` into ``out[row]`` (the first ``ncols``):
    ``(i, count, flag, status)``, the position of the line's newline (or the end), how
    many numbers, 1 when some number needs ``float()``, and ``OK``, ``BAD_LINE`` (a bad
    token) or ``EXCESS_ROW`` (a number, and ``row`` is past ``out``'s rows). The token
    loop is here rather than in a helper per number: that call costs 5% (measured)."""
    col = 0
    flag = 0
    while i < n and buf[i] != 10:
        c = buf[i]
        if _is_space(c):
            i += 1
            continue
        if col == 0 and row >= out.shape[0]:
            return i, col, flag, EXCESS_ROW
        neg = c == 45
        if neg or c == 43:
            i += 1
        i, m, nd, e10, slow, dot = _mantissa(buf, i, n)
        if nd == 0:
            # not a number, unless a "nan" where missing data are allowed
            if not (allow_nan and not dot and _is_nan(buf, i, n)):
                return i, col, flag, BAD_LINE
            i += 3
            value = np.nan
        else:
            if i < n and (buf[i] == 101 or buf[i] == 69):
                i, e10, ok = _exponent(buf, i + 1, n, e10)
                if not ok:
                    return i, col, flag, BAD_LINE
            value, slow = _scaled(m, e10, slow, neg)
            if slow:
                flag = 1
        if i < n and not _ends_number(buf[i]):
            return i, col, flag, BAD_LINE
        if col < ncols:
            out[row, col] = value
        col += 1
    return i, col, flag, OK


@jit
def parse_rows(buf, ncols, out, row_line, row_flag, allow_nan):
    """Parse ``buf`` (uint8) into ``out`` (rows, ncols).

    Returns ``(rows, status, line, pos)``: the rows filled; ``OK``,
    ``BAD_LINE`` or ``EXCESS_ROW``; for the latter two the 0-based line
    index in ``buf`` and the byte offset where it was found. For each row,
    ``row_line`` gets its line index and ``row_flag`` 1 when some token needs
    ``float()``.
    """
    n = buf.size
    i = 0
    line = 0
    row = 0
    while i <= n:
        line_start = i
        i, col, flag, status = _line(buf, i, n, ncols, out, row, allow_nan)
        if status != OK:
            return row, status, line, line_start
        if col != 0:
            if col != ncols:
                return row, BAD_LINE, line, line_start
            row_line[row] = line
            row_flag[row] = flag
            row += 1
        i += 1  # past the newline (or past the end)
        line += 1
    return row, OK, line, n


_SPLIT = 134217729.0  # 2**27 + 1, Veltkamp's splitter for doubles


@jit
def format_rows(table, precision, sep, out):
    """Write ``table``'s rows into ``out`` (uint8) as ``"%.{precision}f"`` text.

    Each value is ``sep``-separated, each row ends with ``\\n``; NaN is
    ``nan``. Rounding is exact (the same digits as Python's ``%`` formatting,
    ties to even): ``|x| * 10**precision`` is computed exactly as a double
    sum (Dekker's product) and rounded by its fractional part. The caller
    guarantees ``precision <= 17``, ``|x| * 10**precision < 2**51`` and
    ``out`` large enough (``rows * (cols * (precision + 20) + 1)``).
    Returns the number of bytes written.
    """
    scale = 1.0
    iscale = 1
    for _ in range(precision):
        scale *= 10.0
        iscale *= 10
    t = _SPLIT * scale
    sh = t - (t - scale)
    sl = scale - sh
    digits = np.empty(24, dtype=np.uint8)
    pos = 0
    rows, cols = table.shape
    for r in range(rows):
        for c in range(cols):
            if c:
                out[pos] = sep
                pos += 1
            x = table[r, c]
            if x != x:
                out[pos] = 110
                out[pos + 1] = 97
                out[pos + 2] = 110
                pos += 3
                continue
            if math.copysign(1.0, x) < 0.0:
                out[pos] = 45
                pos += 1
                x = -x
            p = x * scale
            if not p < 2251799813685248.0:  # 2**51 (or inf): not exact here
                return -1
            t = _SPLIT * x
            xh = t - (t - x)
            xl = x - xh
            err = ((xh * sh - p) + xh * sl + xl * sh) + xl * sl
            fl = math.floor(p)
            frac = p - fl
            n = np.int64(fl)
            if frac > 0.5 or (frac == 0.5 and (err > 0.0 or (err == 0.0 and n % 2 == 1))):
                n += 1
            whole = n // iscale
            part = n - whole * iscale
            nd = 0
            while True:
                digits[nd] = 48 + whole % 10
                nd += 1
                whole //= 10
                if whole == 0:
                    break
            for k in range(nd - 1, -1, -1):
                out[pos] = digits[k]
                pos += 1
            if precision > 0:
                out[pos] = 46
                pos += 1
                for k in range(precision - 1, -1, -1):
                    out[pos + k] = 48 + part % 10
                    part //= 10
                pos += precision
        out[pos] = 10
        pos += 1
    return pos
