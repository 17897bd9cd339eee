"""numba's cache for a read-only install (hal/jit.py says where the cache goes).

A copy of the packages is made read-only (``chmod``; as root, whom ``chmod``
does not stop, a read-only bind mount in a private mount namespace), then a
child process runs the FK kernel twice: the first run compiles and stores,
the second must load from the cache (numba's ``stats.cache_hits``).
"""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.paths import ROOT

CHILD = """
import json, sys
import numpy as np
from formats.model import Joint, Skeleton
from hal.kinematics import forward, kernels
skel = Skeleton((Joint("r", -1, (0.0, 1.0, 0.0), ("Xposition", "Zrotation", "Yrotation")),
                 Joint("c", 0, (0.0, 2.0, 0.0), ("Xrotation",))))
pos = forward(skel, np.array([[1.0, 90.0, 0.0, 0.0]]), threads=False)
st = kernels.fk_serial.stats
print(json.dumps({"file": kernels.__file__, "pos": pos[0, 1].round(9).tolist(),
                  "cache_path": st.cache_path, "hits": sum(st.cache_hits.values()),
                  "misses": sum(st.cache_misses.values())}))
"""


def _install(tmp_path: Path) -> Path:
    site = tmp_path / "site"
    for pkg in ("formats", "hal", "mocapctl"):
        shutil.copytree(ROOT / pkg, site / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    return site


def _read_only(path: Path) -> None:
    for p in [path, *path.rglob("*")]:
        mode = p.stat().st_mode
        p.chmod(mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))


def _run(site: Path, env: dict, read_only_mounts: list[Path]) -> dict:
    env = {**os.environ, **env, "PYTHONPATH": str(site), "PYTHONDONTWRITEBYTECODE": "1"}
    env.pop("NUMBA_CACHE_DIR", None)
    env.pop("MOCAPCTL_NO_JIT", None)
    argv = [sys.executable, "-c", CHILD]
    if os.geteuid() == 0:  # root writes through chmod: mount the copies read-only instead
        mounts = " && ".join(f"mount --bind -o ro '{m}' '{m}'" for m in read_only_mounts)
        argv = ["unshare", "-m", "sh", "-c", f"{mounts} && exec \"$@\"", "sh", *argv]
    done = subprocess.run(argv, capture_output=True, env=env, timeout=300, cwd=site.parent)
    if done.returncode != 0 and os.geteuid() == 0 and b"mount" in done.stderr:
        pytest.skip(f"cannot make a read-only mount here: {done.stderr.decode().strip()}")
    assert done.returncode == 0, done.stderr.decode()
    return json.loads(done.stdout.decode().strip().splitlines()[-1])


def _prepare(tmp_path: Path) -> Path:
    if os.geteuid() == 0 and shutil.which("unshare") is None:
        pytest.skip("running as root without unshare: cannot make a directory read-only")
    site = _install(tmp_path)
    _read_only(site)
    return site


def test_read_only_install_caches_in_the_user_wide_directory(tmp_path):
    site = _prepare(tmp_path)
    cache_home = tmp_path / "xdg-cache"
    env = {"XDG_CACHE_HOME": str(cache_home), "HOME": str(tmp_path)}
    first = _run(site, env, [site])
    assert first["file"].startswith(str(site))
    assert first["pos"] == [-1.0, 1.0, 0.0]  # (1, 1, 0) + Rz(90)·(0, 2, 0)
    assert first["cache_path"].startswith(str(cache_home / "numba"))
    assert not list(site.rglob("*.nbi")), "nothing may be written into the install"
    second = _run(site, env, [site])
    assert second["hits"] >= 1 and second["misses"] == 0, second
    assert second["pos"] == first["pos"]


def test_no_writable_cache_anywhere_falls_back_to_a_private_temp_dir(tmp_path):
    site = _prepare(tmp_path)
    cache_home = tmp_path / "xdg-cache"
    cache_home.mkdir()
    _read_only(cache_home)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = {"XDG_CACHE_HOME": str(cache_home), "HOME": str(cache_home), "TMPDIR": str(tmp)}
    first = _run(site, env, [site, cache_home])
    assert first["cache_path"].startswith(str(tmp / f"mocapctl-numba-{os.getuid()}"))
    second = _run(site, env, [site, cache_home])
    assert second["hits"] >= 1 and second["misses"] == 0, second
    assert stat.S_IMODE((tmp / f"mocapctl-numba-{os.getuid()}").stat().st_mode) == 0o700
