"""Converting takes between files and streams: the library behind ``mocapctl convert``.

``convert(INPUT, OUTPUT, opts)`` opens both with ``formats.open`` (the format
from ``--from``/``--to``, a ``?format=``, the extension or the contents; ``-``
is the stream on stdin/stdout), turns the input into what the output's format
holds (:mod:`.transform`: forward kinematics for motion → markers, inverse
kinematics for markers → motion, rotation order, lengths, frame rate) and
writes it: to stdout, or to a file through a temporary one renamed into place
when complete, never over an input.

Conversions go a chunk of frames at a time (:func:`chunked`), so memory
does not grow with the take: the input read a block at a time (BVH, C3D, TRC,
AOA, CSV, a stream; ASF/AMC are read whole), each chunk transformed and written
as it comes (BVH, TRC, AOA, C3D, CSV outputs), a frame count the input's
header did not give patched into the output's header at the end. What carries
across chunks (:class:`.transform.Transform`): the resampler's last frame
(``--fps``), the last frame's angles (``--rotation-order``, IK), and for
inverse kinematics (markers → motion) what a first pass over the input found
(which markers are ever seen, where each gap ends). A marker output waits for
the input's end in a spool on disk (:mod:`.spool`) where the default decimals
of a text output need the whole take's figure size, or a TRC, CSV or C3D input
its first pass: that pass is then made on the way, and the input read once.
``--partial``, stream outputs, and IK of a stream on stdin (it cannot be read
twice) take the whole take.

The parts: :mod:`.options` (:class:`Options`, :class:`ConvertError`),
:mod:`.transform`, :mod:`.markers` (which marker is which joint),
:mod:`.scaling` (``--scale``, ``--units``), :mod:`.spool`. Everything raises typed errors
(``FormatError`` and its ``ConvertError``, ``StreamError``,
``KinematicsError``, ``OSError``); the CLI edge reports them.
"""

from __future__ import annotations

import itertools

import formats
from formats.stream import TruncatedStreamError
from mocapctl import files
from mocapctl.convert.options import ConvertError, Options
from mocapctl.convert.transform import Transform, transform

__all__ = ["convert", "read", "Options", "ConvertError", "transform"]


def convert(input_path, output_path, opts: Options | None = None, from_format: str | None = None,
            to_format: str | None = None) -> Options:
    """Read ``input_path``, convert, write ``output_path``; returns ``opts`` with its notes."""
    opts = opts or Options()
    if opts.markers not in ("all", "joints"):
        raise ValueError("markers must be 'all' or 'joints'")
    src = formats.open(input_path, from_format)
    if opts.partial and "partial" in {o.name for o in src.properties.options} and "partial" not in src.options:
        src = formats.open(input_path, from_format, partial="yes")  # a file cut short (C3D)
    dst = formats.open(output_path, to_format, writing=True)
    dst.check_precision(opts.precision)  # before the work, not after it
    holds = dst.properties.holds
    if files.is_std(dst.path):
        with files.output(dst.path) as fp:
            dst.write(transform(read(src, opts), src, holds, opts), opts.precision, target=fp)
        return opts
    inputs = src.paths + (formats.input_paths(opts.hierarchy) if opts.hierarchy is not None else [])
    inputs += [opts.marker_map] if opts.marker_map is not None else []
    # The temporary output exists from here on, and is removed if anything fails.
    with files.atomic_path(dst.path, opts.force, inputs=inputs) as tmp:
        if chunked(src, dst, opts):
            from hal.ik import NotStreamable

            noted = len(opts.notes)
            try:
                write_chunks(src, dst, opts, tmp)
                return opts
            except NotStreamable:  # IK by chunks would not give the whole take's bytes
                del opts.notes[noted:]
        dst.write(transform(read(src, opts), src, holds, opts), opts.precision, target=tmp)
    return opts


CHUNK = 4096  # frames read, transformed and written at a time


def chunked(src, dst, opts: Options) -> bool:
    """Whether converting ``src`` to ``dst`` goes a chunk of frames at a time: when the
    output's format writes in chunks and ``--partial`` is not given (a cut input has fewer
    frames than its header declares: the output's count, written as declared when a
    chunked output starts, would have to be patched in, padded, where the whole take
    writes the figure; and a cut BVH, AOA or C3D file is read whole anyway).
    :func:`write_chunks` may still take the whole take (a stream on stdin that the
    conversion would have to read twice)."""
    return dst.format.Writer is not None and not opts.partial


def write_chunks(src, dst, opts: Options, path: str) -> None:
    """Convert ``src`` into ``path`` (``dst``'s format) a chunk at a time; the bytes are those
    the whole take would give (tests/test_output_checksums.py). Inverse kinematics first
    reads the input once (:meth:`.transform.Transform.first_pass`); ``hal.ik.NotStreamable``
    if its chunks did not solve as the whole take does (then convert solves it whole). A text
    output of markers with ``AUTO`` decimals waits for the input's end (:func:`_write_spooled`),
    so what the input's first pass finds (C3D, TRC, CSV: ``File.scanned``) is found on the
    way, and the input is read once."""
    holds = dst.properties.holds
    step = Transform(src, holds, opts)
    auto = opts.precision is None and dst.properties.precision and holds == "markers"
    # what waits for the input's end: AUTO decimals (the figure's size), and the frames of an input
    # whose first pass is then made on the way (nothing before the end needs its rate or axes)
    spooled = auto or (holds == "markers" and opts.fps is None and src.scans())
    learn = spooled and opts.fps is None
    again = not (src.is_stream and files.is_std(src.path))  # the input can be read a second time
    ik_pass = again and src.properties.holds == "markers" and holds == "motion"  # its first pass makes the input's
    parts = src.chunks(CHUNK, first_pass=not (learn or ik_pass))
    first = next(parts)
    solves = step.solves(first)
    frames = None
    if solves and again:  # IK: a first pass for what it needs from the whole take (from the first chunk on)
        frames = step.first_pass(itertools.chain((first,), parts))
        parts = src.chunks(CHUNK)
        first = next(parts)
    if spooled:
        with open(path, "wb") as fp:
            _write_spooled(first, parts, src, step, dst, opts, fp, learn, auto)
        return
    _remark(first, src, opts, empty=False)  # the reader's remarks are the first chunk's
    if not solves:
        frames = src.frame_count()  # a stream's: the header chunks() read
    frames = step.count(frames, first.frame_rate)
    if (frames is None and dst.properties.name == "c3d") or (solves and (not again or not frames)):
        # C3D's parameters hold the count first; IK needs a first pass
        take = join([first, *parts])
        _remark(take, src, opts, notes=False)
        dst.write(transform(take, src, holds, opts), opts.precision, target=path)
        return
    with open(path, "wb") as fp:
        writer = _write(map(step, itertools.chain((first,), parts)), dst, frames, opts.precision, fp)
        _remark(first, src, opts, notes=False, empty=writer.done == 0)
        step.finish()
        writer.finish()


def _write(chunks, dst, frames: int | None, precision, fp, **extra):
    """``dst``'s writer (not finished yet) of the converted ``chunks`` (one at least) on ``fp``."""
    writer = None
    for out in chunks:
        if writer is None:
            writer = dst.writer(out, frames, precision, target=fp, **extra)
        writer.write(out)
    return writer


def _write_spooled(first, rest, src, step, dst, opts: Options, fp, learn: bool, auto: bool) -> None:
    """Write the chunks ``first`` and ``rest`` of ``src`` converted by ``step`` to ``fp`` once
    the input's end has come: the chunks, converted as they are read, wait in a
    :class:`.spool.Spool` (on disk) until the last one. Then the count is known, ``auto``:
    the ``AUTO`` decimals the figure size of the whole converted take gives, and ``learn``:
    for a format whose first pass was made on the way (``File.learnt``), the rate, axes,
    metadata and remarks of the whole file, which each chunk gets (``Scan.settle``: without
    ``--fps``, marker chunks pass through the conversion with these as they are)."""
    from mocapctl.convert.spool import Spool

    with Spool() as spool:
        for part in itertools.chain((first,), rest):
            spool.add(step(part))
        scanned = src.learnt() if learn else None
        chunks = spool.chunks()
        if scanned is not None:
            first = scanned.settle(first, first=True)
            chunks = (scanned.settle(out, first=not i) for i, out in enumerate(chunks))
        _remark(first, src, opts, empty=False)  # the reader's remarks are the first chunk's
        frames = step.count(src.frame_count(), first.frame_rate)
        extra = {"size": spool.size()} if auto else {}
        writer = _write(chunks, dst, spool.frames if frames is None else frames, opts.precision, fp, **extra)
    _remark(first, src, opts, notes=False, empty=writer.done == 0)
    step.finish()
    writer.finish()


def join(parts):
    """One take of consecutive chunks (``File.chunks``)."""
    from dataclasses import replace

    import numpy as np

    from formats.model import Motion

    head = parts[0]
    if isinstance(head, Motion):
        positions = None if any(p.positions is None for p in parts) else np.concatenate([p.positions for p in parts])
        return replace(head, channels=np.concatenate([p.channels for p in parts]), positions=positions)
    times = None if any(p.times is None for p in parts) else np.concatenate([p.times for p in parts])
    return replace(head, positions=np.concatenate([p.positions for p in parts]), times=times)


def _remark(take, src, opts: Options, notes: bool = True, empty: bool | None = None) -> None:
    """Add to ``opts.notes`` the reader's remarks on ``take`` (a Time column, --partial) and,
    when the take has no frames (``empty``; None: ``take`` is the whole take), that the output
    has none either."""
    if notes:
        opts.notes.extend(take.metadata.get("notes", ()))
    if take.frame_count == 0 if empty is None else empty:
        how = (f"; give it one: '{src.path}?motion=TAKE.amc'" if src.properties.name == "asf" else "")
        opts.notes.append(f"{src.name}: the take has no frames, so neither has the output{how}")


def read(src, opts: Options):
    """What ``src`` (a ``formats`` File) holds: a Motion or a MarkerTake. A stream cut off
    before its end record is an error, unless ``opts.partial``: then the frames that
    arrived are the take, and a note says how many."""
    try:
        take = src.read()
        _remark(take, src, opts)
        return take
    except TruncatedStreamError as e:
        partial = getattr(e, "partial", None)  # None: cut inside its header
        if not opts.partial or partial is None:
            raise
        opts.notes.append(f"{e} (--partial: converted the {e.frames} frames that arrived)")
        partial.metadata.setdefault("source", src.source)
        return partial
