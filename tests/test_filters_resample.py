"""mocapctl resample: any ratio, linear positions, slerp rotations (mocapctl/filters/resample.py)."""

import numpy as np
import orjson
import pytest
from hypothesis import given, settings, strategies as st

from tests.support.streams import SKEL, marker_header, mech_header, read_back, stream_bytes, through
from formats.model import MarkerTake, Motion
from formats.rotations import euler_to_matrix, matrix_to_euler
from mocapctl.cli import cli
from mocapctl.filters.resample import Resample, output_count, resample_markers, resample_motion

RATIOS = [(120.0, 100.0), (30.0, 24.0), (29.97, 60.0), (1 / 0.0083333, 50.0), (100.0, 120.0), (24.0, 30.0)]


def rotation_about(axis, degrees):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    th = np.radians(np.asarray(degrees))[..., None, None]
    return np.eye(3) + np.sin(th) * k + (1 - np.cos(th)) * (k @ k)


def spinning_motion(rate, frames, omega=200.0):
    """Hips translate at constant velocity; LeftUpLeg turns at omega deg/s about a tilted axis."""
    t = np.arange(frames) / rate
    ch = np.zeros((frames, SKEL.channel_count))
    ch[:, 0:3] = np.array([30.0, 1.0, -12.0]) * t[:, None] + [0, 90, 0]
    r0 = euler_to_matrix([10.0, -20.0, 35.0], "ZXY")
    rot = r0 @ rotation_about([0.3, 1.0, 0.2], omega * t)
    ch[:, 6:9] = matrix_to_euler(rot, "ZXY")  # wraps at ±180, as files do
    ch[:, 9:12] = [5.0, 10.0, -3.0]
    return Motion(SKEL, ch, 1.0 / rate), r0


@pytest.mark.parametrize("rate, fps", RATIOS)
def test_constant_velocity_and_constant_angular_velocity_are_resampled_exactly(rate, fps):
    motion, r0 = spinning_motion(rate, 97)
    out = resample_motion(motion, fps)
    t = np.arange(out.frame_count) / fps
    assert out.frame_time == pytest.approx(1 / fps)
    assert np.allclose(out.channels[:, 0:3], np.array([30.0, 1.0, -12.0]) * t[:, None] + [0, 90, 0], atol=1e-9)
    expect = r0 @ rotation_about([0.3, 1.0, 0.2], 200.0 * t)
    assert np.allclose(euler_to_matrix(out.channels[:, 6:9], "ZXY"), expect, atol=1e-9)
    assert np.allclose(out.channels[:, 9:12], [5.0, 10.0, -3.0], atol=1e-9)
    assert t[-1] <= (motion.frame_count - 1) / rate + 1e-9 < t[-1] + 1 / fps


def test_rotations_come_out_continuous_in_the_joints_own_order():
    motion, _ = spinning_motion(120.0, 400, omega=720.0)
    assert np.abs(np.diff(motion.channels[:, 6:9], axis=0)).max() > 300  # the input wraps
    out = resample_motion(motion, 50.0)
    assert np.abs(np.diff(out.channels[:, 6:9], axis=0)).max() < 180


def test_a_stream_resampled_in_batches_equals_the_whole_take():
    motion, _ = spinning_motion(120.0, 300)
    whole = resample_motion(motion, 100.0).channels
    for batch in (1, 7, 64, 1000):
        h, frames, ch, _, end = read_back(through(lambda hd: Resample(hd, 100.0),
                                                  stream_bytes(mech_header(count=300), motion.channels), batch))
        assert np.array_equal(ch, whole)
        assert h.frame_rate == 100.0 and h.frame_count == len(frames) == end["frames"]
        assert frames[3]["time"] == 3 / 100.0


def test_the_same_rate_changes_nothing():
    motion, _ = spinning_motion(120.0, 50)
    assert np.array_equal(resample_motion(motion, 120.0).channels, motion.channels)


@settings(max_examples=80, deadline=None)
@given(frames=st.integers(0, 400), rate=st.sampled_from([24.0, 29.97, 30.0, 60.0, 100.0, 120.0, 1 / 0.0083333]),
       fps=st.sampled_from([10.0, 23.976, 25.0, 30.0, 50.0, 60.0, 119.88, 240.0]))
def test_the_header_frame_count_is_the_number_of_frames_written(frames, rate, fps):
    take = MarkerTake(np.zeros((frames, 1, 3)), rate)
    assert output_count(frames, rate, fps) == resample_markers(take, fps).frame_count


def test_markers_interpolate_linearly_and_gaps_stay_gaps():
    pos = np.arange(10, dtype=float)[:, None, None] * np.array([[[1.0, 2.0, 3.0]]])
    pos[4, 0] = np.nan
    out = resample_markers(MarkerTake(pos, 10.0, ["m"], "mm"), 20.0)
    assert out.frame_count == 19 and out.frame_rate == 20.0
    assert np.allclose(out.positions[:7, 0, 0], [0, 0.5, 1, 1.5, 2, 2.5, 3])
    assert np.isnan(out.positions[7:10, 0]).all()  # 3.5, 4, 4.5 touch the missing frame
    assert np.allclose(out.positions[10, 0], [5, 10, 15])


def test_cli_resamples_and_accepts_fraction_rates(runner):
    motion, _ = spinning_motion(30.0, 31)
    res = runner.invoke(cli, ["resample", "--fps", "30000/1001"], input=stream_bytes(mech_header(30.0, 31), motion.channels))
    assert res.exit_code == 0, res.output
    head = orjson.loads(res.stdout_bytes.splitlines()[0])
    assert head["frame_rate"] == pytest.approx(29.97002997) and head["frame_count"] == 30


@pytest.mark.parametrize("fps", ["0", "-5", "abc", "1/0"])
def test_a_rate_that_is_not_positive_is_a_usage_error(runner, fps):
    res = runner.invoke(cli, ["resample", "--fps", fps], input=b"")
    assert res.exit_code == 2


def test_upsampling_more_than_a_thousandfold_is_a_usage_error(runner):
    motion, _ = spinning_motion(30.0, 3)
    res = runner.invoke(cli, ["resample", "--fps", "30001"], input=stream_bytes(mech_header(30.0, 3), motion.channels))
    assert res.exit_code == 2 and "1000 times" in res.output


def test_resample_in_a_real_pipeline(shell, tmp_path):
    motion, _ = spinning_motion(120.0, 121)
    (tmp_path / "m.stream").write_bytes(stream_bytes(mech_header(120.0, 121), motion.channels))
    res = shell(f"mocapctl resample --fps 30 < {tmp_path}/m.stream | mocapctl resample --fps 120")
    assert res.returncode == 0, res.stderr
    h, frames, ch, _, _ = read_back(res.stdout)
    assert h.frame_count == len(frames) == 121
    assert np.allclose(ch[:, 0:3], motion.channels[:, 0:3], atol=1e-9)  # linear motion survives


@pytest.mark.parametrize("name", ["cmu_01_01_cgspeed_mb.bvh", "pymo_AV_8Walk_xyz.bvh", "mocapbank_crlf_zxy.bvh"])
def test_real_takes_keep_their_poses_at_common_instants(corpus, name):
    from formats import bvh
    from hal.kinematics.reference import forward

    motion = bvh.read(corpus / name)
    motion.channels = motion.channels[:400]
    rate = motion.frame_rate
    half = resample_motion(motion, rate / 2)  # every other frame: the same poses
    assert np.allclose(forward(motion.skeleton, half.channels), forward(motion.skeleton, motion.channels[::2]),
                       atol=1e-6)
    odd = resample_motion(motion, rate * 0.77)  # in between: close to the neighbours
    p = forward(motion.skeleton, odd.channels)
    u = np.arange(odd.frame_count) / 0.77
    lo = forward(motion.skeleton, motion.channels[np.floor(u).astype(int)])
    spread = np.abs(np.diff(forward(motion.skeleton, motion.channels), axis=0)).max()
    assert np.abs(p - lo).max() <= spread + 1e-6


def test_a_long_take_resampled_in_blocks_equals_one_go():
    from mocapctl.filters.resample import ArrayResampler

    motion, _ = spinning_motion(120.0, 9000, omega=500.0)
    one_go = ArrayResampler(SKEL, 120.0, 50.0).push(motion.channels, None)[1]
    assert np.array_equal(resample_motion(motion, 50.0).channels, one_go)


@settings(max_examples=40, deadline=None)
@given(rate=st.floats(5.0, 500.0), fps=st.floats(5.0, 500.0), frames=st.integers(2, 200), batch=st.integers(1, 50))
def test_constant_velocity_is_exact_for_any_pair_of_rates(rate, fps, frames, batch):
    pos = (np.arange(frames)[:, None, None] / rate) * np.array([[[3.0, -1.0, 0.5]]]) + 7.0
    data = stream_bytes(marker_header(["m"], rate=rate, count=frames), positions=pos)
    h, got, _, out, _ = read_back(through(lambda hd: Resample(hd, fps), data, batch))
    t = np.arange(len(got)) / fps
    assert h.frame_count == len(got)
    assert np.allclose(out[:, 0], t[:, None] * [3.0, -1.0, 0.5] + 7.0, atol=1e-9)
