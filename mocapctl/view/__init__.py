"""``mocapctl view``: watch a take or a live stream in the browser, served by mocapctl itself.

:func:`view` opens the input (``sources``: a file, ``-``, or a HAL device URI), starts the server (``server``) on
127.0.0.1 (unless told otherwise) and a free port, hands its URL to
``on_url`` and serves until SIGINT/SIGTERM (exit 130/143, through
:mod:`mocapctl.signals`) or until a live input fails (its error is raised).
The page itself is ``page/index.html`` and ``page/view.js``: a Canvas 2D
drawing with no dependencies, installed with the package.
"""

from __future__ import annotations

import sys

from mocapctl import signals


def device_uri(path: str) -> bool:
    """True for a HAL device URI (``synth:walk``, ``bvh:walk.bvh``, a plug-in's scheme) that
    is not also the name of an existing file."""
    import os
    import re

    from hal import registry

    m = re.match(r"([A-Za-z][A-Za-z0-9+.-]*):", path)
    if m is None or os.path.exists(path) or os.path.exists(path.partition("?")[0]):
        return False
    return m.group(1).lower() in registry.schemes()


def browser_url(url: str) -> str:
    """The URL ``--open`` opens: ``url``, with a wildcard address (``0.0.0.0``, ``[::]``: not
    an address to connect to, and browsers refuse it) as loopback, which it also listens on."""
    return url.replace("//0.0.0.0:", "//127.0.0.1:", 1).replace("//[::]:", "//[::1]:", 1)


def open_source(path: str, stop: signals.Stop, hierarchy: str | None = None, devices: list | None = None,
                up: str | None = None, note=None):
    """A FileSource for any file ``formats.open`` reads; a LiveSource for ``-`` (stdin),
    its header read here (inside ``stop.waiting()``: Ctrl-C while waiting for it stops at once),
    and for a device URI (opened with ``realtime``; appended to ``devices``, for the caller
    to stop and close). ``hierarchy``: a file with a skeleton whose joints give bones between
    markers; ``up``: the take's up axis over what it says (a file that says nothing has it
    guessed, as render does, and ``note`` is told)."""
    import formats
    from mocapctl.view.sources import FileSource, LiveSource

    skeleton = formats.read_hierarchy(hierarchy) if hierarchy is not None else None
    if device_uri(path):
        import hal

        with stop.waiting():
            device = hal.open(path, realtime=True)
        if devices is not None:
            devices.append(device)
        return LiveSource(device.header(path), None, path, hierarchy=skeleton, up=up, device=device)
    f = formats.open(path)
    with stop.waiting():
        if path != "-":
            return FileSource(f, skeleton, up, note)
        reader = f.reader(live=True)
    return LiveSource(reader.header, reader.batches(256), reader.name, lambda: reader.end_reason,
                      skeleton, up)


def view(path: str, host: str = "127.0.0.1", port: int = 0, open_browser: bool = False,
         hierarchy: str | None = None, up: str | None = None, on_url=None, log=None) -> None:
    """Serve ``path`` (see the module doc); ``hierarchy``, ``up``: as for :func:`open_source`;
    ``on_url(url)`` once it listens, for each socket (default: print it, flushed, on stdout, a
    line each; off loopback a warning on stderr first); ``log(message)``:
    notes for the user (default: stderr)."""
    from mocapctl.addresses import is_loopback, off_loopback_warning
    from mocapctl.view.server import ViewServer

    log = log or (lambda m: print(f"mocapctl view: {m}", file=sys.stderr, flush=True))
    server: ViewServer | None = None

    devices: list = []  # a device input: stopped by a signal, closed at the end

    def interrupted(_signum):
        for device in devices:
            device.stop("interrupted")  # sets a flag its realtime sleep sees
        if server is not None:
            server.stop()

    def listening(urls):
        if not is_loopback(host):
            log(off_loopback_warning(host, "watch"))
        for url in urls:
            (on_url or (lambda u: print(u, flush=True)))(url)
        what = (f"{source.frame_count} frames" if source.mode == "file" else "live, the latest frame")
        log(f"showing {source.name} ({what}) at {' and '.join(urls)}; Ctrl-C stops")
        if open_browser:
            import webbrowser

            webbrowser.open(browser_url(urls[0]))

    def ended():
        if source.error is None:
            log(f"input ended ({source.ended}, {source.frames_read} frames); "
                "the page keeps the last frame until Ctrl-C")

    with signals.deferred(on_signal=interrupted) as stop:
        try:
            source = open_source(path, stop, hierarchy, devices, up, note=log)
            server = ViewServer(source, host, port, on_end=ended, log=log)
            if stop.signum is None:
                server.run(listening)
        finally:
            for device in devices:  # stop it, let the reading thread see that, then release it
                device.stop("interrupted" if stop.signum else "stopped")
                source.stop(timeout=2)
                device.close()
    if getattr(source, "error", None) is not None:
        raise source.error
    stop.exit_if_signalled()
