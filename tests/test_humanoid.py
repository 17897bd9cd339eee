"""hal.humanoid: Unity's humanoid bones and the maps from our skeletons' names to them."""

from __future__ import annotations

import pytest

import formats
from hal import humanoid
from hal.humanoid import BONES, PARENTS, canonical_name, detect_scheme, map_names
from tests.support.paths import DATA


def _joint_names(path) -> list[str]:
    return [j.name for j in formats.open(str(path)).read_header().skeleton.joints if not j.end_site]


def test_bones_are_unitys_enum():
    assert len(BONES) == 55 and len(set(BONES)) == 55
    assert BONES[0] == "Hips" and BONES[54] == "UpperChest"
    assert BONES.index("LeftUpperArm") == 13 and BONES.index("LeftThumbProximal") == 24
    assert BONES.index("RightLittleDistal") == 53
    assert humanoid.REQUIRED <= set(BONES)


def test_parents_form_one_tree_rooted_at_hips():
    assert set(PARENTS) == set(BONES)
    for bone in BONES:
        seen, b = set(), bone
        while PARENTS[b] is not None:
            assert b not in seen
            seen.add(b)
            b = PARENTS[b]
        assert b == "Hips"
    assert PARENTS["LeftShoulder"] == "UpperChest" and PARENTS["LeftToes"] == "LeftFoot"
    assert PARENTS["RightIndexIntermediate"] == "RightIndexProximal"


def test_nearest_parent_skips_missing_bones():
    assert humanoid.nearest_parent("Neck", {"Hips", "Spine"}) == "Spine"
    assert humanoid.nearest_parent("LeftUpperArm", {"Hips", "Chest"}) == "Chest"
    assert humanoid.nearest_parent("Hips", {"Hips"}) is None


def test_sample_walk_maps_every_joint():
    names = _joint_names(DATA / "walk.bvh")
    assert detect_scheme(names) == "biovision"
    mapping = map_names(names)
    assert mapping == {
        "Hips": "Hips", "LeftHip": "LeftUpperLeg", "LeftKnee": "LeftLowerLeg", "LeftAnkle": "LeftFoot",
        "RightHip": "RightUpperLeg", "RightKnee": "RightLowerLeg", "RightAnkle": "RightFoot",
        "Chest": "Spine", "LeftCollar": "LeftShoulder", "LeftShoulder": "LeftUpperArm",
        "LeftElbow": "LeftLowerArm", "LeftWrist": "LeftHand", "RightCollar": "RightShoulder",
        "RightShoulder": "RightUpperArm", "RightElbow": "RightLowerArm", "RightWrist": "RightHand",
        "Neck": "Neck", "Head": "Head"}
    assert humanoid.REQUIRED <= set(mapping.values())


def test_the_same_name_means_different_bones_in_two_schemes():
    assert canonical_name("LeftShoulder", "biovision") == "LeftUpperArm"
    assert canonical_name("LeftShoulder", "mixamo") == "LeftShoulder"
    assert map_names(["Hips", "LeftCollar", "LeftShoulder", "LeftElbow"])["LeftShoulder"] == "LeftUpperArm"
    assert map_names(["Hips", "LeftShoulder", "LeftArm", "LeftForeArm"])["LeftShoulder"] == "LeftShoulder"


def test_canonical_name_without_scheme():
    assert canonical_name("LeftUpperArm") == "LeftUpperArm"
    assert canonical_name("mixamorig:LeftForeArm") == "LeftLowerArm"
    assert canonical_name("lhumerus") == "LeftUpperArm"
    assert canonical_name("LeftUpArm") == "LeftUpperArm"
    assert canonical_name("LeftShoulder") == "LeftShoulder"  # ambiguous: read as Unity spells it
    assert canonical_name("Prop1") is None
    with pytest.raises(ValueError, match="known: unity"):
        canonical_name("Hips", "nonesuch")


def test_map_names_is_one_to_one_first_wins():
    mapping = map_names(["Hips", "LeftShoulder", "LeftUpArm", "LeftCollar"], scheme="biovision")
    assert mapping == {"Hips": "Hips", "LeftShoulder": "LeftUpperArm", "LeftCollar": "LeftShoulder"}
    assert map_names(["foo", "bar"]) == {}


def test_unity_names_map_to_themselves():
    assert detect_scheme(BONES) == "unity"
    assert map_names(BONES) == {b: b for b in BONES}


def test_cmu_daz_names():
    names = ["hip", "abdomen", "chest", "neck", "head", "lCollar", "lShldr", "lForeArm", "lHand",
             "rCollar", "rShldr", "rForeArm", "rHand", "lThigh", "lShin", "lFoot", "rThigh",
             "rShin", "rFoot", "rButtock"]
    assert detect_scheme(names) == "cmu-daz"
    mapping = map_names(names)
    assert mapping["hip"] == "Hips" and mapping["abdomen"] == "Spine"
    assert mapping["lShldr"] == "LeftUpperArm" and mapping["rShin"] == "RightLowerLeg"
    assert "rButtock" not in mapping


def test_corpus_cmu_asf(corpus):
    take = formats.open(f"{corpus / 'cmu_01.asf'}?motion={corpus / 'cmu_01_01.amc'}")
    names = [j.name for j in take.read_header().skeleton.joints if not j.end_site]
    assert detect_scheme(names) == "cmu-asf"
    mapping = map_names(names)
    assert mapping["root"] == "Hips" and mapping["lhumerus"] == "LeftUpperArm"
    assert mapping["rtibia"] == "RightLowerLeg" and mapping["lclavicle"] == "LeftShoulder"
    assert humanoid.REQUIRED <= set(mapping.values())


def test_corpus_cmu_motionbuilder_bvh(corpus):
    names = _joint_names(corpus / "cmu_01_01_cgspeed_mb.bvh")
    assert detect_scheme(names) == "cmu-bvh"
    mapping = map_names(names)
    assert mapping["LowerBack"] == "Spine" and mapping["LeftArm"] == "LeftUpperArm"
    assert mapping["LeftLeg"] == "LeftLowerLeg" and "LHipJoint" not in mapping
    assert humanoid.REQUIRED <= set(mapping.values())


def test_corpus_mixamo(corpus):
    names = _joint_names(corpus / "mixamo_mixamorig_freebvh.bvh")
    assert detect_scheme(names) == "mixamo"
    mapping = map_names(names)
    assert mapping["mixamorig:Hips"] == "Hips"
    assert mapping["mixamorig:LeftShoulder"] == "LeftShoulder"
    assert mapping["mixamorig:LeftArm"] == "LeftUpperArm"
    assert mapping["mixamorig:RightHandPinky3"] == "RightLittleDistal"
    assert humanoid.REQUIRED <= set(mapping.values())


@pytest.mark.parametrize("name, scheme", [("biovision_example_blanklines.bvh", "biovision"),
                                          ("mocapbank_crlf_zxy.bvh", "biovision"),
                                          ("pymo_AV_8Walk_xyz.bvh", "mixamo"),
                                          ("mixamo_blender_keyframes_ft1.bvh", "mixamo")])
def test_corpus_humans_have_every_required_bone(corpus, name, scheme):
    names = _joint_names(corpus / name)
    assert detect_scheme(names) == scheme
    assert humanoid.REQUIRED <= set(map_names(names).values())


def test_corpus_non_human_maps_little(corpus):
    names = _joint_names(corpus / "fairmotion_sinusoidal_xyz_noendsite.bvh")
    assert map_names(names) == {}


def test_cmu_in_daz_names_is_cmu_daz_whatever_its_fingers():
    """cgspeed's Daz-friendly CMU skeleton: the Genesis table knows more of its names (the fingers,
    hands, shins, collars), the cmu-daz table knows its core bones (abdomen, lShldr, lForeArm,
    lThigh): detection counts the core bones first."""
    from tests.support.takes import daz_friendly_skeleton

    names = [j.name for j in daz_friendly_skeleton().joints if not j.end_site]
    assert detect_scheme(names) == "cmu-daz"
    scores = humanoid.scheme_scores(names)  # (core bones, names)
    assert scores["daz"][1] > scores["cmu-daz"][1]  # more names ...
    assert scores["cmu-daz"][0] == len(humanoid.CORE) > scores["daz"][0]  # ... fewer core bones
    mapping = map_names(names)
    assert {mapping[n] for n in ("lShldr", "rForeArm", "lThigh", "rShin", "abdomen", "hip")} == {
        "LeftUpperArm", "RightLowerArm", "LeftUpperLeg", "RightLowerLeg", "Spine", "Hips"}


def test_cmu_bvh_with_hand_index_names_is_cmu_bvh():
    """cgspeed's MotionBuilder-friendly CMU (and the Xia style dataset, on the same skeleton) names
    the fingers LeftHandIndex1, as Mixamo does: CMU's LowerBack still makes it cmu-bvh."""
    from tests.support.takes import cmu_like_skeleton

    names = [j.name for j in cmu_like_skeleton().joints if not j.end_site]
    assert detect_scheme(names) == "cmu-bvh"
    mapping = map_names(names)
    assert mapping["LowerBack"] == "Spine" and mapping["Spine"] == "Chest"
    assert mapping["LeftHandIndex1"] == "LeftIndexProximal"
