"""The VMC protocol (OSC over UDP, protocol.vmc.info): the messages, and poses to and from them.

VMC ("Virtual Motion Capture") sends a humanoid pose as OSC messages:

``/VMC/Ext/OK (int)loaded``, ``/VMC/Ext/T (float)time``,
``/VMC/Ext/Root/Pos (string)name (float)px py pz qx qy qz qw`` (the avatar's
root, in the world) and, per humanoid bone,
``/VMC/Ext/Bone/Pos (string)name (float)px py pz qx qy qz qw``: the bone's
local position and rotation relative to its parent in Unity's humanoid
hierarchy (``hal.humanoid.PARENTS``, the nearest bone that is sent).

Coordinates: Unity is left-handed, Y up, metres, and a humanoid at rest faces
+Z; ours (a BVH's) are right-handed, Y up, the figure at rest facing +Z. Ours
<-> Unity is the mirror of x, as BVH importers for Unity do it (emilianavt's
BVH Tools): a position ``(x, y, z)`` becomes ``(-x, y, z)``, a rotation ``R`` becomes
``M R M`` with ``M = diag(-1, 1, 1)`` (a quaternion ``(x, y, z, w)`` becomes
``(x, -y, -z, w)``). The figure keeps facing +Z, its left (our +x) is Unity's
-x, and a rotation of 0 (the rest pose) is Unity's identity. The same mirror
goes both ways, so VMC in is the exact inverse of VMC out.

This module is what ``mocapctl serve --listen osc://...?profile=vmc`` (out)
and the ``vmc://`` driver (in) share: :func:`local_pose` (a skeleton's world
transforms to VMC bone transforms), :func:`to_unity` / :func:`from_unity`,
:func:`encode_frame` (bundles of at most :data:`MAX_PACKET` bytes) and
:func:`decode_packet`. OSC messages are python-osc's to build and parse; bundles are
put together and taken apart here (``decode_packet`` by a bounded loop, for any datagram a
stranger sends), and :func:`check_messages` refuses what a VMC message cannot carry.
"""

from __future__ import annotations

import math

import numpy as np

from formats import rotations
from hal import humanoid

OK = "/VMC/Ext/OK"
TIME = "/VMC/Ext/T"
ROOT = "/VMC/Ext/Root/Pos"
BONE = "/VMC/Ext/Bone/Pos"
ROOT_NAME = "root"
DEFAULT_PORT = 39539  # where VMC receivers (performer -> marionette) listen
MAX_PACKET = 1472  # UDP payload on a 1500-byte Ethernet MTU: larger bundles are split
_BUNDLE_HEAD = 16  # "#bundle\0" and the time tag
MIRROR = np.diag([-1.0, 1.0, 1.0])  # ours <-> Unity: x mirrored


# ------------------------------------------------------------------ coordinates

def to_unity(position, matrix) -> tuple[np.ndarray, np.ndarray]:
    """Ours (right-handed) -> Unity (left-handed): position ``(..., 3)``, quaternion ``(..., 4)`` as
    ``(x, y, z, w)`` (Unity's order) of the rotation matrix ``(..., 3, 3)``."""
    p = np.asarray(position, dtype=np.float64) * (-1.0, 1.0, 1.0) + 0.0  # + 0.0: no -0.0 sent
    q = rotations.matrix_to_quat(MIRROR @ np.asarray(matrix, dtype=np.float64) @ MIRROR)
    return p, q[..., [1, 2, 3, 0]]


def from_unity(position, quat_xyzw) -> tuple[np.ndarray, np.ndarray]:
    """Unity -> ours: position ``(..., 3)`` and rotation matrix ``(..., 3, 3)`` of a quaternion
    ``(x, y, z, w)`` (normalised first)."""
    p = np.asarray(position, dtype=np.float64) * (-1.0, 1.0, 1.0)
    q = np.asarray(quat_xyzw, dtype=np.float64)[..., [3, 0, 1, 2]]
    return p, MIRROR @ rotations.quat_to_matrix(q) @ MIRROR


# ------------------------------------------------------------------ out: a pose as bone transforms

class BoneMap:
    """Which joints of a skeleton are sent as which humanoid bones, and their VMC parents.

    ``joints``: indices of the joints sent, ``bones``: their Unity names,
    ``parents``: for each, the index (into ``joints``) of its VMC parent or -1
    (the bone is sent relative to the root, i.e. in the world). ``skipped``:
    names of the joints that map to no bone (End Sites left out).
    """

    def __init__(self, skeleton):
        names = [j.name for j in skeleton.joints if not j.end_site]
        mapping = humanoid.map_names(names)
        order = [i for i, j in enumerate(skeleton.joints) if j.name in mapping]
        self.joints = np.array(order, dtype=np.int64)
        self.bones = [mapping[skeleton.joints[i].name] for i in order]
        self.skipped = [n for n in names if n not in mapping]
        present = set(self.bones)
        where = {b: k for k, b in enumerate(self.bones)}
        self.parents = [where.get(humanoid.nearest_parent(b, present), -1) for b in self.bones]


def local_pose(world_pos: np.ndarray, world_rot: np.ndarray, bones: BoneMap):
    """VMC bone transforms of one frame, in our axes: local positions ``(B, 3)`` and rotations
    ``(B, 3, 3)`` of the mapped joints relative to their VMC parents (the world for a bone
    without one). ``world_pos (J, 3)``, ``world_rot (J, 3, 3)``: forward kinematics."""
    p = world_pos[bones.joints]
    r = world_rot[bones.joints]
    parents = np.array(bones.parents, dtype=np.int64)
    has = parents >= 0
    pp = np.where(has[:, None], p[np.maximum(parents, 0)], 0.0)
    pr = np.where(has[:, None, None], r[np.maximum(parents, 0)], np.eye(3))
    prt = np.swapaxes(pr, -1, -2)
    local_r = prt @ r
    local_p = (prt @ (p - pp)[..., None])[..., 0]
    return local_p, local_r


# ------------------------------------------------------------------ OSC

def _message(address: str, args) -> bytes:
    from pythonosc.osc_message_builder import OscMessageBuilder

    builder = OscMessageBuilder(address)
    for a in args:
        builder.add_arg(a, "s" if isinstance(a, str) else "i" if isinstance(a, int) else "f")
    return builder.build().dgram


def _bundle(messages: list[bytes]) -> bytes:
    # an OSC bundle: "#bundle\0", time tag 1 ("immediately"), then each element size-prefixed
    out = [b"#bundle\0", (1).to_bytes(8, "big")]
    for m in messages:
        out.append(len(m).to_bytes(4, "big"))
        out.append(m)
    return b"".join(out)


def encode_frame(time: float, bones: list[str], positions, quats, loaded: int = 1,
                 max_packet: int = MAX_PACKET) -> list[bytes]:
    """One frame as OSC bundles of at most ``max_packet`` bytes each.

    The bone messages come first; the last bundle holds ``/VMC/Ext/Root/Pos``
    (the identity: bones without a parent are sent in the world),
    ``/VMC/Ext/T`` and ``/VMC/Ext/OK``, so a receiver that splits frames at
    ``/VMC/Ext/T`` sees each frame whole. Positions and quaternions are in
    Unity's axes already (:func:`to_unity`), ``(B, 3)`` and ``(B, 4)``.
    """
    positions = np.asarray(positions, dtype=np.float64).tolist()
    quats = np.asarray(quats, dtype=np.float64).tolist()
    messages = [_message(BONE, [name, *p, *q]) for name, p, q in zip(bones, positions, quats)]
    tail = [_message(ROOT, [ROOT_NAME, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
            _message(TIME, [float(time)]), _message(OK, [int(loaded)])]
    packets, current, size = [], [], _BUNDLE_HEAD
    for m in messages + tail:
        need = 4 + len(m)
        if current and size + need > max_packet:
            packets.append(current)
            current, size = [], _BUNDLE_HEAD
        current.append(m)
        size += need
    if current:
        packets.append(current)
    # the tail must close the frame: if it was split from the last bone bundle, that is fine,
    # as long as /VMC/Ext/T is in the final packet, which the order above guarantees
    return [_bundle(p) for p in packets]


_BUNDLE = b"#bundle\0"
MAX_DEPTH = 8  # bundles nested deeper are refused (VMC senders nest none; python-osc recursed)
_TYPE_TAGS = frozenset("ifdhsbTFNtrm[]")  # the argument types python-osc parses (it logs others)


def decode_packet(data: bytes) -> tuple[bool, list[tuple[str, list]]]:
    """``(is_bundle, [(address, arguments), ...])`` of one UDP datagram (nested bundles flattened,
    in the order they come: VMC senders send "immediately", and time tags are not waited for).

    ValueError, saying what is wrong, for a datagram that is not OSC: an element that is neither
    a message nor a bundle, a size that runs past the datagram, bundles nested deeper than
    :data:`MAX_DEPTH`, a type tag python-osc does not parse. The bundles are unpacked here, by a
    loop (python-osc's parser recurses, and logs through the root logger what it skips); each
    message is python-osc's to parse, once its type tags are known to be ones it parses.
    """
    if not data.startswith(_BUNDLE):
        return False, [_decode_message(data)]
    out = []
    stack = [_elements(data)]
    while stack:
        element = next(stack[-1], None)
        if element is None:
            stack.pop()
        elif element.startswith(_BUNDLE):
            if len(stack) >= MAX_DEPTH:
                raise ValueError(f"bundles nested more than {MAX_DEPTH} deep")
            stack.append(_elements(element))
        else:
            out.append(_decode_message(element))
    return True, out


def _elements(bundle: bytes):
    """The elements of one bundle (its size-prefixed contents, after the header and time tag)."""
    if len(bundle) < _BUNDLE_HEAD:
        raise ValueError("a bundle shorter than its header")
    i = _BUNDLE_HEAD
    while i < len(bundle):
        size = int.from_bytes(bundle[i:i + 4], "big", signed=True)
        if i + 4 > len(bundle) or size <= 0 or i + 4 + size > len(bundle):
            raise ValueError(f"a bundle element of size {size} at byte {i} of {len(bundle)}")
        yield bundle[i + 4:i + 4 + size]
        i += 4 + size


def _check_arrays(address: str, tags: str) -> None:
    """ValueError for OSC arrays (``[`` ... ``]``) nested deeper than :data:`MAX_DEPTH`: VMC
    sends none, and a list nested 30,000 deep cannot even be shown (RecursionError in its repr)."""
    from formats.errors import quote

    depth = 0
    for c in tags:
        depth += (c == "[") - (c == "]")
        if depth > MAX_DEPTH:
            raise ValueError(f"{quote(address, 40, marks=False)}: arrays nested more than "
                             f"{MAX_DEPTH} deep")


def _decode_message(dgram: bytes) -> tuple[str, list]:
    from pythonosc.osc_message import OscMessage
    from pythonosc.osc_message import ParseError as MessageError
    from pythonosc.parsing.osc_types import ParseError, get_string

    from formats.errors import quote

    if not dgram.startswith(b"/"):
        raise ValueError("neither an OSC message nor a bundle")
    try:
        address, i = get_string(dgram, 0)
        if i < len(dgram):
            tags, _ = get_string(dgram, i)
            unknown = set(tags[1:]) - _TYPE_TAGS
            if not tags.startswith(",") or unknown:
                raise ValueError(f"{quote(address, 40, marks=False)}: type tags {quote(tags, 20)} "
                                 "are not OSC's")
            _check_arrays(address, tags)
        message = OscMessage(dgram)
        return message.address, list(message.params)
    except (ParseError, MessageError, ValueError, IndexError, OverflowError) as e:
        raise ValueError(f"not an OSC message ({quote(e, 80, marks=False)})") from None


# ------------------------------------------------------------------ in: what a message may carry

MIN_QUAT = 1e-6  # a quaternion shorter than this is no rotation (a float32 unit one is 1 +- 1e-7)


def check_messages(messages: list[tuple[str, list]]) -> list[tuple[str, list]]:
    """The messages of one packet as the receiver reads them, or ValueError saying what one of
    them cannot carry. ``/VMC/Ext/Bone/Pos`` and ``/VMC/Ext/Root/Pos``: a name and seven finite
    numbers whose quaternion has a length (returned as floats, the quaternion normalised);
    ``/VMC/Ext/T``: a finite number (returned as a float). Other addresses pass unread (VMC
    has many: blend shapes, cameras, trackers)."""
    out = []
    for address, args in messages:
        if address in (BONE, ROOT):
            out.append((address, _transform(address, args)))
        elif address == TIME:
            out.append((address, [_number(address, args, 0)]))
        else:
            out.append((address, args))
    return out


def _number(address: str, args: list, k: int) -> float:
    from formats.errors import quote

    if k >= len(args):
        raise ValueError(f"{address} has {len(args)} arguments, not {k + 1}")
    v = args[k]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{address} argument {k + 1} is {quote(v, 20)}, not a number")
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"{address} argument {k + 1} is {v}, not a finite number")
    return v


def _transform(address: str, args: list) -> list:
    from formats.errors import quote

    if not args or not isinstance(args[0], str):
        raise ValueError(f"{address} argument 1 is {quote(args[0], 20) if args else 'missing'}, "
                         "not a name")
    values = [_number(address, args, k) for k in range(1, 8)]
    length = math.hypot(*values[3:])  # no overflow or underflow on the way
    if not length >= MIN_QUAT or not math.isfinite(length):
        raise ValueError(f"{address} {quote(args[0], 20)}: a quaternion of length {length:.3g}, "
                         "no rotation")
    return [args[0], *values[:3], *(v / length for v in values[3:])]
