"""Generated BVH takes for the batch tests and bench: many distinct files, no corpus needed.

``cmu_like_bvh``: a take shaped like the CMU library's (cgspeed's BVH
conversion): 31 joints (Hips ... RThumb) and 7 End Sites, ZYX
rotations, 96 channels, at 120 Hz; ``frames`` frames of smooth motion that
``seed`` varies (sums of sines, amplitudes of a walk). Text with 6 decimals,
as bvh.dumps writes it.

``daz_friendly_bvh``: a take on the skeleton of cgspeed's "Daz-friendly" conversion of the
CMU library (hip, abdomen, chest, lCollar, lShldr, lForeArm, lThumb1 ... lPinky2, lButtock,
lThigh, lShin, lFoot: 43 joints, the fingers' two phalanges each), ZXY rotations, the same kind
of motion; a CMU take as DAZ names it.

``declared_z_up``: a motion re-expressed in a Z-up lab's axes and declared so
(the glTF and retarget tests: the same figure in the world).
"""

from __future__ import annotations

import dataclasses

import numpy as np

# name, parent, offset (CMU's, in its inches-like units)
_CMU = (
    ("Hips", None, (0, 0, 0)),
    ("LHipJoint", "Hips", (0, 0, 0)), ("LeftUpLeg", "LHipJoint", (1.36, -1.79, 0.84)),
    ("LeftLeg", "LeftUpLeg", (2.45, -6.73, 0)), ("LeftFoot", "LeftLeg", (2.56, -7.04, 0)),
    ("LeftToeBase", "LeftFoot", (0.16, -0.43, 2.32)), ("LeftToeBase_End", "LeftToeBase", (0, 0, 1.19)),
    ("RHipJoint", "Hips", (0, 0, 0)), ("RightUpLeg", "RHipJoint", (-1.31, -1.79, 0.84)),
    ("RightLeg", "RightUpLeg", (-2.54, -6.98, 0)), ("RightFoot", "RightLeg", (-2.57, -7.06, 0)),
    ("RightToeBase", "RightFoot", (-0.15, -0.41, 2.25)), ("RightToeBase_End", "RightToeBase", (0, 0, 1.21)),
    ("LowerBack", "Hips", (0, 0, 0)), ("Spine", "LowerBack", (0.03, 2.04, -0.19)),
    ("Spine1", "Spine", (0.05, 2.06, -0.1)), ("Neck", "Spine1", (0, 0, 0)),
    ("Neck1", "Neck", (-0.03, 1.59, 0.09)), ("Head", "Neck1", (-0.01, 1.59, -0.17)),
    ("Head_End", "Head", (0, 1.6, 0)),
    ("LeftShoulder", "Spine1", (0, 0, 0)), ("LeftArm", "LeftShoulder", (3.54, 0.9, -0.31)),
    ("LeftForeArm", "LeftArm", (4.95, 0, 0)), ("LeftHand", "LeftForeArm", (3.29, 0, 0)),
    ("LeftFingerBase", "LeftHand", (0, 0, 0)), ("LeftHandIndex1", "LeftFingerBase", (0.71, 0, 0)),
    ("LeftHandIndex1_End", "LeftHandIndex1", (0.57, 0, 0)),
    ("LThumb", "LeftHand", (0, 0, 0)), ("LThumb_End", "LThumb", (0.58, 0, 0.58)),
    ("RightShoulder", "Spine1", (0, 0, 0)), ("RightArm", "RightShoulder", (-3.38, 0.75, 0.1)),
    ("RightForeArm", "RightArm", (-5.05, 0, 0)), ("RightHand", "RightForeArm", (-3.42, 0, 0)),
    ("RightFingerBase", "RightHand", (0, 0, 0)), ("RightHandIndex1", "RightFingerBase", (-0.69, 0, 0)),
    ("RightHandIndex1_End", "RightHandIndex1", (-0.56, 0, 0)),
    ("RThumb", "RightHand", (0, 0, 0)), ("RThumb_End", "RThumb", (-0.58, 0, 0.58)),
)
ROOT_CHANNELS = ("Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation")
JOINT_CHANNELS = ("Zrotation", "Yrotation", "Xrotation")


def _skeleton(table, joint_channels=JOINT_CHANNELS, root_channels=ROOT_CHANNELS):
    from formats.model import Joint, Skeleton

    names = [n for n, _, _ in table]
    joints = []
    for name, parent, offset in table:
        end = name.endswith("_End")
        channels = root_channels if parent is None else (() if end else joint_channels)
        joints.append(Joint(name, -1 if parent is None else names.index(parent),
                            tuple(float(v) for v in offset), channels, end_site=end))
    return Skeleton(tuple(joints))


def cmu_like_skeleton():
    return _skeleton(_CMU)


def sine_motion(skeleton, frames: int, seed: int = 0, rate: float = 120.0):
    """Smooth motion of every channel of ``skeleton`` (sums of sines, amplitudes of a walk),
    the root walking along X at about 17 units high; ``seed`` varies it."""
    from formats.model import Motion

    rng = np.random.default_rng(seed)
    count = sum(len(j.channels) for j in skeleton.joints)
    t = np.arange(frames)[:, None] / rate
    freq = rng.uniform(0.3, 2.0, (1, count))
    phase = rng.uniform(0, 2 * np.pi, (1, count))
    amp = rng.uniform(2.0, 30.0, (1, count))
    channels = amp * np.sin(2 * np.pi * freq * t + phase)
    channels[:, 0] = 10.0 * t[:, 0]          # the root walks along X
    channels[:, 1] = 17.0 + channels[:, 1] / 20
    channels[:, 2] /= 10
    return Motion(skeleton, channels, 1.0 / rate)


def cmu_like_motion(frames: int = 2700, seed: int = 0, rate: float = 120.0):
    return sine_motion(cmu_like_skeleton(), frames, seed, rate)


def _daz_friendly_table():
    """(name, parent, offset) of the Daz-friendly CMU skeleton: the right side is the left mirrored."""
    fingers = {"Thumb": (1.2, -0.5, 3.4), "Index": (7.8, 0.9, 5.6), "Mid": (8.2, 1.2, 3.4),
               "Ring": (8.8, 0.5, 1.5), "Pinky": (8.3, 0.0, -0.5)}
    left = [("lCollar", "chest", (2.7, 19.3, -4.9)), ("lShldr", "lCollar", (8.8, -2.0, 1.5)),
            ("lForeArm", "lShldr", (28.2, -1.7, 0.5)), ("lHand", "lForeArm", (22.6, 0.8, 7.1))]
    for finger, offset in fingers.items():
        left += [(f"l{finger}1", "lHand", offset), (f"l{finger}2", f"l{finger}1", (2.8, -0.7, 1.5)),
                 (f"l{finger}2_End", f"l{finger}2", (1.9, -0.4, 1.0))]
    legs = [("lButtock", "hip", (8.8, 4.4, 1.2)), ("lThigh", "lButtock", (0.0, -1.7, -2.2)),
            ("lShin", "lThigh", (0.0, -36.8, 0.7)), ("lFoot", "lShin", (-0.7, -45.1, -5.1)),
            ("lFoot_End", "lFoot", (1.1, -3.7, 12.1))]

    def mirrored(rows):
        return [("r" + n[1:], p if p in ("chest", "hip") else "r" + p[1:], (-x, y, z)) for n, p, (x, y, z) in rows]

    return [("hip", None, (0, 0, 0)), ("abdomen", "hip", (0.0, 20.7, -0.7)), ("chest", "abdomen", (0.0, 11.7, -0.5)),
            ("neck", "chest", (0.0, 22.2, -2.2)), ("head", "neck", (-0.2, 7.1, 1.2)),
            ("leftEye", "head", (4.1, 8.0, 8.0)), ("leftEye_End", "leftEye", (1, 0, 0)),
            ("rightEye", "head", (-3.7, 8.0, 8.0)), ("rightEye_End", "rightEye", (1, 0, 0)),
            *mirrored(left), *left, *mirrored(legs), *legs]


def daz_friendly_skeleton():
    return _skeleton(_daz_friendly_table(), ("Zrotation", "Xrotation", "Yrotation"),
                     ("Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation"))


def daz_friendly_bvh(frames: int = 120, seed: int = 0, rate: float = 120.0) -> bytes:
    """The BVH text of a generated take on the Daz-friendly CMU skeleton (see the module doc)."""
    from formats import bvh

    return bvh.dumps(sine_motion(daz_friendly_skeleton(), frames, seed, rate), precision=6).encode()


def cmu_like_bvh(frames: int = 2700, seed: int = 0, rate: float = 120.0) -> bytes:
    """The BVH text of a generated CMU-shaped take (see the module doc)."""
    from formats import bvh

    return bvh.dumps(cmu_like_motion(frames, seed, rate), precision=6).encode()


def bvh_takes(folder, names, frames: int = 5) -> list:
    """Write a CMU-shaped take of ``frames`` frames (a seed each) as each of ``names`` in
    ``folder`` (made if need be): a library for a batch to run over. Their paths."""
    from pathlib import Path

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, name in enumerate(names):
        p = folder / name
        p.write_bytes(cmu_like_bvh(frames=frames, seed=i))
        paths.append(p)
    return paths


def declared_z_up(motion):
    """``motion`` (Y up, +Z forward) re-expressed in a Z-up lab's axes (-Y forward) and declared
    so: offsets, rotation channels and position channels turned; the same figure in the world."""
    from formats.model import Skeleton
    from formats.rotations import change_of_basis, euler_to_matrix, matrix_to_euler

    skel = motion.skeleton
    c = change_of_basis("y", "z", "z", "-y")
    zskel = Skeleton(tuple(dataclasses.replace(j, offset=tuple(c @ np.array(j.offset))) for j in skel.joints))
    ch = np.array(motion.channels, dtype=np.float64, copy=True)
    for j, joint in enumerate(skel.joints):
        rot = [skel.channel_starts[j] + k for k, n in enumerate(joint.channels) if n.endswith("rotation")]
        pos = [skel.channel_starts[j] + k for k, n in enumerate(joint.channels) if n.endswith("position")]
        if rot:
            order = skel.rotation_order(j)
            ch[:, rot] = matrix_to_euler(c @ euler_to_matrix(ch[:, rot], order) @ c.T, order)
        if pos:  # a full set of X, Y, Z position channels, as roots have
            ch[:, pos] = ch[:, pos] @ c.T
    return dataclasses.replace(motion, skeleton=zskel, channels=ch, up="z", forward="-y")
