"""What every stream-filter command (trim, resample, smooth, gapfill, normalise) shares.

Options, as decorators: ``INPUT`` (a stream file, ``-`` for stdin, the
default), ``-o/--output`` (``-`` for stdout, the default; a file is written
atomically), ``-f/--force`` (replace an existing output file), ``--batch``
(at most that many frames processed together; a batch ends early when the
next frame has not arrived, so a realtime source is not held back).
``run_filter`` opens the stream, builds the filter from its header and
drives it.
"""

from __future__ import annotations

import click

BATCH_HELP = ("At most this many frames processed together (default 256); a batch "
              "ends early when the next frame has not arrived yet, so a live source adds no delay.")


def stream_io(fn):
    """INPUT, -o/--output, -f/--force (the shared ones from mocapctl.options) and --batch."""
    from mocapctl.options import force_opt, input_arg, output_opt

    fn = click.option("--batch", type=click.IntRange(min=1), default=256, show_default=False,
                      help=BATCH_HELP)(fn)
    return input_arg(output_opt(force_opt(fn)))


def run_filter(input, output, force, batch, make):
    """Read ``input``, ``make(header)`` a filter, write the filtered stream to ``output``.

    ``make`` may raise ValueError for an option that does not fit this stream
    (a cutoff above this stream's Nyquist frequency): it becomes a usage error.
    """
    from mocapctl import signals

    # SIGINT/SIGTERM end the output stream between batches, reason "interrupted" (exit 130/143)
    with signals.deferred() as stop:
        filt = _run_filter(input, output, force, batch, make, stop)
    stop.exit_if_signalled()
    return filt


def _run_filter(input, output, force, batch, make, stop):
    from mocapctl.files import atomic_output, display_name, is_std, open_input, stdout_binary
    from mocapctl.filters.driver import run
    from formats.stream import LineSource, StreamReader

    with open_input(input) as fp:
        with stop.waiting():
            reader = StreamReader(LineSource.wrap(fp), display_name(input))
        try:
            filt = make(reader.header)
        except ValueError as e:
            from formats.stream import StreamError

            if isinstance(e, StreamError):  # the stream itself (FilterError): exit 2 at the CLI edge
                raise
            raise click.UsageError(str(e)) from None
        if is_std(output):
            run(filt, reader, stdout_binary(), batch, stop)
        else:
            with atomic_output(output, force, inputs=(input,)) as out:
                run(filt, reader, out, batch, stop)
    return filt
