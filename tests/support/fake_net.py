"""Servers that misbehave, for the ``tcp://`` and ``ws://`` devices: on 127.0.0.1, every wait bounded.

``scripted_server(script)`` accepts connections on a free port of 127.0.0.1 and
runs ``script(conn, index, stop)`` for each (``index`` counts connections from
0) in a thread of its own; ``stop`` is set when the ``with`` block ends, so a
script that stalls waits on it (``stall``) and never outlives its test by more
than :data:`STALL_LIMIT` seconds. The records are a served stream's: an optical
header of one marker, frames with ``source_index`` (and whatever else a test adds).
"""

from __future__ import annotations

import base64
import contextlib
import hashlib
import socket
import threading
from typing import Callable, Iterator

import orjson

STALL_LIMIT = 60.0  # seconds a stalled script waits at most for its test to end
HEADER = {"type": "header", "version": 1, "kind": "optical", "frame_rate": 100.0,
          "frame_count": None, "units": "mm", "skeleton": None, "markers": ["a"]}


def line(record: dict) -> bytes:
    return orjson.dumps(record) + b"\n"


def header_line() -> bytes:
    return line(HEADER)


def frame(i: int, **extra) -> dict:
    """Frame ``i`` of a served stream (its ``index``, ``time`` i / 100, ``source_index`` i),
    with ``extra`` keys added or replaced."""
    return {"type": "frame", "index": i, "time": i / 100, "positions": [[0.0, 0.0, 0.0]],
            "source_index": i, **extra}


def frame_line(i: int, **extra) -> bytes:
    return line(frame(i, **extra))


def end_line(frames: int, **extra) -> bytes:
    return line({"type": "end", "frames": frames, "reason": "complete", **extra})


def stall(stop: threading.Event) -> None:
    """Send nothing, and keep the connection open, until the test ends (bounded)."""
    stop.wait(STALL_LIMIT)


class ScriptedServer:
    def __init__(self, sock: socket.socket, stop: threading.Event):
        self.sock, self.stop = sock, stop
        self.port = sock.getsockname()[1]
        self.connections = 0

    def url(self, scheme: str = "tcp", query: str = "") -> str:
        return f"{scheme}://127.0.0.1:{self.port}" + (f"?{query}" if query else "")


@contextlib.contextmanager
def scripted_server(script: Callable[[socket.socket, int, threading.Event], None]) -> Iterator[ScriptedServer]:
    listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    listener.bind(("127.0.0.1", 0))
    listener.listen(32)
    listener.settimeout(0.1)
    stop = threading.Event()
    server = ScriptedServer(listener, stop)
    threads: list[threading.Thread] = []

    def one(conn: socket.socket, index: int) -> None:
        try:
            conn.settimeout(STALL_LIMIT)
            script(conn, index, stop)
        except OSError:  # the client closed first: what a test of a refusing client expects
            pass
        finally:
            conn.close()

    def accept() -> None:
        while not stop.is_set():
            try:
                conn, _ = listener.accept()
            except (TimeoutError, socket.timeout):
                continue
            except OSError:
                return
            t = threading.Thread(target=one, args=(conn, server.connections), daemon=True)
            server.connections += 1
            threads.append(t)
            t.start()

    acceptor = threading.Thread(target=accept, daemon=True)
    acceptor.start()
    try:
        yield server
    finally:
        stop.set()
        acceptor.join(10)
        listener.close()
        for t in threads:
            t.join(10)


def read_request(conn: socket.socket, limit: int = 65536) -> bytes:
    """An HTTP request's head (up to the blank line), at most ``limit`` bytes."""
    data = b""
    while b"\r\n\r\n" not in data and len(data) < limit:
        chunk = conn.recv(4096)
        if not chunk:
            break
        data += chunk
    return data


@contextlib.contextmanager
def ws_server(handler: Callable[[object, threading.Event], None]) -> Iterator[ScriptedServer]:
    """A websockets server on 127.0.0.1 running ``handler(connection, stop)`` per client."""
    import logging

    from websockets.sync.server import serve

    stop = threading.Event()
    quiet = logging.getLogger("tests.support.fake_net.ws")
    quiet.propagate = False
    quiet.addHandler(logging.NullHandler())

    def one(ws) -> None:
        try:
            handler(ws, stop)
        except Exception:  # the client went away first: what a test of a refusing client expects
            pass

    server = serve(one, "127.0.0.1", 0, compression=None, logger=quiet)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield ScriptedServer(server.socket, stop)
    finally:
        stop.set()
        server.shutdown()
        thread.join(10)


def websocket_accept(request: bytes) -> str:
    """The Sec-WebSocket-Accept a correct server answers ``request`` with (RFC 6455)."""
    for header in request.split(b"\r\n"):
        name, _, value = header.partition(b":")
        if name.strip().lower() == b"sec-websocket-key":
            digest = hashlib.sha1(value.strip() + b"258EAFA5-E914-47DA-95CA-C5AB0DC85B11").digest()
            return base64.b64encode(digest).decode()
    raise AssertionError(f"no Sec-WebSocket-Key in {request[:200]!r}")


def accept_websocket(conn: socket.socket) -> None:
    """Answer a client's opening handshake correctly (by hand: a test then sends raw frames)."""
    request = read_request(conn)
    conn.sendall(("HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                  f"Sec-WebSocket-Accept: {websocket_accept(request)}\r\n\r\n").encode())


def text_frame_head(length: int, fin: bool = True, opcode: int = 0x1) -> bytes:
    """The head of one unmasked WebSocket frame of ``length`` bytes (RFC 6455 5.2): by default
    a final text frame; ``fin=False`` for the first of a fragmented message, ``opcode=0`` for
    the fragments after it."""
    import struct

    return bytes([(0x80 if fin else 0) | opcode, 127]) + struct.pack(">Q", length)


def text_frame(record_line: bytes) -> bytes:
    """A record line as the one text frame a served stream sends it in (without its newline)."""
    payload = record_line.rstrip(b"\n")
    return text_frame_head(len(payload)) + payload


def reset(conn: socket.socket) -> None:
    """Close ``conn`` with a reset (SO_LINGER 0 s): the client's next read fails (ECONNRESET)."""
    import struct

    conn.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    conn.close()
