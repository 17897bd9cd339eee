"""mocapctl retarget: world rotations moved between skeletons relative to declared rest poses."""

from __future__ import annotations

import json

import numpy as np
import pytest

import formats
from hal.kinematics import forward
from mocapctl.retarget import load_target, retarget_motion
from tests.support.cli import main_cli
from tests.support.paths import CORPUS, DATA, corpus_files
from tests.support.takes import declared_z_up

WALK = DATA / "walk.bvh"
CMU = CORPUS / "cmu_01_01_cgspeed_mb.bvh"
MIXAMO = CORPUS / "mixamo_mixamorig_freebvh.bvh"

# CMU (cgspeed BVH) joint -> Mixamo joint, for the tests that must not lean on scheme detection
CMU_TO_MIXAMO = {n: f"mixamorig:{n}" for n in (
    "Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg", "RightFoot",
    "RightToeBase", "Neck", "Head", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "RightShoulder",
    "RightArm", "RightForeArm", "RightHand")}
CMU_TO_MIXAMO.update({"LowerBack": "mixamorig:Spine", "Spine": "mixamorig:Spine1", "Spine1": "mixamorig:Spine2"})


def needs(*paths):
    for p in paths:
        if not p.is_file():
            pytest.skip(f"{p} not found (the real-world corpus)")


def map_file(tmp_path, mapping, name="map.json"):
    path = tmp_path / name
    path.write_text(json.dumps(mapping))
    return str(path)


def angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The angle (radians) of the rotation between rotation matrices ``a`` and ``b``."""
    cos = (np.trace(np.swapaxes(a, -1, -2) @ b, axis1=-2, axis2=-1) - 1) / 2
    sin = np.linalg.norm(np.swapaxes(a, -1, -2) @ b - b.swapaxes(-1, -2) @ a, axis=(-2, -1)) / (2 * np.sqrt(2))
    return np.arctan2(sin, np.clip(cos, -1, 1))


# --------------------------------------------------------------------------- onto itself

@pytest.mark.parametrize("path", [WALK] + corpus_files("*.bvh"), ids=lambda p: p.stem)
def test_a_skeleton_retargeted_onto_itself_reproduces_its_fk(path):
    motion = formats.open(path).read()
    out = retarget_motion(motion, load_target(path))
    assert out.skeleton == motion.skeleton
    assert np.abs(forward(out.skeleton, out.channels) - forward(motion.skeleton, motion.channels)).max() <= 1e-9


def test_the_stream_filter_in_small_batches_gives_the_whole_takes_result_continuously(tmp_path):
    out = tmp_path / "self.ndjson"
    r = main_cli("retarget", str(WALK), "--to", str(WALK), "--batch", "7", "-o", str(out))
    assert r.returncode == 0, r.stderr
    streamed = formats.open(out).read()
    motion = formats.open(WALK).read()
    whole = retarget_motion(motion, load_target(WALK))
    assert np.allclose(streamed.channels, whole.channels, atol=1e-9, rtol=0)
    # continuous: no joint angle jumps between frames (the batches are cut every 7 frames)
    assert np.abs(np.diff(streamed.channels, axis=0)).max() < 30


def test_retarget_reads_a_stream_and_writes_the_targets_header(tmp_path):
    stream = tmp_path / "in.ndjson"
    assert main_cli("capture", "--device", f"bvh:{WALK}", "-o", str(stream)).returncode == 0
    out = tmp_path / "out.ndjson"
    r = main_cli("retarget", str(stream), "--to", str(WALK), "-o", str(out))
    assert r.returncode == 0, r.stderr
    header = formats.open(out).read_header()
    assert header.skeleton == formats.read_hierarchy(WALK)
    assert header.frame_count == formats.open(WALK).read().frame_count


# --------------------------------------------------------------------------- CMU onto Mixamo

def feet_over_leg(skeleton, positions, prefix=""):
    """Per frame, the lowest foot or toe joint's height over the leg length (thigh + shin)."""
    feet = [skeleton.index(prefix + n) for n in ("LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase")]
    leg = sum(np.linalg.norm(skeleton.offsets[skeleton.index(prefix + n)]) for n in ("LeftLeg", "LeftFoot"))
    return positions[:, feet, 1].min(axis=1) / leg


def test_cmu_onto_mixamo_keeps_the_feet_on_the_ground_and_scales_the_root_path(tmp_path):
    needs(CMU, MIXAMO)
    source = formats.open(CMU).read()
    notes = []
    out = retarget_motion(source, load_target(MIXAMO), map_file(tmp_path, CMU_TO_MIXAMO),
                          source_pose="frame:0", notes=notes)
    ps = forward(source.skeleton, source.channels)
    pt = forward(out.skeleton, out.channels)
    diff = np.abs(feet_over_leg(source.skeleton, ps) - feet_over_leg(out.skeleton, pt, "mixamorig:"))
    assert np.median(diff) <= 0.02 and np.percentile(diff, 90) <= 0.04, (np.median(diff), np.percentile(diff, 90))
    # the root path, scaled by the ratio of hip heights (root above the lowest joint, each rest pose)
    def hip_height(skeleton, channels):
        p = forward(skeleton, channels[None])[0]
        return p[0, 1] - p[:, 1].min()

    ratio = hip_height(out.skeleton, np.zeros(out.skeleton.channel_count)) / hip_height(source.skeleton,
                                                                                     source.channels[0])
    ds, dt = ps[:, 0] - ps[0, 0], pt[:, 0] - pt[0, 0]
    assert np.linalg.norm(dt - ratio * ds, axis=1).max() <= 0.05 * np.linalg.norm(ratio * ds, axis=1).max()
    # the zero pose as the source's rest (legs 20 degrees apart, not its T-pose) lifts the feet
    zero = retarget_motion(source, load_target(MIXAMO), map_file(tmp_path, CMU_TO_MIXAMO))
    lifted = np.abs(feet_over_leg(source.skeleton, ps)
                    - feet_over_leg(zero.skeleton, forward(zero.skeleton, zero.channels), "mixamorig:"))
    assert np.median(lifted) > 0.05
    assert any("LHipJoint" in n for n in notes)


def test_a_round_trip_with_identical_rest_poses_gives_back_the_rotations(tmp_path):
    needs(CMU, MIXAMO)
    a = formats.open(CMU).read()
    there = map_file(tmp_path, CMU_TO_MIXAMO, "there.json")
    back = map_file(tmp_path, {v: k for k, v in CMU_TO_MIXAMO.items()}, "back.json")
    b = retarget_motion(a, load_target(MIXAMO), there, source_pose="frame:0", target_pose="zero")
    a2 = retarget_motion(b, load_target(CMU, need_frames=True), back, source_pose="zero", target_pose="frame:0")
    _, wa = forward(a.skeleton, a.channels, rotations=True)
    pa = forward(a.skeleton, a.channels)
    _, wa2 = forward(a2.skeleton, a2.channels, rotations=True)
    mapped = [a.skeleton.index(n) for n in CMU_TO_MIXAMO]
    assert angle(wa[:, mapped], wa2[:, mapped]).max() <= 1e-6
    # the joints whose parent is mapped too: their own channels' rotation comes back
    from hal.kinematics.reference import local_rotations

    la, la2 = local_rotations(a.skeleton, a.channels), local_rotations(a2.skeleton, a2.channels)
    inner = [j for j in mapped if a.skeleton.parents[j] in mapped]
    assert len(inner) >= 12
    assert angle(la[:, inner], la2[:, inner]).max() <= 1e-6
    assert np.abs(forward(a2.skeleton, a2.channels)[:, 0] - pa[:, 0]).max() <= 1e-9 * np.abs(pa).max()


# --------------------------------------------------------------------------- the parts

def test_unmapped_target_joints_keep_their_rest_rotation(tmp_path):
    motion = formats.open(WALK).read()
    skel = motion.skeleton
    mapping = {n: n for n in skel.names if "Left" not in n}
    out = retarget_motion(motion, load_target(WALK), map_file(tmp_path, mapping))
    cols = [k for k, n in enumerate(skel.channel_names) if n.startswith("Left")]
    assert cols and np.all(out.channels[:, cols] == 0)
    right = [k for k, n in enumerate(skel.channel_names) if n.startswith("Right")]
    assert np.abs(out.channels[:, right]).max() > 1


def test_world_rotation_transfer_follows_the_formula():
    """W_t = W_s · W_s,rest⁻¹ · W_t,rest, checked on random rest poses of the sample onto itself."""
    from mocapctl.retarget.transfer import Retargeter, Side

    motion = formats.open(WALK).read()
    skel = motion.skeleton
    rng = np.random.default_rng(3)
    rest_s = rng.uniform(-40, 40, skel.channel_count)
    rest_t = rng.uniform(-40, 40, skel.channel_count)
    rest_s[:3] = rest_t[:3] = 0
    pairs = [(j, j) for j in range(len(skel)) if skel.rotation_order(j)]
    rt = Retargeter(Side(skel, rest_s), Side(skel, rest_t), pairs)
    out = rt.apply(motion.channels)
    _, ws = forward(skel, motion.channels, rotations=True)
    _, wt = forward(skel, out, rotations=True)
    _, wsr = forward(skel, rest_s[None], rotations=True)
    _, wtr = forward(skel, rest_t[None], rotations=True)
    joints = [t for t, _ in pairs]
    want = ws[:, joints] @ np.swapaxes(wsr[:, joints], -1, -2) @ wtr[:, joints]
    assert angle(wt[:, joints], want).max() <= 1e-9


def test_a_z_up_source_is_turned_into_the_targets_axes(tmp_path):
    """The sample declared Z up (offsets, rotations and root path re-expressed) retargets to the
    same channels as the sample itself onto the Y-up sample."""
    motion = formats.open(WALK).read()
    zup = declared_z_up(motion)
    got = retarget_motion(zup, load_target(WALK))
    want = retarget_motion(motion, load_target(WALK))
    skel = motion.skeleton
    assert np.abs(forward(skel, got.channels) - forward(skel, want.channels)).max() <= 1e-9


# --------------------------------------------------------------------------- the command

def test_unmapped_source_joints_are_listed_once_on_stderr(tmp_path):
    motion = formats.open(WALK).read()
    mapping = {n: n for n in motion.skeleton.names if n not in ("Head", "Neck")}
    r = main_cli("retarget", str(WALK), "--to", str(WALK), "--map", map_file(tmp_path, mapping),
                 "-o", str(tmp_path / "o.ndjson"))
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.decode().splitlines() if "no target joint follows" in ln]
    assert len(lines) == 1 and "Head" in lines[0] and "Neck" in lines[0]


@pytest.mark.parametrize("args, words", [
    (["--source-pose", "apose"], "zero, tpose or frame:N"),
    (["--source-pose", "frame:1000"], "frame:1000"),
    (["--target-pose", "frame:0"], "frame:0"),  # onto a target with no frames
])
def test_bad_poses_are_usage_errors(tmp_path, args, words):
    target = WALK
    if args[0] == "--target-pose":  # a target with a hierarchy and no frames: a stream header only
        target = tmp_path / "header.ndjson"
        assert main_cli("trim", str(WALK), "--end", "0", "-o", str(target)).returncode == 0
    r = main_cli("retarget", str(WALK), "--to", str(target), *args, "-o", str(tmp_path / "o.ndjson"))
    assert r.returncode == 2, r.stderr
    assert words in r.stderr.decode()
    assert not (tmp_path / "o.ndjson").exists()


def test_markers_and_strangers_are_refused(tmp_path):
    r = main_cli("retarget", str(DATA / "walk.aoa"), "--to", str(WALK), "-o", str(tmp_path / "o.ndjson"))
    assert r.returncode == 2 and b"optical" in r.stderr
    other = tmp_path / "other.bvh"
    other.write_text(WALK.read_text().replace("Hips", "Pelvis").replace("Chest", "Torso")
                     .replace("Left", "L_").replace("Right", "R_").replace("Neck", "N").replace("Head", "H"))
    r = main_cli("retarget", str(WALK), "--to", str(other), "-o", str(tmp_path / "o.ndjson"))
    assert r.returncode == 2 and b"--map" in r.stderr
    r = main_cli("retarget", str(WALK), "--to", str(WALK), "--map", map_file(tmp_path, {"Nope": "Hips"}),
                 "-o", str(tmp_path / "o.ndjson"))
    assert r.returncode == 2 and b"Nope" in r.stderr
