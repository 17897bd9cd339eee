"""mocapctl retarget: world rotations moved between skeletons relative to declared rest poses."""

from __future__ import annotations

import json

import numpy as np
import pytest

import formats
from hal.kinematics import forward
from mocapctl.filters.driver import FilterError
from mocapctl.retarget import load_target, retarget_motion
from tests.support.cli import main_cli, one_line
from tests.support.paths import CORPUS, DATA, corpus_files
from tests.support.takes import declared_z_up

WALK = DATA / "walk.bvh"
CMU = CORPUS / "cmu_01_01_cgspeed_mb.bvh"
MIXAMO = CORPUS / "mixamo_mixamorig_freebvh.bvh"
MIXAMO_BLENDER = CORPUS / "mixamo_blender_keyframes_ft1.bvh"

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


@pytest.mark.parametrize("target, prefix, pose, bone_map", [
    (MIXAMO, "mixamorig:", "frame:0", "json"),  # the map given
    (MIXAMO, "mixamorig:", "frame:0", None),  # found through the humanoid
    (MIXAMO, "mixamorig:", "tpose", None),  # the CMU rest computed, not taken from a frame
    (MIXAMO_BLENDER, "", "frame:0", None),  # the same names as CMU's, other bones: humanoid, not names
], ids=["freebvh-json", "freebvh-auto", "freebvh-tpose", "blender-auto"])
def test_cmu_onto_mixamo_keeps_the_feet_on_the_ground_and_scales_the_root_path(tmp_path, target, prefix, pose,
                                                                               bone_map):
    needs(CMU, target)
    source = formats.open(CMU).read()
    notes = []
    if bone_map == "json":
        bone_map = map_file(tmp_path, CMU_TO_MIXAMO)
    out = retarget_motion(source, load_target(target), bone_map, source_pose=pose, notes=notes)
    ps = forward(source.skeleton, source.channels)
    pt = forward(out.skeleton, out.channels)
    diff = np.abs(feet_over_leg(source.skeleton, ps) - feet_over_leg(out.skeleton, pt, prefix))
    assert np.median(diff) <= 0.02 and np.percentile(diff, 90) <= 0.04, (np.median(diff), np.percentile(diff, 90))
    # the root path, scaled by the ratio of hip heights (root above the lowest joint, each rest pose)
    def hip_height(skeleton, channels):
        p = forward(skeleton, channels[None])[0]
        return p[0, 1] - p[:, 1].min()

    from mocapctl.retarget.maps import humanoid_bones
    from mocapctl.retarget.poses import tpose_channels

    rest = (source.channels[0] if pose == "frame:0" else
            tpose_channels(source.skeleton, humanoid_bones(source.skeleton, "cmu-bvh"), np.eye(3)))
    ratio = hip_height(out.skeleton, np.zeros(out.skeleton.channel_count)) / hip_height(source.skeleton, rest)
    ds, dt = ps[:, 0] - ps[0, 0], pt[:, 0] - pt[0, 0]
    assert np.linalg.norm(dt - ratio * ds, axis=1).max() <= 0.05 * np.linalg.norm(ratio * ds, axis=1).max()
    # the zero pose as the source's rest (legs 20 degrees apart, not its T-pose) lifts the feet
    zero = retarget_motion(source, load_target(target), bone_map)
    lifted = np.abs(feet_over_leg(source.skeleton, ps)
                    - feet_over_leg(zero.skeleton, forward(zero.skeleton, zero.channels), prefix))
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
    text = WALK.read_text()
    for i, name in enumerate(sorted(formats.read_hierarchy(WALK).names, key=len, reverse=True)):
        text = text.replace(name, f"bone{i}")  # names no scheme knows
    other.write_text(text)
    r = main_cli("retarget", str(WALK), "--to", str(other), "-o", str(tmp_path / "o.ndjson"))
    assert r.returncode == 2 and b"--map" in r.stderr
    r = main_cli("retarget", str(WALK), "--to", str(WALK), "--map", map_file(tmp_path, {"Nope": "Hips"}),
                 "-o", str(tmp_path / "o.ndjson"))
    assert r.returncode == 2 and b"Nope" in r.stderr
    r = main_cli("retarget", str(WALK), "--to", str(WALK), "--map", "nosuch:mixamo", "-o", str(tmp_path / "o.ndjson"))
    assert r.returncode == 2 and b"unknown naming scheme 'nosuch'" in r.stderr


# --------------------------------------------------------------------------- humanoid bone maps

# the sample's joints (Biovision names) as other naming schemes spell the same bones
SCHEMES = {
    "mixamo": {"Hips": "mixamorig:Hips", "LeftHip": "mixamorig:LeftUpLeg", "LeftKnee": "mixamorig:LeftLeg",
               "LeftAnkle": "mixamorig:LeftFoot", "Chest": "mixamorig:Spine",
               "LeftCollar": "mixamorig:LeftShoulder", "LeftShoulder": "mixamorig:LeftArm",
               "LeftElbow": "mixamorig:LeftForeArm", "LeftWrist": "mixamorig:LeftHand",
               "Neck": "mixamorig:Neck", "Head": "mixamorig:Head"},
    "rigify": {"Hips": "DEF-spine", "LeftHip": "DEF-thigh.L", "LeftKnee": "DEF-shin.L", "LeftAnkle": "DEF-foot.L",
               "Chest": "DEF-spine.001", "LeftCollar": "DEF-shoulder.L", "LeftShoulder": "DEF-upper_arm.L",
               "LeftElbow": "DEF-forearm.L", "LeftWrist": "DEF-hand.L", "Neck": "DEF-spine.004",
               "Head": "DEF-spine.006"},
    "smpl": {"Hips": "pelvis", "LeftHip": "left_hip", "LeftKnee": "left_knee", "LeftAnkle": "left_ankle",
             "Chest": "spine1", "LeftCollar": "left_collar", "LeftShoulder": "left_shoulder",
             "LeftElbow": "left_elbow", "LeftWrist": "left_wrist", "Neck": "neck", "Head": "head"},
    "daz": {"Hips": "hip", "LeftHip": "lThighBend", "LeftKnee": "lShin", "LeftAnkle": "lFoot",
            "Chest": "abdomenLower", "LeftCollar": "lCollar", "LeftShoulder": "lShldrBend",
            "LeftElbow": "lForearmBend", "LeftWrist": "lHand", "Neck": "neckLower", "Head": "head"},
    "unity": {"Hips": "Hips", "LeftHip": "LeftUpperLeg", "LeftKnee": "LeftLowerLeg", "LeftAnkle": "LeftFoot",
              "Chest": "Spine", "LeftCollar": "LeftShoulder", "LeftShoulder": "LeftUpperArm",
              "LeftElbow": "LeftLowerArm", "LeftWrist": "LeftHand", "Neck": "Neck", "Head": "Head"},
}


def renamed(skeleton, names: dict[str, str]):
    """``skeleton`` with the Left joints' names from ``names`` and the Right ones mirrored
    (``L``/``left``/``l`` → ``R``/``right``/``r``); End Sites renamed after their joint."""
    import dataclasses

    def right(name: str) -> str:
        for a, b in (("Left", "Right"), (".L", ".R"), ("left_", "right_")):
            if a in name:
                return name.replace(a, b)
        return "r" + name[1:] if name[0] == "l" and name[1].isupper() else name

    full = dict(names)
    full.update({k.replace("Left", "Right"): right(v) for k, v in names.items() if k.startswith("Left")})
    joints = []
    for j in skeleton.joints:
        name = full[j.name[:-4]] + "_End" if j.end_site else full[j.name]
        joints.append(dataclasses.replace(j, name=name))
    return formats.model.Skeleton(tuple(joints))


@pytest.mark.parametrize("scheme", list(SCHEMES))
def test_the_sample_onto_its_copy_in_another_naming_scheme_is_found_and_exact(tmp_path, scheme):
    """Each scheme's names are detected and mapped through the humanoid: every joint paired, so the
    copy moves exactly as the sample does."""
    from hal import humanoid
    from mocapctl.retarget import Target

    motion = formats.open(WALK).read()
    copy = renamed(motion.skeleton, SCHEMES[scheme])
    assert humanoid.detect_scheme([j.name for j in copy.joints if not j.end_site]) == scheme
    notes = []
    out = retarget_motion(motion, Target(copy, "copy"), notes=notes)
    assert notes == []  # no source joint left over
    assert np.abs(forward(copy, out.channels) - forward(motion.skeleton, motion.channels)).max() <= 1e-9


def test_cmu_onto_mixamo_is_mapped_by_the_humanoid_without_a_map(tmp_path):
    needs(CMU, MIXAMO)
    from mocapctl.retarget.maps import resolve

    source, target = formats.read_hierarchy(CMU), formats.read_hierarchy(MIXAMO)
    auto = resolve(source, target)
    explicit = resolve(source, target, map_file(tmp_path, CMU_TO_MIXAMO))
    assert auto.pairs == explicit.pairs and auto.how.startswith("humanoid (cmu-bvh -> mixamo)")
    assert resolve(source, target, "cmu-bvh:mixamo").pairs == auto.pairs
    r = main_cli("retarget", str(CMU), "--to", str(MIXAMO), "--source-pose", "frame:0", "-o", str(tmp_path / "o.ndjson"))
    assert r.returncode == 0, r.stderr
    (line,) = [ln for ln in r.stderr.decode().splitlines() if "no target joint follows" in ln]
    assert "LHipJoint" in line and "Neck1" in line


def test_names_two_schemes_read_differently_are_refused_as_ambiguous():
    """Mixamo reads Hips, Spine, LeftShoulder (the collar bone); Biovision reads Hips, LeftCollar,
    LeftShoulder (the upper arm): two core bones and three names each."""
    from mocapctl.retarget.maps import detect

    rot = ("Zrotation", "Xrotation", "Yrotation")
    skel = formats.model.Skeleton((formats.model.Joint("Hips", -1, (0, 0, 0), rot),
                                   formats.model.Joint("Spine", 0, (0, 1, 0), rot),
                                   formats.model.Joint("LeftCollar", 1, (1, 0, 0), rot),
                                   formats.model.Joint("LeftShoulder", 2, (1, 0, 0), rot)))
    with pytest.raises(FilterError, match="equally well"):
        detect(skel, "source")


def test_tpose_turns_the_arms_out_and_the_legs_down():
    needs(CMU)
    from mocapctl.retarget.maps import humanoid_bones
    from mocapctl.retarget.poses import tpose_channels

    skel = formats.read_hierarchy(CMU)
    channels = tpose_channels(skel, humanoid_bones(skel, "cmu-bvh"), np.eye(3))
    p = forward(skel, channels[None])[0]

    def direction(a, b):
        v = p[skel.index(b)] - p[skel.index(a)]
        return v / np.linalg.norm(v)

    for a, b, want in (("LeftArm", "LeftForeArm", (1, 0, 0)), ("LeftForeArm", "LeftHand", (1, 0, 0)),
                       ("RightArm", "RightForeArm", (-1, 0, 0)), ("LeftUpLeg", "LeftLeg", (0, -1, 0)),
                       ("RightLeg", "RightFoot", (0, -1, 0))):
        assert np.allclose(direction(a, b), want, atol=1e-9), (a, b)
    # the zero pose's legs are 20 degrees out: the T-pose is not it
    zero = forward(skel, np.zeros((1, skel.channel_count)))[0]
    assert np.abs(zero - p).max() > 1


# --------------------------------------------------------------------------- core bones

# the core bones of a CMU (cgspeed BVH, Xia) skeleton and the joints of the Daz-friendly CMU that are the same bones
CMU_CORE_IN_DAZ = {"Hips": "hip", "LowerBack": "abdomen", "LeftUpLeg": "lThigh", "LeftLeg": "lShin",
                   "RightUpLeg": "rThigh", "RightLeg": "rShin", "LeftArm": "lShldr", "LeftForeArm": "lForeArm",
                   "RightArm": "rShldr", "RightForeArm": "rForeArm"}


def cmu_pair(tmp_path):
    """A CMU take in Daz-friendly names (its fingers too) and a CMU skeleton in cgspeed's BVH names."""
    from tests.support.takes import cmu_like_bvh, daz_friendly_bvh

    source, target = tmp_path / "cmu_daz.bvh", tmp_path / "xia_cmu.bvh"
    source.write_bytes(daz_friendly_bvh(frames=60, seed=8))
    target.write_bytes(cmu_like_bvh(frames=2))
    return source, target


def test_a_cmu_take_in_daz_names_moves_every_core_bone_of_a_cmu_skeleton(tmp_path):
    """The Genesis table knows more of the Daz-friendly names (the fingers) but none of its arms:
    detected by the core bones, every core joint of the target turns as its source joint does
    (zero rest poses on both sides: W_t = W_s · W_s,rest⁻¹ · W_t,rest)."""
    source, target = cmu_pair(tmp_path)
    out = tmp_path / "out.ndjson"
    r = main_cli("retarget", str(source), "--to", str(target), "-o", str(out))
    assert r.returncode == 0, r.stderr
    src, got = formats.open(source).read(), formats.open(out).read()
    _, ws = forward(src.skeleton, src.channels, rotations=True)
    _, wt = forward(got.skeleton, got.channels, rotations=True)
    _, wsr = forward(src.skeleton, np.zeros((1, src.skeleton.channel_count)), rotations=True)
    _, wtr = forward(got.skeleton, np.zeros((1, got.skeleton.channel_count)), rotations=True)
    t = [got.skeleton.index(n) for n in CMU_CORE_IN_DAZ]
    s = [src.skeleton.index(n) for n in CMU_CORE_IN_DAZ.values()]
    want = ws[:, s] @ np.swapaxes(wsr[:, s], -1, -2) @ wtr[:, t]
    assert angle(wt[:, t], want).max() <= 1e-6  # the stream's decimals, through numpy's matrices
    assert angle(wt[:, t], wtr[:, t]).max(axis=0).min() > 0.1  # every core joint moves away from its rest


def test_a_bone_map_that_leaves_a_core_bone_of_the_target_behind_is_refused(tmp_path):
    source, target = cmu_pair(tmp_path)
    out = tmp_path / "out.ndjson"
    # the Genesis reading of the Daz-friendly names: hips, shins, feet, hands; no arms, thighs or spine
    r = main_cli("retarget", str(source), "--to", str(target), "--map", "daz:cmu-bvh", "-o", str(out))
    assert r.returncode == 2, r.stderr
    line = one_line(r)
    assert "--map SOURCE:TARGET" in line and "--map map.json" in line
    for bone in ("LeftUpperArm (LeftArm)", "RightLowerArm (RightForeArm)", "LeftUpperLeg (LeftUpLeg)",
                 "Spine (LowerBack)"):
        assert bone in line, line
    assert "LeftLowerLeg" not in line and "Hips" not in line  # those are followed
    assert not out.exists()
    # detected: a source without upper arms (renamed to names no scheme knows)
    armless = tmp_path / "armless.bvh"
    armless.write_text(target.read_text().replace("JOINT LeftArm", "JOINT LeftWing")
                       .replace("JOINT RightArm", "JOINT RightWing"))
    r = main_cli("retarget", str(armless), "--to", str(target), "-o", str(out))
    assert r.returncode == 2, r.stderr
    line = one_line(r)
    assert "LeftUpperArm (LeftArm), RightUpperArm (RightArm)" in line and "--map" in line, line
    assert not out.exists()


def test_a_map_file_may_leave_core_bones_at_their_rest_and_says_which(tmp_path):
    mapping = {n: n for n in formats.read_hierarchy(WALK).names if "Left" not in n}
    r = main_cli("retarget", str(WALK), "--to", str(WALK), "--map", map_file(tmp_path, mapping),
                 "-o", str(tmp_path / "o.ndjson"))
    assert r.returncode == 0, r.stderr
    (line,) = [ln for ln in r.stderr.decode().splitlines() if "core bones" in ln]
    assert ("LeftUpperLeg (LeftHip), LeftLowerLeg (LeftKnee), LeftUpperArm (LeftShoulder), "
            "LeftLowerArm (LeftElbow)") in line, line
    assert "Right" not in line
