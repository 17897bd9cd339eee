"""``mocapctl info``: what a motion file or frame stream holds."""

import click

from mocapctl import options


def _looks_like_stream(fp) -> bool:
    head = fp.peek(64)[:64] if hasattr(fp, "peek") else b""
    return head.lstrip().startswith(b"{")


@click.command("info")
@options.input_arg
@options.json_opt
def info(input, as_json):
    """Show joints, markers, frames, rate, duration, rotation orders and extent of FILE.

    FILE is a motion file (.bvh, .aoa, ... by its extension) or a frame
    stream (.ndjson, .jsonl, or any file starting with '{'); '-' (the
    default) reads a stream from standard input. The bounding box is shown
    when the data has positions (optical takes, streams after `mocapctl fk`).
    A stream cut off before its end record is summarised, then reported as
    truncated (exit 1).

    \b
      mocapctl info data/walk.bvh
      mocapctl capture --device bvh:data/walk.bvh | mocapctl info -
    """

    from mocapctl import files, summary
    from formats.stream import StreamReader, TruncatedStreamError

    def show(s):
        if as_json:
            import orjson

            click.echo(orjson.dumps(s, option=orjson.OPT_INDENT_2).decode())
        else:
            click.echo(summary.format_text(s))

    name = files.display_name(input)
    is_stream = files.is_stream_path(input)
    with files.open_input(input) as fp:
        if not is_stream and _looks_like_stream(fp):
            is_stream = True
        if is_stream:
            try:
                s = summary.summarize_stream(StreamReader(fp, name))
            except TruncatedStreamError as e:
                if getattr(e, "summary", None) is not None:  # none when the header itself was cut
                    show(e.summary)
                raise
            show(s)
            return
    from formats import registry

    try:
        fmt = registry.by_extension(input)
    except KeyError as e:
        raise click.BadParameter(e.args[0], param_hint="FILE") from None
    data = fmt.load().read(input)
    if fmt.holds == "motion":
        show(summary.summarize_motion(data, name, fmt.name))
    else:
        show(summary.summarize_take(data, name, fmt.name))
