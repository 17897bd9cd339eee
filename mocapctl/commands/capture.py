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
    import hal
    from formats.stream import StreamWriter, frame_record
    from mocapctl import files, signals

    settings = {}
    if realtime:
        settings["realtime"] = True
    if loop:
        settings["loop"] = True
    if frames is not None:
        settings["limit"] = frames
    with hal.open(device, **settings) as dev:
        header = dev.header(device)
        paced = dev.settings["realtime"]
        live = not dev.realtime_capable  # a network device: the server paces it, and drops
        meter = None
        if stats:
            from mocapctl.pacing import PacingStats

            meter = PacingStats(dev)
        # a signal stops the device (a flag its realtime sleep sees): the frame being
        # delivered is the last, the stream ends "interrupted", the exit status is 130/143
        with files.output(output, force, dev.input_files()) as fp, \
                signals.deferred(on_signal=lambda _: dev.stop("interrupted")) as stop:
            writer = StreamWriter(fp, header, flush_each=paced)
            if not stop.signum:
                for frame in dev.frames():
                    writer.write(frame_record(frame.time, frame.channels, frame.positions,
                                              wall=frame.wall, latency=frame.latency,
                                              source_index=frame.source_index))
                    if meter is not None:
                        meter.add(frame)
                    if stop.signum:
                        break
            extra = {"dropped": dev.frames_dropped} if paced or live else {}
            if dev.end_detail:
                extra["detail"] = dev.end_detail
            writer.end("interrupted" if stop.signum else (dev.end_reason or "complete"), **extra)
    note = dev.dropped_note() if live and dev.frames_dropped else None
    if meter is not None:
        click.echo(meter.report(), err=True)
    if live and dev.frames_dropped and (meter is None or note is not None):
        from mocapctl.pacing import dropped_line

        click.echo(dropped_line(device, dev.frames_dropped, note), err=True)
    stop.exit_if_signalled()
