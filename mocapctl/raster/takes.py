"""What to render: a take's points frame by frame, from anything ``formats.open`` reads.

A :class:`PointFrames` knows its frame rate, the names and hierarchy of its
points, and yields ``(n, count, 3)`` position chunks from the start, Y up: a
take is turned first from the up axis ``render --up`` gives, else the one its
header declares (a C3D's Z, a ``normalise``d stream's), else the one its frames
show (:func:`guess_up`: the axis the figure is tallest along; a note says so).

Its ``survey`` (:class:`~mocapctl.raster.survey.Survey`) is what automatic
framing, rigid marker links and a GIF's palette look at: every frame of a file,
of the first second (at most) of a stream, which keeps only that in memory. A
file read whole anyway (ASF/AMC, a file read with ``partial=yes``) is surveyed
from memory; one read a chunk at a time (BVH, C3D, TRC, AOA, CSV) in a first
pass over its chunks, which also guesses the up axis when the file does not say
it, so a take of any length is drawn in flat memory from two passes over the
file (the survey and the drawing). A TRC, CSV or C3D reader's own first pass is
made on the survey's way (``File.chunks(n, first_pass=False)``), the survey sized
by the count the header declares (``File.declared_frames()``); where the pass
counts another, or none is declared (a CSV), the survey is made again: three
passes. ``head`` holds the first frames (all of a file
read whole, the first second of the others).

There is one way in, :func:`from_file`: a file's take comes as arrays,
``File.chunks(n)`` (or ``File.read()`` for a file read whole), a stream's frames
as they arrive through the codec (``File.reader()``), made arrays once, a chunk
at a time; positions that come with the frames are kept, joint angles without
them go through ``hal.kinematics.forward``. :func:`from_take` and
:func:`from_reader` are its two halves, for a take in memory and a stream.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Iterator

import numpy as np

from formats.conventions import resolve_axes
from hal import kinematics
from mocapctl.raster.errors import RenderError
from mocapctl.raster.survey import Survey, UpGuess

CHUNK = 32  # frames a position chunk holds (a stream is drawn this many frames behind)


@dataclass
class PointFrames:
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
    header: object = None  # the take's formats.model.Header (as read: its own axes)

    def chunks(self) -> Iterator[np.ndarray]:
        """Every frame's positions from the start, in chunks (call once)."""
        if len(self.head):
            yield self.head
        yield from self.rest


def from_file(f, hierarchy=None, up: str | None = None, note=None) -> PointFrames:
    """The take of ``f``, a :class:`formats.registry.File` (``formats.open(path)``; keep it
    open while the take is drawn: a stream is read as it is drawn).

    ``hierarchy``: a Skeleton whose joints give bones between markers (marker i = joint i);
    ``up``, ``note``: as :func:`from_reader`.
    """
    if f.is_stream:
        reader = f.reader()
        return from_reader(reader, hierarchy, max(1, int(round(reader.header.frame_rate))), up, note)
    from formats import registry

    once = f.scans()  # a first pass still due (C3D, TRC, CSV): made on the survey's way
    parts = f.chunks(registry.READER_CHUNK, first_pass=not once)
    first = next(parts)
    if f.format.kept is not None:  # read whole anyway (ASF/AMC, partial=yes): surveyed from memory
        parts.close()
        return from_take(f.read(), f.name, f.source, hierarchy, up, note)
    return _surveyed(f, first, parts, hierarchy, up, note, once)


def _surveyed(f, first, parts, hierarchy, up, note, once: bool) -> PointFrames:
    """A file read a chunk at a time (``first``, then the rest of ``parts``), in two passes:
    the survey (and the up axis, when neither ``up`` nor the file says it), then the frames
    as they are drawn. ``once``: ``parts`` make the format's first pass on the way
    (``File.chunks(first_pass=False)``), their survey sized by the count the header declares
    (``File.declared_frames``); when the pass finds another count, or the header declares
    none (a CSV), the survey is made again in a pass of its own (three passes: the rare case)."""
    from formats import registry

    h = first.header(f.source)
    sized = f.declared_frames() if once else f.frame_count()
    survey = Survey(sized, f.name) if sized is not None else None
    guess = UpGuess(h.names, HIGH_WORDS, LOW_WORDS) \
        if up is None and (once or h.up is None) and h.position_count else None
    if not once:
        check_drawable(h.replace(frame_count=sized), hierarchy, f.name)
    for c in _take_positions(itertools.chain((first,), parts), h, f.name):
        if survey is not None:
            survey.add(c)
        if guess is not None:
            guess.add(c)
    if once:  # the pass made: the header the whole file gives (a C3D's up axis voted)
        h = f.learnt().settle(first, first=True).header(f.source)
        check_drawable(h, hierarchy, f.name)
    h = h.replace(frame_count=f.frame_count())
    if survey is None or survey.frames != h.frame_count:  # sized with another count: made again
        survey = Survey.of(_take_positions(f.chunks(registry.READER_CHUNK), h, f.name), h.frame_count, f.name)
    if up is None and h.up is None:
        up = _noted(guess, f.name, note)
    drawn = _take_positions(f.chunks(registry.READER_CHUNK), h, f.name)
    return _made(h, f.name, drawn, hierarchy, max(1, int(round(h.frame_rate))), up, note, survey)


def from_take(take, name: str, source: str | None = None, hierarchy=None, up: str | None = None,
              note=None) -> PointFrames:
    """A take in memory (a Motion or MarkerTake) as :class:`PointFrames`, every frame held and
    surveyed; ``up``, ``note``: as :func:`from_reader`."""
    h = take.header(source)
    check_drawable(h, hierarchy, name)
    return _made(h, name, _take_positions((take,), h, name), hierarchy, None, up, note)


def from_reader(reader, hierarchy=None, head: int | None = None, up: str | None = None,
                note=None) -> PointFrames:
    """The take of a stream (a :class:`~formats.stream.StreamReader`, what ``File.reader()``
    gives for one), buffering ``head`` frames (None: every frame), which are surveyed for framing.

    ``up``: the take's up axis (``render --up``), over what its header says; when
    neither says, :func:`guess_up` finds it from the buffered frames and ``note``
    (a callable taking one line, or None) is told so."""
    h = reader.header
    check_drawable(h, hierarchy, reader.name)
    return _made(h, reader.name, _record_positions(reader, h), hierarchy, head, up, note)


def _made(h, name: str, raw, hierarchy, head: int | None, up: str | None, note, survey=None) -> PointFrames:
    """The PointFrames of ``raw`` position chunks (as read) of the take ``h`` heads: ``head``
    frames buffered (None: all), turned Y up; ``survey`` (of every frame, as read), else one
    of the buffered frames."""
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
    if survey is None:
        survey = Survey.of([first], len(first), name)
    if up is None and h.up is None:
        up = _noted(_guess_of([first], h.names), name, note)
    axis, forward = resolve_axes(up, None, h.up, h.forward)
    basis = y_up_basis(axis, forward)
    chunks = raw if basis is None else (c @ basis.T for c in raw)
    if basis is not None:
        first = first @ basis.T
    return PointFrames(h.frame_rate, h.position_count, h.names, hierarchy if hierarchy is not None else h.skeleton,
                       h.markers is not None, first, chunks, h.frame_count, name, axis,
                       survey.turned(basis), h)


def _check_skeleton(h, name: str, index: int) -> None:
    """RenderError unless frames without positions (from ``index`` on) have a skeleton to
    compute them from (forward kinematics of their joint channels)."""
    if h.skeleton is None or h.markers is not None:
        raise RenderError(f"{name}: frame {index} has no positions and the take "
                          "has no skeleton to compute them from")


def _take_positions(parts, h, name: str) -> Iterator[np.ndarray]:
    """``(n, count, 3)`` float64 position chunks of up to CHUNK frames of ``parts``, takes in
    order (``File.chunks``): their positions, else forward kinematics of their channels."""
    at = 0  # frames before the current part
    for take in parts:
        positions = take.positions
        for lo in range(0, take.frame_count, CHUNK):
            if positions is not None:
                yield np.asarray(positions[lo:lo + CHUNK], dtype=np.float64)
            else:
                _check_skeleton(h, name, at + lo)
                yield kinematics.forward(h.skeleton, np.ascontiguousarray(take.channels[lo:lo + CHUNK], dtype=np.float64))
        at += take.frame_count


def _record_positions(reader, h) -> Iterator[np.ndarray]:
    """``(n, count, 3)`` position chunks of a stream's frames, made arrays once: the positions
    that came with the frames, else forward kinematics of the joint angles (both, in a chunk
    where some frames carry positions and some do not: ``hal.kinematics.frame_positions``)."""
    from formats.stream import positions_array

    name, count = reader.name, h.position_count
    for frames in reader.chunks(CHUNK):
        if all(f.get("positions") is not None for f in frames):
            yield positions_array(frames, count, name)
            continue
        _check_skeleton(h, name, frames[0]["index"])
        yield kinematics.frame_positions(h.skeleton, frames, name)


def _guess_of(chunks, names) -> UpGuess:
    guess = UpGuess(names, HIGH_WORDS, LOW_WORDS)
    for c in chunks:
        guess.add(c)
    return guess


def _noted(guess: UpGuess, name: str, note) -> str:
    """The axis ``guess`` found, and ``note`` told so."""
    axis = guess.axis()
    if note is not None:
        note(f"{name} does not say its up axis: drawing {axis} up, the axis the figure is "
             "tallest along (--up to choose)")
    return axis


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
