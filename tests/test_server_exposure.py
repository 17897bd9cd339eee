"""The servers of ``serve`` and ``view`` under attack (issue 23): what a client sends costs the
server a bounded amount, and a viewer off loopback still answers only to its own names.

Servers bind 127.0.0.1 (or, for the wildcard addresses, run in a network namespace whose only
interfaces are loopback and a dummy one); every wait is bounded.
"""

from __future__ import annotations

import os
import threading
import time

import pytest

from tests.support.net import serving


def rss_mib(pid: int) -> float:
    """A process's resident set, MiB (Linux's /proc/PID/status)."""
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise AssertionError(f"no VmRSS for {pid}")


# ------------------------------------------------------------------ serve: ws:// clients that send

CLIENTS = 4
MESSAGES = 20  # of 1 MB each, per client


def send_megabytes(port: int, errors: list) -> None:
    """A ws:// client that sends MESSAGES messages of 1 MB (what a client of serve never needs to)."""
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    try:
        with connect(f"ws://127.0.0.1:{port}/", proxy=None, open_timeout=10, close_timeout=2) as ws:
            for _ in range(MESSAGES):
                ws.send(b"x" * 1_000_000)
            ws.recv(timeout=10)
    except (ConnectionClosed, TimeoutError):
        pass  # the server may close on a client that sends too much: that is its right
    except Exception as e:  # noqa: BLE001 - reported by the test
        errors.append(e)


def test_ws_clients_that_send_megabytes_cost_the_server_a_bounded_amount_of_memory():
    """serve's ws:// clients are bounded as view's are (~1 MB each): what a client sends is
    read and discarded, a message over 64 KiB closes it. Before: ~17 MB per client, kept."""
    if not os.path.exists("/proc/self/status"):
        pytest.skip("needs Linux's /proc/PID/status")
    from websockets.sync.client import connect

    with serving("--device", "synth:walk?rate=60&frames=100000", "--listen", "ws://127.0.0.1:0") as server:
        _, port = server.address()
        with connect(f"ws://127.0.0.1:{port}/", proxy=None, open_timeout=10) as first:
            first.recv(timeout=10)  # the server has served a client: its imports are done
            time.sleep(0.5)
            before = rss_mib(server.proc.pid)
            errors: list = []
            senders = [threading.Thread(target=send_megabytes, args=(port, errors), daemon=True)
                       for _ in range(CLIENTS)]
            for t in senders:
                t.start()
            for t in senders:
                t.join(30)
            time.sleep(0.5)
            grown = rss_mib(server.proc.pid) - before
            first.recv(timeout=10)  # and the first client is still served
        assert not errors, errors
        assert not any(t.is_alive() for t in senders)
    # view's bound is ~1.3 MB a client; 3 MiB each is a generous margin (before: 17 MB each)
    assert grown < 3 * CLIENTS, f"serve grew {grown:.1f} MiB for {CLIENTS} clients"


# ------------------------------------------------------------------ view off loopback

def view_off_loopback(host: str, to: str = "127.0.0.1") -> dict:
    from tests.support.netns import LAN4, LAN6, in_namespace
    from tests.support.paths import DATA

    requests = [["rebind.attacker.example", None], [LAN4, None], [f"[{LAN6}]", None],
                ["127.0.0.1", None], ["localhost", None], [LAN4, "http://rebind.attacker.example"],
                [LAN4, f"http://{LAN4}:PORT"]]
    return in_namespace({"args": [str(DATA / "walk.bvh"), "--host", host], "to": to,
                         "requests": requests})


def test_a_viewer_on_every_interface_answers_only_to_the_machines_own_names_and_warns():
    """view --host 0.0.0.0: before, the DNS-rebinding guard was off (any Host got 200, /stream
    101) and nothing warned. Now one warning line, one URL, and only the machine's addresses."""
    seen = view_off_loopback("0.0.0.0")
    port = seen["urls"][0].rsplit(":", 1)[1].strip("/")
    assert seen["urls"] == [f"http://0.0.0.0:{port}/"]
    warnings = [line for line in seen["stderr"].splitlines() if "warning" in line]
    assert warnings == ["mocapctl view: warning: listening on 0.0.0.0, not loopback: anyone who can "
                        "reach it can watch, and there is no authentication (trusted networks only)"]
    # a rebinding name is refused; the machine's addresses (a LAN one, loopback) are served
    assert seen["get"][:5] == [421, 200, 200, 200, 200]
    assert seen["stream"][:5] == [421, 101, 101, 101, 101]
    # a page of another site opening the stream (its Host the LAN address) is refused, the
    # viewer's own page is not
    assert seen["stream"][5:] == [403, 101]



def test_a_viewer_on_every_address_prints_a_url_per_socket_all_on_one_port():
    """view --host '': before, it listened on 0.0.0.0 and on [::] on a second port it never
    printed. Now a URL per socket, one port, and the IPv6 socket (asked here over ::1) is
    guarded as the IPv4 one."""
    seen = view_off_loopback("", to="::1")
    port = seen["urls"][0].rsplit(":", 1)[1].strip("/")
    assert sorted(seen["urls"]) == [f"http://0.0.0.0:{port}/", f"http://[::]:{port}/"]
    assert sum("warning: listening on every address" in line for line in seen["stderr"].splitlines()) == 1
    assert seen["get"] == [421, 200, 200, 200, 200, 200, 200]
    assert seen["stream"] == [421, 101, 101, 101, 101, 403, 101]


# ------------------------------------------------------------------ serve's ws://: the same guard

def ws_handshake(port: int, host: str, origin: str | None = None) -> int:
    """The status of a ``ws://`` handshake sent to 127.0.0.1:``port`` naming ``host`` (101: open)."""
    import socket

    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    sock = socket.create_connection(("127.0.0.1", port), timeout=10)
    try:
        with connect(f"ws://{host}:{port}/", sock=sock, origin=origin, proxy=None, open_timeout=10) as ws:
            ws.recv(timeout=10)
            return 101
    except InvalidStatus as e:
        return e.response.status_code


def test_serve_ws_refuses_a_rebinding_name_and_pages_of_other_sites():
    """Before, serve's ws:// had no guard at all: any web page open in a browser on the machine
    could read the live stream (WebSockets are not bound by the same-origin policy). Now a page
    must be this machine's, and name the server as it is named."""
    with serving("--device", "synth:walk?rate=60&frames=100000", "--listen", "ws://127.0.0.1:0") as server:
        _, port = server.address()
        # programs send no Origin (the ws:// device): served, under any name of the machine
        assert ws_handshake(port, "127.0.0.1") == 101
        assert ws_handshake(port, "studio-pc.example") == 101
        assert ws_handshake(port, "localhost", "http://localhost:8080") == 101  # a page of this machine
        # a page of another site, directly or rebound to 127.0.0.1, or sandboxed ("null")
        assert ws_handshake(port, "127.0.0.1", "https://attacker.example") == 403
        assert ws_handshake(port, "rebind.attacker.example", "http://rebind.attacker.example") == 403
        assert ws_handshake(port, "127.0.0.1", "null") == 403
        # a local page's origin, but the request names another server
        assert ws_handshake(port, "rebind.attacker.example", "http://localhost:8080") == 421


def test_the_names_a_server_answers_to_are_its_own_in_any_case_and_with_its_port():
    from mocapctl.addresses import Names

    names = Names("127.0.0.1", [("127.0.0.1", 8000)])
    assert names.allows("LocalHost:8000") and names.allows("[::1]:8000") and names.allows("127.0.0.1:8000")
    assert not names.allows("localhost:8001") and not names.allows("localhost") and not names.allows("")
    assert not names.allows("rebind.attacker.example:8000")
    assert Names("127.0.0.1", [("127.0.0.1", 80)]).allows("localhost")  # a browser leaves :80 out
    assert names.local_origin("http://localhost:3000") and not names.local_origin("http://evil.example")
    assert not names.local_origin("null") and not names.local_origin("file://")


def test_open_sends_the_browser_to_loopback_for_a_wildcard_socket():
    from mocapctl.view import browser_url

    assert browser_url("http://0.0.0.0:8000/") == "http://127.0.0.1:8000/"
    assert browser_url("http://[::]:8000/") == "http://[::1]:8000/"
    assert browser_url("http://10.0.0.5:8000/") == "http://10.0.0.5:8000/"


# ------------------------------------------------------------------ more clients than open files

FILE_LIMIT = 64  # the server's RLIMIT_NOFILE: FLOOD connections take every descriptor
FLOOD = 100


def _flooded(argv: list[str], first_line, served) -> tuple[str, bool]:
    """Run ``argv`` limited to FILE_LIMIT open files, open FLOOD connections to the port
    ``first_line(line)`` finds in its first stdout line, close them, then ask ``served(port)``
    whether a new client is served; its stderr after SIGINT (bounded), and that answer."""
    import signal
    import subprocess

    from tests.support.cli import checkout_env
    from tests.support.net import flood_connections, open_file_limit, read_lines

    proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=checkout_env(),
                            preexec_fn=open_file_limit(FILE_LIMIT))
    try:
        port = first_line(read_lines(proc.stdout, 1, 60)[0].decode())
        assert flood_connections(port, FLOOD, hold=1.5) > FILE_LIMIT // 2
        ok = served(port)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate(timeout=10)
    return err.decode(errors="replace"), ok


def _accept_lines(err: str) -> list[str]:
    return [line for line in err.splitlines() if "cannot accept a connection" in line]


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="RLIMIT_NOFILE as on Linux")
def test_more_clients_than_serve_may_open_files_cost_one_line_not_a_traceback_each():
    """Before: asyncio's 'socket.accept() out of system resource' and a traceback for every
    attempt (1,665 lines for 100 connections to a server of 64 files). Now one line, and the
    next client is served once the others have gone."""
    from tests.support.cli import mocapctl_argv
    from tests.support.net import LineClient

    def served(port: int) -> bool:
        client = LineClient("127.0.0.1", port, timeout=10)
        try:
            return b'"type":"header"' in client.readline(timeout=10)
        finally:
            client.close()

    err, ok = _flooded(mocapctl_argv("serve", "--device", "synth:walk?rate=30&loop=true",
                                     "--listen", "tcp://127.0.0.1:0", "--print-address"),
                       lambda line: int(line.rsplit(":", 1)[1]), served)
    assert "Traceback" not in err and "out of system resource" not in err, err[-2000:]
    assert len(_accept_lines(err)) == 1, err[-2000:]
    assert _accept_lines(err)[0].startswith("serve: cannot accept a connection (Too many open files)")
    assert ok


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="RLIMIT_NOFILE as on Linux")
def test_more_clients_than_view_may_open_files_cost_one_line_not_a_traceback_each():
    import urllib.request

    from tests.support.cli import mocapctl_argv
    from tests.support.paths import DATA

    def served(port: int) -> bool:
        opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
        with opener.open(f"http://127.0.0.1:{port}/", timeout=10) as r:
            return r.status == 200

    err, ok = _flooded(mocapctl_argv("view", str(DATA / "walk.bvh")),
                       lambda line: int(line.rsplit(":", 1)[1].strip("/")), served)
    assert "Traceback" not in err and "out of system resource" not in err, err[-2000:]
    assert len(_accept_lines(err)) == 1, err[-2000:]
    assert _accept_lines(err)[0].startswith("mocapctl view: cannot accept a connection")
    assert ok
