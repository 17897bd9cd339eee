"""What to render: positions frame by frame, from a file or a stream.

A ``Take`` knows its frame rate, the names and hierarchy of its points, and
yields ``(n, count, 3)`` position chunks from the start, Y up (a stream whose
header declares another ``up``, as ``mocapctl normalise`` writes, is turned
first). Its ``head`` holds
the first second (at most) for automatic framing; a streamed take keeps only
that in memory. A mechanical take (joint angles) goes through forward
kinematics here, a chunk at a time.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterator

import numpy as np

from mocapctl.raster.errors import RenderError

CHUNK = 32


def forward_kinematics() -> Callable:
    """``hal.kinematics.forward`` (the numba kernel) when it exists, else the numpy reference."""
    import hal.kinematics as kin

    fk = getattr(kin, "forward", None)
    if callable(fk):
        return fk
    from hal.kinematics.reference import forward

    return forward


@dataclass
class Take:
    frame_rate: float
    count: int  # points per frame
    names: list[str] | None
    hierarchy: object | None  # formats.model.Skeleton: bones between points (marker i = joint i)
    markers: bool  # spheres for markers (no skeleton of their own)
    head: np.ndarray  # (h, count, 3): the first second, or everything for a file
    rest: Iterator[np.ndarray]  # the chunks after ``head``
    frame_count: int | None = None  # None: not known (a stream without frame_count)
    source: str = ""

    def chunks(self) -> Iterator[np.ndarray]:
        """Every frame's positions from the start, in chunks (call once)."""
        if len(self.head):
            yield self.head
        yield from self.rest


def from_motion(motion, source: str = "") -> Take:
    sk = motion.skeleton
    if motion.frame_count == 0:
        raise RenderError(f"{source}: the take has no frames")
    pos = forward_kinematics()(sk, motion.channels)
    return Take(motion.frame_rate, len(sk), sk.names, sk, False, pos, iter(()),
                motion.frame_count, source)


def from_markers(take, hierarchy=None, source: str = "") -> Take:
    if take.frame_count == 0:
        raise RenderError(f"{source}: the take has no frames")
    _check_hierarchy(hierarchy, take.marker_count, source)
    return Take(take.frame_rate, take.marker_count, take.names, hierarchy, True, take.positions,
                iter(()), take.frame_count, source)


def from_file(path: str, hierarchy=None) -> Take:
    from formats import registry

    try:
        fmt = registry.by_extension(path)
    except KeyError:
        known = ", ".join(e for f in registry.FORMATS.values() if f.can_read for e in f.extensions)
        raise RenderError(f"{path}: cannot tell what the file holds from its extension "
                          f"(render reads {known}, or a stream on stdin)") from None
    obj = fmt.load().read(path)
    if fmt.holds == "motion":
        take = from_motion(obj, str(path))
        if hierarchy is not None:
            raise RenderError(f"{path}: --hierarchy is for marker takes; this file has its own skeleton")
        return take
    return from_markers(obj, hierarchy, str(path))


def _check_hierarchy(hierarchy, count: int, source: str) -> None:
    if hierarchy is not None and len(hierarchy) != count:
        raise RenderError(f"{source}: --hierarchy has {len(hierarchy)} joints but the take has "
                          f"{count} markers (marker i is drawn as joint i)")


def y_up_basis(up, forward, name: str = "<stream>"):
    """The rotation that turns a stream declaring ``up``/``forward`` into render's Y up, +Z
    forward; None when it is that already (or says nothing: the HAL's convention is Y up)."""
    from formats.conventions import DEFAULT_FORWARD
    from formats.rotations import change_of_basis

    up = str(up or "y").lower()
    forward = str(forward or DEFAULT_FORWARD.get(up.lstrip("-"), "z")).lower()
    if (up, forward) == ("y", "z"):
        return None
    try:
        return change_of_basis(up, forward, "y", "z")
    except ValueError as e:
        raise RenderError(f"{name}: header axes up={up!r} forward={forward!r}: {e}") from None


def from_stream(reader, hierarchy=None) -> Take:
    """A take read from a ``formats.stream.StreamReader``, buffering only its first second."""
    from formats.stream import channels_array, positions_array

    h = reader.header
    name = reader.name
    skeleton = h.skeleton
    markers = h.markers is not None
    count = h.position_count
    if count == 0:
        raise RenderError(f"{name}: the stream has neither a skeleton nor markers: nothing to draw")
    if hierarchy is not None:
        if not markers:
            raise RenderError(f"{name}: --hierarchy is for marker streams; this stream has a skeleton")
        _check_hierarchy(hierarchy, count, name)
    bones = hierarchy if hierarchy is not None else skeleton
    fk = None

    def to_positions(frames: list[dict]) -> np.ndarray:
        nonlocal fk
        if all(f.get("positions") is not None for f in frames):
            return positions_array(frames, count)
        if skeleton is None or markers:
            raise RenderError(f"{name}: frame {frames[0]['index']} has no positions and the stream "
                              "has no skeleton to compute them from")
        if fk is None:
            fk = forward_kinematics()
        out = np.array(fk(skeleton, channels_array(frames, skeleton.channel_count)))
        have = [i for i, f in enumerate(frames) if f.get("positions") is not None]
        if have:  # a mixed chunk: keep the positions that came with the frames
            out[have] = positions_array([frames[i] for i in have], count)
        return out

    chunks = (to_positions(c) for c in reader.chunks(CHUNK))
    basis = y_up_basis(h.up, h.forward, name)
    if basis is not None:
        chunks = (c @ basis.T for c in chunks)
    head_frames = max(1, int(round(h.frame_rate)))
    head: list[np.ndarray] = []
    got = 0
    for c in chunks:
        head.append(c)
        got += len(c)
        if got >= head_frames:
            break
    if got == 0:
        raise RenderError(f"{name}: the stream has no frames")
    return Take(h.frame_rate, count, h.markers if markers else skeleton.names, bones, markers,
                np.concatenate(head), chunks, h.frame_count, h.source or name)
