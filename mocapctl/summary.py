"""What a motion file or frame stream holds, in numbers: what ``mocapctl info`` prints.

``summarize(path)`` opens any input ``formats.open`` knows (a stream, ``-``,
``walk.bvh``, ``take.c3d``, ``subject.asf?motion=take.amc``, a file whose
format only its contents tell); ``summarize_motion``, ``summarize_take`` and
``summarize_stream`` do the work for a Motion, a MarkerTake and a stream
reader. All return the same plain dict (JSON-ready, the ``--json`` output):

    source, format, kind, frames, declared_frames, frame_rate, frame_time,
    duration (frames / frame_rate, seconds), units, joints (End Sites
    included), end_sites, channels (values per frame; 0 for a stream whose
    frames carry none, like an optical one with a hierarchy), rotation_orders ({"ZXY": joints}),
    markers, missing_positions (null [x, y, z] entries), bounding_box
    ({"min": [x, y, z], "max": [x, y, z]} over every position seen, or null
    when there are no positions), end_reason (streams: "complete",
    "stopped", "interrupted" or "truncated"; files: null), joint_names
    (the skeleton's joints in order, End Sites included; [] without one),
    marker_names (the markers' names in order; [] without markers, null
    when the file does not name them), up and forward (the axes the source
    declares, null when it does not say), zero_placeholders (TRC ``0 0 0``
    triples: read as missing, counted in missing_positions too, or kept with
    ``?zeros=keep``; 0 for other formats), notes (what the reader remarked, one
    line each: a TRC Time column that overruled its DataRate, a C3D's axes).

No click here: the command module only prints.
"""

from __future__ import annotations

from collections import Counter

from mocapctl.messages import printable

CHUNK = 512  # stream frames converted to arrays at a time


def _base(source: str, fmt: str, kind: str, frame_rate: float, skeleton, markers, units,
          up=None, forward=None) -> dict:
    orders = Counter()
    if skeleton is not None:
        for i in range(len(skeleton)):
            order = skeleton.rotation_order(i)
            if order:
                orders[order] += 1
    return {
        "source": source, "format": fmt, "kind": kind, "frames": 0, "declared_frames": None,
        "frame_rate": float(frame_rate) if frame_rate else None,
        "frame_time": 1.0 / frame_rate if frame_rate else None, "duration": None,
        "units": units,
        "joints": 0 if skeleton is None else len(skeleton),
        "end_sites": 0 if skeleton is None else sum(j.end_site for j in skeleton.joints),
        "channels": 0 if skeleton is None else skeleton.channel_count,
        "rotation_orders": dict(sorted(orders.items())),
        "markers": 0 if markers is None else len(markers),
        "missing_positions": 0, "bounding_box": None, "end_reason": None,
        "joint_names": [] if skeleton is None else list(skeleton.names),
        "marker_names": [] if markers is None else (None if None in markers else list(markers)),
        "up": up, "forward": forward, "zero_placeholders": 0, "notes": [],
    }


def _finish(out: dict, frames: int) -> dict:
    out["frames"] = frames
    if out["frame_rate"]:
        out["duration"] = frames / out["frame_rate"]
    return out


class _Box:
    """Running min/max over position arrays with NaN for missing."""

    def __init__(self):
        self.lo = self.hi = None
        self.missing = 0

    def add(self, positions) -> None:
        import numpy as np

        pts = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        seen = ~np.isnan(pts).any(axis=1)
        self.missing += int((~seen).sum())
        pts = pts[seen]
        if pts.size == 0:
            return
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        self.lo = lo if self.lo is None else np.minimum(self.lo, lo)
        self.hi = hi if self.hi is None else np.maximum(self.hi, hi)

    def into(self, out: dict) -> None:
        out["missing_positions"] = self.missing
        if self.lo is not None:
            out["bounding_box"] = {"min": [float(v) for v in self.lo], "max": [float(v) for v in self.hi]}


def summarize(path) -> dict:
    """The summary of the input at ``path`` (see the module doc): a stream is read
    frame by frame, a file as its chunks (``File.chunks``: BVH, C3D, TRC, AOA, CSV a block at a
    time, any other file read whole and cut).

    ``formats.FormatError`` when the format cannot be told or the file is bad; a
    truncated stream raises ``TruncatedStreamError`` with the summary of what
    arrived in its ``summary`` attribute.
    """
    import formats
    from formats.model import Motion
    from formats.registry import display_name

    with formats.open(path) as f:
        if f.is_stream:
            return summarize_stream(f.reader())
        name = display_name(path)  # as given: with its ?motion= if it has one
        # a chunk at a time, where the format can: memory does not grow with the take; what a
        # first pass finds (C3D, TRC, CSV) is found on the way
        parts = f.chunks(FILE_CHUNK, first_pass=False)
        take = next(parts)
        if isinstance(take, Motion):
            return summarize_motion(take, name, f.properties.name, parts, f.frame_count())
        return summarize_take(take, name, f.properties.name, parts, settle=f.learnt)


FILE_CHUNK = 4096  # frames of a file read at a time


def summarize_motion(motion, source: str, fmt: str = "bvh", rest=(), declared: int | None = None) -> dict:
    """The summary of ``motion`` and the chunks ``rest`` that follow it (``File.chunks``),
    ``declared`` the frame count its header gives (None: the frames there are)."""
    out = _base(source, fmt, "mechanical", motion.frame_rate, motion.skeleton, None, motion.units,
                motion.up, motion.forward)
    frames = motion.frame_count + sum(part.frame_count for part in rest)
    out["declared_frames"] = frames if declared is None else declared
    out["notes"] = list(motion.metadata.get("notes", []))
    return _finish(out, frames)


def summarize_take(take, source: str, fmt: str = "aoa", rest=(), settle=None) -> dict:
    """The summary of ``take`` and the chunks ``rest`` that follow it (``File.chunks``: the
    first chunk's metadata is the file's); ``settle``: called after the last chunk, the
    first pass those chunks made on the way (``File.learnt``, a ``formats._source.Scan``,
    or None), whose rate, axes and metadata are the file's."""
    box = _Box()
    box.add(take.positions)
    frames = take.frame_count
    for part in rest:
        box.add(part.positions)
        frames += part.frame_count
    scanned = settle() if settle is not None else None
    if scanned is not None:
        take = scanned.settle(take, first=True)
    names = take.names if take.names is not None else [None] * take.marker_count
    out = _base(source, fmt, "optical", take.frame_rate, None, names, take.units, take.up, take.forward)
    out["zero_placeholders"] = int(take.metadata.get("zero_triples", 0)) \
        if take.metadata.get("zeros", "missing") == "missing" else 0
    out["notes"] = list(take.metadata.get("notes", []))
    # a header count the reader does not enforce (TRC NumFrames) is shown beside the real one
    declared = take.metadata.get("num_frames_declared")
    out["declared_frames"] = declared if isinstance(declared, int) else frames
    box.into(out)
    return _finish(out, frames)


def summarize_stream(reader) -> dict:
    """Reads ``reader`` (a ``formats.stream.StreamReader``) to its end.

    A truncated stream raises ``TruncatedStreamError`` with the summary of
    what arrived in its ``summary`` attribute.
    """
    from formats.stream import TruncatedStreamError, positions_array

    h = reader.header
    out = _base(reader.name, "stream", h.kind, h.frame_rate, h.skeleton, h.markers, h.units,
                h.up, h.forward)
    out["declared_frames"] = h.frame_count
    out["source"] = h.source or reader.name
    box = _Box()
    npos = h.position_count
    carried = [False]  # did any frame carry channels? (an optical stream with a hierarchy does not)

    def done(frames: int) -> dict:
        box.into(out)
        if not carried[0]:
            out["channels"] = 0
        return _finish(out, frames)

    try:
        for chunk in reader.chunks(CHUNK):
            if not carried[0] and any(f.get("channels") is not None for f in chunk):
                carried[0] = True
            with_pos = [f for f in chunk if f.get("positions") is not None]
            if with_pos:
                count = npos or len(with_pos[0]["positions"])
                box.add(positions_array(with_pos, count, reader.name))
    except TruncatedStreamError as e:
        out["end_reason"] = "truncated"
        e.summary = done(reader.frames_read)
        raise
    out["end_reason"] = reader.end_reason
    return done(reader.frames_read)


def _num(v: float) -> str:
    return f"{v:.6g}"


def format_text(s: dict, names: bool = False) -> str:
    """The summary as aligned ``key  value`` lines for people; ``names``: then the joint
    names and the marker names, one per line."""
    lines = [f"{s['source']}: {s['format']}, {s['kind']}"]

    def row(key, value):
        lines.append(f"  {key:<13}{value}")

    rate = f"{_num(s['frame_rate'])} Hz (frame time {_num(s['frame_time'])} s)" if s["frame_rate"] else "unknown rate"
    frames = f"{s['frames']}"
    if s["declared_frames"] is not None and s["declared_frames"] != s["frames"]:
        frames += f" (header declared {s['declared_frames']})"
    row("frames", f"{frames} at {rate}")
    if s["duration"] is not None:
        row("duration", f"{_num(s['duration'])} s")
    if s["joints"]:
        row("joints", f"{s['joints']} ({_count(s['end_sites'], 'End Site')}), "
                      + (_count(s["channels"], "channel") if s["channels"] else "no channels in the frames"))
        orders = ", ".join(f"{o} ({_count(n, 'joint')})" for o, n in s["rotation_orders"].items()) or "none"
        row("rotations", orders)
    else:
        row("joints", "none")
    missing = ""
    if s["missing_positions"]:
        zeros = s.get("zero_placeholders") or 0
        missing = f" ({_count(s['missing_positions'], 'position')} missing" + (
            f", {zeros} of them '0 0 0' placeholders)" if zeros else ")")
    row("markers", f"{s['markers']}{missing}" if s["markers"] else "none")
    row("units", s["units"] or "not declared")
    if s.get("up") or s.get("forward"):
        row("axes", f"{s['up'] or '?'} up, {s['forward'] or 'forward not declared'}"
                    + (" forward" if s["forward"] else ""))
    else:
        row("axes", "not declared")
    box = s["bounding_box"]
    if box is not None:
        row("bounding box", "  ".join(f"{a} {_num(lo)} .. {_num(hi)}"
                                      for a, lo, hi in zip("xyz", box["min"], box["max"])))
    if s["end_reason"] is not None:
        row("end", s["end_reason"])
    for note in s.get("notes") or ():
        row("note", note)
    if names:
        lines.extend(_names("joint names", s["joints"], s["joint_names"]))
        lines.extend(_names("marker names", s["markers"], s["marker_names"]))
    return "\n".join(printable(line) for line in lines)  # names and source are input: escaped


def _count(n: int, noun: str) -> str:
    """``1 joint``, ``2 joints``."""
    return f"{n} {noun}" + ("" if n == 1 else "s")


def _names(title: str, count: int, names) -> list[str]:
    if not count:
        return [f"{title}: none"]
    if names is None:
        return [f"{title}: none in the file ({count} unnamed)"]
    return [f"{title} ({count}):", *(f"  {n}" for n in names)]
