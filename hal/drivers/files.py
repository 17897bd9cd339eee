"""File playback: one :class:`FileDevice` over ``formats.open``, and the schemes it serves.

The paper emulates its devices with files: an optical system by playing an
AOA marker file, a mechanical one by playing a BVH. Every file format
``formats.open`` reads plays the same way here: ``_open`` reads the file's
header (``File.read_header``: hierarchy, rate, frame count, units, marker
names: BVH's and AOA's from the header alone, TRC's, CSV's and C3D's from a
first pass), ``_frames`` plays ``File.chunks`` (BVH, C3D, TRC, AOA and CSV a
block at a time, in bounded memory; ASF/AMC read whole). Values pass
through exactly as the file has them, in the units the file declares.

* ``bvh:walk.bvh`` joint angles (mechanical); ``?chunk=`` frames read at a time;
  ``?partial=yes`` (BVH, AOA, C3D): a file cut short plays the whole frames it holds;
* ``asf:subject.asf?motion=take.amc`` an ASF skeleton with an AMC motion
  (``asf:take.amc`` finds its ASF beside it); ``units``, ``rate`` as the format takes them;
* ``aoa:take.aoa`` marker positions (optical); ``?hierarchy=FILE`` links any
  file or stream with a skeleton to the markers, marker i to joint i (the
  paper's optical emulation), as does ``set_hierarchy(skeleton)``;
* ``trc:take.trc`` and ``c3d:trial.c3d`` named markers (optical; ``?hierarchy=`` too).
"""

from __future__ import annotations

import contextlib
import os

from hal.device import Device, Header, Option
from hal.errors import DeviceError, NotSupportedError


def _format_options(format_name: str) -> tuple[Option, ...]:
    """The options the format's reader takes, as device options (``asf:…?motion=``)."""
    from formats.registry import FORMATS

    return tuple(Option(o.name, o.type, o.default, o.help, minimum=1e-9 if o.type is float else None,
                        choices=o.choices) for o in FORMATS[format_name].options)


_HIERARCHY = Option("hierarchy", str, None,
                    "a file or stream with a skeleton whose joints the markers belong to, one each")
_CHUNK = Option("chunk", int, 256, "frames read from the file at a time", minimum=1)
_PARTIAL = Option("partial", str, "no", "yes: a file cut short (fewer frames than its header "
                                        "promises) plays the whole frames it holds", choices=("no", "yes"))


class FileDevice(Device):
    """A device emulated by a file of ``format_name`` (any format ``formats.open`` reads)."""

    format_name = ""
    path_help = "a file"

    def _open(self) -> Header:
        import formats
        from formats.errors import FormatError

        if not self.path:
            raise DeviceError(f"{self.scheme}: no file given ({self.scheme}:FILE)")
        if not os.path.exists(self.path):
            raise DeviceError(f"{self.path}: no such file (device {self.uri})")
        if os.path.isdir(self.path) or not (os.path.isfile(self.path) or _is_fifo(self.path)):
            what = "a folder" if os.path.isdir(self.path) else "a device"
            raise DeviceError(f"{self.path}: is {what}, not a file (device {self.uri})")
        reader_options = {o.name: self.settings[o.name] for o in self.options
                          if o not in (_HIERARCHY, _CHUNK, _PARTIAL) and self.settings[o.name] is not None}
        if self.settings.get("partial") == "yes":  # "no" is the reader's default: not in the source
            reader_options["partial"] = "yes"
        try:
            self._file = formats.open(self.path, format=self.format_name, **reader_options)
        except FormatError as e:
            raise DeviceError(f"{self.uri}: {e.message}") from None
        with self._cut_short():
            self._header = header = self._file.read_header()
        if not header.frame_rate > 0:
            raise DeviceError(f"{self.path}: the frame rate must be positive to play it, "
                              f"got {header.frame_rate!r}")
        hierarchy = self.settings.get("hierarchy")
        if hierarchy:
            if not os.path.isfile(hierarchy):
                raise DeviceError(f"{hierarchy}: no such file (the hierarchy of {self.uri})")
            return self._set_hierarchy(formats.read_hierarchy(hierarchy))
        return self._header_for(header.skeleton)

    def _header_for(self, skeleton) -> Header:
        """The file's header as this device plays it: its kind, and ``skeleton`` (a mechanical
        file's own; an optical one's markers' hierarchy, if any, whose joints name them)."""
        h = self._header
        if self.kind == "mechanical":
            markers = None
        else:
            markers = list(skeleton.names) if skeleton is not None else h.markers
        self.description = f"{self.format_name.upper()} file {self.path}"
        return h.replace(kind=self.kind, skeleton=skeleton, markers=markers)

    def _set_hierarchy(self, skeleton) -> Header:
        if self.kind == "mechanical":
            raise NotSupportedError(f"{self.scheme}: this device's hierarchy is fixed by its source "
                                    "(set_hierarchy is not supported)")
        count = self._header.position_count
        if len(skeleton) != count:
            raise DeviceError(f"{self.path}: {count} markers, but the hierarchy has "
                              f"{len(skeleton)} joints (End Sites included); marker i must be joint i")
        return self._header_for(skeleton)

    def _frames(self, start: int):
        """The file's frames, read ``chunk`` at a time (``formats.File.chunks``: in bounded
        memory for BVH, C3D, TRC, AOA and CSV; a file read ``partial=yes`` is read whole)."""
        from formats.model import Motion

        size = self.settings.get("chunk") or 256
        with self._cut_short():
            for take in self._file.chunks(size):
                channels = take.channels if isinstance(take, Motion) else None
                positions = take.positions
                for i in range(take.frame_count):
                    yield (None if channels is None else channels[i],
                           None if positions is None else positions[i])

    @contextlib.contextmanager
    def _cut_short(self):
        """A file cut short (``formats.TruncatedFileError``, exit 1) names this device, whose
        ``?partial=yes`` plays what it holds (the CLI's hint: ``mocapctl.messages``)."""
        from formats.errors import TruncatedFileError

        try:
            yield
        except TruncatedFileError as e:
            if _PARTIAL in self.options:
                e.device = self.uri
            raise

    def input_files(self) -> list[str]:
        """The file, the other of an ASF/AMC pair (``formats.File.paths``) and the hierarchy (with
        its own: a glTF's buffers)."""
        import formats

        self.init()
        hierarchy = self.settings.get("hierarchy")
        return self._file.paths + (formats.input_paths(hierarchy) if hierarchy else [])

    def _close(self) -> None:
        self._file = None


class BvhDevice(FileDevice):
    """A mechanical device emulated by a BVH file (joint angles per frame)."""

    scheme = format_name = "bvh"
    kind = "mechanical"
    description = "mechanical emulation: plays a BVH file's joint angles (paper, sec. IV)"
    path_help = "a .bvh file"
    options = (_CHUNK, _PARTIAL)


class AsfDevice(FileDevice):
    """A mechanical device emulated by an ASF/AMC pair (joint angles per frame)."""

    scheme = format_name = "asf"
    kind = "mechanical"
    description = "mechanical emulation: plays an ASF skeleton with its AMC motion (CMU database)"
    path_help = "an .asf file (with ?motion=take.amc) or an .amc file with its .asf beside it"
    options = _format_options("asf")

    def _open(self) -> Header:
        if self.path.lower().endswith(".amc"):
            self.format_name = "amc"
        return super()._open()


class AoaDevice(FileDevice):
    """An optical device emulated by an AOA file (marker positions per frame)."""

    scheme = format_name = "aoa"
    kind = "optical"
    description = "optical emulation: plays an AOA file's marker positions (paper, sec. IV)"
    path_help = "an .aoa file"
    options = (_PARTIAL, _HIERARCHY)


class TrcDevice(FileDevice):
    """An optical device emulated by a TRC marker table."""

    scheme = format_name = "trc"
    kind = "optical"
    description = "optical emulation: plays a TRC file's marker positions (OpenSim, Motion Analysis)"
    path_help = "a .trc file"
    options = (_HIERARCHY,)


class C3dDevice(FileDevice):
    """An optical device emulated by a C3D file's points (analog channels are not read)."""

    scheme = format_name = "c3d"
    kind = "optical"
    description = "optical emulation: plays a C3D file's points (analog channels not read)"
    path_help = "a .c3d file"
    options = (_PARTIAL, _HIERARCHY)


def _is_fifo(path: str) -> bool:
    """A named pipe (``bvh:<(zcat walk.bvh.gz)`` is one): read as it comes, like a file."""
    import stat

    return stat.S_ISFIFO(os.stat(path).st_mode)
