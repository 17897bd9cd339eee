"""mocapctl serve and the tcp:// / ws:// devices: loopback only, every wait bounded.

Servers are real processes (tests.support.net.serving), bound to 127.0.0.1
port 0; what they printed with --print-address is where the clients go.
"""

from __future__ import annotations

import signal
import subprocess
import threading
import time

import numpy as np
import orjson
import pytest

import formats
import hal
from hal.errors import DeviceError
from hal.registry import parse_uri, split_host_port
from mocapctl.serve import ServeError, parse_endpoint
from tests.support.cli import checkout_env, main_cli, mocapctl_argv, run_mocapctl
from tests.support.net import LineClient, read_lines, serving
from tests.support.paths import DATA

WALK = str(DATA / "walk.bvh")


# ------------------------------------------------------------------ addresses

def test_a_network_uri_names_host_and_port():
    assert parse_uri("tcp://127.0.0.1:7000?reconnect=true") == ("tcp", "127.0.0.1:7000", {"reconnect": "true"})
    assert split_host_port("127.0.0.1:7000") == ("127.0.0.1", 7000)
    assert split_host_port("//[::1]:0") == ("::1", 0)
    assert split_host_port("localhost", default_port=39539) == ("localhost", 39539)
    for bad in ("127.0.0.1", ":7000", "127.0.0.1:http", "127.0.0.1:70000"):
        with pytest.raises(DeviceError):
            split_host_port(bad)


def test_listen_endpoints_are_checked():
    ep = parse_endpoint("osc://127.0.0.1:39540?profile=vmc")
    assert (ep.scheme, ep.host, ep.port, ep.options) == ("osc", "127.0.0.1", 39540, {"profile": "vmc"})
    assert parse_endpoint("tcp://127.0.0.1:0").url(41234) == "tcp://127.0.0.1:41234"
    assert parse_endpoint("osc://127.0.0.1").port == 39539
    for bad in ("udp://127.0.0.1:1", "tcp://127.0.0.1", "osc://127.0.0.1:0", "osc://127.0.0.1:1?profile=tuio",
                "ws://127.0.0.1:0?x=1"):
        with pytest.raises(ServeError):
            parse_endpoint(bad)


def test_devices_lists_the_network_drivers():
    r = main_cli("devices")
    assert r.returncode == 0
    out = r.stdout.decode()
    for scheme in ("tcp", "ws", "vmc"):
        assert f"\n{scheme}  (builtin)" in "\n" + out


def test_nobody_listening_is_a_runtime_failure_naming_the_address():
    import socket

    with socket.socket() as s:  # a port that was free a moment ago
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    r = main_cli("capture", "--device", f"tcp://127.0.0.1:{port}?timeout=2")
    assert r.returncode == 1
    assert f"tcp://127.0.0.1:{port}: cannot connect" in r.stderr.decode()


# ------------------------------------------------------------------ round trips

def _capture(device: str, out, *extra: str, timeout: float = 120):
    return run_mocapctl("capture", "--device", device, "-o", str(out), *extra, timeout=timeout)


@pytest.mark.parametrize("scheme", ["tcp", "ws"])
def test_a_bvh_comes_back_bit_for_bit(tmp_path, scheme):
    with serving(WALK, "--backpressure", "block", "--listen", f"{scheme}://127.0.0.1:0") as server:
        assert server.url.startswith(f"{scheme}://127.0.0.1:")
        r = _capture(server.url, tmp_path / "got.ndjson")
        assert r.returncode == 0, r.stderr
        code, err = server.wait()
    assert code == 0, err
    want = formats.open(WALK).read()
    got = formats.open(str(tmp_path / "got.ndjson")).read()
    assert got.skeleton == want.skeleton
    assert got.channels.shape == want.channels.shape == (180, want.skeleton.channel_count)
    assert np.array_equal(got.channels, want.channels)  # every float64 bit
    records = [orjson.loads(line) for line in (tmp_path / "got.ndjson").read_bytes().splitlines()]
    assert [r["source_index"] for r in records[1:-1]] == list(range(180))
    assert records[-1] == {"type": "end", "frames": 180, "reason": "complete", "dropped": 0}
    # and it converts back to the same BVH, as any stream does
    r = main_cli("convert", str(tmp_path / "got.ndjson"), str(tmp_path / "got.bvh"))
    assert r.returncode == 0, r.stderr
    assert np.array_equal(formats.open(str(tmp_path / "got.bvh")).read().channels, want.channels)


@pytest.mark.parametrize("scheme", ["tcp", "ws"])
def test_a_c3d_comes_back_bit_for_bit(tmp_path, corpus, scheme):
    path = str(corpus / "opensim_test_walking.c3d")
    with serving(path, "--backpressure", "block", "--listen", f"{scheme}://127.0.0.1:0") as server:
        r = _capture(server.url, tmp_path / "got.ndjson")
        assert r.returncode == 0, r.stderr
        assert server.wait()[0] == 0
    want = formats.open(path).read()
    got = formats.open(str(tmp_path / "got.ndjson")).read()
    assert got.names == want.names and got.units == want.units
    assert np.isnan(want.positions).any()  # the take has markers not seen: they come back NaN
    assert np.array_equal(got.positions, want.positions, equal_nan=True)


def test_a_late_joiner_gets_the_header_then_frames_from_where_the_source_is():
    with serving("--device", "synth:walk?rate=200&frames=100000", "--listen", "tcp://127.0.0.1:0") as server:
        time.sleep(1.0)  # the source has been playing for a while
        client = LineClient(*server.address())
        records = client.records(limit=21, timeout=60)
        client.close()
    header, frames = records[0], records[1:]
    assert header["type"] == "header" and header["source"] == "synth:walk?rate=200&frames=100000"
    assert [f["index"] for f in frames] == list(range(20))  # this client's count, gapless
    assert frames[0]["source_index"] > 0 and frames[0]["time"] == frames[0]["source_index"] / 200
    assert all(isinstance(f["t_wall"], float) for f in frames)


# ------------------------------------------------------------------ two clients, one stalled

def test_a_stalled_client_does_not_slow_the_other_and_both_get_the_same_frames():
    with serving("--device", "synth:walk?rate=200&frames=600", "--listen", "tcp://127.0.0.1:0",
                 "--queue", "64", "--client-timeout", "60") as server:
        stalled = LineClient(*server.address(), rcvbuf=4096)
        assert orjson.loads(stalled.readline())["type"] == "header"  # then it reads nothing
        reader = LineClient(*server.address())
        got: dict = {}
        thread = threading.Thread(target=lambda: got.setdefault("r", reader.records(timeout=60)))
        thread.start()
        thread.join(90)
        assert not thread.is_alive()
        # the reader had its whole stream while the other one read nothing at all
        fast = got["r"]
        assert fast[-1]["type"] == "end" and fast[-1]["dropped"] == 0
        slow = stalled.records(timeout=60)  # now the stalled one reads what it was left
        stalled.close()
        reader.close()
        code, err = server.wait()
    assert code == 0, err
    assert slow[-1]["type"] == "end" and slow[-1]["dropped"] > 0
    assert slow[-1]["frames"] + slow[-1]["dropped"] <= 600
    fast_frames = {f["time"]: f for f in fast[1:-1]}
    # every frame the stalled client got, the reader got too (the source itself may skip a
    # frame under load, to stay on its clock: then neither gets it)
    joined = fast[1]["source_index"]  # the reader connected second: compare from its first frame
    assert {f["source_index"] for f in slow[1:-1] if f["source_index"] >= joined} <= \
        {f["source_index"] for f in fast[1:-1]}
    common = [f for f in slow[1:-1] if f["time"] in fast_frames]
    assert len(common) >= 8
    for f in common:
        assert f["channels"] == fast_frames[f["time"]]["channels"]
        assert f["source_index"] == fast_frames[f["time"]]["source_index"]


# ------------------------------------------------------------------ the server goes away

def test_killing_the_server_truncates_the_clients_stream():
    with serving("--device", "synth:walk?rate=100&frames=100000", "--listen", "tcp://127.0.0.1:0") as server:
        capture = subprocess.Popen(mocapctl_argv("capture", "--device", server.url),
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=checkout_env())
        try:
            read_lines(capture.stdout, 21, 60)  # the header and 20 frames have come through
            server.proc.send_signal(signal.SIGKILL)
            out, err = capture.communicate(timeout=60)
        finally:
            if capture.poll() is None:
                capture.kill()
    assert capture.returncode == 1
    err = err.decode()
    assert server.url in err and "stream truncated after" in err and "without an end record" in err
    frames = int(err.split("stream truncated after ")[1].split()[0])
    assert frames >= 20
    assert b'"type":"end"' not in out  # the truncation is passed on, as in a pipe


def test_with_reconnect_the_client_resumes_from_a_new_server_on_the_same_port():
    source = "synth:walk?rate=100&frames=100000"
    with serving("--device", source, "--listen", "tcp://127.0.0.1:0") as first:
        host, port = first.address()
        capture = subprocess.Popen(mocapctl_argv("capture", "--device", f"tcp://{host}:{port}?reconnect=true",
                                                 "--frames", "150"),
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=checkout_env())
        try:
            before = read_lines(capture.stdout, 21, 60)  # the header and 20 frames from the first server
            first.proc.send_signal(signal.SIGKILL)
            first.proc.wait(10)
            with serving("--device", source, "--listen", f"tcp://{host}:{port}") as second:
                rest, err = capture.communicate(timeout=90)
                second.wait_for_client(1, timeout=10)  # the capture did come back, to this server
        finally:
            if capture.poll() is None:
                capture.kill()
    assert capture.returncode == 0, err
    records = [orjson.loads(line) for line in before + rest.splitlines() if line]
    assert records[-1]["type"] == "end" and records[-1]["frames"] == 150
    assert [r["index"] for r in records[1:-1]] == list(range(150))


def test_a_changed_header_after_a_reconnect_ends_the_stream():
    with serving("--device", "synth:walk?rate=100&frames=100000", "--listen", "tcp://127.0.0.1:0") as first:
        host, port = first.address()
        capture = subprocess.Popen(mocapctl_argv("capture", "--device", f"tcp://{host}:{port}?reconnect=true"),
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=checkout_env())
        try:
            read_lines(capture.stdout, 2, 60)  # the header and a frame from the first server
            first.proc.send_signal(signal.SIGKILL)
            first.proc.wait(10)
            with serving("--device", "synth:walk?rate=50&frames=100000", "--listen", f"tcp://{host}:{port}"):
                out, err = capture.communicate(timeout=90)
        finally:
            if capture.poll() is None:
                capture.kill()
    assert capture.returncode == 0, err
    end = orjson.loads(out.splitlines()[-1])
    assert end["reason"] == "stopped" and end["detail"] == "the header changed after a reconnect"


def test_hal_open_of_a_served_stream_keeps_the_source_time():
    with serving("--device", "synth:walk?rate=200&frames=100000", "--listen", "tcp://127.0.0.1:0") as server:
        time.sleep(0.5)
        with hal.open(server.url, limit=10) as dev:
            assert dev.caps().kind == "mechanical" and dev.caps().frame_rate == 200
            assert dev.skeleton.names[0] == "Hips"
            frames = list(dev.frames())
    assert len(frames) == 10
    assert frames[0].time > 0 and frames[0].source_index > 0
    assert all(f.latency is not None and f.latency >= -0.5 for f in frames)  # same clock, loopback


def test_capture_stats_of_a_live_device_report_latency_and_jitter():
    with serving("--device", "synth:walk?rate=100&frames=100000", "--listen", "tcp://127.0.0.1:0") as server:
        r = run_mocapctl("capture", "--device", server.url, "--frames", "50", "--stats",
                         timeout=120)
    assert r.returncode == 0, r.stderr
    line = r.stderr.decode().strip().splitlines()[-1]
    assert line.startswith("capture: 50 frames, 0 dropped")
    assert "latency (receive - send): p50 " in line and "jitter " in line


def test_stats_of_a_live_device_from_known_times():
    from hal.device import Frame
    from hal.pump import record
    from mocapctl.capture import CaptureStats

    class Live:
        realtime_capable = False
        frames_dropped = 0
        pacer = None

    stats = CaptureStats(Live())
    # transit times 10, 12, 11, 11 ms: jitter = mean(|2|, |1|, |0|) = 1 ms; latency from t_wall
    for i, (transit, latency) in enumerate([(0.010, 0.001), (0.012, 0.003), (0.011, 0.002), (0.011, 0.002)]):
        t = i / 100
        stats.add(record(Frame(i, t, wall=1000.0 + t + transit, latency=latency)))
    d = stats.as_dict()
    assert abs(d["jitter"] - 0.001) < 1e-9
    assert abs(d["latency_max"] - 0.003) < 1e-9 and 0.002 <= d["latency_p50"] <= 0.00201


def test_a_client_that_stalls_past_the_timeout_gets_an_end_record_and_is_dropped():
    with serving("--device", "synth:walk?rate=200&frames=100000", "--listen", "tcp://127.0.0.1:0",
                 "--client-timeout", "1", "--queue", "4") as server:
        stalled = LineClient(*server.address(), rcvbuf=4096)
        assert orjson.loads(stalled.readline())["type"] == "header"
        time.sleep(4.0)  # reads nothing for longer than --client-timeout
        records = stalled.records(timeout=60)
        stalled.close()
        assert server.proc.poll() is None  # the server goes on for the others
    end = records[-1]
    assert end["type"] == "end" and end["reason"] == "stopped" and end["detail"] == "client-timeout"
    assert end["dropped"] > 0 and end["frames"] == len(records) - 1


def test_block_mode_serves_a_stream_file_whole(tmp_path):
    stream = tmp_path / "walk.ndjson"
    assert main_cli("capture", "--device", f"bvh:{WALK}", "-o", str(stream)).returncode == 0
    with serving(str(stream), "--backpressure", "block", "--queue", "2", "--listen", "tcp://127.0.0.1:0") as server:
        client = LineClient(*server.address())
        records = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and (not records or records[-1]["type"] != "end"):
            records += client.records(limit=1, timeout=30)
            time.sleep(0.002)  # a slow reader: block mode waits for it
        client.close()
        assert server.wait()[0] == 0
    want = [orjson.loads(line) for line in stream.read_bytes().splitlines()]
    assert [r["channels"] for r in records[1:-1]] == [r["channels"] for r in want[1:-1]]
    assert records[-1]["dropped"] == 0 and records[-1]["frames"] == 180


def test_ctrl_c_ends_every_clients_stream_with_an_end_record_and_exits_130():
    with serving("--device", "synth:walk?rate=100&frames=100000", "--listen", "tcp://127.0.0.1:0") as server:
        client = LineClient(*server.address())
        assert orjson.loads(client.readline())["type"] == "header"
        server.wait_for_client()
        server.proc.send_signal(signal.SIGINT)
        records = client.records(timeout=60)
        client.close()
        code, err = server.wait()
    assert code == 130, err
    assert records[-1]["type"] == "end" and records[-1]["reason"] == "interrupted"
    assert records[-1]["frames"] == len(records) - 1


def test_a_capture_the_server_gave_up_on_says_how_many_frames_it_lost_and_counts_them_all():
    """A slow reader under ``latest``: the server drops frames for it, then gives up on it
    (client-timeout). The capture says so on stderr in one line, and its end record's
    ``dropped`` is the server's count (the frames dropped after the last one sent leave no
    gap in source_index), not 0."""
    import re
    import tempfile

    with serving("--device", "synth:walk?rate=200&frames=100000", "--listen", "tcp://127.0.0.1:0",
                 "--client-timeout", "1", "--queue", "4") as server:
        err = tempfile.TemporaryFile()
        capture = subprocess.Popen(mocapctl_argv("capture", "--device", server.url), stdout=subprocess.PIPE,
                                   stderr=err, env=checkout_env())
        try:
            server.wait_for_client()
            time.sleep(4.0)  # the capture's stdout is not read: it stops reading its socket
            out, _ = capture.communicate(timeout=60)
        finally:
            if capture.poll() is None:
                capture.kill()
                capture.wait()
        log = server.log_until(b" dropped,")  # the server's summary of the client it gave up on
    served = int(re.search(rb"frames sent, (\d+) dropped", log).group(1))
    end = orjson.loads(out.splitlines()[-1])
    err.seek(0)
    lines = err.read().decode().splitlines()
    assert capture.returncode == 0, lines
    assert end["detail"] == "client-timeout" and served > 0
    assert end["dropped"] == served
    assert len(lines) == 1 and f"dropped {served} frames" in lines[0] and server.url in lines[0], lines
