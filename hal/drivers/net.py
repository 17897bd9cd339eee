"""``tcp://HOST:PORT`` and ``ws://HOST:PORT``: read a stream that ``mocapctl serve`` publishes.

A served stream is our frame stream (``docs/stream.md``), read by the one
codec (:class:`formats.stream.StreamReader`): over TCP as NDJSON lines
(through :class:`formats.stream.LineSource`), over WebSocket one record per
text message. The device is live (``realtime_capable`` False: the server
paces it): its header is the served header, and every frame keeps the
source's ``time`` (a late joiner's first frame is not rebased to 0) and the
source's index as ``source_index``; ``t_wall``, the server's send time, gives
each frame's latency (receive time - send time, ``Frame.latency``). Gaps in
``source_index`` are frames the server dropped for this client (latest wins,
``docs/network.md``): they count in ``frames_dropped``, and so do those it dropped
after the last frame it sent (a reader it gave up on, ``client-timeout``), which
no gap shows: the served end record's ``dropped`` (the server's own count for
this client) is the true count of the connection it ends.

A server that goes away without an end record is a truncated stream
(:class:`formats.stream.TruncatedStreamError`, exit 1, the frames counted), and
so is one that stalls in the middle of a record: part of a record (a line, a
WebSocket message) came, and not the rest of it within ``?timeout=`` seconds
(10). A server that is quiet between whole records is not stalled: ``serve``
sends nothing while its source sends nothing (a performer who stops, a device
between takes), so it is waited on without limit, unless ``?idle=`` seconds
(0: no limit) says how long it may be idle. A host that vanished while the
stream is quiet (a cable, a killed VM) is found by the connection's keepalive:
TCP keepalive on the socket (:data:`KEEPALIVE`), and on ``ws://`` websockets'
pings too (:data:`PING_INTERVAL`, :data:`PING_TIMEOUT`); the connection then
fails, and the stream is truncated as when the server went away. With
``?reconnect=true`` the device retries instead of ending (a stalled or idle
server is left), with a backoff from 0.5 s doubling to 8 s, and resumes with
the new server's frames; a new server whose header differs ends the stream
(reason ``stopped``, the detail says why). The end record of a served stream
ends the device's stream too.

What a server sends is bounded and checked as it arrives: a line (TCP) or a
message (WebSocket) over the stream's line limit (``$MOCAPCTL_MAX_LINE_BYTES``,
64 MiB) is refused as soon as it passes the limit; ``source_index`` is a frame
index (an integer from 0 to 2^53 - 1) that jumps ahead by at most
:data:`MAX_SOURCE_GAP` frames; ``t_wall`` a Unix time before the year 10000;
the end record's ``dropped`` a count. Anything else is bad input (exit 2,
:class:`formats.stream.StreamError` naming the address and line). A WebSocket
handshake that fails in any way is a runtime failure (exit 1), one line.
"""

from __future__ import annotations

import contextlib
import logging
import socket
import struct
import time
from typing import Iterator

import orjson

from formats.errors import quote
from formats.stream import MAX_LINE_ENV, LineSource, StreamError, StreamReader, TruncatedStreamError
from formats.stream import channels_array, header_to_record, positions_array
from formats.stream.codec import max_line_bytes, wait_readable
from hal.device import Device, Header, Option
from hal.errors import DeviceUnavailableError
from hal.registry import split_host_port, unresolved

BACKOFF_FIRST = 0.5  # seconds before the first reconnect attempt
BACKOFF_MAX = 8.0  # the longest wait between attempts
_POLL = 0.1  # seconds: how soon a wait for data notices stop()
#: ``source_index`` and counts of frames: JSON's exact integers (a double holds them all)
MAX_INDEX = 2 ** 53 - 1
#: the most frames a server may say it dropped between two frames it sent (a jump of
#: ``source_index``): 4.3 billion, over a year of a 120 Hz source; more is bad input
MAX_SOURCE_GAP = 2 ** 32
#: ``t_wall`` is a Unix time from 1970 to before the year 10000 (a latency of 1e308 s
#: overflowed ``capture --stats``)
MAX_WALL = 253402300800.0
#: the longest ``timeout`` and ``idle``: a year (a socket's timeout of 1e10 s overflowed its clock)
MAX_TIMEOUT = 365 * 86400.0
#: TCP keepalive of the device's connection: probe after 30 s without traffic, every 10 s,
#: and give up after 3 unanswered (a vanished host is noticed in about a minute, idle or not)
KEEPALIVE = {"TCP_KEEPIDLE": 30, "TCP_KEEPINTVL": 10, "TCP_KEEPCNT": 3}
#: ws://: websockets' own keepalive: a ping every 20 s, and no pong within 20 s is a lost
#: connection (websockets' defaults, said here: they find a dead peer while the stream is quiet)
PING_INTERVAL = 20.0
PING_TIMEOUT = 20.0
_PING_FAILED = 1011  # the close code websockets sends when a keepalive ping timed out


class _Gone(Exception):
    """The connection closed, failed or stalled under the reader; the message says which."""


_RESET = struct.pack("ii", 1, 0)  # SO_LINGER on, 0 s: close() resets the connection
_MESSAGE_TOO_BIG = 1009  # the WebSocket close code (RFC 6455) websockets sends past max_size


class _TooLong(Exception):
    """A WebSocket message over the line limit: the client closed the connection (1009)."""


class _Refused(Exception):
    """A WebSocket message websockets refused, not for its length: more fragments than it
    joins (1009 "too many fragments"), text that is not UTF-8 (1007), or a frame the protocol
    does not allow (1002); the message says which."""


_INVALID_DATA = 1007  # the close code websockets sends for a text message that is not UTF-8
_PROTOCOL_ERROR = 1002  # ... for a frame RFC 6455 does not allow (reserved bits, a masked frame)


class _Lines:
    """Record lines from one connection, for StreamReader: ``ready(timeout)`` waits (at most
    ``timeout``) until a whole record line is there; ``readline`` never waits: it returns the
    line that is there, or b"" (the end) when there is none. Every wait is in ``ready``, which
    the device calls before each read, so each wait sees ``stop()``, the timeout of a record
    begun and the idle limit; ``partial()``, asked when ``ready`` said no, tells them apart:
    True when part of the next record has come (a stall), False when nothing has (quiet)."""

    def ready(self, timeout: float) -> bool:  # pragma: no cover - interface
        raise NotImplementedError

    def partial(self) -> bool:  # pragma: no cover - interface
        raise NotImplementedError

    def readline(self, size: int = -1) -> bytes:  # pragma: no cover - interface
        raise NotImplementedError

    def close(self) -> None:  # pragma: no cover - interface
        raise NotImplementedError


class _TcpLines(_Lines):
    def __init__(self, sock: socket.socket):
        self.sock = sock
        self.source = LineSource(sock.fileno())

    def ready(self, timeout: float) -> bool:
        if self.source.has_line():
            return True
        wait_readable(self.sock.fileno(), timeout)
        return self.source.has_line()

    def partial(self) -> bool:
        return self.source.held > 0  # the start of a line, its newline not yet come

    def readline(self, size: int = -1) -> bytes:
        return self.source.readline(size) if self.source.has_line() else b""

    def close(self) -> None:
        self.sock.close()


class _WsLines(_Lines):
    """One WebSocket text message per record; a closed connection reads as the end of a file."""

    def __init__(self, ws):
        self.ws = ws
        self.pending: bytes | None = None

    def ready(self, timeout: float) -> bool:
        if self.pending is not None:
            return True
        from websockets.exceptions import ConnectionClosed

        try:
            message = self.ws.recv(timeout=timeout)
        except TimeoutError:
            # a message refused (over max_size, not UTF-8, a frame the protocol forbids):
            # websockets sent its close (1009, 1007, 1002) at once, but reads what the server
            # goes on sending until it closes (or a ping times out, 20 s); say so now
            sent = self.ws.protocol.close_sent
            if sent is not None and sent.code in (_MESSAGE_TOO_BIG, _INVALID_DATA, _PROTOCOL_ERROR):
                with contextlib.suppress(OSError):  # and read no more of it: reset, not closed
                    self.ws.socket.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, _RESET)
                    self.ws.socket.shutdown(socket.SHUT_RDWR)
                _refused(sent)
            return False
        except ConnectionClosed as e:
            _refused(e.sent)
            _lost(e)
            self.pending = b""  # closed: the end
            return True
        if isinstance(message, str):
            message = message.encode()
        self.pending = message + b"\n"  # an empty message is a blank line, as over TCP
        return True

    def partial(self) -> bool:
        """Part of a message has come: a fragment of a fragmented one, or part of a frame. This
        reads websockets' protocol state (17: ``current_size``, the reader's buffer, where its
        parser waits), pinned by tests/test_network_misbehaving_servers.py; without it, no part is seen (a
        quiet connection, which the pings still watch)."""
        protocol = self.ws.protocol
        try:
            if protocol.current_size is not None or protocol.reader.buffer:
                return True
            waiting = protocol.parser  # between frames, its innermost wait is reader.at_eof()
            while waiting.gi_yieldfrom is not None:
                waiting = waiting.gi_yieldfrom
            return waiting.gi_code.co_name != "at_eof"
        except AttributeError:
            return False

    def readline(self, size: int = -1) -> bytes:
        if not self.ready(0):
            return b""
        line, self.pending = self.pending, None
        return line

    def close(self) -> None:
        self.ws.close()


def _refused(sent) -> None:
    """_TooLong or _Refused when the close we sent (``sent``) refused a message."""
    if sent is None:
        return
    if sent.code == _MESSAGE_TOO_BIG and "fragments" in sent.reason:  # websockets' MAX_FRAGMENTS
        from websockets.sync.messages import MAX_FRAGMENTS

        raise _Refused(f"a message in more than {MAX_FRAGMENTS} fragments (websockets' "
                       "limit, $WEBSOCKETS_MAX_FRAGMENTS)") from None
    if sent.code == _MESSAGE_TOO_BIG:  # ours: max_size
        raise _TooLong() from None
    if sent.code == _INVALID_DATA:
        raise _Refused(f"a text message that is not UTF-8 ({quote(sent.reason, 60, marks=False)})") from None
    if sent.code == _PROTOCOL_ERROR:
        raise _Refused(f"a frame WebSocket does not allow ({quote(sent.reason, 60, marks=False)})") from None


def _lost(closed) -> None:
    """_Gone for a WebSocket connection that was lost, not closed: no pong to a keepalive
    ping, or the socket failed (TCP keepalive: timed out; reset)."""
    sent = closed.sent
    if sent is not None and sent.code == _PING_FAILED and "ping" in sent.reason:
        raise _Gone(f"the server answered no ping for {PING_TIMEOUT:g} s: the connection "
                    "is lost") from None
    cause = closed.__cause__
    if isinstance(cause, OSError):
        raise _Gone(f"the connection was lost: {cause.strerror or cause}") from None


def _shown(value) -> str:
    """A value a server sent, quoted briefly for a message (an array or object by its kind)."""
    if isinstance(value, (list, dict)):
        return "an array" if isinstance(value, list) else "an object"
    return quote(orjson.dumps(value).decode())


def _comparable(header) -> dict:
    """What must not change across a reconnect: the header less its source and frame count."""
    rec = header_to_record(header)
    for key in ("source", "frame_count"):
        rec.pop(key, None)
    return rec


class NetDevice(Device):
    """A stream served by ``mocapctl serve`` (the base of ``tcp:`` and ``ws:``)."""

    kind = "live"  # until the served header says (mechanical, optical)
    realtime_capable = False  # paced by the server
    path_help = "//HOST:PORT of a `mocapctl serve --listen` endpoint"
    options = (
        Option("reconnect", bool, False,
               "when the server goes away without an end record, retry (backoff 0.5 s to 8 s) "
               "and resume, instead of ending as a truncated stream"),
        Option("timeout", float, 10.0,
               "seconds to wait for the server to accept and send its header, and then for the "
               "rest of a record once part of it came: a server that sends half a record and no "
               "more for this long has stalled (a truncated stream, or with reconnect a "
               "reconnect)", minimum=0.001, maximum=MAX_TIMEOUT),
        Option("idle", float, 0.0,
               "seconds the server may send no record before the stream ends as a truncated "
               "stream (or with reconnect, a reconnect); 0: no limit, as serve sends nothing "
               "while its source sends nothing",
               minimum=0.0, maximum=MAX_TIMEOUT),
    )

    # ---- what a transport provides
    def _connect_lines(self, timeout: float) -> _Lines:
        raise NotImplementedError

    # ---- the device
    end_record: dict | None = None  # the served stream's end record, once it came

    def _open(self) -> Header:
        self.host, self.port = split_host_port(self.path, self.scheme)
        if self.settings["reconnect"]:  # a client started before its server: retry until timeout
            self._lines, self._reader = self._retry(time.monotonic() + self.settings["timeout"])
        else:
            self._lines, self._reader = self._connect(self.settings["timeout"])
        header = self._reader.header
        self.kind = header.kind
        self._header = header
        self._shape = _comparable(header)
        self.description = (f"{header.kind} stream served at {self.scheme}://{self.path}"
                            + (f" (from {header.source})" if header.source else ""))
        return header.replace(frame_count=None)  # live: endless

    @property
    def address(self) -> str:
        return f"{self.scheme}://{self.host}:{self.port}"

    def _connect(self, timeout: float):
        """Connect and read the header; DeviceUnavailableError if nobody answers in time."""
        try:
            lines = self._connect_lines(timeout)
        except socket.gaierror as e:  # the one phrase for it (serve's, the VMC endpoints')
            raise DeviceUnavailableError(f"{self.address}: {unresolved(self.host, e)}") from None
        except (OSError, TimeoutError) as e:
            raise DeviceUnavailableError(f"{self.address}: cannot connect ({e.strerror or e})") from None
        try:
            deadline = time.monotonic() + timeout
            while not lines.ready(min(_POLL, max(0.0, deadline - time.monotonic()))):
                if time.monotonic() >= deadline:
                    raise DeviceUnavailableError(f"{self.address}: no header within {timeout:g} s")
                if self._stop_request is not None:
                    raise DeviceUnavailableError(f"{self.address}: stopped while waiting for the header")
            reader = StreamReader(lines, self.address)
        except _TooLong:
            lines.close()
            raise self._too_long(1) from None
        except _Refused as e:
            lines.close()
            raise StreamError(str(e), self.address, 1) from None
        except (_Gone, OSError) as e:  # lost before the header came
            lines.close()
            text = str(e) if isinstance(e, _Gone) else f"the connection was lost: {e.strerror or e}"
            raise DeviceUnavailableError(f"{self.address}: {text} (before the header)") from None
        except BaseException:
            lines.close()
            raise
        return lines, reader

    def _too_long(self, line: int) -> StreamError:
        return StreamError(f"message longer than {max_line_bytes()} bytes (the limit; set "
                           f"${MAX_LINE_ENV} to raise it)", self.address, line)

    def _close(self) -> None:
        lines = getattr(self, "_lines", None)
        if lines is not None:
            lines.close()
            self._lines = None

    def _records(self) -> Iterator[dict]:
        """The frames of the current connection; _Gone when it breaks without an end record,
        stalls (:meth:`_wait`) or is lost."""
        it = iter(self._reader)
        while True:
            try:
                if not self._wait():
                    return
                rec = next(it)
            except StopIteration:
                return
            except TruncatedStreamError as e:  # how it was cut, not its whole message again
                raise _Gone("the server went away without an end record"
                            + ("" if e.detail == "no end record" else f": {e.detail}")) from None
            except OSError as e:  # reset by the peer
                raise _Gone(f"the server went away without an end record: {e.strerror or e}") from None
            except _TooLong:
                raise self._too_long(self._reader.line + 1) from None
            except _Refused as e:
                raise StreamError(str(e), self.address, self._reader.line + 1) from None
            yield rec

    def _wait(self) -> bool:
        """Wait for a whole record: True once it is there, False when stopped. _Gone when part
        of a record came and not the rest within ``timeout`` seconds, or when nothing came
        for ``idle`` seconds (if set); a server quiet between records is waited on."""
        timeout, idle = self.settings["timeout"], self.settings["idle"]
        quiet_since = time.monotonic()
        begun = None  # when part of the next record was first seen
        while not self._lines.ready(_POLL):
            if self._stop_request is not None:
                return False
            now = time.monotonic()
            if not self._lines.partial():
                begun = None
                if idle and now - quiet_since >= idle:
                    raise _Gone(f"the server sent nothing for {idle:g} s (the device's idle "
                                "limit)")
                continue
            begun = now if begun is None else begun
            if now - begun >= timeout:
                raise _Gone(f"the server stalled in the middle of a record: the rest did not "
                            f"come within {timeout:g} s (the device's timeout)")
        return True

    def _frames(self, start: int):
        header = self._header
        channels = self._caps.channel_count if self._caps.channel_count else None
        positions = header.position_count
        self._last_source = None
        self._gaps = 0  # frames dropped on this connection, as seen in source_index
        while True:
            try:
                for rec in self._records():
                    yield self._frame(rec, channels, positions)
            except _Gone as e:
                if not self.settings["reconnect"]:
                    raise TruncatedStreamError(self.address, self._reader.line, self.frames_delivered,
                                               str(e)) from None
                if not self._reconnect():
                    return
                self._last_source, self._gaps = None, 0
                continue
            end = self.end_record = self._reader.end
            if end is not None:
                self._ended(end)
            return

    def _frame(self, rec: dict, channels, positions):
        """A served frame record as the device delivers it, its extra keys checked."""
        wall = time.time()
        ch = channels_array([rec], channels, self.address)[0] if (
            channels and rec.get("channels") is not None) else None
        pos = positions_array([rec], positions, self.address)[0] if (
            rec.get("positions") is not None) else None
        source = self._source_index(rec)
        sent = self._sent(rec)
        return ch, pos, {"time": rec["time"], "source_index": source, "sent": sent,
                         "wall": wall, "latency": None if sent is None else wall - sent}

    def _source_index(self, rec: dict) -> int:
        """The frame's index at the source; a gap since the last frame counts as dropped."""
        source = rec.get("source_index", rec.get("index"))  # the reader checked index
        if type(source) is not int or not 0 <= source <= MAX_INDEX:
            self._bad(f"source_index {_shown(source)} is not a frame index (an integer from 0 "
                      "to 2^53 - 1)")
        last = self._last_source
        if last is not None and source > last + 1:  # a source that starts again is no gap
            gap = source - last - 1
            if gap > MAX_SOURCE_GAP:
                self._bad(f"source_index jumps from {last} to {source}: more than "
                          f"{MAX_SOURCE_GAP} frames dropped between two frames")
            self._count_dropped(gap)
            self._gaps += gap
        self._last_source = source
        return source

    def _sent(self, rec: dict) -> float | None:
        """``t_wall``, the server's send time (Unix seconds), or None if it does not say."""
        sent = rec.get("t_wall")
        if sent is None:
            return None
        if isinstance(sent, bool) or not isinstance(sent, (int, float)) or not 0 <= sent < MAX_WALL:
            self._bad(f"t_wall {_shown(sent)} is not a Unix time (seconds from 1970 to before "
                      "the year 10000)")
        return float(sent)

    def _ended(self, end: dict) -> None:
        """The served end record: the server's count of frames dropped, and its reason."""
        served = end.get("dropped")
        if served is not None and (type(served) is not int or not 0 <= served <= MAX_INDEX):
            self._bad(f"end record 'dropped' {_shown(served)} is not a count of frames")
        if served is not None and served > self._gaps:  # the server's count: the true one
            self._count_dropped(served - self._gaps)
        reason = end.get("reason", "complete")
        detail = end.get("detail")
        if reason == "interrupted":  # the server's signal, not ours
            reason, detail = "stopped", detail or "the server was interrupted"
        self._end_source(reason, detail)

    def _count_dropped(self, frames: int) -> None:
        if self.frames_dropped + frames > MAX_INDEX:
            self._bad("more than 2^53 - 1 frames dropped in all: not a count")
        self.frames_dropped += frames

    def _bad(self, message: str):
        raise StreamError(message, self.address, self._reader.line)

    _pause = 0.0  # the wait before the attempt that connected last (0: the first connection)
    _delivered = 0  # frames delivered when that connection began

    def _retry(self, deadline: float | None, first_wait: float = 0.0):
        """Connect, retrying with the backoff (``first_wait``, then doubling to 8 s; 0.5 s
        first) until ``deadline``; None if stopped. At the deadline the last attempt's error
        is raised."""
        pause = first_wait
        wait = min(2 * first_wait, BACKOFF_MAX) if first_wait else BACKOFF_FIRST
        while True:
            if pause and self._sleep(pause if deadline is None else
                                     max(0.0, min(pause, deadline - time.monotonic()))):
                return None
            try:
                connected = self._connect(self.settings["timeout"])
                self._pause, self._delivered = pause, self.frames_delivered
                return connected
            except (DeviceUnavailableError, StreamError):
                if deadline is not None and time.monotonic() >= deadline:
                    raise
            pause, wait = wait, min(2 * wait, BACKOFF_MAX)

    def _reconnect(self) -> bool:
        """Retry until a server answers with the same header (True), or stop / header change
        (False). The backoff starts again at 0.5 s after a connection that delivered a frame;
        after one that delivered none (a server that sends its header and closes, forever) it
        goes on doubling from the wait before that connection."""
        self._lines.close()
        fruitless = self.frames_delivered == self._delivered and self._pause
        connected = self._retry(None, min(2 * self._pause, BACKOFF_MAX) if fruitless else BACKOFF_FIRST)
        if connected is None:
            return False
        self._lines, self._reader = connected
        if _comparable(self._reader.header) != self._shape:
            self._end_source("stopped", "the header changed after a reconnect")
            return False
        return True


class TcpDevice(NetDevice):
    """``tcp://HOST:PORT``: the NDJSON stream of a ``mocapctl serve --listen tcp://...``."""

    scheme = "tcp"
    description = "a frame stream served over TCP (mocapctl serve --listen tcp://HOST:PORT)"

    def _connect_lines(self, timeout: float) -> _Lines:
        sock = socket.create_connection((self.host, self.port), timeout=timeout)
        sock.settimeout(None)  # blocking: LineSource reads the descriptor; waits go through select
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        keep_alive(sock)
        return _TcpLines(sock)


class WsDevice(NetDevice):
    """``ws://HOST:PORT``: the records of a ``mocapctl serve --listen ws://...``, one per message."""

    scheme = "ws"
    description = "a frame stream served over WebSocket (mocapctl serve --listen ws://HOST:PORT)"

    def _connect_lines(self, timeout: float) -> _Lines:
        from websockets.exceptions import ConnectionClosed, InvalidHandshake, WebSocketException
        from websockets.sync.client import connect

        try:  # a message of the line limit, less the newline a line has; 2 queued at most
            ws = connect(f"ws://{self.host}:{self.port}/", open_timeout=timeout, compression=None,
                         max_size=max(1, max_line_bytes() - 1), max_queue=2, close_timeout=1,
                         ping_interval=PING_INTERVAL, ping_timeout=PING_TIMEOUT,
                         logger=_quiet_logger())
        except InvalidHandshake as e:  # an answer that is no WebSocket handshake
            raise DeviceUnavailableError(f"{self.address}: not a mocapctl WebSocket server "
                                         f"({_first_line(e)})") from None
        except (ConnectionClosed, AssertionError):
            # websockets 17 raises ConnectionClosedError, or, when the close races its own
            # send, an AssertionError from its send_context (seen once in five)
            raise DeviceUnavailableError(f"{self.address}: the server closed the connection "
                                         "during the WebSocket handshake") from None
        except WebSocketException as e:
            raise DeviceUnavailableError(f"{self.address}: the WebSocket handshake failed "
                                         f"({_first_line(e) or type(e).__name__})") from None
        with contextlib.suppress(OSError):  # closed already: the first read says so
            keep_alive(ws.socket)
        # entered as the context manager it is (websockets 17 warns of a connection that was
        # not); its exit is a close(), which _WsLines.close does
        return _WsLines(ws.__enter__())


def keep_alive(sock: socket.socket) -> None:
    """TCP keepalive on ``sock`` (:data:`KEEPALIVE` where the platform has those options): a
    peer that vanished makes a read fail (ETIMEDOUT) though the stream was quiet."""
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_KEEPALIVE, 1)
    for name, value in KEEPALIVE.items():
        option = getattr(socket, name, None)
        if option is None and name == "TCP_KEEPIDLE":  # macOS calls it TCP_KEEPALIVE
            option = getattr(socket, "TCP_KEEPALIVE", None)
        if option is not None:
            sock.setsockopt(socket.IPPROTO_TCP, option, value)


def _first_line(exc: BaseException) -> str:
    return quote(str(exc).split("\n")[0], 120, marks=False)


def _quiet_logger() -> logging.Logger:
    """websockets' logger for our client: its "unexpected internal error" tracebacks (a
    connection that closed during the handshake) would be lines on stderr besides ours."""
    logger = logging.getLogger("hal.drivers.net.ws")
    logger.propagate = False
    if not logger.handlers:
        logger.addHandler(logging.NullHandler())
    return logger
