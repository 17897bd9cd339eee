"""Retargeting: a mechanical take moved onto another skeleton (``mocapctl retarget``).

The parts: :mod:`.maps` (which target joint follows which source joint),
:mod:`.poses` (each side's declared rest pose: ``zero``, ``tpose``,
``frame:N``), :mod:`.transfer` (the maths: world rotations relative to the
rest poses, the root path scaled by the hip heights). The stream filter is
``mocapctl.filters.retarget.Retarget``; here are the calls that need no CLI:

    target = load_target("character.bvh")
    motion = retarget_motion(formats.open("take.bvh").read(), target, source_pose="frame:0")
    retarget_file("take.bvh", "out.ndjson", target)    # any input formats.open reads, a stream out
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import formats
from formats.model import Motion, Skeleton
from mocapctl.filters.driver import FilterError

__all__ = ["Target", "load_target", "retarget_motion", "retarget_file"]


@dataclass
class Target:
    """The skeleton a take is moved onto, with what its file says of it."""

    skeleton: Skeleton
    name: str
    units: str | None = None
    up: str | None = None
    forward: str | None = None
    channels: np.ndarray | None = None  # its frames, when it has any (for --target-pose frame:N)
    source: str = ""
    paths: list[str] = field(default_factory=list)  # the files it was read from (formats.File.paths)


def load_target(path, need_frames: bool = False) -> Target:
    """The skeleton of any file or stream with a hierarchy (BVH, ASF, a stream); its frames
    too if ``need_frames`` (a ``frame:N`` rest pose)."""
    f = formats.open(path)
    if need_frames:
        take = f.read()
        header = take.header()
        channels = take.channels if isinstance(take, Motion) else None
    else:
        header, channels = f.read_header(), None
    if header.skeleton is None or not len(header.skeleton):
        raise FilterError(f"a retarget target needs a hierarchy, and this {f.properties.name} "
                          f"{'stream' if f.is_stream else 'file'} has none", f.name)
    return Target(header.skeleton, f.name, header.units, header.up, header.forward, channels, f.source, f.paths)


def retarget_motion(motion: Motion, target: Target, map: str | None = None, source_pose: str = "zero",
                    target_pose: str = "zero", notes: list | None = None) -> Motion:
    """``motion`` moved onto ``target``: a Motion on the target's skeleton, in its units and axes."""
    from mocapctl.filters.retarget import Retarget

    filt = Retarget(motion.header(), target, map, source_pose, target_pose, motion_channels=motion.channels)
    channels = filt.retargeter.apply(np.asarray(motion.channels, dtype=np.float64))
    if notes is not None:
        notes.extend(filt.notes)
    return Motion(target.skeleton, channels, motion.frame_time, target.units, dict(motion.metadata),
                  up=target.up, forward=target.forward)


def retarget_file(input, output, target: Target | str, map: str | None = None, source_pose: str = "zero",
                  target_pose: str = "zero", force: bool = False, stop=None):
    """Read ``input`` (a stream or any file ``formats.open`` reads), write the retargeted stream
    to ``output`` (``-``: stdout; a file written atomically). Returns the filter (its ``notes``)."""
    from mocapctl.filters.driver import filter_file
    from mocapctl.filters.retarget import Retarget, needs_frames

    if not isinstance(target, Target):
        target = load_target(target, needs_frames(target_pose))
    return filter_file(input, output, lambda header: Retarget(header, target, map, source_pose, target_pose),
                       force, stop=stop)
