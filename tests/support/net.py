"""``mocapctl serve`` in a test: a real process on loopback, its bound addresses, bounded waits.

Every wait here has a deadline; a server a test started is killed when the
``with`` block ends, whatever happened.
"""

from __future__ import annotations

import contextlib
import os
import select
import socket
import subprocess
import time
from typing import Iterator

from tests.support.cli import checkout_env, mocapctl_argv

START_TIMEOUT = 60.0  # seconds for a server to print its addresses (imports on a loaded machine)


class Server:
    """A running ``mocapctl serve ... --print-address``: ``urls`` as it printed them."""

    def __init__(self, proc: subprocess.Popen, urls: list[str]):
        self.proc = proc
        self.urls = urls
        self._stderr = b""  # what wait_for_client has read of stderr

    @property
    def url(self) -> str:
        return self.urls[0]

    def address(self, n: int = 0) -> tuple[str, int]:
        rest = self.urls[n].split("://", 1)[1].split("?", 1)[0]
        host, _, port = rest.rpartition(":")
        return host, int(port)

    def wait_for_client(self, count: int = 1, timeout: float = 60.0) -> None:
        """Until the server has said on stderr that ``count`` clients joined."""
        self._stderr = read_until(self.proc.stderr.fileno(), self._stderr,
                                  lambda data: data.count(b" joined") >= count, timeout,
                                  lambda data: f"{data.count(b' joined')} of {count} clients joined")

    def log_until(self, text: bytes, timeout: float = 60.0) -> bytes:
        """The server's stderr so far, read until it holds ``text`` (bounded by ``timeout``)."""
        self._stderr = read_until(self.proc.stderr.fileno(), self._stderr, lambda data: text in data,
                                  timeout, lambda data: f"no {text!r} in the log")
        return self._stderr

    def wait(self, timeout: float = 60.0) -> tuple[int, str]:
        """Exit status and stderr once the server has ended (killed after ``timeout``)."""
        try:
            _, err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            _, err = self.proc.communicate(timeout=10)
        return self.proc.returncode, (self._stderr + err).decode(errors="replace")


@contextlib.contextmanager
def serving(*args: str, endpoints: int = 1) -> Iterator[Server]:
    """Start ``mocapctl serve ARGS --print-address``; yield it once its ``endpoints`` addresses
    are printed. The process is killed on the way out if it is still running."""
    proc = subprocess.Popen(mocapctl_argv("serve", *args, "--print-address"), stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=checkout_env())
    try:
        urls = _read_lines(proc, endpoints, START_TIMEOUT)
        yield Server(proc, urls)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate(timeout=10)


def _read_lines(proc: subprocess.Popen, count: int, timeout: float) -> list[str]:
    try:
        return [line.decode() for line in read_lines(proc.stdout, count, timeout)]
    except TimeoutError as e:
        err = proc.stderr.read() if proc.poll() is not None else b""
        raise AssertionError(f"serve: {e}; stderr: {err[-2000:]!r}") from None


def read_lines(stream, count: int, timeout: float) -> list[bytes]:
    """``count`` lines (without their newline) from a process's pipe, within ``timeout`` seconds;
    TimeoutError (with what did arrive) if they do not come, or the pipe ends first."""
    data = read_until(stream.fileno(), b"", lambda data: data.count(NEWLINE) >= count, timeout,
                      lambda data: f"{data.count(NEWLINE)} of {count} lines")
    return data.split(NEWLINE)[:count]


NEWLINE = b"\n"


def read_until(fd: int, data: bytes, enough, timeout: float, progress) -> bytes:
    """``data`` and what ``fd`` gives after it until ``enough(data)``, within ``timeout`` seconds;
    TimeoutError saying ``progress(data)`` and what did arrive if it does not come, or the pipe
    ends first. The one bounded read of a child's pipe here."""
    deadline = time.monotonic() + timeout
    while not enough(data):
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError(f"{progress(data)} in {timeout:g} s: {data[-500:]!r}")
        if select.select([fd], [], [], min(left, 0.5))[0]:
            chunk = os.read(fd, 65536)
            if not chunk:
                raise TimeoutError(f"the pipe ended after {progress(data)}: {data[-500:]!r}")
            data += chunk
    return data


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that was free a moment ago (for an osc:// receiver)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LineClient:
    """A raw TCP client of a served stream: lines with a deadline, and a small receive buffer
    (so a client that stops reading fills up quickly)."""

    def __init__(self, host: str, port: int, rcvbuf: int | None = None, timeout: float = 30.0):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        if rcvbuf is not None:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        self.sock.settimeout(timeout)
        self.sock.connect((host, port))
        self.buf = b""

    def readline(self, timeout: float = 30.0) -> bytes:
        deadline = time.monotonic() + timeout
        while b"\n" not in self.buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no whole line in time")
            self.sock.settimeout(left)
            chunk = self.sock.recv(65536)
            if not chunk:
                line, self.buf = self.buf, b""
                return line
            self.buf += chunk
        line, _, self.buf = self.buf.partition(b"\n")
        return line + b"\n"

    def records(self, limit: int = 1_000_000, timeout: float = 60.0) -> list[dict]:
        """Records until the end record (included) or EOF, at most ``limit``, within ``timeout``."""
        import orjson

        out = []
        deadline = time.monotonic() + timeout
        while len(out) < limit:
            line = self.readline(max(0.001, deadline - time.monotonic()))
            if not line:
                break
            out.append(orjson.loads(line))
            if out[-1].get("type") == "end":
                break
        return out

    def close(self) -> None:
        self.sock.close()


def wait_udp_bound(port: int, timeout: float = 30.0) -> None:
    """Until something binds UDP ``port`` on 127.0.0.1 (Linux's /proc/net/udp says so), so that a
    test sender's first datagram reaches a receiver that is still opening; AssertionError at
    ``timeout``. Polls every 20 ms."""
    want = f"0100007F:{port:04X}"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with open("/proc/net/udp") as f:
            if any(line.split()[1] == want for line in f.read().splitlines()[1:]):
                return
        time.sleep(0.02)
    raise AssertionError(f"nothing bound udp 127.0.0.1:{port} within {timeout:g} s")


def oscdump_serve(*serve_args: str, port: int = 39600) -> list[str]:
    """The lines liblo's ``oscdump`` prints while ``mocapctl serve SERVE_ARGS`` sends to
    ``osc://127.0.0.1:PORT?profile=vmc``. oscdump binds every interface, so both run in a network
    namespace of their own whose only interface is loopback: nothing leaves 127.0.0.1. Skips the
    test where oscdump (Debian's liblo-tools) or a network namespace is not to be had."""
    import shlex
    import shutil
    import tempfile

    import pytest

    if shutil.which("oscdump") is None:
        pytest.skip("oscdump not installed (Debian package liblo-tools; .ci/run installs it)")
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        pytest.skip("unshare/ip not available: cannot keep oscdump on a loopback-only network")
    probe = subprocess.run(["unshare", "-n", "true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"cannot make a network namespace for oscdump: {probe.stderr.decode().strip()}")
    serve = " ".join(shlex.quote(a) for a in mocapctl_argv(
        "serve", *serve_args, "--listen", f"osc://127.0.0.1:{port}?profile=vmc"))
    script = (f"ip link set lo up && {{ oscdump -L {port} > dump.txt & }} && sleep 1 && "
              f"{serve} > /dev/null && sleep 0.5 && kill %1")
    with tempfile.TemporaryDirectory() as tmp:
        r = subprocess.run(["unshare", "-n", "bash", "-c", script], cwd=tmp, capture_output=True,
                           timeout=120, env=checkout_env())
        assert r.returncode == 0, r.stderr.decode()[-2000:]
        with open(f"{tmp}/dump.txt") as f:
            return f.read().splitlines()


def open_file_limit(n: int):
    """A ``preexec_fn`` for a child that may open at most ``n`` files (RLIMIT_NOFILE): a few
    dozen clients then take every descriptor a server has."""
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_NOFILE, (n, n))

    return limit


def flood_connections(port: int, count: int, hold: float) -> int:
    """Open ``count`` TCP connections to 127.0.0.1:``port`` at once (each connect bounded to 2 s),
    hold them ``hold`` seconds without a byte, close them; how many connected."""
    socks = []
    try:
        for _ in range(count):
            try:
                socks.append(socket.create_connection(("127.0.0.1", port), timeout=2))
            except OSError:
                pass
        time.sleep(hold)
        return len(socks)
    finally:
        for s in socks:
            s.close()


def past_select_limit(count: int = 1100):
    """A ``preexec_fn`` for a child that starts with descriptors 3..``count`` open (/dev/null),
    so that every socket it opens is numbered past 1024, beyond what ``select`` can watch (as
    in a server with a thousand clients); run it with ``close_fds=False``. None where the
    limit of open files cannot be raised that far."""
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    need = count + 256
    if hard != resource.RLIM_INFINITY and hard < need:
        return None

    def crowd() -> None:
        if soft != resource.RLIM_INFINITY and soft < need:
            resource.setrlimit(resource.RLIMIT_NOFILE, (need, hard))
        null = os.open(os.devnull, os.O_RDONLY)
        os.set_inheritable(null, True)
        for fd in range(3, count + 1):
            if fd != null:
                os.dup2(null, fd, inheritable=True)

    return crowd
