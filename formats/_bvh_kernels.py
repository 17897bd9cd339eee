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


@jit
def count_lines(buf):
    """Newlines in ``buf`` (uint8), plus one: an upper bound on its rows."""
    n = 1
    for i in range(buf.size):
        if buf[i] == 10:
            n += 1
    return n


@jit
def parse_rows(buf, ncols, out, row_line, row_flag, allow_nan):
    """Parse ``buf`` (uint8) into ``out`` (rows, ncols).

    Returns ``(rows, status, line, pos)``: the rows filled; ``OK``,
    ``BAD_LINE`` or ``EXCESS_ROW``; for the latter two the 0-based line
    index in ``buf`` and the byte offset where it was found. For each row,
    ``row_line`` gets its line index and ``row_flag`` 1 when some token needs
    ``float()``.
    """
    p10 = np.empty(23, dtype=np.float64)
    p = 1.0
    for k in range(23):
        p10[k] = p
        p *= 10.0
    n = buf.size
    cap = out.shape[0]
    i = 0
    line = 0
    row = 0
    while i <= n:
        col = 0
        flag = 0
        line_start = i
        while i < n and buf[i] != 10:
            c = buf[i]
            if c == 32 or c == 9 or c == 13 or c == 11 or c == 12:
                i += 1
                continue
            if col == 0 and row >= cap:
                return row, EXCESS_ROW, line, line_start
            # one token
            neg = False
            if c == 45 or c == 43:
                neg = c == 45
                i += 1
            m = 0
            nd = 0
            e10 = 0
            slow = False
            dot = False
            while i < n and buf[i] >= 48 and buf[i] <= 57:
                if m < _DIGIT_LIMIT:
                    m = m * 10 + (int(buf[i]) - 48)
                else:
                    e10 += 1
                    slow = True
                nd += 1
                i += 1
            if i < n and buf[i] == 46:
                dot = True
                i += 1
                while i < n and buf[i] >= 48 and buf[i] <= 57:
                    if m < _DIGIT_LIMIT:
                        m = m * 10 + (int(buf[i]) - 48)
                        e10 -= 1
                    else:
                        slow = True
                    nd += 1
                    i += 1
            value = 0.0
            if nd == 0:
                # not a number, unless a "nan" where missing data are allowed
                if (allow_nan and not dot and i + 2 < n and (buf[i] | 32) == 110
                        and (buf[i + 1] | 32) == 97 and (buf[i + 2] | 32) == 110):
                    i += 3
                    value = np.nan
                else:
                    return row, BAD_LINE, line, line_start
            else:
                if i < n and (buf[i] == 101 or buf[i] == 69):
                    i += 1
                    eneg = False
                    if i < n and (buf[i] == 45 or buf[i] == 43):
                        eneg = buf[i] == 45
                        i += 1
                    ed = 0
                    ev = 0
                    while i < n and buf[i] >= 48 and buf[i] <= 57:
                        if ev < 100000:
                            ev = ev * 10 + (int(buf[i]) - 48)
                        ed += 1
                        i += 1
                    if ed == 0:
                        return row, BAD_LINE, line, line_start
                    if eneg:
                        e10 -= ev
                    else:
                        e10 += ev
                if m == 0:
                    value = 0.0
                elif slow or m >= _TWO53 or e10 > 22 or e10 < -22:
                    slow = True
                elif e10 >= 0:
                    value = float(m) * p10[e10]
                else:
                    value = float(m) / p10[-e10]
                if slow:
                    flag = 1
                if neg:
                    value = -value
            if i < n:
                c = buf[i]
                if not (c == 32 or c == 9 or c == 13 or c == 11 or c == 12 or c == 10):
                    return row, BAD_LINE, line, line_start
            if col < ncols:
                out[row, col] = value
            col += 1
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
