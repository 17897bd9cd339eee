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
(:class:`formats.stream.TruncatedStreamError`, exit 1, the frames counted).
With ``?reconnect=true`` the device retries instead, with a backoff from
0.5 s doubling to 8 s, and resumes with the new server's frames; a new
server whose header differs ends the stream (reason ``stopped``, the detail
says why). The end record of a served stream ends the device's stream too.
"""

from __future__ import annotations

import select
import socket
import time
from typing import Iterator

from formats.stream import LineSource, StreamError, StreamReader, TruncatedStreamError
from formats.stream import channels_array, header_to_record, positions_array
from hal.device import Device, Option, Setup
from hal.errors import DeviceError, DeviceUnavailableError
from hal.registry import split_host_port

BACKOFF_FIRST = 0.5  # seconds before the first reconnect attempt
BACKOFF_MAX = 8.0  # the longest wait between attempts
_POLL = 0.1  # seconds: how soon a wait for data notices stop()


class _Gone(Exception):
    """The connection closed or failed under the reader (EOF, reset)."""


class _Lines:
    """Record lines from one connection, for StreamReader: ``readline``, and ``ready(timeout)``."""

    def ready(self, timeout: float) -> bool:  # pragma: no cover - interface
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
        select.select([self.sock], [], [], timeout)
        return self.source.has_line()

    def readline(self, size: int = -1) -> bytes:
        return self.source.readline(size)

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
            return False
        except ConnectionClosed:
            message = b""
        if isinstance(message, str):
            message = message.encode()
        self.pending = message + b"\n" if message else b""
        return True

    def readline(self, size: int = -1) -> bytes:
        while not self.ready(_POLL):
            pass
        line, self.pending = self.pending, None
        return line

    def close(self) -> None:
        self.ws.close()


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
        Option("timeout", float, 10.0, "seconds to wait for the server to accept and send its header",
               minimum=0.001),
    )

    # ---- what a transport provides
    def _connect_lines(self, timeout: float) -> _Lines:
        raise NotImplementedError

    # ---- the device
    end_record: dict | None = None  # the served stream's end record, once it came

    def _open(self) -> Setup:
        self.host, self.port = split_host_port(self.path, self.scheme)
        if self.settings["reconnect"]:  # a client started before its server: retry until timeout
            self._lines, self._reader = self._retry(time.monotonic() + self.settings["timeout"])
        else:
            self._lines, self._reader = self._connect(self.settings["timeout"])
        header = self._reader.header
        self.kind = header.kind
        self._header = header
        self._shape = _comparable(header)
        return Setup(frame_rate=header.frame_rate, frame_count=None, skeleton=header.skeleton,
                     markers=header.markers, units=header.units, up=header.up,
                     forward=header.forward,
                     description=f"{header.kind} stream served at {self.scheme}://{self.path}"
                                 + (f" (from {header.source})" if header.source else ""),
                     streams_channels=header.skeleton is not None and header.kind != "optical",
                     extra={"header": header})

    @property
    def address(self) -> str:
        return f"{self.scheme}://{self.host}:{self.port}"

    def _connect(self, timeout: float):
        """Connect and read the header; DeviceUnavailableError if nobody answers in time."""
        try:
            lines = self._connect_lines(timeout)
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
        except BaseException:
            lines.close()
            raise
        return lines, reader

    def _close(self) -> None:
        lines = getattr(self, "_lines", None)
        if lines is not None:
            lines.close()
            self._lines = None

    def _records(self) -> Iterator[dict]:
        """The frames of the current connection; _Gone when it breaks without an end record."""
        it = iter(self._reader)
        while True:
            try:
                while not self._lines.ready(_POLL):
                    if self._stop_request is not None:
                        return
                rec = next(it)
            except StopIteration:
                return
            except TruncatedStreamError as e:  # how it was cut, not its whole message again
                raise _Gone("" if e.detail == "no end record" else e.detail) from None
            except OSError as e:  # reset by the peer
                raise _Gone(e.strerror or str(e)) from None
            yield rec

    def _frames(self, start: int):
        header = self._header
        channels = self._caps.channel_count if self._caps.channel_count else None
        positions = header.position_count
        last_source = None
        gaps = 0  # frames dropped on this connection, as seen in source_index
        while True:
            try:
                for rec in self._records():
                    wall = time.time()
                    ch = channels_array([rec], channels, self.address)[0] if (
                        channels and rec.get("channels") is not None) else None
                    pos = positions_array([rec], positions, self.address)[0] if (
                        rec.get("positions") is not None) else None
                    source = rec.get("source_index", rec.get("index"))
                    if last_source is not None and isinstance(source, int) and source > last_source + 1:
                        self.frames_dropped += source - last_source - 1
                        gaps += source - last_source - 1
                    last_source = source if isinstance(source, int) else last_source
                    sent = rec.get("t_wall")
                    sent = float(sent) if isinstance(sent, (int, float)) and not isinstance(sent, bool) else None
                    yield ch, pos, {"time": rec["time"], "source_index": source, "sent": sent,
                                    "wall": wall, "latency": None if sent is None else wall - sent}
            except _Gone as e:
                if not self.settings["reconnect"]:
                    why = "the server went away without an end record" + (f": {e}" if str(e) else "")
                    raise TruncatedStreamError(self.address, self._reader.line, self.frames_delivered,
                                               why) from None
                if not self._reconnect():
                    return
                last_source, gaps = None, 0
                continue
            end = self.end_record = self._reader.end
            if end is not None:
                served = end.get("dropped")
                if type(served) is int and served > gaps:  # the server's count: the true one
                    self.frames_dropped += served - gaps
                reason = end.get("reason", "complete")
                detail = end.get("detail")
                if reason == "interrupted":  # the server's signal, not ours
                    reason, detail = "stopped", detail or "the server was interrupted"
                self._end_source(reason, detail)
            return

    def _retry(self, deadline: float | None, first_wait: float = 0.0):
        """Connect, retrying with the backoff (0.5 s doubling to 8 s) until ``deadline``; None if
        stopped. At the deadline the last attempt's error is raised."""
        wait, pause = BACKOFF_FIRST, first_wait
        while True:
            if pause and self._sleep(pause if deadline is None else
                                     max(0.0, min(pause, deadline - time.monotonic()))):
                return None
            try:
                return self._connect(self.settings["timeout"])
            except (DeviceUnavailableError, StreamError):
                if deadline is not None and time.monotonic() >= deadline:
                    raise
            pause, wait = wait, min(2 * wait, BACKOFF_MAX)

    def _reconnect(self) -> bool:
        """Retry until a server answers with the same header (True), or stop / header change (False)."""
        self._lines.close()
        connected = self._retry(None, BACKOFF_FIRST)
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
        return _TcpLines(sock)


class WsDevice(NetDevice):
    """``ws://HOST:PORT``: the records of a ``mocapctl serve --listen ws://...``, one per message."""

    scheme = "ws"
    description = "a frame stream served over WebSocket (mocapctl serve --listen ws://HOST:PORT)"

    def _connect_lines(self, timeout: float) -> _Lines:
        from websockets.exceptions import InvalidHandshake, InvalidURI
        from websockets.sync.client import connect

        try:
            ws = connect(f"ws://{self.host}:{self.port}/", open_timeout=timeout,
                         max_size=None, compression=None)
        except (InvalidHandshake, InvalidURI) as e:
            raise DeviceError(f"{self.address}: not a mocapctl WebSocket server ({e})") from None
        return _WsLines(ws)
