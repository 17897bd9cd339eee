"""A real headless Chromium, driven over the DevTools protocol (CDP), for tests of pages.

::

    with Browser() as b:                       # skips the test when no Chromium is installed
        b.goto("http://127.0.0.1:8765/")
        b.wait_for("document.getElementById('status').textContent.includes('frame')")
        text = b.evaluate("document.title")
        png = b.screenshot()                   # PNG bytes of the viewport

Chromium runs headless with a fresh profile in a temporary folder and its
debugging endpoint on 127.0.0.1 only (``--remote-debugging-port=0``: Chromium
picks a free port and writes it to ``DevToolsActivePort`` in the profile).
One WebSocket to the browser carries everything: a page target is created and
attached in flat mode, and every command goes to its session. Every wait is
bounded (``timeout`` seconds, per call); a page's uncaught exceptions and
console lines are kept (``errors``, ``console``) for the assertion messages.

A live page keeps receiving data here (unlike ``--dump-dom`` with virtual
time): the browser runs in real time and the test reads the page while it runs.
"""

from __future__ import annotations

import base64
import contextlib
import itertools
import json
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

#: where Debian's packages put the browser (``chromium``; ``chromium-headless-shell``)
CANDIDATES = ("/usr/bin/chromium", "/usr/bin/chromium-headless-shell",
              "/usr/lib/chromium/chromium", "/usr/lib/chromium/chromium-headless-shell",
              "chromium", "chromium-headless-shell", "chromium-browser", "google-chrome")
INSTALL_HINT = "install Debian's chromium (apt-get install -y chromium) or chromium-headless-shell"
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-extensions", "--mute-audio", "--hide-scrollbars")


class BrowserError(RuntimeError):
    """Chromium did not start, a command failed, or a wait ran out of time."""


def find_chromium() -> str | None:
    """$MOCAPCTL_CHROMIUM, else the first installed candidate; None when there is none."""
    env = os.environ.get("MOCAPCTL_CHROMIUM")
    if env:
        return env
    for name in CANDIDATES:
        path = shutil.which(name) if "/" not in name else (name if os.access(name, os.X_OK) else None)
        if path:
            return path
    return None


def require_chromium() -> str:
    """The browser's path; the calling test is skipped, saying what to install, when absent."""
    path = find_chromium()
    if path is None:
        import pytest

        pytest.skip(f"no Chromium found ({INSTALL_HINT})")
    return path


class Browser:
    """Headless Chromium with one page, as a context manager (see the module doc).

    ``executable``: the browser (default :func:`require_chromium`, which skips
    the test when there is none). ``size``: the viewport in CSS pixels.
    ``extra_flags``: more command-line switches (``--use-angle=swiftshader``
    for WebGL). ``timeout``: the default bound of every wait, in seconds.
    """

    def __init__(self, executable: str | None = None, *, size: tuple[int, int] = (800, 600),
                 extra_flags: tuple[str, ...] = (), timeout: float = 30.0):
        self.executable = executable or require_chromium()
        self.size = size
        self.extra_flags = tuple(extra_flags)
        self.timeout = timeout
        self.errors: list[str] = []    # uncaught exceptions of the page
        self.console: list[str] = []   # console.* lines of the page: "level: text"
        self._process: subprocess.Popen | None = None
        self._profile: tempfile.TemporaryDirectory | None = None
        self._ws = None
        self._session: str | None = None
        self._ids = itertools.count(1)
        self._events: list[dict] = []
        self._stack = contextlib.ExitStack()  # the connection

    # -- life cycle -----------------------------------------------------------------

    def __enter__(self) -> "Browser":
        try:
            self.launch()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def launch(self) -> None:
        from websockets.sync.client import connect

        self._profile = tempfile.TemporaryDirectory(prefix="mocapctl-chromium-")
        profile = Path(self._profile.name)
        width, height = self.size
        argv = [self.executable, *FLAGS, *self.extra_flags, f"--user-data-dir={profile}",
                "--remote-debugging-address=127.0.0.1", "--remote-debugging-port=0",
                f"--window-size={width},{height}", "about:blank"]
        self._log = open(profile.parent / (profile.name + ".log"), "w+b")
        self._process = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=self._log,
                                         stderr=subprocess.STDOUT, start_new_session=True)
        url = self._endpoint(profile / "DevToolsActivePort")
        self._ws = self._stack.enter_context(connect(url, proxy=None, max_size=None, open_timeout=self.timeout,
                                                     ping_interval=None, compression=None))
        target = self.send("Target.createTarget", url="about:blank", session=False)["targetId"]
        self._session = self.send("Target.attachToTarget", targetId=target, flatten=True,
                                  session=False)["sessionId"]
        for domain in ("Page", "Runtime"):
            self.send(f"{domain}.enable")
        self.send("Emulation.setDeviceMetricsOverride", width=width, height=height,
                  deviceScaleFactor=1, mobile=False)

    def _endpoint(self, port_file: Path) -> str:
        """The browser's WebSocket URL, from the port file Chromium writes once it listens."""
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            if self._process.poll() is not None:
                raise BrowserError(f"{self.executable} exited with status {self._process.returncode}: "
                                   f"{self._tail()}")
            try:
                port, path = port_file.read_text().split("\n")[:2]
                if port and path:
                    return f"ws://127.0.0.1:{int(port)}{path}"
            except (OSError, ValueError):
                pass
            time.sleep(0.05)
        raise BrowserError(f"{self.executable} did not open its debugging port within "
                           f"{self.timeout:g} s: {self._tail()}")

    def _tail(self) -> str:
        try:
            self._log.flush()
            self._log.seek(0)
            return self._log.read().decode(errors="replace").strip()[-800:] or "(no output)"
        except (OSError, ValueError):
            return "(no output)"

    def close(self) -> None:
        """Close the connection, stop the browser (its whole process group) and remove the profile."""
        if self._ws is not None:
            try:
                self.send("Browser.close", session=False, timeout=5)
            except Exception:  # noqa: BLE001 - it may be gone already; terminate below
                pass
            try:
                self._stack.close()
            except Exception:  # noqa: BLE001 - a connection the browser already dropped
                pass
            self._ws = None
        if self._process is not None:
            try:
                self._process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(self._process.pid, 9)
                except (ProcessLookupError, PermissionError):
                    pass
                self._process.wait(timeout=5)
            self._process = None
        if getattr(self, "_log", None) is not None:
            self._log.close()
            Path(self._log.name).unlink(missing_ok=True)
            self._log = None
        if self._profile is not None:
            self._profile.cleanup()
            self._profile = None

    # -- the protocol ---------------------------------------------------------------

    def send(self, method: str, *, session: bool = True, timeout: float | None = None, **params) -> dict:
        """One CDP command (to the page's session, or the browser's with ``session=False``): its result."""
        if self._ws is None:
            raise BrowserError("the browser is not running")
        message = {"id": next(self._ids), "method": method, "params": params}
        if session and self._session:
            message["sessionId"] = self._session
        self._ws.send(json.dumps(message))
        reply = self._receive(lambda m: m.get("id") == message["id"], timeout, method)
        if "error" in reply:
            raise BrowserError(f"{method}: {reply['error'].get('message')} {reply['error'].get('data', '')}".strip())
        return reply.get("result", {})

    def _receive(self, wanted, timeout: float | None, what: str) -> dict:
        """The first message ``wanted`` accepts, reading (and recording events) until then."""
        for i, event in enumerate(self._events):
            if wanted(event):
                return self._events.pop(i)
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise BrowserError(f"no answer to {what} within {self.timeout if timeout is None else timeout:g} s")
            try:
                message = json.loads(self._ws.recv(timeout=left))
            except TimeoutError:
                continue
            if "method" in message:
                self._note(message)
            if wanted(message):
                return message
            if "method" in message:
                self._events.append(message)
                del self._events[:-1000]  # bounded: only the latest events are kept

    def _note(self, event: dict) -> None:
        params = event.get("params", {})
        if event["method"] == "Runtime.exceptionThrown":
            details = params.get("exceptionDetails", {})
            exception = details.get("exception", {})
            self.errors.append(exception.get("description") or details.get("text", "exception"))
        elif event["method"] == "Runtime.consoleAPICalled":
            text = " ".join(str(a.get("value", a.get("description", ""))) for a in params.get("args", []))
            self.console.append(f"{params.get('type')}: {text}")

    # -- what tests use -------------------------------------------------------------

    def goto(self, url: str, timeout: float | None = None) -> None:
        """Load ``url`` and wait for its load event."""
        self._events = [e for e in self._events if e.get("method") != "Page.loadEventFired"]
        result = self.send("Page.navigate", url=url, timeout=timeout)
        if result.get("errorText"):
            raise BrowserError(f"{url}: {result['errorText']}")
        self._receive(lambda m: m.get("method") == "Page.loadEventFired", timeout, f"the load of {url}")

    def evaluate(self, expression: str, await_promise: bool = True, timeout: float | None = None):
        """The value of a JavaScript expression in the page (a promise awaited); its exception raises."""
        result = self.send("Runtime.evaluate", expression=expression, awaitPromise=await_promise,
                           returnByValue=True, timeout=timeout)
        if "exceptionDetails" in result:
            details = result["exceptionDetails"]
            text = details.get("exception", {}).get("description") or details.get("text")
            raise BrowserError(f"{expression[:80]}: {text}")
        return result.get("result", {}).get("value")

    def wait_for(self, expression: str, timeout: float | None = None, interval: float = 0.1):
        """Evaluate ``expression`` until it is truthy, and return that value (bounded by ``timeout``)."""
        limit = self.timeout if timeout is None else timeout
        deadline = time.monotonic() + limit
        value = None
        while time.monotonic() < deadline:
            value = self.evaluate(expression, timeout=limit)
            if value:
                return value
            time.sleep(interval)
        raise BrowserError(f"{expression[:80]} still {value!r} after {limit:g} s "
                           f"(page errors: {self.errors[-3:]}; console: {self.console[-3:]})")

    def screenshot(self) -> bytes:
        """The viewport as PNG bytes."""
        data = self.send("Page.captureScreenshot", format="png")["data"]
        return base64.b64decode(data)
