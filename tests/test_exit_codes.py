"""Exit codes and hints as the README says, in every command that reads a file.

* a file cut short (fewer frames than its header promises) exits 1, as a stream
  cut before its end record does, in one line whose hint names only what that
  command has: ``convert --partial``, a device's ``?partial=yes`` for ``capture``,
  the file's ``?partial=yes`` elsewhere; and the hint, followed, works;
* a missing input file exits 2 (bad input), in every command;
* a signal while ``capture`` waits for a live device's first frame exits 130 / 143
  with one line (not click's blank line and "Aborted.").

The cut files are made here, in ``tmp_path``, from ``data/`` and the corpus.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time

import pytest

from tests.support.cli import main_cli, mocapctl_argv, checkout_env
from tests.support.net import free_udp_port
from tests.support.paths import DATA

WALK = str(DATA / "walk.bvh")

#: every command that reads a file, as a user runs it ("{}": the file, "{out}": an output stem)
BVH_COMMANDS = {
    "info": ["info", "{}"],
    "fk": ["fk", "{}"],
    "trim": ["trim", "--start", "0", "--end", "10", "{}"],
    "resample": ["resample", "--fps", "30", "{}"],
    "smooth": ["smooth", "--cutoff", "5", "{}"],
    "normalise": ["normalise", "{}"],
    "convert": ["convert", "{}", "{out}.ndjson"],
    "render": ["render", "{}", "-o", "{out}.png", "--size", "64x36"],
    "retarget": ["retarget", "{}", "--to", WALK],
    "capture": ["capture", "--device", "bvh:{}"],
}
AOA_COMMANDS = {
    "info": ["info", "{}"],
    "gapfill": ["gapfill", "{}"],
    "convert": ["convert", "{}", "{out}.trc", "--from-units", "cm"],
    "capture": ["capture", "--device", "aoa:{}"],
}
C3D_COMMANDS = {
    "info": ["info", "--json", "{}"],
    "convert": ["convert", "{}", "{out}.trc"],
    "capture": ["capture", "--device", "c3d:{}"],
}
#: commands that would go on serving once the file reads: only their exit and hint are checked
SERVING = {"view": ["view", "{}"], "serve": ["serve", "{}", "--listen", "tcp://127.0.0.1:0"],
           "view bvh:": ["view", "bvh:{}"],
           "serve --device": ["serve", "--device", "bvh:{}", "--listen", "tcp://127.0.0.1:0"]}
#: the hint each of them gives: what its INPUT or --device takes
SERVING_HINTS = {"view": "'{}?partial=yes' reads", "serve": "'{}?partial=yes' reads",
                 "view bvh:": "cut short: 'bvh:{}?partial=yes' plays",
                 "serve --device": "cut short: --device 'bvh:{}?partial=yes' plays"}


def cut_bvh(tmp_path, keep: int = 119):
    """data/walk.bvh (Frames: 180) with only its first ``keep`` frame lines."""
    lines = (DATA / "walk.bvh").read_bytes().split(b"\n")
    first = next(i for i, line in enumerate(lines) if line.startswith(b"Frame Time")) + 1
    cut = tmp_path / "cut.bvh"
    cut.write_bytes(b"\n".join(lines[:first + keep]) + b"\n")
    return cut


def cut_in_half(source, tmp_path):
    """The first half of ``source``'s bytes: a file cut in the middle of a line or frame."""
    data = source.read_bytes()
    cut = tmp_path / f"cut{source.suffix}"
    cut.write_bytes(data[:len(data) // 2])
    return cut


def args_for(template, cut, tmp_path) -> list[str]:
    out = str(tmp_path / "out")
    return [a.replace("{out}", out).replace("{}", str(cut)) for a in template]


def followed(args: list[str], cut, hint: str) -> list[str]:
    """``args`` changed as ``hint`` says: the device it names, ``--partial``, or the file
    with its ``?partial=yes``."""
    device = re.search(r"--device '([^']+)'", hint)
    if device:
        return [device.group(1) if a.startswith(("bvh:", "aoa:", "c3d:")) else a for a in args]
    if "--partial reads" in hint:
        return args + ["--partial"]
    path = re.search(r"'([^']+\?partial=yes)' reads", hint).group(1)
    return [path if a == str(cut) else a for a in args]


def check_cut_short(name, template, cut, tmp_path, held: int | None = None):
    args = args_for(template, cut, tmp_path)
    res = main_cli(*args)
    err = res.stderr.decode()
    assert res.returncode == 1, (name, err)
    if name not in SERVING:  # view and serve say where they serve, before the error
        assert err.count("\n") == 1, (name, err)
    assert err.splitlines()[-1].startswith("mocapctl: error: ") and err.count("mocapctl: error: ") == 1, (name, err)
    hint = err[err.index("(cut short: "):]
    if held is not None:
        assert f"the {held} frames it holds" in hint, (name, hint)
    if name in SERVING:
        assert SERVING_HINTS[name].replace("{}", str(cut)) in hint, (name, hint)
        return
    options = {p.name for p in _command(name).params}
    if "--partial reads" in hint:
        assert "partial" in options, (name, hint)
    again = main_cli(*followed(args, cut, hint))
    assert again.returncode == 0, (name, again.stderr.decode())
    for stem in ("out.ndjson", "out.trc", "out.png"):
        (tmp_path / stem).unlink(missing_ok=True)


def _command(name):
    from mocapctl.cli import cli

    return cli.get_command(None, name)


@pytest.mark.parametrize("name", list(BVH_COMMANDS) + list(SERVING))
def test_a_bvh_cut_short_exits_1_with_a_hint_the_command_takes(name, tmp_path):
    """Frames: 180, 119 frame lines (the issue's BVH said 753 and held 119)."""
    cut = cut_bvh(tmp_path)
    check_cut_short(name, {**BVH_COMMANDS, **SERVING}[name], cut, tmp_path, held=119)


@pytest.mark.parametrize("name", ["info", "capture", "convert"])
def test_a_bvh_cut_in_the_middle_of_a_line_is_cut_short_too(name, tmp_path):
    cut = cut_in_half(DATA / "walk.bvh", tmp_path)
    check_cut_short(name, BVH_COMMANDS[name], cut, tmp_path)


@pytest.mark.parametrize("name", list(AOA_COMMANDS))
def test_an_aoa_cut_short_exits_1_with_a_hint_the_command_takes(name, tmp_path):
    cut = cut_in_half(DATA / "walk.aoa", tmp_path)
    check_cut_short(name, AOA_COMMANDS[name], cut, tmp_path)


@pytest.mark.parametrize("name", list(C3D_COMMANDS))
def test_a_c3d_cut_short_exits_1_with_a_hint_the_command_takes(name, tmp_path, corpus):
    cut = cut_in_half(corpus / "opensim_test_walking.c3d", tmp_path)
    check_cut_short(name, C3D_COMMANDS[name], cut, tmp_path)


def test_the_hinted_read_of_a_cut_c3d_gives_the_frames_it_holds(tmp_path, corpus):
    cut = cut_in_half(corpus / "opensim_test_walking.c3d", tmp_path)
    err = main_cli("info", str(cut)).stderr.decode()
    held = int(re.search(r"the (\d+) frames it holds", err).group(1))
    summary = json.loads(main_cli("info", "--json", f"{cut}?partial=yes").stdout)
    assert 0 < summary["frames"] == held < 806


# ------------------------------------------------------------------ a missing input

MISSING = {
    "info": ["info", "{}"],
    "fk": ["fk", "{}"],
    "trim": ["trim", "--start", "1", "{}"],
    "resample": ["resample", "--fps", "30", "{}"],
    "smooth": ["smooth", "--cutoff", "5", "{}"],
    "gapfill": ["gapfill", "{}"],
    "normalise": ["normalise", "{}"],
    "convert": ["convert", "{}", "{out}.trc"],
    "render": ["render", "{}", "-o", "{out}.png"],
    "view": ["view", "{}"],
    "capture": ["capture", "--device", "bvh:{}"],
    "retarget": ["retarget", "{}", "--to", WALK],
    "retarget --to": ["retarget", WALK, "--to", "{}"],
    "serve": ["serve", "{}", "--listen", "tcp://127.0.0.1:0"],
    "convert --hierarchy": ["convert", str(DATA / "walk.aoa"), "{out}.bvh", "--hierarchy", "{}"],
}


@pytest.mark.parametrize("name", list(MISSING))
def test_a_missing_input_file_exits_2_naming_it(name, tmp_path):
    nope = tmp_path / "nope.bvh"
    res = main_cli(*args_for(MISSING[name], nope, tmp_path))
    err = res.stderr.decode()
    assert res.returncode == 2, (name, err)
    assert "nope.bvh" in err and "Traceback" not in err
    assert err.count("\n") == 1 and "no such file" in err, err
    assert sorted(os.listdir(tmp_path)) == []


# ------------------------------------------------------------------ a signal before the first frame

def _listening_udp(port: int) -> bool:
    with open("/proc/net/udp") as f:
        return any(line.split()[1].endswith(f":{port:04X}") for line in list(f)[1:])


@pytest.mark.skipif(not os.path.exists("/proc/net/udp"), reason="needs /proc/net/udp")
@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"])
def test_a_signal_while_capture_waits_for_a_live_devices_first_frame_is_one_line(sig, code):
    """vmc:// with no sender: capture waits for a first frame that never comes."""
    port = free_udp_port()
    proc = subprocess.Popen(mocapctl_argv("capture", "--device", f"vmc://127.0.0.1:{port}"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=checkout_env())
    try:
        deadline = time.monotonic() + 60
        while not _listening_udp(port) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)  # until the device listens: capture is waiting for its first frame
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == code, err
    assert out == b""
    assert err == f"mocapctl: capture: stopped by {signal.Signals(sig).name}\n".encode()
