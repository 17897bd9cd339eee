"""The ``tcp://`` and ``ws://`` devices against servers that misbehave (issue 23, items 12, 14, 15, 20).

What docs/network.md promises: a server that stalls in the middle of a record
is waited on for the device's ``timeout`` and no longer (a truncated stream,
exit 1), one quiet between records as long as ``idle`` says (no limit by
default), and a connection found dead (TCP keepalive, WebSocket pings) ends in
one line as a server that went away does; a line or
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
                                    read_request, reset, scripted_server, stall, text_frame,
                                    text_frame_head, ws_server)


def _one_line(stderr: bytes) -> str:
    lines = stderr.decode().strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def _records(stdout: bytes) -> list[dict]:
    return [orjson.loads(raw) for raw in stdout.splitlines()]


def timed_capture(run, url: str, **options):
    """``capture --device URL`` by ``run`` (``main_cli`` in this process, ``run_mocapctl`` in
    another, with its ``options``): its result, its one stderr line and the seconds it took."""
    started = time.monotonic()
    r = run("capture", "--device", url, **options)
    took = time.monotonic() - started
    return r, _one_line(r.stderr), took


# ------------------------------------------------------------------ 12: stalls and endless lines

def test_a_tcp_server_that_stalls_mid_line_ends_the_capture_as_truncated_after_the_timeout():
    def script(conn, _, stop):
        conn.sendall(header_line() + b"".join(frame_line(i) for i in range(5)) + b'{"type":"fra')
        stall(stop)

    with scripted_server(script) as server:
        r, err, took = timed_capture(run_mocapctl, server.url(query="timeout=0.5"), timeout=60)
    assert r.returncode == 1, err
    assert err == (f"mocapctl: error: {server.url()}:6: stream truncated after 5 frames (the server "
                   "stalled in the middle of a record: the rest did not come within 0.5 s (the "
                   "device's timeout))")
    records = _records(r.stdout)
    assert [rec["type"] for rec in records] == ["header"] + ["frame"] * 5  # no end record: cut
    assert took < 45


#: the part of a WebSocket message a server sends before it stalls, after the header and 3 frames
_WS_PARTS = {
    "the first fragment of a message": text_frame_head(12, fin=False) + b'{"type":"fra',
    "half a frame": text_frame_head(len(frame_line(3)) - 1) + frame_line(3)[:20],
    "a frame's head alone": text_frame_head(len(frame_line(3)) - 1),
}


@pytest.mark.parametrize("part", list(_WS_PARTS))
def test_a_ws_server_that_stalls_mid_message_ends_the_capture_as_truncated_after_the_timeout(part):
    def script(conn, _, stop):
        accept_websocket(conn)
        conn.sendall(b"".join(text_frame(raw) for raw in [header_line()] + [frame_line(i) for i in range(3)])
                     + _WS_PARTS[part])
        stall(stop)

    with scripted_server(script) as server:
        r, err, took = timed_capture(run_mocapctl, server.url("ws", "timeout=0.5"), timeout=60)
    assert r.returncode == 1, err
    assert err == (f"mocapctl: error: {server.url('ws')}:4: stream truncated after 3 frames (the "
                   "server stalled in the middle of a record: the rest did not come within 0.5 s "
                   "(the device's timeout))")
    assert took < 45


def _quiet_then_done_tcp(pause: float):
    def script(conn, _, stop):
        conn.sendall(header_line() + b"".join(frame_line(i) for i in range(3)))
        stop.wait(pause)  # the source is silent: serve sends nothing, and the connection is open
        conn.sendall(b"".join(frame_line(i) for i in range(3, 5)) + end_line(5))
    return scripted_server(script)


def _quiet_then_done_ws(pause: float):
    def handler(ws, stop):
        for raw in [header_line()] + [frame_line(i) for i in range(3)]:
            ws.send(raw.decode())
        stop.wait(pause)  # a websockets server: it answers the client's pings meanwhile
        for raw in [frame_line(3), frame_line(4), end_line(5)]:
            ws.send(raw.decode())
    return ws_server(handler)


_QUIET = {"tcp": _quiet_then_done_tcp, "ws": _quiet_then_done_ws}


@pytest.mark.parametrize("scheme", ["tcp", "ws"])
def test_a_server_quiet_between_records_for_longer_than_the_timeout_is_waited_on(scheme):
    """A source that pauses (a VMC performer who stops): serve sends nothing, and the capture
    goes on; the timeout is for the rest of a record begun, not for the next record."""
    with _QUIET[scheme](2.0) as server:
        r = run_mocapctl("capture", "--device", server.url(scheme, "timeout=0.5"), timeout=60)
    assert r.returncode == 0, r.stderr
    records = _records(r.stdout)
    assert [rec["type"] for rec in records] == ["header"] + ["frame"] * 5 + ["end"]
    assert records[-1]["reason"] == "complete"


@pytest.mark.parametrize("scheme", ["tcp", "ws"])
def test_with_idle_a_server_that_sends_nothing_for_that_long_ends_the_capture_as_truncated(scheme):
    with _QUIET[scheme](30.0) as server:
        r, err, took = timed_capture(run_mocapctl, server.url(scheme, "timeout=5&idle=0.5"), timeout=60)
    assert r.returncode == 1, err
    assert err == (f"mocapctl: error: {server.url(scheme)}:4: stream truncated after 3 frames (the "
                   "server sent nothing for 0.5 s (the device's idle limit))")
    assert [rec["type"] for rec in _records(r.stdout)] == ["header"] + ["frame"] * 3
    assert took < 25


def test_idle_is_bounded_as_the_timeout_is_and_0_means_no_limit():
    r = main_cli("capture", "--device", "tcp://127.0.0.1:1?idle=-1")
    assert r.returncode == 2
    assert _one_line(r.stderr) == ("mocapctl: error: tcp: option 'idle' expects a number from 0 to "
                                   "3.1536e+07, got '-1'")
    with _QUIET["tcp"](1.0) as server:
        ok = main_cli("capture", "--device", server.url(query="timeout=0.5&idle=0"))
    assert ok.returncode == 0, ok.stderr
    assert len(_records(ok.stdout)) == 7


_FIRST_SERVER_STOPS = {
    "stalls mid-line (timeout)": ("timeout=0.5&reconnect=true", b'{"type":"fr'),
    "goes quiet (idle)": ("timeout=5&idle=0.5&reconnect=true", b""),
}


@pytest.mark.parametrize("how", list(_FIRST_SERVER_STOPS))
def test_with_reconnect_a_stalled_or_idle_server_is_left_and_the_next_one_resumes_the_stream(how):
    query, tail = _FIRST_SERVER_STOPS[how]

    def script(conn, index, stop):
        if index == 0:
            conn.sendall(header_line() + frame_line(0) + frame_line(1) + tail)
            stall(stop)
        else:
            conn.sendall(header_line() + b"".join(frame_line(i) for i in range(3)) + end_line(3))

    with scripted_server(script) as server:
        r = run_mocapctl("capture", "--device", server.url(query=query), timeout=60)
        assert server.connections == 2
    assert r.returncode == 0, r.stderr
    records = _records(r.stdout)
    assert [rec["type"] for rec in records] == ["header"] + ["frame"] * 5 + ["end"]
    assert [rec["source_index"] for rec in records[1:-1]] == [0, 1, 0, 1, 2]


def test_with_reconnect_a_server_that_sends_its_header_and_closes_forever_is_retried_with_backoff():
    """Each connection is a good header and nothing more: before, the backoff began again at
    0.5 s after each (two connections a second, forever); now it doubles (0.5, 1, 2, 4 s...)
    as for a server that does not answer, and Ctrl-C still ends the capture at once."""
    import signal
    import subprocess

    from tests.support.cli import checkout_env, mocapctl_argv

    def script(conn, index, stop):
        conn.sendall(header_line() + (frame_line(0) if index == 0 else b""))

    with scripted_server(script) as server:
        proc = subprocess.Popen(mocapctl_argv("capture", "--device", server.url(query="reconnect=true")),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=checkout_env())
        try:
            deadline = time.monotonic() + 60
            while server.connections < 2 and time.monotonic() < deadline:  # the first reconnect
                time.sleep(0.05)
            first = time.monotonic()
            time.sleep(4.0)  # 0.5 + 1 + 2 s of waits: at most 3 more connections (before: ~8)
            more = server.connections - 2
            proc.send_signal(signal.SIGINT)
            out, err = proc.communicate(timeout=15)
            stopped = time.monotonic() - first - 4.0
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate(timeout=10)
    assert 1 <= more <= 3, more
    assert proc.returncode == 130 and stopped < 10, (proc.returncode, err)
    records = _records(out)
    assert [rec["type"] for rec in records] == ["header", "frame", "end"]
    assert records[-1]["reason"] == "interrupted"


@pytest.mark.parametrize("scheme", ["tcp", "ws"])
def test_the_devices_connection_has_tcp_keepalive_on(scheme):
    """So that a host that vanished (a cable, a killed VM) makes a quiet connection fail."""
    import socket

    import hal

    with _QUIET[scheme](5.0) as server, hal.open(server.url(scheme, "timeout=5")) as dev:
        lines = dev._lines
        sock = lines.sock if scheme == "tcp" else lines.ws.socket
        assert sock.getsockopt(socket.SOL_SOCKET, socket.SO_KEEPALIVE) == 1
        if hasattr(socket, "TCP_KEEPIDLE"):  # Linux: probe after 30 s, every 10 s, 3 times
            assert [sock.getsockopt(socket.IPPROTO_TCP, getattr(socket, name)) for name in
                    ("TCP_KEEPIDLE", "TCP_KEEPINTVL", "TCP_KEEPCNT")] == [30, 10, 3]


def test_a_quiet_connection_that_fails_ends_the_capture_as_truncated_in_one_line():
    """A reset after a pause longer than the timeout: the connection-lost path, one line."""
    def script(conn, _, stop):
        conn.sendall(header_line() + frame_line(0) + frame_line(1))
        stop.wait(1.0)
        reset(conn)

    with scripted_server(script) as server:
        r = run_mocapctl("capture", "--device", server.url(query="timeout=0.5"), timeout=60)
    err = _one_line(r.stderr)
    assert r.returncode == 1, err
    assert err == (f"mocapctl: error: {server.url()}:3: stream truncated after 2 frames (the server "
                   "went away without an end record: Connection reset by peer)")


def test_a_connection_the_tcp_keepalive_finds_dead_ends_the_capture_as_truncated_in_one_line(monkeypatch):
    """What the kernel reports when its keepalive probes go unanswered: the quiet socket turns
    readable and its read fails with ETIMEDOUT (simulated: loopback cannot lose its peer)."""
    import errno
    import stat
    import threading

    dead = threading.Event()
    real_read = os.read

    def read(fd, n):
        if dead.is_set() and stat.S_ISSOCK(os.fstat(fd).st_mode):
            raise TimeoutError(errno.ETIMEDOUT, os.strerror(errno.ETIMEDOUT))
        return real_read(fd, n)

    monkeypatch.setattr(os, "read", read)

    def script(conn, _, stop):
        conn.sendall(header_line() + frame_line(0) + frame_line(1))
        stop.wait(1.0)
        dead.set()
        conn.sendall(b" ")  # readable now, as the dead connection is

    with scripted_server(script) as server:
        r = main_cli("capture", "--device", server.url(query="timeout=0.5"))
    err = _one_line(r.stderr)
    assert r.returncode == 1, err
    assert err == (f"mocapctl: error: {server.url()}:3: stream truncated after 2 frames (the server "
                   "went away without an end record: Connection timed out)")


def test_a_ws_server_that_answers_no_ping_ends_the_capture_as_truncated_in_one_line(monkeypatch):
    """websockets' keepalive (a ping every 20 s, 20 s for its pong; here 0.2 and 0.5 s) finds
    a dead peer while the stream is quiet; the server here reads nothing, so answers no ping."""
    from hal.drivers import net

    monkeypatch.setattr(net, "PING_INTERVAL", 0.2)
    monkeypatch.setattr(net, "PING_TIMEOUT", 0.5)

    def script(conn, _, stop):
        accept_websocket(conn)
        conn.sendall(b"".join(text_frame(raw) for raw in (header_line(), frame_line(0), frame_line(1))))
        stall(stop)

    with scripted_server(script) as server:
        r, err, took = timed_capture(main_cli, server.url("ws", "timeout=5"))
    assert r.returncode == 1, err
    assert err == (f"mocapctl: error: {server.url('ws')}:3: stream truncated after 2 frames (the "
                   "server answered no ping for 0.5 s: the connection is lost)")
    assert took < 20


def test_a_stalled_tcp_server_is_timed_out_when_the_devices_socket_is_numbered_past_1024():
    """A process with a thousand descriptors open (serve relaying to a thousand clients) opens
    the device's socket past 1024, which select() cannot watch: the device then read it
    blocking, and a stalled server hung it past its timeout, and past Ctrl-C. poll() can."""
    from tests.support.net import past_select_limit

    crowd = past_select_limit()
    if crowd is None:
        pytest.skip("the limit of open files cannot be raised past 1,400")

    def script(conn, _, stop):
        conn.sendall(header_line() + frame_line(0) + b'{"type":"fra')
        stall(stop)

    with scripted_server(script) as server:
        r, err, took = timed_capture(run_mocapctl, server.url("tcp", "timeout=0.5"), timeout=20,
                                     preexec_fn=crowd, close_fds=False)
    assert r.returncode == 1, err
    assert "the server stalled in the middle of a record" in err, err
    assert took < 15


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
        r, err, took = timed_capture(main_cli, server.url("ws", "timeout=30"))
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
        r, err, took = timed_capture(main_cli, server.url("ws", "timeout=30"))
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


# ------------------------------------------------------------------ what websockets refuses is bad input

def _ws_after_two_frames(message: bytes):
    """A server that sends the header and frames 0 and 1, then ``message`` (raw WebSocket frames),
    then frame 2 and the end record, then stalls."""
    def script(conn, _, stop):
        accept_websocket(conn)
        conn.sendall(b"".join(text_frame(raw) for raw in (header_line(), frame_line(0), frame_line(1)))
                     + message + text_frame(frame_line(2)) + text_frame(end_line(3)))
        stall(stop)

    return script


_WS_REFUSED = {
    # websockets joins at most 4096 fragments (MAX_FRAGMENTS): 5,000 of one byte, 55 KB in all,
    # were called 'message longer than 67108864 bytes'
    "5,000 fragments": (text_frame_head(1, fin=False) + b"{"
                        + b"".join(text_frame_head(1, fin=False, opcode=0) + b" " for _ in range(5000))
                        + text_frame_head(1, opcode=0) + b"}",
                        "a message in more than 4096 fragments (websockets' limit"),
    # text that is not UTF-8 was 'the server went away without an end record' (exit 1)
    "not UTF-8": (text_frame_head(12) + b'{"x":"\xff\xfe"}'.ljust(12),
                  "a text message that is not UTF-8 (invalid start byte at position 6)"),
    # an empty message ended the stream as truncated (exit 1), though the server went on
    "empty": (text_frame_head(0), "not a JSON record: input data is empty"),
    # frames RFC 6455 does not allow were 'the connection was lost: timed out while closing
    # connection' (exit 1): a reserved bit (compression never agreed), a server's masked frame
    "a reserved bit set": (b"\xc1\x02{}", "a frame WebSocket does not allow (reserved bits must be 0)"),
    "a masked frame": (b"\x81\x82abcd" + bytes([ord("{") ^ ord("a"), ord("}") ^ ord("b")]),
                       "a frame WebSocket does not allow (incorrect masking)"),
}


@pytest.mark.parametrize("message", list(_WS_REFUSED))
def test_a_websocket_message_websockets_or_the_reader_refuses_is_bad_input_naming_its_line(message):
    raw, why = _WS_REFUSED[message]
    with scripted_server(_ws_after_two_frames(raw)) as server:
        r, err, took = timed_capture(main_cli, server.url("ws", "timeout=10"))
    assert r.returncode == 2, err
    assert err.startswith(f"mocapctl: error: {server.url('ws')}:4: {why}"), err
    assert took < 10  # not the 20 s of a ping's timeout that the refusing client waited out
