"""``mocapctl trim``: keep a range of frames."""

from __future__ import annotations

import click

from mocapctl.commands.filter_options import run_filter, stream_io


class TimeType(click.ParamType):
    name = "TIME"

    def convert(self, value, param, ctx):
        from mocapctl.filters.trim import parse_time

        try:
            return parse_time(value)
        except ValueError as e:
            self.fail(str(e), param, ctx)


@click.command("trim")
@stream_io
@click.option("--start", type=int, default=None, help="First frame kept (negative: from the end).")
@click.option("--end", type=int, default=None, help="First frame no longer kept (exclusive; negative: from the end).")
@click.option("--from", "t_from", type=TimeType(), default=None,
              help="First time kept: 1.5, 1.5s, 500ms, 2min.")
@click.option("--to", "t_to", type=TimeType(), default=None, help="Time no longer kept (exclusive).")
def trim(input, output, force, batch, start, end, t_from, t_to):
    """Keep frames [start, end) of a stream, like a Python slice, or the times [from, to).

    Frame indices and times are renumbered from 0; the header's frame_count
    is updated when it was known. Once --end is reached the stream ends
    (reason "stopped") without reading further, so it also cuts live
    streams.

    \b
      mocapctl trim --start 120 --end -120 take.stream
      mocapctl trim --from 1.5s --to 4s -

    Latency: none for non-negative frames or times; --end -N holds N
    frames back; --start -N emits the last N frames when the stream ends.

    A range that starts past the end of the take gives a stream without
    frames (exit 0) and a note on stderr saying how long the take was.
    """
    if (start is not None or end is not None) and (t_from is not None or t_to is not None):
        raise click.UsageError("give frames (--start/--end) or times (--from/--to), not both")
    if t_from is not None and t_to is not None and t_to <= t_from:
        raise click.BadParameter(f"--to {t_to:g}s must come after --from {t_from:g}s", param_hint="--to")
    if start is not None and end is not None and (start < 0) == (end < 0) and end <= start:
        raise click.BadParameter(f"--end {end} must come after --start {start}", param_hint="--end")

    def make(header):
        from mocapctl.filters.trim import Trim

        return Trim(header, start, end, t_from, t_to)

    filt = run_filter(input, output, force, batch, make)
    for note in getattr(filt, "notes", ()):
        click.echo(f"mocapctl trim: {note}", err=True)
