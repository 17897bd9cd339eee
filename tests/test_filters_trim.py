"""mocapctl trim: frame and time ranges, renumbering, live streams (mocapctl/filters/trim.py)."""

import numpy as np
import orjson
import pytest
from hypothesis import given, settings, strategies as st

from tests.support.streams import marker_header, read_back, stream_bytes, through
from mocapctl.cli import cli
from mocapctl.filters.trim import Trim, parse_time


def take(n=20, rate=10.0):
    pos = np.arange(n, dtype=float)[:, None, None] * np.ones((1, 2, 3))
    return stream_bytes(marker_header(["a", "b"], rate=rate, count=n), positions=pos)


@settings(max_examples=60, deadline=None)
@given(n=st.integers(0, 30), start=st.none() | st.integers(-35, 35), end=st.none() | st.integers(-35, 35),
       batch=st.integers(1, 7))
def test_frames_are_a_python_slice_renumbered_from_zero(n, start, end, batch):
    if start is not None and end is not None and (start < 0) == (end < 0) and end <= start:
        return  # refused as a usage error (tested below)
    h, frames, _, pos, endrec = read_back(through(lambda hd: Trim(hd, start, end), take(n), batch))
    expect = list(range(n))[start:end]
    got = [] if pos is None else [int(p) for p in pos[:, 0, 0]]
    assert got == expect
    assert [f["index"] for f in frames] == list(range(len(expect)))
    assert [f["time"] for f in frames] == pytest.approx([i / 10.0 for i in range(len(expect))])
    assert h.frame_count == len(expect)
    assert endrec["frames"] == len(expect)


@pytest.mark.parametrize("text, seconds", [("1.5", 1.5), ("1.5s", 1.5), ("500ms", 0.5), ("2min", 120.0),
                                           (" 3 s ", 3.0), ("1e-1s", 0.1)])
def test_times_accept_seconds_milliseconds_and_minutes(text, seconds):
    assert parse_time(text) == pytest.approx(seconds)


@pytest.mark.parametrize("bad", ["-1s", "abc", "1.5h", ""])
def test_a_time_that_is_not_one_is_refused(bad):
    with pytest.raises(ValueError):
        parse_time(bad)


def test_times_select_from_inclusive_to_exclusive():
    out = through(lambda h: Trim(h, t_from=0.5, t_to=1.2), take(20))
    _, frames, _, pos, _ = read_back(out)
    assert [int(p) for p in pos[:, 0, 0]] == [5, 6, 7, 8, 9, 10, 11]
    assert frames[0]["time"] == 0.0


def test_end_stops_reading_so_a_cut_off_live_stream_still_ends_cleanly():
    data = take(10)
    cut = data[:data.rindex(b'{"type":"end"')]  # no end record, as from a live device
    out = through(lambda h: Trim(h, 2, 5), cut, batch=1)
    _, frames, _, _, endrec = read_back(out)
    assert len(frames) == 3 and endrec["reason"] == "stopped"


def test_cli_trims_a_stream(runner):
    res = runner.invoke(cli, ["trim", "--start", "3", "--end", "-3"], input=take(10))
    assert res.exit_code == 0, res.output
    lines = res.stdout_bytes.splitlines()
    assert orjson.loads(lines[0])["frame_count"] == 4 and len(lines) == 6


@pytest.mark.parametrize("args", [["--from", "4s", "--to", "1.5s"], ["--start", "5", "--end", "2"],
                                  ["--start", "1", "--to", "2s"], ["--from", "soon"]])
def test_bad_ranges_are_usage_errors(runner, args):
    res = runner.invoke(cli, ["trim", *args], input=take(10))
    assert res.exit_code == 2


def test_trim_in_a_real_pipeline(shell, tmp_path):
    (tmp_path / "t.stream").write_bytes(take(20))
    res = shell(f"mocapctl trim --from 500ms {tmp_path}/t.stream | mocapctl trim --end 3")
    assert res.returncode == 0, res.stderr
    assert [orjson.loads(x).get("positions", [[None]])[0][0] for x in res.stdout.splitlines()[1:-1]] == [5, 6, 7]
    bad = shell(f"mocapctl trim --to 1s --from 2s {tmp_path}/t.stream")
    assert bad.returncode == 2 and b"--to" in bad.stderr
