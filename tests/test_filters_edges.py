"""Every filter on streams with no frames, on stopped streams, and in one long pipeline."""

import numpy as np
import pytest

from tests.support.streams import marker_header, read_back, stream_bytes, through
from mocapctl.filters.gapfill import GapFill
from mocapctl.filters.normalise import Normalise
from mocapctl.filters.resample import Resample
from mocapctl.filters.smooth import Smooth
from mocapctl.filters.trim import Trim

FILTERS = {
    "trim": lambda h: Trim(h, 1, -1),
    "resample": lambda h: Resample(h, 33.0),
    "smooth": lambda h: Smooth(h, 5.0),
    "gapfill": lambda h: GapFill(h),
    "normalise": lambda h: Normalise(h, up="z", units="m", floor=True),
}


@pytest.mark.parametrize("name", FILTERS)
def test_an_empty_stream_gives_an_empty_stream(name):
    data = stream_bytes(marker_header("ab", count=0), positions=np.zeros((0, 2, 3)))
    h, frames, _, _, end = read_back(through(FILTERS[name], data))
    assert frames == [] and end == {"type": "end", "frames": 0, "reason": "complete"}
    assert h.frame_count == 0


@pytest.mark.parametrize("name", FILTERS)
def test_the_end_reason_is_passed_on(name):
    p = np.random.default_rng(0).normal(size=(40, 2, 3))
    data = stream_bytes(marker_header("ab", count=None), positions=p, reason="interrupted")
    h, frames, _, _, end = read_back(through(FILTERS[name], data, batch=7))
    assert end["reason"] == "interrupted" and h.frame_count is None and len(frames) > 10


def test_the_whole_chain_in_one_pipeline(shell, tmp_path):
    rng = np.random.default_rng(1)
    t = np.arange(600) / 120.0
    p = np.stack([np.stack([100 * t, 50 * np.sin(t) + 30, 10 * t + m], -1) for m in range(4)], 1) * 10
    p = p + rng.normal(scale=0.5, size=p.shape)
    p[100:105, 2] = np.nan
    (tmp_path / "take.stream").write_bytes(stream_bytes(marker_header("abcd", rate=120.0, count=600), positions=p))
    res = shell(f"mocapctl gapfill {tmp_path}/take.stream | mocapctl smooth --cutoff 6 | "
                "mocapctl resample --fps 60 | mocapctl trim --from 1s --to 4s | "
                "mocapctl normalise --up z --units m")
    assert res.returncode == 0, res.stderr
    h, frames, _, out, end = read_back(res.stdout)
    assert h.frame_rate == 60.0 and h.units == "m" and h.frame_count == len(frames) == 180
    assert np.isfinite(out).all()
    clean = np.stack([np.stack([100 * t, 50 * np.sin(t) + 30, 10 * t + m], -1) for m in range(4)], 1) * 10
    expect = 0.001 * clean[120:480:2][..., [0, 2, 1]] * [1, -1, 1]
    assert np.abs(out - expect).max() < 0.002  # noise of 0.5 mm, smoothed; 2 mm at most


@pytest.mark.parametrize("name, make, latency", [
    ("smooth", lambda h: Smooth(h, 6.0), 256 + 141),
    ("smooth, small window", lambda h: Smooth(h, 6.0, 4, 10), 10 + 141),
    ("gapfill", lambda h: GapFill(h, 10), 16 + 13),
    ("trim --end -7", lambda h: Trim(h, None, -7), 7),
    ("normalise --floor", lambda h: Normalise(h, floor=True, floor_window=0.5), 60),
    ("normalise", lambda h: Normalise(h, up="z"), 0),
])
def test_each_filter_keeps_to_its_stated_latency(name, make, latency):
    """Frames pushed one at a time: output frame n leaves before input frame n + latency + 1 arrives."""
    from formats.stream import StreamReader
    import io

    p = np.random.default_rng(2).normal(size=(900, 2, 3)).cumsum(axis=0)
    p[300:305, 1] = np.nan
    reader = StreamReader(io.BytesIO(stream_bytes(marker_header("ab", rate=120.0, count=900), positions=p)))
    filt = make(reader.header)
    assert filt.latency == latency
    emitted, worst = 0, 0
    for n, frame in enumerate(reader, start=1):
        emitted += len(filt.push([frame]))
        worst = max(worst, n - emitted)
    assert worst <= latency
    assert worst >= latency - 16  # and the statement is not loose


def test_a_source_whose_next_frame_has_not_arrived_is_not_held_back():
    """The driver hands over what has arrived (StreamReader.batches), not full batches only."""
    import io

    from mocapctl.filters.driver import Filter, run
    from formats.stream import StreamReader

    class Slow(io.BytesIO):
        def has_line(self):  # as a LineSource on a realtime pipe: nothing more yet
            return False

    class Spy(Filter):
        sizes = []

        def push(self, frames):
            self.sizes.append(len(frames))
            return frames

    data = stream_bytes(marker_header("a", count=5), positions=np.zeros((5, 1, 3)))
    out = io.BytesIO()
    run(Spy(StreamReader(Slow(data)).header), StreamReader(Slow(data)), out, batch=256)
    assert Spy.sizes == [1, 1, 1, 1, 1]
    Spy.sizes.clear()
    run(Spy(StreamReader(io.BytesIO(data)).header), StreamReader(io.BytesIO(data)), io.BytesIO(), batch=256)
    assert Spy.sizes == [5]
