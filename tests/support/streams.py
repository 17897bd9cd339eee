"""Small skeletons and takes made here, streams built from them, streams read back into arrays.

For the filters: ``mech_header`` / ``marker_header`` and ``stream_bytes(header,
channels, positions)``, ``through(make, data)`` (a filter over a stream in
memory) and ``read_back(data)``. For the renderer: ``tpose_skeleton``,
``swing_motion`` and their streams (``motion_stream_bytes``,
``marker_stream_bytes``).
"""

from __future__ import annotations

import io

import numpy as np

from formats.model import Joint, Motion, Skeleton
from formats.stream import Header, StreamReader, StreamWriter, channels_array, frame_records, positions_array
from mocapctl.filters.driver import run

SKEL = Skeleton((
    Joint("Hips", -1, (0.0, 90.0, 0.0), ("Xposition", "Yposition", "Zposition",
                                         "Zrotation", "Xrotation", "Yrotation")),
    Joint("LeftUpLeg", 0, (10.0, 0.0, 0.0), ("Zrotation", "Xrotation", "Yrotation")),
    Joint("LeftFoot", 1, (0.0, -80.0, 0.0), ("Yrotation", "Xrotation", "Zrotation")),
    Joint("LeftFoot_End", 2, (0.0, -5.0, 10.0), (), end_site=True),
))

ROOT6 = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
ROT3 = ("Zrotation", "Xrotation", "Yrotation")


def mech_header(rate=120.0, count=None, skeleton=SKEL, units="cm", **kw):
    return Header(kind="mechanical", frame_rate=rate, source="test", frame_count=count,
                  units=units, skeleton=skeleton, **kw)


def marker_header(names, rate=100.0, count=None, units="mm"):
    return Header(kind="optical", frame_rate=rate, source="test", frame_count=count,
                  units=units, markers=list(names))


def _floats(values):
    return None if values is None else np.asarray(values, dtype=np.float64)


def stream_bytes(header, channels=None, positions=None, reason="complete", end=True) -> bytes:
    """A stream of ``header`` and one frame a row of ``channels`` and/or ``positions``
    (NaN rows of positions are unseen markers)."""
    buf = io.BytesIO()
    w = StreamWriter(buf, header)
    for batch in frame_records(header.frame_rate, _floats(channels), _floats(positions)):
        w.write_all(batch)
    if end:
        w.end(reason)
    return buf.getvalue()


def read_back(data: bytes):
    """(header, frames, channels or None, positions or None, end record)."""
    r = StreamReader(io.BytesIO(data), "<out>")
    frames = list(r)
    h = r.header
    ch = channels_array(frames, h.channel_count) if frames and "channels" in frames[0] else None
    pos = positions_array(frames, h.position_count) if frames and "positions" in frames[0] else None
    return h, frames, ch, pos, r.end


def through(make, data: bytes, batch: int = 256) -> bytes:
    """Run the filter ``make(header)`` over a stream in memory."""
    r = StreamReader(io.BytesIO(data), "<in>")
    out = io.BytesIO()
    run(make(r.header), r, out, batch)
    return out.getvalue()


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


def motion_stream_bytes(motion: Motion, positions: bool = False, skeleton: bool = True,
                        frame_count: bool = True) -> bytes:
    """A mechanical stream of ``motion`` (with its world positions when asked)."""
    from hal.kinematics.reference import forward

    header = Header(kind="mechanical", frame_rate=motion.frame_rate, source="test:swing",
                    frame_count=motion.frame_count if frame_count else None, units=motion.units,
                    skeleton=motion.skeleton if skeleton else None)
    pos = forward(motion.skeleton, motion.channels) if positions else None
    return stream_bytes(header, motion.channels, pos)


def marker_stream_bytes(positions: np.ndarray, rate: float = 30.0, names=None) -> bytes:
    """An optical stream of ``positions`` (F, M, 3), in metres."""
    header = Header(kind="optical", frame_rate=rate, source="test:markers",
                    frame_count=len(positions), units="m",
                    markers=list(names) if names else [f"M{i}" for i in range(positions.shape[1])])
    return stream_bytes(header, positions=positions)
