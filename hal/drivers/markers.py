"""``trc:`` and ``c3d:``: marker files played back as optical devices.

``trc:walk.trc`` and ``c3d:trial.c3d`` read the whole file
(``formats.trc.read`` / ``formats.c3d.read``, both bulk numpy) and stream each
frame's marker positions, NaN for a marker not seen. Both formats declare
their units (TRC ``Units``, C3D ``POINT:UNITS``), which ``caps().units`` passes
on unchanged; marker names come from the file.
"""

from __future__ import annotations

import os

from hal.device import Device, Setup
from hal.errors import DeviceError


class _MarkerFileDevice(Device):
    kind = "optical"
    format_name = ""  # module in formats/

    def _open(self) -> Setup:
        if not self.path:
            raise DeviceError(f"{self.scheme}: no file given ({self.scheme}:FILE.{self.scheme})")
        if not os.path.isfile(self.path):
            raise DeviceError(f"{self.path}: no such file (device {self.uri})")
        import importlib

        reader = importlib.import_module(f"formats.{self.format_name}")
        self._take = take = reader.read(self.path)
        if not take.frame_rate > 0:
            raise DeviceError(f"{self.path}: frame rate must be positive to play it")
        extra = {k: v for k, v in take.metadata.items() if k in ("first_frame", "note")}
        return Setup(frame_rate=take.frame_rate, frame_count=take.frame_count, skeleton=None,
                     markers=list(take.names), units=take.units, streams_channels=False,
                     description=f"{self.format_name.upper()} file {self.path}", extra=extra)

    def _frames(self, start: int):
        for frame in self._take.positions:
            yield None, frame

    def _close(self) -> None:
        self._take = None


class TrcDevice(_MarkerFileDevice):
    """An optical device emulated by a TRC marker table."""

    scheme = "trc"
    format_name = "trc"
    description = "optical emulation: plays a TRC file's marker positions (OpenSim, Motion Analysis)"
    path_help = "a .trc file"


class C3dDevice(_MarkerFileDevice):
    """An optical device emulated by a C3D file's points (analog channels are not read)."""

    scheme = "c3d"
    format_name = "c3d"
    description = "optical emulation: plays a C3D file's points (analog channels not read)"
    path_help = "a .c3d file"
