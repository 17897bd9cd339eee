"""The numba table kernel against its plain-Python reference, compiled and interpreted.

``formats._text.parse_table_reference`` (one ``float()`` per token) defines
the answer; the kernel (``formats._bvh_kernels.parse_rows``) must give the
same values bit for bit and fail on the same line with the same message.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from formats import FormatError
from formats import _bvh_kernels as k
from formats._text import parse_table, parse_table_reference

KERNELS = {"compiled": k.parse_rows, "interpreted": getattr(k.parse_rows, "py_func", k.parse_rows)}


def outcome(fn, *args, **kw):
    """``("ok", values bytes, shape, excess)`` or ``("error", message)``."""
    try:
        rows, excess = fn(*args, **kw)
    except FormatError as err:
        return ("error", str(err))
    return ("ok", rows.tobytes(), rows.shape, excess)


def both(data: bytes, ncols: int, max_rows: int = 10**9, allow_nan=False):
    ref = outcome(parse_table_reference, data, ncols, max_rows, "t.bvh", 5, allow_nan, "row")
    for name, kern in KERNELS.items():
        got = outcome(parse_table, data, ncols, max_rows, "t.bvh", 5, allow_nan, "row",
                      kernel=kern)
        assert got == ref, name
    return ref


# tokens the way writers print numbers, and the awkward ones
FLOATS = st.floats(allow_nan=False, allow_infinity=False, width=64)
FORMATS = st.sampled_from(["{!r}", "{:.0f}", "{:.3f}", "{:.6f}", "{:.17g}", "{:.20g}", "{:.6e}",
                           "{:.15E}", "{:+.4f}", "{:.25f}"])


@st.composite
def tokens(draw):
    kind = draw(st.integers(0, 3))
    if kind == 0:
        return draw(FORMATS).format(draw(FLOATS))
    if kind == 1:
        return str(draw(st.integers(-10**25, 10**25)))
    if kind == 2:  # hand-built decimal syntax: leading zeros, bare dots, exponents
        sign = draw(st.sampled_from(["", "-", "+"]))
        ip = draw(st.text("0123456789", max_size=22))
        fp = draw(st.text("0123456789", max_size=22))
        dot = draw(st.booleans())
        if not ip and not fp:
            ip = "0"
        if not dot:
            ip, fp = ip + fp or "0", ""
        mant = ip + ("." + fp if dot else "")
        exp = draw(st.one_of(st.just(""), st.integers(-400, 400).map(
            lambda e: draw(st.sampled_from(["e", "E"])) + str(e))))
        return sign + mant + exp
    return draw(FORMATS).format(draw(st.floats(-1e-300, 1e-300)))


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 5), st.data())
def test_kernel_values_are_bit_identical_to_float(ncols, data):
    nrows = data.draw(st.integers(0, 4))
    toks = [[data.draw(tokens()) for _ in range(ncols)] for _ in range(nrows)]
    seps = data.draw(st.sampled_from([" ", "\t", " \t ", "  "]))
    ends = data.draw(st.sampled_from(["\n", "\r\n", " \n"]))
    text = ends.join(seps.join(r) for r in toks) + data.draw(st.sampled_from(["", "\n", "\n\n "]))
    ref = both(text.encode(), ncols)
    if ref[0] == "ok":
        expected = np.array([[float(t) for t in r] for r in toks], dtype=np.float64)
        assert ref[1] == expected.reshape(nrows, ncols).tobytes()


@settings(max_examples=400, deadline=None)
@given(st.binary(max_size=60), st.integers(0, 4), st.integers(0, 5), st.booleans())
def test_kernel_and_reference_agree_on_arbitrary_bytes(data, ncols, max_rows, allow_nan):
    both(data, ncols, max_rows, allow_nan)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.sampled_from(["1", "-2.5", "nan", "NaN", "-nan", "+.5", "1e", ".", "-", "e3",
                                 "1.e5", "1x", "nanx", "na", "inf", "1_0", " ", "\t", "\n", "\r",
                                 "\x0b", "\x0c", "\x85", "1e99999", "0e99999", "١"]),
                max_size=14), st.integers(1, 3), st.booleans())
def test_kernel_and_reference_agree_on_edge_tokens(parts, ncols, allow_nan):
    both("".join(parts).encode(), ncols, 5, allow_nan)


@pytest.mark.parametrize("name", list(KERNELS))
def test_kernel_names_the_bad_line(name):
    data = b"1 2\n\n3 4\n5\n"
    with pytest.raises(FormatError, match=r"^t\.bvh:8: row has 1 values, expected 2$"):
        parse_table(data, 2, 10, "t.bvh", 5, what="row", kernel=KERNELS[name])


@pytest.mark.parametrize("name", list(KERNELS))
def test_kernel_reports_the_first_line_beyond_max_rows(name):
    rows, excess = parse_table(b"1\n2\n\n3\n", 1, 2, "t", 1, kernel=KERNELS[name])
    assert rows.tolist() == [[1.0], [2.0]] and excess == 4


def test_clinger_fast_path_edges():
    # exactly at the limits of the fast path, and just past them (float() fallback)
    toks = ["9007199254740991", "9007199254740993", "1e22", "1e23", "1e-22", "1e-23",
            "123456789012345678901234567890", "0.1", "0.30000000000000004", "2.2250738585072014e-308",
            "4.9e-324", "1.7976931348623157e308", "-0.0", "0e0", "00000000000000000000001.5"]
    data = "\n".join(toks).encode()
    ref = both(data, 1)
    assert ref[1] == np.array([float(t) for t in toks]).tobytes()


# -- formatting: the kernel writes what "%.Nf" writes ---------------------------

FORMATTERS = {"compiled": k.format_rows, "interpreted": getattr(k.format_rows, "py_func", k.format_rows)}


def formatted(table, precision, sep=" ", kernel=None):
    import io

    from formats._text import write_rows

    buf = io.StringIO()
    write_rows(buf, table, precision, sep=sep, kernel=kernel)
    return buf.getvalue()


def python_formatted(table, precision, sep=" "):
    return "".join(sep.join(f"%.{precision}f" % v for v in row) + "\n" for row in table.tolist())


# exact ties (k / 2**m), values near rounding boundaries, tiny and signed zeros
AWKWARD = st.one_of(
    st.floats(-1e6, 1e6, allow_nan=False),
    st.builds(lambda k, m: k / 2.0 ** m, st.integers(-10**6, 10**6), st.integers(0, 12)),
    st.builds(lambda k, p: float(f"{k}5e-{p + 1}"), st.integers(-10**5, 10**5), st.integers(0, 8)),
    st.sampled_from([0.0, -0.0, 5e-324, -1e-300, 0.5, 1.5, 2.5, -2.5, 0.125, 0.375, 1e9 + 0.5]),
    st.just(float("nan")),
)


@settings(max_examples=400, deadline=None)
@given(st.integers(1, 4), st.integers(0, 9), st.data())
def test_format_kernel_writes_the_digits_python_writes(cols, precision, data):
    rows = data.draw(st.integers(0, 3))
    vals = data.draw(st.lists(AWKWARD, min_size=rows * cols, max_size=rows * cols))
    table = np.array(vals, dtype=np.float64).reshape(rows, cols)
    expected = python_formatted(table, precision)
    for name, kern in FORMATTERS.items():
        assert formatted(table, precision, kernel=kern) == expected, name


def test_format_kernel_edges():
    table = np.array([[2.0 ** 51 / 1e6 * 0.999, -0.0, 1e-7, -4e-7, 0.0000005, 0.0000015, 123.4565]])
    for precision in (0, 3, 6, 17):
        expected = python_formatted(table, precision)
        for kern in FORMATTERS.values():
            assert formatted(table, precision, kernel=kern) == expected
    # out of the kernel's exact range: Python formats, same text
    big = np.array([[1e300, -3e15, 0.5]])
    assert formatted(big, 6, kernel=k.format_rows) == python_formatted(big, 6)
