"""formats.csv: one row per frame, time then <name>_x,<name>_y,<name>_z."""

import io

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from formats import FormatError
from formats import csv as poscsv
from formats.model import MarkerTake
from tests.support.mutations import flip_cut_insert
from tests.support.trc_files import UNEVEN_TIMES


def take_with_gaps(seed=0, frames=6, markers=3):
    rng = np.random.default_rng(seed)
    pos = np.round(rng.normal(0, 1, (frames, markers, 3)), 6)
    pos[1, 0] = np.nan
    return MarkerTake(pos, 50.0, ["LASI", "a,b", "Top.Head"], "m")


def test_layout_is_time_then_xyz_per_name_with_empty_cells_for_nan():
    buf = io.BytesIO()
    poscsv.write(take_with_gaps(), buf)
    lines = buf.getvalue().decode().splitlines()
    assert lines[0] == ('time,LASI_x,LASI_y,LASI_z,"a,b_x","a,b_y","a,b_z",'
                        "Top.Head_x,Top.Head_y,Top.Head_z")
    assert lines[2].startswith("0.02,,,,")  # times exact (repr), positions to the scale
    assert len(lines) == 7


def test_round_trip_keeps_positions_names_and_rate():
    take = take_with_gaps()
    buf = io.BytesIO()
    poscsv.write(take, buf)
    back = poscsv.read(io.BytesIO(buf.getvalue()), units="m")
    np.testing.assert_array_equal(back.positions, take.positions)
    assert back.names == take.names and back.frame_rate == pytest.approx(50.0)
    assert back.units == "m"


@pytest.mark.parametrize("text, line, message", [
    ("x,a_x,a_y,a_z\n0,1,2,3\n", 1, "must start with 'time'"),
    ("time,a_x,a_y\n", 1, "not a multiple of 3"),
    ("time,a_x,b_y,a_z\n", 1, "are not <name>_x"),
    ("time,a_x,a_y,a_z\n0,1,2,3\n\n0.1,1,2\n", 4, "3 cells, but the header names 4"),
    ("time,a_x,a_y,a_z\n0,1,2,3\n0.1,1,two,3\n", 3, "cell 'two' is not a number"),
    ("time,a_x,a_y,a_z\n0,1,2,3\n0,1,2,3\n", 3, "time must increase"),
    ("time,a_x,a_y,a_z\n0,1,2,3\n0.1,-inf,2,3\n", 3, "numbers must be finite"),
])
def test_bad_input_names_file_and_line(text, line, message):
    with pytest.raises(FormatError) as err:
        poscsv.read(io.BytesIO(text.encode()), name="p.csv")
    assert str(err.value).startswith(f"p.csv:{line}: ") and message in str(err.value)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_mutated_files_raise_only_format_error(data):
    buf = io.BytesIO()
    poscsv.write(take_with_gaps(frames=3), buf)
    raw = flip_cut_insert(data, buf.getvalue(), b',\r\n ."-e0x')
    try:
        poscsv.read(io.BytesIO(raw), name="fuzz.csv")
    except FormatError as err:
        assert str(err).startswith("fuzz.csv:") and "\n" not in str(err)


def test_precision_none_writes_every_number_exactly():
    take = MarkerTake(np.random.default_rng(3).normal(0, 1, (4, 2, 3)), 30.0, ["a", "b"])
    buf = io.BytesIO()
    poscsv.write(take, buf, precision=None)
    back = poscsv.read(io.BytesIO(buf.getvalue()))
    np.testing.assert_array_equal(back.positions, take.positions)


def test_an_uneven_time_column_keeps_its_times_at_the_rate_of_its_typical_step(tmp_path):
    path = tmp_path / "walk5.csv"
    path.write_text("time,a_x,a_y,a_z\n" + "".join(f"{t:.6f},1,2,{i}\n" for i, t in enumerate(UNEVEN_TIMES)))
    take = poscsv.read(path)
    assert take.frame_rate == 25.0
    np.testing.assert_array_equal(take.times, UNEVEN_TIMES)
    assert take.metadata["notes"] == [
        "the time column steps unevenly, by 0.008 to 0.04 s: taking the rate of most steps, 25 Hz (0.04 s), "
        "and each frame's time as read where the output holds times (TRC, CSV, a stream)"]
    parts = list(poscsv.read_chunks(path, size=50))
    np.testing.assert_array_equal(np.concatenate([p.times for p in parts]), take.times)
    assert parts[0].metadata == take.metadata and "notes" not in parts[1].metadata
    out = tmp_path / "out.csv"
    poscsv.write(take, out)
    assert out.read_text().splitlines()[-1].startswith("4.408,")
