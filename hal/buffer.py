"""The capture buffer: frames a device recorded, with what they mean (the paper's MoCapClass).

``Device.create_buffer()`` makes one and the capture loop appends every frame
it delivers (from the capture thread when ``start()`` runs it, so appending
and reading hold a lock). ``channels()`` and ``positions()`` stack the frames
into arrays; ``to_motion()`` and ``to_take()`` make the take model of
``formats.model`` from them.
"""

from __future__ import annotations

import collections
import threading
from typing import TYPE_CHECKING

from hal.errors import NotSupportedError

if TYPE_CHECKING:  # annotations only: hal.device imports this module
    from hal.device import DeviceCaps, Frame


class CaptureBuffer:
    """Captured frames and what they mean: the paper's MoCapClass (Fig. 3).

    ``skeleton`` is its BVHNode (the hierarchy), the recorded frames its
    MotionNode, ``data_per_frame``, ``marker_count`` and ``frame_rate`` its
    ``m_dataPerFrame``, ``m_numMarkers`` and ``m_frameRate``. With a
    ``capacity`` only the latest that many frames are kept.
    """

    def __init__(self, caps: DeviceCaps, skeleton=None, markers=None, capacity: int | None = None):
        self.caps = caps
        self.skeleton = skeleton
        self.markers = None if markers is None else list(markers)
        self.capacity = capacity
        self._frames: collections.deque = collections.deque(maxlen=capacity)
        self._lock = threading.Lock()

    frame_rate = property(lambda self: self.caps.frame_rate)
    data_per_frame = property(lambda self: self.caps.channel_count)
    marker_count = property(lambda self: self.caps.marker_count)
    units = property(lambda self: self.caps.units)

    def append(self, frame: Frame) -> None:
        with self._lock:
            self._frames.append(frame)

    def clear(self) -> None:
        with self._lock:
            self._frames.clear()

    def __len__(self) -> int:
        return len(self._frames)

    @property
    def frames(self) -> list[Frame]:
        with self._lock:
            return list(self._frames)

    def channels(self):
        """``(F, data_per_frame)`` float64 of the recorded frames."""
        import numpy as np

        frames = self.frames
        out = np.empty((len(frames), self.data_per_frame))
        for i, f in enumerate(frames):
            out[i] = np.nan if f.channels is None else f.channels
        return out

    def positions(self):
        """``(F, marker_count, 3)`` float64 of the recorded frames, NaN where unseen."""
        import numpy as np

        frames = self.frames
        out = np.full((len(frames), self.marker_count, 3), np.nan)
        for i, f in enumerate(frames):
            if f.positions is not None:
                out[i] = f.positions
        return out

    def to_motion(self):
        """The recorded frames as a :class:`formats.model.Motion` (needs a skeleton)."""
        from formats.model import Motion

        if self.skeleton is None or self.data_per_frame == 0:
            raise NotSupportedError(f"{self.caps.scheme}: this buffer holds no joint channels")
        return Motion(self.skeleton, self.channels(), 1.0 / self.frame_rate, self.units)

    def to_take(self):
        """The recorded frames as a :class:`formats.model.MarkerTake` (needs positions)."""
        from formats.model import MarkerTake

        if self.marker_count == 0:
            raise NotSupportedError(f"{self.caps.scheme}: this buffer holds no positions")
        return MarkerTake(self.positions(), self.frame_rate, self.markers, self.units)
