"""``aoa:`` the paper's optical emulation: an AOA marker file played back as a device.

``aoa:take.aoa`` streams each frame's marker positions. With
``?hierarchy=markers.bvh`` the BVH file's hierarchy is linked to the
markers as in the paper (marker i belongs to joint i, End Sites included):
the stream header then carries the skeleton too, and the marker and joint
counts must match. ``set_hierarchy(skeleton)`` does the same from code.
AOA files declare no units (``caps().units`` is None).
"""

from __future__ import annotations

import os

from hal.device import Device, Option, Setup
from hal.errors import DeviceError


class AoaDevice(Device):
    """An optical device emulated by an AOA file (marker positions per frame)."""

    scheme = "aoa"
    kind = "optical"
    description = "optical emulation: plays an AOA file's marker positions (paper, sec. IV)"
    path_help = "an .aoa file"
    options = (
        Option("hierarchy", str, None, "a BVH file whose joints the markers belong to, one each"),
    )

    def _open(self) -> Setup:
        if not self.path:
            raise DeviceError("aoa: no file given (aoa:FILE.aoa)")
        if not os.path.isfile(self.path):
            raise DeviceError(f"{self.path}: no such file (device {self.uri})")
        from formats import aoa

        self._take = aoa.read(self.path)
        skeleton = None
        hierarchy = self.settings["hierarchy"]
        if hierarchy:
            from formats import bvh

            if not os.path.isfile(hierarchy):
                raise DeviceError(f"{hierarchy}: no such file (the hierarchy of {self.uri})")
            skeleton = bvh.read_skeleton(hierarchy)[0]
        return self._setup_for(skeleton)

    def _setup_for(self, skeleton) -> Setup:
        take = self._take
        if skeleton is not None and len(skeleton) != take.marker_count:
            raise DeviceError(f"{self.path}: {take.marker_count} markers, but the hierarchy has "
                              f"{len(skeleton)} joints (End Sites included); marker i must be joint i")
        if skeleton is not None:
            names = list(skeleton.names)
        elif take.names:
            names = list(take.names)
        else:
            names = [f"M{i + 1}" for i in range(take.marker_count)]
        return Setup(frame_rate=take.frame_rate, frame_count=take.frame_count, skeleton=skeleton,
                     markers=names, units=take.units, streams_channels=False,
                     description=f"AOA file {self.path}")

    def _set_hierarchy(self, skeleton) -> Setup:
        return self._setup_for(skeleton)

    def _frames(self, start: int):
        for frame in self._take.positions:
            yield None, frame

    def _close(self) -> None:
        self._take = None
