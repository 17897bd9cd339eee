"""Which way a walking figure faces and goes, from its joints' world positions (Y up).

``fk_positions`` runs ``mocapctl fk`` (in this process) on a file or on a
captured device and returns the joint names and the ``(F, J, 3)`` world
positions. The measures below work in the horizontal plane (x, z) and read
the joints by the names of the paper's 23-joint skeleton (``hal.skeletons``).
"""

from __future__ import annotations

import numpy as np

from tests.support.cli import main_cli
from tests.support.streams import read_back

UP = np.array([0.0, 1.0, 0.0])


def fk_positions(source: str) -> tuple[list[str], np.ndarray]:
    """``mocapctl fk SOURCE`` (a file), or ``mocapctl capture --device SOURCE | mocapctl fk``
    (a device URI such as ``synth:walk?frames=180``): joint names, world positions."""
    if source.startswith("synth:"):
        captured = main_cli("capture", "--device", source)
        assert captured.returncode == 0, captured.stderr
        done = main_cli("fk", "-", input=captured.stdout)
    else:
        done = main_cli("fk", source)
    assert done.returncode == 0, done.stderr
    header, _, _, positions, _ = read_back(done.stdout)
    return header.skeleton.names, positions


def _flat(v: np.ndarray) -> np.ndarray:
    """``v`` in the horizontal plane, of unit length (along the last axis)."""
    v = np.array(v, dtype=np.float64)
    v[..., 1] = 0.0
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


class Walk:
    """The measures of one take: each a horizontal unit vector or a per-frame array."""

    def __init__(self, names: list[str], positions: np.ndarray):
        self.p = {name: positions[:, i] for i, name in enumerate(names)}

    def left(self) -> np.ndarray:
        """Mean direction from the right hip to the left hip."""
        return _flat((self.p["LeftHip"] - self.p["RightHip"]).mean(axis=0))

    def facing_by_hips(self) -> np.ndarray:
        """Up crossed with left-to-right: where a Y-up right-handed figure with those hips faces."""
        return _flat(np.cross(UP, -self.left()))

    def toes(self, side: str) -> np.ndarray:
        """Mean direction from the ankle to the toe (its End Site)."""
        return _flat((self.p[f"{side}Ankle_End"] - self.p[f"{side}Ankle"]).mean(axis=0))

    def travel(self) -> np.ndarray:
        """The root's displacement over the take (not a unit vector)."""
        d = self.p["Hips"][-1] - self.p["Hips"][0]
        d[1] = 0.0
        return d

    def knee_lead(self, side: str) -> np.ndarray:
        """Per frame, how far the knee sits ahead (along ``facing_by_hips``) of the line
        from hip to ankle: positive for a knee that bends the way the figure faces."""
        middle = (self.p[f"{side}Hip"] + self.p[f"{side}Ankle"]) / 2
        return (self.p[f"{side}Knee"] - middle) @ self.facing_by_hips()

    def stance_slip(self) -> tuple[np.ndarray, np.ndarray]:
        """Per frame step, along ``facing_by_hips``: how the lower (stance) ankle moves
        relative to the root, and how far the root moves."""
        f = self.facing_by_hips()
        ankles = np.stack([self.p["LeftAnkle"], self.p["RightAnkle"]], axis=1)  # (F, 2, 3)
        stance = np.argmin(ankles[:, :, 1], axis=1)[:-1]
        rows = np.arange(stance.shape[0])
        relative = (ankles - self.p["Hips"][:, None]) @ f  # (F, 2)
        moved = np.diff(relative, axis=0)[rows, stance]
        root = np.diff(self.p["Hips"] @ f)
        return moved, root
