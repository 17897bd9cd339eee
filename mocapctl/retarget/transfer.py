"""The maths of retargeting: world rotations moved from one skeleton to another.

For a target joint ``t`` mapped to a source joint ``s``, frame by frame::

    W_t = W_s · W_s,rest⁻¹ · W_t,rest

(world rotations; ``rest``: each side's declared rest pose), so the target
joint turns away from its rest pose as the source joint turns away from its
own. An unmapped target joint keeps its rest rotation relative to its parent.
The local rotation ``W_parent⁻¹ · W_t`` is then written in the target joint's
own rotation order, continuous along the frames (``formats.rotations``).

The target's root (the first joint with position channels) goes where the
source joint mapped to it goes, scaled by the ratio of hip heights: the
height of that joint above the lowest joint of each side's rest pose, along
each side's up axis. Scaling is about the origin, so a floor at height 0
stays at 0. Both sides' axes are their declared up/forward (none: Y up, +Z
forward); the source's are turned into the target's.

Plain numpy over whole batches of frames; the source's world rotations come
from ``hal.kinematics.forward`` (numba).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from formats import pose
from formats.model import Skeleton
from formats.rotations import change_of_basis, matrix_to_euler, nearest_euler, matrix_to_quat, unwrap_euler


@dataclass(frozen=True)
class Side:
    """A skeleton in its declared rest pose: what either side of a retarget is."""

    skeleton: Skeleton
    rest: np.ndarray  # (C,) the rest pose's channels
    up: str = "y"
    forward: str = "z"

    @property
    def basis(self) -> np.ndarray:
        """From this side's axes to the HAL's (Y up, +Z forward)."""
        return change_of_basis(self.up, self.forward, "y", "z")

    def rest_world(self) -> tuple[np.ndarray, np.ndarray]:
        """World positions ``(J, 3)`` and rotations ``(J, 3, 3)`` of the rest pose, in this side's axes."""
        from hal.kinematics import forward

        pos, rot = forward(self.skeleton, self.rest[None], rotations=True)
        return pos[0], rot[0]

    def height(self, joint: int) -> float:
        """How high ``joint`` stands above the lowest joint of the rest pose (along up)."""
        pos, _ = self.rest_world()
        up = pos @ (self.basis.T @ np.array([0.0, 1.0, 0.0]))
        return float(up[joint] - up.min())


def driver_joint(skeleton: Skeleton) -> int | None:
    """The joint whose position channels carry the figure through the world: the first one."""
    moved = pose.translated_joints(skeleton)
    return moved[0] if moved else None


@dataclass
class Retargeter:
    """Moves channel batches of ``source`` onto ``target``; ``pairs``: (target joint, source joint).

    ``root_source``: the source joint whose path the target's driver joint follows
    (default: the one mapped to it, else the source's first translated joint).
    """

    source: Side
    target: Side
    pairs: list[tuple[int, int]]
    root_source: int | None = None
    notes: list[str] = field(default_factory=list)

    def __post_init__(self):
        src, tgt = self.source.skeleton, self.target.skeleton
        self._to_target = self.target.basis.T @ self.source.basis  # source axes -> target axes
        _, s_rot = self.source.rest_world()
        _, t_rot = self.target.rest_world()
        c = self._to_target
        self._mapped = dict(self.pairs)  # target joint -> source joint
        # W_t = C W_s C^T · (C W_s,rest C^T)^T · W_t,rest = C W_s C^T · D_t
        self._d = {t: c @ s_rot[s].T @ c.T @ t_rot[t] for t, s in self.pairs}
        self._rest_local_rot = pose.local_rotations(tgt, self.target.rest[None])[0]
        self._rest_local_t = pose.local_translations(tgt, self.target.rest[None])[0]
        self.driver = driver_joint(tgt)
        if self.driver is not None and self.root_source is None:
            self.root_source = self._mapped.get(self.driver, driver_joint(src))
        self.ratio = 1.0
        if self.driver is not None and self.root_source is not None:
            hs = self.source.height(self.root_source)
            ht = self.target.height(self.driver)
            if hs > 0 and ht > 0:
                self.ratio = ht / hs
            else:
                self.notes.append("a rest pose has no height above its lowest joint: the root path is not scaled")
        self._slid = {t for t in pose.translated_joints(tgt) if t in self._mapped and t != self.driver}
        # a joint's world rotation is taken from the source only where its channels can say it
        self._turned = {t for t in self._mapped if len(tgt.rotation_order(t)) == 3}
        partial = [tgt.names[t] for t in self._mapped if 0 < len(tgt.rotation_order(t)) < 3]
        if partial:
            self.notes.append("joints with fewer than three rotation channels keep their rest rotation: "
                              + ", ".join(partial))
        self._prev: np.ndarray | None = None  # the last frame's target channels (continuity)

    def world(self, channels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Target world positions ``(F, J, 3)`` and rotations ``(F, J, 3, 3)`` for source channels
        ``(F, C_s)``, in the target's axes (the pose :meth:`apply` writes channels for)."""
        from hal.kinematics import forward

        tgt = self.target.skeleton
        c = self._to_target
        s_pos, s_rot = forward(self.source.skeleton, channels, rotations=True)
        frames, n = channels.shape[0], len(tgt)
        s_local = None
        rot = np.empty((frames, n, 3, 3))
        pos = np.empty((frames, n, 3))
        for j, p in enumerate(tgt.parents):
            if j in self._turned:
                rot[:, j] = c @ s_rot[:, self._mapped[j]] @ c.T @ self._d[j]
            else:
                rot[:, j] = (rot[:, p] if p >= 0 else np.eye(3)) @ self._rest_local_rot[j]
            if j == self.driver and self.root_source is not None:
                pos[:, j] = self.ratio * (s_pos[:, self.root_source] @ c.T)
            elif j in self._slid:  # a mapped joint with position channels: the source's translation, scaled
                if s_local is None:
                    s_local = pose.local_translations(self.source.skeleton, channels)
                t = self.ratio * (s_local[:, self._mapped[j]] @ c.T)
                pos[:, j] = pos[:, p] + np.einsum("fab,fb->fa", rot[:, p], t) if p >= 0 else t
            else:
                pos[:, j] = (pos[:, p] + rot[:, p] @ self._rest_local_t[j]) if p >= 0 else self._rest_local_t[j]
        return pos, rot

    def apply(self, channels: np.ndarray) -> np.ndarray:
        """Target channels ``(F, C_t)`` for source channels ``(F, C_s)``; batches in order
        (the angles stay continuous from the last frame of the previous batch)."""
        tgt = self.target.skeleton
        pos, rot = self.world(channels)
        frames = channels.shape[0]
        out = np.broadcast_to(self.target.rest, (frames, tgt.channel_count)).copy()
        starts = tgt.channel_starts
        for j, joint in enumerate(tgt.joints):
            p = tgt.parents[j]
            if j in self._turned:
                local = rot[:, j] if p < 0 else np.swapaxes(rot[:, p], -1, -2) @ rot[:, j]
                cols = [starts[j] + k for k, name in enumerate(joint.channels) if name.endswith("rotation")]
                order = tgt.rotation_order(j)
                if self._prev is not None:
                    first = nearest_euler(matrix_to_quat(local[:1]), order, self._prev[cols])
                else:
                    first = matrix_to_euler(local[:1], order)
                angles = unwrap_euler(np.concatenate([first, matrix_to_euler(local[1:], order)]))
                out[:, cols] = angles
            if (j == self.driver and self.root_source is not None) or j in self._slid:
                t = pos[:, j] if p < 0 else np.einsum("fba,fb->fa", rot[:, p], pos[:, j] - pos[:, p])
                for k, name in enumerate(joint.channels):
                    if name.endswith("position"):
                        out[:, starts[j] + k] = t[:, "XYZ".index(name[0])]
        if frames:
            self._prev = out[-1].copy()
        return out
