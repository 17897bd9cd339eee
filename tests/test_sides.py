"""Which side of the body a point is on, from its name: ``formats.conventions.sides_of``.

The one side rule, which render's colours, view's colours and every other user of
sides call. The tables hold each spelling labs write (issue 22, item 9) and real names
from the corpus's files; centre names must stay centre.
"""

import re

import pytest

import formats
from formats.conventions import CENTRE, LEFT, RIGHT, side_of, sides_of

L, C, R = LEFT, CENTRE, RIGHT


@pytest.mark.parametrize("name, side", [
    # prefixes L / R (Plug-in Gait, before an upper-case stem), L_ / R_, Left / Right, l / r
    ("LASI", L), ("RASI", R), ("LKNE", L), ("RKNE", R), ("LFHD", L), ("RBAK", R), ("LT1", L),
    ("L_IAS", L), ("R_IAS", R), ("L_Knee", L), ("R_SCAP", R), ("L.ASIS", L), ("R.Heel", R),
    ("l asis", L), ("r knee 1", R),
    ("LeftArm", L), ("RightUpLeg", R), ("LEFTHIP", L), ("left_hip", L), ("right_knee", R),
    ("lThigh", L), ("rShldr", R), ("lCollar", L), ("rForeArm", R), ("LHipJoint", L), ("RThumb", R),
    ("lhumerus", L), ("rfemur", R), ("lclavicle", L), ("lhand", L), ("lthumb", L), ("rtibia", R),
    ("ltoes_End", L), ("lknee", L), ("rankle", R),
    # suffixes _l / _r, .L / .R, l / r after an upper-case stem, Left / Right after a word
    ("femur_r", R), ("tibia_l", L), ("foot_r", R), ("hand.L", L), ("Hand.R", R), ("Foot_L", L),
    ("ASISl", L), ("ASISr", R), ("PSISl", L), ("HandLeft", L), ("ShoulderRight", R), ("HandR", R),
    # a subject or namespace prefix is removed first
    ("Daphnee:ASISr", R), ("Daphnee:ASISl", L), ("mixamorig:LeftHand", L), ("mixamorig:RightFoot", R),
    # in the middle of a name
    ("Bip01_L_Thigh", L), ("BN_Ear_R_01", R), ("BN_Ear_L_01", L), ("L_Foot", L), ("R.Knee", R),
    ("rFoot", R), ("Head", C), ("LeftToeBase_End", L), ("RShoulderTop", R),
    # centre: spines, heads, sternum and vertebrae markers, CMU's lowerback and root
    ("C7", C), ("STRN", C), ("CLAV", C), ("T10", C), ("SACR", C), ("V.Sacral", C), ("Top.Head", C),
    ("LowerBack", C), ("lowerback", C), ("lowerBack", C), ("lowerneck", C), ("Spine", C),
    ("Spine1", C), ("root", C), ("Root", C), ("rootJoint", C), ("head", C), ("Hips", C),
    ("Bip01_Pelvis", C), ("abdomen", C), ("chest", C), ("rear", C), ("L5", C), ("L3", C),
    ("sacrum", C), ("c7", C), ("STER", C), ("XIPH", C), ("pelvis", C), ("", C)])
def test_each_spelling_of_a_side(name, side):
    assert side_of(name) == side


def test_a_take_that_spells_sides_as_suffixes_keeps_its_other_one_letter_names_centre():
    # Vicon.c3d (pyomeca/ezc3d-testFiles): one arm of one subject, sides spelt ASISl/ASISr;
    # l/m are lateral/medial, r/u radial/ulnar, and LARM is the lower arm, not a left arm
    names = ["Daphnee:" + n for n in (
        "ASISr", "ASISl", "PSISr", "PSISl", "STERr", "STERl", "STER", "CLAVm", "CLAVl", "SCAPl",
        "SCAPm", "ARMl", "ARMm", "EPICl", "EPICm", "LARMm", "LARMl", "LARM_elb", "LARM_ant",
        "STYLr", "STYLr_up", "STYLu", "LASTC", "LATH", "WRIST")] + ["boite:gauche_ext"]
    sides = dict(zip(names, sides_of(names)))
    assert {n for n, s in sides.items() if s == L} == {"Daphnee:ASISl", "Daphnee:PSISl", "Daphnee:STERl"}
    assert {n for n, s in sides.items() if s == R} == {"Daphnee:ASISr", "Daphnee:PSISr", "Daphnee:STERr"}


def test_a_prefix_is_a_side_in_a_take_that_spells_it_so():
    # a Plug-in Gait pair beside suffixed names: the prefixes are sides again
    assert sides_of(["LASI", "RASI", "LARMm", "ASISl", "ASISr"]) == [L, R, L, L, R]
    # one arm's markers, all R-prefixed (OpenSim's dataWithEformat.trc): right, with no mirror
    assert sides_of(["RUA1", "RACR", "RFAsuperior", "LCLAV", "C7"]) == [R, R, R, L, C]
    # L1..L5 are lumbar vertebrae, unless the take has R1 too
    assert sides_of(["L1", "L5", "T10"]) == [C, C, C]
    assert sides_of(["L1", "R1"]) == [L, R]
    # lower-case names are sided where their mirror is in the take
    assert sides_of(["lmarker", "rmarker", "lowerback", "root"]) == [L, R, C, C]


def _names(path) -> list[str]:
    return list(formats.open(str(path)).read_header().names)


@pytest.mark.parametrize("file, left, right", [
    ("opensim_test_walking.c3d", 18, 18), ("ezc3d_FP_Type3.c3d", 17, 17), ("ezc3d/BTS.c3d", 8, 8),
    ("ezc3d/FP_Type1.c3d", 10, 10), ("opensim_gait10dof18musc_walk.trc", 19, 19),
    ("opensim/subject01_synthetic_marker_data.trc", 14, 14), ("cmu_01.asf", 15, 15),
    ("cmu_01_01_cgspeed_mb.bvh", 15, 15), ("mixamo_mixamorig_freebvh.bvh", 31, 31),
    ("truebones_elephant_idle1_allpos.bvh", 15, 15), ("mocapbank_crlf_zxy.bvh", 9, 9)])
def test_real_takes_have_as_many_left_points_as_right_ones(corpus, file, left, right):
    names = _names(corpus / file)
    sides = sides_of(names)
    assert (sides.count(L), sides.count(R)) == (left, right)


def test_the_corpus_centre_names_stay_centre(corpus):
    centre = {n for f in ("opensim_test_walking.c3d", "cmu_01.asf", "ezc3d/BTS.c3d",
                          "opensim_gait10dof18musc_walk.trc")
              for n, s in zip(_names(corpus / f), sides_of(_names(corpus / f))) if s == C}
    assert {"C7", "T10", "CLAV", "STRN", "root", "lowerback", "upperback", "thorax", "head",
            "c7", "sacrum", "V.Sacral", "Sternum", "Top.Head"} <= centre


def test_opensim_bodies_have_sides(corpus):
    osim = (corpus / "opensim" / "subject01_simbody.osim").read_text()
    bodies = re.findall(r'<Body name="([^"]+)"', osim)
    assert dict(zip(bodies, sides_of(bodies))) == {
        "ground": C, "pelvis": C, "torso": C, **{f"{b}_r": R for b in ("femur", "tibia", "talus", "calcn", "toes")},
        **{f"{b}_l": L for b in ("femur", "tibia", "talus", "calcn", "toes")}}
