"""Converting takes between files and streams: the library behind ``mocapctl convert``.

``convert(INPUT, OUTPUT, opts)`` opens both with ``formats.open`` (the format
from ``--from``/``--to``, a ``?format=``, the extension or the contents; ``-``
is the stream on stdin/stdout), reads the input whole, turns it into what the
output's format holds (:mod:`.transform`: forward kinematics for motion →
markers, inverse kinematics for markers → motion, rotation order, lengths,
frame rate) and writes it: to stdout, or to a file through a temporary one
renamed into place when complete, never over an input.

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
        dst.write(transform(read(src, opts), src, holds, opts), opts.precision, target=tmp)
    return opts


def read(src, opts: Options):
    """What ``src`` (a ``formats`` File) holds: a Motion or a MarkerTake. A stream cut off
    before its end record is an error, unless ``opts.partial``: then the frames that
    arrived are the take, and a note says how many."""
    try:
        take = src.read()
        opts.notes.extend(take.metadata.get("notes", ()))  # the reader's remarks (a Time column, --partial)
        if take.frame_count == 0:
            how = (f"; give it one: '{src.path}?motion=TAKE.amc'" if src.properties.name == "asf" else "")
            opts.notes.append(f"{src.name}: the take has no frames, so neither has the output{how}")
        return take
    except TruncatedStreamError as e:
        partial = getattr(e, "partial", None)  # None: cut inside its header
        if not opts.partial or partial is None:
            raise
        opts.notes.append(f"{e} (--partial: converted the {e.frames} frames that arrived)")
        partial.metadata.setdefault("source", src.source)
        return partial
