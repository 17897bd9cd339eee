"""Forward kinematics: the numba kernels, the numpy reference and an independent
scipy-based check agree, and the paper's and the corpus's skeletons come out right.

Convention (docs/kinematics.md): a joint's world transform is its parent's
times ``T(t) · R`` where ``R`` composes the rotation channels in CHANNELS
order (intrinsic, degrees) and ``t`` is the OFFSET with each position
channel replacing (``"replace"``) or added to (``"add"``) that axis.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.spatial.transform import Rotation

import formats.jit
from formats.model import Joint, Skeleton
from hal import KinematicsError
from hal.kinematics import BLOCK, forward, prepare, reference, run_kernels
from tests.support.paths import ROOT

POS = ("Xposition", "Yposition", "Zposition")
ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")


# --------------------------------------------------------------------------- helpers

def scipy_forward(skeleton: Skeleton, channels: np.ndarray, mode: str = "replace"):
    """World positions and rotations with 4x4 matrices and scipy's intrinsic Euler angles.

    Written independently of hal.kinematics: local ``T(t) · R`` per joint, the
    parent's world matrix times it.
    """
    frames, n = channels.shape[0], len(skeleton)
    world = np.zeros((frames, n, 4, 4))
    for j, joint in enumerate(skeleton.joints):
        start = int(skeleton.channel_starts[j])
        local = np.tile(np.eye(4), (frames, 1, 1))
        local[:, :3, 3] = joint.offset
        order, angles = "", []
        for k, name in enumerate(joint.channels):
            col = channels[:, start + k]
            if name.endswith("position"):
                axis = "XYZ".index(name[0])
                local[:, axis, 3] = col if mode == "replace" else local[:, axis, 3] + col
            else:
                order += name[0]
                angles.append(col)
        if order:  # upper case = intrinsic, in the order the CHANNELS line lists them
            local[:, :3, :3] = Rotation.from_euler(order, np.stack(angles, axis=-1),
                                                   degrees=True).as_matrix()
        world[:, j] = local if joint.parent < 0 else world[:, joint.parent] @ local
    return world[:, :, :3, 3], world[:, :, :3, :3]


def assert_close(actual, expected):
    """float64 agreement to 1e-9 relative to the data's scale."""
    scale = max(1.0, float(np.max(np.abs(expected))) if np.size(expected) else 1.0)
    np.testing.assert_allclose(actual, expected, rtol=1e-9, atol=1e-9 * scale)


@pytest.fixture(scope="module")
def python_kernels():
    """A fresh copy of hal.kinematics.kernels built with MOCAPCTL_NO_JIT semantics
    (plain Python functions, ``prange`` = ``range``), so the uncompiled path is tested too."""
    saved = formats.jit.DISABLED
    formats.jit.DISABLED = True
    try:
        path = ROOT / "hal" / "kinematics" / "kernels.py"
        spec = importlib.util.spec_from_file_location("hal.kinematics._kernels_python", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        formats.jit.DISABLED = saved
    assert not hasattr(module.fk_serial, "py_func"), "expected plain Python functions"
    return module


# --------------------------------------------------------------------------- strategies

@st.composite
def skeletons(draw, max_joints: int = 9):
    """Random forests: any parent before the child (several roots), random channel sets
    (0-3 rotation channels in any order, position channels on any joint, mixed in)."""
    n = draw(st.integers(1, max_joints))
    coord = st.floats(-50, 50, allow_nan=False)
    joints = []
    for i in range(n):
        parent = draw(st.integers(-1, i - 1)) if i else -1
        offset = (draw(coord), draw(coord), draw(coord))
        if draw(st.integers(0, 5)) == 0:  # an End Site: no channels
            joints.append(Joint(f"j{i}_End", parent, offset, (), end_site=True))
            continue
        order = draw(st.sampled_from(ORDERS))
        rot = [f"{a}rotation" for a in order[:draw(st.integers(0, 3))]]
        pos = draw(st.lists(st.sampled_from(POS), unique=True, max_size=3))
        names = draw(st.permutations(rot + pos)) if draw(st.booleans()) else pos + rot
        joints.append(Joint(f"j{i}", parent, offset, tuple(names)))
    return Skeleton(tuple(joints))


@st.composite
def motions(draw, max_joints: int = 9, max_frames: int = 6):
    skel = draw(skeletons(max_joints))
    frames = draw(st.integers(1, max_frames))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    ch = np.empty((frames, skel.channel_count))
    names = [c.split(".")[-1] for c in skel.channel_names]
    for c, name in enumerate(names):
        ch[:, c] = rng.uniform(-720, 720, frames) if name.endswith("rotation") else rng.uniform(-80, 80, frames)
    return skel, ch


# --------------------------------------------------------------------------- properties

@settings(max_examples=150, deadline=None)
@given(motions(), st.sampled_from(["replace", "add"]), st.booleans())
def test_kernel_reference_and_scipy_agree(motion, mode, threads):
    skel, ch = motion
    pos, rot = forward(skel, ch, mode, rotations=True, threads=threads)
    ref_pos, ref_rot = reference.forward(skel, ch, mode, rotations=True)
    sp_pos, sp_rot = scipy_forward(skel, ch, mode)
    assert pos.shape == (ch.shape[0], len(skel), 3) and rot.shape == (ch.shape[0], len(skel), 3, 3)
    assert_close(pos, ref_pos)
    assert_close(rot, ref_rot)
    assert_close(pos, sp_pos)
    assert_close(rot, sp_rot)
    assert_close(forward(skel, ch, mode, threads=threads), pos)  # positions alone: the same


@settings(max_examples=40, deadline=None)
@given(motions(max_joints=6, max_frames=3), st.sampled_from(["replace", "add"]), st.booleans())
def test_uncompiled_kernels_agree_with_scipy(python_kernels, motion, mode, threads):
    skel, ch = motion
    pos, rot = run_kernels(python_kernels, skel, ch, mode, rotations=True, threads=threads)
    sp_pos, sp_rot = scipy_forward(skel, ch, mode)
    assert_close(pos, sp_pos)
    assert_close(rot, sp_rot)


def test_parallel_blocks_cover_every_frame():
    """More frames than one parallel block, a ragged last block: each frame as alone."""
    skel = Skeleton((Joint("r", -1, (1.0, 2.0, 3.0), POS + ("Yrotation", "Xrotation", "Zrotation")),
                     Joint("a", 0, (0.0, 4.0, 0.0), ("Xrotation",)),
                     Joint("a_End", 1, (0.0, 2.0, 1.0), (), end_site=True)))
    ch = np.random.default_rng(7).uniform(-180, 180, (3 * BLOCK + 17, skel.channel_count))
    whole = forward(skel, ch, threads=True)
    assert_close(whole, forward(skel, ch, threads=False))
    for f in (0, BLOCK - 1, BLOCK, len(ch) - 1):
        assert_close(whole[f], reference.forward(skel, ch[f:f + 1])[0])


def test_sines_and_cosines_of_large_and_special_angles():
    from hal.kinematics.kernels import sincos_degrees

    deg = np.array([0.0, -0.0, 45.0, 90.0, 135.0, 180.0, -90.0, 270.0, 359.999, 1e-300,
                    12345.678, -98765.4321, 30.0, 60.0])
    s, c = np.empty_like(deg), np.empty_like(deg)
    sincos_degrees(deg, s, c)
    np.testing.assert_allclose(s, np.sin(np.radians(deg)), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(c, np.cos(np.radians(deg)), rtol=1e-12, atol=1e-12)
    assert s[3] == 1.0 and c[5] == -1.0 and s[0] == 0.0 and c[0] == 1.0


# --------------------------------------------------------------------------- known skeletons

def paper_skeleton() -> Skeleton:
    """The paper's Fig. 5 (Hips, LeftHip, LeftKnee, LeftAnkle, End Site)."""
    zxy = ("Zrotation", "Xrotation", "Yrotation")
    return Skeleton((
        Joint("Hips", -1, (0.0, 0.0, 0.0), POS + ("Xrotation", "Yrotation", "Zrotation")),
        Joint("LeftHip", 0, (5.0, 0.0, 0.0), zxy),
        Joint("LeftKnee", 1, (0.0, -17.5, 0.0), zxy),
        Joint("LeftAnkle", 2, (0.0, -15.5, 0.0), zxy),
        Joint("LeftAnkle_End", 3, (0.0, -3.5, -1.5), (), end_site=True),
    ))


@pytest.mark.parametrize("mode", ["replace", "add"])
def test_paper_fig7_zero_pose_gives_absolute_rest_positions(mode):
    skel = paper_skeleton()
    pos = forward(skel, np.zeros((1, skel.channel_count)), mode)[0]
    np.testing.assert_array_equal(pos, [[0.0, 0.0, 0.0],       # Hips at the root
                                        [5.0, 0.0, 0.0],       # left hip 5 beside
                                        [5.0, -17.5, 0.0],     # knee 17.5 below
                                        [5.0, -33.0, 0.0],     # ankle 15.5 below that
                                        [5.0, -36.5, -1.5]])   # foot End Site


def test_paper_skeleton_root_translation_and_knee_bend():
    skel = paper_skeleton()
    ch = np.zeros((1, skel.channel_count))
    ch[0, :3] = [1.0, 36.5, 2.0]  # Hips placed 36.5 up
    ch[0, 6 + 3 + 1] = -90.0  # LeftKnee Xrotation -90 (right hand about +X): the shin turns to +Z
    pos = forward(skel, ch)[0]
    np.testing.assert_allclose(pos[2], [6.0, 19.0, 2.0])
    np.testing.assert_allclose(pos[3], [6.0, 19.0, 2.0 + 15.5], atol=1e-12)
    # the foot's (0, -3.5, -1.5) turned the same way: 1.5 down, 3.5 further forward
    np.testing.assert_allclose(pos[4], [6.0, 19.0 - 1.5, 2.0 + 15.5 + 3.5], atol=1e-12)


def test_deep_chain_of_ten_thousand_levels(python_kernels):
    """No recursion: a 10,000-level chain bent by 0.05 degrees per joint traces an arc."""
    n, step = 10_000, 0.05
    joints = [Joint("j0", -1, (0.0, 0.0, 0.0), ("Zrotation",))]
    joints += [Joint(f"j{i}", i - 1, (1.0, 0.0, 0.0), ("Zrotation",)) for i in range(1, n)]
    skel = Skeleton(tuple(joints))
    ch = np.full((2, n), step)
    ch[1] *= -1
    k = np.radians(step) * np.arange(1, n)
    expected = np.zeros((n, 3))
    expected[1:, 0] = np.cumsum(np.cos(k))
    expected[1:, 1] = np.cumsum(np.sin(k))
    pos = forward(skel, ch)
    assert_close(pos[0], expected)
    assert_close(pos[1], expected * [1, -1, 1])
    assert_close(pos, reference.forward(skel, ch))
    assert_close(run_kernels(python_kernels, skel, ch[:1]), expected[None])


def test_several_roots_are_independent():
    a = Joint("a", -1, (1.0, 0.0, 0.0), ("Zrotation",))
    skel = Skeleton((a, Joint("a1", 0, (1.0, 0.0, 0.0)), Joint("b", -1, (0.0, 5.0, 0.0), ("Zrotation",)),
                     Joint("b1", 2, (1.0, 0.0, 0.0))))
    pos = forward(skel, np.array([[90.0, 0.0]]))[0]
    np.testing.assert_allclose(pos, [[1, 0, 0], [1, 1, 0], [0, 5, 0], [1, 5, 0]], atol=1e-12)


# --------------------------------------------------------------------------- frames of a stream

def test_frame_positions_of_a_chunk_keep_carried_positions_and_compute_the_rest():
    """What fk, render and view call: the kernels over a chunk of frame records, a frame's own
    positions kept; the same bits whatever the chunks (a live frame is a chunk of one)."""
    from hal.kinematics import frame_positions

    skel = paper_skeleton()
    ch = np.random.default_rng(3).uniform(-180.0, 180.0, (7, skel.channel_count))
    frames = [{"index": i, "channels": ch[i].tolist()} for i in range(7)]
    frames[2]["positions"] = [[1.0, 2.0, 3.0]] * 5
    frames[5]["channels"][4] = None  # a null channel: the positions it moves are unknown
    ch[5, 4] = np.nan
    want = forward(skel, ch)
    assert np.isnan(want[5]).any()
    got = frame_positions(skel, frames)
    mixed = want.copy()
    mixed[2] = [1.0, 2.0, 3.0]
    np.testing.assert_array_equal(got, mixed)
    np.testing.assert_array_equal(frame_positions(skel, frames, carried=False), want)
    one_by_one = np.concatenate([frame_positions(skel, frames[i:i + 1]) for i in range(7)])
    np.testing.assert_array_equal(one_by_one, got)
    np.testing.assert_array_equal(frame_positions(skel, frames[2:3]), [mixed[2]])  # all carried
    np.testing.assert_array_equal(frame_positions(skel, frames, "<test>", "add", carried=False),
                                  forward(skel, ch, "add"))


# --------------------------------------------------------------------------- errors

@pytest.mark.parametrize("fk", [forward, reference.forward])
def test_channels_that_do_not_fit_the_skeleton_raise_kinematics_error(fk):
    skel = paper_skeleton()
    with pytest.raises(KinematicsError, match="15 channels"):
        fk(skel, np.zeros((3, 14)))
    with pytest.raises(KinematicsError):
        fk(skel, np.zeros(15))
    with pytest.raises(ValueError, match="position_channels"):
        fk(skel, np.zeros((1, 15)), "sum")


def test_empty_inputs_give_empty_outputs():
    skel = paper_skeleton()
    pos, rot = forward(skel, np.zeros((0, 15)), rotations=True)
    assert pos.shape == (0, 5, 3) and rot.shape == (0, 5, 3, 3)


def test_out_array_is_filled_in_place_and_prepare_is_cached():
    skel = paper_skeleton()
    out = np.full((2, 5, 3), np.nan)
    assert forward(skel, np.zeros((2, 15)), out=out) is out
    assert not np.isnan(out).any()
    assert prepare(skel) is prepare(paper_skeleton())  # equal skeletons share the arrays


# --------------------------------------------------------------------------- MOCAPCTL_NO_JIT

def test_no_jit_environment_runs_plain_python(tmp_path):
    script = textwrap.dedent("""
        import numpy as np
        import hal.kinematics.kernels as k
        from hal.kinematics import forward, reference
        from formats.model import Joint, Skeleton
        assert not hasattr(k.fk_parallel, "py_func"), "numba was used"
        skel = Skeleton((Joint("r", -1, (1.0, 2.0, 3.0), ("Xposition", "Zrotation", "Yrotation")),
                         Joint("c", 0, (0.0, 1.0, 0.0), ("Yposition", "Xrotation"))))
        ch = np.random.default_rng(1).uniform(-90, 90, (300, 5))
        for threads in (False, True):
            for mode in ("replace", "add"):
                a = forward(skel, ch, mode, threads=threads)
                b = reference.forward(skel, ch, mode)
                assert np.allclose(a, b, rtol=1e-9, atol=1e-9), (threads, mode)
        print("ok")
    """)
    env = dict(os.environ, MOCAPCTL_NO_JIT="1", PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr.decode()
    assert done.stdout.strip() == b"ok"


# --------------------------------------------------------------------------- the corpus

def without_position_channels_below_roots(skeleton: Skeleton, channels: np.ndarray):
    """The skeleton with only rotation channels on non-root joints, and the matching columns."""
    joints, cols = [], []
    for j, joint in enumerate(skeleton.joints):
        start = int(skeleton.channel_starts[j])
        keep = [k for k, name in enumerate(joint.channels)
                if joint.parent < 0 or name.endswith("rotation")]
        joints.append(Joint(joint.name, joint.parent, joint.offset,
                            tuple(joint.channels[k] for k in keep), joint.end_site))
        cols += [start + k for k in keep]
    return Skeleton(tuple(joints)), channels[:, cols]


def test_corpus_elephant_position_channels_replace_offsets(corpus):
    """Truebones' elephant has 6 channels on every joint. In its first frame the
    position channels repeat the OFFSETs exactly, so replacing gives the rest
    geometry there (as if the joints had rotation channels only); later frames
    animate the translations slightly (up to 0.02 m), and in every frame a bone
    is as long as its translation: |p| when replacing, |OFFSET + p| when adding
    (which doubles the bones in frame 0)."""
    from formats import bvh
    motion = bvh.read(corpus / "truebones_elephant_idle1_allpos.bvh")
    skel, ch = motion.skeleton, motion.channels[:40]
    assert all(len(j.channels) == 6 for j in skel.joints if not j.end_site)
    rest_skel, rest_ch = without_position_channels_below_roots(skel, ch[:1])
    replaced = forward(skel, ch, "replace")
    np.testing.assert_allclose(replaced[:1], forward(rest_skel, rest_ch), atol=1e-5)

    added = forward(skel, ch, "add")
    starts = skel.channel_starts
    for j, joint in enumerate(skel.joints):
        if joint.parent < 0:
            continue
        offset = np.asarray(joint.offset)
        p = offset if joint.end_site else ch[:, starts[j]:starts[j] + 3]
        bone_replaced = np.linalg.norm(replaced[:, j] - replaced[:, joint.parent], axis=-1)
        bone_added = np.linalg.norm(added[:, j] - added[:, joint.parent], axis=-1)
        np.testing.assert_allclose(bone_replaced, np.broadcast_to(np.linalg.norm(p, axis=-1), (40,)), atol=1e-9)
        want_added = offset if joint.end_site else offset + p
        np.testing.assert_allclose(bone_added, np.broadcast_to(np.linalg.norm(want_added, axis=-1), (40,)),
                                   atol=1e-9)


def test_corpus_bvh_files_kernel_matches_reference(corpus):
    from formats import bvh
    for path in sorted(corpus.glob("*.bvh")):
        motion = bvh.read(path)
        ch = motion.channels[:50]
        assert_close(forward(motion.skeleton, ch), reference.forward(motion.skeleton, ch))
