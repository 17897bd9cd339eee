"""formats.asf_amc: CMU ASF skeletons and AMC motions as a Skeleton + ZYX channels."""

import io

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import formats
from formats import FormatError, asf_amc
from formats.registry import by_extension
from hal.kinematics.reference import forward
from formats.rotations import axis_matrix
from tests.support.mutations import flip_cut_insert
from tests.support.samples import AMC, ASF


def direct_bone_ends(asf, amc_table, frame):
    """Bone ends the way CMU's viewer computes them: world matrices down the tree, ends = start + W·dir·len.

    An independent reference for our joint/Euler mapping (no Skeleton, no Euler channels).
    """
    def rot(angles_deg, axes):
        m = np.eye(3)
        for a, v in zip(axes, angles_deg):
            m = axis_matrix("XYZ".index(a.upper()), np.radians(v)) @ m
        return m

    root_vals = dict(zip(asf.root_order, amc_table["root"][frame]))
    w_root = rot([root_vals["rx"], root_vals["ry"], root_vals["rz"]], "xyz")
    start = np.array([root_vals["tx"], root_vals["ty"], root_vals["tz"]])
    ends = {}

    def walk(name, w_parent, start):
        b = asf.bones[name]
        c = rot(b.axis, b.axis_order)
        vals = amc_table.get(name)
        m = rot(vals[frame], [d[1] for d in b.dof]) if vals is not None else np.eye(3)
        w = w_parent @ c @ m @ c.T
        end = start + w @ (np.array(b.direction) * b.length)
        ends[name] = end
        for k in asf.children.get(name, []):
            walk(k, w, end)

    for k in asf.children.get("root", []):
        walk(k, w_root, start)
    return ends


def test_skeleton_joints_sit_at_bone_starts_with_end_sites_at_leaves():
    asf = asf_amc.read_asf(io.BytesIO(ASF.encode()), name="t.asf")
    skel = asf_amc.skeleton(asf, units=None)
    assert skel.names == ["root", "femur", "tibia", "tibia_End"]
    np.testing.assert_allclose(skel.offsets[2], [0.34202 * 7, -0.939693 * 7, 0])
    np.testing.assert_allclose(skel.offsets[3], [0, -7.5, 0])
    assert skel.joints[0].channels == ("Xposition", "Yposition", "Zposition",
                                       "Zrotation", "Yrotation", "Xrotation")
    assert skel.rotation_order(1) == "ZYX" and skel.joints[3].end_site


def test_fk_of_our_channels_equals_the_direct_asf_formula():
    asf = asf_amc.read_asf(io.BytesIO(ASF.encode()), name="t.asf")
    motion = asf_amc.read_amc(io.BytesIO(AMC.encode()), asf, name="t.amc", units=None)
    _, table = asf_amc._frames([(i + 1, t) for i, t in enumerate(AMC.split("\n")[2:]) if t],
                               asf, "t.amc")
    pos = forward(motion.skeleton, motion.channels)
    for frame in range(2):
        ends = direct_bone_ends(asf, table, frame)
        np.testing.assert_allclose(pos[frame, motion.skeleton.index("tibia")], ends["femur"],
                                   atol=1e-12)
        np.testing.assert_allclose(pos[frame, motion.skeleton.index("tibia_End")], ends["tibia"],
                                   atol=1e-12)


def test_units_default_to_inches_from_the_cmu_length_factor():
    motion = asf_amc.read(_write_pair(), motion=None)
    assert motion.units == "in" and motion.frame_count == 0
    np.testing.assert_allclose(motion.skeleton.offsets[3], [0, -7.5 / 0.45, 0])
    metres = asf_amc.read(_write_pair(), units="m")
    np.testing.assert_allclose(metres.skeleton.offsets[3], [0, -7.5 / 0.45 * 0.0254, 0])
    assert metres.units == "m"


_PAIR_DIR = {}


def _write_pair():
    import tempfile
    from pathlib import Path

    if "dir" not in _PAIR_DIR:
        d = Path(tempfile.mkdtemp(prefix="asf"))
        (d / "07.asf").write_text(ASF)
        (d / "07_02.amc").write_text(AMC)
        _PAIR_DIR["dir"] = d
    return _PAIR_DIR["dir"] / "07.asf"


def test_the_ways_to_name_an_asf_amc_pair_agree():
    asf = _write_pair()
    amc = asf.parent / "07_02.amc"
    a = asf_amc.read(asf, motion=amc)
    b = formats.open(f"{asf}?motion=07_02.amc").read()  # the query's path: beside the ASF
    c = asf_amc.read(amc)  # finds 07.asf beside it
    d = formats.open(amc).read()
    e = asf_amc.read(asf, motion="07_02.amc")
    for m in (b, c, d, e):
        np.testing.assert_array_equal(m.channels, a.channels)
    assert a.frame_count == 2 and a.frame_rate == pytest.approx(120.0)
    assert formats.open(f"{asf}?motion=07_02.amc").properties.name == "asf"
    assert by_extension(asf).name == "asf" and by_extension(amc).load() is asf_amc.AsfAmc
    assert formats.open(f"{asf}?motion=07_02.amc&rate=60").read().frame_rate == 60.0


def test_amc_without_its_asf_is_a_format_error(tmp_path):
    (tmp_path / "take.amc").write_text(AMC)
    with pytest.raises(FormatError, match=r"needs its ASF skeleton"):
        asf_amc.read(tmp_path / "take.amc")


@pytest.mark.parametrize("old, new, line, message", [
    ("length 7.0", "length seven", 18, "length: 'seven' are not numbers"),
    ("dof rx rz", "dof rx tx", 31, "dof 'tx' on a bone"),
    ("femur tibia", "femur fibula", 36, "no bone is called"),
    ("axis 0 0 20  XYZ", "axis 0 0 20  XXY", 19, "not a permutation of XYZ"),
    ("  end\n  begin\n     id 2", "  begin\n     id 2", 24, "previous one has no 'end'"),
])
def test_bad_asf_names_file_and_line(old, new, line, message):
    with pytest.raises(FormatError) as err:
        asf_amc.read_asf(io.BytesIO(ASF.replace(old, new, 1).encode()), name="t.asf")
    assert str(err.value).startswith(f"t.asf:{line}: ") and message in str(err.value)


@pytest.mark.parametrize("old, new, line, message", [
    ("femur 17 -4 35", "femur 17 -4", 9, "femur needs 3 values, not 2"),
    ("tibia 65 -10", "tibia 65 x", 10, "'x' is not a number"),
    ("femur 15 -5 40", "fibula 15 -5 40", 5, "no bone named 'fibula'"),
    ("2\nroot 1.5", "2\nfemur 1 2 3\nroot 1.5", 8, "'femur' is out of place"),
])
def test_bad_amc_names_file_and_line(old, new, line, message):
    asf = asf_amc.read_asf(io.BytesIO(ASF.encode()), name="t.asf")
    with pytest.raises(FormatError) as err:
        asf_amc.read_amc(io.BytesIO(AMC.replace(old, new, 1).encode()), asf, name="t.amc")
    assert str(err.value).startswith(f"t.amc:{line}: ") and message in str(err.value)


def _mutate(data, text: str) -> bytes:
    return flip_cut_insert(data, text.encode(), b" \n:#-.0e9xXabr()")


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_mutated_asf_and_amc_raise_only_format_error(data):
    try:
        asf = asf_amc.read_asf(io.BytesIO(_mutate(data, ASF)), name="f.asf")
        asf_amc.read_amc(io.BytesIO(AMC.encode()), asf, name="f.amc")
    except FormatError as err:
        assert str(err).startswith("f.a") and "\n" not in str(err)
    asf = asf_amc.read_asf(io.BytesIO(ASF.encode()), name="t.asf")
    try:
        asf_amc.read_amc(io.BytesIO(_mutate(data, AMC)), asf, name="f.amc")
    except FormatError as err:
        assert str(err).startswith("f.amc:") and "\n" not in str(err)


# --- the CMU take, against the BVH conversion of the same take ------------------------------

def test_cmu_asf_amc_reads(corpus):
    motion = asf_amc.read(corpus / "cmu_01.asf", motion=corpus / "cmu_01_01.amc")
    assert motion.frame_count == 2751 and motion.units == "in"
    assert len([j for j in motion.skeleton.joints if not j.end_site]) == 31  # root + 30 bones
    assert motion.skeleton.channel_count == 96


# ASF bone -> joint of cmu_01_01_cgspeed_mb.bvh. The BVH drops the thorax's length, so
# everything above it (neck, head, arms) is displaced by that bone; the rest must agree.
LOWER_BODY = {
    "root": "Hips", "lhipjoint": "LHipJoint", "lfemur": "LeftUpLeg", "ltibia": "LeftLeg",
    "lfoot": "LeftFoot", "ltoes": "LeftToeBase", "ltoes_End": "LeftToeBase_End",
    "rhipjoint": "RHipJoint", "rfemur": "RightUpLeg", "rtibia": "RightLeg", "rfoot": "RightFoot",
    "rtoes": "RightToeBase", "rtoes_End": "RightToeBase_End", "lowerback": "LowerBack",
    "upperback": "Spine", "thorax": "Spine1",
}


def _end_name(bvh_skeleton, name):
    return name if name in bvh_skeleton.names else name.replace("_End", "") + "_End"


def test_cmu_take_agrees_with_its_bvh_conversion(corpus):
    from formats import bvh
    ours = asf_amc.read(corpus / "cmu_01.asf", motion=corpus / "cmu_01_01.amc", units=None)
    theirs = bvh.read(corpus / "cmu_01_01_cgspeed_mb.bvh")
    p = forward(ours.skeleton, ours.channels)
    q = forward(theirs.skeleton, theirs.channels)[1:]  # the BVH's frame 0 is an added T-pose
    assert len(p) == len(q)
    for a, b in LOWER_BODY.items():
        err = np.abs(p[:, ours.skeleton.index(a)] - q[:, theirs.skeleton.index(_end_name(theirs.skeleton, b))])
        assert err.max() < 2e-4, (a, b, err.max())  # the BVH prints 4-5 decimals


def test_asf_amc_to_bvh_keeps_every_joint_position(corpus, tmp_path):
    from formats import bvh
    ours = asf_amc.read(corpus / "cmu_01.asf", motion=corpus / "cmu_01_01.amc")
    bvh.write(ours, tmp_path / "01_01.bvh")
    back = bvh.read(tmp_path / "01_01.bvh")
    p = forward(ours.skeleton, ours.channels)
    q = forward(back.skeleton, back.channels)
    assert back.skeleton.names == ours.skeleton.names
    np.testing.assert_allclose(q, p, rtol=0, atol=1e-5)  # the BVH has 6 decimals
