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
