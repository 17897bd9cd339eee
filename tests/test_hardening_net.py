"""The ``tcp://`` and ``ws://`` devices against servers that misbehave (issue 23, items 12, 14, 15, 20).

What docs/network.md promises: a server that stalls is waited on for the
device's ``timeout`` and no longer (a truncated stream, exit 1); a line or
message over the line limit is refused as soon as it passes it (exit 2); what
a server says about its frames (``source_index``, ``t_wall``, ``dropped``) is
checked (exit 2 naming the address and line); a broken WebSocket handshake is
exit 1 and one line, every time. The servers are threads on 127.0.0.1
(tests.support.fake_net); captures that would hang on a device without these
bounds run as processes with a timeout.
"""

from __future__ import annotations

import os
import time

import orjson
import pytest

from tests.support.cli import main_cli, run_mocapctl
from tests.support.fake_net import (accept_websocket, end_line, frame, frame_line, header_line, line,
                                    read_request, scripted_server, stall, text_frame_head, ws_server)


def _one_line(stderr: bytes) -> str:
    lines = stderr.decode().strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def _records(stdout: bytes) -> list[dict]:
    return [orjson.loads(raw) for raw in stdout.splitlines()]


# ------------------------------------------------------------------ 12: stalls and endless lines

def test_a_tcp_server_that_stalls_mid_line_ends_the_capture_as_truncated_after_the_timeout():
    def script(conn, _, stop):
        conn.sendall(header_line() + b"".join(frame_line(i) for i in range(5)) + b'{"type":"fra')
        stall(stop)

    with scripted_server(script) as server:
        started = time.monotonic()
        r = run_mocapctl("capture", "--device", server.url(query="timeout=1"), timeout=60)
        took = time.monotonic() - started
    err = _one_line(r.stderr)
    assert r.returncode == 1, err
    assert err.startswith(f"mocapctl: error: {server.url()}:6: stream truncated after 5 frames")
    assert "the server stalled: no whole record for 1 s" in err
    records = _records(r.stdout)
    assert [rec["type"] for rec in records] == ["header"] + ["frame"] * 5  # no end record: cut
    assert took < 45


def test_a_ws_server_that_stalls_ends_the_capture_as_truncated_after_the_timeout():
    def handler(ws, stop):
        ws.send(header_line().decode())
        for i in range(3):
            ws.send(frame_line(i).decode())
        stall(stop)  # the connection stays open, and answers pings

    with ws_server(handler) as server:
        r = run_mocapctl("capture", "--device", server.url("ws", "timeout=1"), timeout=60)
    err = _one_line(r.stderr)
    assert r.returncode == 1, err
    assert "stream truncated after 3 frames (the server stalled: no whole record for 1 s" in err


def test_with_reconnect_a_stalled_server_is_left_and_the_next_one_resumes_the_stream():
    def script(conn, index, stop):
        if index == 0:
            conn.sendall(header_line() + frame_line(0) + frame_line(1))
            stall(stop)
        else:
            conn.sendall(header_line() + b"".join(frame_line(i) for i in range(3)) + end_line(3))

    with scripted_server(script) as server:
        r = run_mocapctl("capture", "--device", server.url(query="timeout=1&reconnect=true"), timeout=60)
        assert server.connections == 2
    assert r.returncode == 0, r.stderr
    records = _records(r.stdout)
    assert [rec["type"] for rec in records] == ["header"] + ["frame"] * 5 + ["end"]
    assert [rec["source_index"] for rec in records[1:-1]] == [0, 1, 0, 1, 2]


def test_an_endless_tcp_line_is_refused_as_soon_as_it_passes_the_line_limit():
    limit = 1 << 20
    sent = []

    def script(conn, _, stop):
        conn.sendall(header_line() + frame_line(0))
        chunk = b"x" * 65536
        total = 0
        try:
            while total < 64 << 20 and not stop.is_set():  # 64 MiB without a newline
                conn.sendall(chunk)
                total += len(chunk)
        finally:
            sent.append(total)
        stall(stop)

    with scripted_server(script) as server:
        r = run_mocapctl("capture", "--device", server.url(query="timeout=30"), timeout=60,
                         env_extra={"MOCAPCTL_MAX_LINE_BYTES": str(limit)})
    err = _one_line(r.stderr)
    assert r.returncode == 2, err
    assert err == f"mocapctl: error: {server.url()}:3: line longer than {limit} bytes (the limit; " \
                  "set $MOCAPCTL_MAX_LINE_BYTES to raise it)"
    # the client stopped reading at the limit: what it took is the limit, a read block and
    # what the kernel's socket buffers hold, not the 64 MiB the server had to send
    assert sent and sent[0] < 24 << 20, sent


@pytest.mark.parametrize("scheme", ["tcp", "ws"])
def test_a_timeout_longer_than_a_year_is_refused_as_a_bad_option(scheme):
    r = main_cli("capture", "--device", f"{scheme}://127.0.0.1:1?timeout=1e10")  # overflowed a socket
    assert r.returncode == 2
    assert _one_line(r.stderr) == (f"mocapctl: error: {scheme}: option 'timeout' expects a number "
                                   "from 0.001 to 3.1536e+07, got '1e10'")


def test_a_line_source_says_a_line_is_there_once_more_than_the_limit_of_it_is_held():
    from formats.stream import LineSource

    r, w = os.pipe()
    try:
        source = LineSource(r, read_size=4096, max_line=8192)
        ready = []
        for _ in range(3):
            os.write(w, b"x" * 4096)
            ready.append(source.has_line())
        assert ready == [False, False, True]  # 12288 bytes held, no newline: over 8192
        assert source.readline(8193) == b"x" * 8193  # what a StreamReader reads, to refuse it
    finally:
        os.close(r)
        os.close(w)


# ------------------------------------------------------------------ 14: what a server says is checked

def _served(*frames: dict, end: bytes | None = None):
    """A server that sends the header, ``frames`` and an end record (``end``), then closes."""
    def script(conn, _, stop):
        conn.sendall(header_line() + b"".join(line(f) for f in frames) + (end or end_line(len(frames))))
    return scripted_server(script)


@pytest.mark.parametrize("t_wall", [-1e308, 1e308, -1.0, 2.6e11, "soon", True, [1]])
def test_a_t_wall_that_is_no_unix_time_is_bad_input_naming_the_device_and_line(t_wall):
    with _served(frame(0, t_wall=1.8e9), frame(1, t_wall=t_wall)) as server:
        r = main_cli("capture", "--device", server.url(query="timeout=5"), "--stats")
    err = _one_line(r.stderr)
    assert r.returncode == 2, err
    assert err.startswith(f"mocapctl: error: {server.url()}:3: t_wall ")
    assert "is not a Unix time" in err


@pytest.mark.parametrize("index", [2 ** 53 + 5, -1, 1.5, "7", None])
def test_a_source_index_that_is_no_frame_index_is_bad_input(index):
    with _served(frame(0), frame(1, source_index=index)) as server:
        r = main_cli("capture", "--device", server.url(query="timeout=5"))
    err = _one_line(r.stderr)
    assert r.returncode == 2, err
    assert err.startswith(f"mocapctl: error: {server.url()}:3: source_index ")
    assert "is not a frame index (an integer from 0 to 2^53 - 1)" in err


def test_a_source_index_that_jumps_further_than_any_server_drops_is_bad_input():
    MAX_SOURCE_GAP = 2 ** 32  # docs/network.md: jumps ahead by at most 2^32 frames

    with _served(frame(0), frame(1, source_index=MAX_SOURCE_GAP + 1)) as server:  # a gap of 2^32
        ok = main_cli("capture", "--device", server.url(query="timeout=5"))
    assert ok.returncode == 0, ok.stderr
    assert _records(ok.stdout)[-1]["dropped"] == MAX_SOURCE_GAP
    with _served(frame(0), frame(1, source_index=MAX_SOURCE_GAP + 2)) as server:
        r = main_cli("capture", "--device", server.url(query="timeout=5"))
    err = _one_line(r.stderr)
    assert r.returncode == 2, err
    assert err == (f"mocapctl: error: {server.url()}:3: source_index jumps from 0 to "
                   f"{MAX_SOURCE_GAP + 2}: more than {MAX_SOURCE_GAP} frames dropped between two frames")


@pytest.mark.parametrize("dropped", [-5, 2 ** 60, "many"])
def test_an_end_record_whose_dropped_is_no_count_is_bad_input(dropped):
    with _served(frame(0), end=end_line(1, dropped=dropped)) as server:
        r = main_cli("capture", "--device", server.url(query="timeout=5"))
    err = _one_line(r.stderr)
    assert r.returncode == 2, err
    assert err.startswith(f"mocapctl: error: {server.url()}:3: end record 'dropped' ")


def test_capture_stats_of_a_source_whose_time_jumps_by_1e308_report_without_overflow():
    with _served(frame(0, t_wall=time.time()), frame(1, time=1e308, t_wall=time.time())) as server:
        r = main_cli("capture", "--device", server.url(query="timeout=5"), "--stats")
    assert r.returncode == 0, r.stderr
    report = _one_line(r.stderr)
    assert report.startswith("capture: 2 frames, 0 dropped") and "jitter " in report


# ------------------------------------------------------------------ 15: broken handshakes

_BAD_ACCEPT = (b"HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               b"Sec-WebSocket-Accept: bad\r\n\r\n")
_HANDSHAKES = {
    "101 at once, before the request": (False, _BAD_ACCEPT),
    "101 with a bad Sec-WebSocket-Accept": (True, _BAD_ACCEPT),
    "200 at once": (False, b"HTTP/1.1 200 OK\r\nContent-Length: 0\r\n\r\n"),
    "nothing: closed at once": (False, b""),
    "garbage at once": (False, b"\x00\xff garbage\r\n\r\n"),
}


@pytest.mark.parametrize("answer", list(_HANDSHAKES))
def test_a_broken_websocket_handshake_is_exit_1_and_one_line_every_time(answer):
    reads_request, reply = _HANDSHAKES[answer]

    def script(conn, _, stop):
        if reads_request:
            read_request(conn)
        conn.sendall(reply)  # then closes

    outcomes = []
    with scripted_server(script) as server:
        for _ in range(20):
            r = main_cli("capture", "--device", server.url("ws", "timeout=5"))
            outcomes.append((r.returncode, r.stderr.decode().strip().splitlines()))
    prefix = f"mocapctl: error: {server.url('ws')}: "
    bad = [o for o in outcomes if o[0] != 1 or len(o[1]) != 1 or not o[1][0].startswith(prefix)]
    assert not bad, bad


# ------------------------------------------------------------------ 20: WebSocket messages are bounded

def test_a_websocket_message_over_the_line_limit_is_refused_before_it_has_arrived(monkeypatch):
    """A message sent in fragments that pass the limit, then held back: the device refuses
    it when the limit is passed, not once the whole message came (it never comes here)."""
    monkeypatch.setenv("MOCAPCTL_MAX_LINE_BYTES", "65536")

    def handler(ws, stop):
        ws.send(header_line().decode())
        ws.send(frame_line(0).decode())

        def fragments():
            for _ in range(8):  # 128 KiB, twice the limit
                yield "x" * 16384
            stall(stop)
            yield "\n"

        ws.send(fragments())

    with ws_server(handler) as server:
        started = time.monotonic()
        r = main_cli("capture", "--device", server.url("ws", "timeout=30"))
        took = time.monotonic() - started
    err = _one_line(r.stderr)
    assert r.returncode == 2, err
    assert err == (f"mocapctl: error: {server.url('ws')}:3: message longer than 65536 bytes (the "
                   "limit; set $MOCAPCTL_MAX_LINE_BYTES to raise it)")
    assert took < 20


def test_a_websocket_message_declared_larger_than_the_limit_is_refused_at_its_head(monkeypatch):
    """A frame that says it holds 600 MiB (the message that took 1.88 GB): refused when its
    head arrives, not once the message came (the server sends 16 MiB of it, then stalls); what
    the client reads after the head is discarded, not held."""
    monkeypatch.setenv("MOCAPCTL_MAX_LINE_BYTES", str(1 << 20))

    def script(conn, _, stop):
        accept_websocket(conn)
        conn.sendall(b"".join(text_frame_head(len(raw) - 1) + raw[:-1]
                              for raw in (header_line(), frame_line(0))))
        conn.sendall(text_frame_head(600 << 20))
        for _ in range(256):
            conn.sendall(b"x" * 65536)
        stall(stop)

    with scripted_server(script) as server:
        started = time.monotonic()
        r = main_cli("capture", "--device", server.url("ws", "timeout=30"))
        took = time.monotonic() - started
    err = _one_line(r.stderr)
    assert r.returncode == 2, err
    assert err.startswith(f"mocapctl: error: {server.url('ws')}:3: message longer than 1048576 bytes")
    assert took < 20


def test_a_websocket_header_over_the_line_limit_is_refused_naming_line_1(monkeypatch):
    monkeypatch.setenv("MOCAPCTL_MAX_LINE_BYTES", "4096")

    def handler(ws, stop):
        ws.send(orjson.dumps({**orjson.loads(header_line()), "source": "x" * 8192}).decode())
        stall(stop)

    with ws_server(handler) as server:
        r = main_cli("capture", "--device", server.url("ws", "timeout=10"))
    err = _one_line(r.stderr)
    assert r.returncode == 2, err
    assert err.startswith(f"mocapctl: error: {server.url('ws')}:1: message longer than 4096 bytes")
