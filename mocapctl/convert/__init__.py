"""Converting takes between files and streams: the library behind ``mocapctl convert``.

``convert(INPUT, OUTPUT, opts)`` opens both with ``formats.open`` (the format
from ``--from``/``--to``, a ``?format=``, the extension or the contents; ``-``
is the stream on stdin/stdout), turns the input into what the output's format
holds (:mod:`.transform`: forward kinematics for motion → markers, inverse
kinematics for markers → motion, rotation order, lengths, frame rate) and
writes it: to stdout, or to a file through a temporary one renamed into place
when complete, never over an input.

Most conversions go a chunk of frames at a time (:func:`chunked`), so memory
does not grow with the take: the input read a block at a time (BVH, C3D, TRC,
AOA, CSV, a stream; ASF/AMC are read whole), each chunk transformed and written
as it comes (BVH, TRC, AOA, C3D, CSV outputs), a frame count the input's
header did not give patched into the output's header at the end. Inverse
kinematics (markers → motion), ``--fps``, ``--rotation-order`` (angles
unwrapped across frames), ``--partial`` and stream outputs take the whole take.

The parts: :mod:`.options` (:class:`Options`, :class:`ConvertError`),
:mod:`.transform`, :mod:`.markers` (which marker is which joint),
:mod:`.scaling` (``--scale``, ``--units``). Everything raises typed errors
(``FormatError`` and its ``ConvertError``, ``StreamError``,
``KinematicsError``, ``OSError``); the CLI edge reports them.
"""

from __future__ import annotations

import formats
from formats.stream import TruncatedStreamError
from mocapctl import files
from mocapctl.convert.options import ConvertError, Options
from mocapctl.convert.transform import transform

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
    inputs = src.paths + [p for p in (opts.hierarchy, opts.marker_map) if p is not None]
    # The temporary output exists from here on, and is removed if anything fails.
    with files.atomic_path(dst.path, opts.force, inputs=inputs) as tmp:
        if chunked(src, dst, opts):
            write_chunks(src, dst, opts, tmp)
        else:
            dst.write(transform(read(src, opts), src, holds, opts), opts.precision, target=tmp)
    return opts


CHUNK = 4096  # frames read, transformed and written at a time


def chunked(src, dst, opts: Options) -> bool:
    """Whether converting ``src`` to ``dst`` goes a chunk of frames at a time: when the
    output's format writes in chunks and nothing asks for the whole take (inverse
    kinematics solves markers into motion over the whole take; ``--fps`` looks ahead;
    ``--rotation-order`` unwraps angles across frames; ``--partial`` keeps what a cut
    stream gave)."""
    if not dst.properties.writer or opts.fps is not None or opts.rotation_order or opts.partial:
        return False
    return not (dst.properties.holds == "motion" and src.properties.holds != "motion")


def write_chunks(src, dst, opts: Options, path: str) -> None:
    """Convert ``src`` into ``path`` (``dst``'s format) a chunk at a time; the bytes are those
    the whole take would give (tests/test_output_checksums.py)."""
    holds = dst.properties.holds
    parts = src.takes(CHUNK)
    first = next(parts)
    _remark(first, src, opts, empty=False)  # the reader's remarks are the first chunk's
    frames = src.frame_count()  # a stream's: the header takes() read
    auto = opts.precision is None and dst.properties.precision and holds == "markers"
    again = not (src.is_stream and files.is_std(src.path))  # the input can be read a second time
    if (frames is None and (dst.properties.name == "c3d" or auto)) or (auto and not again):
        # C3D's parameters hold the count first; AUTO decimals need the figure's size first
        take = join([first, *parts])
        _remark(take, src, opts, notes=False)
        dst.write(transform(take, src, holds, opts), opts.precision, target=path)
        return
    extra = {}
    if auto:  # the decimals that keep the whole take's figure exact: a first pass for its size
        from formats._text import figure_size_chunks

        sized = (transform(part, src, holds, opts).positions for part in src.takes(CHUNK))
        extra["size"] = figure_size_chunks(sized, frames)
    with open(path, "wb") as fp:
        writer = None
        for part in _chain(first, parts):
            out = transform(part, src, holds, opts)
            if writer is None:
                writer = dst.writer(out, frames, opts.precision, target=fp, **extra)
            writer.write(out)
        _remark(first, src, opts, notes=False, empty=writer.done == 0)
        writer.finish()


def _chain(first, rest):
    yield first
    yield from rest


def join(parts):
    """One take of consecutive chunks (``File.takes``)."""
    from dataclasses import replace

    import numpy as np

    from formats.model import Motion

    head = parts[0]
    if isinstance(head, Motion):
        positions = None if any(p.positions is None for p in parts) else np.concatenate([p.positions for p in parts])
        return replace(head, channels=np.concatenate([p.channels for p in parts]), positions=positions)
    return replace(head, positions=np.concatenate([p.positions for p in parts]))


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
