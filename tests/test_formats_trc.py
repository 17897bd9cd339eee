"""formats.trc: OpenSim / Motion Analysis marker tables."""

import io

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from formats import FormatError, trc
from formats.model import MarkerTake
from tests.support.cli import main_cli
from tests.support.paths import corpus_files
from tests.support.trc_files import UNEVEN_TIMES, opensim_trc
from tests.support.mutations import flip_cut_insert

HEADER = ("PathFileType\t4\t(X/Y/Z)\tt.trc\r\n"
          "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\r\n"
          "100.00\t100.00\t        3\t2\tmm\t100.00\t1\t        3\r\n"
          "Frame#\tTime\tLASI\t\t\tR.ASI\t\t\t\r\n"
          "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\t\r\n"
          "\r\n")


def small_file(body: str) -> io.BytesIO:
    return io.BytesIO((HEADER + body).encode())


def test_reads_the_quirks_real_files_have():
    # CRLF, trailing tabs, NumFrames padded with spaces, E-notation, empty cells.
    take = trc.read(small_file("1\t0.00\t1\t2\t3\t-2.73E-01\t5\t6\t\r\n"
                               "2\t0.01\t\t\t\t4\t5\t6\r\n"
                               "3\t0.02\t7\t8\t9\t\t\t\r\n"), name="t.trc")
    assert take.names == ["LASI", "R.ASI"]
    assert take.frame_rate == 100.0 and take.units == "mm"
    assert take.positions.shape == (3, 2, 3)
    np.testing.assert_array_equal(take.positions[0], [[1, 2, 3], [-0.273, 5, 6]])
    assert np.isnan(take.positions[1, 0]).all() and np.isnan(take.positions[2, 1]).all()
    assert take.metadata["first_frame"] == 1 and take.metadata["num_frames_declared"] == 3


@pytest.mark.parametrize("path", corpus_files("*.trc"), ids=lambda p: p.name)
def test_every_corpus_trc_reads(path):
    take = trc.read(path)
    header = take.metadata["trc_header"]
    assert take.frame_count == int(header["NumFrames"])
    assert take.marker_count == int(header["NumMarkers"]) == len(take.names)
    assert take.units in ("mm", "m")
    assert np.isfinite(take.positions).all()


def test_gait_corpus_values(corpus):
    take = trc.read(corpus / "opensim_gait10dof18musc_walk.trc")
    assert (take.frame_count, take.marker_count, take.frame_rate, take.units) == (10, 41, 60.0, "mm")
    assert take.names[:3] == ["R.ASIS", "L.ASIS", "V.Sacral"]
    np.testing.assert_array_equal(take.positions[0, 0], [617.24762, 1055.27502, 170.78198])


def test_eformat_corpus_values(corpus):
    take = trc.read(corpus / "opensim_dataWithEformat.trc")
    assert (take.frame_count, take.marker_count, take.units) == (5, 14, "m")
    assert take.frame_rate == pytest.approx(119.88012)
    np.testing.assert_array_equal(take.positions[0, 0], [-0.273, 0.0746, -1.57])
    assert take.metadata["start_time"] == pytest.approx(0.008342)


def random_take(seed: int, frames=7, markers=4) -> MarkerTake:
    rng = np.random.default_rng(seed)
    pos = np.round(rng.normal(0, 500, (frames, markers, 3)), 6)
    pos[rng.random((frames, markers)) < 0.2] = np.nan
    return MarkerTake(pos, 120.0, [f"M.{i}" for i in range(markers)], "mm", {"first_frame": 5})


@pytest.mark.parametrize("seed", range(3))
def test_write_then_read_round_trips(seed):
    take = random_take(seed)
    buf = io.BytesIO()
    trc.write(take, buf)
    back = trc.read(io.BytesIO(buf.getvalue()))
    np.testing.assert_array_equal(back.positions, take.positions)  # 6 decimals written, 6 kept
    assert back.names == take.names and back.units == "mm" and back.frame_rate == 120.0
    assert back.metadata["first_frame"] == 5


@pytest.mark.parametrize("path", corpus_files("*.trc"), ids=lambda p: p.name)
def test_corpus_round_trips_through_our_writer(path, tmp_path):
    take = trc.read(path)
    trc.write(take, tmp_path / "out.trc")
    back = trc.read(tmp_path / "out.trc")
    np.testing.assert_allclose(back.positions, take.positions, atol=5e-7)
    assert back.names == take.names and back.units == take.units
    assert back.frame_rate == pytest.approx(take.frame_rate)


@pytest.mark.parametrize("body, line, message", [
    ("1\t0\t1\t2\tx\t4\t5\t6\r\n", 7, "cell 'x' is not a number"),
    ("1\t0\t1\t2\t3\t4\t5\t6\r\n2\t0.01\t1\t2\t3\t4\t5\t6\t7\r\n", 8, "9 cells"),
    ("\t0\t1\t2\t3\t4\t5\t6\r\n", 7, "Frame# and Time must be numbers"),
    ("1\t0\t1\t2\t3\t4\t5\t6\r\n2\t0.01\t1\tinf\t3\t4\t5\t6\r\n", 8, "must be finite"),
    ("1\t0\t1\t2\t3\t4\t5\t1_000\r\n", 7, "cell '1_000' is not a number"),
])
def test_bad_data_names_file_and_line(body, line, message):
    with pytest.raises(FormatError) as err:
        trc.read(small_file(body), name="t.trc")
    assert str(err.value).startswith(f"t.trc:{line}: ")
    assert message in str(err.value) and "\n" not in str(err.value)


def test_bad_header_names_its_line():
    bad = HEADER.replace("\t2\tmm", "\ttwo\tmm")
    with pytest.raises(FormatError, match=r"^t.trc:3: NumMarkers 'two' is not a number"):
        trc.read(io.BytesIO(bad.encode()), name="t.trc")
    with pytest.raises(FormatError, match=r"^t.trc:1: not a TRC file"):
        trc.read(io.BytesIO(b"hello\nworld\n\n"), name="t.trc")
    wrong_count = HEADER.replace("\t2\tmm", "\t3\tmm")
    with pytest.raises(FormatError, match=r"^t.trc:4: NumMarkers is 3 but this line names 2"):
        trc.read(io.BytesIO(wrong_count.encode()), name="t.trc")


def _valid_bytes() -> bytes:
    buf = io.BytesIO()
    trc.write(random_take(0, frames=3, markers=2), buf)
    return buf.getvalue()


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_mutated_files_raise_only_format_error(data):
    raw = flip_cut_insert(data, _valid_bytes(), b"\t\r\n .-eE0129xX#", cut=40, insert=8)
    try:
        take = trc.read(io.BytesIO(raw), name="fuzz.trc")
    except FormatError as err:
        assert str(err).startswith("fuzz.trc:") and "\n" not in str(err)
    else:
        assert take.positions.ndim == 3 and take.positions.shape[2] == 3


def test_precision_none_writes_every_number_exactly():
    rng = np.random.default_rng(7)
    take = MarkerTake(rng.normal(0, 1, (4, 2, 3)), 100.0, ["a", "b"], "m")
    take.positions[1, 1] = np.nan
    buf = io.BytesIO()
    trc.write(take, buf, precision=None)
    back = trc.read(io.BytesIO(buf.getvalue()))
    np.testing.assert_array_equal(back.positions, take.positions)


def test_blank_lines_among_rows_are_skipped_and_lines_still_counted():
    take = trc.read(small_file("1\t0\t1\t2\t3\t4\t5\t6\r\n\r\n \r\n2\t0.01\t1\t2\t3\t4\t5\t6\r\n\r\n"),
                    name="t.trc")
    assert take.frame_count == 2
    with pytest.raises(FormatError, match=r"^t.trc:10: cell 'y'"):
        trc.read(small_file("1\t0\t1\t2\t3\t4\t5\t6\r\n\r\n \r\n2\t0.01\t1\ty\t3\t4\t5\t6\r\n"),
                 name="t.trc")


def test_no_line_5_and_no_blank_line_before_the_data():
    text = HEADER.replace("\t\tX1\tY1\tZ1\tX2\tY2\tZ2\t\r\n\r\n", "") + "1\t0\t1\t2\t3\t4\t5\tz\r\n"
    with pytest.raises(FormatError, match=r"^t.trc:5: cell 'z'"):
        trc.read(io.BytesIO(text.encode()), name="t.trc")


@settings(max_examples=60, deadline=None)
@given(frames=st.integers(1, 6), markers=st.integers(1, 4), seed=st.integers(0, 2**32 - 1),
       gaps=st.floats(0, 1), trailing_tab=st.booleans())
def test_any_pattern_of_unseen_markers_reads_back(frames, markers, seed, gaps, trailing_tab):
    # Our writer ends rows with a tab (OpenSim); other writers do not: both must read back.
    rng = np.random.default_rng(seed)
    pos = np.round(rng.normal(0, 100, (frames, markers, 3)), 6)
    pos[rng.random((frames, markers)) < gaps] = np.nan
    buf = io.BytesIO()
    trc.write(MarkerTake(pos, 60.0, [f"m{i}" for i in range(markers)], "mm"), buf)
    data = buf.getvalue() if trailing_tab else buf.getvalue().replace(b"\t\n", b"\n")
    np.testing.assert_array_equal(trc.read(io.BytesIO(data)).positions, pos)


# ------------------------------------------------ a Time column that steps unevenly

UNEVEN_NOTE = ("the Time column steps unevenly, by 0.008 to 0.04 s: taking the rate of most steps, 25 Hz "
               "(0.04 s, as DataRate says), and each frame's time as read where the output holds times "
               "(TRC, CSV, a stream)")


def test_an_uneven_time_column_keeps_its_times_at_the_rate_of_its_typical_step(tmp_path):
    path = tmp_path / "walk5.trc"
    pos = opensim_trc(path)
    take = trc.read(path)
    assert take.frame_rate == 25.0 and "rate_declared" not in take.metadata
    assert take.metadata["notes"] == [UNEVEN_NOTE]
    np.testing.assert_array_equal(take.times, [float(f"{t:.6f}") for t in UNEVEN_TIMES])  # as read
    np.testing.assert_array_equal(take.positions, pos)
    parts = list(trc.read_chunks(path, size=50))  # in blocks: the same times
    np.testing.assert_array_equal(np.concatenate([p.times for p in parts]), take.times)
    assert parts[0].metadata["notes"] == [UNEVEN_NOTE] and "notes" not in parts[1].metadata


def test_an_even_time_column_carries_no_times(tmp_path):
    opensim_trc(tmp_path / "even.trc", times=[round(i * 0.04, 6) for i in range(112)])
    take = trc.read(tmp_path / "even.trc")
    assert take.times is None and take.frame_rate == 25.0 and "notes" not in take.metadata


@pytest.mark.parametrize("chunk", [4096, 16])  # one chunk, and several
def test_convert_keeps_each_uneven_time_in_trc_csv_and_stream_and_says_so(tmp_path, monkeypatch, chunk):
    import json

    import mocapctl.convert
    from formats import csv

    monkeypatch.setattr(mocapctl.convert, "CHUNK", chunk)
    path = tmp_path / "walk5.trc"
    opensim_trc(path)
    read = trc.read(path).times
    for out in ("out.trc", "out.csv", "out.ndjson"):
        r = main_cli("convert", str(path), str(tmp_path / out))
        assert (r.returncode, r.stderr.decode()) == (0, f"mocapctl convert: {UNEVEN_NOTE}\n")
    lines = (tmp_path / "out.trc").read_text().split("\n")
    assert lines[2].split("\t")[0] == "25.00"  # DataRate
    assert lines[6 + 109].split("\t")[:2] == ["110", "4.36"]  # frame 110 where it was read
    np.testing.assert_array_equal(trc.read(tmp_path / "out.trc").times, read)
    np.testing.assert_array_equal(csv.read(tmp_path / "out.csv").times, read)
    records = [json.loads(line) for line in (tmp_path / "out.ndjson").read_text().splitlines()]
    assert records[0]["frame_rate"] == 25.0
    assert [f["time"] for f in records[1:-1]] == list(read - read[0])  # seconds from the first frame


def test_info_gives_an_uneven_trc_the_rate_of_its_typical_step(tmp_path):
    path = tmp_path / "walk5.trc"
    opensim_trc(path)
    r = main_cli("info", str(path))
    assert r.returncode == 0 and b"112 at 25 Hz (frame time 0.04 s)" in r.stdout
    assert UNEVEN_NOTE.encode() in r.stdout
