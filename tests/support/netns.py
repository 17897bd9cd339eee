"""A server that listens on every address (``0.0.0.0``, ``''``), tested without reaching any network.

:func:`in_namespace` runs a probe in a network namespace of its own (``unshare -n``) whose only
interface is loopback, given two more addresses that are not loopback ones (:data:`LAN4`,
:data:`LAN6`: what a LAN address is to a server), so whatever the server binds is reachable from
nowhere but the probe. The probe (:func:`probe_view`, run as ``python -m tests.support.netns``)
starts the server, makes the requests it was given and prints what it saw as JSON. Skips where no
namespace can be made. Every wait is bounded.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

LAN4, LAN6 = "10.99.0.1", "fd99::1"
SETUP = (f"ip link set lo up && ip addr add {LAN4}/32 dev lo && "
         f"ip addr add {LAN6}/128 dev lo nodad")


def in_namespace(probe: dict, timeout: float = 120) -> dict:
    """Run :func:`probe_view` with ``probe`` in a loopback-only network namespace; what it saw."""
    import pytest

    from tests.support.cli import checkout_env
    from tests.support.paths import ROOT

    if shutil.which("unshare") is None or shutil.which("ip") is None:
        pytest.skip("unshare/ip not available: cannot make a loopback-only network namespace")
    check = subprocess.run(["unshare", "-n", "sh", "-c", SETUP], capture_output=True)
    if check.returncode != 0:
        pytest.skip(f"cannot make a network namespace: {check.stderr.decode().strip()}")
    argv = ["unshare", "-n", "sh", "-c", f'{SETUP} && exec "$0" -m tests.support.netns "$1"',
            sys.executable, json.dumps(probe)]
    r = subprocess.run(argv, capture_output=True, timeout=timeout, env=checkout_env(), cwd=ROOT)
    assert r.returncode == 0, r.stderr.decode()[-3000:]
    return json.loads(r.stdout)


def probe_view(probe: dict) -> dict:
    """``mocapctl view ARGS`` (``probe["args"]``): its URL lines, its stderr, then for each
    ``[host, origin]`` of ``probe["requests"]`` the status of ``GET /`` with that ``Host`` and of
    the ``/stream`` handshake with that Host and Origin (null: none), sent to ``probe["to"]``."""
    import http.client
    import os
    import select
    import signal
    import socket
    import time

    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    from tests.support.cli import checkout_env, mocapctl_argv

    proc = subprocess.Popen(mocapctl_argv("view", *probe["args"]), stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=checkout_env())
    out = {"urls": [], "stderr": "", "get": [], "stream": []}
    try:
        err = b""
        deadline = time.monotonic() + 60
        while b"Ctrl-C stops" not in err:  # the last line view prints once it listens
            left = deadline - time.monotonic()
            assert left > 0 and proc.poll() is None, err
            if select.select([proc.stderr], [], [], min(left, 0.5))[0]:
                err += os.read(proc.stderr.fileno(), 65536)
        lines = b""
        while select.select([proc.stdout], [], [], 0.2)[0]:
            chunk = os.read(proc.stdout.fileno(), 65536)
            if not chunk:
                break
            lines += chunk
        out["urls"] = lines.decode().split()
        port = int(out["urls"][0].rsplit(":", 1)[1].strip("/"))
        for host, origin in probe["requests"]:
            conn = http.client.HTTPConnection(probe["to"], port, timeout=10)
            conn.putrequest("GET", "/", skip_host=True)
            conn.putheader("Host", f"{host}:{port}")
            conn.endheaders()
            out["get"].append(conn.getresponse().status)
            conn.close()
            sock = socket.create_connection((probe["to"], port), timeout=10)
            try:  # the URI's host is the Host header; the socket goes to probe["to"]
                origin = origin and origin.replace("PORT", str(port))
                with connect(f"ws://{host}:{port}/stream", sock=sock, origin=origin, proxy=None,
                             open_timeout=10, max_size=None) as ws:
                    ws.recv(timeout=10)
                    out["stream"].append(101)
            except InvalidStatus as e:
                out["stream"].append(e.response.status_code)
        proc.send_signal(signal.SIGINT)
        out["stderr"] = (err + proc.communicate(timeout=30)[1]).decode()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate(timeout=10)
    return out


if __name__ == "__main__":
    print(json.dumps(probe_view(json.loads(sys.argv[1]))))
