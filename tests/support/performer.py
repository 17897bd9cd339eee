"""A VMC sender in a test: frames as python-osc builds them, hand-made bad packets, and a thread
that sends them to 127.0.0.1, bounded in count and time.

``frame(n)`` is frame n of a small performer (five bones, 100 frames a second of its own
clock); ``message`` and ``bundle`` make the datagrams a test wants to break (a string where a
number goes, bundles nested deep), and ``raw_message`` one whose type tags say what it likes.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time

from tests.support.net import wait_udp_bound

BONE = "/VMC/Ext/Bone/Pos"
ROOT = "/VMC/Ext/Root/Pos"
TIME = "/VMC/Ext/T"
OK = "/VMC/Ext/OK"
BONES = ("Hips", "Spine", "Chest", "Neck", "Head")
RATE = 100.0


def message(address: str, *args) -> bytes:
    """One OSC message, built by python-osc (str, int and float arguments as s, i and f)."""
    from pythonosc.osc_message_builder import OscMessageBuilder

    builder = OscMessageBuilder(address)
    for a in args:
        builder.add_arg(a, "s" if isinstance(a, str) else "i" if isinstance(a, int) else "f")
    return builder.build().dgram


def padded(text: bytes) -> bytes:
    """An OSC string's bytes: NUL-terminated, padded to a multiple of 4."""
    return text + b"\0" * (4 - len(text) % 4)


def raw_message(address: str, tags: str, payload: bytes = b"") -> bytes:
    """An OSC message with these type tags and argument bytes, whatever they are."""
    return padded(address.encode()) + padded(("," + tags).encode()) + payload


def bundle(*elements: bytes) -> bytes:
    """An OSC bundle ("immediately") of these messages or bundles."""
    out = [b"#bundle\0", (1).to_bytes(8, "big")]
    for e in elements:
        out += [len(e).to_bytes(4, "big"), e]
    return b"".join(out)


def nested(depth: int, inner: bytes) -> bytes:
    """``inner`` in ``depth`` bundles, one inside the other."""
    for _ in range(depth):
        inner = bundle(inner)
    return inner


def bone_messages(n: int, **override) -> list[bytes]:
    """Frame n's Bone/Pos messages; ``override``: a bone's argument list instead of its own."""
    turn = 0.01 * n
    out = []
    for k, name in enumerate(BONES):
        args = override.get(name, (name, 0.0, 0.1 if k else 0.9, 0.0,
                                   0.0, math.sin(turn / 2), 0.0, math.cos(turn / 2)))
        out.append(message(BONE, *args))
    return out


def frame(n: int, t: float | None = None, **override) -> bytes:
    """Frame n as one bundle: bones, Root, T (``t``, else n / RATE) and OK."""
    return bundle(*bone_messages(n, **override), message(ROOT, "root", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0),
                  message(TIME, n / RATE if t is None else t), message(OK, 1))


@contextlib.contextmanager
def sending(port: int, datagrams, seconds: float = 60.0):
    """Send ``datagrams`` (an iterable of bytes, each sent 1 / RATE s after the one before) to
    127.0.0.1:port from a thread, from the moment something binds the port, until the iterable
    ends, ``seconds`` pass or the block ends."""
    import socket

    stop = threading.Event()

    def run():
        wait_udp_bound(port)
        deadline = time.monotonic() + seconds
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            for d in datagrams:
                if stop.is_set() or time.monotonic() > deadline:
                    return
                sock.sendto(d, ("127.0.0.1", port))
                time.sleep(1.0 / RATE)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join(seconds + 35.0)
