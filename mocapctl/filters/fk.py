"""Forward kinematics as a stream filter (``mocapctl fk``): world positions added to frames.

Every frame that carries ``channels`` gets ``positions``: the world position
of each skeleton joint (End Sites included, in the header's joint order),
computed per chunk by :func:`hal.kinematics.frame_positions` (``position_channels``:
how a position channel moves its joint, ``docs/kinematics.md``). A frame's
old ``positions`` are replaced; with ``drop_channels`` its ``channels`` go.
The header is passed on unchanged (positions are in the skeleton's units).
A stream with no channels to compute from (an optical one) passes through.
A null (NaN) channel makes the positions it moves unknown: their rows are
NaN, which the stream writer writes as ``null``.
"""

from __future__ import annotations

from formats.conventions import POSITION_MODES
from mocapctl.filters.driver import Filter


class ForwardKinematics(Filter):
    """``mocapctl fk``: ``positions`` from the ``channels`` of each frame (no latency)."""

    def __init__(self, header, position_channels: str = "replace", drop_channels: bool = False,
                 name: str = "<stream>"):
        super().__init__(header)
        if position_channels not in POSITION_MODES:
            raise ValueError(f"position_channels must be one of {', '.join(POSITION_MODES)}")
        self.position_channels = position_channels
        self.drop_channels = drop_channels
        self.name = name  # what messages call the input (a channel that is not a number)
        skeleton = header.skeleton
        self.skeleton = skeleton if skeleton is not None and skeleton.channel_count else None

    def push(self, frames):
        if self.skeleton is None:  # nothing to compute from: pass through
            return frames
        todo = [f for f in frames if f.get("channels") is not None]
        if todo:
            from hal.kinematics import frame_positions  # numba loads with the first frame, after the header

            positions = frame_positions(self.skeleton, todo, self.name, self.position_channels, carried=False)
            for frame, p in zip(todo, positions):
                frame["positions"] = p
                if self.drop_channels:
                    del frame["channels"]
        return frames
