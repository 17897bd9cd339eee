"""``vmc://HOST:PORT``: receive the VMC protocol from a performer application (a VTuber's tracker).

Listens for OSC over UDP on HOST:PORT (default 127.0.0.1:39539, the port VMC
receivers use) and builds a mechanical take from it (``hal.vmc`` has the
protocol and the coordinates):

* the skeleton is Unity's humanoid, of the bones the first frame carries,
  named as received (``Hips``, ``LeftUpperArm``...; ``hal.humanoid``), each
  the child of its nearest received humanoid parent; offsets are the bones'
  local positions in that frame, in metres (``units`` "m"), in our
  right-handed axes (Unity's with x mirrored, ``hal.vmc``), declared Y up,
  +Z forward (where Unity's avatars face);
* ``Hips`` has position and rotation channels: its world transform, the
  root's (``/VMC/Ext/Root/Pos``) composed with its local one; every other
  bone three rotation channels (``Zrotation Xrotation Yrotation``), its local
  rotation;
* from a sender that sends ``/VMC/Ext/T``, a frame is every message up to
  and including the bundle (or message) that carries it, so a frame split
  over several bundles is whole, the first one too; from one that does not,
  a frame is a bundle (told apart by its second bundle naming the bones
  again: its first frame comes when its second does); a bone missing from a
  frame keeps its last rotation; the first frame is held until the second
  comes, and dropped if the second carries a bone or a root it lacks (a
  receiver that started midway through a frame: one split in three bundles,
  or one sent as bare messages);
* frame times are the sender's ``/VMC/Ext/T`` where it sends one (as sent,
  not rebased), else the receive clock from 0 at the first frame; the
  declared rate is measured over the first frames unless ``?rate=`` gives it.

Anyone can send to the port: a malformed packet (not OSC, bundles or arrays nested too deep, a
Bone/Root/T message without the finite numbers and the quaternion it needs:
``hal.vmc.check_messages``) is refused whole, and so is a frame timed before the last one
written (the stream's times never go back); both count in ``frames_dropped`` and
``dropped_note`` says what was refused. A sender whose time stays behind for a second (it
started again) ends the capture, ``stopped``, saying so.

The socket is bound when the device opens, and ``_open`` waits (``?timeout=``)
for the first frame, which names the bones. The device is live
(``realtime_capable`` False): frames come when the sender sends them.
"""

from __future__ import annotations

import math
import socket
import time
from collections import Counter, deque

import numpy as np

from formats.model import Joint, Skeleton
from hal import humanoid
from hal.device import Device, Header, Option
from hal.errors import DeviceError, DeviceUnavailableError
from hal.registry import resolve, split_host_port

ROOT_CHANNELS = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
BONE_CHANNELS = ("Zrotation", "Xrotation", "Yrotation")
ORDER = "ZXY"
_POLL = 0.1  # seconds: how soon a wait for packets notices stop()
_RATE_FRAMES = 10  # frames the rate is measured over
_RATE_WINDOW = 1.0  # seconds after the first frame to wait for them, at most
_BEHIND = 1.0  # seconds of frames timed before the last one written that end the capture


class _Assembler:
    """VMC messages in, whole frames out: ``(time or None, root, {bone: (pos, quat)})``.

    A sender that sends ``/VMC/Ext/T`` ends each frame with it, whether the frame is one
    bundle, several (bones first, then Root/T/OK, as our VMC out splits one) or bare messages.
    A sender that does not ends a frame with each bundle. Which of the two a bundled sender is
    shows only at its first ``/VMC/Ext/T``, or at a bundle that names a bone again with no T
    since: until then its bundles are held, so that its first frame, split or not, is whole.

    The first frame may be one joined midway (the receiver bound between two bundles of a
    frame split in three, or among the bare messages of one): the one rule for it is that it
    is held until the second, and dropped if the second carries a bone or a root it lacks,
    since the first frame names the take's bones.
    """

    def __init__(self):
        self.bones: dict[str, tuple] = {}
        self.root = None
        self.time = None
        self.uses_time = False  # the sender sends /VMC/Ext/T: frames end there
        self.by_bundle = False  # a bundled sender that named a bone twice with no T between
        self.first = None  # the first frame, until the second shows whether it is whole
        self.started = False  # the first frame was passed on (or dropped)

    def feed(self, bundled: bool, messages) -> list:
        from hal.vmc import BONE, ROOT, TIME

        frames = []
        if bundled and not (self.uses_time or self.by_bundle) and self._repeats(messages):
            self.by_bundle = True  # what is held was a frame of its own: no T is coming for it
            frames.append(self._take())
        for address, args in messages:  # checked already (hal.vmc.check_messages)
            if address == BONE:
                if args[0] in humanoid.PARENTS:  # another name is no humanoid bone: ignored
                    self.bones[args[0]] = (args[1:4], args[4:8])
            elif address == ROOT:
                self.root = (args[1:4], args[4:8])
            elif address == TIME:
                self.time = args[0]
                self.uses_time = True
                if not bundled:
                    frames.append(self._take())
        if bundled and (self.time is not None or self.by_bundle and not self.uses_time):
            frames.append(self._take())
        return self._start([f for f in frames if f[2]])

    def _start(self, frames: list) -> list:
        """``frames``, the first of all held back until the second comes, and dropped if it
        lacks a bone or the root that the second carries (a frame joined midway)."""
        if self.started or not frames:
            return frames
        if self.first is None:
            self.first, frames = frames[0], frames[1:]
            if not frames:
                return []
        first, self.first, self.started = self.first, None, True
        second = frames[0]
        midway = set(second[2]) - set(first[2]) or (first[1] is None and second[1] is not None)
        return frames if midway else [first, *frames]

    def _repeats(self, messages) -> bool:
        """Whether a bundle names a bone that the held messages carry already."""
        from hal.vmc import BONE

        return any(address == BONE and args[0] in self.bones for address, args in messages)

    def _take(self):
        frame = (self.time, self.root, self.bones)
        self.bones, self.time = {}, None  # the root stays until the sender moves it
        return frame


class VmcDevice(Device):
    """A VMC receiver (``vmc://HOST:PORT``): a performer's humanoid pose, frame by frame."""

    scheme = "vmc"
    kind = "mechanical"
    description = "VMC protocol receiver (OSC over UDP): a humanoid pose from a performer application"
    path_help = "//HOST:PORT to listen on (default 127.0.0.1:39539)"
    realtime_capable = False
    options = (
        Option("timeout", float, 30.0, "seconds to wait for the first frame (it names the bones)",
               minimum=0.001),
        Option("rate", float, None, "the frame rate to declare (default: measured over the first "
                                    "frames)", minimum=1e-3),
    )

    def _open(self) -> Header:
        from hal.vmc import DEFAULT_PORT

        path = self.path or f"127.0.0.1:{DEFAULT_PORT}"
        self.host, self.port = split_host_port(path, "vmc", DEFAULT_PORT)
        try:
            family, address = resolve(self.host, self.port)
        except DeviceUnavailableError as e:
            raise DeviceUnavailableError(f"vmc://{self.host}:{self.port}: {e}") from None
        self.sock = socket.socket(family, socket.SOCK_DGRAM)
        try:
            self.sock.bind(address)
        except OSError as e:
            self.sock.close()
            raise DeviceUnavailableError(f"vmc://{self.host}:{self.port}: cannot listen "
                                         f"({e.strerror or e})") from None
        self.sock.settimeout(_POLL)
        self.port = self.sock.getsockname()[1]
        self._assembler = _Assembler()
        self.refused: Counter = Counter()  # packets ("malformed") and frames ("time") refused
        self._last_refusal = ""  # the last one's sender and why
        self._pending: deque = deque()  # whole frames from one datagram, not yet taken
        self._early: deque = deque()  # frames received while opening, delivered first
        first = self._receive(time.monotonic() + self.settings["timeout"])
        if first is None:
            self.sock.close()
            raise DeviceUnavailableError(f"vmc://{self.host}:{self.port}: no VMC frame within "
                                         f"{self.settings['timeout']:g} s")
        self._early.append(first)
        rate = self.settings["rate"] or self._measure_rate(first)
        self._build(first[2])
        # Unity's Y up and +Z forward (where avatars face) is ours too: the mirror is x -> -x
        self.description = (f"VMC from {first[3][0]}:{first[3][1]} to vmc://{self.host}:{self.port}, "
                            f"{len(self._bones)} humanoid bones")
        return Header(kind=self.kind, frame_rate=rate, skeleton=self._skeleton, units="m", up="y",
                      forward="z")

    def _close(self) -> None:
        self.sock.close()

    def _receive(self, deadline: float):
        """The next whole frame ``(time, root, bones, sender, wall)``; None at ``deadline`` or stop."""
        from hal.vmc import check_messages, decode_packet

        while self._stop_request is None:
            if self._pending:
                return self._pending.popleft()
            if deadline is not None and time.monotonic() >= deadline:
                return None
            try:
                data, sender = self.sock.recvfrom(65536)
            except TimeoutError:
                continue
            except OSError:
                continue
            wall = time.time()
            try:
                bundled, messages = decode_packet(data)
                messages = check_messages(messages)
            except ValueError as e:  # not OSC, or not what a VMC message carries: refused, counted
                self._refuse("malformed", str(e), sender)
                continue
            self._pending.extend((t, root, bones, sender, wall)
                                 for t, root, bones in self._assembler.feed(bundled, messages))
        return None

    def _measure_rate(self, first) -> float:
        """Frames per second over the first frames (by /VMC/Ext/T if sent, else as received)."""
        stamps = [first[0] if first[0] is not None else first[4]]
        deadline = time.monotonic() + _RATE_WINDOW
        while len(stamps) < _RATE_FRAMES:
            frame = self._receive(deadline)
            if frame is None:
                break
            self._early.append(frame)
            stamps.append(frame[0] if frame[0] is not None else frame[4])
        steps = np.diff(np.array(stamps))
        steps = steps[steps > 0]
        if not len(steps):
            return 60.0
        return float(round(1.0 / float(np.median(steps)), 3))

    def _build(self, bones: dict) -> None:
        from hal.vmc import from_unity

        if "Hips" not in bones:
            raise DeviceError(f"vmc://{self.host}:{self.port}: the sender sent no Hips bone "
                              f"(bones: {', '.join(sorted(bones))})")
        present = set(bones)
        children: dict[str, list[str]] = {}
        for b in present - {"Hips"}:
            children.setdefault(humanoid.nearest_parent(b, present), []).append(b)
        order: list[str] = []
        stack = ["Hips"]
        while stack:
            b = stack.pop()
            order.append(b)
            stack.extend(sorted(children.get(b, ()), key=humanoid.BONES.index, reverse=True))
        index = {b: i for i, b in enumerate(order)}
        joints = []
        for b in order:
            if b == "Hips":
                joints.append(Joint(b, -1, (0.0, 0.0, 0.0), ROOT_CHANNELS))
            else:
                p, _ = from_unity(bones[b][0], bones[b][1])
                joints.append(Joint(b, index[humanoid.nearest_parent(b, present)],
                                    tuple(float(v) for v in p), BONE_CHANNELS))
        self._skeleton = Skeleton(tuple(joints))
        self._bones = order
        self._quats = np.array([[0.0, 0.0, 0.0, 1.0]] * len(order))  # the last rotation of each
        self._hips_pos = np.zeros(3)
        self._t0 = None

    def _channels(self, root, bones: dict) -> np.ndarray:
        from formats.rotations import matrix_to_euler
        from hal.vmc import from_unity

        for i, b in enumerate(self._bones):
            if b in bones:
                self._quats[i] = bones[b][1]
                if b == "Hips":
                    self._hips_pos = np.asarray(bones[b][0], dtype=np.float64)
        _, local = from_unity(np.zeros((len(self._bones), 3)), self._quats)
        hips_p, hips_r = from_unity(self._hips_pos, self._quats[0])
        with np.errstate(over="ignore", invalid="ignore"):  # a huge position: refused, not warned
            if root is not None:
                root_p, root_r = from_unity(root[0], root[1])
                hips_p = root_p + root_r @ hips_p
                hips_r = root_r @ hips_r
        local[0] = hips_r
        euler = matrix_to_euler(local, ORDER)
        return np.concatenate([hips_p, euler.reshape(-1)])

    def _frames(self, start: int):
        self.frames_dropped = sum(self.refused.values())  # those refused while opening too
        last, back = -math.inf, None  # the last time written; since when the sender's is behind it
        while True:
            frame = self._early.popleft() if self._early else self._receive(None)
            if frame is None:
                return
            t, root, bones, sender, wall = frame
            if t is None:  # no /VMC/Ext/T: the receive clock, from 0 at the first frame
                if self._t0 is None:
                    self._t0 = wall
                t = wall - self._t0
            if t < last:  # a datagram overtaken on the way, or a sender whose clock went back
                self._refuse("time", f"/VMC/Ext/T {t:g} is before the previous frame's ({last:g})",
                             sender)
                back = wall if back is None else back
                if wall - back >= _BEHIND:  # not one datagram late: the sender started again
                    self._end_source("stopped", f"the sender's time went back ({t:g} after {last:g}) "
                                                f"and stayed behind for {_BEHIND:g} s")
                    return
                continue
            back = None
            kept = self._quats.copy(), self._hips_pos.copy()
            channels = self._channels(root, bones)
            if not np.isfinite(channels).all():  # finite values whose transform overflowed
                self._quats, self._hips_pos = kept  # the bones keep their last good rotations
                self._refuse("malformed", "a transform too large to compute", sender)
                continue
            last = t
            yield channels, None, {"time": t, "wall": wall}

    def _refuse(self, kind: str, why: str, sender) -> None:
        """Count a packet (``malformed``) or a frame (``time``) refused, in ``frames_dropped`` too."""
        self.refused[kind] += 1
        self.frames_dropped += 1
        self._last_refusal = f"the last from {sender[0]}:{sender[1]}: {why}"

    def dropped_note(self) -> str | None:
        if not self.refused:
            return None
        parts = [f"{self.refused['malformed']} malformed packet{_s(self.refused['malformed'])}"
                 if self.refused["malformed"] else "",
                 f"{self.refused['time']} frame{_s(self.refused['time'])} with a time before the "
                 "previous frame's" if self.refused["time"] else ""]
        return f"refused {', '.join(p for p in parts if p)}; {self._last_refusal}"


def _s(n: int) -> str:
    return "" if n == 1 else "s"
