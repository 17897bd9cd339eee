"""Retargeting as a stream filter (``mocapctl retarget``): the take moved onto another skeleton.

The output header is the input's with the target's skeleton, units and axes;
each frame's ``channels`` are the target's (``mocapctl.retarget.transfer``),
its ``positions`` (the source's) are dropped: run ``fk`` after for the
target's. No latency, except with ``--source-pose frame:N``: the frames up to
N are held until frame N has come (it is the rest pose of the whole take).
"""

from __future__ import annotations

import os

import numpy as np

from formats.stream.arrays import channels_array
from mocapctl.filters.driver import Filter, FilterError


def needs_frames(pose: str) -> bool:
    """Whether the rest pose ``pose`` is a frame of the take (its frames must be read)."""
    from mocapctl.retarget.poses import parse_pose

    return parse_pose(pose)[0] == "frame"


class Retarget(Filter):
    """``mocapctl retarget``: channels of the input's skeleton -> channels of ``target``'s."""

    def __init__(self, header, target, map: str | None = None, source_pose: str = "zero",
                 target_pose: str = "zero", name: str = "<stream>", motion_channels=None, on_note=None):
        from mocapctl.retarget import maps
        from mocapctl.retarget.poses import parse_pose

        super().__init__(header)
        self.name = name
        skel = header.skeleton
        if skel is None or not skel.channel_count:
            raise FilterError(f"retarget moves joint angles, and this {header.kind} take has no "
                              "skeleton with channels (an optical take: solve it first, convert --hierarchy)",
                              name)
        self.target = target
        self.map = maps.resolve(skel, target.skeleton, map)
        self.input_files = tuple(target.paths) + ((map,) if map is not None and os.path.isfile(map) else ())
        self.source_pose = parse_pose(source_pose)
        self.target_pose = parse_pose(target_pose)
        self.notes: list[str] = []
        self.on_note = on_note  # called with each note as it is made (the command: stderr)
        if self.map.unmapped_source:
            self._note(f"source joints no target joint follows ({len(self.map.unmapped_source)}): "
                              + ", ".join(self.map.unmapped_source))
        left = self.map.unfollowed_core(target.skeleton)  # only a map.json gets here with any
        if left:
            self._note(f"target core bones no source joint follows, kept at their rest ({len(left)}): "
                       + ", ".join(left))
        self._target_rest = self._rest(self.target_pose, target.skeleton, target.channels, "target",
                                       self.map.canonical_target, target.up, target.forward)
        self.out_header = header.replace(skeleton=target.skeleton, units=target.units, up=target.up,
                                         forward=target.forward)
        self.retargeter = None
        self._held: list[dict] = []
        self._seen = 0
        kind, n = self.source_pose
        if kind != "frame":
            self._start(self._rest(self.source_pose, skel, None, "source", self.map.canonical_source,
                                   header.up, header.forward))
        elif motion_channels is not None:
            self._start(self._rest(self.source_pose, skel, motion_channels, "source", self.map.canonical_source,
                                   header.up, header.forward))
        else:
            self.latency = n

    def _rest(self, pose, skeleton, channels, side, canonical, up, forward) -> np.ndarray:
        from mocapctl.retarget.poses import tpose_channels
        from formats.conventions import resolve_axes
        from mocapctl.retarget.transfer import Side

        kind, n = pose
        if kind == "zero":
            return np.zeros(skeleton.channel_count)
        if kind == "tpose":
            try:
                return tpose_channels(skeleton, canonical, Side(skeleton, np.zeros(0), *resolve_axes(None, None, up, forward)).basis)
            except ValueError as e:
                raise FilterError(f"--{side}-pose tpose: {e}", self.name) from None
        if channels is None or n >= len(channels):
            count = 0 if channels is None else len(channels)
            raise FilterError(f"--{side}-pose frame:{n}, and the {side} has {count} frames", self.name)
        return np.asarray(channels[n], dtype=np.float64)

    def _start(self, source_rest: np.ndarray) -> None:
        from formats.conventions import resolve_axes
        from mocapctl.retarget.transfer import Retargeter, Side

        h, t = self.in_header, self.target
        self.retargeter = Retargeter(Side(h.skeleton, source_rest, *resolve_axes(None, None, h.up, h.forward)),
                                     Side(t.skeleton, self._target_rest, *resolve_axes(None, None, t.up, t.forward)),
                                     self.map.pairs)
        for note in self.retargeter.notes:
            self._note(note)

    def _note(self, text: str) -> None:
        self.notes.append(text)
        if self.on_note is not None:
            self.on_note(text)

    def _convert(self, frames: list[dict]) -> list[dict]:
        if not frames:
            return frames
        src = channels_array(frames, self.in_header.skeleton.channel_count, self.name)
        out = self.retargeter.apply(src)
        for frame, row in zip(frames, out):
            frame["channels"] = row
            frame.pop("positions", None)
        return frames

    def push(self, frames):
        if self.retargeter is not None:
            return self._convert(frames)
        kind, n = self.source_pose
        for frame in frames:
            if self._seen == n:
                ch = channels_array([frame], self.in_header.skeleton.channel_count, self.name)[0]
                self._start(ch)
            self._seen += 1
        self._held.extend(frames)
        if self.retargeter is None:
            return []
        held, self._held = self._held, []
        return self._convert(held)

    def finish(self):
        if self.retargeter is None and (self._held or self._seen <= self.source_pose[1]):
            raise FilterError(f"--source-pose frame:{self.source_pose[1]}, and the stream has "
                              f"{self._seen} frames", self.name)
        return []
