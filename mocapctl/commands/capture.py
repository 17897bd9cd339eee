"""``mocapctl capture``: open a device and write its frames as a stream."""

import click

from mocapctl import options


@click.command("capture")
@options.device_opt
@options.frames_opt
@options.realtime_opt
@options.loop_opt
@options.output_opt
@options.force_opt
@click.option("--stats", is_flag=True,
              help="At the end, print on stderr the frames written and dropped and, with "
                   "--realtime, each frame's lateness after it was written (mean, p99, max) "
                   "and the last frame's (drift).")
def capture(device, frames, realtime, loop, output, force, stats):
    """Capture frames from a device and write them as a frame stream.

    The stream (header, frames, end record) goes to standard output or
    FILE. By default frames come as fast as the reader takes them; with
    --realtime at the device's frame rate, each one flushed.

    Ctrl-C (SIGINT) or SIGTERM stops the device: the stream still ends with
    an end record whose reason is "interrupted" (an output file is kept),
    and the exit status is 130 (SIGINT) or 143 (SIGTERM), as for any
    interrupted command.

    With --realtime the stream stays on the clock: when the reader holds the
    capture up by more than a frame period, the frames whose time has passed
    are skipped, not queued (their "time" values are left out of the stream,
    the index stays gapless), and the end record counts them in "dropped".
    A live device (tcp://, ws://) is paced by its server, which drops frames
    for a reader slower than its source: capture says so on stderr in one
    line, and the end record counts them in "dropped".

    \b
      mocapctl capture --device bvh:data/walk.bvh | mocapctl info -
      mocapctl capture --device synth:walk --loop --realtime --frames 600 -o take.ndjson
    """
    from mocapctl.capture import capture as run

    run(device, output, force, realtime=realtime, loop=loop, frames=frames, stats=stats)
