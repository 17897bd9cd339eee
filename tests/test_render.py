"""``mocapctl render``: every output kind read back, streams and files, bad inputs,
and real subprocess pipelines."""

from __future__ import annotations

import os

import numpy as np
import pytest

from mocapctl.cli import cli
from render_helpers import marker_stream_bytes, stream_bytes, swing_motion

SMALL = ["--size", "64x36", "-q"]


@pytest.fixture(scope="module")
def swing() -> bytes:
    """A mechanical stream (channels only) of 12 frames at 30 Hz."""
    return stream_bytes(swing_motion(12, 30.0))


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


def test_a_long_stream_is_not_kept_in_memory(swing):
    """Only the first second is buffered (for framing); the rest is read as it is drawn."""
    import io

    from mocapctl.raster import takes
    from mocapctl.stream import StreamReader

    data = stream_bytes(swing_motion(300, 30.0), frame_count=False)
    take = takes.from_stream(StreamReader(io.BytesIO(data), "<test>"))
    assert 30 <= len(take.head) < 30 + takes.CHUNK
    assert sum(len(c) for c in take.chunks()) == 300


# --------------------------------------------------------------------------- bad input

def header_only() -> bytes:
    data = stream_bytes(swing_motion(1, 30.0))
    lines = data.splitlines(keepends=True)
    return lines[0] + b'{"type": "end", "frames": 0, "reason": "complete"}\n'


BAD_STREAMS = {
    "empty stream": b"",
    "no frames": header_only(),
    "no positions and no skeleton": stream_bytes(swing_motion(3), skeleton=False),
}


@pytest.mark.parametrize("what", sorted(BAD_STREAMS))
def test_bad_streams_exit_2_without_output(run_cli, tmp_path, what):
    out = tmp_path / "x.mp4"
    res = run_cli("render", "-o", str(out), *SMALL, input=BAD_STREAMS[what])
    assert res.returncode == 2, res.stderr
    assert res.stderr.decode().count("\n") == 1 and res.stderr.startswith(b"mocapctl: error: ")
    assert not out.exists() and leftovers(tmp_path) == []


@pytest.mark.parametrize("output, message", [
    ("missing-dir/x.mp4", "does not exist"),
    ("x.avi", "cannot render to '.avi'"),
])
def test_bad_output_paths_exit_2(run_cli, tmp_path, swing, output, message):
    res = run_cli("render", "-o", str(tmp_path / output), *SMALL, input=swing)
    assert res.returncode == 2
    assert message in res.stderr.decode()
    assert sorted(os.listdir(tmp_path)) == ([] if "/" not in output else [])


def test_frame_past_the_end_exits_2(run_cli, tmp_path, swing):
    out = tmp_path / "x.png"
    res = run_cli("render", "-o", str(out), "--frame", "99", *SMALL, input=swing)
    assert res.returncode == 2 and b"past the end" in res.stderr
    assert not out.exists()


def test_odd_size_is_a_usage_error(runner, tmp_path, swing):
    res = runner.invoke(cli, ["render", "-o", str(tmp_path / "x.mp4"), "--size", "65x36"], input=swing)
    assert res.exit_code == 2 and "even" in res.output


def test_a_cut_stream_leaves_no_half_written_video(run_cli, tmp_path, swing):
    out = tmp_path / "x.mp4"
    cut = b"".join(swing.splitlines(keepends=True)[:8])  # header + 7 frames, no end record
    res = run_cli("render", "-o", str(out), *SMALL, input=cut)
    assert res.returncode == 1 and b"truncated" in res.stderr
    assert not out.exists() and leftovers(tmp_path) == []


def test_an_existing_output_needs_force(run_cli, tmp_path, swing):
    out = tmp_path / "x.png"
    out.write_bytes(b"keep me")
    assert run_cli("render", "-o", str(out), *SMALL, input=swing).returncode == 1
    assert out.read_bytes() == b"keep me"
    assert run_cli("render", "-o", str(out), "--force", *SMALL, input=swing).returncode == 0
    assert out.read_bytes()[:4] == b"\x89PNG"


# --------------------------------------------------------------------------- pipelines

def test_a_stream_with_positions_renders_in_a_pipeline_quietly(shell, tmp_path, swing):
    src = tmp_path / "walk.jsonl"
    src.write_bytes(stream_bytes(swing_motion(12, 30.0), positions=True))
    res = shell(f"cat {src} | mocapctl render -o {tmp_path / 'walk.mp4'} --size 64x36", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert res.stderr == b""  # no progress bar when stderr is not a terminal
    _, frames = read_video(tmp_path / "walk.mp4")
    assert len(frames) == 12
