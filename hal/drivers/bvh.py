"""``bvh:`` the paper's mechanical emulation: a BVH file played back as a device.

``bvh:walk.bvh`` opens the file, reads its hierarchy, frame time and frame
count (``formats.bvh.read_skeleton``), and streams the MOTION lines in
chunks (``formats.bvh.iter_chunks``), so memory stays bounded however long
the take. Channel values are passed on exactly as the file has them; BVH
files do not declare units, so ``caps().units`` is None.
"""

from __future__ import annotations

import os

from hal.device import Device, Option, Setup
from hal.errors import DeviceError


class BvhDevice(Device):
    """A mechanical device emulated by a BVH file (joint angles per frame)."""

    scheme = "bvh"
    kind = "mechanical"
    description = "mechanical emulation: plays a BVH file's joint angles (paper, sec. IV)"
    path_help = "a .bvh file"
    options = (
        Option("chunk", int, 256, "frames read from the file at a time", minimum=1),
    )

    def _open(self) -> Setup:
        if not self.path:
            raise DeviceError("bvh: no file given (bvh:FILE.bvh)")
        if not os.path.isfile(self.path):
            raise DeviceError(f"{self.path}: no such file (device {self.uri})")
        from formats import bvh

        skeleton, frame_time, count = bvh.read_skeleton(self.path)
        if not frame_time > 0:
            raise DeviceError(f"{self.path}: Frame Time must be positive to play it, got {frame_time!r}")
        return Setup(frame_rate=1.0 / frame_time, frame_count=count, skeleton=skeleton,
                     description=f"BVH file {self.path}",
                     extra={"frame_time": frame_time})

    def _frames(self, start: int):
        from formats import bvh

        _, _, _, chunks = bvh.iter_chunks(self.path, self.settings["chunk"])
        try:
            for block in chunks:
                for row in block:
                    yield row, None
        finally:
            close = getattr(chunks, "close", None)
            if close is not None:
                close()
