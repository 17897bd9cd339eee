"""The server behind ``mocapctl serve``: one source, many clients, asyncio (``docs/network.md``).

A *source* thread reads the device (or the input stream) at its own rate and
hands each frame record to the event loop, which puts it into every
client's bounded queue. Each client has a task that takes records from its
queue, stamps ``t_wall`` (the send time), numbers them for that client
(``index``, gapless, as every stream; the source's index is ``source_index``)
and writes them with the one stream codec (:class:`formats.stream.StreamWriter`).

Backpressure ``latest`` (the default): a full queue drops its oldest record
(counted per client, reported in that client's end record as ``dropped``),
so a slow client never slows the device or the other clients; a client
whose socket takes nothing for ``client_timeout`` seconds is sent an end
record (reason ``stopped``, detail ``client-timeout``) and disconnected.
Backpressure ``block``: the source waits for the first client, then goes as
fast as that client reads (its queue never drops: it gets every frame);
clients that join later are served latest-wins.

Small socket buffers keep "latest" honest: a frame waits in at most the
client's queue, the transport's 16 KiB and a 64 KiB socket buffer, not in
megabytes of kernel buffers that would make a slow client's frames stale.
"""

from __future__ import annotations

import asyncio
import socket
import sys
import threading
import time
from collections import deque

from formats.stream import StreamWriter, positions_for_record
from mocapctl.addresses import Names, accept_errors, cannot_listen, off_loopback_warning
from mocapctl.serve.errors import ServeError, ServeRuntimeError

SNDBUF = 64 * 1024  # bytes of kernel send buffer per client socket
WRITE_HIGH = 16 * 1024  # bytes the transport buffers before drain() waits
CLOSE_GRACE = 5.0  # seconds a closing connection has to take what is buffered for it
#: what a ws:// client may send (it has nothing to say: it is read and discarded): a message of
#: at most 64 KiB (a bigger one closes the connection, 1009), at most 4 of them buffered unread
WS_MAX_MESSAGE = 64 * 1024
WS_MAX_QUEUE = 4
_TICK = 0.1  # seconds: how soon the loop notices a signal or the source's end


class _Sink:
    """A file for StreamWriter that keeps what it is given: one record per write."""

    def __init__(self):
        self.parts: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.parts.append(data)

    def flush(self) -> None:
        pass

    def take(self) -> bytes:
        data = b"".join(self.parts)
        self.parts.clear()
        return data


class Client:
    """One subscriber: a bounded queue of frame records, and the codec that numbers them."""

    def __init__(self, hub: "Hub", name: str, queue: int, block: bool = False):
        self.hub = hub
        self.name = name
        self.maxlen = queue
        self.block = block  # the block-mode client: never drops, the source waits for it
        self.queue: deque = deque()
        self.event = asyncio.Event()
        self.dropped = 0
        self.sink = _Sink()
        self.writer = StreamWriter(self.sink, hub.header)
        self.joined = time.monotonic()
        self.gone = False
        self.given_up = False

    def put(self, record: dict) -> None:
        if self.given_up:
            return
        if not self.block and len(self.queue) >= self.maxlen:
            self.queue.popleft()
            self.dropped += 1
        self.queue.append(record)
        self.event.set()

    def give_up(self) -> None:
        """The client stalled past the timeout: the frames still queued for it will never be
        sent, so they count as dropped (its end record and the log say the same number)."""
        self.dropped += len(self.queue)
        self.queue.clear()
        self.given_up = True  # what the source publishes from now on is not this client's

    def header_line(self) -> bytes:
        return self.sink.take()

    def frame_line(self, record: dict) -> bytes:
        self.writer.write({**record, "t_wall": time.time()})
        return self.sink.take()

    def end_line(self, reason: str, detail: str | None = None) -> bytes:
        extra = {"dropped": self.dropped}
        if detail:
            extra["detail"] = detail
        self.writer.end(reason, **extra)
        return self.sink.take()

    async def next_record(self) -> dict | None:
        """The next record to send; None once the source has ended and the queue is empty."""
        while not self.queue:
            if self.hub.ended is not None or self.gone:
                return None
            self.event.clear()
            await self.event.wait()
        record = self.queue.popleft()
        if self.block:
            self.hub.space_freed()
        return record

    def summary(self) -> str:
        return (f"{self.name}: {self.writer.frames_written} frames sent, {self.dropped} dropped, "
                f"{time.monotonic() - self.joined:.1f} s")


class Hub:
    """The clients of one source, on the event loop's thread."""

    def __init__(self, header, queue: int, client_timeout: float, block: bool, log=None):
        self.header = header
        self.queue = queue
        self.client_timeout = client_timeout
        self.block = block
        self.clients: list[Client] = []
        self.subscribers: list = []  # endpoints fed every record that are not connections (osc://)
        self.ended: tuple[str, str | None] | None = None  # (reason, detail) once the source ended
        self.failed: BaseException | None = None  # the source's error: clients get no end record
        self.first: Client | None = None  # the block-mode client
        self.first_left = False
        self.space = threading.Condition()
        self.inflight = 0  # block mode: records handed to the loop, not yet in the first client's queue
        self.log = log or (lambda message: print(f"serve: {message}", file=sys.stderr, flush=True))
        self.tasks: set[asyncio.Task] = set()

    # ---- on the loop's thread
    def join(self, name: str) -> Client:
        block = self.block and self.first is None and not self.first_left
        client = Client(self, name, self.queue, block=block)
        if block:
            with self.space:
                self.first = client
                self.space.notify_all()
        self.clients.append(client)
        self.log(f"{name} joined")
        return client

    def leave(self, client: Client, why: str = "") -> None:
        client.gone = True
        if client in self.clients:
            self.clients.remove(client)
            self.log(client.summary() + (f" ({why})" if why else ""))
        if client is self.first:
            with self.space:
                self.first_left = True
                self.space.notify_all()

    def publish(self, record: dict) -> None:
        if self.block:
            with self.space:
                self.inflight -= 1
        for client in self.clients:
            client.put(record)
        for sub in self.subscribers:
            sub.put(record)

    def finish(self, reason: str, detail: str | None = None, error: BaseException | None = None) -> None:
        if self.ended is None:
            self.ended = (reason, detail)
            self.failed = error
            for client in self.clients:
                client.event.set()
            for sub in self.subscribers:
                sub.finish()

    # ---- on the source's thread (block mode)
    def space_freed(self) -> None:
        with self.space:
            self.space.notify_all()

    def wait_for_room(self, stopped) -> bool:
        """Block mode: wait for the first client and for room in its queue; False if it left or
        ``stopped()`` says so."""
        with self.space:
            while True:
                if stopped() or self.first_left:
                    return False
                first = self.first
                if first is not None and len(first.queue) + self.inflight < self.queue:
                    self.inflight += 1
                    return True
                self.space.wait(_TICK)


# ------------------------------------------------------------------ transports

async def _serve_connection(hub: Hub, client: Client, send, close) -> None:
    """Header, frames, end record to one client through ``send(bytes)``; ``close()`` at the end."""
    why = ""
    try:
        await asyncio.wait_for(send(client.header_line()), hub.client_timeout)
        while True:
            record = await client.next_record()
            if record is None:
                break
            await asyncio.wait_for(send(client.frame_line(record)), hub.client_timeout)
        if client.gone:
            why = "disconnected"
        elif hub.failed is not None:
            why = "the source failed: no end record"
        else:
            reason, detail = hub.ended
            await asyncio.wait_for(send(client.end_line(reason, detail)), hub.client_timeout)
            why = f"end of stream, {reason}"
    except (asyncio.TimeoutError, TimeoutError):
        why = f"stalled for {hub.client_timeout:g} s: disconnected"
        client.give_up()
        try:
            await asyncio.wait_for(send(client.end_line("stopped", "client-timeout")), 0.5)
        except (asyncio.TimeoutError, TimeoutError, OSError, ConnectionError):
            pass
    except (OSError, ConnectionError) as e:
        why = f"connection lost ({e.strerror or e.__class__.__name__})"
    except Exception as e:  # websockets' ConnectionClosed and kin
        why = f"connection lost ({e.__class__.__name__})"
    finally:
        hub.leave(client, why)
        await close()


async def start_tcp(hub: Hub, host: str, port: int):
    """A TCP server for ``tcp://HOST:PORT``: our NDJSON stream, one client per connection."""

    async def handle(reader: asyncio.StreamReader, writer: asyncio.StreamWriter):
        sock = writer.get_extra_info("socket")
        if sock is not None:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SNDBUF)
        writer.transport.set_write_buffer_limits(high=WRITE_HIGH)
        peer = writer.get_extra_info("peername")
        client = hub.join(f"tcp client {peer[0]}:{peer[1]}" if peer else "tcp client")

        async def watch():  # a client that hangs up is noticed even while no frame is sent
            try:
                while await reader.read(4096):
                    pass
            except (OSError, ConnectionError):
                pass
            client.gone = True
            client.event.set()

        watcher = asyncio.ensure_future(watch())

        async def send(data: bytes):
            if client.gone:
                raise ConnectionResetError("the client hung up")
            writer.write(data)
            await writer.drain()

        async def close():
            watcher.cancel()
            writer.close()  # what is buffered (the end record) is still sent: give it time
            try:
                await asyncio.wait_for(writer.wait_closed(), max(hub.client_timeout, CLOSE_GRACE))
            except (asyncio.TimeoutError, TimeoutError, OSError, ConnectionError):
                writer.transport.abort()

        await _serve_connection(hub, client, send, close)

    server = await asyncio.start_server(handle, host, port, reuse_address=True)
    return server, server.sockets[0].getsockname()[1]


async def start_ws(hub: Hub, host: str, port: int):
    """A WebSocket server for ``ws://HOST:PORT``: one record per text message, with pings."""
    from websockets.asyncio.server import serve

    async def handle(ws):
        transport = getattr(ws, "transport", None)
        sock = transport.get_extra_info("socket") if transport is not None else None
        if sock is not None:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SNDBUF)
        peer = ws.remote_address
        client = hub.join(f"ws client {peer[0]}:{peer[1]}" if peer else "ws client")

        async def send(data: bytes):
            await ws.send(data[:-1].decode())  # the record, without its newline, as a text message

        async def close():
            try:
                await asyncio.wait_for(ws.close(), max(hub.client_timeout, CLOSE_GRACE))
            except (asyncio.TimeoutError, TimeoutError, OSError, ConnectionError):
                pass

        async def watch():  # what the client sends is read and discarded; its hang-up is noticed
            try:
                async for _ in ws:
                    pass
            except Exception:  # noqa: BLE001 - ConnectionClosedError and kin: it has gone
                pass
            finally:
                client.gone = True
                client.event.set()

        watcher = asyncio.ensure_future(watch())
        try:
            await _serve_connection(hub, client, send, close)
        finally:
            watcher.cancel()

    guard: list = []  # the Names it answers to, once bound

    def process_request(connection, request):
        """No page of another site (a browser sends its page's Origin; WebSockets have no
        same-origin policy): a page may read the stream only if this machine served it, and
        only under a name of this server (no DNS rebinding). Programs send no Origin, and
        may name the server as they like (a DNS name of the machine)."""
        origins = request.headers.get_all("Origin")
        if not origins:
            return None
        if not guard:  # between binding and knowing its own names
            return connection.respond(503, "starting\n")
        if len(origins) > 1 or not guard[0].local_origin(origins[0]):
            return connection.respond(403, "the stream is not for pages of other sites\n")
        hosts = request.headers.get_all("Host")
        if len(hosts) != 1 or not guard[0].allows(hosts[0]):
            return connection.respond(421, "not this server's name\n")
        return None

    server = await serve(handle, host, port, ping_interval=10, ping_timeout=hub.client_timeout,
                         compression=None, write_limit=WRITE_HIGH, max_size=WS_MAX_MESSAGE,
                         max_queue=WS_MAX_QUEUE, process_request=process_request)
    bound = [sock.getsockname()[:2] for sock in server.sockets]
    guard.append(Names(host, bound))
    return server, bound[0][1]


# ------------------------------------------------------------------ the source

#: what a source's record loses before it is published: its place in its own stream (the
#: index, which ``source_index`` keeps) and the send time it had, since each client's writer
#: numbers and stamps its own (``index``, ``t_wall``)
STREAM_KEYS = ("type", "index", "t_wall")
#: a device's record loses its clock keys too: when this server got the frame and how late
#: against its schedule (``wall``, ``latency``) are the server's, and a client gets ``t_wall``
DEVICE_KEYS = ("index", "wall", "latency")


def published(record: dict, drop: tuple[str, ...] = STREAM_KEYS) -> dict:
    """``record`` as every client gets it before its own ``index`` and ``t_wall``: without the
    keys ``drop`` names, its index at the source as ``source_index`` (unless it has one), and
    positions as the codec writes them (NaN rows ``null``) once, not once per client."""
    out = {k: v for k, v in record.items() if k not in drop}
    out["source_index"] = record.get("source_index", record.get("index"))
    pos = out.get("positions")
    if pos is not None and pos.__class__ is not list:
        out["positions"] = positions_for_record(pos)
    return out


class _Publisher:
    """The sink a source feeds (``hal.pump.Sink``): each record to the hub's clients, through
    the event loop; in block mode only once the first client has room for it."""

    def __init__(self, source: "Source", loop: asyncio.AbstractEventLoop, hub: Hub):
        self.source, self.loop, self.hub = source, loop, hub
        self.ended: tuple[str, str | None] = ("complete", None)

    def write(self, record: dict) -> None:
        source, hub = self.source, self.hub
        if source.stopped:
            return  # a record that came after the signal: the source ends "interrupted"
        if hub.block and not hub.wait_for_room(lambda: source.stopped):
            source.left = not source.stopped  # the feed's stop() ends it, "stopped"
            return
        self.loop.call_soon_threadsafe(hub.publish, published(record, source.drop))
        source.published += 1

    def end(self, reason: str, detail: str | None = None, **_extra) -> None:
        if reason == "stopped" and self.source.left:
            detail = "the client left"
        self.ended = (reason, detail)


class Source:
    """Frames to publish, on their own thread: ``feed(sink, stop)`` writes every record into
    ``sink`` (``hal.pump.Sink``), asking ``stop()`` after each (None: go on; else the end
    reason) and ends it with the source's end reason; a device's feed is the one pump,
    ``hal.pump.pump``. ``stop`` (called from any thread) makes the feed end soon."""

    def __init__(self, header, feed, stop, drop: tuple[str, ...] = STREAM_KEYS):
        self.header = header
        self._feed = feed
        self._stop = stop
        self.drop = drop  # the keys a record loses before it is published (published())
        self.stopped = False
        self.left = False  # block mode: the client the source waited for left
        self.published = 0
        self.skipped = None  # a device's count of frames it skipped, when it has one
        self.dropped_note = None  # what the device says it dropped, when it is not that

    def stop(self) -> None:
        self.stopped = True
        self._stop()

    def reason(self) -> str | None:
        """The feed's ``stop()``: ``interrupted`` once stopped, ``stopped`` once the client the
        source waited for (block mode) left."""
        if self.stopped:
            return "interrupted"
        return "stopped" if self.left else None

    def summary(self) -> str:
        """What the source did: frames published, and those a paced device skipped to stay
        on its clock (the source thread was held up: a loaded machine)."""
        skipped = self.skipped() if self.skipped is not None else 0
        note = self.dropped_note() if skipped and self.dropped_note is not None else None
        if note is not None:  # a device whose drops are its own (vmc:// refuses bad packets)
            return f"source: {self.published} frames; {note}"
        return f"source: {self.published} frames" + (f", {skipped} skipped to stay on the clock"
                                                       if skipped else "")

    def run(self, loop: asyncio.AbstractEventLoop, hub: Hub) -> None:
        """Feed every record into ``hub`` (through ``loop``), then tell it how the source ended."""
        sink = _Publisher(self, loop, hub)
        error = None
        try:
            self._feed(sink, self.reason)
        except BaseException as e:  # noqa: BLE001 - handed to the loop, raised there
            error = e
        reason, detail = sink.ended if error is None else ("complete", None)
        loop.call_soon_threadsafe(hub.finish, reason, detail, error)


def device_source(uri: str, realtime: bool) -> tuple[Source, object]:
    """A Source reading device ``uri`` (``hal.open``) through the one pump, and the device (to close)."""
    import hal
    from hal.pump import pump

    device = hal.open(uri, realtime=realtime) if realtime else hal.open(uri)
    source = Source(device.header(uri), lambda sink, stop: pump(device, sink, stop),
                    lambda: device.stop("interrupted"), drop=DEVICE_KEYS)
    source.skipped = lambda: device.frames_dropped
    source.dropped_note = device.dropped_note
    return source, device


def _paced(records, stop):
    """``records``, each held until its ``time`` has come (from the first's), or ``stop()``."""
    t0 = first = None
    for record in records:
        t = float(record["time"])
        if t0 is None:
            t0, first = time.monotonic(), t
        while stop() is None:
            left = t0 + (t - first) - time.monotonic()
            if left <= 0:
                break
            time.sleep(min(left, _TICK))
        yield record


def stream_source(path: str, pace: bool) -> tuple[Source, object]:
    """A Source reading a file or stream (``formats.open``), paced by each frame's time if ``pace``."""
    import formats

    reader = formats.open(path).reader()

    def feed(sink, stop):
        reason = stop()
        if reason is None:
            for record in (_paced(reader, stop) if pace else reader):
                sink.write(record)
                reason = stop()
                if reason is not None:
                    break
        if reason is None:  # the stream's own end; a stream "interrupted" stopped for us
            reason = reader.end_reason if reader.end_reason != "interrupted" else "stopped"
            sink.end(reason, detail=(reader.end or {}).get("detail"))
        else:
            sink.end(reason)

    return Source(reader.header, feed, lambda: None), reader


# ------------------------------------------------------------------ the whole server

async def _run(source: Source, endpoints, queue: int, client_timeout: float, block: bool,
               print_address, stop, vmc_options: dict) -> Hub:
    loop = asyncio.get_running_loop()
    hub = Hub(source.header, queue, client_timeout, block)
    loop.set_exception_handler(accept_errors(hub.log))  # clients past the open-file limit: one line
    servers = []
    try:
        for ep in endpoints:
            if ep.scheme in ("tcp", "ws"):
                start = start_tcp if ep.scheme == "tcp" else start_ws
                try:
                    server, port = await start(hub, ep.host, ep.port)
                except OSError as e:
                    raise ServeRuntimeError(cannot_listen(ep.url(), ep.host, e)) from None
                servers.append(server)
                if not ep.loopback:  # once it listens (a name that does not resolve: one line, the error)
                    hub.log(off_loopback_warning(ep.host, "connect"))
                print_address(ep.url(port))
            else:
                from mocapctl.serve.vmc import VmcSender

                sender = VmcSender(source.header, ep.host, ep.port, **vmc_options)
                hub.subscribers.append(sender)
                hub.tasks.add(asyncio.ensure_future(sender.run()))
                print_address(ep.url())
        for sub in hub.subscribers:
            sub.report = hub.log
            sub.fail = lambda error: hub.finish("stopped", None, error)  # an endpoint that failed
        thread = threading.Thread(target=source.run, args=(loop, hub), name="mocapctl-serve-source",
                                  daemon=True)
        thread.start()
        while hub.ended is None:  # the source runs; a signal stops it
            if stop.signum and not source.stopped:
                source.stop()
            await asyncio.sleep(_TICK)
        if hub.failed is not None and not source.stopped:
            source.stop()  # an endpoint failed (osc://): the session is over
        # the source has ended: let every client have its queue and end record
        deadline = time.monotonic() + client_timeout + 1.0
        while hub.clients and time.monotonic() < deadline:
            if stop.signum and not source.stopped:
                source.stop()
            await asyncio.sleep(0.02)
        for task in list(hub.tasks):  # the osc:// senders: their last frames, then their reports
            try:
                await asyncio.wait_for(asyncio.shield(task), 2.0)
            except (asyncio.TimeoutError, TimeoutError):
                pass
        thread.join(1.0)
        if hub.failed is None:  # a failed session ends with its one line, the error
            hub.log(source.summary())
    finally:
        for server in servers:
            server.close()
        for task in hub.tasks:
            task.cancel()
        for server in servers:
            try:
                await asyncio.wait_for(server.wait_closed(), 1.0)
            except (asyncio.TimeoutError, TimeoutError):
                pass
    return hub


def run(device: str | None, input_path: str | None, listen, backpressure: str = "latest",
        queue: int = 16, client_timeout: float = 5.0, print_address: bool = False,
        from_units: str | None = None, stop=None) -> str:
    """Publish a device or a stream to the ``listen`` endpoints until it ends; its end reason.

    ``listen``: :class:`mocapctl.serve.endpoints.Endpoint`\\ s. Prints each bound
    endpoint on stdout (``print_address``) before the first frame goes out.
    ``stop`` is a :class:`mocapctl.signals.Stop` (its ``signum`` ends the source).
    """
    if not listen:
        raise ServeError("serve needs at least one --listen endpoint")
    block = backpressure == "block"
    if block and any(ep.scheme == "osc" for ep in listen):
        raise ServeError("--backpressure block sends as fast as one client reads; an osc:// "
                         "endpoint has no reader to wait for (use the default, latest)")
    if device is not None:
        source, handle = device_source(device, realtime=not block)
    else:
        source, handle = stream_source(input_path, pace=not block)

    def show(url: str) -> None:
        if print_address:
            sys.stdout.write(url + "\n")
            sys.stdout.flush()

    if stop is None:
        from mocapctl.signals import Stop

        stop = Stop()
    try:
        hub = asyncio.run(_run(source, listen, queue, client_timeout, block, show, stop,
                               {"from_units": from_units}))
    finally:
        close = getattr(handle, "close", None)
        if close is not None:
            close()
    if hub.failed is not None:
        raise hub.failed
    reason, detail = hub.ended
    if block and hub.first_left and reason == "stopped":
        raise ServeRuntimeError(f"the client left after {hub.first.writer.frames_written} frames, "
                                "before the end of the take")
    return reason
