"""Where a skeleton's channels are, grouped for vectorised rotation maths.

Rotation channels are never treated as plain numbers by the filters: a
joint with three rotation channels is turned into quaternions
(``formats.rotations``), and back into Euler angles in the joint's own channel
order, on the same branch as a reference (the input frame) and without
360-degree jumps. Joints with one or two rotation channels (rare) are
handled as unwrapped angles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formats.rotations import continuous_euler, quat_to_euler


@dataclass
class ChannelLayout:
    position_cols: np.ndarray  # (P,) columns of position channels
    rot_groups: list  # [(order, cols (G, 3))]: joints with three rotation channels, by order
    rot_joints: list  # [(joint, order, cols (3,))] in joint order
    other_rot_cols: np.ndarray  # columns of joints with one or two rotation channels

    @classmethod
    def of(cls, skeleton) -> "ChannelLayout":
        starts = skeleton.channel_starts
        pos, other, joints = [], [], []
        groups: dict[str, list] = {}
        for j, joint in enumerate(skeleton.joints):
            rot = []
            for k, name in enumerate(joint.channels):
                col = int(starts[j] + k)
                (pos if name.endswith("position") else rot).append(col)
            if len(rot) == 3:
                order = skeleton.rotation_order(j)
                groups.setdefault(order, []).append(rot)
                joints.append((j, order, np.array(rot)))
            else:
                other.extend(rot)
        return cls(np.array(pos, dtype=np.int64),
                   [(o, np.array(c, dtype=np.int64).reshape(-1, 3)) for o, c in groups.items()],
                   joints, np.array(other, dtype=np.int64))


def other_branch(angles: np.ndarray) -> np.ndarray:
    """The second Euler triple of the same rotation: ``(a+180, 180-b, c+180)``."""
    a, b, c = angles[..., 0], angles[..., 1], angles[..., 2]
    return np.stack([a + 180.0, 180.0 - b, c + 180.0], axis=-1)


def euler_near(q: np.ndarray, order: str, ref: np.ndarray) -> np.ndarray:
    """Euler angles of quaternions ``q`` in ``order``, of the two branches and all
    whole turns the one nearest ``ref`` (degrees, same leading shape)."""
    a = quat_to_euler(q, order)
    b = other_branch(a)
    a = continuous_euler(ref, a)
    b = continuous_euler(ref, b)
    da = np.abs(a - ref).sum(axis=-1, keepdims=True)
    db = np.abs(b - ref).sum(axis=-1, keepdims=True)
    return np.where(db < da, b, a)


def chain_continuous(prev: np.ndarray | None, angles: np.ndarray) -> np.ndarray:
    """Shift angles ``(F, ...)`` by whole turns so each frame lies within 180 degrees
    of the one before, starting from ``prev`` (the frame before, or None).

    The same as applying ``formats.rotations.continuous_euler`` frame after frame.
    """
    if len(angles) == 0:
        return angles
    if prev is None:
        return np.unwrap(angles, period=360.0, axis=0)
    x = np.concatenate([np.asarray(prev)[None], angles], axis=0)
    return np.unwrap(x, period=360.0, axis=0)[1:]


def sign_continuous(prev: np.ndarray | None, q: np.ndarray) -> np.ndarray:
    """Flip quaternions ``(F, ..., 4)`` so consecutive ones lie in the same hemisphere
    (q and -q are the same rotation; a filter must not see the jump)."""
    if len(q) == 0:
        return q
    first = q[:1] if prev is None else np.asarray(prev)[None]
    x = np.concatenate([first, q], axis=0)
    dots = np.sum(x[1:] * x[:-1], axis=-1)
    signs = np.cumprod(np.where(dots < 0, -1.0, 1.0), axis=0)
    return q * signs[..., None]
