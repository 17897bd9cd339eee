"""AOA (Adaptive Optics) marker files: the paper's sample, missing markers, errors, round trips."""

from __future__ import annotations

import io

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from formats import FormatError, aoa
from formats.model import MarkerTake

# The 2007 paper's Fig. 9: the comment and header lines exactly as printed
# (tabs included), then the first 20 marker lines of frame 0.
FIG9_HEAD = "AOA File written by Seowon Pro Motion\t\t\nframes = 1227\tnumarkers = 23\thz = 30\n"
FIG9_LINES = """-0.004\t36.508\t-0.087
4.098\t36.508\t-0.323
5.042\t19.008\t-0.276
5.087\t3.508\t-0.241
5.033\t-0.008\t-1.721
-4.999\t36.508\t0.148
-4.996\t19.008\t0.197
-4.994\t3.508\t0.239
-5.064\t0.002\t-1.244
-0.051\t39.508\t-1.086
0.054\t58.502\t0.017
6.547\t58.484\t-0.289
6.512\t46.484\t-0.321
6.484\t36.984\t-0.344
6.464\t29.984\t-0.343
0.054\t58.502\t0.017
-6.439\t58.520\t0.323
-6.472\t46.520\t0.331
-6.496\t37.021\t0.378
-6.518\t30.021\t0.344
""".splitlines()


def fig9_file() -> str:
    """A whole file with Fig. 9's header: 1227 frames of 23 markers (the 20 shown + 3)."""
    frame = FIG9_LINES + ["1.0\t2.0\t3.0", "nan\tnan\tnan", "-1e-3\t0\t7"]
    return FIG9_HEAD + "\n".join(frame * 1227) + "\n"


def test_reads_a_file_with_the_papers_header_line():
    take = aoa.read(io.BytesIO(fig9_file().encode()), name="fig9.aoa")
    assert take.positions.shape == (1227, 23, 3)
    assert take.frame_rate == 30.0 and take.names is None and take.units is None
    assert take.metadata["comment"] == "AOA File written by Seowon Pro Motion"
    assert take.positions[0, 0].tolist() == [-0.004, 36.508, -0.087]
    assert take.positions[1226, 19].tolist() == [-6.518, 30.021, 0.344]
    assert np.isnan(take.positions[:, 21]).all()
    assert not np.isnan(take.positions[:, 22]).any()


@pytest.mark.parametrize("header", [
    "frames = 2 nummarkers = 2 hz = 60",
    "nummarkers = 2\thz = 60\tframes = 2",
    "frames = 2  markers = 2  hz = 60.0",
    "FRAMES=2 NUMMARKERS=2 HZ=60",
])
def test_header_keys_in_any_order_and_spelling_with_or_without_comment(header):
    body = "1 2 3\n4 5 6\n7 8 9\n10 11 12\n"
    for text in (header + "\n" + body, "some comment\n" + header + "\r\n" + body.replace("\n", "\r\n")):
        take = aoa.loads(text)
        assert take.positions.shape == (2, 2, 3) and take.frame_rate == 60.0
        assert take.positions[1, 1].tolist() == [10.0, 11.0, 12.0]


def test_missing_markers_are_written_as_nan_and_read_back_as_nan():
    pos = np.arange(2 * 3 * 3, dtype=float).reshape(2, 3, 3)
    pos[1, 2] = np.nan
    text = aoa.dumps(MarkerTake(pos, 120.0))
    assert "nan\tnan\tnan\n" in text
    back = aoa.loads(text)
    assert np.array_equal(back.positions, pos, equal_nan=True)


def test_a_nan_in_any_coordinate_makes_the_marker_missing():
    take = aoa.loads("frames = 1 nummarkers = 2 hz = 30\n1 NaN 3\n4 5 6\n")
    assert np.isnan(take.positions[0, 0]).all() and take.positions[0, 1].tolist() == [4, 5, 6]


ERRORS = [
    ("frames = 2 nummarkers = 1 hz = 30\n1 2 3\n", 2, "needs 2 marker lines, the file has 1"),
    ("frames = 1 nummarkers = 1 hz = 30\n1 2 3\n4 5 6\n", 3, "more marker lines than"),
    ("frames = 1 nummarkers = 2 hz = 30\n1 2 3\n4 5\n", 3, "marker line has 2 values, expected 3"),
    ("frames = 1 nummarkers = 1 hz = 30\n1 2 x\n", 2, "expected a number, got 'x'"),
    ("frames = 1 nummarkers = 1 hz = 30\n1 2 inf\n", 2, "expected a number, got 'inf'"),
    ("frames = 1 nummarkers = 1 hz = fast\n1 2 3\n", 1, "expected hz = <rate>"),
    ("frames = 1.5 nummarkers = 1 hz = 30\n", 1, "expected frames = <count>"),
    ("frames = 1 hz = 30\n1 2 3\n", 1, "header line lacks markers"),
    ("1 2 3\n" * 12, 10, "expected a header line"),
]


@pytest.mark.parametrize("text,line,message", ERRORS, ids=[e[2][:25] for e in ERRORS])
def test_bad_input_names_file_and_line(text, line, message):
    with pytest.raises(FormatError) as err:
        aoa.loads(text, "take.aoa")
    assert str(err.value).startswith(f"take.aoa:{line}: "), str(err.value)
    assert message in str(err.value)


def test_a_header_claiming_billions_of_frames_fails_without_allocating_for_them():
    with pytest.raises(FormatError, match="the file has 1"):
        aoa.loads("frames = 999999999999 nummarkers = 99999 hz = 30\n1 2 3\n")


def test_write_to_path_binary_and_text(tmp_path):
    take = aoa.loads("frames = 1 nummarkers = 1 hz = 29.97\n1.25 2 3\n")
    aoa.write(take, tmp_path / "t.aoa")
    binary, text = io.BytesIO(), io.StringIO()
    aoa.write(take, binary)
    aoa.write(take, text)
    assert (tmp_path / "t.aoa").read_bytes() == binary.getvalue() == text.getvalue().encode()
    assert text.getvalue().splitlines()[1:] == ["frames = 1\tnummarkers = 1\thz = 29.97",
                                                "1.250000\t2.000000\t3.000000"]
    assert aoa.read(tmp_path / "t.aoa").frame_rate == 29.97


COORD = st.one_of(st.floats(-1e6, 1e6, allow_nan=False), st.just(float("nan")))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 5), st.integers(1, 5), st.floats(0.5, 1000), st.data())
def test_round_trip_exact_with_repr_and_to_precision(frames, markers, hz, data):
    vals = data.draw(st.lists(COORD, min_size=frames * markers * 3, max_size=frames * markers * 3))
    pos = np.array(vals, dtype=float).reshape(frames, markers, 3)
    pos[np.isnan(pos).any(axis=2)] = np.nan
    take = MarkerTake(pos, hz)
    exact = aoa.loads(aoa.dumps(take, precision=None))
    assert exact.frame_rate == hz
    assert np.array_equal(exact.positions, pos, equal_nan=True)
    rounded = aoa.loads(aoa.dumps(take, precision=3))
    expected = np.array([float(f"{v:.3f}") for v in pos.ravel()]).reshape(pos.shape)
    assert np.array_equal(rounded.positions, expected, equal_nan=True)


VALID = "comment\nframes = 2 nummarkers = 2 hz = 30\n1 2 3\n4 5 6\n7 8 9\n10 11 12\n"


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(0, len(VALID) - 1), st.binary(max_size=3)),
                min_size=1, max_size=4))
def test_fuzz_mutated_files_only_ever_raise_format_error(edits):
    data = bytearray(VALID.encode())
    for pos, new in edits:
        data[pos:pos + 1] = new
    try:
        take = aoa.loads(bytes(data), "fuzz.aoa")
    except FormatError as err:
        assert str(err).startswith("fuzz.aoa")
    else:
        assert take.positions.ndim == 3 and take.positions.shape[2] == 3


def test_small_and_large_file_paths_read_the_same(monkeypatch):
    """The sample AOA through the plain-Python path (its default: a small file) and the kernel."""
    from formats import _text
    from tests.support.paths import DATA

    data = (DATA / "walk.aoa").read_bytes()
    monkeypatch.setattr(_text, "JIT_MIN_BYTES", 10 ** 12)
    plain = aoa.loads(data)
    monkeypatch.setattr(_text, "JIT_MIN_BYTES", 0)
    kernel = aoa.loads(data)
    assert plain.positions.tobytes() == kernel.positions.tobytes()
    assert aoa.dumps(plain) == aoa.dumps(kernel)
