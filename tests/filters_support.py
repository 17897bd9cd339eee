"""Helpers for the filter tests: streams built from arrays, streams read back into arrays."""

from __future__ import annotations

import io

import numpy as np

from formats.model import Joint, Skeleton
from mocapctl.filters.driver import run
from formats.stream import Header, StreamReader, StreamWriter, channels_array, positions_array

SKEL = Skeleton((
    Joint("Hips", -1, (0.0, 90.0, 0.0), ("Xposition", "Yposition", "Zposition",
                                         "Zrotation", "Xrotation", "Yrotation")),
    Joint("LeftUpLeg", 0, (10.0, 0.0, 0.0), ("Zrotation", "Xrotation", "Yrotation")),
    Joint("LeftFoot", 1, (0.0, -80.0, 0.0), ("Yrotation", "Xrotation", "Zrotation")),
    Joint("LeftFoot_End", 2, (0.0, -5.0, 10.0), (), end_site=True),
))


def mech_header(rate=120.0, count=None, skeleton=SKEL, units="cm", **kw):
    return Header(kind="mechanical", frame_rate=rate, source="test", frame_count=count,
                  units=units, skeleton=skeleton, **kw)


def marker_header(names, rate=100.0, count=None, units="mm"):
    return Header(kind="optical", frame_rate=rate, source="test", frame_count=count,
                  units=units, markers=list(names))


def stream_bytes(header, channels=None, positions=None, reason="complete", end=True) -> bytes:
    buf = io.BytesIO()
    w = StreamWriter(buf, header)
    n = len(channels) if channels is not None else len(positions)
    for i in range(n):
        rec = {"time": i / header.frame_rate}
        if channels is not None:
            rec["channels"] = np.asarray(channels[i], dtype=np.float64)
        if positions is not None:
            rec["positions"] = np.asarray(positions[i], dtype=np.float64)
        w.write(rec)
    if end:
        w.end(reason)
    return buf.getvalue()


def read_back(data: bytes):
    """(header, frames, channels or None, positions or None, end record)."""
    r = StreamReader(io.BytesIO(data), "<out>")
    frames = list(r)
    h = r.header
    ch = channels_array(frames, h.channel_count) if frames and "channels" in frames[0] else None
    pos = positions_array(frames, h.position_count) if frames and "positions" in frames[0] else None
    return h, frames, ch, pos, r.end


def through(make, data: bytes, batch: int = 256) -> bytes:
    """Run the filter ``make(header)`` over a stream in memory."""
    r = StreamReader(io.BytesIO(data), "<in>")
    out = io.BytesIO()
    run(make(r.header), r, out, batch)
    return out.getvalue()
