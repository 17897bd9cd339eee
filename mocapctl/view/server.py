"""The viewer's server: one port, the page over HTTP and the frames over a WebSocket.

websockets' asyncio server answers every request: ``process_request`` serves
the two files of the page (``/`` and ``/view.js``, from ``mocapctl/view/page/``,
read once; no path ever reaches the file system) and lets only ``/stream``
through to the WebSocket handshake. Everything else is a 404, traversal forms
included (``/../../etc/passwd``, ``/%2e%2e/...``). A request must name the
server as its ``Host`` (no DNS rebinding: :class:`mocapctl.addresses.Names`,
the loopback names on loopback, the machine's addresses and host name off it),
and a WebSocket opened from a page must come from the viewer's own origin (no
other site in the browser can read the frames).

On ``/stream`` a page gets the source's header message (JSON), then, for a
file, every frame in binary chunks; for a live source, the latest frame each
time one is published and the socket can take it (a page that reads slowly
gets fewer frames, never older ones), a ``figure`` message (the figure's sizes and
links, ``sources.figure_message``) once its first second is in, and an ``end``
message when the input ends.
"""

from __future__ import annotations

import asyncio
import json
import logging
import sys
from importlib import resources

from mocapctl.addresses import Names, accept_errors, cannot_listen, url_host
from mocapctl.errors import MocapctlError

PAGE_FILES = {"/": ("index.html", "text/html; charset=utf-8"),
              "/view.js": ("view.js", "text/javascript; charset=utf-8")}
STREAM_PATH = "/stream"
CLOSE_WAIT = 3  # seconds the server waits for its connections to close when it stops
SAME_PORT_TRIES = 5  # port 0 on several sockets ('', localhost): tries to get one port for all
HEADERS = [("Cache-Control", "no-store"), ("X-Content-Type-Options", "nosniff"),
           ("Referrer-Policy", "no-referrer"),
           ("Content-Security-Policy", "default-src 'self'; connect-src 'self'; img-src 'self' data:; "
                                       "style-src 'self' 'unsafe-inline'")]


class ViewError(MocapctlError, RuntimeError):
    """The viewer cannot serve (its port is taken, the address is not this machine's)."""

    exit_code = 1


def page_files() -> dict[str, tuple[bytes, str]]:
    """The page's files by URL path: (content, content type), from the installed package."""
    folder = resources.files("mocapctl.view") / "page"
    return {path: ((folder / name).read_bytes(), kind) for path, (name, kind) in PAGE_FILES.items()}


def _quiet_logger() -> logging.Logger:
    """websockets logs each malformed request it refuses; the viewer has nothing to add."""
    logger = logging.getLogger("mocapctl.view.server")
    logger.propagate = False
    if not logger.handlers:
        logger.addHandler(logging.NullHandler())
    return logger


class ViewServer:
    """Serve ``source`` (a :class:`~mocapctl.view.sources.FileSource` or ``LiveSource``)
    on ``host``:``port`` (0: a free port) until :meth:`stop`."""

    def __init__(self, source, host: str = "127.0.0.1", port: int = 0, on_end=None, log=None):
        self.source = source
        self.log = log or (lambda m: print(f"mocapctl view: {m}", file=sys.stderr, flush=True))
        self.on_end = on_end  # called once (in the server's thread) when a live input ends
        self.host = host
        self.port = port
        self.files = page_files()
        self.bound: list[tuple[str, int]] = []  # (address, port) of each listening socket
        self.names: Names | None = None  # the Host values it answers to, once it listens
        self.clients = 0
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stopped: asyncio.Event | None = None
        self._tick: asyncio.Event | None = None
        self._stop_requested = False

    # -- called from other threads and signal handlers ----------------------------------

    def stop(self) -> None:
        """Ask the server to close (safe from a signal handler or another thread)."""
        self._stop_requested = True  # seen by serve() if the loop is not running yet
        loop = self._loop
        if loop is not None and not loop.is_closed():
            loop.call_soon_threadsafe(self._stopped.set)

    def _published(self) -> None:
        """The source has a new frame or has ended (called in its reading thread)."""
        loop = self._loop
        if loop is not None and not loop.is_closed():
            try:
                loop.call_soon_threadsafe(self._wake)
            except RuntimeError:  # the loop closed in between
                pass

    def _wake(self) -> None:
        tick, self._tick = self._tick, asyncio.Event()
        tick.set()
        if getattr(self.source, "ended", None) is not None and self.on_end is not None:
            on_end, self.on_end = self.on_end, None
            on_end()
        if getattr(self.source, "error", None) is not None:
            self._stopped.set()  # the input failed: stop, and the caller raises its error

    # -- HTTP -------------------------------------------------------------------------

    def process_request(self, connection, request):
        from websockets.datastructures import Headers
        from websockets.http11 import Response

        def respond(status: int, reason: str, body: bytes, kind: str = "text/plain; charset=utf-8"):
            headers = Headers([("Content-Type", kind), ("Content-Length", str(len(body))),
                               ("Connection", "close"), *HEADERS])
            return Response(status, reason, headers, body)

        if self.names is None:  # between binding and knowing its own names
            return respond(503, "Service Unavailable", b"503 starting\n")
        hosts = request.headers.get_all("Host")
        host = hosts[0] if len(hosts) == 1 else ""
        if not self.names.allows(host):
            return respond(421, "Misdirected Request", b"421 not this server's name\n")
        path = request.path.split("?", 1)[0]
        if path == STREAM_PATH:
            origins = request.headers.get_all("Origin")
            if origins and (len(origins) > 1 or not self.names.same_origin(origins[0], host)):
                return respond(403, "Forbidden", b"403 the stream is for the viewer's own page\n")
            return None  # on to the WebSocket handshake
        if path in self.files:
            body, kind = self.files[path]
            return respond(200, "OK", body, kind)
        return respond(404, "Not Found", b"404 not found\n")

    # -- the stream -------------------------------------------------------------------

    async def _handler(self, ws) -> None:
        self.clients += 1
        try:
            await ws.send(json.dumps(self.source.message))
            if self.source.mode == "file":
                for chunk in self.source.chunks():
                    await ws.send(chunk)
            else:
                await self._live(ws)
            await ws.wait_closed()
        except Exception:  # noqa: BLE001 - a page that went away; the others go on
            pass
        finally:
            self.clients -= 1

    async def _live(self, ws) -> None:
        source, seen, figure = self.source, 0, False
        while True:
            latest = source.latest
            if not figure and source.figure is not None:  # the figure's sizes and links: once known
                figure = True
                await ws.send(json.dumps(source.figure))
            elif latest is not None and latest.seq != seen:
                seen = latest.seq
                await ws.send(source.frame_message(latest))  # waits while the page is behind
            elif source.ended is not None:
                await ws.send(json.dumps(source.end_message()))
                return
            else:
                tick = self._tick
                await tick.wait()

    # -- running ----------------------------------------------------------------------

    async def serve(self, on_listening) -> None:
        """Listen, call ``on_listening(urls)`` (one per socket), serve until :meth:`stop`, then close every connection."""
        from websockets.asyncio.server import serve

        self._loop = asyncio.get_running_loop()
        self._loop.set_exception_handler(accept_errors(self.log))  # past the open-file limit: one line
        self._stopped = asyncio.Event()
        self._tick = asyncio.Event()
        if self._stop_requested:
            return
        if hasattr(self.source, "on_frame"):
            self.source.on_frame = self.source.on_end = self._published
        server = await self._listen(serve)
        try:
            if hasattr(self.source, "start"):
                self.source.start()
            on_listening(self.urls)
            await self._stopped.wait()
        finally:
            server.close()  # pages get a closing handshake (close_timeout bounds each)
            try:
                await asyncio.wait_for(server.wait_closed(), timeout=CLOSE_WAIT)
            except asyncio.TimeoutError:
                # a connection still before its handshake (a browser's speculative preconnect
                # waits out open_timeout): dropped when the loop closes
                pass

    async def _listen(self, serve):
        """websockets' server on ``host``:``port``; the sockets' addresses in :attr:`bound`.
        ``''`` and a name of several addresses (``localhost``) give a socket each, on one port
        (port 0: the first socket's free port, tried on the others a few times)."""
        port = self.port
        for attempt in range(SAME_PORT_TRIES):
            try:
                server = await serve(self._handler, self.host or None, port,
                                     process_request=self.process_request, logger=_quiet_logger(),
                                     close_timeout=2, max_size=2 ** 16, compression=None)
            except OSError as e:
                if port != self.port:  # the free port of one family is taken in the other
                    port = self.port
                    continue
                raise ViewError(cannot_listen(f"{self.host or repr('')} port {self.port}", self.host, e)) from None
            bound = [sock.getsockname()[:2] for sock in server.sockets]
            if len({p for _, p in bound}) == 1 or self.port != 0 or attempt == SAME_PORT_TRIES - 1:
                break
            port = bound[0][1]  # port 0 gave each socket its own: again, all on the first's
            self.names = None
            server.close()
            await server.wait_closed()
        self.bound = bound
        self.port = bound[0][1]
        self.names = Names(self.host, bound)
        return server

    @property
    def urls(self) -> list[str]:
        """One URL per listening socket, as bound (``http://0.0.0.0:PORT/``, ``http://[::]:PORT/``)."""
        return [f"http://{url_host(address)}:{port}/" for address, port in self.bound]

    @property
    def url(self) -> str:
        return self.urls[0] if self.bound else f"http://{url_host(self.host)}:{self.port}/"

    def run(self, on_listening) -> None:
        """:meth:`serve` in a new event loop, in this thread (returns after :meth:`stop`)."""
        asyncio.run(self.serve(on_listening))
