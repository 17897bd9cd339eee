"""``synth:`` a procedural walking figure on the paper's 23-joint skeleton; no file needed.

``synth:walk`` walks along +Z, the way the figure faces (Y up, its left at
+X, as a BVH figure stands): hip and knee flexion follow sinusoids (the knee
bends most early in the swing), the arms swing against the legs, the pelvis
twists, rolls and sways, the root bobs twice per stride and travels forward
at the stride length per cycle.
``synth:rest`` stands still in the rest pose. Frame ``i`` is the pose at time
``i / rate``, computed from the index alone, so output is deterministic and
a looped walk keeps walking instead of jumping back.

Lengths are in the skeleton's units (``hal.skeletons.UNITS``, "in").
"""

from __future__ import annotations

import math

import numpy as np

from hal.device import Device, Header, Option
from hal.errors import DeviceError
from hal.skeletons import REST_HEIGHT, UNITS, human23

MOTIONS = ("walk", "rest")
CHUNK = 256  # frames computed per numpy call


def _stride_length(hip_amplitude_deg: float, leg: float) -> float:
    """Two steps, each the chord the leg sweeps between its extreme angles."""
    return 2 * 2 * leg * math.sin(math.radians(hip_amplitude_deg))


HIP_MEAN, HIP_AMP = 8.0, 22.0
LEG = 17.5 + 15.5 + 3.5  # hip to sole
STRIDE = _stride_length(HIP_AMP, LEG)


def walk(skeleton, times: np.ndarray, cycle: float) -> np.ndarray:
    """``(len(times), C)`` channels of the walk on ``human23()`` at ``times`` (seconds)."""
    t = np.asarray(times, dtype=np.float64)
    phi = 2 * np.pi * t / cycle
    s, c = np.sin(phi), np.cos(phi)
    out = np.zeros((t.shape[0], skeleton.channel_count))
    starts = skeleton.channel_starts

    def put(joint: str, channel: str, values) -> None:
        j = skeleton.index(joint)
        out[:, starts[j] + skeleton.joints[j].channels.index(channel)] = values

    put("Hips", "Xposition", 1.0 * s)  # sway over the stance leg
    put("Hips", "Yposition", REST_HEIGHT - 0.4 * (1 - np.cos(2 * phi)))  # lowest with legs apart
    put("Hips", "Zposition", STRIDE / cycle * t)
    put("Hips", "Zrotation", 2.0 * s)  # roll
    put("Hips", "Xrotation", -1.0 * np.sin(2 * phi))  # pitch
    put("Hips", "Yrotation", -5.0 * s)  # twist: the hip of the swinging leg goes forward (+Z)
    # About X, a negative angle turns a bone that hangs down towards +Z (forward), a positive
    # one towards -Z (back); a bone that points up, the other way round.
    for side, ph in (("Left", phi), ("Right", phi + np.pi)):
        put(f"{side}Hip", "Xrotation", -(HIP_MEAN + HIP_AMP * np.sin(ph)))  # flexion: the thigh forward
        swing = np.maximum(0.0, np.sin(ph + 0.75 * np.pi))
        put(f"{side}Knee", "Xrotation", 3.0 + 55.0 * swing ** 2)  # the shin folds back
        put(f"{side}Ankle", "Xrotation", 5.0 * np.cos(ph))
    sign = {"Left": 1.0, "Right": -1.0}
    for side in ("Left", "Right"):
        arm = sign[side] * 14.0 * s  # against the leg of the same side (+: back)
        put(f"{side}Shoulder", "Xrotation", arm)
        put(f"{side}Shoulder", "Zrotation", sign[side] * 6.0)  # hands off the hips
        put(f"{side}Elbow", "Xrotation", -14.0 + 0.4 * arm)  # the forearm forward, more so in front
    put("Chest", "Xrotation", 3.0)  # a slight forward lean
    put("Chest", "Yrotation", 4.0 * s)  # shoulders twist against the pelvis
    put("Neck", "Yrotation", 1.0 * s)  # the head keeps looking ahead
    put("Head", "Xrotation", -0.5 * c)
    out += 0.0  # turns -0.0 into 0.0
    return out


def rest(skeleton, times: np.ndarray) -> np.ndarray:
    out = np.zeros((len(times), skeleton.channel_count))
    out[:, skeleton.channel_names.index("Hips.Yposition")] = REST_HEIGHT
    return out


class SynthDevice(Device):
    """A procedural mechanical device: joint angles of a walking (or standing) figure."""

    scheme = "synth"
    kind = "mechanical"
    description = "procedural walking figure on the paper's 23-joint skeleton (no file)"
    path_help = "the motion: walk or rest"
    options = (
        Option("frames", int, 240, "frames in one take", minimum=1),
        Option("rate", float, 60.0, "frames per second", minimum=1e-3),
        Option("cycle", float, 1.1, "seconds per stride (walk)", minimum=0.05),
    )

    def _open(self) -> Header:
        motion = self.path or "walk"
        if motion not in MOTIONS:
            raise DeviceError(f"synth: unknown motion {motion!r} (known: {', '.join(MOTIONS)})")
        self.motion = motion
        self._skeleton = human23()
        self.description = f"synthetic {motion} on the 23-joint human skeleton"
        return Header(kind=self.kind, frame_rate=self.settings["rate"], frame_count=self.settings["frames"],
                      skeleton=self._skeleton, units=UNITS, up="y", forward="z")

    def _frames(self, start: int):
        frames, rate = self.settings["frames"], self.settings["rate"]
        for lo in range(0, frames, CHUNK):
            n = min(CHUNK, frames - lo)
            times = (start + lo + np.arange(n)) / rate
            if self.motion == "walk":
                block = walk(self._skeleton, times, self.settings["cycle"])
            else:
                block = rest(self._skeleton, times)
            for row in block:
                yield row, None
