"""Node.js and the npm packages some tests run with it (the glTF validator, three.js).

They are not Python packages, so ``pip install -e '.[test]'`` cannot bring them:
``.ci/run`` installs them with npm into ``$HOME/.cache/mocapctl-ci`` (outside the
checkout); ``$MOCAPCTL_NODE_MODULES`` names another ``node_modules`` folder. A test
that needs one asks :func:`node_modules` and is skipped, saying what is missing,
where it is absent.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
#: what .ci/run installs (keep the two in step)
PACKAGES = {"gltf-validator": "2.0.0-dev.3.10", "three": "0.170.0"}
INSTALL = ('npm install --prefix "$HOME/.cache/mocapctl-ci" '
           + " ".join(f"{k}@{v}" for k, v in PACKAGES.items()))


def node_modules(*packages: str) -> Path:
    """The ``node_modules`` folder holding ``packages``; skips the test when Node.js or one
    of them is missing."""
    if shutil.which("node") is None:
        pytest.skip("Node.js (node) is not on PATH")
    folder = Path(os.environ.get("MOCAPCTL_NODE_MODULES")
                  or Path.home() / ".cache" / "mocapctl-ci" / "node_modules")
    missing = [p for p in packages if not (folder / p / "package.json").is_file()]
    if missing:
        pytest.skip(f"npm package(s) {', '.join(missing)} not in {folder} (install: {INSTALL}, "
                    "or set MOCAPCTL_NODE_MODULES)")
    return folder


def run_node(script: str, *args, modules: Path, timeout: float = 300) -> list[dict]:
    """Run ``tests/support/<script>`` with Node.js; its stdout, one JSON object a line."""
    env = dict(os.environ, NODE_PATH=str(modules))
    done = subprocess.run(["node", str(HERE / script), *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env=env)
    if done.returncode != 0:
        raise AssertionError(f"node {script} failed ({done.returncode}): {done.stderr.strip()[-2000:]}")
    return [json.loads(line) for line in done.stdout.splitlines() if line.strip()]


def validate_gltf(*paths) -> list[dict]:
    """The Khronos glTF validator's report on each file: ``errors``, ``warnings``, ``infos``,
    ``hints`` and the ``messages`` (code, message, pointer, severity)."""
    return run_node("gltf_validate.mjs", *paths, modules=node_modules("gltf-validator"))


def three_world_positions(path, frames) -> dict:
    """three.js's GLTFLoader reading ``path``: world positions of every glTF node at the
    animation's key ``frames`` (``{"nodes": names, "skins": [...], "frames": {f: [[x, y, z]]}}``)."""
    modules = node_modules("three")
    return run_node("gltf_three.mjs", modules, path, *frames, modules=modules)[0]
