"""Forward kinematics in plain numpy: the reference the numba kernels are tested against.

Convention (docs/kinematics.md): joint j's world transform is its parent's
world transform times ``T(t_j) · R_j``, where

* ``R_j`` is the product of the joint's rotation channels in the order the
  CHANNELS line lists them (``Zrotation Xrotation Yrotation`` → Rz·Rx·Ry,
  column vectors, degrees), identity without rotation channels;
* ``t_j`` is the joint's OFFSET, with each position channel *replacing* that
  axis (``position_channels="replace"``, what Blender's importer does for a
  full set and what files with 6 channels on every joint need), or *added* to
  it (``"add"``, three.js and the paper's Fig. 8).

Roots have the identity as parent transform. Positions are ``(F, J, 3)``.
"""

from __future__ import annotations

import numpy as np

from formats import pose
from hal.kinematics import check_channels


def local_translations(skeleton, channels: np.ndarray, position_channels: str = "replace") -> np.ndarray:
    """``(F, J, 3)`` local translations: OFFSETs with position channels applied (``formats.pose``)."""
    return pose.local_translations(skeleton, check_channels(skeleton, channels), position_channels)


def local_rotations(skeleton, channels: np.ndarray) -> np.ndarray:
    """``(F, J, 3, 3)`` local rotation matrices from the rotation channels (``formats.pose``)."""
    return pose.local_rotations(skeleton, check_channels(skeleton, channels))


def forward(skeleton, channels: np.ndarray, position_channels: str = "replace",
            rotations: bool = False):
    """World positions ``(F, J, 3)`` (and world rotations ``(F, J, 3, 3)`` if asked)."""
    t = local_translations(skeleton, channels, position_channels)
    r = local_rotations(skeleton, channels)
    pos = np.empty_like(t)
    wrot = np.empty_like(r)
    for j, p in enumerate(skeleton.parents):
        if p < 0:
            pos[:, j] = t[:, j]
            wrot[:, j] = r[:, j]
        else:
            pos[:, j] = pos[:, p] + np.einsum("fab,fb->fa", wrot[:, p], t[:, j])
            wrot[:, j] = wrot[:, p] @ r[:, j]
    return (pos, wrot) if rotations else pos
