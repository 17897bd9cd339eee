"""``mocapctl info``: what a motion file or frame stream holds."""

import click

from mocapctl import options


@click.command("info")
@options.input_arg
@options.json_opt
@click.option("--names", is_flag=True, help="Also list the joint names and the marker names.")
def info(input, as_json, names):
    """Show joints, markers, frames, rate, duration, rotation orders and extent of FILE.

    FILE is any file mocapctl reads (.bvh, .aoa, .trc, .c3d, .csv, .asf,
    'subject.asf?motion=take.amc', ... by its extension, else by its
    contents) or a frame stream (.ndjson, .jsonl, or any file starting with
    '{'); '-' (the default) reads a stream from standard input. The bounding
    box is shown when the data has positions (optical takes, streams after
    `mocapctl fk`). A stream cut off before its end record is summarised,
    then reported as truncated (exit 1). --names lists the joint and marker
    names after the summary; --json always has them ("joint_names",
    "marker_names").

    \b
      mocapctl info data/walk.bvh
      mocapctl info --names take.c3d
      mocapctl info 'subject.asf?motion=take.amc'
      mocapctl capture --device bvh:data/walk.bvh | mocapctl info -
    """
    from formats.stream import TruncatedStreamError
    from mocapctl import summary

    def show(s):
        if as_json:
            import orjson

            click.echo(orjson.dumps(s, option=orjson.OPT_INDENT_2).decode())
        else:
            click.echo(summary.format_text(s, names=names))

    try:
        s = summary.summarize(input)
    except TruncatedStreamError as e:
        if getattr(e, "summary", None) is not None:  # none when the header itself was cut
            show(e.summary)
        raise
    show(s)
