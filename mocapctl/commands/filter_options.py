"""What every stream-filter command (trim, resample, smooth, gapfill, normalise, fk) shares.

Options, as decorators: ``INPUT`` (a stream, ``-`` for stdin, the default,
or any file ``formats.open`` reads: ``walk.bvh``, ``take.c3d``,
``subject.asf?motion=take.amc``), ``-o/--output`` (``-`` for stdout, the
default; a file is written atomically), ``-f/--force`` (replace an existing output file), ``--batch``
(at most that many frames processed together; a batch ends early when the
next frame has not arrived, so a realtime source is not held back).
``run_filter`` opens the input, builds the filter from its header and
drives it (``mocapctl.filters.driver.filter_file``).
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
    """Read ``input``, ``make(header)`` a filter, write the filtered stream to ``output``
    (``mocapctl.filters.driver.filter_file``); returns the filter.

    ``make`` may raise ValueError for an option that does not fit this stream
    (a cutoff above this stream's Nyquist frequency): it becomes a usage error.
    SIGINT/SIGTERM end the output stream between batches, reason "interrupted"
    (exit 130/143); before the header came, nothing is written.
    """
    from mocapctl import signals
    from mocapctl.filters.driver import filter_file

    def checked(header):
        try:
            return make(header)
        except ValueError as e:
            if getattr(e, "exit_code", None) is not None:  # a typed error (FilterError): as it is
                raise
            raise click.UsageError(str(e)) from None

    with signals.deferred() as stop:
        filt = filter_file(input, output, checked, force, batch, stop)
    stop.exit_if_signalled()
    return filt
