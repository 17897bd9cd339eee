"""Built-in skeletons: the paper's 23-marker human hierarchy.

``human23()`` is the marker/joint hierarchy of the paper's experiment (its
Fig. 5 shows the BVH start, Fig. 6 the tree, Fig. 9 the AOA markers). The
offsets are derived from Fig. 9's first frame of absolute marker coordinates
(hips at height 36.5; knees 17.5 and ankles 15.5 below; shoulders 6.5 to the
side of the collars, which sit 19 above the chest). The head sizes (Neck to
Head 5, Head End Site 4) are a guess: Fig. 9 is cut off before those markers.
The lengths look like inches (a 67.5 tall figure), but the paper does not say,
so this module declares no units; callers that need one use ``UNITS``.

Joints are depth first as in a BVH file, End Sites included (named
``<parent>_End``), 23 in all, so marker i of the paper's AOA file is joint i.
The root has ``Xposition Yposition Zposition Zrotation Xrotation Yrotation``,
every other joint ``Zrotation Xrotation Yrotation``. The figure stands Y up
with its left at +X, so it faces +Z, as a right-handed figure (and a BVH
figure) does, and its feet's End Sites (the toes) point that way. Fig. 9's
toes point -Z (z -1.7 and -1.2, its left hip at +X): a mirror image of that,
or the paper's left and right are the viewer's; here the toes are turned to
match the hips.
"""

from __future__ import annotations

from formats.model import Joint, Skeleton

ROOT_CHANNELS = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
JOINT_CHANNELS = ("Zrotation", "Xrotation", "Yrotation")
REST_HEIGHT = 36.5  # the root's Yposition in the rest pose (Fig. 9: 36.508)
UNITS = "in"  # what the lengths most plausibly are; the paper does not say

# (name, parent name, offset); End Sites are named <parent>_End
_HUMAN23 = (
    ("Hips", None, (0.0, 0.0, 0.0)),
    ("LeftHip", "Hips", (5.0, 0.0, 0.0)),
    ("LeftKnee", "LeftHip", (0.0, -17.5, 0.0)),
    ("LeftAnkle", "LeftKnee", (0.0, -15.5, 0.0)),
    ("LeftAnkle_End", "LeftAnkle", (0.0, -3.5, 1.5)),
    ("RightHip", "Hips", (-5.0, 0.0, 0.0)),
    ("RightKnee", "RightHip", (0.0, -17.5, 0.0)),
    ("RightAnkle", "RightKnee", (0.0, -15.5, 0.0)),
    ("RightAnkle_End", "RightAnkle", (0.0, -3.5, 1.5)),
    ("Chest", "Hips", (0.0, 3.0, 0.0)),
    ("LeftCollar", "Chest", (0.0, 19.0, 0.0)),
    ("LeftShoulder", "LeftCollar", (6.5, 0.0, 0.0)),
    ("LeftElbow", "LeftShoulder", (0.0, -12.0, 0.0)),
    ("LeftWrist", "LeftElbow", (0.0, -9.5, 0.0)),
    ("LeftWrist_End", "LeftWrist", (0.0, -7.0, 0.0)),
    ("RightCollar", "Chest", (0.0, 19.0, 0.0)),
    ("RightShoulder", "RightCollar", (-6.5, 0.0, 0.0)),
    ("RightElbow", "RightShoulder", (0.0, -12.0, 0.0)),
    ("RightWrist", "RightElbow", (0.0, -9.5, 0.0)),
    ("RightWrist_End", "RightWrist", (0.0, -7.0, 0.0)),
    ("Neck", "Chest", (0.0, 19.0, 0.0)),
    ("Head", "Neck", (0.0, 5.0, 0.0)),
    ("Head_End", "Head", (0.0, 4.0, 0.0)),
)


def human23() -> Skeleton:
    """The paper's 23-joint human hierarchy (End Sites included), rest height 36.5."""
    names = [n for n, _, _ in _HUMAN23]
    joints = []
    for name, parent, offset in _HUMAN23:
        end = name.endswith("_End")
        if parent is None:
            channels = ROOT_CHANNELS
        else:
            channels = () if end else JOINT_CHANNELS
        joints.append(Joint(name, -1 if parent is None else names.index(parent), offset,
                            channels, end_site=end))
    return Skeleton(tuple(joints))
