"""Every filter on streams with no frames, on stopped streams, and in one long pipeline."""

import numpy as np
import pytest

from filters_support import marker_header, mech_header, read_back, stream_bytes, through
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
