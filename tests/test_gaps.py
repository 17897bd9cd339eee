"""hal.gaps: the one gap interpolation, edges held (IK) or left (gapfill), whole takes
and windows of them."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hal.gaps import GapCounts, fill_gap, fill_gaps


def walk(frames=30, markers=2):
    """Markers moving on straight lines: linear and cubic fills are exact."""
    t = np.arange(frames, dtype=float)[:, None, None]
    return t * np.array([1.0, -2.0, 0.5]) + np.arange(markers)[None, :, None] * 10.0


def test_hold_fills_before_the_first_and_after_the_last_sighting_and_leaves_never_seen_markers():
    pos = np.full((4, 2, 3), np.nan)
    pos[1, 0] = [1, 1, 1]
    pos[2, 0] = [3, 3, 3]
    filled, counts = fill_gaps(pos)
    np.testing.assert_array_equal(filled[:, 0, 0], [1, 1, 3, 3])
    assert np.isnan(filled[:, 1]).all()
    assert counts == GapCounts(filled=2, filled_frames=2, at_edges=1)


def test_leave_keeps_the_edges_missing_and_counts_them():
    pos = walk()
    pos[:3, 0] = np.nan
    pos[27:, 1] = np.nan
    pos[10:14, 1] = np.nan
    held, hold_counts = fill_gaps(pos, edges="hold")
    left, leave_counts = fill_gaps(pos, edges="leave")
    np.testing.assert_array_equal(held[:3, 0], np.repeat(pos[3:4, 0], 3, axis=0))
    np.testing.assert_array_equal(held[27:, 1], np.repeat(pos[26:27, 1], 3, axis=0))
    assert np.isnan(left[:3, 0]).all() and np.isnan(left[27:, 1]).all()
    np.testing.assert_allclose(left[10:14, 1], walk()[10:14, 1], atol=1e-12)
    np.testing.assert_array_equal(left[10:14], held[10:14])
    assert hold_counts == GapCounts(filled=3, filled_frames=10)
    assert leave_counts == GapCounts(filled=1, filled_frames=4, at_edges=2)
    assert leave_counts.left == 2


@pytest.mark.parametrize("edges", ["hold", "leave"])
def test_gaps_longer_than_max_gap_stay_missing_and_count_as_too_long_even_at_an_edge(edges):
    """A long gap is too long wherever it is: a window of a stream, which cannot see
    whether a long gap reaches the take's end, counts it the same way."""
    pos = walk(60)
    pos[0:12, 0] = np.nan  # at the start and too long
    pos[20:31, 0] = np.nan  # 11 frames
    pos[40:50, 1] = np.nan  # 10 frames: filled
    pos[57:, 1] = np.nan  # at the end, short: held or left
    filled, counts = fill_gaps(pos, max_gap=10, edges=edges)
    assert np.isnan(filled[20:31, 0]).all() and np.isfinite(filled[40:50, 1]).all()
    assert np.isnan(filled[0:12, 0]).all()
    assert counts.too_long == 2
    assert (counts.filled, counts.at_edges) == ((2, 0) if edges == "hold" else (1, 1))
    assert np.isnan(filled[57:, 1]).all() == (edges == "leave")
    assert fill_gaps(pos, max_gap=None, edges=edges)[1].too_long == 0


@pytest.mark.parametrize("method", ["linear", "cubic"])
def test_a_straight_line_is_filled_exactly_by_either_method(method):
    truth = walk()
    pos = truth.copy()
    pos[5:9, 1] = np.nan
    pos[1:2, 0] = np.nan  # one frame after the first: cubic falls back to linear
    filled, _ = fill_gaps(pos, method)
    np.testing.assert_allclose(filled, truth, atol=1e-12)


def test_cubic_is_exact_for_constant_acceleration_and_linear_is_not():
    t = np.arange(40, dtype=float)
    truth = np.stack([0.5 * 9.81 * t ** 2, 3 * t, 0 * t], -1)[:, None]
    holes = truth.copy()
    holes[15:22] = np.nan
    np.testing.assert_allclose(fill_gaps(holes, "cubic")[0], truth, atol=1e-6)
    assert not np.allclose(fill_gaps(holes, "linear")[0], truth, atol=1e-3)


def test_a_missing_coordinate_makes_the_marker_missing():
    pos = walk(5, 1)
    pos[2, 0, 1] = np.nan
    filled, counts = fill_gaps(pos)
    np.testing.assert_allclose(filled, walk(5, 1), atol=1e-12)
    assert counts.filled_frames == 1


def test_fill_gap_holds_the_one_neighbour_at_a_track_end():
    p = np.arange(15, dtype=float).reshape(5, 3)
    miss = np.array([True, True, False, False, True])
    np.testing.assert_array_equal(fill_gap(p, miss, 0, 2), [p[2], p[2]])
    np.testing.assert_array_equal(fill_gap(p, miss, 4, 5, "cubic"), [p[3]])


def test_the_input_is_not_changed_and_a_clean_take_comes_back_equal():
    pos = walk()
    pos[3:5, 0] = np.nan
    before = pos.copy()
    fill_gaps(pos)
    assert np.array_equal(pos, before, equal_nan=True)
    clean, counts = fill_gaps(walk())
    assert np.array_equal(clean, walk()) and counts == GapCounts()
    empty, counts = fill_gaps(np.zeros((0, 3, 3)))
    assert empty.shape == (0, 3, 3) and counts == GapCounts()


def test_unknown_method_or_edges_is_a_value_error():
    with pytest.raises(ValueError, match="method"):
        fill_gaps(walk(), "spline")
    with pytest.raises(ValueError, match="edges"):
        fill_gaps(walk(), edges="extrapolate")


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), step=st.integers(1, 30), max_gap=st.integers(1, 8),
       method=st.sampled_from(["linear", "cubic"]), edges=st.sampled_from(["hold", "leave"]))
def test_windows_with_enough_context_equal_the_whole_take(seed, step, max_gap, method, edges):
    """What the windowed gapfill filter relies on: each frame in exactly one window's
    ``lo .. hi``, more than ``max_gap + 2`` frames of context either side."""
    rng = np.random.default_rng(seed)
    n = 80
    pos = rng.normal(size=(n, 3, 3)).cumsum(axis=0)
    for _ in range(12):
        m, s, k = rng.integers(0, 3), rng.integers(0, n), rng.integers(1, 12)
        pos[s:s + k, m] = np.nan
    whole, counts = fill_gaps(pos, method, max_gap, edges)
    context = max_gap + 3
    parts, total = [], GapCounts()
    for lo in range(0, n, step):
        hi = min(n, lo + step)
        a, b = max(0, lo - context), min(n, hi + context)
        out, c = fill_gaps(pos[a:b], method, max_gap, edges, first=a == 0, last=b == n, lo=lo - a, hi=hi - a)
        parts.append(out)
        total.add(c)
    assert np.array_equal(np.concatenate(parts), whole, equal_nan=True)
    assert total == counts


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), step=st.integers(1, 25))
def test_blocks_after_a_first_pass_fill_as_the_whole_take_however_long_the_gaps(seed, step):
    """What IK a chunk at a time relies on (hal.gaps.Sightings, BlockFill): linear, edges
    held, gaps longer than a block and across block ends, markers never seen."""
    from hal.gaps import BlockFill, Sightings

    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 90))
    pos = rng.normal(size=(n, 4, 3)).cumsum(axis=0)
    for _ in range(int(rng.integers(0, 15))):
        m, s, k = rng.integers(0, 4), rng.integers(0, n), rng.integers(1, 40)
        pos[s:s + k, m] = np.nan
    if seed % 5 == 0:
        pos[:, 1] = np.nan
    whole, counts = fill_gaps(pos)
    seen = Sightings()
    for a in range(0, n, step):
        seen.add(pos[a:a + step])
    fill = BlockFill(seen)
    got = np.concatenate([fill(pos[a:a + step]) for a in range(0, n, step)])
    assert np.array_equal(got.view(np.int64), whole.view(np.int64))  # bit for bit, NaN included
    assert fill.counts == counts
    assert np.array_equal(seen.seen, np.isfinite(pos).all(axis=-1).any(axis=0))
