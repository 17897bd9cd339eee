"""``asf:`` a CMU ASF skeleton with an AMC motion, played back as a mechanical device.

``asf:subject.asf?motion=take.amc`` reads both (``formats.asf_amc``) and
streams ZYX joint-angle channels that forward kinematics turns into the
ASF/AMC pose (docs/formats.md#asfamc). ``asf:take.amc`` finds the ASF beside
the AMC. A relative ``motion`` path is taken from the current folder if it
exists there, else from the ASF's folder. Lengths are in ``units`` (default
``in``: the CMU reading of ``:units length 0.45``; ``units=file`` keeps the
file's own numbers and declares no unit). AMC files carry no frame rate:
``rate`` (default 120, the CMU rate).
"""

from __future__ import annotations

import os

from hal.device import Device, Option, Setup
from hal.errors import DeviceError


class AsfDevice(Device):
    """A mechanical device emulated by an ASF/AMC pair (joint angles per frame)."""

    scheme = "asf"
    kind = "mechanical"
    description = "mechanical emulation: plays an ASF skeleton with its AMC motion (CMU database)"
    path_help = "an .asf file (with ?motion=take.amc) or an .amc file with its .asf beside it"
    options = (
        Option("motion", str, None, "the .amc file to play (relative: to the current folder, "
                                    "else the ASF's folder)"),
        Option("units", str, "in", "length unit of the stream", choices=("in", "mm", "cm", "m", "file")),
        Option("rate", float, 120.0, "frames per second (AMC files do not say)", minimum=1e-9),
    )

    def _open(self) -> Setup:
        if not self.path:
            raise DeviceError("asf: no file given (asf:SUBJECT.asf?motion=TAKE.amc)")
        if not os.path.isfile(self.path):
            raise DeviceError(f"{self.path}: no such file (device {self.uri})")
        motion = self.settings["motion"]
        if motion:
            beside = os.path.join(os.path.dirname(self.path), motion)
            if not os.path.isfile(motion) and not os.path.isabs(motion) and os.path.isfile(beside):
                motion = beside
            if not os.path.isfile(motion):
                raise DeviceError(f"{motion}: no such file (the motion of {self.uri})")
        from formats import asf_amc

        units = None if self.settings["units"] == "file" else self.settings["units"]
        self._motion = m = asf_amc.read(self.path, motion=motion, units=units,
                                        frame_rate=self.settings["rate"])
        return Setup(frame_rate=m.frame_rate, frame_count=m.frame_count, skeleton=m.skeleton,
                     units=m.units, description=f"ASF/AMC {self.path}"
                     + (f" + {motion}" if motion else ""),
                     extra={"frame_time": m.frame_time, "rotation_order": "ZYX"})

    def _frames(self, start: int):
        for row in self._motion.channels:
            yield row, None

    def _close(self) -> None:
        self._motion = None
