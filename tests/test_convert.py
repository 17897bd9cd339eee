"""``mocapctl convert``: BVH, AOA and streams into each other.

BVH → AOA is forward kinematics (a marker per joint); AOA → BVH is inverse
kinematics against a hierarchy. The round trip BVH → AOA → BVH must put every
joint back where it was (rotations may differ by a bone's twist).
"""

from __future__ import annotations

import io
import os
from dataclasses import replace

import numpy as np
import pytest

import formats
from formats import aoa, bvh, stream
from formats.errors import FormatError
from formats.model import Joint, MarkerTake, Motion, Skeleton
from formats.stream import StreamReader
from hal import ik
from hal.kinematics.reference import forward
from mocapctl import convert as conv
from mocapctl.cli import cli
from mocapctl.convert.markers import joint_positions, read_marker_map
from mocapctl.convert.scaling import scale_motion
from mocapctl.convert.transform import fk_markers, transform

from tests.support.cli import main_cli
from tests.support.paths import ROOT, corpus_files

ROT = ("Zrotation", "Xrotation", "Yrotation")
ROOT_CH = ("Xposition", "Yposition", "Zposition") + ROT
Z = (0.0, 0.0, 0.0)


def walker(frames: int = 12, seed: int = 0) -> Motion:
    """A small CMU-like skeleton (zero-length hip joints, End Sites) with random angles."""
    s = Skeleton(tuple(Joint(*j) for j in [
        ("Hips", -1, Z, ROOT_CH),
        ("LHipJoint", 0, Z, ROT),
        ("LeftUpLeg", 1, (1.4, -1.8, 0.8), ROT),
        ("LeftLeg", 2, (2.4, -6.7, 0.0), ROT),
        ("LeftLeg_End", 3, (2.5, -7.0, 0.0), (), True),
        ("RHipJoint", 0, Z, ROT),
        ("RightUpLeg", 5, (-1.3, -1.8, 0.8), ROT),
        ("RightUpLeg_End", 6, (-2.5, -7.0, 0.0), (), True),
        ("Spine", 0, (0.0, 2.0, -0.2), ROT),
        ("Head", 8, (0.1, 4.0, 0.0), ROT),
        ("Head_End", 9, (0.0, 1.8, 0.0), (), True),
    ]))
    rng = np.random.default_rng(seed)
    ch = rng.uniform(-70, 70, size=(frames, s.channel_count))
    ch[:, :3] = rng.uniform(-20, 20, size=(frames, 3))
    return Motion(s, ch, 1 / 30)


def write_stream_file(path, obj) -> None:
    stream.write(obj, path, source="test")


def read_stream_file(path):
    return stream.read(path)


def max_error(motion_a: Motion, motion_b: Motion) -> float:
    """Largest joint distance between two motions' FK, as a fraction of the skeleton's height."""
    a = forward(motion_a.skeleton, motion_a.channels)
    b = forward(motion_b.skeleton, motion_b.channels)
    return float(np.abs(a - b).max()) / ik.rest_height(motion_a.skeleton)


# --------------------------------------------------------------------------- streams (no file format needed)

def test_a_mechanical_stream_becomes_an_optical_one_and_back(tmp_path):
    motion = walker()
    optical = tmp_path / "optical.ndjson"
    take = fk_markers(motion)
    write_stream_file(optical, take)
    header = stream.read_header(optical)
    assert header.kind == "optical" and header.skeleton == motion.skeleton
    data = read_stream_file(optical)
    np.testing.assert_allclose(data.positions, forward(motion.skeleton, motion.channels), atol=1e-9)
    back = transform(data, formats.open(optical), "motion", conv.Options())
    assert max_error(motion, back) < 1e-9


def test_streams_without_frames_convert_to_empty_files(tmp_path):
    from formats.stream import Header, StreamWriter

    with open(tmp_path / "empty.ndjson", "wb") as fp:
        StreamWriter(fp, Header(kind="optical", frame_rate=50.0, markers=["a", "b"])).end()
    conv.convert(tmp_path / "empty.ndjson", tmp_path / "empty.aoa")
    assert aoa.read(str(tmp_path / "empty.aoa")).positions.shape == (0, 2, 3)
    skel = walker().skeleton
    write_stream_file(tmp_path / "still.ndjson", Motion(skel, np.zeros((0, skel.channel_count)), 0.1))
    conv.convert(tmp_path / "still.ndjson", tmp_path / "still.bvh")
    assert bvh.read(str(tmp_path / "still.bvh")).frame_count == 0


def test_stream_to_stream_keeps_channels_bit_for_bit(tmp_path):
    motion = walker()
    write_stream_file(tmp_path / "a.ndjson", motion)
    conv.convert(tmp_path / "a.ndjson", tmp_path / "b.ndjson")
    np.testing.assert_array_equal(read_stream_file(tmp_path / "b.ndjson").channels, motion.channels)


def test_rotation_order_re_expresses_a_stream_without_moving_a_joint(tmp_path):
    motion = walker()
    write_stream_file(tmp_path / "a.ndjson", motion)
    conv.convert(tmp_path / "a.ndjson", tmp_path / "b.ndjson", conv.Options(rotation_order="XYZ"))
    out = read_stream_file(tmp_path / "b.ndjson")
    assert {out.skeleton.rotation_order(j) for j in range(len(out.skeleton))} == {"XYZ", ""}
    assert max_error(motion, out) < 1e-12


def test_scale_multiplies_offsets_and_position_channels_only(tmp_path):
    motion = walker()
    out = scale_motion(motion, 0.01)
    np.testing.assert_allclose(out.skeleton.offsets, motion.skeleton.offsets * 0.01)
    np.testing.assert_allclose(out.channels[:, :3], motion.channels[:, :3] * 0.01)
    np.testing.assert_array_equal(out.channels[:, 3:], motion.channels[:, 3:])
    np.testing.assert_allclose(forward(out.skeleton, out.channels),
                               forward(motion.skeleton, motion.channels) * 0.01, atol=1e-12)


def test_units_convert_from_declared_units_and_never_just_relabel(tmp_path):
    motion = walker()
    motion.units = "cm"
    write_stream_file(tmp_path / "cm.ndjson", motion)
    conv.convert(tmp_path / "cm.ndjson", tmp_path / "m.ndjson", conv.Options(units="m"))
    out = read_stream_file(tmp_path / "m.ndjson")
    assert out.units == "m"
    np.testing.assert_allclose(out.skeleton.offsets, motion.skeleton.offsets / 100)

    # An input that does not say its units is not silently labelled with new ones ...
    motion.units = None
    write_stream_file(tmp_path / "unknown.ndjson", motion)
    with pytest.raises(conv.ConvertError, match="does not declare its units.*--from-units"):
        conv.convert(tmp_path / "unknown.ndjson", tmp_path / "mm.ndjson", conv.Options(units="mm"))
    assert not (tmp_path / "mm.ndjson").exists()
    # ... the user says what they are (--from-units), or gives the factor (--scale).
    conv.convert(tmp_path / "unknown.ndjson", tmp_path / "mm.ndjson",
                 conv.Options(units="mm", from_units="in"))
    out = read_stream_file(tmp_path / "mm.ndjson")
    assert out.units == "mm"
    np.testing.assert_allclose(out.skeleton.offsets, motion.skeleton.offsets * 25.4)
    conv.convert(tmp_path / "unknown.ndjson", tmp_path / "labelled.ndjson", conv.Options(units="mm", scale=1.0))
    out = read_stream_file(tmp_path / "labelled.ndjson")
    assert out.units == "mm"
    np.testing.assert_array_equal(out.skeleton.offsets, motion.skeleton.offsets)


def test_cli_units_without_declared_input_units_is_a_usage_error(tmp_path):
    res = main_cli("convert", str(ROOT / "data" / "walk.bvh"), str(tmp_path / "w.trc"), "--units", "mm")
    assert res.returncode == 2
    assert b"does not declare its units" in res.stderr and len(res.stderr.splitlines()) == 1
    assert not (tmp_path / "w.trc").exists()


def test_markers_map_to_joints_by_index_by_name_or_by_a_map(tmp_path):
    motion = walker(frames=2)
    skel = motion.skeleton
    full = forward(skel, motion.channels)
    joints = [j for j in range(len(skel)) if not skel.joints[j].end_site]
    # all joints, unnamed: marker i is joint i
    np.testing.assert_array_equal(joint_positions(skel, MarkerTake(full, 30.0)), full)
    # joints only: End Sites get no marker
    pos = joint_positions(skel, MarkerTake(full[:, joints], 30.0))
    np.testing.assert_array_equal(pos[:, joints], full[:, joints])
    assert np.isnan(pos[:, skel.index("Head_End")]).all()
    # named, shuffled: by name
    order = joints[::-1]
    named = MarkerTake(full[:, order], 30.0, [skel.names[j] for j in order])
    np.testing.assert_array_equal(joint_positions(skel, named)[:, joints], full[:, joints])
    # a map file: index or name, comments
    (tmp_path / "map.txt").write_text("# marker joint\n0 Head\nSpine Hips  # by name\n")
    mapping = read_marker_map(str(tmp_path / "map.txt"))
    take = MarkerTake(full[:, [9, 8]], 30.0, ["head", "Spine"])
    pos = joint_positions(skel, take, mapping)
    np.testing.assert_array_equal(pos[:, skel.index("Head")], full[:, 9])
    np.testing.assert_array_equal(pos[:, skel.index("Hips")], full[:, 8])


def test_a_map_naming_an_unknown_joint_points_at_its_line(tmp_path):
    (tmp_path / "map.txt").write_text("0 Hips\n1 Elbow\n")
    mapping = read_marker_map(str(tmp_path / "map.txt"))
    with pytest.raises(FormatError, match=r"map.txt:2: the hierarchy has no joint named 'Elbow'"):
        joint_positions(walker().skeleton, MarkerTake(np.zeros((1, 2, 3)), 30.0), mapping,
                             str(tmp_path / "map.txt"))


def test_a_marker_count_that_fits_no_rule_asks_for_a_map():
    with pytest.raises(conv.ConvertError, match="give --map FILE"):
        joint_positions(walker().skeleton, MarkerTake(np.zeros((1, 3, 3)), 30.0), take_path="x.aoa")


def test_stream_input_with_holes_notes_the_filled_markers(tmp_path):
    motion = walker(frames=6)
    motion.channels[:] = motion.channels[0]  # holding still: the filled positions are exact
    take = fk_markers(motion)
    take.positions[2:4, 3] = np.nan
    write_stream_file(tmp_path / "holes.ndjson", take)
    opts = conv.convert(tmp_path / "holes.ndjson", tmp_path / "solved.ndjson", to_format="stream")
    assert opts.notes == []  # stream to stream: no IK, nothing filled
    opts = conv.Options()
    data = read_stream_file(tmp_path / "holes.ndjson")
    transform(data, formats.open(tmp_path / "holes.ndjson"), "motion", opts)
    assert opts.notes == ["filled 2 missing marker positions (1 gaps) by linear interpolation"]


def test_a_stream_carrying_channels_and_positions_gives_each_to_the_output_that_holds_it(tmp_path):
    """As after ``mocapctl fk``: markers take the positions the frames carry (not FK of the
    channels); motion and a stream take the channels, and convert never writes both."""
    motion = walker(frames=4)
    carried = forward(motion.skeleton, motion.channels) + 1.0  # not what FK of the channels gives
    write_stream_file(tmp_path / "both.ndjson", replace(motion, positions=carried))
    conv.convert(tmp_path / "both.ndjson", tmp_path / "all.aoa", conv.Options(precision=12))
    np.testing.assert_allclose(aoa.read(str(tmp_path / "all.aoa")).positions, carried, atol=1e-9)
    conv.convert(tmp_path / "both.ndjson", tmp_path / "joints.aoa", conv.Options(markers="joints", precision=12))
    joints = [j for j in range(len(motion.skeleton)) if not motion.skeleton.joints[j].end_site]
    np.testing.assert_allclose(aoa.read(str(tmp_path / "joints.aoa")).positions, carried[:, joints], atol=1e-9)
    conv.convert(tmp_path / "both.ndjson", tmp_path / "out.ndjson")
    with open(tmp_path / "out.ndjson", "rb") as fp:
        frames = list(StreamReader(fp, "out"))
    assert len(frames) == 4 and not any("positions" in f for f in frames)
    np.testing.assert_array_equal(read_stream_file(tmp_path / "out.ndjson").channels, motion.channels)


def test_header_fields_survive_fps_scale_and_ik(tmp_path):
    """up, forward, units and the skeleton the markers belong to are kept (the skeleton scaled)."""
    motion = walker()
    take = replace(fk_markers(motion), up="z", forward="x", units="cm")
    buf = io.BytesIO()
    stream.write(take, buf)
    res = main_cli("convert", "-", "-", "--fps", "15", "--scale", "2", input=buf.getvalue())
    assert res.returncode == 0, res.stderr
    reader = StreamReader(io.BytesIO(res.stdout), "out")
    h = reader.header
    assert (h.kind, h.up, h.forward, h.units, len(list(reader))) == ("optical", "z", "x", "cm", 6)
    np.testing.assert_allclose(h.skeleton.offsets, motion.skeleton.offsets * 2)
    write_stream_file(tmp_path / "walk.ndjson", motion)
    res = main_cli("convert", "-", "-", "--hierarchy", str(tmp_path / "walk.ndjson"), input=buf.getvalue())
    assert res.returncode == 0, res.stderr
    h = StreamReader(io.BytesIO(res.stdout), "out").header
    assert (h.kind, h.up, h.forward, h.units) == ("mechanical", "z", "x", "cm")


# --------------------------------------------------------------------------- CLI, streams only

def test_cli_output_exists_without_force_is_kept(runner, tmp_path):
    write_stream_file(tmp_path / "a.ndjson", walker())
    (tmp_path / "b.ndjson").write_bytes(b"keep me")
    res = runner.invoke(cli, ["convert", str(tmp_path / "a.ndjson"), str(tmp_path / "b.ndjson")])
    assert res.exit_code != 0
    assert (tmp_path / "b.ndjson").read_bytes() == b"keep me"
    res = runner.invoke(cli, ["convert", str(tmp_path / "a.ndjson"), str(tmp_path / "b.ndjson"), "--force"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "b.ndjson").read_bytes().startswith(b'{"type":"header"')


def test_cli_never_overwrites_its_input_even_with_force(tmp_path):
    write_stream_file(tmp_path / "a.ndjson", walker())
    before = (tmp_path / "a.ndjson").read_bytes()
    res = main_cli("convert", str(tmp_path / "a.ndjson"), str(tmp_path / "a.ndjson"), "--force")
    assert res.returncode == 1
    assert res.stderr.decode().strip() == f"mocapctl: error: {tmp_path / 'a.ndjson'}: refusing to overwrite an input file"
    assert (tmp_path / "a.ndjson").read_bytes() == before


def test_cli_unknown_extension_is_a_usage_error(tmp_path):
    write_stream_file(tmp_path / "a.ndjson", walker())
    res = main_cli("convert", str(tmp_path / "a.ndjson"), str(tmp_path / "out.xyz"))
    assert res.returncode == 2
    assert "cannot tell the format from the extension" in res.stderr.decode() and "--from/--to" in res.stderr.decode()
    assert not (tmp_path / "out.xyz").exists()


def test_cli_stdin_to_stdout_is_a_filter(run_cli):
    buf = io.BytesIO()
    stream.write(walker(), buf)
    res = run_cli("convert", "-", "-", "--rotation-order", "yzx", input=buf.getvalue())
    assert res.returncode == 0, res.stderr
    assert res.stderr == b""
    reader = StreamReader(io.BytesIO(res.stdout), "out")
    frames = list(reader)
    assert len(frames) == 12 and reader.header.skeleton.rotation_order(0) == "YZX"


def test_a_stream_keeps_its_source_through_stdin(shell, walk_bvh):
    """The output header names where the take came from: the file, or the source the input
    stream's header gave (``stdin`` when it gave none)."""
    res = shell(f"mocapctl convert {walk_bvh} - | mocapctl convert - - --rotation-order xyz")
    assert res.returncode == 0, res.stderr
    assert StreamReader(io.BytesIO(res.stdout), "out").header.source == f"bvh:{walk_bvh}"
    buf = io.BytesIO()
    stream.write(walker(), buf, source="")
    res = main_cli("convert", "-", "-", input=buf.getvalue())
    assert res.returncode == 0, res.stderr
    assert StreamReader(io.BytesIO(res.stdout), "out").header.source == "stdin"


def test_cli_precision_for_a_stream_is_refused_before_the_input_is_read(tmp_path):
    res = main_cli("convert", "-", str(tmp_path / "out.ndjson"), "--precision", "3", input=b"not a stream\n")
    assert res.returncode == 2 and b"written exactly" in res.stderr
    assert list(tmp_path.iterdir()) == []


def test_cli_partial_with_a_stream_cut_inside_its_header_writes_nothing(tmp_path):
    buf = io.BytesIO()
    stream.write(walker(), buf)
    res = main_cli("convert", "--partial", "-", str(tmp_path / "out.bvh"), input=buf.getvalue()[:50])
    assert res.returncode == 1
    assert res.stderr.decode().startswith("mocapctl: error: <stdin>:1: stream truncated after 0 frames")
    assert list(tmp_path.iterdir()) == []


def test_cli_help_lists_convert_and_the_command_module_imports_no_numpy():
    res = main_cli("--help")
    assert b"convert" in res.stdout
    import subprocess
    import sys

    code = "import sys, mocapctl.commands.convert; print('numpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True,
                         cwd=os.path.dirname(os.path.dirname(__file__)))
    assert out.stdout.strip() == b"False"


# --------------------------------------------------------------------------- BVH and AOA files



@pytest.fixture
def walk_bvh(tmp_path):
    path = tmp_path / "walk.bvh"
    bvh.write(walker(), str(path), precision=None)
    return path


def roundtrip(motion_path, tmp_path, every: int = 1) -> float:
    """BVH → AOA → BVH (the original as hierarchy), error as a fraction of the height."""
    original = bvh.read(str(motion_path))
    if every > 1:
        original = Motion(original.skeleton, original.channels[::every], original.frame_time)
        motion_path = tmp_path / "subset.bvh"
        bvh.write(original, str(motion_path), precision=None)
    conv.convert(motion_path, tmp_path / "m.aoa", conv.Options(precision=12))
    opts = conv.convert(tmp_path / "m.aoa", tmp_path / "back.bvh",
                        conv.Options(hierarchy=str(motion_path), precision=12))
    back = bvh.read(str(tmp_path / "back.bvh"))
    assert back.frame_count == original.frame_count
    assert not any(n.startswith("filled") for n in opts.notes)
    return max_error(original, back)


def test_bvh_to_aoa_writes_every_joint_and_end_site_in_hierarchy_order(walk_bvh, tmp_path):
    conv.convert(walk_bvh, tmp_path / "walk.aoa", conv.Options(precision=12))
    take = aoa.read(str(tmp_path / "walk.aoa"))
    motion = bvh.read(str(walk_bvh))
    assert take.positions.shape == (12, 11, 3) and take.frame_rate == pytest.approx(30.0)
    np.testing.assert_allclose(take.positions, forward(motion.skeleton, motion.channels), atol=1e-9)
    conv.convert(walk_bvh, tmp_path / "joints.aoa", conv.Options(markers="joints"))
    assert aoa.read(str(tmp_path / "joints.aoa")).marker_count == 8


def test_round_trip_of_a_synthetic_skeleton(walk_bvh, tmp_path):
    assert roundtrip(walk_bvh, tmp_path) < 1e-6


@pytest.mark.parametrize("path", corpus_files("*.bvh"), ids=lambda p: p.name)
def test_round_trip_of_every_corpus_bvh(corpus, path, tmp_path):
    every = max(1, bvh.read(str(path)).frame_count // 60)  # about 60 frames of each file
    assert roundtrip(path, tmp_path, every) < 1e-6


def test_aoa_with_joint_markers_only_solves_against_the_full_hierarchy(walk_bvh, tmp_path):
    conv.convert(walk_bvh, tmp_path / "joints.aoa", conv.Options(markers="joints", precision=12))
    conv.convert(tmp_path / "joints.aoa", tmp_path / "back.bvh", conv.Options(hierarchy=str(walk_bvh)))
    original, back = bvh.read(str(walk_bvh)), bvh.read(str(tmp_path / "back.bvh"))
    joints = [j for j in range(len(original.skeleton)) if not original.skeleton.joints[j].end_site]
    a = forward(original.skeleton, original.channels)[:, joints]
    b = forward(back.skeleton, back.channels)[:, joints]
    assert np.abs(a - b).max() < 1e-5


def test_hierarchy_is_any_file_or_stream_with_a_skeleton(walk_bvh, tmp_path):
    conv.convert(walk_bvh, tmp_path / "walk.aoa", conv.Options(precision=12))
    conv.convert(walk_bvh, tmp_path / "walk.ndjson")
    conv.convert(tmp_path / "walk.aoa", tmp_path / "back.bvh", conv.Options(hierarchy=str(tmp_path / "walk.ndjson")))
    assert max_error(bvh.read(str(walk_bvh)), bvh.read(str(tmp_path / "back.bvh"))) < 1e-6
    res = main_cli("convert", str(tmp_path / "walk.aoa"), str(tmp_path / "no.bvh"),
                  "--hierarchy", str(tmp_path / "walk.aoa"))
    assert res.returncode == 2
    lines = res.stderr.decode().splitlines()
    assert len(lines) == 1 and "a hierarchy must have a skeleton" in lines[0] and str(tmp_path / "walk.aoa") in lines[0]
    assert not (tmp_path / "no.bvh").exists()


def test_cli_aoa_without_hierarchy_says_what_is_missing(walk_bvh, tmp_path):
    conv.convert(walk_bvh, tmp_path / "walk.aoa")
    res = main_cli("convert", str(tmp_path / "walk.aoa"), str(tmp_path / "walk2.bvh"))
    assert res.returncode == 2
    lines = res.stderr.decode().splitlines()
    assert len(lines) == 1 and "--hierarchy" in lines[0] and str(tmp_path / "walk.aoa") in lines[0]
    assert not (tmp_path / "walk2.bvh").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".mocapctl-")] == []


def test_cli_notes_on_stderr_one_line_each(runner, walk_bvh, tmp_path):
    motion = bvh.read(str(walk_bvh))
    take = fk_markers(motion)
    take.positions[3:5, 2] = np.nan  # a gap
    take.positions[:, 3] *= 1.1  # LeftLeg off its bone length
    aoa.write(take, str(tmp_path / "holes.aoa"), precision=9)
    res = runner.invoke(cli, ["convert", str(tmp_path / "holes.aoa"), str(tmp_path / "out.bvh"),
                              "--hierarchy", str(walk_bvh)])
    assert res.exit_code == 0, res.output
    notes = res.stderr.splitlines()
    assert notes[0] == "mocapctl convert: filled 2 missing marker positions (1 gaps) by linear interpolation"
    assert notes[1].startswith("mocapctl convert: bone lengths differ from the hierarchy: max ")
    assert len(notes) == 3 and "from their joints after IK" in notes[2]


def test_cli_rotation_order_and_scale_bvh_to_bvh(runner, walk_bvh, tmp_path):
    res = runner.invoke(cli, ["convert", str(walk_bvh), str(tmp_path / "zyx.bvh"), "--rotation-order", "ZYX",
                              "--scale", "0.5", "--precision", "10"])
    assert res.exit_code == 0, res.output
    a, b = bvh.read(str(walk_bvh)), bvh.read(str(tmp_path / "zyx.bvh"))
    assert b.skeleton.rotation_order(1) == "ZYX"
    np.testing.assert_allclose(forward(b.skeleton, b.channels), forward(a.skeleton, a.channels) * 0.5,
                               atol=1e-7)


def test_cli_position_channels_add_is_used_by_fk_and_ik_alike(runner, tmp_path):
    """The paper's Fig. 8 semantics: the root's position channels are added to its OFFSET."""
    s = Skeleton((Joint("root", -1, (5.0, 0.0, 0.0), ROOT_CH), Joint("a", 0, (0.0, 2.0, 0.0), ROT),
                  Joint("a_End", 1, (1.0, 0.0, 0.0), (), True)))
    ch = np.array([[1.0, 2.0, 3.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0]])
    bvh.write(Motion(s, ch, 0.1), str(tmp_path / "add.bvh"), precision=None)
    args = ["--position-channels", "add", "--precision", "12"]
    res = runner.invoke(cli, ["convert", str(tmp_path / "add.bvh"), str(tmp_path / "add.aoa"), *args])
    assert res.exit_code == 0, res.output
    np.testing.assert_allclose(aoa.read(str(tmp_path / "add.aoa")).positions[0, 0], [6.0, 2.0, 3.0])
    res = runner.invoke(cli, ["convert", str(tmp_path / "add.aoa"), str(tmp_path / "back.bvh"),
                              "--hierarchy", str(tmp_path / "add.bvh"), *args])
    assert res.exit_code == 0, res.output
    back = bvh.read(str(tmp_path / "back.bvh"))
    np.testing.assert_allclose(back.channels[0, :3], [1.0, 2.0, 3.0], atol=1e-9)
    np.testing.assert_allclose(forward(back.skeleton, back.channels, "add"), forward(s, ch, "add"), atol=1e-9)


def test_cli_fps_resamples_joint_angles_before_fk(runner, walk_bvh, tmp_path):
    """30 -> 15 Hz keeps every other frame exactly; the markers are FK of those frames."""
    res = runner.invoke(cli, ["convert", str(walk_bvh), str(tmp_path / "half.aoa"), "--fps", "15",
                              "--precision", "12"])
    assert res.exit_code == 0, res.output
    take = aoa.read(str(tmp_path / "half.aoa"))
    motion = bvh.read(str(walk_bvh))
    assert take.frame_rate == pytest.approx(15.0) and take.frame_count == 6
    np.testing.assert_allclose(take.positions, forward(motion.skeleton, motion.channels[::2]), atol=1e-9)


def test_cli_fps_upsamples_bvh_through_the_input_frames(runner, walk_bvh, tmp_path):
    res = runner.invoke(cli, ["convert", str(walk_bvh), str(tmp_path / "double.bvh"), "--fps", "60",
                              "--precision", "12"])
    assert res.exit_code == 0, res.output
    a, b = bvh.read(str(walk_bvh)), bvh.read(str(tmp_path / "double.bvh"))
    assert b.frame_count == 2 * a.frame_count - 1 and b.frame_time == pytest.approx(1 / 60)
    assert max_error(a, Motion(b.skeleton, b.channels[::2], a.frame_time)) < 1e-9


def test_cli_precision_is_refused_for_streams(walk_bvh):
    res = main_cli("convert", str(walk_bvh), "-", "--precision", "3")
    assert res.returncode == 2 and b"written exactly" in res.stderr


def test_a_failing_writer_leaves_no_file(runner, walk_bvh, tmp_path, monkeypatch):
    """A writer that dies half way (a full disk, Ctrl-C): neither the output nor a temporary stays."""

    def broken(self, take):
        self.fp.write(b"1 2")
        raise OSError(28, "No space left on device", self.name)

    monkeypatch.setattr(aoa.Writer, "write", broken)
    res = runner.invoke(cli, ["convert", str(walk_bvh), str(tmp_path / "walk.aoa")])
    assert res.exit_code != 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.bvh"]

    def interrupted(self, take):
        self.fp.write(b"1 2")
        raise KeyboardInterrupt

    monkeypatch.setattr(aoa.Writer, "write", interrupted)
    with pytest.raises(KeyboardInterrupt):
        conv.convert(walk_bvh, tmp_path / "walk.aoa")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.bvh"]


def test_pipeline_aoa_with_hierarchy_to_stream_to_bvh(shell, walk_bvh, tmp_path):
    """Markers with --hierarchy to a stream: solved there, so the stream is mechanical."""
    conv.convert(walk_bvh, tmp_path / "walk.aoa", conv.Options(precision=12))
    res = shell(f"mocapctl convert {tmp_path}/walk.aoa - --hierarchy {walk_bvh} "
                f"| mocapctl convert - {tmp_path}/back.bvh --precision 12")
    assert res.returncode == 0, res.stderr
    assert res.stderr == b""
    assert max_error(bvh.read(str(walk_bvh)), bvh.read(str(tmp_path / "back.bvh"))) < 1e-6


def test_pipeline_capture_to_aoa(shell, walk_bvh, tmp_path):
    """The README's example: a mechanical device's stream straight into an AOA file."""
    res = shell(f"mocapctl capture --device bvh:{walk_bvh} | mocapctl convert - {tmp_path}/walk.aoa --precision 9")
    assert res.returncode == 0, res.stderr
    assert res.stderr == b""
    motion = bvh.read(str(walk_bvh))
    take = aoa.read(str(tmp_path / "walk.aoa"))
    np.testing.assert_allclose(take.positions, forward(motion.skeleton, motion.channels), atol=1e-8)


def test_pipeline_optical_device_with_hierarchy_to_bvh(shell, walk_bvh, tmp_path):
    """An optical stream whose header carries the skeleton needs no --hierarchy."""
    aoa.write(fk_markers(bvh.read(str(walk_bvh))), str(tmp_path / "walk.aoa"), precision=12)
    res = shell(f"mocapctl capture --device 'aoa:{tmp_path}/walk.aoa?hierarchy={walk_bvh}' "
                f"| mocapctl convert - {tmp_path}/out.bvh --precision 12")
    assert res.returncode == 0, res.stderr
    assert max_error(bvh.read(str(walk_bvh)), bvh.read(str(tmp_path / "out.bvh"))) < 1e-6
