"""Inverse kinematics (hal.ik): joint angles from one marker per joint.

The property that matters: forward kinematics of the solution puts every
joint back on its marker. Rotations may differ from the ones that made the
markers (a bone's twist about itself is invisible to its markers).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from formats.model import Joint, Skeleton
from hal import ik
from hal.errors import KinematicsError
from hal.kinematics.reference import forward
from formats.rotations import ORDERS, euler_to_matrix

ROT = ("Zrotation", "Xrotation", "Yrotation")
ROOT_CH = ("Xposition", "Yposition", "Zposition") + ROT


def skel(*joints) -> Skeleton:
    return Skeleton(tuple(Joint(*j) for j in joints))


def cmu_hips() -> Skeleton:
    """CMU's pelvis: Hips' three children all sit on it (zero OFFSETs)."""
    z = (0.0, 0.0, 0.0)
    return skel(
        ("Hips", -1, z, ROOT_CH),
        ("LHipJoint", 0, z, ROT),
        ("LeftUpLeg", 1, (1.36, -1.79, 0.84), ROT),
        ("LeftUpLeg_End", 2, (2.4, -6.7, 0.0), (), True),
        ("RHipJoint", 0, z, ROT),
        ("RightUpLeg", 4, (-1.31, -1.79, 0.84), ROT),
        ("RightUpLeg_End", 5, (-2.5, -7.0, 0.0), (), True),
        ("LowerBack", 0, z, ROT),
        ("Spine", 7, (0.03, 2.04, -0.19), ROT),
        ("Spine_End", 8, (0.06, 2.05, -0.04), (), True),
    )


def roundtrip_error(skeleton, channels, **kw) -> float:
    """Largest marker-to-joint distance after IK, as a fraction of the skeleton's height."""
    markers = forward(skeleton, channels)
    result = ik.solve(skeleton, markers, **kw)
    again = forward(result.skeleton, result.channels)
    return float(np.abs(again - markers).max()) / ik.rest_height(skeleton)


# --------------------------------------------------------------------------- the shortest arc
# (Kabsch, the other rotation the solver uses, is tested in tests/test_rotations.py)

def test_min_rotation_takes_the_rest_bone_onto_the_observed_one_by_the_shortest_arc():
    a = np.array([0.0, 1.0, 0.0])
    b = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -2.0, 0.0], [0.0, 0.0, 0.0]])
    r = ik.min_rotation(a, b)
    # 90 degrees about -Z (the axis a x b), nothing else
    np.testing.assert_allclose(r[0], euler_to_matrix([-90.0, 0.0, 0.0], "ZXY"), atol=1e-12)
    np.testing.assert_allclose(r[1], np.eye(3), atol=1e-12)  # already aligned
    np.testing.assert_allclose(r[2] @ a, [0.0, -1.0, 0.0], atol=1e-12)  # opposite: half a turn
    np.testing.assert_allclose(np.linalg.det(r[2]), 1.0)
    np.testing.assert_allclose(r[3], np.eye(3))  # no direction observed: identity


def test_min_rotation_has_no_twist_about_the_bone():
    """The shortest arc's axis is perpendicular to both bones: it leaves that axis fixed."""
    rng = np.random.default_rng(1)
    a = rng.normal(size=3)
    b = rng.normal(size=(50, 3))
    r = ik.min_rotation(a, b)
    axis = np.cross(a, b)
    np.testing.assert_allclose(np.einsum("fij,fj->fi", r, axis), axis, atol=1e-12)
    np.testing.assert_allclose(np.einsum("fij,j->fi", r, a / np.linalg.norm(a)),
                               b / np.linalg.norm(b, axis=1)[:, None], atol=1e-12)


# --------------------------------------------------------------------------- hierarchy cases

def test_a_chain_is_posed_from_its_markers():
    s = skel(("root", -1, (0, 0, 0), ROOT_CH), ("a", 0, (0, 2, 0), ROT), ("b", 1, (0, 3, 0), ROT),
             ("b_End", 2, (1, 0, 0), (), True))
    ch = np.array([[1.0, 2.0, 3.0, 30.0, -20.0, 10.0, 45.0, 0.0, 5.0, -60.0, 12.0, 0.0]])
    assert roundtrip_error(s, ch) < 1e-12


def test_root_translation_replaces_the_offset_axes_it_has_channels_for():
    """Replace mode: a root OFFSET of (5, 0, 0) is not added to the root marker."""
    s = skel(("root", -1, (5.0, 0, 0), ROOT_CH), ("root_End", 0, (0, 1, 0), (), True))
    markers = np.array([[[1.0, 2.0, 3.0], [1.0, 3.0, 3.0]]])
    result = ik.solve(s, markers)
    np.testing.assert_allclose(result.channels[0, :3], [1.0, 2.0, 3.0])
    added = ik.solve(s, markers, position_channels="add")
    np.testing.assert_allclose(added.channels[0, :3], [-4.0, 2.0, 3.0])
    np.testing.assert_allclose(forward(added.skeleton, added.channels, "add"), markers, atol=1e-12)


def test_a_root_without_position_channels_gets_them():
    s = skel(("root", -1, (0, 0, 0), ROT), ("root_End", 0, (0, 1, 0), (), True))
    result = ik.solve(s, np.array([[[4.0, 0.0, 0.0], [4.0, 0.0, 1.0]]]))
    assert result.skeleton.joints[0].channels[:3] == ("Xposition", "Yposition", "Zposition")
    np.testing.assert_allclose(forward(result.skeleton, result.channels)[0, 1], [4.0, 0.0, 1.0], atol=1e-12)


def test_zero_length_children_are_reached_through_cmu_hips():
    """Hips' children carry no direction; its rotation comes from the legs and spine beyond."""
    s = cmu_hips()
    turn = np.zeros((1, s.channel_count))
    turn[0, 3] = 40.0  # Hips Zrotation only; LHipJoint etc. stay at the identity
    turn[0, :3] = [1.0, 10.0, 0.0]
    result = ik.solve(s, forward(s, turn))
    hips_z = result.channels[0, result.skeleton.channel_starts[0] + 3]
    assert hips_z == pytest.approx(40.0, abs=1e-9)
    # the zero-length joints stay at the identity: the whole turn is the Hips'
    for name in ("LHipJoint", "RHipJoint", "LowerBack"):
        j = result.skeleton.index(name)
        start = result.skeleton.channel_starts[j]
        np.testing.assert_allclose(result.channels[0, start:start + 3], 0.0, atol=1e-9)


def test_zero_length_joints_absorb_what_the_hips_fit_cannot():
    rng = np.random.default_rng(3)
    s = cmu_hips()
    ch = rng.uniform(-60, 60, size=(20, s.channel_count))
    assert roundtrip_error(s, ch) < 1e-12


def test_a_leaf_without_end_site_gets_the_identity():
    """fairmotion's sinusoidal.bvh: the last JOINT has channels but nothing hangs from it."""
    s = skel(("base", -1, (0, 0, 0), ROOT_CH), ("child1", 0, (0, 5, 0), ROT), ("leaf", 1, (-5, 0, 0), ROT))
    ch = np.array([[0, 0, 0, 10, 20, 30, 40, 50, 60.0, 70, 80, 90]])
    result = ik.solve(s, forward(s, ch))
    np.testing.assert_allclose(result.channels[0, 9:], 0.0)
    assert result.skeleton.joints[2].channels == ROT
    assert np.abs(forward(result.skeleton, result.channels) - forward(s, ch)).max() < 1e-12


def test_joints_with_position_channels_take_the_observed_local_translation():
    """Truebones files put position channels on every joint; a stretched bone is then reproduced."""
    s = skel(("root", -1, (0, 0, 0), ROOT_CH), ("a", 0, (0, 2, 0), ROOT_CH), ("a_End", 1, (0, 1, 0), (), True))
    ch = np.array([[0, 0, 0, 0, 0, 0, 0, 2.5, 0, 30, 0, 0]])  # 'a' sits 2.5 up, not 2
    markers = forward(s, ch)
    result = ik.solve(s, markers)
    np.testing.assert_allclose(forward(result.skeleton, result.channels), markers, atol=1e-12)
    assert result.report.bone_max == 0.0  # a bone with position channels has no fixed length


def test_rotation_order_override_changes_the_channels_not_the_pose():
    s = cmu_hips()
    ch = np.random.default_rng(4).uniform(-90, 90, size=(10, s.channel_count))
    result = ik.solve(s, forward(s, ch), rotation_order="yxz")
    assert all(result.skeleton.rotation_order(j) == "YXZ"
               for j in range(len(s)) if not s.joints[j].end_site)
    assert np.abs(forward(result.skeleton, result.channels) - forward(s, ch)).max() < 1e-9


def test_angles_are_continuous_across_frames():
    """A joint spinning through 180 degrees: no 360-degree jump in the channels."""
    s = skel(("root", -1, (0, 0, 0), ROOT_CH), ("a", 0, (1, 0, 0), ROT), ("a_End", 1, (0, 0, 1), (), True))
    frames = 200
    ch = np.zeros((frames, 9))
    ch[:, 3] = np.linspace(0, 720, frames)  # root spins about Z twice
    result = ik.solve(s, forward(s, ch))
    assert np.abs(np.diff(result.channels, axis=0)).max() < 10.0
    np.testing.assert_allclose(result.channels[-1, 3], 720.0, atol=1e-6)


# --------------------------------------------------------------------------- gaps and report

def test_missing_markers_are_filled_linearly_and_counted():
    s = skel(("root", -1, (0, 0, 0), ROOT_CH), ("root_End", 0, (0, 1, 0), (), True))
    markers = np.zeros((5, 2, 3))
    markers[:, 0, 0] = np.arange(5.0)  # root walks along x
    markers[:, 1] = markers[:, 0] + [0, 1, 0]
    holey = markers.copy()
    holey[1:3, 0] = np.nan  # one gap of two frames
    holey[4, 1, 2] = np.nan  # one missing coordinate: the marker counts as missing
    result = ik.solve(s, holey)
    assert (result.report.filled, result.report.gaps) == (3, 2)
    np.testing.assert_allclose(result.channels[:, 0], np.arange(5.0))
    assert result.report.notes()[0] == "filled 3 missing marker positions (2 gaps) by linear interpolation"


def test_bone_lengths_that_disagree_are_reported_not_absorbed():
    s = skel(("root", -1, (0, 0, 0), ROOT_CH), ("a", 0, (0, 2, 0), ROT), ("a_End", 1, (0, 1, 0), (), True))
    markers = np.array([[[0, 0, 0], [0, 2.2, 0], [0, 3.2, 0]],
                        [[0, 0, 0], [0, 2.0, 0], [0, 3.0, 0]]], dtype=float)
    rep = ik.solve(s, markers).report
    assert rep.bone_max == pytest.approx(0.2)
    assert rep.bone_mean == pytest.approx(0.05)  # 0.2 over 2 frames x 2 bones
    assert rep.bone_worst == "a"
    assert rep.lengths_disagree
    assert any(n.startswith("bone lengths differ from the hierarchy: max 0.2 (a), mean 0.05") for n in rep.notes())
    assert rep.residual_max == pytest.approx(0.2)  # the joint stays at its rest length


def test_a_fitting_take_reports_nothing():
    s = cmu_hips()
    rep = ik.solve(s, forward(s, np.zeros((3, s.channel_count)))).report
    assert rep.notes() == [] and rep.bone_max < 1e-12


def test_end_sites_without_markers_are_allowed_but_the_root_marker_is_needed():
    s = cmu_hips()
    markers = forward(s, np.zeros((2, s.channel_count)))
    ends = [j for j in range(len(s)) if s.joints[j].end_site]
    markers[:, ends] = np.nan
    result = ik.solve(s, markers)
    assert result.report.unobserved == []  # End Sites are not joints anyone poses
    markers[:, 0] = np.nan
    with pytest.raises(KinematicsError, match="'Hips' has no marker"):
        ik.solve(s, markers)


def test_marker_array_of_the_wrong_shape_is_a_kinematics_error():
    with pytest.raises(KinematicsError, match=r"\(frames, 10, 3\)"):
        ik.solve(cmu_hips(), np.zeros((2, 9, 3)))


# --------------------------------------------------------------------------- properties

@st.composite
def posed_skeletons(draw):
    """A random tree (some OFFSETs zero, some joints without rotation), channels and poses."""
    n = draw(st.integers(1, 9))
    orders = st.sampled_from(ORDERS)
    coord = st.floats(-5, 5, allow_nan=False).map(lambda v: round(v, 3))
    joints = [Joint("j0", -1, tuple(draw(st.lists(coord, min_size=3, max_size=3))),
                    ("Xposition", "Yposition", "Zposition") + tuple(f"{a}rotation" for a in draw(orders)))]
    for i in range(1, n):
        parent = draw(st.integers(0, i - 1))
        zero = draw(st.booleans()) and draw(st.booleans())
        off = (0.0, 0.0, 0.0) if zero else tuple(draw(st.lists(coord, min_size=3, max_size=3)))
        rot = draw(st.sampled_from(["", "", "Z", "XY"]) | orders)
        joints.append(Joint(f"j{i}", parent, off, tuple(f"{a}rotation" for a in rot)))
    for i in draw(st.lists(st.integers(0, n - 1), max_size=4, unique=True)):
        joints.append(Joint(f"j{i}_End", i, tuple(draw(st.lists(coord, min_size=3, max_size=3))), (), True))
    # depth-first order is not needed by the model: parents only have to come first
    s = Skeleton(tuple(joints))
    frames = draw(st.integers(1, 4))
    seed = draw(st.integers(0, 2**32 - 1))
    ch = np.random.default_rng(seed).uniform(-180, 180, size=(frames, s.channel_count))
    return s, ch


@settings(max_examples=150, deadline=None)
@given(posed_skeletons(), st.sampled_from([None, *ORDERS]))
def test_fk_of_the_solution_reproduces_every_marker(case, order):
    s, ch = case
    assert roundtrip_error(s, ch, rotation_order=order) < 1e-6


@settings(max_examples=50, deadline=None)
@given(posed_skeletons(), st.sampled_from(ORDERS))
def test_reorder_rotations_keeps_forward_kinematics(case, order):
    s, ch = case
    out, values = ik.reorder_rotations(s, ch, order)
    assert all(out.rotation_order(j) in ("", order) for j in range(len(out)))
    assert np.abs(forward(out, values) - forward(s, ch)).max() <= 1e-9 * ik.rest_height(s)


def test_ik_of_an_elbow_bending_past_the_gimbal_gives_continuous_channels():
    s = skel(("root", -1, (0, 0, 0), ROOT_CH), ("a", 0, (1, 0, 0), ("Zrotation", "Xrotation", "Yrotation")),
             ("b", 1, (1, 0, 0), ("Zrotation", "Xrotation", "Yrotation")), ("b_End", 2, (1, 0, 0), (), True))
    frames = 120
    ch = np.zeros((frames, 12))
    ch[:, 7] = np.linspace(0, 150, frames)  # 'a' bends about its X
    ch[:, 3] = np.linspace(0, 60, frames)
    ch[:, 9] = np.linspace(0, 170, frames)  # 'b' bends about Z past 90
    result = ik.solve(s, forward(s, ch))
    assert np.abs(np.diff(result.channels, axis=0)).max() < 20.0


@pytest.mark.parametrize("step", [1, 2, 7, 50, 179])
def test_the_solver_in_blocks_gives_the_whole_takes_channels_and_report(step):
    """hal.ik.Solver after a first pass (hal.gaps.Sightings) with hal.gaps.BlockFill: what
    convert solves a chunk at a time."""
    import formats
    from hal import gaps
    from tests.support.paths import DATA

    skel = formats.read_hierarchy(str(DATA / "walk.bvh"))
    pos = formats.open(DATA / "walk.aoa").read().positions.astype(np.float64)
    pos[10:90, 3] = np.nan
    pos[:30, 13] = np.nan
    whole = ik.solve(skel, pos)
    seen = gaps.Sightings()
    for a in range(0, len(pos), step):
        seen.add(pos[a:a + step])
    solver = ik.Solver(skel, seen.seen, seen.frames)
    fill = gaps.BlockFill(seen)
    channels = np.concatenate([solver.block(fill(pos[a:a + step])) for a in range(0, len(pos), step)])
    report = solver.finish(fill.counts)
    assert solver.skeleton == whole.skeleton
    assert np.array_equal(channels.view(np.int64), whole.channels.view(np.int64))
    assert report.notes() == whole.report.notes()
    assert (report.filled, report.gaps, report.bone_max, report.bone_worst, report.residual_max) == (
        whole.report.filled, whole.report.gaps, whole.report.bone_max, whole.report.bone_worst,
        whole.report.residual_max)
    assert report.bone_mean == pytest.approx(whole.report.bone_mean, rel=1e-12)  # summed by block


def solved_in_blocks(skeleton, pos, sizes):
    """hal.ik.Solver on ``pos`` cut into blocks of ``sizes`` (cycled), as convert runs it."""
    from hal import gaps

    cuts, a = [], 0
    while a < len(pos):
        cuts.append((a, a + sizes[len(cuts) % len(sizes)]))
        a = cuts[-1][1]
    seen = gaps.Sightings()
    for a, b in cuts:
        seen.add(pos[a:b])
    solver = ik.Solver(skeleton, seen.seen, seen.frames)
    fill = gaps.BlockFill(seen)
    channels = np.concatenate([solver.block(fill(pos[a:b])) for a, b in cuts])
    return channels, solver.finish(fill.counts)


@settings(max_examples=60, deadline=None)
@given(posed_skeletons(), st.integers(2, 40), st.lists(st.integers(1, 9), min_size=1, max_size=4),
       st.integers(0, 2**32 - 1))
def test_a_frames_solution_has_the_same_bits_whatever_block_it_is_solved_in(case, frames, sizes, seed):
    """Each frame's arithmetic is its own (formats.rotations.matmul, the per-frame Kabsch
    kernel, lengths written out): blocks of any sizes give the whole take's channels, bit for bit."""
    from hypothesis import assume

    s, _ = case
    ch = np.random.default_rng(seed).uniform(-180, 180, size=(frames, s.channel_count))
    markers = forward(s, ch)
    whole = ik.solve(s, markers)
    try:
        channels, report = solved_in_blocks(s, markers, sizes)
    except ik.NotStreamable:  # a bone too short to have a direction in some block: not this test's case
        assume(False)
    assert np.array_equal(channels.view(np.int64), whole.channels.view(np.int64))
    assert report.residual_max == whole.report.residual_max
