"""Which module reads and writes which file format, by name and by extension.

Each format module offers ``read(path) -> Motion | MarkerTake`` and, when it
can write, ``write(obj, path, **options)``. ``holds`` says what ``read``
returns: ``"motion"`` (a skeleton with joint angles) or ``"markers"``
(marker positions). Modules are imported when first asked for.
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass


@dataclass(frozen=True)
class FileFormat:
    name: str
    extensions: tuple[str, ...]
    module: str
    holds: str  # "motion" | "markers"
    can_read: bool = True
    can_write: bool = True
    description: str = ""

    def load(self):
        return importlib.import_module(self.module)


FORMATS: dict[str, FileFormat] = {
    "bvh": FileFormat("bvh", (".bvh",), "formats.bvh", "motion",
                      description="Biovision hierarchy: skeleton + joint angles"),
    "aoa": FileFormat("aoa", (".aoa",), "formats.aoa", "markers",
                      description="Adaptive Optics marker positions"),
    "trc": FileFormat("trc", (".trc",), "formats.trc", "markers",
                      description="OpenSim / Motion Analysis marker table (tab-separated)"),
    "c3d": FileFormat("c3d", (".c3d",), "formats.c3d", "markers",
                      description="C3D biomechanics binary (points; analog not read)"),
    "csv": FileFormat("csv", (".csv",), "formats.csv", "markers",
                      description="positions table: time, <name>_x, <name>_y, <name>_z"),
    "asf": FileFormat("asf", (".asf",), "formats.asf_amc", "motion", can_write=False,
                      description="Acclaim skeleton (CMU); 'subject.asf?motion=take.amc' adds a motion"),
    "amc": FileFormat("amc", (".amc",), "formats.asf_amc", "motion", can_write=False,
                      description="Acclaim motion; its .asf is found beside it or given as "
                                  "'subject.asf?motion=take.amc'"),
}


def by_name(name: str) -> FileFormat:
    try:
        return FORMATS[name.lower()]
    except KeyError:
        known = ", ".join(sorted(FORMATS))
        raise KeyError(f"unknown format {name!r} (known: {known})") from None


def by_extension(path) -> FileFormat:
    ext = os.path.splitext(str(path))[1].lower()
    for fmt in FORMATS.values():
        if ext in fmt.extensions:
            return fmt
    known = ", ".join(e for f in FORMATS.values() for e in f.extensions)
    raise KeyError(f"cannot tell the format of {path!s} from its extension (known: {known}); "
                   "name it with --from/--to")
