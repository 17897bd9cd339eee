"""``mocapctl fk``: add world ``positions`` to every frame of a mechanical stream."""

from __future__ import annotations

import click

from mocapctl.commands.filter_options import run_filter, stream_io
from mocapctl.options import position_channels_opt


@click.command("fk")
@stream_io
@position_channels_opt
@click.option("--drop-channels", is_flag=True,
              help="Leave the joint angles out of the output frames (positions only).")
def fk(input, output, force, batch, position_channels, drop_channels):
    """Forward kinematics: world positions of every joint and End Site.

    Reads a stream (FILE, or - for stdin, the default) or any motion file mocapctl
    reads (walk.bvh, 'subject.asf?motion=take.amc') and writes the stream
    with a "positions" list ([x, y, z] per skeleton joint, End Sites
    included, in the header's joint order) added to every frame that has
    "channels". The header is passed on unchanged (kind, skeleton, units
    stay: positions are in the skeleton's units); with --drop-channels the
    frames lose their "channels". Frames without channels (an optical
    stream) pass through unchanged. A frame's old "positions" are replaced.
    A null channel makes the positions it moves null.

    The header goes out at once; frames are computed in batches of what has
    already arrived, so frames from a realtime source go out as soon as they
    are computed.

    SIGINT or SIGTERM stops fk between frames: the stream ends with an end
    record whose reason is "interrupted" (as does an input stream that ended
    so), and the exit status is 130 or 143.

    \b
      mocapctl capture --device bvh:walk.bvh | mocapctl fk | mocapctl render -o walk.mp4
      mocapctl fk walk.bvh -o walk.ndjson
    """
    from formats.registry import display_name

    def make(header):
        from mocapctl.filters.fk import ForwardKinematics

        return ForwardKinematics(header, position_channels, drop_channels, name=display_name(input))

    run_filter(input, output, force, batch, make)
