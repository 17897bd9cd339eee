"""tests/support/browser.py: a real headless Chromium over the DevTools protocol.

Skipped, saying what to install, where no Chromium is installed.
"""

from __future__ import annotations

import http.server
import io
import os
import threading

import numpy as np
import pytest

from tests.support.browser import Browser, BrowserError, find_chromium

PAGE = b"""<!doctype html>
<html><head><title>probe</title>
<style>body { margin: 0; background: #ffffff; }</style></head>
<body><canvas id="c" width="800" height="600"></canvas><p id="ticks">0</p>
<script>
  const g = document.getElementById("c").getContext("2d");
  g.fillStyle = "#ff0000"; g.fillRect(100, 100, 200, 100);
  let n = 0;
  setInterval(() => { document.getElementById("ticks").textContent = String(++n); }, 20);
  fetch("/data").then(r => r.text()).then(t => { window.fetched = t; });
</script></body></html>"""


@pytest.fixture(scope="module")
def site():
    """A page on 127.0.0.1 that draws a red box, counts ticks, and fetches /data."""

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            body, kind = (PAGE, "text/html") if self.path == "/" else (b"served", "text/plain")
            self.send_response(200)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/"
    server.shutdown()
    server.server_close()
    thread.join(timeout=5)


@pytest.fixture(scope="module")
def browser():
    with Browser(size=(800, 600)) as b:
        yield b


def png_pixels(png: bytes) -> np.ndarray:
    import imageio.v3 as iio

    return iio.imread(io.BytesIO(png), extension=".png")


@pytest.mark.xdist_group("browser")  # one worker: they share one Chromium (browser)
def test_a_live_page_runs_in_real_time_and_answers_javascript(browser, site):
    browser.goto(site)
    assert browser.evaluate("document.title") == "probe"
    first = int(browser.evaluate("document.getElementById('ticks').textContent"))
    later = int(browser.wait_for(f"(t => t > {first + 5} && t)(+document.getElementById('ticks').textContent)",
                                 timeout=10))
    assert later > first + 5  # the timers ran between two reads: no virtual time
    assert browser.wait_for("window.fetched", timeout=10) == "served"


@pytest.mark.xdist_group("browser")  # one worker: they share one Chromium (browser)
def test_evaluate_awaits_promises_and_raises_the_page_s_exceptions(browser, site):
    browser.goto(site)
    assert browser.evaluate("new Promise(r => setTimeout(() => r(6 * 7), 50))") == 42
    assert browser.evaluate("({a: [1, 2]})") == {"a": [1, 2]}
    with pytest.raises(BrowserError, match="nope"):
        browser.evaluate("(() => { throw new Error('nope'); })()")


@pytest.mark.xdist_group("browser")  # one worker: they share one Chromium (browser)
def test_a_wait_is_bounded(browser, site):
    browser.goto(site)
    with pytest.raises(BrowserError, match="after 0.3 s"):
        browser.wait_for("false", timeout=0.3)


@pytest.mark.xdist_group("browser")  # one worker: they share one Chromium (browser)
def test_the_screenshot_shows_what_the_page_drew(browser, site):
    browser.goto(site)
    pixels = png_pixels(browser.screenshot())
    assert pixels.shape[:2] == (600, 800)
    assert tuple(pixels[150, 200, :3]) == (255, 0, 0)      # inside the red box
    assert tuple(pixels[400, 600, :3]) == (255, 255, 255)  # the white page beside it


@pytest.mark.xdist_group("browser")  # one worker: they share one Chromium (browser)
def test_the_page_s_uncaught_errors_and_console_are_kept(browser, site):
    browser.goto(site)
    browser.evaluate("console.log('hello', 3); setTimeout(() => { throw new Error('late'); }, 0); 1")
    browser.wait_for("new Promise(r => setTimeout(() => r(true), 100))")
    assert any("hello 3" in line for line in browser.console)
    assert any("late" in e for e in browser.errors)


def test_a_missing_browser_is_an_error_naming_it(tmp_path):
    with pytest.raises((BrowserError, OSError)):
        with Browser(str(tmp_path / "no-such-chromium"), timeout=5):
            pass


def test_closing_stops_the_browser_and_removes_its_profile():
    if find_chromium() is None:
        pytest.skip("no Chromium found (apt-get install -y chromium)")
    b = Browser(timeout=30)
    with b:
        process, profile = b._process, b._profile.name
        assert b.evaluate("1 + 1") == 2
    assert process.poll() is not None
    assert not os.path.exists(profile)
