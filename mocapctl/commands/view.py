"""``mocapctl view``: watch a take or a live stream in the browser."""

from __future__ import annotations

import click

from formats.conventions import AXES  # light: no numpy


def _host(value: str) -> str:
    """``--host``: '' (every address) or a host the resolver takes (hal.registry.is_host)."""
    from hal.registry import is_host

    if value and not is_host(value.strip("[]"), bracketed=value.startswith("[")):
        raise click.BadParameter(f"{value!r} is no host name or address")
    return value


@click.command("view")
@click.argument("input", metavar="INPUT")
@click.option("--port", type=click.IntRange(0, 65535), default=0, show_default=True,
              help="Port to listen on (0: a free one).")
@click.option("--host", default="127.0.0.1", show_default=True, callback=lambda _ctx, _param, value: _host(value),
              help="Address to listen on (0.0.0.0: every IPv4 interface, '::' every IPv6 one, '': "
                   "both). Anything but "
                   "loopback lets other machines watch (a warning says so); the page then answers "
                   "to this machine's addresses and host name.")
@click.option("--open", "open_browser", is_flag=True, help="Open the page in the default browser.")
@click.option("--hierarchy", metavar="FILE", type=click.Path(dir_okay=False), default=None,
              help="Any file or stream with a skeleton (BVH, ASF, a stream...) whose joints give "
                   "bones between markers (marker i = joint i).")
@click.option("--up", type=click.Choice(AXES), default=None,
              help="The take's up axis (x, y, z, -x, -y, -z). Default: what it says (C3D: "
                   "POINT:Y_SCREEN); a file that does not say is guessed as render does, a "
                   "stream that does not say is Y up.")
def view(input, port, host, open_browser, hierarchy, up):
    """Show INPUT in a web page served by mocapctl itself, until Ctrl-C.

    INPUT is any file the other commands read (walk.bvh, take.c3d,
    take.ndjson ...), played in a loop with a frame slider; or `-`, a stream
    on stdin, shown live (the latest frame wins: a slow page drops frames,
    counted on the page, and never holds the source back); or a device URI
    (synth:walk, anything capture --device takes), run here in real time and
    shown live:

    \b
      mocapctl view data/walk.bvh
      mocapctl view data/walk.aoa --hierarchy data/walk.bvh
      mocapctl capture --device synth:walk --realtime | mocapctl fk | mocapctl view -
      mocapctl view synth:walk

    The page's URL (http://127.0.0.1:PORT/) is printed on stdout, on its own
    line; open it in any browser (nothing is fetched from elsewhere). Joint
    angles without positions go through forward kinematics here. Drag to
    orbit, shift-drag to pan, the wheel zooms, space plays and pauses.
    """
    from mocapctl.view import view as serve

    serve(input, host=host, port=port, open_browser=open_browser, hierarchy=hierarchy, up=up)
