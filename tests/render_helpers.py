"""A small skeleton and its streams, made here, for the renderer's tests."""

from __future__ import annotations

import io

import numpy as np

from formats.model import Joint, Motion, Skeleton
from formats.stream import Header, StreamWriter

ROOT6 = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
ROT3 = ("Zrotation", "Xrotation", "Yrotation")


def tpose_skeleton() -> Skeleton:
    """A 18-joint figure about 1.8 units tall in T-pose (all angles zero), facing +Z."""
    J = Joint
    return Skeleton((
        J("Hips", -1, (0, 0, 0), ROOT6),
        J("Spine", 0, (0, 0.2, 0), ROT3), J("Head", 1, (0, 0.3, 0), ROT3),
        J("Head_End", 2, (0, 0.15, 0), (), True),
        J("LeftArm", 1, (0.15, 0.25, 0), ROT3), J("LeftHand", 4, (0.45, 0, 0), ROT3),
        J("LeftHand_End", 5, (0.1, 0, 0), (), True),
        J("RightArm", 1, (-0.15, 0.25, 0), ROT3), J("RightHand", 7, (-0.45, 0, 0), ROT3),
        J("RightHand_End", 8, (-0.1, 0, 0), (), True),
        J("LeftUpLeg", 0, (0.1, 0, 0), ROT3), J("LeftLeg", 10, (0, -0.45, 0), ROT3),
        J("LeftFoot", 11, (0, -0.45, 0), ROT3), J("LeftFoot_End", 12, (0, 0, 0.12), (), True),
        J("RightUpLeg", 0, (-0.1, 0, 0), ROT3), J("RightLeg", 14, (0, -0.45, 0), ROT3),
        J("RightFoot", 15, (0, -0.45, 0), ROT3), J("RightFoot_End", 16, (0, 0, 0.12), (), True),
    ))


def swing_motion(frames: int = 12, rate: float = 30.0) -> Motion:
    """The T-pose skeleton swinging its legs (hip angle ±30°) and moving forward."""
    sk = tpose_skeleton()
    ch = np.zeros((frames, sk.channel_count))
    t = np.arange(frames) / rate
    ch[:, 1] = 0.9  # hips height
    ch[:, 2] = 0.5 * t  # forward along +Z
    starts = sk.channel_starts
    swing = 30.0 * np.sin(2 * np.pi * t)
    ch[:, starts[sk.index("LeftUpLeg")] + 1] = swing  # Xrotation
    ch[:, starts[sk.index("RightUpLeg")] + 1] = -swing
    return Motion(sk, ch, 1.0 / rate, units="m")


def stream_bytes(motion: Motion, positions: bool = False, skeleton: bool = True,
                 frame_count: bool = True) -> bytes:
    """A mechanical stream of ``motion`` (with positions added when asked)."""
    from hal.kinematics.reference import forward

    buf = io.BytesIO()
    header = Header(kind="mechanical", frame_rate=motion.frame_rate, source="test:swing",
                    frame_count=motion.frame_count if frame_count else None, units=motion.units,
                    skeleton=motion.skeleton if skeleton else None)
    w = StreamWriter(buf, header)
    pos = forward(motion.skeleton, motion.channels)
    for i in range(motion.frame_count):
        rec = {"time": i * motion.frame_time, "channels": motion.channels[i]}
        if positions:
            rec["positions"] = pos[i]
        w.write(rec)
    w.end()
    return buf.getvalue()


def marker_stream_bytes(positions: np.ndarray, rate: float = 30.0, names=None) -> bytes:
    buf = io.BytesIO()
    header = Header(kind="optical", frame_rate=rate, source="test:markers",
                    frame_count=len(positions), units="m",
                    markers=list(names) if names else [f"M{i}" for i in range(positions.shape[1])])
    w = StreamWriter(buf, header)
    for i, p in enumerate(positions):
        w.write({"time": i / rate, "positions": p})
    w.end()
    return buf.getvalue()
