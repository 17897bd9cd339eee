"""render is quiet in pipes and CI: nothing on stderr for a long take, and the encoder
process is never forked from a thread (numba's TBB layer warns, and its state in the
child is undefined, when a process forks from any thread but the main one)."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from tests.support.cli import checkout_env, main_cli, mocapctl_argv
from tests.support.paths import DATA


@pytest.mark.parametrize("ext", ["mp4", "gif"])
def test_the_encoder_process_starts_on_the_main_thread(tmp_path, monkeypatch, ext):
    started = []
    real = subprocess.Popen

    def popen(*args, **kw):
        started.append(threading.current_thread() is threading.main_thread())
        return real(*args, **kw)

    monkeypatch.setattr(subprocess, "Popen", popen)
    out = tmp_path / f"walk.{ext}"
    result = main_cli("render", str(DATA / "walk.bvh"), "-o", str(out), "--size", "96x54", "-q")
    assert result.returncode == 0, result.stderr
    assert started and all(started), "ffmpeg was started from a thread other than the main one"
    assert out.stat().st_size > 0


def _tbb_env() -> tuple[dict, str]:
    """This checkout's environment, with numba on its TBB threading layer where the ``tbb``
    wheel (the test extra) is installed: its library is in ``<prefix>/lib``, which the
    loader is told about, as a conda environment has it."""
    env = checkout_env()
    lib = Path(sys.prefix) / "lib"
    if not any(lib.glob("libtbb.so.12*")):
        return env, "numba's default threading layer (no TBB installed)"
    env["LD_LIBRARY_PATH"] = str(lib) + os.pathsep + env.get("LD_LIBRARY_PATH", "")
    env["NUMBA_THREADING_LAYER"] = "tbb"
    return env, "TBB"


@pytest.mark.slow
@pytest.mark.parametrize("quiet", [True, False], ids=["-q", "stderr-a-pipe"])
def test_a_long_render_writes_nothing_on_stderr(corpus, tmp_path, quiet):
    take = corpus / "cmu_01_01_cgspeed_mb.bvh"  # 2,752 frames at 120 Hz
    env, layer = _tbb_env()
    out = tmp_path / "cmu.mp4"
    argv = mocapctl_argv("render", str(take), "-o", str(out), "--size", "160x90", *(["-q"] if quiet else []))
    done = subprocess.run(argv, capture_output=True, timeout=600, env=env)
    assert done.returncode == 0, done.stderr.decode(errors="replace")
    assert done.stderr == b"", f"stderr not empty (threading layer: {layer}): {done.stderr[:500]!r}"
    assert out.stat().st_size > 0
