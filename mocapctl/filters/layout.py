"""Where a skeleton's channels are, grouped for vectorised rotation maths.

Rotation channels are never treated as plain numbers by the filters: a
joint with three rotation channels is turned into quaternions, and back
into Euler angles in the joint's own channel order, on the branch nearest a
reference (the input frame) and without 360-degree jumps
(``formats.rotations.nearest_euler``, ``unwrap_degrees``). Joints with one
or two rotation channels (rare) are handled as unwrapped angles. This
module only says which columns are which.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class ChannelLayout:
    position_cols: np.ndarray  # (P,) columns of position channels
    rot_groups: list  # [(order, cols (G, 3))]: joints with three rotation channels, by order
    other_rot_cols: np.ndarray  # columns of joints with one or two rotation channels

    @classmethod
    def of(cls, skeleton) -> "ChannelLayout":
        starts = skeleton.channel_starts
        pos, other = [], []
        groups: dict[str, list] = {}
        for j, joint in enumerate(skeleton.joints):
            rot = []
            for k, name in enumerate(joint.channels):
                col = int(starts[j] + k)
                (pos if name.endswith("position") else rot).append(col)
            if len(rot) == 3:
                order = skeleton.rotation_order(j)
                groups.setdefault(order, []).append(rot)
            else:
                other.extend(rot)
        return cls(np.array(pos, dtype=np.int64),
                   [(o, np.array(c, dtype=np.int64).reshape(-1, 3)) for o, c in groups.items()],
                   np.array(other, dtype=np.int64))
