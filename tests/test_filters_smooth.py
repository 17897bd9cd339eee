"""mocapctl smooth: zero-phase Butterworth, windowed streaming, rotations, gaps
(mocapctl/filters/smooth.py, butterworth.py, kernels.py)."""

import numpy as np
import pytest
import scipy.signal as ss

from tests.support.streams import SKEL, marker_header, mech_header, read_back, stream_bytes, through
from formats.rotations import euler_to_matrix, matrix_to_euler
from mocapctl.cli import cli
from mocapctl.filters import butterworth
from mocapctl.filters.kernels import filtfilt_columns
from mocapctl.filters.smooth import Smooth, design, filtfilt, smooth_array

RATE = 120.0


def sine(freq, frames=1200, amp=10.0):
    t = np.arange(frames) / RATE
    return amp * np.sin(2 * np.pi * freq * t)


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5, 8])
@pytest.mark.parametrize("cutoff", [2.0, 6.0, 30.0, 55.0])
def test_the_design_is_scipys_butterworth(order, cutoff):
    ours = butterworth.butter_sos(order, cutoff, RATE)
    w, h = ss.sosfreqz(ours, worN=256, fs=RATE)
    _, h_ref = ss.sosfreqz(ss.butter(order, cutoff, fs=RATE, output="sos"), worN=256, fs=RATE)
    assert np.allclose(h, h_ref, atol=1e-9)


def test_one_shot_filtering_is_scipys_sosfiltfilt():
    x = np.random.default_rng(1).normal(size=(500, 4)).cumsum(axis=0)
    sos = butterworth.butter_sos(4, 6.0, RATE)
    ref = ss.sosfiltfilt(ss.butter(4, 6.0, fs=RATE, output="sos"), x, axis=0)
    assert np.allclose(filtfilt(sos, x), ref, atol=1e-9)
    assert np.allclose(butterworth.filtfilt_ref(sos, x), ref, atol=1e-9)
    _, overlap = design(6.0, RATE)  # what smooth uses: a longer reflection at the ends
    ref = ss.sosfiltfilt(ss.butter(4, 6.0, fs=RATE, output="sos"), x, axis=0, padlen=overlap)
    assert np.allclose(smooth_array(x, 6.0, RATE), ref, atol=1e-9)


def test_a_sine_below_the_cutoff_keeps_its_amplitude_and_one_above_loses_it():
    low, high = smooth_array(sine(1.0), 6.0, RATE), smooth_array(sine(20.0), 6.0, RATE)
    mid = slice(200, -200)
    assert np.abs(low[mid]).max() == pytest.approx(10.0, rel=1e-3)  # |H|^2 = 1/(1+(1/6)^8)
    assert np.abs(high[mid]).max() < 10.0 * 1e-3  # |H|^2 = 1/(1+(20/6)^8) = 6.5e-5
    at_cutoff = smooth_array(sine(6.0), 6.0, RATE)
    assert np.abs(at_cutoff[mid]).max() == pytest.approx(5.0, rel=1e-2)  # -6 dB: two passes


def test_the_numba_kernel_matches_its_numpy_reference_with_gaps():
    rng = np.random.default_rng(2)
    x = rng.normal(size=(300, 5)).cumsum(axis=0)
    x[40:45, 1] = np.nan
    x[0:3, 2] = np.nan
    x[::7, 3] = np.nan  # many short segments
    x[100, 4] = np.inf
    sos = butterworth.butter_sos(3, 10.0, RATE)
    for left, right in [(False, False), (True, False), (False, True), (True, True)]:
        out = np.empty_like(x)
        filtfilt_columns(sos, butterworth.sos_zi(sos), x, butterworth.default_padlen(sos), left, right, out)
        ref = butterworth.filtfilt_ref(sos, x, left_cut=left, right_cut=right)
        assert np.allclose(out, ref, atol=1e-9, equal_nan=True)


def test_gaps_stay_gaps_and_each_segment_is_filtered_like_a_take():
    x = sine(1.0, 600)[:, None] + 50.0
    x[250:260] = np.nan
    y = smooth_array(x, 6.0, RATE)
    assert np.isnan(y[250:260]).all() and np.isfinite(y[:250]).all() and np.isfinite(y[260:]).all()
    assert np.allclose(y[:250], smooth_array(x[:250], 6.0, RATE))
    assert np.array_equal(smooth_array(x[:1], 6.0, RATE), x[:1])  # a single frame stays
    assert np.allclose(y[260:], smooth_array(x[260:], 6.0, RATE))


@pytest.mark.parametrize("window, batch", [(1, 1), (17, 5), (256, 256), (100, 1000), (1000, 33)])
def test_the_windowed_stream_equals_the_one_shot_filter(window, batch):
    rng = np.random.default_rng(3)
    pos = rng.normal(size=(1500, 3, 3)).cumsum(axis=0)
    pos[400:420, 1] = np.nan
    pos[700:702, 2] = np.nan
    data = stream_bytes(marker_header(["a", "b", "c"], rate=RATE, count=1500), positions=pos)
    _, frames, _, out, end = read_back(through(lambda h: Smooth(h, 6.0, 4, window), data, batch))
    assert len(frames) == end["frames"] == 1500
    whole = smooth_array(pos, 6.0, RATE)
    assert np.array_equal(np.isnan(out), np.isnan(whole))
    scale = np.nanmax(np.abs(pos))
    assert np.nanmax(np.abs(out - whole)) < 1e-6 * scale


def test_rotations_are_smoothed_without_wrap_around_artefacts():
    frames = 600
    t = np.arange(frames) / RATE
    rot = euler_to_matrix(np.stack([90.0 * t, 20.0 * np.sin(t), 0 * t], -1), "ZXY")  # a slow turn, past 180
    ch = np.zeros((frames, SKEL.channel_count))
    ch[:, 1] = 90.0
    ch[:, 3:6] = matrix_to_euler(rot, "ZXY")  # wraps from +180 to -180
    ch[:, 6:9] = matrix_to_euler(rot, "ZXY")
    ch[:, 9:12] = matrix_to_euler(rot, "YXZ")
    assert np.abs(np.diff(ch[:, 3])).max() > 300
    _, _, out, _, _ = read_back(through(lambda h: Smooth(h, 6.0), stream_bytes(mech_header(count=frames), ch)))
    for cols, order in [((3, 4, 5), "ZXY"), ((6, 7, 8), "ZXY"), ((9, 10, 11), "YXZ")]:
        assert np.abs(euler_to_matrix(out[:, cols], order) - rot).max() < 1e-3  # slow motion passes
        assert np.abs(out[:, cols] - ch[:, cols]).max() < 0.1  # same branch and turn as the input
    naive = smooth_array(ch[:, 3], 6.0, RATE)  # filtering the wrapped angle itself
    assert np.abs(naive - ch[:, 3]).max() > 50


def test_a_cutoff_at_or_above_nyquist_is_a_usage_error(runner):
    data = stream_bytes(marker_header(["a"], rate=100.0, count=3), positions=np.zeros((3, 1, 3)))
    res = runner.invoke(cli, ["smooth", "--cutoff", "50"], input=data)
    assert res.exit_code == 2 and "Nyquist" in res.output
    assert runner.invoke(cli, ["smooth", "--cutoff", "0"], input=data).exit_code == 2
    assert runner.invoke(cli, ["smooth", "--cutoff", "49.9"], input=data).exit_code == 0


def test_smooth_in_a_real_pipeline_with_a_truncated_input(shell, tmp_path):
    pos = sine(20.0, 800)[:, None, None] * np.ones((1, 2, 3)) + 7.0
    data = stream_bytes(marker_header(["a", "b"], rate=RATE, count=800), positions=pos)
    (tmp_path / "s.stream").write_bytes(data)
    res = shell(f"mocapctl smooth --cutoff 4 {tmp_path}/s.stream | mocapctl smooth --cutoff 4 -")
    assert res.returncode == 0, res.stderr
    _, frames, _, out, _ = read_back(res.stdout)
    assert len(frames) == 800 and np.abs(out[200:-200] - 7.0).max() < 1e-3
    (tmp_path / "cut.stream").write_bytes(data[:len(data) // 2])
    cut = shell(f"mocapctl smooth --cutoff 4 {tmp_path}/cut.stream > {tmp_path}/out.stream")
    assert cut.returncode == 1 and b"truncated" in cut.stderr
    assert (tmp_path / "out.stream").read_bytes().count(b'"frame"') > 300  # what came, passed on


def test_real_takes_smooth_like_the_whole_take(corpus):
    from formats import bvh
    from hal.kinematics.reference import forward

    motion = bvh.read(corpus / "cmu_01_01_cgspeed_mb.bvh")
    ch = motion.channels[1:1201]  # frame 0 is a T-pose
    data = stream_bytes(mech_header(motion.frame_rate, len(ch), motion.skeleton), ch,
                        positions=forward(motion.skeleton, ch))
    _, _, out_ch, out_pos, _ = read_back(through(lambda h: Smooth(h, 6.0, 4, 100), data, 64))
    whole = smooth_array(forward(motion.skeleton, ch), 6.0, motion.frame_rate)
    assert np.abs(out_pos - whole).max() < 1e-5
    # the smoothed angles give poses near the originals (walking: little above 6 Hz)
    assert np.abs(forward(motion.skeleton, out_ch) - forward(motion.skeleton, ch)).max() < 2.0
    _, overlap = design(6.0, motion.frame_rate)
    assert overlap == 141


def test_the_kernel_interpreted_without_numba_gives_the_same(tmp_path):
    """MOCAPCTL_NO_JIT=1 turns the kernel into plain Python (hal/jit.py): same numbers."""
    import os
    import subprocess
    import sys

    from tests.support.paths import ROOT

    code = ("import numpy as np, formats.jit as j; assert j.DISABLED\n"
            "from mocapctl.filters import butterworth as b\n"
            "from mocapctl.filters.smooth import filtfilt\n"
            "x = np.random.default_rng(8).normal(size=(120, 3)).cumsum(0); x[30:33, 1] = np.nan\n"
            "sos = b.butter_sos(4, 8.0, 120.0)\n"
            "np.save(r'%s', filtfilt(sos, x, 20, True, False))\n" % (tmp_path / "nojit.npy"))
    env = dict(os.environ, MOCAPCTL_NO_JIT="1", PYTHONPATH=str(ROOT))
    subprocess.run([sys.executable, "-c", code], check=True, env=env, timeout=120)
    x = np.random.default_rng(8).normal(size=(120, 3)).cumsum(0)
    x[30:33, 1] = np.nan
    compiled = filtfilt(butterworth.butter_sos(4, 8.0, 120.0), x, 20, True, False)
    assert np.allclose(np.load(tmp_path / "nojit.npy"), compiled, atol=1e-12, equal_nan=True)
