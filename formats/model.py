"""The one model of a take, in memory: a skeleton, its header, joint-angle motion, marker takes.

Every reader and writer in ``formats`` (the frame stream included), every
HAL driver and every command share these containers. They are plain data:
no file, device or CLI knowledge.

* :class:`Header` describes a take (what a stream's first record says, what
  ``formats.open(path).read_header()`` returns for any file);
* :class:`Motion` is joint angles on a skeleton (a mechanical take: BVH, ASF/AMC),
  :class:`MarkerTake` marker positions (an optical take: AOA, TRC, C3D, CSV).
  A stream holds either, or both (``Motion.positions``: world positions carried
  with the angles, as after ``mocapctl fk``).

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

import dataclasses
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
class Header:
    """What a take is: a stream's first record, a file's header (``File.read_header()``).

    ``kind`` is ``"mechanical"`` (joint angles), ``"optical"`` (marker
    positions) or a word a driver declares. ``up``/``forward`` name the take's
    axes (``formats.conventions.AXES``) as its source declares them: BVH and
    ASF/AMC Y up, a C3D its ``POINT:Y_SCREEN``; None: not known (TRC, AOA and
    CSV say nothing; ``render`` then finds the up axis from the data, ``normalise``
    takes Y unless told ``--from-up``). ``units`` is the length unit of
    every offset and position (``formats.units``), None when the source does
    not say. ``extra`` keeps header keys this version does not know.
    """

    kind: str
    frame_rate: float
    source: str = ""
    frame_count: int | None = None
    units: str | None = None
    skeleton: Skeleton | None = None
    markers: list[str] | None = None
    up: str | None = None
    forward: str | None = None
    extra: dict = field(default_factory=dict)

    @property
    def channel_count(self) -> int:
        return self.skeleton.channel_count if self.skeleton is not None else 0

    @property
    def position_count(self) -> int:
        """How many ``[x, y, z]`` a frame's ``positions`` holds."""
        if self.markers is not None:
            return len(self.markers)
        return len(self.skeleton) if self.skeleton is not None else 0

    @property
    def names(self) -> list[str]:
        """The names of the positions in a frame (markers, else joints), or ``[]``."""
        if self.markers is not None:
            return list(self.markers)
        return list(self.skeleton.names) if self.skeleton is not None else []

    def replace(self, **changes) -> "Header":
        return dataclasses.replace(self, **changes)


@dataclass
class Motion:
    """Joint-angle motion: what a BVH file holds."""

    skeleton: Skeleton
    channels: np.ndarray  # (frames, channel_count) float64
    frame_time: float  # seconds per frame
    units: str | None = None  # None: the file does not say
    metadata: dict = field(default_factory=dict)
    positions: np.ndarray | None = None  # (frames, joints, 3) world positions, when the source carried them
    up: str | None = None  # declared axes (Header.up/forward); None: not known
    forward: str | None = None

    def header(self, source: str | None = None) -> Header:
        """The stream header of this take (``source``: default ``metadata["source"]``)."""
        return Header(kind="mechanical", frame_rate=self.frame_rate,
                      source=self.metadata.get("source", "") if source is None else source,
                      frame_count=self.frame_count, units=self.units, skeleton=self.skeleton,
                      up=self.up, forward=self.forward)

    @property
    def frame_count(self) -> int:
        return int(self.channels.shape[0])

    @property
    def frame_rate(self) -> float:
        """``1 / frame_time``; a whole N exactly when ``frame_time`` is the float nearest 1/N
        (1/(1/49) is 49.00000000000001 in floating point, this says 49.0)."""
        if not self.frame_time > 0:
            return 0.0
        rate = 1.0 / self.frame_time
        if rate == float("inf"):  # Frame Time 1e-320: no whole N; the stream writer refuses it
            return rate
        n = round(rate)
        return float(n) if n >= 1 and 1.0 / n == self.frame_time else rate


@dataclass
class MarkerTake:
    """Marker positions: what an AOA, TRC or C3D file holds.

    ``times``: each frame's time in seconds as the file has it, where its frames are not
    evenly spaced (a TRC or CSV whose Time column steps unevenly; ``frame_rate`` is then
    its typical step's rate); None: frame i is at ``metadata["start_time"]`` (default 0)
    + i / ``frame_rate``. Writers that hold times (TRC, CSV, the stream) write these."""

    positions: np.ndarray  # (frames, markers, 3) float64, NaN = not seen
    frame_rate: float
    names: list[str] | None = None  # None: the file has no names
    units: str | None = None
    metadata: dict = field(default_factory=dict)
    skeleton: Skeleton | None = None  # a hierarchy whose joint i marker i belongs to (None: none)
    up: str | None = None
    forward: str | None = None
    times: np.ndarray | None = None  # (frames,) float64 seconds, or None: evenly spaced

    def __post_init__(self):
        if self.times is not None:
            self.times = np.asarray(self.times, dtype=np.float64)
            if self.times.shape != (np.shape(self.positions)[0],):
                raise ValueError(f"times {self.times.shape} for {np.shape(self.positions)[0]} frames")

    def header(self, source: str | None = None) -> Header:
        """The stream header of this take (``source``: default ``metadata["source"]``);
        markers without names take the hierarchy's joint names, else M1, M2, …"""
        skeleton = self.skeleton if self.skeleton is not None and len(self.skeleton) == self.marker_count else None
        names = (list(self.names) if self.names is not None else
                 list(skeleton.names) if skeleton is not None else
                 [f"M{i + 1}" for i in range(self.marker_count)])
        return Header(kind="optical", frame_rate=self.frame_rate,
                      source=self.metadata.get("source", "") if source is None else source,
                      frame_count=self.frame_count, units=self.units, skeleton=skeleton,
                      markers=names, up=self.up, forward=self.forward)

    @property
    def frame_count(self) -> int:
        return int(self.positions.shape[0])

    @property
    def marker_count(self) -> int:
        return int(self.positions.shape[1])
