"""The emulated devices (the paper's sec. IV): BVH and AOA files through ``mocapctl capture``.

Every BVH in the real-world corpus, and the sample data, must come out of
``capture --device bvh:FILE`` with the file's hierarchy, rate and frame
count, and every channel value exactly as ``formats.bvh.read`` has it.
"""

import io

import numpy as np
import orjson
import pytest

import hal
from formats import aoa, bvh
from formats.model import MarkerTake, Skeleton
from hal.errors import DeviceError, NotSupportedError
from mocapctl.cli import cli
from formats.stream import StreamReader, channels_array, positions_array
from tests.support.cli import main_cli
from tests.support.paths import DATA, corpus_files

BVH_FILES = corpus_files("*.bvh")


def res_bytes(runner, uri):
    return runner.invoke(cli, ["capture", "--device", uri]).stdout_bytes


def captured(runner, uri, *args):
    res = runner.invoke(cli, ["capture", "--device", uri, *args])
    assert res.exit_code == 0, res.output
    reader = StreamReader(io.BytesIO(res.stdout_bytes), uri)
    frames = list(reader)
    return reader.header, frames, reader.end


@pytest.mark.parametrize("path", BVH_FILES, ids=[p.name for p in BVH_FILES])
def test_every_corpus_bvh_streams_exactly_as_the_file_reads(runner, corpus, path):
    motion = bvh.read(path)
    header, frames, end = captured(runner, f"bvh:{path}")
    assert header.kind == "mechanical" and header.source == f"bvh:{path}"
    assert header.skeleton == motion.skeleton
    assert header.frame_count == motion.frame_count == len(frames)
    assert header.frame_rate == 1.0 / motion.frame_time
    assert header.channel_count == motion.skeleton.channel_count
    got = channels_array(frames, header.channel_count)
    assert got.shape == motion.channels.shape
    assert np.array_equal(got, motion.channels)  # bit for bit, not approximately
    assert end == {"type": "end", "frames": motion.frame_count, "reason": "complete"}


def test_the_bvh_device_reads_in_chunks_and_loops(corpus):
    path = corpus / "fairmotion_sinusoidal_xyz_noendsite.bvh"
    motion = bvh.read(path)
    with hal.open(f"bvh:{path}?chunk=7&loop=true", limit=250) as dev:
        got = np.array([f.channels for f in dev.frames()])
    assert np.array_equal(got[:120], motion.channels) and np.array_equal(got[120:240], motion.channels)
    assert np.array_equal(got[240:], motion.channels[:10])


def test_sample_bvh_through_capture(runner):
    motion = bvh.read(DATA / "walk.bvh")
    header, frames, _ = captured(runner, f"bvh:{DATA / 'walk.bvh'}")
    assert len(header.skeleton) == 23 and header.frame_rate == 60.0 and len(frames) == 180
    assert np.array_equal(channels_array(frames, 57), motion.channels)


def test_sample_aoa_through_capture_is_optical(runner):
    take = aoa.read(DATA / "walk.aoa")
    header, frames, _ = captured(runner, f"aoa:{DATA / 'walk.aoa'}")
    assert (header.kind, header.frame_rate, header.frame_count) == ("optical", 60.0, 180)
    assert header.skeleton is None and len(header.markers) == 23
    assert all("channels" not in f for f in frames)
    assert np.array_equal(positions_array(frames, 23), take.positions)


def test_aoa_with_a_hierarchy_carries_the_skeleton(runner):
    uri = f"aoa:{DATA / 'walk.aoa'}?hierarchy={DATA / 'walk.bvh'}"
    header, frames, _ = captured(runner, uri)
    skeleton = bvh.Bvh(DATA / "walk.bvh").header().skeleton
    assert header.skeleton == skeleton and header.markers == skeleton.names
    assert header.channel_count == 57 and "channels" not in frames[0]
    summary = orjson.loads(runner.invoke(cli, ["info", "--json", "-"], input=res_bytes(runner, uri)).stdout_bytes)
    assert (summary["joints"], summary["markers"], summary["channels"]) == (23, 23, 0)


def test_the_hierarchy_may_be_any_file_or_stream_with_a_skeleton(runner, tmp_path):
    """One hierarchy reader (formats.read_hierarchy) serves aoa:?hierarchy= as it serves
    --hierarchy: a stream, or a BVH with another extension, works like the BVH itself."""
    stream = tmp_path / "walk.ndjson"
    stream.write_bytes(res_bytes(runner, f"bvh:{DATA / 'walk.bvh'}"))
    renamed = tmp_path / "walk.skeleton"
    renamed.write_bytes((DATA / "walk.bvh").read_bytes())
    want = captured(runner, f"aoa:{DATA / 'walk.aoa'}?hierarchy={DATA / 'walk.bvh'}")
    for hierarchy in (stream, renamed):
        got = captured(runner, f"aoa:{DATA / 'walk.aoa'}?hierarchy={hierarchy}")
        assert got[0].skeleton == want[0].skeleton and got[1] == want[1]
    res = main_cli("capture", "--device", f"aoa:{DATA / 'walk.aoa'}?hierarchy={DATA / 'walk.aoa'}")
    assert res.returncode == 2 and b"a hierarchy must have a skeleton, and this aoa file has none" in res.stderr


def test_every_file_device_plays_what_formats_open_reads(runner, tmp_path):
    """trc:, c3d: (and aoa:) are one FileDevice: the same take comes out of each."""
    from formats import open as fopen

    take = fopen(DATA / "walk.aoa").read()
    take.positions[5, 3] = np.nan
    take.units = "cm"  # TRC and C3D state units: never invented
    streams = {}
    for scheme in ("aoa", "trc", "c3d"):
        path = tmp_path / f"walk.{scheme}"
        fopen(path, writing=True).write(take)
        header, frames, end = captured(runner, f"{scheme}:{path}")
        assert header.kind == "optical" and header.frame_count == 180 and end["reason"] == "complete"
        streams[scheme] = positions_array(frames, 23)
        assert frames[5]["positions"][3] is None
    np.testing.assert_allclose(streams["trc"], streams["aoa"], atol=5e-4)
    np.testing.assert_allclose(streams["c3d"], streams["aoa"], atol=1e-4)


def test_aoa_markers_are_the_forward_kinematics_of_the_bvh():
    from hal.kinematics.reference import forward

    motion = bvh.read(DATA / "walk.bvh")
    take = aoa.read(DATA / "walk.aoa")
    assert np.abs(forward(motion.skeleton, motion.channels) - take.positions).max() <= 0.0005 + 1e-9


def test_aoa_hierarchy_must_have_as_many_joints_as_markers(corpus):
    res = main_cli("capture", "--device",
                  f"aoa:{DATA / 'walk.aoa'}?hierarchy={corpus / 'cmu_01_01_cgspeed_mb.bvh'}")
    assert res.returncode == 2
    assert b"23 markers, but the hierarchy has" in res.stderr


def test_set_hierarchy_on_an_optical_device(tmp_path):
    from hal.skeletons import human23

    with hal.open(f"aoa:{DATA / 'walk.aoa'}") as dev:
        assert dev.skeleton is None and dev.caps().joint_count == 0
        dev.set_hierarchy(human23())
        assert dev.caps().joint_count == 23 and dev.markers == human23().names
        with pytest.raises(DeviceError, match="23 markers"):
            dev.set_hierarchy(Skeleton(human23().joints[:5]))


def test_unseen_markers_stream_as_null(runner, tmp_path):
    pos = np.arange(2 * 3 * 3, dtype=float).reshape(2, 3, 3)
    pos[1, 2] = np.nan
    path = tmp_path / "gap.aoa"
    aoa.write(MarkerTake(pos, 30.0), path)
    header, frames, _ = captured(runner, f"aoa:{path}")
    assert frames[1]["positions"][2] is None and frames[1]["positions"][0] == [9.0, 10.0, 11.0]


def test_a_bvh_device_has_a_fixed_hierarchy():
    with hal.open(f"bvh:{DATA / 'walk.bvh'}") as dev:
        assert dev.caps().units is None  # BVH does not say
        with pytest.raises(NotSupportedError):
            dev.set_hierarchy(dev.skeleton)


def test_a_broken_bvh_is_a_format_error_naming_file_and_line(tmp_path):
    text = (DATA / "walk.bvh").read_text().replace("CHANNELS 3", "CHANNELS 4", 1)
    path = tmp_path / "broken.bvh"
    path.write_text(text)
    res = main_cli("capture", "--device", f"bvh:{path}")
    assert res.returncode == 2 and str(path).encode() in res.stderr and b"Traceback" not in res.stderr


def test_info_of_the_sample_files(runner):
    import orjson

    s = orjson.loads(runner.invoke(cli, ["info", "--json", str(DATA / "walk.bvh")]).stdout_bytes)
    assert (s["format"], s["frames"], s["joints"], s["end_sites"], s["channels"]) == ("bvh", 180, 23, 5, 57)
    assert s["duration"] == 3.0 and s["rotation_orders"] == {"ZXY": 18} and s["bounding_box"] is None
    s = orjson.loads(runner.invoke(cli, ["info", "--json", str(DATA / "walk.aoa")]).stdout_bytes)
    assert (s["format"], s["kind"], s["frames"], s["markers"]) == ("aoa", "optical", 180, 23)
    lo, hi = s["bounding_box"]["min"], s["bounding_box"]["max"]
    assert hi[1] == pytest.approx(67.5, abs=1) and lo[1] < 1  # head top to the soles


def test_readme_pipeline(shell):
    res = shell("mocapctl capture --device bvh:data/walk.bvh | mocapctl info -")
    assert res.returncode == 0, res.stderr
    assert b"frames       180 at 60 Hz" in res.stdout
