"""``mocapctl capture``: open a device and write its frames as a stream."""

import contextlib

import click

from mocapctl import options

EXIT_SIGNAL_BASE = 128  # exit status 128 + signal number after an interruption (130, 143)


@contextlib.contextmanager
def _stop_on_signals(device):
    """While inside, SIGINT and SIGTERM stop ``device`` instead of killing the process.

    Yields a list that holds the signal number once one arrived.
    """
    import signal
    import threading

    caught: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield caught
        return

    def handler(signum, _frame):
        if not caught:
            caught.append(signum)
        device.stop("interrupted")  # only sets a flag: safe in a handler

    wanted = [signal.SIGINT, signal.SIGTERM]
    previous = {s: signal.signal(s, handler) for s in wanted}
    try:
        yield caught
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


@contextlib.contextmanager
def _output(path, force, inputs=()):
    from mocapctl import files

    if files.is_std(path):
        yield files.stdout_binary()
    else:
        with files.atomic_output(path, force=force, inputs=inputs) as fp:
            yield fp


def _device_files(dev) -> list[str]:
    """The files a device reads (its path, file options like ``hierarchy=``): never outputs."""
    import os

    found = [dev.path] + [v for v in dev.settings.values() if isinstance(v, str)]
    return [p for p in found if p and os.path.isfile(p)]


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
@click.pass_context
def capture(ctx, device, frames, realtime, loop, output, force, stats):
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

    \b
      mocapctl capture --device bvh:data/walk.bvh | mocapctl info -
      mocapctl capture --device synth:walk --loop --realtime --frames 600 -o take.ndjson
    """
    import hal
    from mocapctl.stream import Header, StreamWriter

    settings = {}
    if realtime:
        settings["realtime"] = True
    if loop:
        settings["loop"] = True
    if frames is not None:
        settings["limit"] = frames
    with hal.open(device, **settings) as dev:
        caps = dev.caps()
        header = Header(kind=caps.kind, frame_rate=caps.frame_rate, source=device,
                        frame_count=caps.frame_count, units=caps.units,
                        skeleton=dev.skeleton, markers=dev.markers)
        paced = dev.settings["realtime"]
        meter = None
        if stats:
            from mocapctl.pacing import PacingStats

            meter = PacingStats(dev)
        with _output(output, force, _device_files(dev)) as fp, _stop_on_signals(dev) as caught:
            writer = StreamWriter(fp, header, flush_each=paced)
            if not caught:
                for frame in dev.frames():
                    writer.write(frame.to_record())
                    if meter is not None:
                        meter.add(frame)
                    if caught:
                        break
            extra = {"dropped": dev.frames_dropped} if paced else {}
            writer.end("interrupted" if caught else (dev.end_reason or "complete"), **extra)
    if meter is not None:
        click.echo(meter.report(), err=True)
    if caught:
        ctx.exit(EXIT_SIGNAL_BASE + caught[0])
