"""VMC in and out under attack (issue 23): what a stranger's UDP packets can do to a ``vmc://``
capture, and an ``osc://`` endpoint that cannot be reached.

Each capture is a real ``mocapctl capture`` on 127.0.0.1, fed by ``tests.support.performer``
(python-osc's builder for good frames, hand-made bytes for bad ones); its output must pass
through the stream reader (``mocapctl info``), and its stderr hold nothing but capture's one
line about what it refused.
"""

from __future__ import annotations

import math
import random
import struct
import time

import orjson
import pytest

from tests.support import performer
from tests.support.cli import main_cli, one_line, run_mocapctl
from tests.support.net import free_udp_port
from tests.support.paths import DATA

FRAMES = 40


def _capture(tmp_path, datagrams, frames: int = FRAMES, stats: bool = False):
    """``capture --device vmc://127.0.0.1:PORT --frames FRAMES -o out.ndjson`` while ``datagrams``
    are sent: the finished process and the records written."""
    port = free_udp_port()
    out = tmp_path / "out.ndjson"
    with performer.sending(port, datagrams):
        r = run_mocapctl("capture", "--device", f"vmc://127.0.0.1:{port}?timeout=30&rate=100",
                         "--frames", str(frames), "-o", str(out), *(["--stats"] if stats else []),
                         timeout=90)
    records = [orjson.loads(line) for line in out.read_bytes().splitlines()] if out.exists() else []
    return r, records


def _readable(path) -> dict:
    """``mocapctl info --json`` of a capture's output: the stream reader took all of it."""
    r = run_mocapctl("info", "--json", str(path))
    assert r.returncode == 0, r.stderr.decode()
    return orjson.loads(r.stdout)


def _good(start: int = 0, count: int = 400):
    return [performer.frame(n) for n in range(start, start + count)]


def _interleaved(bad, every: int = 3, count: int = 400):
    """Good frames with a bad datagram after every ``every``-th (``bad(k)``: the k-th)."""
    out, k = [], 0
    for n in range(count):
        out.append(performer.frame(n))
        if n % every == every - 1:
            out.append(bad(k, n))
            k += 1
    return out


# ------------------------------------------------------------------ item 6: the sender's time

def test_a_time_that_is_nan_infinite_or_goes_back_is_refused_and_the_stream_stays_readable(tmp_path):
    bad_times = [math.nan, math.inf, -math.inf, None]  # None: a second before the frame before

    def bad(k, n):
        t = bad_times[k % len(bad_times)]
        return performer.frame(n, t=(n / performer.RATE - 1.0) if t is None else t)

    r, records = _capture(tmp_path, _interleaved(bad))
    assert r.returncode == 0, r.stderr.decode()
    frames, end = records[1:-1], records[-1]
    assert len(frames) == FRAMES and end["reason"] == "stopped"
    times = [f["time"] for f in frames]
    assert all(isinstance(t, float) and math.isfinite(t) for t in times)
    assert times == sorted(times)
    info = _readable(tmp_path / "out.ndjson")
    assert info["frames"] == FRAMES
    # refused, counted in the end record's "dropped" and said in capture's one line
    assert end["dropped"] >= FRAMES // 3 - 4
    line = one_line(r)
    assert "malformed packet" in line and "with a time before the previous frame's" in line, line
    assert f"({end['dropped']} in the end record's \"dropped\")" in line


def test_a_sender_whose_time_starts_again_ends_the_capture_stopped_saying_why(tmp_path):
    # frames timed 10 s on, then the sender restarts at 0: a second of frames behind the last
    # one written ends the capture, which is complete and readable up to there
    datagrams = [performer.frame(n, t=10.0 + n / performer.RATE) for n in range(15)] + _good(0, 300)
    r, records = _capture(tmp_path, datagrams, frames=200)
    assert r.returncode == 0, r.stderr.decode()
    end = records[-1]
    assert end["reason"] == "stopped" and "the sender's time went back" in end["detail"], end
    assert 1 <= end["frames"] <= 15 and end["dropped"] >= 20  # a second's worth (100 at 100 Hz)
    assert _readable(tmp_path / "out.ndjson")["frames"] == end["frames"]


# ------------------------------------------------------------------ item 11: one packet kills a capture

BAD_PACKETS = {
    "a bone with string arguments": lambda n: performer.frame(
        n, Spine=("Spine", "x", "y", "z", "a", "b", "c", "d")),
    "a time that is a string": lambda n: performer.frame(n, t="abc"),
    "a root with too few arguments": lambda n: performer.bundle(
        *performer.bone_messages(n), performer.message(performer.ROOT, "root", 1.0),
        performer.message(performer.TIME, n / performer.RATE)),
    "a bone named by a number": lambda n: performer.frame(
        n, Chest=(7, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 1.0)),
    "bundles nested 2,000 deep": lambda n: performer.nested(2000, performer.frame(n)),
    # python-osc parses OSC arrays without recursion, but the list they make could not even be
    # shown in the refusal (RecursionError in its repr): one packet ended the capture
    "a bone whose argument is arrays nested 30,000 deep": lambda n: performer.raw_message(
        performer.BONE, "[" * 30000 + "]" * 30000),
}


@pytest.mark.parametrize("name", list(BAD_PACKETS))
def test_a_malformed_packet_is_dropped_and_counted_and_the_capture_goes_on(tmp_path, name):
    r, records = _capture(tmp_path, _interleaved(lambda k, n: BAD_PACKETS[name](n)))
    assert r.returncode == 0, r.stderr.decode()
    end = records[-1]
    assert end["frames"] == FRAMES and end["dropped"] >= FRAMES // 3 - 4
    assert _readable(tmp_path / "out.ndjson")["frames"] == FRAMES
    line = one_line(r)
    assert "refused" in line and "malformed packet" in line, line


def test_a_packet_whose_address_holds_control_characters_is_refused_with_them_escaped(tmp_path):
    # the refusal names the packet's address: a stranger's escape sequences (a terminal's colour,
    # bell, title) are shown escaped, never written to the terminal as they came
    evil = performer.raw_message("/\x1b[31mred\x1b]0;title\x07", "Q")
    r, records = _capture(tmp_path, _interleaved(lambda k, n: evil))
    assert r.returncode == 0, r.stderr.decode()
    assert records[-1]["frames"] == FRAMES and records[-1]["dropped"] >= 1
    line = one_line(r)
    assert "malformed packet" in line and "\\x1b[31mred" in line, line
    assert all(c.isprintable() for c in line), line


def _mutated(rng: random.Random, data: bytes) -> bytes:
    out = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        at = rng.randrange(len(out))
        kind = rng.choice(["flip", "cut", "insert", "tag"])
        if kind == "flip":
            out[at] = rng.randrange(256)
        elif kind == "cut":
            del out[at:at + rng.randint(1, 30)]
        elif kind == "insert":
            out[at:at] = rng.randbytes(rng.randint(1, 6))
        else:  # a type tag python-osc does not know, which it logs
            i = out.find(b",", at) if out.find(b",", at) >= 0 else out.find(b",")
            if i >= 0 and i + 1 < len(out):
                out[i + 1] = ord(rng.choice("xyzqQ?"))
        if not out:
            out = bytearray(b"/")
    return bytes(out)


def test_a_few_hundred_random_and_mutated_packets_leave_one_line_on_stderr_and_a_readable_stream(tmp_path):
    rng = random.Random(23)
    zero = ("Neck", 0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0)  # a zero quaternion
    nan = ("Head", math.nan, 0.1, 0.0, 0.0, 0.0, 0.0, 1.0)  # a NaN offset

    def bones_only(n):  # mutations of bones, never of a frame's time (a time far ahead is valid)
        return performer.bundle(*performer.bone_messages(n))

    def bad(k, n):
        kind = k % 5
        if kind == 0:
            return rng.randbytes(rng.randint(0, 200))
        if kind == 1:
            return b"#bundle\0" + rng.randbytes(rng.randint(0, 100))
        if kind == 2:
            return performer.frame(n, Neck=zero) if k % 2 else performer.frame(n, Head=nan)
        return _mutated(rng, bones_only(n))

    datagrams = _interleaved(bad, every=1, count=600)  # 600 bad ones among 600 frames
    # the first frame names the bones: a good one first, then the storm
    r, records = _capture(tmp_path, [performer.frame(0), performer.frame(1), *datagrams[4:]],
                          frames=200)
    assert r.returncode == 0, r.stderr.decode()
    line = one_line(r)  # no python-osc "WARNING:root:", no numpy RuntimeWarning
    assert line.startswith("capture: vmc://127.0.0.1:") and "malformed packet" in line, line
    end = records[-1]
    assert end["frames"] == 200 and end["dropped"] >= 100
    info = _readable(tmp_path / "out.ndjson")
    assert info["frames"] == 200 and info["joints"] == len(performer.BONES)


def test_a_first_frame_with_a_nan_offset_or_a_zero_quaternion_does_not_name_the_bones(tmp_path):
    # the first frame a device keeps names the skeleton: a malformed one is refused like any
    # other, and the skeleton comes from the next good frame, with finite offsets
    first = [performer.frame(0, Head=("Head", math.nan, 0.1, 0.0, 0.0, 0.0, 0.0, 1.0)),
             performer.frame(1, Neck=("Neck", 0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0))]
    r, records = _capture(tmp_path, first + _good(2, 300), frames=10)
    assert r.returncode == 0, r.stderr.decode()
    header = records[0]
    assert [j["name"] for j in header["skeleton"]["joints"]] == list(performer.BONES)
    assert all(math.isfinite(v) for j in header["skeleton"]["joints"] for v in j["offset"])
    assert "2 malformed packets" in one_line(r)


# ------------------------------------------------------------------ item 7: VMC out to nowhere

WALK = str(DATA / "walk.bvh")


@pytest.mark.parametrize("host, why", [("nonexistent.invalid", "the name 'nonexistent.invalid' does not resolve"),
                                       ("255.255.255.255", "cannot send there (Permission denied)")],
                         ids=["no-such-name", "broadcast"])
def test_an_osc_endpoint_that_cannot_be_reached_is_exit_1_with_one_line_before_any_frame(host, why):
    started = time.monotonic()
    r = run_mocapctl("serve", WALK, "--from-units", "in", "--listen", f"osc://{host}:39539?profile=vmc",
                     timeout=60)
    assert r.returncode == 1, r.stderr.decode()
    line = one_line(r)
    assert f"osc://{host}:39539: " in line and why in line, line
    assert time.monotonic() - started < 30  # at start: not after the take's 3 s of sending to nowhere


def test_a_send_error_on_the_first_packet_ends_serve_with_exit_1_naming_the_endpoint(monkeypatch):
    # an endpoint that passed the check at start but refuses the first packet (here: the check
    # skipped, and the broadcast address): the session ends at once, exit 1, one line
    import socket

    monkeypatch.setattr("mocapctl.serve.vmc._reachable",
                        lambda host, port, where: (socket.AF_INET, ("255.255.255.255", port)))
    started = time.monotonic()
    r = main_cli("serve", "--device", "synth:walk?frames=6000&rate=60", "--listen",
                 "osc://127.0.0.1:39541?profile=vmc")
    assert r.returncode == 1, r.stderr.decode()
    line = one_line(r)
    assert "osc://127.0.0.1:39541: cannot send there (Permission denied)" in line, line
    assert time.monotonic() - started < 30  # at the first packet: the take lasts 100 s


def test_a_send_error_after_packets_went_out_is_counted_not_fatal():
    import asyncio
    import errno

    import formats
    from mocapctl.serve.vmc import VmcSender

    class Flaky:  # sends 3 packets, then an unreachable network (a cable pulled)
        sent = 0

        def sendto(self, packet, address):
            Flaky.sent += 1
            if Flaky.sent > 3:
                raise OSError(errno.ENETUNREACH, "Network is unreachable")

        def close(self):
            pass

    take = formats.open(WALK).read()
    sender = VmcSender(take.header(), "127.0.0.1", 9, from_units="in")
    sender.sock.close()
    sender.sock = Flaky()
    failed, lines = [], []
    sender.fail, sender.report = failed.append, lines.append

    async def run():
        for i in range(4):  # the queue's length (QUEUE): none dropped
            sender.put({"time": i / 60, "channels": take.channels[i]})
        sender.finish()
        await sender.run()

    asyncio.run(run())
    assert failed == [] and sender.frames == 4 and sender.packets == 3
    assert lines == [f"vmc to 127.0.0.1:9: 4 frames in 3 bundles, 0 dropped, {sender.errors} not sent"]
    assert sender.errors == 4 * len(sender.encode({"time": 0.0, "channels": take.channels[0]})) - 3


def test_a_vmc_device_on_a_name_that_does_not_resolve_says_so_in_one_line():
    r = run_mocapctl("capture", "--device", "vmc://nonexistent.invalid:39539", "--frames", "1", timeout=60)
    assert r.returncode == 1
    # (the resolver's why in brackets: "Name or service not known", or without DNS a "Temporary
    # failure in name resolution")
    assert one_line(r).startswith("mocapctl: error: vmc://nonexistent.invalid:39539: "
                                  "the name 'nonexistent.invalid' does not resolve (")


def test_bundles_are_unpacked_as_python_osc_unpacks_them_up_to_8_deep_and_refused_deeper():
    from pythonosc.osc_packet import OscPacket

    from hal.vmc import MAX_DEPTH, decode_packet

    for depth in range(MAX_DEPTH):  # frame() is a bundle: MAX_DEPTH bundles in all at most
        data = performer.nested(depth, performer.frame(3))
        theirs = [(m.message.address, m.message.params) for m in OscPacket(data).messages]
        assert decode_packet(data) == (True, theirs)
    with pytest.raises(ValueError, match="nested more than 8 deep"):
        decode_packet(performer.nested(MAX_DEPTH, performer.frame(3)))


def test_a_frame_whose_transform_overflows_is_refused_and_the_next_frame_is_whole(tmp_path):
    # finite doubles (OSC's "d") whose composition is not: Root at 1e308 and Hips at 1e308
    def huge(n):
        big = performer.raw_message(performer.ROOT, "sdddffff", performer.padded(b"root") + struct.pack(
            ">dddffff", 1e308, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0))
        hips = performer.raw_message(performer.BONE, "sdddffff", performer.padded(b"Hips") + struct.pack(
            ">dddffff", 1e308, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0))
        return performer.bundle(hips, *performer.bone_messages(n)[1:], big,
                                performer.message(performer.TIME, n / performer.RATE + 0.001))

    r, records = _capture(tmp_path, _interleaved(lambda k, n: huge(n)))
    assert r.returncode == 0, r.stderr.decode()
    assert "a transform too large to compute" in one_line(r)
    frames = records[1:-1]
    assert len(frames) == FRAMES
    assert all(v is not None and abs(v) < 10 for f in frames for v in f["channels"][:3])
    assert _readable(tmp_path / "out.ndjson")["frames"] == FRAMES
