"""three.js's GLTFLoader in headless Chromium: a glTF file read by a real browser.

:func:`browser_world_positions` serves a folder on 127.0.0.1 (a free port)
holding the file, three.js (from :func:`tests.support.node.node_modules`) and
a page with an import map, opens the page in Chromium (``tests.support.browser``)
and runs ``gltf_three_eval.mjs`` there: the same evaluation the Node.js
reader runs, so the two can be compared with each other and with our fk.
"""

from __future__ import annotations

import contextlib
import functools
import os
import shutil
import tempfile
import threading
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

from tests.support.browser import Browser
from tests.support.node import HERE, node_modules

PAGE = """<!doctype html>
<meta charset="utf-8">
<title>GLTFLoader</title>
<script type="importmap">{"imports": {"three": "/three/build/three.module.js"}}</script>
<body>GLTFLoader</body>
"""

RUN = """(async () => {
  const THREE = await import("/three/build/three.module.js");
  const { GLTFLoader } = await import("/three/examples/jsm/loaders/GLTFLoader.js");
  const { worldPositions } = await import("/gltf_three_eval.mjs");
  const data = await (await fetch("/take")).arrayBuffer();
  return JSON.stringify(await worldPositions(THREE, GLTFLoader, data, %s));
})()"""


class _Quiet(SimpleHTTPRequestHandler):
    extensions_map = {**SimpleHTTPRequestHandler.extensions_map, ".js": "text/javascript",
                      ".mjs": "text/javascript"}

    def log_message(self, *args):  # no request log on the test's stderr
        pass


@contextlib.contextmanager
def serve(folder: Path):
    """An HTTP server for ``folder`` on 127.0.0.1 (a free port): yields its base URL."""
    server = ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Quiet, directory=str(folder)))
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=10)


def browser_world_positions(path, frames, timeout: float = 120) -> dict:
    """What ``gltf_three_eval.mjs`` gives for ``path`` at ``frames``, run by Chromium.
    Skips the test when Chromium or three.js is missing."""
    import json

    three = node_modules("three") / "three"
    with tempfile.TemporaryDirectory(prefix="mocapctl-gltf-page-") as tmp:
        root = Path(tmp)
        os.symlink(three, root / "three")
        shutil.copy(HERE / "gltf_three_eval.mjs", root / "gltf_three_eval.mjs")
        shutil.copy(path, root / "take")
        (root / "index.html").write_text(PAGE)
        with serve(root) as url, Browser(timeout=timeout) as b:
            b.goto(url + "/index.html")
            text = b.evaluate(RUN % json.dumps([int(f) for f in frames]), timeout=timeout)
            assert not b.errors, b.errors
            return json.loads(text)
