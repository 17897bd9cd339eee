"""C3D files that tests write, shaped as other people's exporters shape them.

``vicon_cmu_style`` writes a C3D as Vicon's exporter wrote every file of the CMU
motion-capture database (``01_01.c3d``: 42 points, frames 40 to 2790 at 120 Hz, float
data of POINT:SCALE -0.05, no analog channels, ANALOG:RATE 600): the header's
analog-samples-per-frame word (header word 10) is 1, where ANALOG:RATE / POINT:RATE
makes it 5. The ``c3d`` library refuses such a file ("inconsistent analog rate! 1
header != 600.0 analog-fps / 120.0 point-fps"); ezc3d reads it.
"""

from __future__ import annotations

import struct
import warnings

import numpy as np

#: where the header keeps its analog samples per frame (bytes 18-19, word 10 counting from 1)
ANALOG_PER_FRAME_AT = 18


def points(frames: int, markers: int, seed: int = 0) -> np.ndarray:
    """``(frames, markers, 3)`` float32-exact positions (mm) to write."""
    rng = np.random.default_rng(seed)
    return rng.normal(0.0, 400.0, (frames, markers, 3)).astype(np.float32).astype(np.float64)


def write_c3d(path, positions: np.ndarray, labels, rate: float = 120.0, analog_rate: float = 0.0,
              first_frame: int = 1, units_per_point: bool = False, scale: float = -0.05) -> None:
    """``positions`` (NaN: not seen) as a float C3D through the ``c3d`` library's Writer, no
    analog channels; ``analog_rate``: its ANALOG:RATE; ``units_per_point``: POINT:UNITS as
    an array of one 4-character "mm" per point (as Optotrak writes it), else the one string."""
    import c3d

    frames, markers, _ = positions.shape
    writer = c3d.Writer(point_rate=rate, analog_rate=analog_rate, point_scale=scale, point_units="mm  ")
    writer.set_point_labels(list(labels))
    writer.set_start_frame(first_frame)
    if units_per_point:
        writer.point_group.add_str("UNITS", "Units", "mm  " * markers, 4, markers)
    per_frame = int(analog_rate / rate) if analog_rate else 0
    rows = []
    for f in range(frames):
        pts = np.zeros((markers, 5), np.float32)
        seen = np.isfinite(positions[f]).all(axis=1)
        pts[seen, :3] = positions[f, seen]
        pts[~seen, 3] = -1.0
        rows.append((pts, np.zeros((0, per_frame), np.float32)))
    writer.add_frames(rows)
    with open(path, "wb") as fp, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "No analog data found in file."
        writer.write(fp)


def vicon_cmu_style(path, frames: int = 4, markers: int = 3, seed: int = 0) -> np.ndarray:
    """A few frames of a CMU-database C3D (see the module): frames numbered from 40 at 120
    Hz, ANALOG:RATE 600, header word 10 set to 1. Returns the positions written."""
    pos = points(frames, markers, seed)
    pos[1, 0] = np.nan  # a point not seen
    write_c3d(path, pos, ["LBWT", "RBWT", "C7", "LFHD", "RFHD"][:markers] + [f"M{i}" for i in range(5, markers)],
              rate=120.0, analog_rate=600.0, first_frame=40)
    with open(path, "r+b") as fp:
        fp.seek(ANALOG_PER_FRAME_AT)
        fp.write(struct.pack("<H", 1))
    return pos


def number_frames_from_zero(path) -> None:
    """Make the header number the C3D's frames 0 to N - 1 (as read_NOTworking2.c3d does)
    and leave no TRIAL:ACTUAL_START_FIELD / ACTUAL_END_FIELD (the library's Writer always
    writes them, from 1: they are renamed, into parameters no reader looks for)."""
    raw = bytearray(open(path, "rb").read())
    first, last = struct.unpack_from("<HH", raw, 6)  # header words 4 and 5
    struct.pack_into("<HH", raw, 6, 0, last - first)
    for name in (b"ACTUAL_START_FIELD", b"ACTUAL_END_FIELD"):
        at = raw.find(name)
        raw[at:at + len(name)] = b"X" + name[1:]
    with open(path, "wb") as fp:
        fp.write(bytes(raw))
