"""VMC out: ``osc://HOST:PORT?profile=vmc`` sends each frame as VMC bundles to that receiver.

Per frame: forward kinematics of the take's joint angles, lengths to metres
(from the take's declared units, else ``--from-units``), the take's axes
changed to Y up, +Z forward (from the header's ``up``/``forward``; a BVH has
them already), each humanoid bone's transform relative to its VMC parent
(``hal.vmc.local_pose``), mirrored into Unity's left-handed axes (x mirrored:
the rest pose is Unity's identity, the figure faces Unity's +Z as avatars do),
and sent as ``/VMC/Ext/Bone/Pos`` messages with ``/VMC/Ext/Root/Pos``,
``/VMC/Ext/T`` and ``/VMC/Ext/OK`` (``hal.vmc.encode_frame``; bundles over
1,472 bytes are split). Joints that map to no humanoid bone are skipped and
listed once on stderr. Like a slow client, the sender keeps only the latest
frames when it falls behind (counted).
"""

from __future__ import annotations

import asyncio
import errno
import socket
import time
from collections import deque

import numpy as np

from mocapctl.serve.errors import ServeError, ServeRuntimeError

QUEUE = 4  # frames waiting for the encoder before the oldest is dropped
#: send errors that lose a packet, not the endpoint: counted ("not sent"), even on the first
TRANSIENT = (errno.EAGAIN, errno.EWOULDBLOCK, errno.ENOBUFS, errno.EINTR, errno.ECONNREFUSED)


def _units_scale(header, from_units: str | None) -> float:
    from formats import units

    unit = header.units or from_units
    if unit is None:
        raise ServeError("VMC sends metres, and this take does not declare its length unit: "
                         "give --from-units (mm, cm, m or in)")
    try:
        return units.scale(unit, "m")
    except ValueError as e:
        raise ServeError(f"--from-units: {e}") from None


def _basis(header):
    """The change of basis from the take's axes to Y up, +Z forward (the BVH's, which the mirror
    x -> -x makes Unity's: Y up, avatars facing +Z); None if the take has them already, as a
    take that declares no axes does (the HAL's default, BVH's)."""
    from formats.conventions import resolve_axes
    from formats.rotations import change_of_basis

    up, forward = resolve_axes(None, None, header.up, header.forward)
    if (up, forward) == ("y", "z"):
        return None
    return change_of_basis(up, forward, "y", "z")


class VmcSender:
    """Frames in (``put``), VMC bundles out to ``(host, port)`` over UDP, on the event loop."""

    def __init__(self, header, host: str, port: int, from_units: str | None = None):
        from hal.vmc import BoneMap

        if header.skeleton is None or header.channel_count == 0:
            raise ServeError("osc://...?profile=vmc sends a humanoid's joint rotations: it needs a "
                             f"take with joint angles on a skeleton (this one is {header.kind})")
        self.header = header
        self.skeleton = header.skeleton
        self.bones = BoneMap(header.skeleton)
        if "Hips" not in self.bones.bones:
            raise ServeError("osc://...?profile=vmc: no joint of this skeleton maps to the humanoid "
                             f"Hips (joints: {', '.join(self.skeleton.names[:8])}...); see hal.humanoid")
        self.scale = _units_scale(header, from_units)
        self.basis = _basis(header)
        self.host, self.port = host, port
        self.where = f"osc://[{host}]:{port}" if ":" in host else f"osc://{host}:{port}"
        family, self.address = _reachable(host, port, self.where)
        self.sock = socket.socket(family, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.queue: deque = deque()
        self.event = asyncio.Event()
        self.ended = False
        self.frames = self.dropped = self.packets = self.errors = 0
        self.report = None  # the hub's log, set before the first frame
        self.fail = None  # the hub's way to end the session with an error, set with report
        self.failure: ServeRuntimeError | None = None
        self._started = time.monotonic()
        self.encode({"time": 0.0, "channels": np.zeros(self.skeleton.channel_count)})  # compile fk now

    def put(self, record: dict) -> None:
        if len(self.queue) >= QUEUE:
            self.queue.popleft()
            self.dropped += 1
        self.queue.append(record)
        self.event.set()

    def finish(self) -> None:
        self.ended = True
        self.event.set()

    def encode(self, record: dict) -> list[bytes]:
        """One frame record's VMC bundles."""
        from hal.kinematics import forward
        from hal.vmc import encode_frame, local_pose, to_unity

        channels = np.asarray(record["channels"], dtype=np.float64)[None]
        pos, rot = forward(self.skeleton, channels, rotations=True)
        pos, rot = pos[0] * self.scale, rot[0]
        if self.basis is not None:
            # new axes, not a turned figure: each frame conjugated, so the rest pose stays identity
            pos = pos @ self.basis.T
            rot = self.basis @ rot @ self.basis.T
        local_p, local_r = local_pose(pos, rot, self.bones)
        p, q = to_unity(local_p, local_r)
        return encode_frame(float(record["time"]), self.bones.bones, p, q)

    async def run(self) -> None:
        if self.report is not None and self.bones.skipped:
            self.report(f"vmc: joints with no humanoid bone, not sent: {', '.join(self.bones.skipped)}")
        while True:
            if not self.queue:
                if self.ended:
                    break
                self.event.clear()
                await self.event.wait()
                continue
            record = self.queue.popleft()
            if record.get("channels") is None:
                continue
            for packet in self.encode(record):
                try:
                    self.sock.sendto(packet, self.address)
                    self.packets += 1
                except OSError as e:  # a full socket buffer or an unreachable receiver: UDP loses it
                    if not self.packets and e.errno not in TRANSIENT:  # ... but never one sent
                        self.failure = ServeRuntimeError(f"{self.where}: cannot send there "
                                                         f"({e.strerror or e})")
                        break
                    self.errors += 1
            if self.failure is not None:
                break
            self.frames += 1
        self.sock.close()
        if self.failure is not None:
            if self.fail is not None:
                self.fail(self.failure)
        elif self.report is not None:
            self.report(self.summary())

    def summary(self) -> str:
        return (f"vmc to {self.where.removeprefix('osc://')}: {self.frames} frames in "
                f"{self.packets} bundles, {self.dropped} dropped, {self.errors} not sent")


def _reachable(host: str, port: int, where: str) -> tuple[int, tuple]:
    """The address family and socket address of ``host``:``port``, resolved once, and checked
    reachable without sending anything: a UDP socket connected there fails at once where no
    packet could go (a broadcast address, EACCES; no route, ENETUNREACH). ServeRuntimeError
    naming ``where`` if not."""
    from hal.errors import DeviceUnavailableError
    from hal.registry import resolve

    try:
        family, address = resolve(host, port)
    except DeviceUnavailableError as e:
        raise ServeRuntimeError(f"{where}: {e}") from None
    with socket.socket(family, socket.SOCK_DGRAM) as probe:
        try:
            probe.connect(address)
        except OSError as e:
            raise ServeRuntimeError(f"{where}: cannot send there ({e.strerror or e})") from None
    return family, address
