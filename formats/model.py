"""What motion files hold, in memory: a skeleton, joint-angle motion, marker takes.

These containers are shared by every reader and writer in ``formats`` and by
the HAL above it. They are plain data: no file, device or CLI knowledge.

Conventions (the same as the stream, ``../shared/spec/stream-v1.md``):

* joints are listed depth first in file order; an End Site is a joint with
  ``end_site=True``, no channels and the name ``<parent name>_End``;
* ``parent`` is an index into the joint list, -1 for a root (several roots
  are allowed);
* channel names are BVH's (``Xposition`` … ``Zrotation``), in file order;
* a motion's ``channels`` array is ``(frames, channel_count)`` float64, the
  joints' channels concatenated in joint order (a BVH MOTION line);
* marker positions are ``(frames, markers, 3)`` float64 with NaN for a marker
  not seen in that frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
CHANNEL_NAMES = POSITION_CHANNELS + ROTATION_CHANNELS


@dataclass(frozen=True)
class Joint:
    name: str
    parent: int
    offset: tuple[float, float, float]
    channels: tuple[str, ...] = ()
    end_site: bool = False


@dataclass(frozen=True, eq=False)
class Skeleton:
    """A joint hierarchy. Derived arrays are computed once and cached."""

    joints: tuple[Joint, ...]

    def __post_init__(self):
        object.__setattr__(self, "joints", tuple(self.joints))
        for i, j in enumerate(self.joints):
            if not -1 <= j.parent < i:
                raise ValueError(f"joint {i} ({j.name!r}): parent {j.parent} must come before it")
            for c in j.channels:
                if c not in CHANNEL_NAMES:
                    raise ValueError(f"joint {j.name!r}: unknown channel {c!r}")

    def __eq__(self, other):
        return isinstance(other, Skeleton) and self.joints == other.joints

    def __hash__(self):
        return hash(self.joints)

    def __len__(self) -> int:
        return len(self.joints)

    @cached_property
    def names(self) -> list[str]:
        return [j.name for j in self.joints]

    @cached_property
    def parents(self) -> np.ndarray:
        """``(J,)`` int64 parent indices, -1 for roots."""
        return np.array([j.parent for j in self.joints], dtype=np.int64)

    @cached_property
    def offsets(self) -> np.ndarray:
        """``(J, 3)`` float64 rest offsets from the parent."""
        return np.array([j.offset for j in self.joints], dtype=np.float64).reshape(-1, 3)

    @cached_property
    def channel_starts(self) -> np.ndarray:
        """``(J + 1,)`` int64: joint i's channels are ``channels[:, starts[i]:starts[i+1]]``."""
        counts = [len(j.channels) for j in self.joints]
        return np.concatenate([[0], np.cumsum(counts, dtype=np.int64)]).astype(np.int64)

    @property
    def channel_count(self) -> int:
        return int(self.channel_starts[-1])

    @cached_property
    def channel_names(self) -> list[str]:
        """``Joint.channel`` for every column of the motion array."""
        return [f"{j.name}.{c}" for j in self.joints for c in j.channels]

    @cached_property
    def roots(self) -> list[int]:
        return [i for i, j in enumerate(self.joints) if j.parent < 0]

    @cached_property
    def children(self) -> list[list[int]]:
        kids: list[list[int]] = [[] for _ in self.joints]
        for i, j in enumerate(self.joints):
            if j.parent >= 0:
                kids[j.parent].append(i)
        return kids

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"no joint named {name!r}") from None

    def rotation_order(self, i: int) -> str:
        """The joint's rotation channels as an axis string (``"ZXY"``), ``""`` if none."""
        return "".join(c[0] for c in self.joints[i].channels if c.endswith("rotation"))


@dataclass
class Motion:
    """Joint-angle motion: what a BVH file holds."""

    skeleton: Skeleton
    channels: np.ndarray  # (frames, channel_count) float64
    frame_time: float  # seconds per frame
    units: str | None = None  # None: the file does not say
    metadata: dict = field(default_factory=dict)

    @property
    def frame_count(self) -> int:
        return int(self.channels.shape[0])

    @property
    def frame_rate(self) -> float:
        return 1.0 / self.frame_time if self.frame_time > 0 else 0.0


@dataclass
class MarkerTake:
    """Marker positions: what an AOA, TRC or C3D file holds."""

    positions: np.ndarray  # (frames, markers, 3) float64, NaN = not seen
    frame_rate: float
    names: list[str] | None = None  # None: the file has no names
    units: str | None = None
    metadata: dict = field(default_factory=dict)

    @property
    def frame_count(self) -> int:
        return int(self.positions.shape[0])

    @property
    def marker_count(self) -> int:
        return int(self.positions.shape[1])
