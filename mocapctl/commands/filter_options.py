"""What every stream-filter command (trim, resample, smooth, gapfill, normalise) shares.

Options, as decorators: ``INPUT`` (a stream file, ``-`` for stdin, the
default), ``-o/--output`` (``-`` for stdout, the default; a file is written
atomically), ``--force`` (replace an existing output file), ``--batch``
(frames read and processed together: a live source sees up to that many
frames of extra delay; 1 for the least). ``run_filter`` opens the stream,
builds the filter from its header and drives it.
"""

from __future__ import annotations

import click

BATCH_HELP = ("Frames read and processed together (default 256); a live source "
              "sees up to this many frames of delay on top of the filter's own.")


def stream_io(fn):
    fn = click.option("--batch", type=click.IntRange(min=1), default=256, show_default=False,
                      help=BATCH_HELP)(fn)
    fn = click.option("--force", is_flag=True, help="Replace the output file if it exists.")(fn)
    fn = click.option("-o", "--output", default="-", metavar="FILE",
                      help="Where the stream goes (default: - for stdout).")(fn)
    fn = click.argument("input", default="-", metavar="[INPUT]")(fn)
    return fn


def run_filter(input, output, force, batch, make):
    """Read ``input``, ``make(header)`` a filter, write the filtered stream to ``output``.

    ``make`` may raise ValueError for an option that does not fit this stream
    (a cutoff above this stream's Nyquist frequency): it becomes a usage error.
    """
    from mocapctl.files import atomic_output, display_name, is_std, open_input, stdout_binary
    from mocapctl.filters.driver import run
    from mocapctl.stream import StreamReader

    with open_input(input) as fp:
        reader = StreamReader(fp, display_name(input))
        try:
            filt = make(reader.header)
        except ValueError as e:
            from mocapctl.stream import StreamError

            if isinstance(e, StreamError):  # the stream itself (FilterError): exit 2 at the CLI edge
                raise
            raise click.UsageError(str(e)) from None
        if is_std(output):
            run(filt, reader, stdout_binary(), batch)
        else:
            with atomic_output(output, force, inputs=(input,)) as out:
                run(filt, reader, out, batch)
    return filt
