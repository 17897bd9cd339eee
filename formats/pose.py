"""A skeleton's local transforms from its channels: what FK and every writer of poses share.

``local_translations`` and ``local_rotations`` turn a motion's ``(F, C)``
channel array into each joint's transform relative to its parent, by the
project's convention (``docs/kinematics.md``): rotation channels compose in
CHANNELS order (``Zrotation Xrotation Yrotation`` → Rz·Rx·Ry, column vectors,
degrees); a position channel replaces that axis of the OFFSET (``"replace"``,
Blender) or is added to it (``"add"``, three.js and the paper's Fig. 8).

``hal.kinematics`` builds forward kinematics on these; the glTF writer
(``formats.gltf``) writes them as node animation. ``channels`` must already be
``(frames, skeleton.channel_count)`` float64 (``hal.kinematics.check_channels``).
"""

from __future__ import annotations

import numpy as np

from formats.conventions import POSITION_MODES
from formats.rotations import axis_matrix, euler_to_matrix


def local_translations(skeleton, channels: np.ndarray, position_channels: str = "replace") -> np.ndarray:
    """``(F, J, 3)`` local translations: OFFSETs with position channels applied."""
    if position_channels not in POSITION_MODES:
        raise ValueError(f"position_channels must be one of {POSITION_MODES}")
    frames = channels.shape[0]
    t = np.broadcast_to(skeleton.offsets, (frames, len(skeleton), 3)).copy()
    starts = skeleton.channel_starts
    for j, joint in enumerate(skeleton.joints):
        for k, name in enumerate(joint.channels):
            if name.endswith("position"):
                axis = "XYZ".index(name[0])
                col = channels[:, starts[j] + k]
                if position_channels == "replace":
                    t[:, j, axis] = col
                else:
                    t[:, j, axis] += col
    return t


def local_rotations(skeleton, channels: np.ndarray) -> np.ndarray:
    """``(F, J, 3, 3)`` local rotation matrices from the rotation channels."""
    frames = channels.shape[0]
    rot = np.broadcast_to(np.eye(3), (frames, len(skeleton), 3, 3)).copy()
    starts = skeleton.channel_starts
    for j, joint in enumerate(skeleton.joints):
        cols = [starts[j] + k for k, name in enumerate(joint.channels) if name.endswith("rotation")]
        order = skeleton.rotation_order(j)
        if len(cols) == 3:
            rot[:, j] = euler_to_matrix(channels[:, cols], order)
        else:  # fewer than three rotation channels: multiply the ones present
            for axis_name, c in zip(order, cols):
                rot[:, j] = rot[:, j] @ axis_matrix("XYZ".index(axis_name), np.radians(channels[:, c]))
    return rot


def translated_joints(skeleton) -> list[int]:
    """The joints that have a position channel (whose translation moves)."""
    return [j for j, joint in enumerate(skeleton.joints) if any(c.endswith("position") for c in joint.channels)]


def rotated_joints(skeleton) -> list[int]:
    """The joints that have a rotation channel."""
    return [j for j, joint in enumerate(skeleton.joints) if any(c.endswith("rotation") for c in joint.channels)]
