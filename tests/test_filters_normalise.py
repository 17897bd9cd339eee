"""mocapctl normalise: change of basis, units, floor, root motion (mocapctl/filters/normalise.py)."""

import numpy as np
import orjson
import pytest

from tests.support.cli import main_cli
from tests.support.streams import SKEL, marker_header, mech_header, read_back, stream_bytes, through
from formats.model import Joint, Skeleton
from hal.kinematics.reference import forward
from formats.rotations import euler_to_matrix
from mocapctl.cli import cli
from formats.rotations import change_of_basis
from mocapctl.filters.normalise import Normalise

# one joint with a partial set of position channels and a two-channel joint, to test renaming
ODD = Skeleton((
    Joint("Hips", -1, (1.0, 90.0, 2.0), ("Xposition", "Yposition", "Zposition",
                                         "Xrotation", "Yrotation", "Zrotation")),
    Joint("Spine", 0, (0.0, 10.0, 1.0), ("Yposition", "Zrotation", "Xrotation", "Yrotation")),
    Joint("Knee", 1, (3.0, -40.0, 0.0), ("Xrotation", "Zrotation")),
    Joint("LeftToe", 2, (0.0, -45.0, 8.0), ("Yrotation", "Zrotation", "Xrotation")),
    Joint("LeftToe_End", 3, (0.0, -2.0, 6.0), (), end_site=True),
))


def walk(skel, frames=240, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / 120.0
    ch = np.zeros((frames, skel.channel_count))
    phase = rng.uniform(0, 6, skel.channel_count)
    amp = rng.uniform(10, 60, skel.channel_count)
    ch[:] = amp * np.sin(2 * np.pi * 0.8 * t[:, None] + phase)
    ch[:, 0] += 100 * t  # walking along x
    ch[:, 1] += 95.0
    ch[:, 3] += 400 * t  # a spinning root: angles beyond 180
    return ch


def test_the_change_of_basis_from_y_up_to_z_up_is_blenders():
    b = change_of_basis("y", "z", "z", "-y")
    assert np.array_equal(b @ [1, 2, 3], [1, -3, 2]) and np.linalg.det(b) == 1.0


@pytest.mark.parametrize("skel", [SKEL, ODD], ids=["full", "partial-channels"])
@pytest.mark.parametrize("up, forward, units, scale", [("z", None, "m", 0.01), ("z", "x", None, 1.0),
                                                       ("y", "-z", "mm", 10.0), ("x", "y", "in", 1 / 2.54)])
def test_mechanical_streams_stay_mechanical_and_fk_turns_with_the_basis(skel, up, forward, units, scale):
    ch = walk(skel)
    filt = []

    def make(h):
        filt.append(Normalise(h, up=up, forward=forward, units=units))
        return filt[0]

    h, _, out, _, _ = read_back(through(make, stream_bytes(mech_header(count=len(ch), skeleton=skel), ch), 50))
    b = filt[0].b
    assert h.kind == "mechanical" and h.units == (units or "cm") and h.up == up
    assert np.allclose(forward_(h.skeleton, out), scale * forward_(skel, ch) @ b.T, atol=1e-8)
    rot_cols = [i for i, n in enumerate(h.skeleton.channel_names) if n.endswith("rotation")]
    assert np.abs(np.diff(out[:, rot_cols], axis=0)).max() < 180  # continuous


def forward_(skel, ch):
    return forward(skel, ch)


def test_there_and_back_gives_the_original_channels():
    ch = walk(SKEL)
    there = through(lambda h: Normalise(h, up="z", units="m"), stream_bytes(mech_header(count=len(ch)), ch))
    back = through(lambda h: Normalise(h, up="y", units="cm"), there)  # reads up/forward from the header
    h, _, out, _, _ = read_back(back)
    assert h.skeleton.channel_names == SKEL.channel_names
    assert np.allclose(euler_to_matrix(out[:, 3:6], "ZXY"), euler_to_matrix(ch[:, 3:6], "ZXY"), atol=1e-9)
    assert np.allclose(forward(h.skeleton, out), forward(SKEL, ch), atol=1e-8)


def test_units_only_leaves_rotations_bit_for_bit():
    ch = walk(SKEL)
    _, _, out, _, _ = read_back(through(lambda h: Normalise(h, units="mm"), stream_bytes(mech_header(count=240), ch)))
    assert np.array_equal(out[:, 3:], ch[:, 3:]) and np.allclose(out[:, :3], 10 * ch[:, :3])


def test_marker_positions_convert_and_units_must_be_known(runner):
    p = np.random.default_rng(1).normal(size=(20, 3, 3))
    p[5, 1] = np.nan
    data = stream_bytes(marker_header("abc", count=20, units="mm"), positions=p)
    _, _, _, out, _ = read_back(through(lambda h: Normalise(h, up="z", units="m"), data))
    assert np.allclose(out, 0.001 * p[..., [0, 2, 1]] * [1, -1, 1], equal_nan=True)
    nounits = stream_bytes(marker_header("abc", count=20, units=None), positions=p)
    res = main_cli("normalise", "--units", "m", input=nounits)
    assert res.returncode == 2 and b"--from-units" in res.stderr and res.stderr.count(b"\n") == 1
    ok = runner.invoke(cli, ["normalise", "--units", "m", "--from-units", "cm"], input=nounits)
    assert ok.exit_code == 0 and orjson.loads(ok.stdout_bytes.splitlines()[0])["units"] == "m"


@pytest.mark.parametrize("window", [0.5, 0.0])
def test_floor_puts_the_lowest_foot_point_at_zero(window):
    ch = walk(ODD)
    data = stream_bytes(mech_header(count=len(ch), skeleton=ODD), ch, positions=forward(ODD, ch))
    h, frames, out, pos, _ = read_back(through(lambda hd: Normalise(hd, up="z", floor=True, floor_window=window), data))
    n = len(ch) if window == 0 else 60
    feet = forward(h.skeleton, out)[:n, 3:5, 2]  # LeftToe and its end site
    assert feet.min() == pytest.approx(0.0, abs=1e-9)
    assert np.allclose(pos, forward(h.skeleton, out), atol=1e-8)  # positions moved with the channels
    assert len(frames) == len(ch)


def test_floor_on_a_root_without_a_vertical_channel_moves_its_offset():
    skel = Skeleton((Joint("Hips", -1, (0.0, 95.0, 0.0), ("Xposition", "Zposition", "Zrotation", "Xrotation",
                                                           "Yrotation")),
                     Joint("Foot", 0, (0.0, -90.0, 0.0), ()), ))
    ch = np.zeros((10, 5))
    h, _, out, _, _ = read_back(through(lambda hd: Normalise(hd, floor=True), stream_bytes(mech_header(count=10, skeleton=skel), ch)))
    assert h.skeleton.joints[0].offset[1] == pytest.approx(90.0)
    assert forward(h.skeleton, out)[:, 1, 1] == pytest.approx(np.zeros(10))


def test_root_motion_moves_travel_and_heading_into_a_new_root():
    ch = walk(SKEL, 300)
    data = stream_bytes(mech_header(count=300), ch, positions=forward(SKEL, ch))
    h, _, out, pos, _ = read_back(through(lambda hd: Normalise(hd, root_motion=True), data, 64))
    skel = h.skeleton
    assert skel.names == ["Root"] + SKEL.names and skel.joints[1].parent == 0
    world = forward(skel, out)
    assert np.allclose(world[:, 1:], forward(SKEL, ch), atol=1e-8)  # the same motion
    assert np.allclose(pos, world, atol=1e-8)
    assert np.allclose(world[:, 0, 1], 0.0) and np.allclose(world[:, 0, [0, 2]], world[:, 1, [0, 2]])
    # the hips keep no heading: their forward axis has no sideways part relative to the root
    hips_local = euler_to_matrix(out[:, 9:12], "ZXY")
    fwd = hips_local @ [0.0, 0.0, 1.0]
    assert np.allclose(fwd[:, 0], 0.0, atol=1e-9) and (fwd[:, 2] >= -1e-9).all()
    assert np.abs(np.diff(out[:, 3:6], axis=0)).max() < 180


def test_root_motion_on_markers_is_refused():
    data = stream_bytes(marker_header("ab", count=2), positions=np.zeros((2, 2, 3)))
    res = main_cli("normalise", "--root-motion", input=data)
    assert res.returncode == 2 and b"mechanical" in res.stderr


def test_perpendicular_axes_are_required(runner):
    data = stream_bytes(marker_header("ab", count=2), positions=np.zeros((2, 2, 3)))
    res = runner.invoke(cli, ["normalise", "--up", "z", "--forward", "z"], input=data)
    assert res.exit_code == 2 and "perpendicular" in res.output


@pytest.mark.parametrize("name", ["cmu_01_01_cgspeed_mb.bvh", "mocapbank_crlf_zxy.bvh",
                                  "truebones_elephant_idle1_allpos.bvh"])
def test_normalise_on_real_takes(corpus, name):
    from formats import bvh

    motion = bvh.read(corpus / name)
    ch = motion.channels[:300]
    data = stream_bytes(mech_header(motion.frame_rate, len(ch), motion.skeleton, units=None), ch)
    there = through(lambda h: Normalise(h, up="z", from_units="cm", units="m", floor=True), data)
    h, _, out, _, _ = read_back(through(lambda hd: Normalise(hd, root_motion=True), there, 64))
    world = forward(h.skeleton, out)[:, 1:]
    b = change_of_basis("y", "z", "z", "-y")
    shift = world - 0.01 * forward(motion.skeleton, ch) @ b.T
    assert np.allclose(shift[..., :2], 0.0, atol=1e-7)  # only moved vertically
    assert np.allclose(shift[..., 2], shift[0, 0, 2], atol=1e-7)


def test_normalise_in_a_real_pipeline(corpus, shell):
    src = corpus / "mocapbank_crlf_zxy.bvh"
    res = shell(f"mocapctl capture --device bvh:{src} --frames 50 | mocapctl normalise --up z --from-units cm "
                "--units m --floor --root-motion")
    assert res.returncode == 0, res.stderr
    h, frames, _, _, _ = read_back(res.stdout)
    assert h.skeleton.names[0] == "Root" and h.units == "m" and len(frames) == 50


def test_from_units_alone_corrects_the_headers_label():
    data = stream_bytes(marker_header("ab", count=2, units=None), positions=np.ones((2, 2, 3)))
    h, _, _, pos, _ = read_back(through(lambda hd: Normalise(hd, from_units="mm"), data))
    assert h.units == "mm" and np.array_equal(pos, np.ones((2, 2, 3)))
