"""The rest pose each side of a retarget declares: ``zero``, ``tpose`` or ``frame:N``.

* ``zero``: the hierarchy with every channel 0 (what the OFFSETs draw);
* ``frame:N``: frame N of the take (the CMU BVHs' frame 0 is a T-pose, while
  their zero pose has the legs 20 degrees apart);
* ``tpose``: the zero pose with the arms turned out sideways (horizontal)
  and the legs turned straight down, found from the joints' humanoid names
  (the upper and lower arm and leg of each side); everything else as in the
  zero pose. Needs those joints to be recognised (``mocapctl.retarget.maps``).
"""

from __future__ import annotations

import re

import numpy as np

from formats.rotations import matrix_to_euler

_FRAME = re.compile(r"^frame:(\d+)$")

# (bone, the next bone down the chain, where the bone points in a T-pose, in the HAL's axes:
# Y up, the figure facing +Z, so its left is +X)
TPOSE_BONES = (
    ("LeftUpperArm", "LeftLowerArm", (1.0, 0.0, 0.0)),
    ("LeftLowerArm", "LeftHand", (1.0, 0.0, 0.0)),
    ("RightUpperArm", "RightLowerArm", (-1.0, 0.0, 0.0)),
    ("RightLowerArm", "RightHand", (-1.0, 0.0, 0.0)),
    ("LeftUpperLeg", "LeftLowerLeg", (0.0, -1.0, 0.0)),
    ("LeftLowerLeg", "LeftFoot", (0.0, -1.0, 0.0)),
    ("RightUpperLeg", "RightLowerLeg", (0.0, -1.0, 0.0)),
    ("RightLowerLeg", "RightFoot", (0.0, -1.0, 0.0)),
)


def parse_pose(text: str) -> tuple[str, int | None]:
    """``"zero"`` -> ``("zero", None)``, ``"frame:12"`` -> ``("frame", 12)``; ValueError otherwise."""
    text = str(text).strip().lower()
    if text in ("zero", "tpose"):
        return text, None
    m = _FRAME.match(text)
    if m:
        return "frame", int(m.group(1))
    raise ValueError(f"a rest pose is zero, tpose or frame:N (N a frame index from 0), got {text!r}")


def tpose_channels(skeleton, canonical: dict[int, str], basis: np.ndarray) -> np.ndarray:
    """Channels ``(C,)`` of the T-pose of ``skeleton``: the zero pose with each bone of
    :data:`TPOSE_BONES` turned (least twist) to point where a T-pose points it.

    ``canonical``: joint index -> humanoid bone name; ``basis``: from the skeleton's
    axes to the HAL's. A ValueError when no arm or leg bone is recognised.
    """
    from hal.ik import min_rotation
    from hal.kinematics import forward

    index = {name: j for j, name in canonical.items()}
    todo = [(index[a], index[b], np.array(d)) for a, b, d in TPOSE_BONES if a in index and b in index]
    todo = [(j, k, d) for j, k, d in todo if len(skeleton.rotation_order(j)) == 3]
    if not todo:
        raise ValueError("tpose needs the arms or legs to be recognised by their names "
                         "(give --map, or a frame:N that is a T-pose)")
    channels = np.zeros(skeleton.channel_count)
    starts = skeleton.channel_starts
    for j, k, direction in sorted(todo):
        pos, rot = forward(skeleton, channels[None], rotations=True)
        bone = basis @ (pos[0, k] - pos[0, j])
        if not np.linalg.norm(bone) > 0:
            continue
        turn = basis.T @ min_rotation(bone, direction[None])[0] @ basis  # in the skeleton's axes
        p = skeleton.parents[j]
        parent = rot[0, p] if p >= 0 else np.eye(3)
        local = parent.T @ turn @ rot[0, j]
        cols = [starts[j] + c for c, name in enumerate(skeleton.joints[j].channels) if name.endswith("rotation")]
        channels[cols] = matrix_to_euler(local, skeleton.rotation_order(j))
    return channels
