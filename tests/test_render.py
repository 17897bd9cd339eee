"""``mocapctl render``: every output kind read back, streams and files, bad inputs,
and real subprocess pipelines."""

from __future__ import annotations

import os

import numpy as np
import pytest

from mocapctl.cli import cli
from tests.support.cli import main_cli, main_pipe
from tests.support.streams import marker_stream_bytes, motion_stream_bytes, swing_motion

SMALL = ["--size", "64x36", "-q"]


@pytest.fixture(scope="module")
def swing() -> bytes:
    """A mechanical stream (channels only) of 12 frames at 30 Hz."""
    return motion_stream_bytes(swing_motion(12, 30.0))


def invoke(runner, args, input=None):
    return runner.invoke(cli, args, input=input, catch_exceptions=False)


def read_video(path):
    import imageio.v3 as iio

    meta = iio.immeta(path, plugin="FFMPEG")
    frames = iio.imread(path, index=None, plugin="FFMPEG")
    return meta, frames


def leftovers(folder) -> list[str]:
    return [n for n in os.listdir(folder) if n.startswith(".mocapctl-")]


# --------------------------------------------------------------------------- outputs

def test_mp4_from_a_mechanical_stream_goes_through_forward_kinematics(runner, tmp_path, swing):
    out = tmp_path / "walk.mp4"
    res = invoke(runner, ["render", "-o", str(out), *SMALL], input=swing)
    assert res.exit_code == 0, res.output
    meta, frames = read_video(out)
    assert frames.shape == (12, 36, 64, 3)
    assert meta["fps"] == 30.0
    assert meta["codec"] == "h264" and meta["pix_fmt"].startswith("yuv420p")
    assert frames.std() > 5  # not a blank video
    assert leftovers(tmp_path) == []


def test_mp4_frame_rate_is_resampled_by_picking_frames(runner, tmp_path, swing):
    out = tmp_path / "fast.mp4"
    assert invoke(runner, ["render", "-o", str(out), "--fps", "15", *SMALL], input=swing).exit_code == 0
    meta, frames = read_video(out)
    assert meta["fps"] == 15.0 and len(frames) == 6


def test_gif(runner, tmp_path, swing):
    import imageio.v3 as iio

    out = tmp_path / "walk.gif"
    assert invoke(runner, ["render", "-o", str(out), "--fps", "10", *SMALL], input=swing).exit_code == 0
    frames = iio.imread(out, index=None)
    assert frames.shape[:3] == (4, 36, 64)
    assert iio.immeta(out)["duration"] == 100  # ms per frame at 10 fps


def test_png_sequence_in_a_folder(runner, tmp_path, swing):
    import imageio.v3 as iio

    out = tmp_path / "frames"
    assert invoke(runner, ["render", "-o", str(out), *SMALL], input=swing).exit_code == 0
    names = sorted(os.listdir(out))
    assert names == [f"frame_{i:06d}.png" for i in range(12)]
    assert iio.imread(out / names[3]).shape == (36, 64, 3)
    assert leftovers(tmp_path) == []


def test_png_still_of_one_frame_is_that_frame_of_the_sequence(runner, tmp_path, swing):
    import imageio.v3 as iio

    seq = tmp_path / "seq"
    assert invoke(runner, ["render", "-o", str(seq), *SMALL], input=swing).exit_code == 0
    still = tmp_path / "still.png"
    assert invoke(runner, ["render", "-o", str(still), "--frame", "5", *SMALL], input=swing).exit_code == 0
    np.testing.assert_array_equal(iio.imread(still), iio.imread(seq / "frame_000005.png"))


def test_supersampling_and_size(runner, tmp_path, swing):
    import imageio.v3 as iio

    out = tmp_path / "aa.png"
    assert invoke(runner, ["render", "-o", str(out), "--size", "80x40", "--ssaa", "2", "-q"],
                  input=swing).exit_code == 0
    assert iio.imread(out).shape == (40, 80, 3)


def test_same_input_same_pixels(runner, tmp_path, swing):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    for p in (a, b):
        assert invoke(runner, ["render", "-o", str(p), "--frame", "3", *SMALL], input=swing).exit_code == 0
    assert a.read_bytes() == b.read_bytes()


@pytest.mark.parametrize("ext", ["glb", "obj", "ply"])
def test_mesh_export_of_one_posed_frame(runner, tmp_path, swing, ext):
    import trimesh

    from hal.kinematics.reference import forward

    out = tmp_path / f"pose.{ext}"
    assert invoke(runner, ["render", "-o", str(out), "--frame", "4"], input=swing).exit_code == 0
    mesh = trimesh.load(out, force="mesh")
    assert len(mesh.faces) > 100
    motion = swing_motion(12, 30.0)
    pos = forward(motion.skeleton, motion.channels)[4]
    # the mesh wraps the joints of frame 4: its bounds are theirs plus a sphere radius
    assert np.allclose(mesh.bounds[0], pos.min(axis=0), atol=0.06)
    assert np.allclose(mesh.bounds[1], pos.max(axis=0), atol=0.06)


def test_markers_without_hierarchy_are_spheres(runner, tmp_path):
    import imageio.v3 as iio

    rng = np.random.default_rng(1)
    pos = rng.uniform(-0.5, 0.5, (6, 5, 3)) + [0, 1, 0]
    pos[2, 1] = np.nan  # a marker not seen
    out = tmp_path / "m.png"
    data = marker_stream_bytes(pos, names=["LASI", "RASI", "C7", "LKNE", "RKNE"])
    assert invoke(runner, ["render", "-o", str(out), "--frame", "2", *SMALL], input=data).exit_code == 0
    assert iio.imread(out).shape == (36, 64, 3)


def test_a_long_stream_is_not_kept_in_memory(tmp_path):
    """Only the first second is buffered (for framing); the rest is read as it is drawn."""
    import formats
    from mocapctl.raster import takes

    path = tmp_path / "long.ndjson"
    path.write_bytes(motion_stream_bytes(swing_motion(300, 30.0), frame_count=False))
    with formats.open(path) as f:
        take = takes.from_file(f)
        assert 30 <= len(take.head) < 30 + takes.CHUNK
        assert sum(len(c) for c in take.chunks()) == 300


def test_a_file_is_framed_whole_in_a_first_pass(tmp_path):
    """A BVH file is read a block at a time: the head keeps its first second only, and the
    camera frames every frame, from a first pass over them (the same numbers as framing all
    of them at once); a file read whole (``partial=yes``) keeps it all as its head."""
    import formats
    from hal.kinematics import forward
    from mocapctl.convert.transform import fk_markers
    from mocapctl.raster import takes
    from mocapctl.raster.renderer import Framing

    motion = swing_motion(300, 30.0)
    path = tmp_path / "long.bvh"
    formats.open(path, writing=True).write(motion)
    with formats.open(path) as f:
        take = takes.from_file(f)
        assert 30 <= len(take.head) < 300 and take.frame_count == 300  # a second, in chunks of 32
        got = take.survey.framing()
        assert sum(len(c) for c in take.chunks()) == 300
    want = Framing.of(forward(motion.skeleton, formats.open(path).read().channels))
    np.testing.assert_array_equal(got.center, want.center)
    assert (got.radius, got.scale, got.ground_y) == (want.radius, want.scale, want.ground_y)
    aoa = tmp_path / "long.aoa"
    formats.open(aoa, writing=True).write(fk_markers(motion))
    with formats.open(aoa) as f:  # an AOA is read a block at a time too
        assert 30 <= len(takes.from_file(f).head) < 300
    with formats.open(f"{aoa}?partial=yes") as f:  # a file cut short is read whole: all of it is the head
        assert len(takes.from_file(f).head) == 300


# --------------------------------------------------------------------------- bad input

def header_only() -> bytes:
    data = motion_stream_bytes(swing_motion(1, 30.0))
    lines = data.splitlines(keepends=True)
    return lines[0] + b'{"type": "end", "frames": 0, "reason": "complete"}\n'


BAD_STREAMS = {
    "empty stream": b"",
    "no frames": header_only(),
    "no positions and no skeleton": motion_stream_bytes(swing_motion(3), skeleton=False),
}


@pytest.mark.parametrize("what", sorted(BAD_STREAMS))
def test_bad_streams_exit_2_without_output(tmp_path, what):
    out = tmp_path / "x.mp4"
    res = main_cli("render", "-o", str(out), *SMALL, input=BAD_STREAMS[what])
    assert res.returncode == 2, res.stderr
    assert res.stderr.decode().count("\n") == 1 and res.stderr.startswith(b"mocapctl: error: ")
    assert not out.exists() and leftovers(tmp_path) == []


@pytest.mark.parametrize("output, message", [
    ("missing-dir/x.mp4", "does not exist"),
    ("x.avi", "cannot render to '.avi'"),
])
def test_bad_output_paths_exit_2(tmp_path, swing, output, message):
    res = main_cli("render", "-o", str(tmp_path / output), *SMALL, input=swing)
    assert res.returncode == 2
    assert message in res.stderr.decode()
    assert sorted(os.listdir(tmp_path)) == ([] if "/" not in output else [])


def test_frame_past_the_end_is_a_render_error(runner, tmp_path, swing):
    from mocapctl.raster.errors import RenderError  # exit 2 at the CLI edge

    out = tmp_path / "x.png"
    res = runner.invoke(cli, ["render", "-o", str(out), "--frame", "99", *SMALL], input=swing)
    assert isinstance(res.exception, RenderError) and "past the end" in str(res.exception)
    assert not out.exists()


def test_odd_size_is_a_usage_error(runner, tmp_path, swing):
    res = runner.invoke(cli, ["render", "-o", str(tmp_path / "x.mp4"), "--size", "65x36"], input=swing)
    assert res.exit_code == 2 and "even" in res.output


def test_a_cut_stream_leaves_no_half_written_video(runner, tmp_path, swing):
    from formats.stream import TruncatedStreamError  # exit 1 at the CLI edge

    out = tmp_path / "x.mp4"
    cut = b"".join(swing.splitlines(keepends=True)[:8])  # header + 7 frames, no end record
    res = runner.invoke(cli, ["render", "-o", str(out), *SMALL], input=cut)
    assert isinstance(res.exception, TruncatedStreamError)
    assert not out.exists() and leftovers(tmp_path) == []


def test_an_existing_output_needs_force(runner, tmp_path, swing):
    out = tmp_path / "x.png"
    out.write_bytes(b"keep me")
    res = runner.invoke(cli, ["render", "-o", str(out), *SMALL], input=swing)
    assert isinstance(res.exception, FileExistsError)  # an OSError: exit 1 at the CLI edge
    assert out.read_bytes() == b"keep me"
    assert invoke(runner, ["render", "-o", str(out), "--force", *SMALL], input=swing).exit_code == 0
    assert out.read_bytes()[:4] == b"\x89PNG"


# --------------------------------------------------------------------------- pipelines

def test_a_stream_with_positions_is_drawn_as_it_is(runner, tmp_path):
    """Positions that come with the frames are used; the channels are not run through FK again."""
    import imageio.v3 as iio

    m = swing_motion(12, 30.0)
    with_pos = motion_stream_bytes(m, positions=True)
    # the same stream with the positions moved sideways: the picture must move
    import orjson

    lines = [orjson.loads(x) for x in with_pos.splitlines()]
    for rec in lines[1:-1]:
        rec["positions"] = (np.array(rec["positions"]) + [0.3, 0, 0]).tolist()
    shifted = b"".join(orjson.dumps(r) + b"\n" for r in lines)
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    assert invoke(runner, ["render", "-o", str(a), "--frame", "6", *SMALL], input=with_pos).exit_code == 0
    assert invoke(runner, ["render", "-o", str(b), "--frame", "6", *SMALL], input=shifted).exit_code == 0
    assert (iio.imread(a) != iio.imread(b)).any()


def test_capture_piped_into_render(shell, tmp_path):
    """The pipeline of the README: capture's mechanical stream, forward kinematics done by render."""
    out = tmp_path / "walk.mp4"
    res = shell(f"mocapctl capture --device synth:walk --frames 30 | mocapctl render -o {out} --size 64x36")
    assert res.returncode == 0, res.stderr
    assert res.stderr == b""  # no progress bar when stderr is not a terminal
    meta, frames = read_video(out)
    assert len(frames) == 30 and frames.shape[1:] == (36, 64, 3)
    assert meta["fps"] == 60.0  # the synth walk's rate


def test_render_does_what_fk_would(runner, tmp_path):
    """``capture | render`` and ``capture | fk | render`` give the same pixels."""
    captured = invoke(runner, ["capture", "--device", "synth:walk", "--frames", "10"]).stdout_bytes
    with_fk = invoke(runner, ["fk"], input=captured).stdout_bytes
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    assert invoke(runner, ["render", "-o", str(a), "--frame", "9", *SMALL], input=captured).exit_code == 0
    assert invoke(runner, ["render", "-o", str(b), "--frame", "9", *SMALL], input=with_fk).exit_code == 0
    assert a.read_bytes() == b.read_bytes()


def test_bvh_and_aoa_files_with_a_hierarchy(runner, tmp_path):
    import imageio.v3 as iio

    from tests.support.paths import DATA

    bvh_png, aoa_png, bare_png = tmp_path / "bvh.png", tmp_path / "aoa.png", tmp_path / "bare.png"
    walk_bvh, walk_aoa = str(DATA / "walk.bvh"), str(DATA / "walk.aoa")
    assert invoke(runner, ["render", walk_bvh, "-o", str(bvh_png), "--frame", "20", *SMALL]).exit_code == 0
    assert invoke(runner, ["render", walk_aoa, "--hierarchy", walk_bvh, "-o", str(aoa_png),
                           "--frame", "20", *SMALL]).exit_code == 0
    assert invoke(runner, ["render", walk_aoa, "-o", str(bare_png), "--frame", "20", *SMALL]).exit_code == 0
    a, b, c = (iio.imread(p).astype(int) for p in (bvh_png, aoa_png, bare_png))
    # the AOA holds the BVH's forward kinematics (3 decimals): drawn with its bones it looks alike,
    # thinner; without a hierarchy only spheres, so fewer pixels differ from the background
    assert np.abs(a - b).mean() < 3.0
    assert np.abs(b - c).sum() > 0


def test_hierarchy_must_match_the_markers(runner, tmp_path):
    from tests.support.paths import DATA

    res = runner.invoke(cli, ["render", "-o", str(tmp_path / "x.png"), "--hierarchy", str(DATA / "walk.bvh"),
                              *SMALL], input=marker_stream_bytes(np.zeros((2, 5, 3))))
    assert "23 joints but the take has 5 markers" in str(res.exception)
    assert os.listdir(tmp_path) == []


def test_follow_keeps_a_travelling_figure_in_the_middle(runner, tmp_path):
    import imageio.v3 as iio

    from tests.support.paths import DATA

    walk = str(DATA / "walk.bvh")
    for follow in (False, True):
        out = tmp_path / f"f{follow}.png"
        args = ["render", walk, "-o", str(out), "--frame", "170", "--size", "96x54", "-q"]
        assert invoke(runner, args + (["--camera", "follow"] if follow else ["--camera", "fixed"])).exit_code == 0
    still, followed = iio.imread(tmp_path / "fFalse.png"), iio.imread(tmp_path / "fTrue.png")

    def figure_columns(img):  # columns holding saturated (bone) colours
        rgb = img.astype(int)
        sat = rgb.max(axis=2) - rgb.min(axis=2)
        return np.nonzero((sat > 60).any(axis=0))[0]

    cols = figure_columns(followed)
    assert abs(cols.mean() - 48) < 12
    assert len(cols) > len(figure_columns(still))  # closer: the figure, not the whole path, is framed


def test_background_colour(runner, tmp_path, swing):
    import imageio.v3 as iio

    out = tmp_path / "bg.png"
    assert invoke(runner, ["render", "-o", str(out), "--background", "#102030", *SMALL], input=swing).exit_code == 0
    assert tuple(iio.imread(out)[0, 0]) == (0x10, 0x20, 0x30)


def test_progress_only_on_a_terminal(tmp_path, swing):
    import pty
    import subprocess

    from tests.support.cli import mocapctl_argv
    from tests.support.paths import ROOT

    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    master, slave = pty.openpty()
    try:
        res = subprocess.run(mocapctl_argv("render", "-o", str(tmp_path / "x.mp4"), "--size", "64x36"),
                             input=swing, stdout=subprocess.PIPE, stderr=slave, env=env, timeout=120)
        shown = os.read(master, 65536)
    finally:
        os.close(master)
        os.close(slave)
    assert res.returncode == 0
    assert b"render: frame 12/12" in shown


def test_real_world_files_render(runner, tmp_path, corpus):
    """Colon names (mixamorig:), zero OFFSETs (CMU), an elephant in metres."""
    import imageio.v3 as iio

    for name in ("mixamo_mixamorig_freebvh.bvh", "cmu_01_01_cgspeed_mb.bvh",
                 "truebones_elephant_idle1_allpos.bvh"):
        out = tmp_path / (name + ".png")
        res = invoke(runner, ["render", str(corpus / name), "-o", str(out), "--frame", "1", "--camera", "follow", *SMALL])
        assert res.exit_code == 0, (name, res.output)
        img = iio.imread(out).astype(int)
        assert ((img[..., 2] - img[..., 0]) > 60).any(), name  # a blue (left) bone
        assert ((img[..., 0] - img[..., 2]) > 60).any(), name  # a red (right) bone


def test_ctrl_c_leaves_no_half_written_video(tmp_path):
    """SIGINT while frames are still coming: exit 130, no output, no temporary file left."""
    import signal
    import subprocess
    import time

    from tests.support.cli import mocapctl_argv
    from tests.support.paths import ROOT

    data = motion_stream_bytes(swing_motion(400, 30.0), frame_count=False)
    lines = data.splitlines(keepends=True)
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = tmp_path / "x.mp4"
    proc = subprocess.Popen(mocapctl_argv("render", "-o", str(out), "--size", "64x36"),
                            stdin=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    try:
        proc.stdin.write(b"".join(lines[:100]))  # header + 99 frames, and the stream stays open
        proc.stdin.flush()
        deadline = time.monotonic() + 60
        while not leftovers(tmp_path) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert leftovers(tmp_path), "the encoder never started"
        time.sleep(0.3)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(60) == 130, proc.stderr.read()
    finally:
        proc.kill()
        proc.stdin.close()
        proc.stderr.close()
    assert not out.exists() and leftovers(tmp_path) == []


def test_input_files_that_cannot_be_rendered(tmp_path):
    odd = tmp_path / "take.xyz"
    odd.write_text("1 2 3\n")
    res = main_cli("render", str(odd), "-o", str(tmp_path / "x.png"))
    assert res.returncode == 2 and b"cannot tell the format" in res.stderr
    assert res.stderr.count(b"\n") == 1 and res.stderr.startswith(b"mocapctl: error: ")
    res = main_cli("render", str(tmp_path / "missing.bvh"), "-o", str(tmp_path / "x.png"))
    assert res.returncode == 2 and b"missing.bvh: no such file" in res.stderr
    assert res.stderr.count(b"\n") == 1 and res.stderr.startswith(b"mocapctl: error: ")
    assert sorted(os.listdir(tmp_path)) == ["take.xyz"]


def test_a_z_up_stream_is_turned_y_up_before_drawing(tmp_path):
    """normalise --up z writes the header key 'up'; render honours it, so the figure
    stands exactly as before (a signed axis permutation is exact in floating point)."""
    src = ("capture --device 'synth:walk?frames=5'", "fk")
    for name, extra in (("y.png", ()), ("z.png", ("normalise --up z",))):
        res = main_pipe(*src, *extra, f"render -o {tmp_path / name} --frame 3 --size 96x54 -q")
        assert res.returncode == 0, res.stderr
    import imageio.v3 as iio

    y, z = iio.imread(tmp_path / "y.png"), iio.imread(tmp_path / "z.png")
    assert (y != y[0, 0]).any()  # something was drawn
    np.testing.assert_array_equal(y, z)


def test_a_stream_file_renders_like_the_same_stream_on_stdin(runner, tmp_path, swing):
    (tmp_path / "take.ndjson").write_bytes(swing)
    for args, stdin in (([str(tmp_path / "take.ndjson")], None), (["-"], swing)):
        out = tmp_path / ("stdin.png" if stdin else "file.png")
        res = invoke(runner, ["render", *args, "-o", str(out), "--frame", "2"], input=stdin)
        assert res.exit_code == 0, res.output
    assert (tmp_path / "file.png").read_bytes() == (tmp_path / "stdin.png").read_bytes()


# --------------------------------------------------------------------------- any file formats.open reads

def amc_text(frames: int) -> str:
    """A motion of the ASF's leg: the root drifting, the knee bending."""
    lines = [":FULLY-SPECIFIED", ":DEGREES"]
    for i in range(frames):
        lines += [str(i + 1), f"root {i * 0.2} 15 0 0 {i * 3} 0", f"femur {-10 - 2 * i} -5 20", f"tibia {3 * i} -12"]
    return "\n".join(lines) + "\n"


@pytest.fixture
def leg(tmp_path):
    """``subject.asf`` and ``take.amc`` (24 frames) side by side; the query form that names both."""
    from tests.support.samples import ASF

    (tmp_path / "subject.asf").write_text(ASF)
    (tmp_path / "take.amc").write_text(amc_text(24))
    return f"{tmp_path / 'subject.asf'}?motion=take.amc"


def test_an_asf_with_its_amc_renders_like_the_same_take_as_a_stream(runner, tmp_path, leg):
    import imageio.v3 as iio

    import formats

    formats.open(tmp_path / "take.ndjson", writing=True).write(formats.open(leg).read())
    for name, source in (("asf.png", leg), ("stream.png", str(tmp_path / "take.ndjson"))):
        res = invoke(runner, ["render", source, "-o", str(tmp_path / name), "--frame", "20", *SMALL])
        assert res.exit_code == 0, res.output
    img = iio.imread(tmp_path / "asf.png")
    assert (img != img[0, 0]).any()  # something was drawn
    assert (tmp_path / "asf.png").read_bytes() == (tmp_path / "stream.png").read_bytes()


def test_an_amc_that_is_not_there_is_an_error(tmp_path, leg):
    res = main_cli("render", leg.replace("take.amc", "other.amc"), "-o", str(tmp_path / "x.png"))
    assert res.returncode == 2 and res.stderr.count(b"\n") == 1 and b"other.amc: no such file" in res.stderr
    assert not (tmp_path / "x.png").exists()


TRC = ("PathFileType\t4\t(X/Y/Z)\tt.trc\r\n"
       "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\r\n"
       "30.00\t30.00\t4\t3\tmm\t30.00\t1\t4\r\n"
       "Frame#\tTime\tLASI\t\t\tRASI\t\t\tC7\t\t\t\r\n"
       "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\tX3\tY3\tZ3\t\r\n"
       "\r\n")

CSV = "time,LASI_x,LASI_y,LASI_z,RASI_x,RASI_y,RASI_z,C7_x,C7_y,C7_z\n"


def marker_rows(frames: int = 4) -> np.ndarray:
    """Three markers walking along +Z; C7 not seen in frame 2."""
    pos = np.array([[[120.0, 950.0, 0.0], [-120.0, 950.0, 0.0], [0.0, 1450.0, -40.0]]] * frames)
    pos[:, :, 2] += 50.0 * np.arange(frames)[:, None]
    pos[2, 2] = np.nan
    return pos


def marker_file_text(ext: str, pos: np.ndarray, rate: float = 30.0) -> str:
    def cell(v):
        return "" if np.isnan(v) else f"{v:g}"

    rows = []
    for i, frame in enumerate(pos):
        cells = [cell(v) for v in frame.ravel()]
        rows.append(f"{i + 1}\t{i / rate:.6f}\t" + "\t".join(cells) + "\r\n" if ext == "trc"
                    else f"{i / rate:.6f}," + ",".join(cells) + "\n")
    return (TRC if ext == "trc" else CSV) + "".join(rows)


@pytest.mark.parametrize("ext", ["trc", "csv"])
def test_a_marker_file_renders_like_the_same_markers_streamed(runner, tmp_path, ext):
    pos = marker_rows()
    path = tmp_path / f"take.{ext}"
    path.write_text(marker_file_text(ext, pos))
    stream = marker_stream_bytes(pos, names=["LASI", "RASI", "C7"])
    for name, args, stdin in (("file.png", [str(path)], None), ("stream.png", [], stream)):
        res = invoke(runner, ["render", *args, "-o", str(tmp_path / name), "--frame", "2", *SMALL], input=stdin)
        assert res.exit_code == 0, res.output
    assert (tmp_path / "file.png").read_bytes() == (tmp_path / "stream.png").read_bytes()


def test_a_format_named_in_the_query_renders_a_file_of_any_name(runner, tmp_path):
    pos = marker_rows()
    (tmp_path / "take.txt").write_text(marker_file_text("trc", pos))
    (tmp_path / "take.trc").write_text(marker_file_text("trc", pos))
    for name, source in (("txt.png", "take.txt?format=trc"), ("trc.png", "take.trc")):
        res = invoke(runner, ["render", str(tmp_path / source), "-o", str(tmp_path / name), *SMALL])
        assert res.exit_code == 0, res.output
    assert (tmp_path / "txt.png").read_bytes() == (tmp_path / "trc.png").read_bytes()


def test_hierarchy_from_a_stream_draws_what_the_bvh_draws(runner, tmp_path):
    """--hierarchy takes any file or stream with a skeleton: the BVH's header as a stream file."""
    import formats
    from tests.support.paths import DATA

    walk_bvh, walk_aoa = str(DATA / "walk.bvh"), str(DATA / "walk.aoa")
    formats.open(tmp_path / "walk.ndjson", writing=True).write(formats.open(walk_bvh).read())
    for name, hierarchy in (("bvh.png", walk_bvh), ("stream.png", str(tmp_path / "walk.ndjson"))):
        res = invoke(runner, ["render", walk_aoa, "--hierarchy", hierarchy, "-o", str(tmp_path / name),
                              "--frame", "20", *SMALL])
        assert res.exit_code == 0, res.output
    assert (tmp_path / "bvh.png").read_bytes() == (tmp_path / "stream.png").read_bytes()


def test_hierarchy_from_an_asf_gives_markers_its_bones(runner, tmp_path, leg):
    """The leg's joint positions as markers: with the ASF as --hierarchy they are drawn with
    the leg's bones, much like the ASF/AMC itself; without it, as spheres only."""
    import imageio.v3 as iio

    import formats
    from hal.kinematics import forward

    motion = formats.open(leg).read()
    markers = marker_stream_bytes(forward(motion.skeleton, motion.channels), rate=motion.frame_rate,
                                  names=motion.skeleton.names)
    (tmp_path / "leg.ndjson").write_bytes(markers)
    asf = str(tmp_path / "subject.asf")
    runs = {"leg.png": [leg], "boned.png": [str(tmp_path / "leg.ndjson"), "--hierarchy", asf],
            "bare.png": [str(tmp_path / "leg.ndjson")]}
    for name, args in runs.items():
        res = invoke(runner, ["render", *args, "-o", str(tmp_path / name), "--frame", "20", "--size", "160x90"])
        assert res.exit_code == 0, res.output
    leg_img, boned, bare = (iio.imread(tmp_path / n).astype(int) for n in runs)
    assert np.abs(leg_img - boned).mean() < np.abs(leg_img - bare).mean()  # about half, frame to frame
    assert np.abs(boned - bare).sum() > 0


def test_a_hierarchy_that_is_missing_or_has_no_skeleton_is_refused(tmp_path):
    (tmp_path / "take.trc").write_text(marker_file_text("trc", marker_rows()))
    res = main_cli("render", str(tmp_path / "take.trc"), "--hierarchy", str(tmp_path / "take.trc"),
                  "-o", str(tmp_path / "x.png"))
    assert res.returncode == 2 and b"must have a skeleton" in res.stderr and res.stderr.count(b"\n") == 1
    res = main_cli("render", str(tmp_path / "take.trc"), "--hierarchy", str(tmp_path / "missing.asf"),
                  "-o", str(tmp_path / "x.png"))
    assert res.returncode == 2 and b"missing.asf: no such file" in res.stderr and res.stderr.count(b"\n") == 1
    assert not (tmp_path / "x.png").exists()


def test_a_hierarchy_for_a_take_with_its_own_skeleton_is_refused(runner, tmp_path, leg):
    res = runner.invoke(cli, ["render", leg, "--hierarchy", str(tmp_path / "subject.asf"),
                              "-o", str(tmp_path / "x.png"), *SMALL])
    assert res.exit_code != 0 and "has its own skeleton" in str(res.exception)
    assert not (tmp_path / "x.png").exists()


def test_a_c3d_file_renders(runner, tmp_path, corpus):
    """The markers are drawn: two frames of the walk differ (the ground and camera do not move)."""
    import imageio.v3 as iio

    for frame in ("3", "600"):
        res = invoke(runner, ["render", str(corpus / "opensim_test_walking.c3d"), "-o", str(tmp_path / f"{frame}.png"),
                              "--frame", frame, *SMALL])
        assert res.exit_code == 0, res.output
    assert (iio.imread(tmp_path / "3.png") != iio.imread(tmp_path / "600.png")).any()
