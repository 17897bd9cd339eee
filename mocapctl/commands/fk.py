"""``mocapctl fk``: add world ``positions`` to every frame of a mechanical stream."""

from __future__ import annotations

import click

BATCH = 256  # frames per kernel call at most; fewer when the input is slow


@click.command("fk")
@click.argument("input", default="-", metavar="[INPUT]")
@click.option("-o", "--output", default="-", show_default=True, metavar="FILE",
              help="Write the stream to FILE ('-': standard output).")
@click.option("-f", "--force", is_flag=True, help="Replace the output file if it exists.")
@click.option("--position-channels", type=click.Choice(["replace", "add"]), default="replace",
              show_default=True,
              help="A position channel replaces that axis of the joint's OFFSET (Blender) "
                   "or is added to it (three.js, the 2007 paper's Fig. 8).")
@click.option("--drop-channels", is_flag=True,
              help="Leave the joint angles out of the output frames (positions only).")
def fk(input, output, force, position_channels, drop_channels):
    """Forward kinematics: world positions of every joint and End Site.

    Reads a stream (INPUT, default - for stdin) and writes the same stream
    with a "positions" list ([x, y, z] per skeleton joint, End Sites
    included, in the header's joint order) added to every frame that has
    "channels". The header is passed on unchanged (kind, skeleton, units
    stay: positions are in the skeleton's units); with --drop-channels the
    frames lose their "channels". Frames without channels (an optical
    stream) pass through unchanged. A frame's old "positions" are replaced.
    A null channel makes the positions it moves null.

    Frames are computed in batches of what has already arrived, so frames
    from a realtime source go out as soon as they are computed.

    SIGINT or SIGTERM stops fk between frames: the stream ends with an end
    record whose reason is "interrupted" (as does an input stream that ended
    so), and the exit status is 130 or 143.

    \b
      mocapctl capture --device bvh:walk.bvh | mocapctl fk | mocapctl render -o walk.mp4
    """
    from mocapctl import files, signals
    from formats.stream import LineSource, StreamReader

    with signals.deferred() as stop, files.open_input(input) as fp:
        source = LineSource.wrap(fp)
        with stop.waiting():  # a signal before the header came: nothing written, exit 130/143
            reader = StreamReader(source, files.display_name(input))
        if files.is_std(output):
            _run(reader, files.stdout_binary(), position_channels, drop_channels, stop)
        else:
            with files.atomic_output(output, force, inputs=(input,)) as out:
                _run(reader, out, position_channels, drop_channels, stop)
    stop.exit_if_signalled()


def _run(reader, out, position_channels: str, drop_channels: bool, stop=None) -> None:
    from mocapctl.signals import Stop
    from formats.stream import StreamWriter

    stop = stop or Stop()
    header = reader.header
    writer = StreamWriter(out, header)
    out.flush()
    skeleton = header.skeleton
    if skeleton is None or skeleton.channel_count == 0:
        for batch in stop.pull(reader.batches(BATCH)):  # nothing to compute: pass through
            writer.write_all(batch)
            out.flush()
            if stop.signum:
                break
        writer.end("interrupted" if stop.signum else reader.end_reason)
        return

    import numpy as np

    from formats.stream import channels_array

    forward = None  # imported with the first frame that has channels (numba loads then)
    count = skeleton.channel_count
    buffer = np.empty((BATCH, len(skeleton), 3))
    for batch in stop.pull(reader.batches(BATCH)):
        todo = [f for f in batch if f.get("channels") is not None]
        if todo:
            if forward is None:
                from hal.kinematics import forward
            pos = forward(skeleton, channels_array(todo, count, reader.name), position_channels,
                          out=buffer[:len(todo)])
            unknown = np.isnan(pos).any(axis=2)  # a null channel: that joint and below are unknown
            for frame, p, u, bad in zip(todo, pos, unknown, unknown.any(axis=1).tolist()):
                if bad:
                    p = [None if nan else xyz for nan, xyz in zip(u.tolist(), p.tolist())]
                frame["positions"] = p
                if drop_channels:
                    del frame["channels"]
        writer.write_all(batch)
        out.flush()
        if stop.signum:
            break
    writer.end("interrupted" if stop.signum else reader.end_reason)
