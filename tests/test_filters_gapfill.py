"""mocapctl gapfill: spline and linear fill, rigid fill, reporting (mocapctl/filters/gapfill.py)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from tests.support.cli import main_cli
from tests.support.streams import SKEL, marker_header, mech_header, read_back, stream_bytes, through
from mocapctl.cli import cli
from mocapctl.filters.gapfill import GapFill, fill_gaps

NAMES = ["a", "b", "c", "d", "e"]


def line(frames=60):
    t = np.arange(frames, dtype=float)[:, None]
    return np.stack([t * [1.0, -2.0, 0.5] + [10, 20, 30] for _ in range(2)], axis=1)  # (F, 2, 3)


@pytest.mark.parametrize("method", ["cubic", "linear"])
@pytest.mark.parametrize("gap", [(10, 11), (20, 30), (2, 5), (50, 57)])
def test_a_gap_in_a_straight_line_is_filled_exactly(method, gap):
    truth = line()
    holes = truth.copy()
    holes[gap[0]:gap[1], 1] = np.nan
    filled, report = fill_gaps(holes, max_gap=10, method=method)
    assert np.allclose(filled, truth, atol=1e-9)
    assert report.filled == 1 and report.filled_frames == gap[1] - gap[0] and report.left == 0


def test_cubic_is_exact_for_constant_acceleration_and_linear_is_not():
    t = np.arange(40, dtype=float)
    truth = np.stack([0.5 * 9.81 * t ** 2, 3 * t, 0 * t], -1)[:, None]
    holes = truth.copy()
    holes[15:22] = np.nan
    assert np.allclose(fill_gaps(holes, 10, "cubic")[0], truth, atol=1e-6)
    assert not np.allclose(fill_gaps(holes, 10, "linear")[0], truth, atol=1e-3)


def test_long_gaps_and_gaps_at_the_edges_stay_missing_and_are_counted():
    p = line(100)
    p[0:3, 0] = np.nan  # at the start: nothing before it
    p[30:45, 0] = np.nan  # 15 > max_gap
    p[97:, 1] = np.nan  # at the end
    p[60:64, 1] = np.nan  # filled
    filled, rep = fill_gaps(p, max_gap=10)
    assert np.isnan(filled[0:3, 0]).all() and np.isnan(filled[30:45, 0]).all() and np.isnan(filled[97:, 1]).all()
    assert np.isfinite(filled[60:64, 1]).all()
    assert (rep.filled, rep.too_long, rep.at_edges) == (1, 1, 2)


def rigid_take(frames=200, seed=4):
    """Five markers on one rigid body, turning and moving; two loose markers."""
    rng = np.random.default_rng(seed)
    body = rng.normal(scale=50.0, size=(5, 3))
    t = np.arange(frames) / 100.0
    from formats.rotations import euler_to_matrix

    rot = euler_to_matrix(np.stack([40 * t, 90 * np.sin(t), 25 * t], -1), "ZXY")
    trans = np.stack([300 * t, 100 + 20 * np.sin(3 * t), -50 * t], -1)
    pos = np.einsum("fab,mb->fma", rot, body) + trans[:, None]
    loose = rng.normal(size=(frames, 2, 3)).cumsum(axis=0)
    return np.concatenate([pos, loose], axis=1)


def test_rigid_fill_is_exact_on_a_rigid_body_for_any_gap_length():
    truth = rigid_take()
    holes = truth.copy()
    holes[20:150, 0] = np.nan  # far longer than max_gap
    holes[60:80, 1] = np.nan  # two missing at once: still three seen
    holes[100:103, 6] = np.nan  # a loose marker: spline
    filled, rep = fill_gaps(holes, max_gap=10, clusters=[[0, 1, 2, 3, 4]])
    assert np.allclose(filled[:, :5], truth[:, :5], atol=1e-9)
    assert rep.rigid_frames == 130 + 20 and rep.filled == 1 and rep.left == 0
    assert np.isfinite(filled[100:103, 6]).all()


def test_rigid_fill_needs_three_seen_markers_and_an_earlier_complete_frame():
    truth = rigid_take(50)
    holes = truth.copy()
    holes[:5, 0] = np.nan  # before any complete frame
    holes[20:40, 0:3] = np.nan  # only two seen
    filled, _ = fill_gaps(holes, max_gap=3, clusters=[[0, 1, 2, 3]])
    assert np.isnan(filled[:5, 0]).all() and np.isnan(filled[20:40, 0:3]).all()


@pytest.mark.parametrize("batch", [1, 13, 256, 5000])
def test_the_stream_in_batches_equals_the_whole_take(batch):
    truth = rigid_take(700)
    rng = np.random.default_rng(6)
    holes = truth.copy()
    for _ in range(40):
        m, s, n = rng.integers(0, 7), rng.integers(0, 700), rng.integers(1, 25)
        holes[s:s + n, m] = np.nan
    whole, rep = fill_gaps(holes, 10, "cubic", [[0, 1, 2, 3, 4]])
    made = []

    def make(h):
        made.append(GapFill(h, 10, "cubic", [["m0", "m1", "m2", "m3", "m4"]]))
        return made[0]

    data = stream_bytes(marker_header([f"m{i}" for i in range(7)], count=700), positions=holes)
    _, frames, _, out, _ = read_back(through(make, data, batch))
    assert np.array_equal(out, whole, equal_nan=True)
    assert made[0].report == rep


@pytest.mark.parametrize("batch", [1, 50, 1000])
def test_a_long_gap_reaching_the_end_is_counted_too_long_in_any_batching(batch):
    """A window cannot see whether a long gap goes on to the take's end: it is too long
    either way, in the stream as in the whole take."""
    truth = line(200)
    holes = truth.copy()
    holes[150:, 0] = np.nan  # 50 frames, to the end
    holes[195:, 1] = np.nan  # 5 frames, to the end
    holes[:30, 1] = np.nan  # 30 frames, from the start
    whole, rep = fill_gaps(holes, 10)
    assert (rep.too_long, rep.at_edges, rep.filled) == (2, 1, 0)
    made = []

    def make(h):
        made.append(GapFill(h, 10))
        return made[0]

    data = stream_bytes(marker_header(["a", "b"], count=200), positions=holes)
    _, _, _, out, _ = read_back(through(make, data, batch))
    assert np.array_equal(out, whole, equal_nan=True) and np.array_equal(out, holes, equal_nan=True)
    assert made[0].report == rep


def test_the_cli_reports_what_it_left_on_stderr(runner):
    p = line(100)
    p[30:45, 0] = np.nan
    p[60:64, 1] = np.nan
    data = stream_bytes(marker_header(["x", "y"], count=100), positions=p)
    res = runner.invoke(cli, ["gapfill", "--max-gap", "5", "--method", "linear"], input=data)
    assert res.exit_code == 0, res.output
    assert "filled 1 gaps (4 marker-frames); left 1 missing: 1 longer than 5 frames" in res.stderr
    _, _, _, out, _ = read_back(res.stdout_bytes)
    assert np.allclose(out[60:64, 1], line(100)[60:64, 1])


def test_unknown_rigid_markers_and_small_clusters_are_usage_errors(runner):
    data = stream_bytes(marker_header(["x", "y"], count=3), positions=line(3))
    assert runner.invoke(cli, ["gapfill", "--rigid", "x,y,z,w"], input=data).exit_code == 2
    assert runner.invoke(cli, ["gapfill", "--rigid", "x,y"], input=data).exit_code == 2


def test_a_mechanical_stream_without_positions_is_refused_with_exit_2():
    data = stream_bytes(mech_header(count=3), np.zeros((3, SKEL.channel_count)))
    res = main_cli("gapfill", input=data)
    assert res.returncode == 2
    assert res.stderr.count(b"\n") == 1 and b"no positions" in res.stderr and b"fk" in res.stderr
    assert res.stdout == b""  # not even a header: nothing half-made downstream


def test_gapfill_in_a_real_pipeline(shell, tmp_path):
    truth = rigid_take(300)
    holes = truth.copy()
    holes[50:58, 5] = np.nan
    holes[100:200, 2] = np.nan
    (tmp_path / "h.stream").write_bytes(stream_bytes(marker_header([f"m{i}" for i in range(7)], count=300),
                                                     positions=holes))
    res = shell(f"mocapctl gapfill --rigid m0,m1,m2,m3,m4 {tmp_path}/h.stream | mocapctl trim --start 40")
    assert res.returncode == 0, res.stderr
    _, _, _, out, _ = read_back(res.stdout)
    assert np.allclose(out[:, :5], truth[40:, :5], atol=1e-9)
    assert np.isfinite(out).all()


def test_a_real_take_with_holes_is_filled_close_to_the_truth(corpus):
    from formats import bvh
    from hal.kinematics.reference import forward

    motion = bvh.read(corpus / "pymo_AV_8Walk_xyz.bvh")
    truth = forward(motion.skeleton, motion.channels)  # joints as markers: an optical take
    rng = np.random.default_rng(7)
    holes = truth.copy()
    for _ in range(200):
        m, s, n = rng.integers(0, truth.shape[1]), rng.integers(2, len(truth) - 12), rng.integers(1, 8)
        holes[s:s + n, m] = np.nan
    filled, rep = fill_gaps(holes, max_gap=20)
    assert rep.left == 0 and np.isfinite(filled).all()
    speed = np.abs(np.diff(truth, axis=0)).max()  # cm per frame, the fastest joint
    assert np.abs(filled - truth).max() < speed  # within a frame's travel
    assert np.abs(filled - truth).mean() < 0.01 * speed


@settings(max_examples=40, deadline=None)
@given(coef=st.lists(st.floats(-5, 5), min_size=4, max_size=4), start=st.integers(2, 40),
       length=st.integers(1, 10), batch=st.integers(1, 40))
def test_any_cubic_trajectory_is_filled_exactly_in_any_batching(coef, start, length, batch):
    t = np.arange(60, dtype=float) / 10.0
    x = sum(c * t ** k for k, c in enumerate(coef))
    truth = np.stack([x, -x, 2 * x], -1)[:, None]
    holes = truth.copy()
    holes[start:start + length] = np.nan
    data = stream_bytes(marker_header(["m"], count=60), positions=holes)
    _, _, _, out, _ = read_back(through(lambda h: GapFill(h, 10, "cubic"), data, batch))
    assert np.allclose(out, truth, atol=1e-6 * (1 + np.abs(truth).max()))


def test_rigid_auto_finds_the_rigid_markers_itself():
    truth = rigid_take(400)
    holes = truth.copy()
    holes[100:300, 0] = np.nan  # rigid with markers 1-4: filled exactly
    holes[150:250, 5] = np.nan  # a loose marker: nothing moves rigidly with it, left
    holes[5:8, 2] = np.nan  # too early to know what is rigid: the spline fills it
    filled, rep = fill_gaps(holes, max_gap=10, rigid_auto=True)
    assert np.allclose(filled[:, 0], truth[:, 0], atol=1e-9)
    assert np.isnan(filled[150:250, 5]).all() and rep.too_long == 1
    assert rep.rigid_frames == 200 and np.isfinite(filled[5:8, 2]).all()


@pytest.mark.parametrize("batch", [1, 37, 1000])
def test_rigid_auto_does_not_depend_on_the_batching(batch):
    truth = rigid_take(500, seed=11)
    rng = np.random.default_rng(12)
    holes = truth.copy()
    for _ in range(30):
        m, s, n = rng.integers(0, 7), rng.integers(0, 500), rng.integers(1, 60)
        holes[s:s + n, m] = np.nan
    whole, _ = fill_gaps(holes, 10, rigid_auto=True)
    data = stream_bytes(marker_header([f"m{i}" for i in range(7)], count=500), positions=holes)
    _, _, _, out, _ = read_back(through(lambda h: GapFill(h, 10, rigid_auto=True), data, batch))
    assert np.array_equal(out, whole, equal_nan=True)


def test_the_cli_takes_rigid_auto(runner):
    truth = rigid_take(200)
    holes = truth.copy()
    holes[100:150, 1] = np.nan
    data = stream_bytes(marker_header([f"m{i}" for i in range(7)], count=200), positions=holes)
    res = runner.invoke(cli, ["gapfill", "--rigid", "auto"], input=data)
    assert res.exit_code == 0, res.output
    _, _, _, out, _ = read_back(res.stdout_bytes)
    assert np.allclose(out[:, 1], truth[:, 1], atol=1e-9)


def test_rigid_auto_on_a_real_c3d_take_fills_only_what_it_can_fill_well(corpus):
    """Skin markers are not rigid: auto must stay conservative (figures in docs/filters.md)."""
    from formats import c3d

    take = c3d.read(corpus / "opensim_test_walking.c3d")
    p = take.positions
    seen = np.isfinite(p).all(axis=-1)
    holes, cut = p.copy(), []
    for m in range(p.shape[1]):
        ok = np.flatnonzero(seen[200:700, m]) + 200
        if len(ok) > 100:
            s = ok[len(ok) // 2]
            if seen[s:s + 40, m].all():
                holes[s:s + 40, m] = np.nan
                cut.append((m, s))
    filled, _ = fill_gaps(holes, max_gap=10, rigid_auto=True)
    err = np.concatenate([np.linalg.norm(filled[s:s + 40, m] - p[s:s + 40, m], axis=-1) for m, s in cut])
    err = err[np.isfinite(err)]
    assert len(cut) == 40 and len(err) == 179
    assert np.median(err) < 1.0 and err.max() < 10.0  # mm
