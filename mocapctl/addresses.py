"""Where our servers listen (``view``, ``serve``'s tcp:// and ws://) and the names they answer to.

A browser page of any site can make requests to a server on this machine, and
with DNS rebinding (``rebind.attacker.example`` resolving to 127.0.0.1 or to
this machine's LAN address) it can read the answers as its own. So the servers
answer only requests whose ``Host`` names them (:class:`Names`): the address
they were told to listen on, the loopback names when they listen there, and,
listening on more than loopback (``0.0.0.0``, ``::``, ``''``, a LAN address),
this machine's interface addresses and host name. Anything else is refused
(421), and a WebSocket opened from a page of another origin too (403): for
``view``, another than its own page's; for ``serve``, which has no page, a page
not served by this machine.
"""

from __future__ import annotations

import ipaddress
import socket
import sys
import time

LOOPBACK_NAMES = ("localhost", "127.0.0.1", "::1")
WILDCARDS = ("", "0.0.0.0", "::")  # what binds every interface ('' : both families)


def is_loopback(host: str) -> bool:
    """``host`` is this machine's loopback: ``localhost``, 127.0.0.0/8, ``::1``."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def off_loopback_warning(host: str, what: str) -> str:
    """The one line a server prints when it listens on more than loopback."""
    shown = host if host else "every address ('')"
    return (f"warning: listening on {shown}, not loopback: anyone who can reach it can {what}, "
            "and there is no authentication (trusted networks only)")


def cannot_listen(where: str, host: str, error: OSError) -> str:
    """Why a server could not listen on ``where`` (``tcp://HOST:PORT``, ``HOST port N``), in one
    line naming it: a name that does not resolve says so (socket's "[Errno -2] Name or service
    not known" names nothing); asyncio's "error while attempting to bind on address ...: why"
    is cut to its why."""
    if isinstance(error, socket.gaierror):
        from hal.registry import unresolved

        return f"cannot listen on {where}: {unresolved(host, error)}"
    why = (error.strerror or str(error)).rsplit(": ", 1)[-1]
    return f"cannot listen on {where}: {why}"


#: seconds between two of a server's lines about connections it cannot accept (a burst is one line)
ACCEPT_NOTE_EVERY = 10.0


def accept_errors(log):
    """An event loop exception handler for a server: a connection it cannot accept (EMFILE,
    ENFILE, ENOBUFS: the clients took every file descriptor the process may open) is one line
    through ``log`` at most every :data:`ACCEPT_NOTE_EVERY` seconds, not asyncio's traceback
    for each attempt (hundreds a second); asyncio waits a second and accepts again, as before.
    Anything else goes to asyncio's own handler."""
    last = [-ACCEPT_NOTE_EVERY]

    def handler(loop, context) -> None:
        error = context.get("exception")
        if isinstance(error, OSError) and "accept" in context.get("message", ""):
            now = time.monotonic()
            if now - last[0] >= ACCEPT_NOTE_EVERY:
                last[0] = now
                log(f"cannot accept a connection ({error.strerror or error}): too many clients "
                    "for the process's limit of open files; the next ones wait")
            return
        loop.default_exception_handler(context)

    return handler


def url_host(address: str) -> str:
    """An address as the host part of a URL (an IPv6 one in brackets)."""
    return f"[{address}]" if ":" in address else address


def interface_addresses() -> set[str]:
    """This machine's interface addresses, IPv4 and IPv6 (``getifaddrs``; where the C library
    has none, what the host name resolves to). IPv6 scopes are left off."""
    out = _getifaddrs()
    if out is None:
        out = set()
        try:
            for info in socket.getaddrinfo(socket.gethostname(), None, type=socket.SOCK_STREAM):
                out.add(info[4][0])
        except OSError:
            pass
    return {a.split("%", 1)[0] for a in out}


def _getifaddrs() -> set[str] | None:
    import ctypes
    import ctypes.util

    class Ifaddrs(ctypes.Structure):
        pass

    Ifaddrs._fields_ = [("next", ctypes.POINTER(Ifaddrs)), ("name", ctypes.c_char_p),
                        ("flags", ctypes.c_uint), ("addr", ctypes.c_void_p),
                        ("netmask", ctypes.c_void_p), ("ifu", ctypes.c_void_p), ("data", ctypes.c_void_p)]
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        getifaddrs, freeifaddrs = libc.getifaddrs, libc.freeifaddrs
    except (OSError, AttributeError):
        return None
    head = ctypes.POINTER(Ifaddrs)()
    if getifaddrs(ctypes.byref(head)) != 0:
        return None
    bsd = sys.platform == "darwin" or "bsd" in sys.platform  # sockaddr: a length byte, then the family
    out = set()
    try:
        node = head
        while node:
            addr = node.contents.addr
            if addr:
                raw = ctypes.string_at(addr, 24)
                family = raw[1] if bsd else int.from_bytes(raw[:2], sys.byteorder)
                if family == socket.AF_INET:
                    out.add(socket.inet_ntop(socket.AF_INET, raw[4:8]))
                elif family == socket.AF_INET6:
                    out.add(socket.inet_ntop(socket.AF_INET6, raw[8:24]))
            node = node.contents.next
    finally:
        freeifaddrs(head)
    return out


class Names:
    """The ``Host`` values a server listening on ``host`` answers to, on ``ports``."""

    def __init__(self, host: str, bound: list[tuple[str, int]]):
        names = {host, *(address for address, _ in bound)}
        if all(is_loopback(a) for a, _ in bound) and bound:
            names.update(LOOPBACK_NAMES)
        else:  # more than loopback: whatever this machine is called and its addresses
            names.update(LOOPBACK_NAMES)
            names.update(interface_addresses())
            names.add(socket.gethostname())
        names.discard("")
        ports = {port for _, port in bound}
        self.bare = {url_host(n).lower() for n in names}
        self.hosts = {f"{n}:{p}" for n in self.bare for p in ports}
        if 80 in ports:  # a browser leaves the default port out of Host
            self.hosts.update(self.bare)

    def allows(self, host_header: str) -> bool:
        return host_header.strip().lower() in self.hosts

    def local_origin(self, origin: str) -> bool:
        """A page's ``Origin`` is of this machine (any port): one of the names it answers to."""
        from urllib.parse import urlsplit

        try:
            parts = urlsplit(origin.strip().lower())
            host = url_host(parts.hostname or "")
        except ValueError:
            return False
        return parts.scheme in ("http", "https") and host in self.bare

    def same_origin(self, origin: str, host_header: str) -> bool:
        """A page's ``Origin`` is the server's own (``http://`` and the Host it was served as)."""
        return origin.strip().lower() == f"http://{host_header.strip().lower()}"
