"""What to render: positions frame by frame, from anything ``formats.open`` reads.

A ``Take`` knows its frame rate, the names and hierarchy of its points, and
yields ``(n, count, 3)`` position chunks from the start, Y up: a take is
turned first from the up axis ``render --up`` gives, else the one its header
declares (a C3D's Z, a ``normalise``d stream's), else the one its frames show
(:func:`guess_up`: the axis the figure is tallest along; a note says so).

Its ``survey`` (:class:`~mocapctl.raster.survey.Survey`) is what automatic
framing, rigid marker links and a GIF's palette look at: every frame of a file,
of the first second (at most) of a stream, which keeps only that in memory. A
file read whole anyway (ASF/AMC, a file read with ``partial=yes``) is surveyed
from memory; one read a block at a time (BVH, C3D, TRC, AOA, CSV) in a first
pass over its blocks, so a take of any length is drawn in flat memory (with a
pass before that to guess the up axis, when the file does not say it).
``head`` holds the first frames (all of a file read whole, the first second of
the others).

There is one way in, :func:`from_file`, and one way from frames to positions:
the file's :meth:`~formats.registry.File.reader` (a stream's frames as they
arrive, any other file's take as frames), chunk by chunk; positions that
come with the frames are kept, joint angles without them go through
``hal.kinematics.frame_positions``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np

from formats.conventions import resolve_axes
from hal import kinematics
from mocapctl.raster.errors import RenderError
from mocapctl.raster.survey import Survey, UpGuess

CHUNK = 32


@dataclass
class Take:
    frame_rate: float
    count: int  # points per frame
    names: list[str] | None
    hierarchy: object | None  # formats.model.Skeleton: bones between points (marker i = joint i)
    markers: bool  # spheres for markers (no skeleton of their own)
    head: np.ndarray  # (h, count, 3): the first second of a stream, or all of a file
    rest: Iterator[np.ndarray]  # the chunks after ``head``
    frame_count: int | None = None  # None: not known (a stream without frame_count)
    source: str = ""  # what messages call it: the file's name, or <stdin>
    up: str = "y"  # the source's axis that is drawn up (declared, --up, or guessed)
    survey: object = None  # mocapctl.raster.survey.Survey of what is framed (see the module)

    def chunks(self) -> Iterator[np.ndarray]:
        """Every frame's positions from the start, in chunks (call once)."""
        if len(self.head):
            yield self.head
        yield from self.rest


def from_file(f, hierarchy=None, up: str | None = None, note=None) -> Take:
    """The take of ``f``, a :class:`formats.registry.File` (``formats.open(path)``; keep it
    open while the take is drawn: a stream is read as it is drawn).

    ``hierarchy``: a Skeleton whose joints give bones between markers (marker i = joint i);
    ``up``, ``note``: as :func:`from_reader`.
    """
    reader = f.reader()
    second = max(1, int(round(reader.header.frame_rate)))
    if not f.is_stream and not isinstance(reader.rest, tuple):  # more blocks to come: two passes
        if up is None and reader.header.up is None:  # a pass to guess it
            up = _guessed(_positions(f.reader(), hierarchy), reader.header.names, reader.name, note)
        take = from_reader(reader, hierarchy, second, up, note, survey=False)
        again = from_reader(f.reader(), hierarchy, 1, take.up, survey=False)
        take.survey = Survey.of(again.chunks(), take.frame_count, take.source)
        return take
    return from_reader(reader, hierarchy, second if f.is_stream else None, up, note)


def _positions(reader, hierarchy=None) -> Iterator[np.ndarray]:
    """``(n, count, 3)`` positions of ``reader``'s frames, as the take holds them: those
    that came with the frames, else forward kinematics of the joint angles
    (:func:`hal.kinematics.frame_positions`)."""
    from formats.stream import positions_array

    h = reader.header
    name = reader.name
    skeleton = None if h.markers is not None else h.skeleton
    count = h.position_count
    check_drawable(h, hierarchy, name)

    def to_positions(frames: list[dict]) -> np.ndarray:
        if skeleton is not None:
            return kinematics.frame_positions(skeleton, frames, name)
        if any(f.get("positions") is None for f in frames):
            raise RenderError(f"{name}: frame {frames[0]['index']} has no positions and the take "
                              "has no skeleton to compute them from")
        return positions_array(frames, count, name)

    return (to_positions(c) for c in reader.chunks(CHUNK))


def _guessed(chunks, names, name: str, note) -> str:
    """:func:`guess_up` over every chunk, and ``note`` told so."""
    guess = UpGuess(names, HIGH_WORDS, LOW_WORDS)
    for c in chunks:
        guess.add(c)
    axis = guess.axis()
    if note is not None:
        note(f"{name} does not say its up axis: drawing {axis} up, the axis the figure is "
             "tallest along (--up to choose)")
    return axis


def from_reader(reader, hierarchy=None, head: int | None = None, up: str | None = None,
                note=None, survey: bool = True) -> Take:
    """The take of ``reader`` (what ``File.reader()`` gives: a StreamReader or a TakeReader),
    buffering ``head`` frames (None: every frame), surveyed (``survey``) for framing.

    ``up``: the take's up axis (``render --up``), over what its header says; when
    neither says, :func:`guess_up` finds it from the buffered frames and ``note``
    (a callable taking one line, or None) is told so."""
    h = reader.header
    name = reader.name
    raw = _positions(reader, hierarchy)
    buffered: list[np.ndarray] = []
    got = 0
    for c in raw:
        buffered.append(c)
        got += len(c)
        if head is not None and got >= head:
            break
    if got == 0:
        raise RenderError(f"{name}: the take has no frames")
    first = np.concatenate(buffered)
    if up is None and h.up is None:
        up = _guessed([first], h.names, name, note)
    axis, forward = resolve_axes(up, None, h.up, h.forward)
    basis = y_up_basis(axis, forward)
    chunks = raw if basis is None else (c @ basis.T for c in raw)
    if basis is not None:
        first = first @ basis.T
    return Take(h.frame_rate, h.position_count, h.names, hierarchy if hierarchy is not None else h.skeleton,
                h.markers is not None, first, chunks, h.frame_count, name, axis,
                Survey.of([first], len(first), name) if survey else None)


#: words of marker and joint names above the hips and at the feet (lower case, in the
#: name): how :func:`guess_up` tells up from down along the tallest axis
HIGH_WORDS = ("head", "hd", "c7", "clav", "strn", "stern", "acrom", "shoulder", "temple", "neck")
LOW_WORDS = ("heel", "hee", "toe", "cal", "foot", "ank", "mal", "mt1", "mt2", "mt5")


def guess_up(positions: np.ndarray, names=None) -> str:
    """The up axis of ``(F, N, 3)`` positions whose source does not say: the axis along which
    the figure is tallest (the median over frames of each frame's extent), pointing from
    the feet to the head where names say which is which (``HIGH_WORDS``, ``LOW_WORDS``),
    else to the side of 0 more than half the points are on (labs put the floor at 0).
    (:class:`~mocapctl.raster.survey.UpGuess`, which takes a take a chunk at a time.)"""
    guess = UpGuess(names, HIGH_WORDS, LOW_WORDS)
    guess.add(positions)
    return guess.axis()


def check_drawable(header, hierarchy, name: str) -> None:
    """RenderError unless the take has points to draw and ``hierarchy`` (a Skeleton or None)
    fits them: only for markers, one joint per marker."""
    count = header.position_count
    if count == 0:
        raise RenderError(f"{name}: the take has neither a skeleton nor markers: nothing to draw")
    if hierarchy is not None:
        if header.markers is None:
            raise RenderError(f"{name}: --hierarchy is for marker takes; this one has its own skeleton")
        if len(hierarchy) != count:
            raise RenderError(f"{name}: --hierarchy has {len(hierarchy)} joints but the take has "
                              f"{count} markers (marker i is drawn as joint i)")


def y_up_basis(up: str, forward: str):
    """The rotation that turns a take of axes ``up``/``forward`` (``formats.conventions.resolve_axes``)
    into render's Y up, +Z forward; None when it is that already."""
    from formats.rotations import change_of_basis

    if (up, forward) == ("y", "z"):
        return None
    return change_of_basis(up, forward, "y", "z")
