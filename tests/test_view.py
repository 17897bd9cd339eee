"""``mocapctl view``: the server, its sources, and the page in a real headless Chromium.

The browser tests skip, saying what to install, where no Chromium is found.
``MOCAPCTL_VIEW_SCREENSHOT=docs/img/view.png pytest tests/test_view.py -k file_plays``
writes the screenshot the file test checked (the one docs/view.md shows).
"""

from __future__ import annotations

import http.client
import io
import json
import os
import re
import select
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from tests.support.browser import Browser, require_chromium
from tests.support.cli import main_cli, started
from tests.support.paths import DATA, ROOT

URL = re.compile(r"^http://127\.0\.0\.1:(\d+)/$")
FRAME = "(m => m ? +m[1] : null)(/frame (\\d+)/.exec(document.getElementById('status').textContent))"


def pixels(png: bytes) -> np.ndarray:
    import imageio.v3 as iio

    return iio.imread(io.BytesIO(png), extension=".png")[..., :3].astype(int)


def palette() -> list[np.ndarray]:
    """render's side colours as 0..255 RGB: the page must draw with the same."""
    from mocapctl.raster.scene import SIDE_RGB

    return [np.round(np.asarray(c) * 255).astype(int) for c in SIDE_RGB]


def figure_pixels(image: np.ndarray) -> dict[str, int]:
    """How many pixels are near the left and right colours (bones, or their darker dots), and
    how many differ from the background at all."""
    from formats.conventions import LEFT, RIGHT

    out = {}
    for name, side in (("left", LEFT), ("right", RIGHT)):
        c = palette()[side]
        near = [np.abs(image - shade).max(axis=2) <= 12 for shade in (c, np.round(c * 0.8))]
        out[name] = int((near[0] | near[1]).sum())
    background = image[2, 2]
    out["not background"] = int((np.abs(image - background).max(axis=2) > 12).sum())
    return out


def port_of(line: str) -> int:
    m = URL.match(line)
    assert m, f"expected the URL alone on the first stdout line, got {line!r}"
    return int(m.group(1))


def get(port: int, path: str, headers: dict | None = None) -> tuple[int, bytes]:
    """``GET path`` sent as written (no normalisation of dots or escapes)."""
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    try:
        conn.putrequest("GET", path, skip_host=bool(headers and "Host" in headers))
        for k, v in (headers or {}).items():
            conn.putheader(k, v)
        conn.endheaders()
        r = conn.getresponse()
        return r.status, r.read()
    finally:
        conn.close()


# ---------------------------------------------------------------------------------------- the server

@pytest.fixture(scope="module")
def walk_server():
    with started("mocapctl view data/walk.bvh") as run:
        yield port_of(run.line), run


@pytest.mark.xdist_group("view_server")  # one worker: they share walk_server, one view process
@pytest.mark.parametrize("path", ["/etc/passwd", "/../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd",
                                  "/%2E%2E%2F%2E%2E%2Fetc%2Fpasswd", "/..%2f..%2fetc/passwd",
                                  "//etc/passwd", "/view.js/../../etc/passwd", "/index.html",
                                  "/page/view.js", "/favicon.ico", "/stream/../etc/passwd"])
def test_every_other_path_is_404(walk_server, path):
    port, _ = walk_server
    status, body = get(port, path)
    assert status == 404, (path, status, body[:80])
    assert b"root:" not in body


@pytest.mark.xdist_group("view_server")  # one worker: they share walk_server, one view process
def test_the_page_and_its_module_are_served_from_the_package(walk_server):
    port, _ = walk_server
    status, html = get(port, "/")
    assert status == 200 and b'id="status"' in html and b'src="/view.js"' in html
    assert b"http://" not in html and b"https://" not in html  # nothing fetched from elsewhere
    status, js = get(port, "/view.js")
    page = ROOT / "mocapctl" / "view" / "page"
    assert status == 200 and js == (page / "view.js").read_bytes()
    assert b"https://" not in js


@pytest.mark.xdist_group("view_server")  # one worker: they share walk_server, one view process
def test_a_request_for_another_host_name_is_refused(walk_server):
    port, _ = walk_server  # DNS rebinding: a page of evil.example resolved to 127.0.0.1
    status, _ = get(port, "/", {"Host": f"evil.example:{port}"})
    assert status == 421


@pytest.mark.xdist_group("view_server")  # one worker: they share walk_server, one view process
def test_the_stream_refuses_another_site_s_page_and_serves_the_viewer_s(walk_server):
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    port, _ = walk_server
    with pytest.raises(InvalidStatus, match="403"):
        with connect(f"ws://127.0.0.1:{port}/stream", origin="http://evil.example", proxy=None, open_timeout=10):
            pass
    with connect(f"ws://127.0.0.1:{port}/stream", origin=f"http://127.0.0.1:{port}", proxy=None,
                 open_timeout=10, max_size=None) as ws:
        header = json.loads(ws.recv(timeout=10))
        block = ws.recv(timeout=10)
    assert header["mode"] == "file" and header["frame_count"] == 180 and header["count"] == 23
    first, n = np.frombuffer(block[:32], "<f8")[:2]
    assert (first, n) == (0, 180) and len(block) == 32 + 180 * 23 * 3 * 4


def listening_addresses(port: int) -> set[str]:
    """The local addresses listening on TCP ``port`` (Linux's /proc/net/tcp and tcp6)."""
    import ipaddress

    out = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(table):
            continue
        for row in Path(table).read_text().splitlines()[1:]:
            local, state = row.split()[1], row.split()[3]
            address, hex_port = local.split(":")
            if int(hex_port, 16) == port and state == "0A":  # 0A: LISTEN
                raw = bytes.fromhex(address)
                # the kernel prints each 32-bit word in host (little-endian) order
                raw = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
                out.add(str(ipaddress.ip_address(raw)))
    return out


@pytest.mark.xdist_group("view_server")  # one worker: they share walk_server, one view process
def test_it_listens_on_loopback_only(walk_server):
    if not os.path.exists("/proc/net/tcp"):
        pytest.skip("needs Linux's /proc/net/tcp")
    port, _ = walk_server
    assert listening_addresses(port) == {"127.0.0.1"}


def test_host_and_port_are_chosen_and_the_url_names_them():
    port = free_port()
    with started(f"mocapctl view data/walk.bvh --host 127.0.0.2 --port {port}") as run:
        assert run.line == f"http://127.0.0.2:{port}/"
        conn = http.client.HTTPConnection("127.0.0.2", port, timeout=10)
        conn.request("GET", "/")
        assert conn.getresponse().status == 200
        conn.close()
        if os.path.exists("/proc/net/tcp"):
            assert listening_addresses(port) == {"127.0.0.2"}


def test_a_port_in_use_is_one_line_and_status_1():
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        r = main_cli("view", str(DATA / "walk.bvh"), "--port", str(port))
    assert r.returncode == 1 and r.stdout == b"", r
    assert r.stderr.decode() == f"mocapctl: error: cannot listen on 127.0.0.1 port {port}: address already in use\n"


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_ctrl_c_stops_it_with_status_130_and_sigterm_with_143():
    for signum, code in ((signal.SIGINT, 130), (signal.SIGTERM, 143)):
        with started('exec "$MOCAPCTL_PYTHON" -m mocapctl view data/walk.bvh') as run:
            port = port_of(run.line)
            assert get(port, "/")[0] == 200
            assert run.interrupt(signum) == code, run.stderr
        with pytest.raises(OSError):
            get(port, "/")


def test_a_connection_that_never_speaks_does_not_hold_up_ctrl_c():
    """Chromium opens sockets before it needs them; a stop must not wait out their handshake."""
    import socket

    with started("mocapctl view data/walk.bvh") as run:
        with socket.create_connection(("127.0.0.1", port_of(run.line)), timeout=10):
            time.sleep(0.5)
            assert run.interrupt(timeout=30) == 130, run.stderr


def test_a_bad_input_is_one_line_and_status_2(tmp_path):
    bad = tmp_path / "bad.ndjson"
    bad.write_text('{"type": "header"}\n')
    r = main_cli("view", str(bad))
    assert r.returncode == 2 and r.stderr.decode().count("\n") == 1, r.stderr
    assert b"bad.ndjson" in r.stderr
    r = main_cli("view", str(tmp_path / "missing.bvh"))
    assert r.returncode != 0 and b"missing.bvh" in r.stderr and r.stdout == b""


# ---------------------------------------------------------------------------------------- sources

def test_the_header_names_each_side_and_the_bones():
    import formats
    from formats.conventions import CENTRE, LEFT, RIGHT
    from mocapctl.view.sources import FileSource

    source = FileSource(formats.open(str(DATA / "walk.bvh")))
    m = source.message
    sides = dict(zip(m["names"], m["sides"]))
    assert sides["LeftHip"] == LEFT and sides["RightHip"] == RIGHT and sides["Hips"] == CENTRE
    assert len(m["palette"]) == 3 and all(re.fullmatch("#[0-9a-f]{6}", c) for c in m["palette"])
    assert all(0 <= a < m["count"] and 0 <= b < m["count"] for a, b in m["bones"])
    assert len(m["bones"]) == m["count"] - 1  # a tree: every joint but the root hangs on a bone
    assert source.positions.shape == (180, 23, 3)


def test_a_marker_take_is_dots_and_a_hierarchy_gives_it_bones_and_sides():
    import formats
    from mocapctl.raster.errors import RenderError
    from mocapctl.view.sources import FileSource, LiveSource

    plain = FileSource(formats.open(str(DATA / "walk.aoa"))).message
    assert plain["markers"] and plain["bones"] == [] and plain["count"] == 23
    skeleton = formats.read_hierarchy(str(DATA / "walk.bvh"))
    linked = FileSource(formats.open(str(DATA / "walk.aoa")), skeleton).message
    assert len(linked["bones"]) == 22
    assert linked["names"] == plain["names"]  # the file's own (M1, M2 ...), as render colours them
    with pytest.raises(RenderError, match="marker takes"):
        FileSource(formats.open(str(DATA / "walk.bvh")), skeleton)
    header = formats.open(str(DATA / "walk.aoa")).read_header()
    short = skeleton.__class__(skeleton.joints[:5])
    with pytest.raises(RenderError, match="5 joints but the take has 23 markers"):
        LiveSource(header, iter(()), "<test>", hierarchy=short)


def _render_figure(take):
    """The figure render draws of ``take`` (a ``mocapctl.raster.takes`` Take), at its framing's scale."""
    from mocapctl.raster.job import figure_for

    return figure_for(take, take.survey.framing().scale)


def test_a_marker_take_s_page_gets_render_s_links_and_dot_size(corpus):
    import formats
    from mocapctl.raster.scene import SIDE_RGB
    from mocapctl.raster.takes import from_file
    from mocapctl.view.sources import FileSource

    path = str(corpus / "opensim_test_walking.c3d")
    m = FileSource(formats.open(path)).message
    figure = _render_figure(from_file(formats.open(path)))
    assert len(figure.bones) > 20  # render links this take's segments
    assert m["links"] == figure.bones.tolist()
    faces = len(figure.meshes.capsule_faces)  # each link in the colour render gives it
    np.testing.assert_array_equal(figure.face_rgb[:len(figure.bones) * faces:faces], SIDE_RGB[m["link_sides"]])
    assert m["radius"] == figure.joint_radius and m["bone_radius"] == figure.bone_radius
    assert m["scale"] == pytest.approx(1700, rel=0.2)  # mm: a person, not the lab
    assert m["radius"] < 0.02 * m["scale"]  # dots a fiftieth of the figure, not 25 px whatever its size


def test_a_skeleton_s_page_gets_render_s_sizes_and_no_links():
    import formats
    from mocapctl.raster.takes import from_file
    from mocapctl.view.sources import FileSource

    path = str(DATA / "walk.bvh")
    m = FileSource(formats.open(path)).message
    figure = _render_figure(from_file(formats.open(path)))
    assert m["links"] == [] and m["radius"] == figure.joint_radius and m["bone_radius"] == figure.bone_radius


@pytest.mark.parametrize("file, follow", [("walk.bvh", True), ("corpus:mocapbank_crlf_zxy.bvh", False)])
def test_the_page_follows_a_file_s_figure_where_render_s_default_camera_does(file, follow, corpus):
    import formats
    from mocapctl.raster import job
    from mocapctl.raster.takes import from_file
    from mocapctl.view.sources import FileSource

    path = str(corpus / file[7:]) if file.startswith("corpus:") else str(DATA / file)
    m = FileSource(formats.open(path)).message
    opts = job.Options(width=1280, height=720)
    _, _, followed = job._setup(from_file(formats.open(path)), opts)
    assert m["follow"] is followed is follow  # a walk is followed, a dance on the spot framed still
    assert m["follow_radius"] == pytest.approx(0.6 * m["scale"])


def test_a_live_marker_stream_s_page_gets_render_s_links_after_its_first_second():
    import formats
    from mocapctl.raster.takes import from_reader
    from mocapctl.view.sources import LiveSource

    stream = main_cli("capture", "--device", f"aoa:{DATA / 'walk.aoa'}").stdout
    live = LiveSource(*(lambda r: (r.header, r.batches(7)))(formats.stream.StreamReader(io.BytesIO(stream), "<t>")),
                      "<t>")
    assert live.message["links"] == [] and live.message["radius"] is None  # not known before the frames
    live.start()
    live._thread.join(timeout=60)
    assert live.ended == "complete" and live.figure["type"] == "figure"
    reader = formats.stream.StreamReader(io.BytesIO(stream), "<t>")
    take = from_reader(reader, head=round(reader.header.frame_rate))  # render of a stream: its first second
    figure = _render_figure(take)
    assert len(figure.bones) >= 22  # its segments (a marker at each joint: the bones and more)
    assert live.figure["links"] == figure.bones.tolist()
    assert live.figure["radius"] == figure.joint_radius and live.figure["bone_radius"] == figure.bone_radius


def test_up_turns_the_take_for_files_and_streams():
    import formats
    from mocapctl.view.sources import FileSource, LiveSource

    def height(p):  # the figure's median extent along the page's up (y)
        return float(np.median(np.nanmax(p[..., 1], axis=-1) - np.nanmin(p[..., 1], axis=-1)))

    path = str(DATA / "walk.bvh")
    upright = FileSource(formats.open(path)).positions
    lying = FileSource(formats.open(path), up="z").positions
    assert height(lying) < 0.5 * height(upright)
    stream = main_cli("fk", path).stdout
    for up, expect in ((None, height(upright[-1:])), ("z", height(lying[-1:]))):
        reader = formats.stream.StreamReader(io.BytesIO(stream), "<test>")
        live = LiveSource(reader.header, reader.batches(256), "<test>", up=up)
        live.start()
        live._thread.join(timeout=60)
        assert live.ended == "complete" and live.latest.index == 179
        assert height(live.latest.positions[None]) == pytest.approx(expect, rel=1e-3)


def test_a_live_source_keeps_only_the_latest_frame_and_counts_what_it_read():
    import formats
    from mocapctl.view.sources import LiveSource

    stream = main_cli("fk", str(DATA / "walk.bvh")).stdout
    reader = formats.stream.StreamReader(io.BytesIO(stream), "<test>")
    source = LiveSource(reader.header, reader.batches(16), "<test>", lambda: reader.end_reason)
    ends = []
    source.on_end = lambda: ends.append(source.ended)
    source.start()
    source._thread.join(timeout=60)
    assert ends == ["complete"] and source.frames_read == 180 and source.error is None
    assert source.latest.index == 179
    message = source.frame_message(source.latest)
    head = np.frombuffer(message[:32], "<f8")
    assert head[0] == 179 and head[1] == 1
    positions = np.frombuffer(message[32:], "<f4").reshape(23, 3)
    take = formats.open(str(DATA / "walk.bvh")).read()
    from hal.kinematics import forward

    assert np.allclose(positions, forward(take.skeleton, take.channels[-1:])[0], atol=1e-3)


def test_a_live_source_runs_fk_on_a_stream_of_joint_angles():
    import formats
    from mocapctl.view.sources import LiveSource

    stream = main_cli("capture", "--device", f"bvh:{DATA / 'walk.bvh'}").stdout
    reader = formats.stream.StreamReader(io.BytesIO(stream), "<test>")
    assert b'"positions"' not in stream
    source = LiveSource(reader.header, reader.batches(1000), "<test>", lambda: reader.end_reason)
    source.start()
    source._thread.join(timeout=60)
    assert source.error is None and np.isfinite(source.latest.positions).all()


# ---------------------------------------------------------------------------------------- in a browser

def test_a_file_plays_in_the_browser_with_render_s_colours():
    """mocapctl view data/walk.bvh: the page shows frames advancing, and the figure."""
    require_chromium()
    with started("mocapctl view data/walk.bvh") as run, Browser(size=(960, 540)) as browser:
        browser.goto(run.line)
        first = browser.wait_for(f"(n => n !== null && n + 1)({FRAME})", timeout=30) - 1
        later = browser.wait_for(f"(n => n !== null && n !== {first} && n + 1)({FRAME})", timeout=30) - 1
        assert later != first  # it plays
        assert browser.evaluate("document.getElementById('slider').hidden") is False
        # pause on frame 40 (the frame docs/img/walk.png shows) through the page's own controls
        browser.evaluate("document.getElementById('play').click(); const s = document.getElementById('slider');"
                         "s.value = '40'; s.dispatchEvent(new Event('input')); 1")
        browser.wait_for(f"{FRAME} === 40", timeout=10)
        browser.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        png = browser.screenshot()
        status = browser.evaluate("document.getElementById('status').textContent")
        assert not browser.errors, browser.errors
    counts = figure_pixels(pixels(png))
    assert counts["left"] > 100 and counts["right"] > 100, counts
    assert "frame 40 / 180" in status and "60 Hz" in status, status
    target = os.environ.get("MOCAPCTL_VIEW_SCREENSHOT")
    if target:
        Path(target).write_bytes(png)


@pytest.mark.slow
def test_a_live_capture_arrives_in_the_browser_with_latency_and_drops():
    """capture --realtime | fk | view -: frames arrive live; Ctrl-C stops the pipeline, view exits 130."""
    require_chromium()
    with started("mocapctl capture --device synth:walk --loop --realtime | mocapctl fk | mocapctl view -") as run, \
            Browser(size=(800, 600)) as browser:
        browser.goto(run.line)
        first = browser.wait_for(f"(n => n !== null && n + 1)({FRAME})", timeout=60) - 1
        later = browser.wait_for(f"(n => n !== null && n > {first} + 10 && n + 1)({FRAME})", timeout=30) - 1
        assert later > first + 10  # the stream's index, advancing in real time
        live = browser.wait_for("(t => /latency \\d+ ms/.test(t) && t)(document.getElementById('live').textContent)",
                                timeout=10)
        assert re.search(r"dropped \d+", live), live
        png = browser.screenshot()
        assert not browser.errors, browser.errors
        assert run.interrupt() == 130, run.stderr
    counts = figure_pixels(pixels(png))
    assert counts["left"] > 50 and counts["right"] > 50, counts


def test_a_device_uri_is_shown_live_in_real_time():
    """``view synth:walk``: the device runs here, paced by the clock, until Ctrl-C."""
    from websockets.sync.client import connect

    with started("mocapctl view synth:walk") as run:
        port = port_of(run.line)
        with connect(f"ws://127.0.0.1:{port}/stream", proxy=None, open_timeout=10, max_size=None) as ws:
            header = json.loads(ws.recv(timeout=30))
            heads = [np.frombuffer(ws.recv(timeout=30)[:32], "<f8") for _ in range(30)]
        assert header["mode"] == "live" and header["name"] == "synth:walk"
        assert sides_named(header)
        indices = [int(h[0]) for h in heads]
        assert indices == sorted(indices) and indices[-1] > indices[0]
        walls = [h[3] for h in heads]
        # 30 frames at the device's rate take about that long: paced, not dumped at once
        assert walls[-1] - walls[0] >= 0.5 * (indices[-1] - indices[0]) / header["frame_rate"]
        assert abs(walls[-1] - time.time()) < 30
        assert run.interrupt() == 130, run.stderr


def sides_named(header: dict) -> bool:
    from formats.conventions import LEFT, RIGHT

    return LEFT in header["sides"] and RIGHT in header["sides"]


@pytest.mark.slow
def test_a_page_that_does_not_read_never_stalls_the_source():
    """A client that opens the stream and never reads: the input is still read to its end
    (20000 frames, some 5.5 MB of positions, far more than the sockets' buffers hold)."""
    from websockets.sync.client import connect

    frames = 20000
    done = f"input ended (stopped, {frames} frames)".encode()
    command = f"mocapctl capture --device synth:walk --loop --frames {frames} | mocapctl fk | mocapctl view -"
    with started(command) as run:
        port = port_of(run.line)
        with connect(f"ws://127.0.0.1:{port}/stream", proxy=None, open_timeout=10, ping_interval=None):
            deadline = time.monotonic() + 120
            while done not in run.stderr and time.monotonic() < deadline and run.process.poll() is None:
                if select.select([run.process.stderr], [], [], 0.5)[0]:
                    run.stderr += os.read(run.process.stderr.fileno(), 65536)
            assert get(port, "/")[0] == 200  # and it still answers
        assert done in run.stderr, run.stderr[-500:]


@pytest.mark.parametrize("scheme", ["tcp", "ws"])
def test_a_served_stream_is_watched_live(scheme):
    """``view tcp://…`` and ``view ws://…`` (a served stream, #13's devices): the page's socket
    gets the header, then frames whose head carries the source's index (every wait bounded)."""
    import asyncio

    import websockets

    from tests.support.net import serving

    with serving("--device", "synth:walk?frames=100000", "--listen", f"{scheme}://127.0.0.1:0") as server, \
            started(f"mocapctl view {server.url}") as run:
        port = port_of(run.line)

        async def read(count):
            async with websockets.connect(f"ws://127.0.0.1:{port}/stream",
                                          origin=f"http://127.0.0.1:{port}", open_timeout=20) as ws:
                out = [await asyncio.wait_for(ws.recv(), 20)]
                while sum(isinstance(m, bytes) for m in out) < count and len(out) < count + 3:
                    out.append(await asyncio.wait_for(ws.recv(), 20))
                return out

        messages = asyncio.run(asyncio.wait_for(read(3), 60))
    header = json.loads(messages[0])
    assert header["type"] == "header" and header["mode"] == "live" and header["count"] == 23
    frames = [m for m in messages[1:] if isinstance(m, bytes)]
    # besides the frames, at most the figure's sizes, once the first second is in
    assert [json.loads(m)["type"] for m in messages[1:] if not isinstance(m, bytes)] in ([], ["figure"])
    indices = [np.frombuffer(m[:8], "<f8")[0] for m in frames]
    assert len(frames) == 3 and indices == sorted(indices)
