"""``mocapctl serve``: publish a device or a stream to network clients."""

import click

from mocapctl import options


@click.command("serve")
@options.input_arg
@click.option("--device", "-d", "device", default=None, metavar="URI",
              help="Serve this device (as `capture --device`); else serve FILE (a file or "
                   "stream, '-' for stdin).")
@click.option("--listen", "-l", "listen", multiple=True, required=True, metavar="ENDPOINT",
              help="Where to serve (repeatable): tcp://HOST:PORT (our NDJSON stream), "
                   "ws://HOST:PORT (one record per WebSocket message), osc://HOST:PORT?profile=vmc "
                   "(VMC bundles sent to that receiver). Port 0 picks a free port.")
@click.option("--print-address", is_flag=True,
              help="Print each endpoint with its real port (tcp://127.0.0.1:41234) on its own "
                   "line on stdout, flushed, before the first frame is sent.")
@click.option("--backpressure", type=click.Choice(["latest", "block"]), default="latest",
              show_default=True,
              help="latest: a slow client loses its oldest frames (counted in its end record), "
                   "never slowing the source or the others. block: wait for the first client, "
                   "then send as fast as it reads, every frame.")
@click.option("--queue", type=click.IntRange(min=1), default=16, show_default=True, metavar="N",
              help="Frames queued per client before the oldest is dropped.")
@click.option("--client-timeout", type=click.FloatRange(min=0, min_open=True), default=5.0,
              show_default=True, metavar="SECONDS",
              help="A client that takes nothing for this long gets an end record and is disconnected.")
@click.option("--from-units", default=None, metavar="UNIT",
              help="The length unit of a take that does not declare one (mm, cm, m, in), for "
                   "osc:// (VMC sends metres).")
def serve(input, device, listen, print_address, backpressure, queue, client_timeout, from_units):
    """Publish a device or a stream to network clients, live.

    Plays the source at its own rate (as `capture --realtime`) and sends every
    frame to each client connected at the time; a client that joins late gets
    the header, then frames from where the source is. Frame records keep the
    source's time and index (as "source_index"; "index" counts the frames this
    client got) and carry "t_wall", the send time (Unix seconds). A client's end
    record counts the frames it lost ("dropped").

    Binds 127.0.0.1 unless told otherwise. There is no authentication: serve
    on another address only on a trusted network (a warning says so). Runs
    until the source ends, or Ctrl-C (clients get an end record, exit 130).
    docs/network.md has the framing, the rules and the VMC mapping.

    \b
      mocapctl serve --device 'synth:walk?rate=120&loop=true' --listen tcp://127.0.0.1:7000 &
      mocapctl capture --device tcp://127.0.0.1:7000 --frames 600 | mocapctl info -
      mocapctl serve data/walk.bvh -l osc://127.0.0.1:39539?profile=vmc
    """
    from mocapctl import signals
    from mocapctl.serve import parse_endpoint, run

    if device is not None and input != "-":
        raise click.UsageError("give a device (--device) or an input FILE, not both")
    endpoints = [parse_endpoint(text) for text in listen]
    with signals.deferred() as stop:
        run(device, None if device is not None else input, endpoints, backpressure=backpressure,
            queue=queue, client_timeout=client_timeout, print_address=print_address,
            from_units=from_units, stop=stop)
    stop.exit_if_signalled()
