"""A VMC receiver as a Unity avatar is one: python-osc decodes, Unity's FK composes, nothing of ours.

What is ours here is only the humanoid hierarchy (``hal.humanoid.PARENTS``, Unity's) and the
quaternion-to-matrix formula (``formats.rotations``, the project's one home of it; the formula
is the same in left-handed axes: Unity's ``Quaternion * Vector3`` is that matrix). The datagrams
are parsed with python-osc's ``OscPacket`` (``hal.vmc`` builds its messages with python-osc's
builder, but its bundles by hand, and parses with its own wrapper; neither is used here).
"""

from __future__ import annotations

import numpy as np

from formats import rotations
from hal import humanoid

BONE = "/VMC/Ext/Bone/Pos"
ROOT = "/VMC/Ext/Root/Pos"
TIME = "/VMC/Ext/T"
FORWARD = np.array([0.0, 0.0, 1.0])  # where a Unity humanoid faces at rest
UNMIRROR = np.array([-1.0, 1.0, 1.0])  # Unity -> BVH axes (x mirrored), for positions


def osc_messages(datagram: bytes) -> list[tuple[str, list]]:
    """``[(address, arguments), ...]`` of one datagram, as python-osc parses it."""
    from pythonosc.osc_packet import OscPacket

    return [(m.message.address, list(m.message.params)) for m in OscPacket(datagram).messages]


def vmc_frames(datagrams) -> list[dict]:
    """Frames as a receiver that ends a frame at ``/VMC/Ext/T`` sees them:
    ``{"t": time, "root": (pos, quat) or None, "bones": {name: (pos (3,), quat xyzw (4,))}}``."""
    frames, current = [], {"root": None, "bones": {}}
    for d in datagrams:
        for address, args in osc_messages(d):
            if address == BONE:
                current["bones"][args[0]] = (np.array(args[1:4]), np.array(args[4:8]))
            elif address == ROOT:
                current["root"] = (np.array(args[1:4]), np.array(args[4:8]))
            elif address == TIME:
                current["t"] = float(args[0])
                frames.append(current)
                current = {"root": None, "bones": {}}
    return frames


def _matrix(quat_xyzw) -> np.ndarray:
    x, y, z, w = np.asarray(quat_xyzw, dtype=np.float64)
    return rotations.quat_to_matrix(np.array([w, x, y, z]))


def unity_fk(frame: dict) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{bone: (world position, world rotation matrix)}`` in Unity's axes, as a Transform
    hierarchy computes them: ``world = parent.world * (localPosition, localRotation)``, the
    root transform at the top, each bone under its nearest sent humanoid parent."""
    bones = frame["bones"]
    root_p, root_q = frame["root"] if frame.get("root") is not None else (np.zeros(3), (0, 0, 0, 1))
    top = (np.asarray(root_p, dtype=np.float64), _matrix(root_q))
    world: dict = {}

    def solve(bone):
        if bone not in world:
            parent = humanoid.nearest_parent(bone, bones)
            pp, pr = top if parent is None else solve(parent)
            p, q = bones[bone]
            world[bone] = (pp + pr @ np.asarray(p, dtype=np.float64), pr @ _matrix(q))
        return world[bone]

    for b in bones:
        solve(b)
    return world


def facing_angles(frames: list[dict], rate: float, window: float = 0.25, min_speed: float = 0.2):
    """Per frame, the angle in degrees (0..180) on the ground between where the avatar faces
    (its Hips' world rotation applied to Unity's forward, +Z) and where its Hips travel (over
    ``window`` seconds either side); frames moving slower than ``min_speed`` m/s left out."""
    worlds = [unity_fk(f)["Hips"] for f in frames]
    pos = np.array([p for p, _ in worlds])
    ahead = np.array([r @ FORWARD for _, r in worlds])
    k = max(1, int(round(window * rate)))
    travel = pos[2 * k:] - pos[:-2 * k]
    face = ahead[k:-k]
    t, f = travel[:, [0, 2]], face[:, [0, 2]]
    speed = np.linalg.norm(t, axis=1) / (2 * k / rate)
    cos = np.sum(t * f, axis=1) / (np.linalg.norm(t, axis=1) * np.linalg.norm(f, axis=1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))[speed >= min_speed]


def rest_pose_bvh(text: str, frames: int = 3) -> str:
    """A BVH's hierarchy with ``frames`` frames of its rest pose: every channel 0."""
    head = text.partition("MOTION")[0]
    channels = sum(int(line.split()[1]) for line in head.splitlines() if line.strip().startswith("CHANNELS"))
    rows = "\n".join(" ".join(["0"] * channels) for _ in range(frames))
    return f"{head}MOTION\nFrames: {frames}\nFrame Time: 0.0333333\n{rows}\n"


def receive_datagrams(sock, frames: int, timeout: float) -> list[bytes]:
    """Datagrams from a bound UDP socket until ``frames`` of them carry ``/VMC/Ext/T`` or
    ``timeout`` seconds pass (each wait at most 0.2 s)."""
    import time

    got, times = [], 0
    deadline = time.monotonic() + timeout
    sock.settimeout(0.2)
    while times < frames and time.monotonic() < deadline:
        try:
            data = sock.recv(65536)
        except TimeoutError:
            continue
        got.append(data)
        times += any(address == TIME for address, _ in osc_messages(data))
    return got


def avatar_offsets(rest: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """An avatar built in Unity from a figure's rest pose: each bone's local position, from
    its world position at rest in our axes (``{bone: (3,)}``), x mirrored; its rest rotation is
    the identity, as a Unity humanoid's is."""
    out = {}
    for bone, p in rest.items():
        parent = humanoid.nearest_parent(bone, rest)
        out[bone] = (p - (rest[parent] if parent else 0.0)) * UNMIRROR
    return out


def drive_avatar(offsets: dict[str, np.ndarray], frame: dict) -> dict[str, np.ndarray]:
    """World positions, in our axes, of an avatar with ``offsets`` (``avatar_offsets``) driven as
    a VMC receiver drives one: the sent rotations, the sent Hips position, its own bone offsets."""
    bones = {b: (frame["bones"][b][0] if b == "Hips" else offsets[b], q) for b, (_, q) in frame["bones"].items()}
    world = unity_fk({"root": frame.get("root"), "bones": bones})
    return {b: p * UNMIRROR for b, (p, _) in world.items()}
